"""The campaign's conditions (a)-(f) on the truth plant: which terms each switches on, the rows
against truth's single run built here by hand, paired starts, the report against the rows."""
import math
import re

import numpy as np
import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from campaign_util import rows

from auvpolar import cli, truth
from auvpolar.campaign import chunk, config, engine, figures, report, store

SCENARIO = "scenarios/campaign-section4.toml"
VARY = ["e0=log:0.1:100", "theta0=uniform:-pi:pi"]
ALL = ",".join(config.CONDITIONS)
# typed from scenarios/campaign-section4.toml
LIMITS = (20.0, 20.0, 5.0)
CURRENT_X, SIGMA, F_C = 0.2, 0.01, 10.0


def _cfg(root, conditions=ALL, samples=8, overrides=("t_final=6",), chunk_size=4, laws="paper,corrected,cartesian"):
    return config.build(root / SCENARIO, list(overrides), laws=laws, samples=samples, vary=VARY, mismatch=0.2,
                        seed=1, conditions=conditions, chunk=chunk_size)


def _expected(condition):
    """truth.Conditions of each condition, by hand."""
    inf = math.inf
    sat = "saturation" in config.CONDITIONS[condition]
    cur = "current" in config.CONDITIONS[condition]
    noise = "noise" in config.CONDITIONS[condition]
    return truth.Conditions(tau_max=LIMITS if sat else (inf,) * 3, tau_rate_max=(inf,) * 3,
                            current_x=CURRENT_X if cur else 0.0, current_y=0.0, current_tau=0.0, current_sigma=0.0,
                            noise_sigma=(SIGMA,) * 6 if noise else (0.0,) * 6, f_c=F_C if noise else 0.0, delay=0)


@pytest.mark.parametrize("condition", list(config.CONDITIONS))
def test_each_condition_switches_on_its_terms(root, condition):
    scn = _cfg(root).scn()
    assert chunk.conditions(scn, condition) == _expected(condition)


def test_the_shipped_limits_are_issue_13s(root):
    """The success map of this campaign and the certified set of `make certify` share the limits:
    both targets read the one scenario file, which derivations and the runtime read alike."""
    pytest.importorskip("sympy")
    from derivations import certify
    from specs.yang import SPEC
    make = (root / "Makefile").read_text()
    certify_line = next(line for line in make.splitlines() if "derivations.certify" in line)
    assert "scenarios/campaign-section4.toml" in certify_line
    limits, _ = certify.scenario_limits(root / "scenarios" / "campaign-section4.toml", SPEC)
    assert LIMITS == tuple(float(x) for x in limits)
    scn = _cfg(root).scn()
    assert tuple(scn.values()[k] for k in ("tau_u_max", "tau_v_max", "tau_r_max")) == LIMITS


def test_a_condition_the_scenario_leaves_ideal_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["campaign", "--samples", "4", "--vary", VARY[0], "--out", str(out), "--no-progress", "--no-plots"]
    assert cli.main([*argv, "--conditions", "ideal,saturation"]) == 2      # Section 4 sets no limits
    err = capsys.readouterr().err
    assert "error: --conditions: saturation" in err and "tau_u_max" in err
    assert cli.main([*argv, "--conditions", "mismatch", "--mismatch", "0"]) == 2
    assert "--mismatch must be non-zero" in capsys.readouterr().err
    assert cli.main([*argv, "--conditions", "ideal", "--set", "delta_m_u=0.1"]) == 2
    assert "delta_m_u" in capsys.readouterr().err
    assert not out.exists()


def test_rows_against_truth_single_runs(root, tmp_path):
    """Rows of every condition against truth.lib().simulate (the single run, not the batch) on inputs
    rebuilt here: the start from e0, theta0 and Section 4's phi0, u0, v0, r0; p_truth from the row's
    deltas; the conditions typed above; the campaign's seed and the row's index."""
    cfg = _cfg(root, samples=6, chunk_size=4)
    out = tmp_path / "c"
    store.create(out, cfg)
    client = engine.connect(None, 2)
    try:
        engine.run(client, cfg, out, progress=False)
    finally:
        engine.close(client)
    table = rows(out)
    assert table.num_rows == 3 * 6 * 6
    scn = cfg.scn()
    p = [1.1274, 1.8902, 0.1278, 0.0385, 0.1183, 0.0308]                  # Section 4, as printed
    deltas = [f"delta_{n}" for n in ("m_u", "m_v", "m_r", "d_u", "d_v", "d_r")]
    by_key = {(r["law"], r["condition"], r["index"]): r for r in table.to_pylist()}
    for (law, cond, i), r in list(by_key.items())[::4]:
        e, th = r["e0"], r["theta0"]
        s0 = [-e * math.cos(th), -e * math.sin(th), th - math.pi / 4, 3.0, 1.0, 2.0]
        d = np.array([r[n] for n in deltas])
        if "mismatch" in config.CONDITIONS[cond]:
            assert np.all(np.abs(d) <= 0.2) and np.all(d != 0)
        else:
            assert np.all(d == 0)
        _, _, _, m = truth.lib().simulate(law, s0, p_nominal=p, k=[1, 1, 3, 2, 1], inputs=None,
                                          conditions=_expected(cond), p_truth=np.array(p) * (1 + d), seed=1,
                                          index=i, t_final=6.0, dt=1e-3, e_stop=0.05, sample_dt=6.0,
                                          check_every=scn.check_every, check_rtol=scn.check_rtol,
                                          method=scn.method, rtol=scn.rtol, atol=scn.atol_value,
                                          hold_radius=2 * 0.05)      # station keeping: 2 e_stop
        for col in ("t_end", "e_end", "e_min", "peak_tau_u", "peak_tau_r", "energy", "tv_tau_v", "sat_time_tau_u",
                    "t_left", "e_hold_max", "t_settled"):
            assert r[col] == pytest.approx(m[col], rel=1e-12, abs=1e-12, nan_ok=True), (law, cond, i, col)
        assert r["arrived"] == bool(m["arrived"]) and r["n_held"] == m["n_held"]
        # station kept: arrived, ran to t_final = 6 s, and the final hold (from the last entry below
        # e_stop, never out of 0.1 m after it) lasted the scenario's hold_time; the first arrival's hold beside it
        kept = (bool(m["arrived"]) and not math.isnan(m["t_settled"]) and m["t_end"] == 6.0
                and 6.0 - m["t_settled"] >= scn.hold_time)
        assert r["station_kept"] == kept, (law, cond, i)
        first = (bool(m["arrived"]) and math.isnan(m["t_left"]) and m["t_end"] == 6.0
                 and 6.0 - m["t_arrival"] >= scn.hold_time)
        assert r["kept_from_first_arrival"] == first, (law, cond, i)
    # paired: one index, one start, in every law and condition
    for i in range(6):
        starts = {tuple(by_key[(law, cond, i)][f"start_{s}"] for s in "x y psi u v r".split())
                  for law in cfg.laws for cond in cfg.conditions}
        assert len(starts) == 1
    # saturation: the applied force never beyond the limits
    for r in by_key.values():
        if "saturation" in config.CONDITIONS[r["condition"]]:
            assert r["peak_tau_u"] <= 20.0 and r["peak_tau_v"] <= 20.0 and r["peak_tau_r"] <= 5.0

    # the report: CAMPAIGN.md's rates and medians against the rows, computed here
    written = report.write(out)
    assert set(written) == {report.NAME, *(f"{s}.png" for s in figures.STEMS)}
    assert figures.STEMS == (figures.SUCCESS_MAP, figures.ARRIVALS, figures.ENVELOPES)
    md = (out / report.NAME).read_text()
    for law in cfg.laws:
        for cond in cfg.conditions:
            sel = [r for r in by_key.values() if r["law"] == law and r["condition"] == cond]
            rate = 100 * sum(r["arrived"] for r in sel) / len(sel)
            kept = 100 * sum(r["station_kept"] for r in sel) / len(sel)
            first = 100 * sum(r["kept_from_first_arrival"] for r in sel) / len(sel)
            line = next(ln for ln in md.splitlines() if ln.startswith(f"| {law} | {cond} |"))
            cells = [c.strip() for c in line.strip("|").split("|")]
            assert cells[2] == "6" and cells[3] == f"{kept:.1f} %" and cells[4] == f"{first:.1f} %"
            assert cells[5] == f"{rate:.1f} %"
            t = sorted(r["t_arrival"] for r in sel if r["arrived"])
            if t:
                assert cells[6] == format(float(np.median(t)), ".3g")
            else:
                assert cells[6] == "-"
            worst = [r["e_hold_max"] for r in sel if r["station_kept"]]
            assert cells[7] == (format(float(np.median(worst)), ".3g") if worst else "-")
            peak = float(np.median([r["peak_tau_u"] for r in sel]))
            assert cells[8] == format(peak, ".3g")
    assert re.search(r"median peak \\\|tau_u\\\|", md)
