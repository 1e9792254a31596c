"""Issue 8 item 13 (CVODES side): `--e-stop 1e-12 --law corrected` failed after 45 s with
"At t = 0.76", a time in CVODES's scaled 0..1 interval. The failure time is now the real one,
and a run whose e_stop is out of reach says so as soon as its work shows it."""
import math
import re

import pytest

from auvpolar import scenario as S
from auvpolar import simulation as sim


def test_failure_time_is_real_time(monkeypatch, capfd):
    """A CVODES failure in the chunk after t = 10 s (100 samples of 0.1 s: sigma spans 10 s)."""
    monkeypatch.setattr(sim, "MAX_NUM_STEPS", 2000)
    monkeypatch.setattr(sim, "MIN_WORK_EXPONENT", math.inf)     # the early stop off: let it fail
    res = sim.run(S.load(None, backend="casadi", e_stop=1e-6, sample_dt=0.1), "corrected", "casadi")
    assert res.status == "solver_failed", res.message
    m = re.search(r"CVODES failed after t = (\S+) s \(the last sample.*it gave up at t = (\S+) s", res.message)
    assert m, res.message
    t_last, t_fail = float(m[1]), float(m[2])
    assert t_last == res.t[-1] and t_last < t_fail <= t_last + 10.0
    assert t_fail > 1.0            # not a sigma in [0, 1]
    assert "At t =" not in capfd.readouterr().err   # SUNDIALS's scaled-time line is not printed


def test_out_of_reach_e_stop_is_said_early():
    """The corrected law near the target oscillates at 1/(sqrt(m_v) e) (eigenvalues +-i/(sqrt(m_v) e)):
    CVODES's steps grow like 1/e, so e_stop = 1e-12 needs ~1e9 steps per output interval. The run
    stops on that evidence long before the solver gives up (it did at t = 18.74 s, after 45 s)."""
    res = sim.run(S.load(None, backend="casadi", e_stop=1e-12), "corrected", "casadi")
    assert res.status == "solver_failed" and "out of reach" in res.message, res.message
    k = float(re.search(r"grow like e\^-(\S+) as e shrinks", res.message)[1])
    assert 0.5 <= k <= 1.2          # the 1/e of the eigenvalues, approached from below
    assert res.t[-1] < 18.0 and "--e-stop" in res.message


@pytest.mark.parametrize("law, e_stop", [("paper", 1e-9), ("cartesian", 1e-9), ("corrected", 1e-3)])
def test_reachable_runs_are_not_stopped_early(law, e_stop):
    res = sim.run(S.load(None, backend="casadi", e_stop=e_stop), law, "casadi")
    assert res.status == "arrived", res.message


@pytest.mark.parametrize("start, t_arrival", [
    (["e0=50", "phi0=0", "theta0=2", "u0=0", "v0=0", "r0=1", "psi_d=2.75"], 19.9),
    (["e0=2", "phi0=2.5", "theta0=-0.5", "u0=0", "v0=0", "r0=0", "psi_d=-2.5"], 14.98)])
def test_a_transient_burst_of_work_is_not_a_runaway(start, t_arrival):
    """Both found by test_cartesian_law_converges_from_random_starts. From e0 = 50 m, theta0 = 2,
    r0 = 1 with psi_d = 2.75 the Cartesian law's CVODES steps per second went 141, 166, 258, 832,
    then back to 229, 243, 177: two chunks of growth were taken for a runaway ("e_stop is out of
    reach"). From e0 = 2 m, phi0 = 2.5, theta0 = -0.5 with psi_d = -2.5 they went 122, 154, 226,
    609 (exponents 0.64, 1.16, 0.96 while e fell from 1.1e-3 to 1.9e-4 m, less than a decade), then
    831, 918 and down: three chunks were taken for one. Both runs arrive at e_stop = 1e-9 m
    (measured with the early stop off: at 19.9 s and 14.9756 s)."""
    res = sim.run(S.load(None, overrides=start, backend="casadi", e_stop=1e-9, t_final=60.0), "cartesian", "casadi")
    assert res.status == "arrived", res.message
    assert res.t_arrival == pytest.approx(t_arrival, abs=0.1)
