"""--dt is honoured where a run steps at it (the c backend's rk4, the truth plant) and refused, with the
method named, where the method chooses its own steps; the method has its own option, --method.

Before: `--dt 0.05` under the default method (auto, or the casadi backend's CVODES) gave the same run as
without it, exit 0 and no word; the method could only be set by --set method=..."""
import subprocess
import sys

import pytest

import auvpolar
from auvpolar import scenario as S


def cli(tmp_path, *args):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "auvpolar", "simulate", "--t-final", "1", "--no-plots",
                           "--no-progress", "--out", str(out), *args], capture_output=True, text=True, timeout=300)
    return proc, out


@pytest.mark.parametrize("args, method", [(("--backend", "casadi"), "CVODES"), ((), "auto"),
                                          (("--backend", "c", "--method", "dop853"), "dop853")])
def test_dt_the_method_ignores_is_refused(tmp_path, args, method):
    proc, out = cli(tmp_path, "--dt", "0.05", *args)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("auvpolar simulate: error: dt:"), proc.stderr
    assert method in proc.stderr and "--method rk4" in proc.stderr
    assert not out.exists()


def test_dt_is_the_step_of_rk4(tmp_path):
    proc, out = cli(tmp_path, "--backend", "c", "--method", "rk4", "--dt", "0.005")
    assert proc.returncode == 0, proc.stderr
    a = auvpolar.simulate(backend="c", method="rk4", dt=0.005, t_final=1.0)
    b = auvpolar.simulate(backend="c", method="rk4", dt=0.001, t_final=1.0)
    assert a.run.stats["dt"] == 0.005 and a.run.stats["n_steps"] == 200
    assert b.run.stats["n_steps"] == 1000
    assert abs(a.s[-1][0] - b.s[-1][0]) > 0       # a different step, a different (RK4) result


def test_method_option_reaches_the_run():
    res = auvpolar.simulate(backend="c", method="dopri5", t_final=1.0)
    assert res.run.stats["method"] == "dopri5"


def test_method_on_casadi_is_refused(tmp_path):
    proc, out = cli(tmp_path, "--backend", "casadi", "--method", "rk4")
    assert proc.returncode == 2 and "error: method:" in proc.stderr and "CVODES" in proc.stderr
    assert not out.exists()


def test_unknown_method_names_the_list(tmp_path):
    proc, _ = cli(tmp_path, "--backend", "c", "--method", "rk5")
    assert proc.returncode == 2
    assert all(m in proc.stderr for m in S.keys().methods())


def test_api_refuses_dt_under_an_adaptive_method():
    with pytest.raises(S.ScenarioError) as err:
        auvpolar.simulate(backend="c", dt=0.05, t_final=1.0)
    assert err.value.key == "dt"


def test_a_truth_run_steps_at_dt_under_any_method():
    """The truth plant runs RK4 at dt (a campaign's scenario keeps its dt): not refused."""
    scn = S.load(None, backend="c", dt=5e-4, overrides=["tau_u_max=5"])
    assert S.steps_at_dt(scn) and S.check_run(scn) is scn
