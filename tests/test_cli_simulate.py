"""`auvpolar simulate` and `auvpolar sweep` end to end on a temporary folder."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import runtime_paper_equations as ref

from auvpolar import cli, proofs, registry
from auvpolar import scenario as S
from auvpolar import simulation as sim

ROOT = Path(__file__).resolve().parents[1]
HEADER = "t,x,y,psi,u,v,r,e,theta,phi,tau_u,tau_v,tau_r,V,V_dot"
PNG = b"\x89PNG\r\n\x1a\n"
LAWS = list(registry.load(ROOT / "generated").law_ids)      # every law of the manifest


def run(*argv):
    return cli.main([str(a) for a in argv])


def read(path):
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def test_single_law_files_and_columns(tmp_path, capsys):
    out = tmp_path / "o"
    assert run("simulate", "--law", "paper", "--t-final", "2.005", "--no-plots", "--out", out) == 0
    assert sorted(p.name for p in out.iterdir()) == ["REPORT.md", "manifest.json", "report.html", "summary.json",
                                                     "trajectory.csv", "trajectory.units.json"]
    assert (out / "trajectory.csv").read_text().splitlines()[0] == HEADER
    data = read(out / "trajectory.csv")
    t = data[:, 0]
    # every 0.01 s, then the last instant
    assert np.allclose(t[:-1], 0.01 * np.arange(len(t) - 1), atol=1e-12) and t[-1] == 2.005 and len(t) == 202
    # the derived columns against the paper's equations typed in the test
    for row in data[::50]:
        x, y, psi, u, v, r, e, theta, phi, tu, tv, tr = row[1:13]
        assert (e, theta, phi) == pytest.approx(ref.polar(x, y, psi), rel=1e-13, abs=1e-13)
        assert (tu, tv, tr) == pytest.approx(ref.tau_eq9(e, phi, u, v, r, S.section4().p, S.section4().k), rel=1e-12)
    summ = json.loads((out / "summary.json").read_text())
    for key in ("law", "backend", "settings", "final_state", "arrival_time", "time_to_1pct_e0", "peak_abs_tau",
                "tau_sq_integral", "final_heading", "phi_end", "decay_rate", "limits", "stiff_stop"):
        assert key in summ
    assert summ["law"] == "paper" and summ["backend"] == "c" and summ["arrival_time"] is None
    assert summ["status"] == "horizon" and summ["final_state"]["x"] == data[-1, 1]
    assert set(summ["limits"]) == {"e", "phi", "u", "v", "r", "tau"}
    assert all("threshold" in v and "met" in v for v in summ["limits"].values())
    assert "paper (c): horizon" in capsys.readouterr().out


def test_set_overrides_reach_the_run(tmp_path):
    out = tmp_path / "o"
    assert run("simulate", "--t-final", "1", "--set", "k3=2.5", "--set", "u0=0.5", "--sample-dt", "0.05",
               "--no-plots", "--out", out) == 0
    data = read(out / "trajectory.csv")
    assert np.allclose(data[:, 0], 0.05 * np.arange(21), atol=1e-12)
    summ = json.loads((out / "summary.json").read_text())
    assert summ["settings"]["gains"]["k3"] == 2.5 and summ["settings"]["overrides"] == ["k3=2.5", "u0=0.5"]
    assert data[0, 4] == 0.5
    direct = sim.run(S.section4(overrides=["k3=2.5", "u0=0.5"], t_final=1.0, sample_dt=0.05), "paper")
    assert np.array_equal(data[:, 1:7], direct.s)
    base = sim.run(S.section4(overrides=["u0=0.5"], t_final=1.0, sample_dt=0.05), "paper")
    assert not np.allclose(base.s[-1], direct.s[-1])


def test_several_laws_with_figures_and_report(tmp_path):
    out = tmp_path / "o"
    assert run("simulate", "--law", ",".join(LAWS), "--t-final", "3", "--out", out) == 0
    for law in LAWS:
        assert (out / f"trajectory_{law}.csv").read_text().splitlines()[0] == HEADER
        assert json.loads((out / f"summary_{law}.json").read_text())["law"] == law
    index = json.loads((out / "summary.json").read_text())
    assert index["laws"] == LAWS and len(index["runs"]) == len(LAWS)
    for name in ("fig3_e.png", "fig4_phi.png", "fig5_velocities.png", "fig6_forces.png", "fig7_path.png"):
        assert (out / name).read_bytes()[:8] == PNG
    report = (out / "REPORT.md").read_text()
    for ob in proofs.load():                      # every verdict of proofs.json is in the table
        assert f"| `{ob['id']}` |" in report and f"**{ob['finding']}**" in report
    assert "The paper's claims beside the simulation" in report and "![fig7_path.png](fig7_path.png)" in report
    assert "| " + " | ".join(LAWS) + " |" in report


def test_stiff_stop_of_the_c_backend(tmp_path, capsys):
    out = tmp_path / "o"
    assert run("simulate", "--law", "corrected", "--backend", "c", "--set", "method=rk4", "--no-plots",
               "--out", out) == 1
    err = capsys.readouterr().err
    assert "stopped at t = 11.5" in err and "it needs dt <=" in err and "--backend casadi" in err
    summ = json.loads((out / "summary.json").read_text())
    assert summ["status"] == "stiff" and summ["arrival_time"] is None
    stop = summ["stiff_stop"]
    assert 0 < stop["dt_needed"] < 1e-3 and stop["e"] == pytest.approx(summ["final_polar"]["e"], rel=1e-12)
    assert read(out / "trajectory.csv")[-1, 0] == pytest.approx(stop["t"], abs=1e-12)


BAD_ARGS = [
    (["--set", "m_u=0"], "m_u"), (["--set", "m_v=-1"], "m_v"), (["--set", "m_r=nan"], "m_r"),
    (["--set", "d_v=inf"], "d_v"), (["--set", "k1=0"], "k1"), (["--set", "k2=-1"], "k2"), (["--set", "k3=inf"], "k3"),
    (["--set", "k4=nan"], "k4"), (["--set", "k5=0"], "k5"), (["--set", "e0=0"], "e0"), (["--set", "e0=-5"], "e0"),
    (["--set", "phi0=nan"], "phi0"), (["--set", "r0=inf"], "r0"), (["--t-final", "0"], "t_final"),
    (["--t-final", "-3"], "t_final"), (["--t-final", "inf"], "t_final"), (["--dt", "0"], "dt"), (["--dt", "nan"], "dt"),
    (["--e-stop", "0"], "e_stop"), (["--e-stop", "abc"], "e_stop"), (["--sample-dt", "0"], "sample_dt"),
    (["--rtol", "2"], "rtol"), (["--atol", "1"], "atol"), (["--law", "polar"], "law"),
    (["--law", "paper,bogus"], "law"), (["--backend", "fortran"], "backend"), (["--set", "psi_d=nan"], "psi_d"),
    (["--set", "k9=1"], "k9"), (["--set", "m_uv=-0.7628"], "m_uv"), (["--set", "k1"], "set"),
    (["--set", "x0=1"], "y0"), (["--scenario", "/nonexistent.toml"], "scenario"),
]


@pytest.mark.parametrize("args, key", BAD_ARGS)
def test_validation_errors_exit_2_and_write_nothing(tmp_path, capsys, args, key):
    out = tmp_path / "o"
    assert run("simulate", *args, "--out", out) == 2
    err = capsys.readouterr().err
    assert f"error: {key}:" in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_bad_scenario_file_exit_2(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text("[gains]\nk3 = -1\n")
    out = tmp_path / "o"
    assert run("simulate", "--scenario", f, "--out", out) == 2
    err = capsys.readouterr().err
    assert "error: k3:" in err and "gain > 0" in err and "-1" in err
    assert not out.exists()


def test_out_is_a_file_exit_2(tmp_path, capsys):
    f = tmp_path / "taken"
    f.write_text("x")
    assert run("simulate", "--out", f) == 2
    assert "error: out:" in capsys.readouterr().err and f.read_text() == "x"


def test_module_entry_point_exit_status(tmp_path):
    """The real command line, in a subprocess: status 2 and no folder for a bad gain."""
    out = tmp_path / "o"
    proc = subprocess.run([sys.executable, "-m", "auvpolar", "simulate", "--set", "k2=0", "--out", str(out)],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2 and "k2:" in proc.stderr and "gain > 0" in proc.stderr
    assert not out.exists()


def test_sweep_small(tmp_path, capsys):
    out = tmp_path / "o"
    assert run("sweep", "--law", "paper", "--vary", "k4=1.5:2.5:3", "--t-final", "20", "--backend", "c",
               "--no-progress", "--out", out) == 0
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "report.html", "sweep_k4_paper.csv",
                                                      "sweep_k4_paper.png"]
    assert (out / "sweep_k4_paper.png").read_bytes()[:8] == PNG
    lines = (out / "sweep_k4_paper.csv").read_text().splitlines()
    assert lines[0].startswith("value,status,arrived,arrival_time,time_to_1pct_e0")
    rows = [dict(zip(lines[0].split(","), ln.split(","), strict=True)) for ln in lines[1:]]
    assert [float(r["value"]) for r in rows] == [1.5, 2.0, 2.5]
    # a row is the summary of the same run made by simulate
    one = tmp_path / "one"
    assert run("simulate", "--law", "paper", "--set", "k4=2.0", "--t-final", "20", "--backend", "c", "--no-plots",
               "--out", one) == 0
    summ = json.loads((one / "summary.json").read_text())
    assert float(rows[1]["phi_end"]) == summ["phi_end"] and float(rows[1]["e_rate"]) == summ["decay_rate"]["e"]
    assert "k4 = k1 m_v = 1.89" in capsys.readouterr().out


@pytest.mark.parametrize("args, key", [
    (["--law", "paper", "--vary", "k2=0:1:3"], "k2"),          # 0 is not a gain
    (["--law", "paper", "--vary", "k2=0.5:1:0"], "vary"),
    (["--law", "paper", "--vary", "k2=0.5:1"], "vary"),
    (["--law", "paper", "--vary", "k2=a:1:3"], "k2"),
    (["--law", "paper", "--vary", "k9=1:2:3"], "vary"),
    (["--law", "paper", "--vary", "law=1:2:3"], "vary"),
    (["--law", "paper,corrected", "--vary", "k2=1:2:3"], "law"),
    (["--law", "paper", "--vary", "k2=1:2:3", "--t-final", "0"], "t_final"),
])
def test_sweep_validation_errors(tmp_path, capsys, args, key):
    out = tmp_path / "o"
    assert run("sweep", *args, "--no-progress", "--out", out) == 2
    assert f"error: {key}:" in capsys.readouterr().err
    assert not out.exists()


def test_runtime_never_imports_sympy(tmp_path):
    """simulate, sweep, figures and report run on generated/ alone."""
    code = ("import sys; from auvpolar import cli; "
            f"a = cli.main(['simulate', '--law', 'paper,cartesian', '--t-final', '0.5', "
            f"'--out', {str(tmp_path / 'a')!r}]); "
            f"b = cli.main(['sweep', '--law', 'paper', '--vary', 'k4=2:3:2', '--t-final', '0.5', '--no-progress', "
            f"'--backend', 'c', '--out', {str(tmp_path / 'b')!r}]); "
            "assert (a, b) == (0, 0); assert 'sympy' not in sys.modules, 'sympy was imported'")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "a" / "fig7_path.png").is_file() and (tmp_path / "b" / "sweep_k4_paper.png").is_file()


def test_report_states_the_cascade_condition(tmp_path):
    out = tmp_path / "o"
    assert run("simulate", "--law", "paper", "--set", "k4=1.5", "--no-plots", "--out", out) == 0
    report = (out / "REPORT.md").read_text()
    assert "k4/m_v = 0.7936/s" in report and "<= k1" in report and "stalls" in report


def test_cvodes_giving_up_is_reported(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(sim, "MAX_NUM_STEPS", 5)
    out = tmp_path / "o"
    assert run("simulate", "--law", "corrected", "--backend", "casadi", "--t-final", "2", "--no-plots",
               "--out", out) == 1
    assert "CVODES failed after t = 0 s" in capsys.readouterr().err
    assert json.loads((out / "summary.json").read_text())["status"] == "solver_failed"


def test_plots_without_matplotlib_run_without_figures_and_one_warning(monkeypatch, tmp_path, capsys):
    """A plain `pip install .` has no matplotlib: simulate and sweep run, write no figures, warn once."""
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "matplotlib" else real(name, *a))
    out = tmp_path / "o"
    assert run("simulate", "--t-final", "1", "--law", "paper,corrected", "--out", out) == 0
    err = capsys.readouterr().err
    assert err.count("warning: no matplotlib") == 1 and "auvpolar[plot]" in err, err
    assert (out / "summary.json").is_file() and not list(out.glob("*.png"))
    assert run("sweep", "--law", "paper", "--vary", "k4=1:2:2", "--t-final", "1", "--no-progress", "--out", out) == 0
    assert capsys.readouterr().err.count("warning: no matplotlib") == 1 and not list(out.glob("*.png"))
    assert run("simulate", "--t-final", "1", "--no-plots", "--out", out) == 0
    assert "warning" not in capsys.readouterr().err
