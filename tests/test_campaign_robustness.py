"""`auvpolar campaign --sweep`: the sweep's form, and a real sweep (a LocalCluster) whose table is
recomputed here from each value's Parquet rows, each value's campaign carrying its disturbance."""
import json

import pyarrow.dataset as ds
import pytest

from auvpolar import cli
from auvpolar.campaign import config, robustness

SCENARIO = "scenarios/campaign-section4.toml"


@pytest.mark.parametrize("text", ["current=0:0.5", "wind=0:1:3", "current=0.5:0:3", "current=0:0.5:1",
                                  "mismatch=0:1:3", "current=a:b:3", "current=0:0.5:51"])
def test_a_bad_sweep_is_refused_naming_the_flag(text):
    with pytest.raises(config.CampaignError, match="--sweep"):
        robustness.parse(text)


def test_the_values_are_evenly_spaced_and_zero_is_the_ideal_condition():
    s = robustness.parse("current=0:0.5:6")
    assert s.values == pytest.approx((0.0, 0.1, 0.2, 0.3, 0.4, 0.5), abs=1e-15)
    cfgs = robustness.configs(s, SCENARIO, ["t_final=8"], laws="cartesian", samples=2,
                              vary=["e0=log:0.1:1"], seed=1, chunk=2)
    assert [c.conditions for _, c in cfgs] == [("ideal",)] + [("current",)] * 5
    assert [c.scenario["current_x"] for _, c in cfgs[1:]] == pytest.approx([0.1, 0.2, 0.3, 0.4, 0.5])
    m = robustness.configs(robustness.parse("mismatch=0:0.4:3"), SCENARIO, ["t_final=8"], laws="cartesian",
                           samples=2, vary=["e0=log:0.1:1"], seed=1, chunk=2)
    assert [(c.conditions, c.mismatch) for _, c in m] == [(("ideal",), 0.0), (("mismatch",), 0.2),
                                                          (("mismatch",), 0.4)]


@pytest.mark.slow
def test_a_sweep_tabulates_each_values_rows(tmp_path):
    out = tmp_path / "r"
    argv = ["campaign", "--law", "paper,cartesian", "--scenario", SCENARIO, "--samples", "6",
            "--vary", "e0=log:0.1:10", "--vary", "theta0=uniform:-pi:pi", "--sweep", "current=0:0.4:3",
            "--set", "t_final=12", "--workers", "2", "--seed", "1", "--no-plots", "--out", str(out)]
    assert cli.main(argv) == 0
    md = (out / robustness.NAME).read_text()
    for value, name in ((0.0, "0"), (0.2, "0.2"), (0.4, "0.4")):
        rec = json.loads((out / "current" / name / "campaign.json").read_text())["campaign"]
        assert rec["scenario"].get("current_x", 0.0) == value
        assert rec["conditions"] == (["ideal"] if value == 0 else ["current"])
    for law in ("paper", "cartesian"):
        cells = []
        for name in ("0", "0.2", "0.4"):
            t = ds.dataset(str(out / "current" / name / "chunks"), format="parquet").to_table().to_pylist()
            rows = [r for r in t if r["law"] == law]
            assert len(rows) == 6
            kept = 100 * sum(r["station_kept"] for r in rows) / 6
            first = 100 * sum(r["arrived"] for r in rows) / 6
            cells.append(f"{kept:.0f} % ({first:.0f} %)")
        assert f"| {law} | " + " | ".join(cells) + " |" in md
    # the same command again reads the finished values back
    assert cli.main(argv) == 0
