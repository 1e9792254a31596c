"""`auvpolar tune`: the search space and the law's conditions (by hand), the tuned scenario's round
trip, and a real tune (Optuna, a LocalCluster of two workers) whose trial scores are recomputed here
from its campaigns' Parquet rows, resumed to more trials, and refused on another configuration."""
import csv
import json
import math
import types

import numpy as np
import pyarrow.dataset as ds
import pytest

from auvpolar import cli, registry
from auvpolar.scenario import files
from auvpolar.tune import objective, report, space

pytest.importorskip("optuna")

SCENARIO = "scenarios/campaign-section4.toml"
M_U, M_V = 1.1274, 1.8902          # Section 4's masses, as printed


def test_default_ranges_are_a_decade_either_side_and_checked():
    law = registry.load().law("paper")
    scn = files.load(SCENARIO).with_law("paper")
    r = {x.name: (x.lo, x.hi) for x in space.ranges(law, scn, ["k1=0.05:2"], ["k1", "k3"])}
    assert r == {"k1": (0.05, 2.0), "k3": (0.3, 30.0)}
    for bad, flag in ((["k1=0:2"], "--range"), (["k1=2:1"], "--range"), (["k9=1:2"], "--range"), (["k1"], "--range")):
        with pytest.raises(space.TuneError, match=flag):
            space.ranges(law, scn, bad, ["k1", "k3"])
    with pytest.raises(space.TuneError, match="--gains"):
        space.ranges(law, scn, (), ["k1", "kz"])


def test_the_cascade_condition_refuses_a_slow_velocity_loop():
    law = registry.load().law("paper")
    p = files.load(SCENARIO).params
    # Theorem 2's cascade: k3 / m_u and k4 / m_v at least k1
    ok = {"k1": 1.0, "k2": 1.0, "k3": 1.01 * M_U, "k4": 1.01 * M_V, "k5": 1.0}
    assert space.violated(law, p, ok) == []
    slow = {**ok, "k4": 0.99 * M_V}
    broken = space.violated(law, p, slow)
    assert len(broken) == 1 and "z_v" in broken[0] and f"{0.99 * M_V / M_V:.4g}" in broken[0]
    assert space.violated(registry.load().law("cartesian"), p, slow) == []     # it states no such condition


def test_the_tuned_scenario_reads_back_as_the_scenario_with_the_gains(tmp_path):
    scn = files.load(SCENARIO, overrides=["hold_radius=0.2"]).with_law("cartesian")
    text = report.scenario_toml(scn, {"k1": 0.625, "k3": 4.5}, ["a header"])
    assert text.startswith("# a header\n")
    (tmp_path / "t.toml").write_text(text)
    back = files.load(tmp_path / "t.toml")
    want = {**scn.values(), "k1": 0.625, "k3": 4.5}
    assert back.values() == want


def test_the_score_ranks_success_then_arrival_then_energy():
    setup = types.SimpleNamespace(samples=100, t_final=30.0)
    S = objective.Stats

    def score(success, arrival, energy):
        return objective.loss({"a": S(1.0, 1.0, 1.0, 1.0), "b": S(success, 1.0, arrival, energy)}, setup)
    # one more run kept (1/100) beats the slowest arrival and the largest energy
    assert score(0.99, 0.0, 0.0) > score(1.0, 30.0, 1e19)
    assert score(1.0, 10.0, 1e6) > score(1.0, 5.0, 1e9)        # then arrival beats energy
    assert score(1.0, 5.0, 1e6) > score(1.0, 5.0, 1e3)
    assert math.isfinite(score(1.0, 5.0, math.inf))


def _argv(out, trials, *extra):
    return ["tune", "--law", "cartesian", "--scenario", SCENARIO, "--conditions", "ideal,current",
            "--samples", "8", "--vary", "e0=log:0.1:20", "--vary", "theta0=uniform:-pi:pi", "--set", "t_final=12",
            "--trials", str(trials), "--workers", "2", "--chunk", "8", "--gains", "k1,k2", "--out", str(out), *extra]


@pytest.mark.slow
def test_a_tune_scores_its_trials_from_their_rows_resumes_and_refuses_another(tmp_path, capsys):
    out = tmp_path / "t"
    assert cli.main(_argv(out, 3)) == 0
    rows = list(csv.DictReader((out / report.TRIALS).open()))
    assert [r["number"] for r in rows] == ["0", "1", "2"]
    assert float(rows[0]["k1"]) == 1.0 and float(rows[0]["k2"]) == 1.0      # trial 0: the scenario's gains
    for r in rows:
        # the score recomputed here from the trial's Parquet rows
        t = ds.dataset(str(out / "trials" / f"{int(r['number']):04d}" / "chunks"), format="parquet").to_table()
        cond = t.column("condition").to_pylist()
        kept = np.array(t.column("station_kept").to_pylist())
        arrival = np.where(kept, t.column("t_arrival").to_numpy(), 12.0)
        energy = t.column("energy").to_numpy()
        worst = min(kept[[c == k for c in cond]].mean() for k in ("ideal", "current"))
        arr = np.mean([np.median(arrival[[c == k for c in cond]]) / 12.0 for k in ("ideal", "current")])
        en = np.mean([math.log10(1 + np.median(energy[[c == k for c in cond]])) / 20 for k in ("ideal", "current")])
        assert float(r["loss"]) == pytest.approx((1 - worst) + 0.1 / 8 * arr + 0.01 / 8 * en, rel=1e-12)
        assert float(r["worst success"]) == worst
    best = min(rows, key=lambda r: float(r["loss"]))
    tuned = files.load(out / report.TUNED)
    assert tuned.gains["k1"] == float(best["k1"]) and tuned.gains["k2"] == float(best["k2"])
    assert tuned.gains["k3"] == 3.0                                            # not tuned: the scenario's
    md = (out / report.NAME).read_text()
    assert "trained on seed 1, reported on seed 2" in md and "Test:" in md
    test = json.loads((out / "test" / f"{int(best['number']):04d}" / "campaign.json").read_text())
    assert test["seed"] == 2
    # resumed: the same command to four trials keeps the three and adds one
    assert cli.main(_argv(out, 4)) == 0
    again = list(csv.DictReader((out / report.TRIALS).open()))
    assert len(again) == 4 and again[:3] == rows
    best = min(again, key=lambda r: float(r["loss"]))          # its test campaign, whichever trial it is
    assert (out / "test" / f"{int(best['number']):04d}" / "campaign.json").is_file()
    # another configuration in the same folder: refused, nothing changed
    capsys.readouterr()
    assert cli.main(_argv(out, 4, "--seed", "5")) == 2
    assert "holds another tune" in capsys.readouterr().err
    assert list(csv.DictReader((out / report.TRIALS).open())) == again
