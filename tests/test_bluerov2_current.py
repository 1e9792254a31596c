"""examples/bluerov2_current.py: the BlueROV2 Heavy in a current it does not know, with the current
observer, integral action and los_observer, derived here, and the observer at the tuned gains of
examples/bluerov2_current_observer.toml on the truth plant.

- every obligation of the three laws holds (V-dot = the target along the true loop, whatever V_c);
- the observer's position starts at the vehicle's start (initial="x", "y"): registry.x0 and the
  campaign's rows put s0's x, y there, and derive refuses an initial that is neither a number nor
  a pose coordinate;
- in a constant current (0.3, -0.1) m/s alone, from 3 m away at rest: the vehicle arrives (5 cm)
  and its estimate equals the current the test set to 1e-3 m/s by t = 60 s, where the Cartesian
  law of specs/bluerov2.py (no estimate) stalls;
- export-fmu refuses the observer (its x_c0 cannot follow the start);
- los_observer heads along the line of sight during a far approach (its axis, computed here from
  the positions), where the observer keeps psi_d, and both end at psi_d with the current estimated.
"""
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auvpolar import paths, registry, scenario, truth
from auvpolar.campaign import chunk

pytestmark = pytest.mark.slow      # a derivation of about 5 minutes (tests/slow_tests.py)

TUNED = "examples/bluerov2_current_observer.toml"
LOS_TUNED = "examples/bluerov2_los_observer.toml"


@pytest.fixture(scope="module")
def current(derived_example):
    return derived_example("bluerov2_current")


def test_every_obligation_holds(current):
    obs = json.loads((current / "proofs.json").read_text())["obligations"]
    assert {o["law"] for o in obs} >= {"current_observer", "linear_integral", "los_observer"}
    assert [o["id"] for o in obs if o["verdict"] != "holds"] == []
    assert {"vdot-target-current_observer", "vdot-target-los_observer"} <= {o["id"] for o in obs}


def test_the_observer_starts_at_the_start(current):
    with paths.using(current):
        law = registry.load().law("current_observer")
        s0 = np.array([[1.5, -2.0, 0.3, 0.1, 0.0, 0.0], [-4.0, 0.5, -1.0, 0.0, 0.2, 0.0]])
        rows = chunk.x0_of(law, s0)
        single = law.x0(s0[1])
    names = [d.name for d in law.controller_states]
    assert names == ["ph_x", "ph_y", "Vh_x", "Vh_y"]
    assert np.array_equal(rows[:, 6:], [[1.5, -2.0, 0.0, 0.0], [-4.0, 0.5, 0.0, 0.0]])
    assert np.array_equal(rows[:, :6], s0) and single == tuple(rows[1])


def test_an_initial_that_is_no_number_and_no_pose_coordinate_is_refused(tmp_path, root):
    text = (root / "examples" / "bluerov2_current.py").read_text()
    bad = tmp_path / "bad_initial.py"
    bad.write_text(text.replace('initial="x"', 'initial="e"'))
    proc = subprocess.run([sys.executable, "-m", "derivations.derive", "--spec", str(bad), "--out",
                           str(tmp_path / "out")], capture_output=True, text=True, cwd=root, timeout=300,
                          env={**os.environ, "PYTHONPATH": f"{root}:{root / 'src'}:{root / 'examples'}"}, check=False)
    assert proc.returncode != 0 and not (tmp_path / "out").exists()
    assert re.search(r"ph_x: initial 'e' is not a decimal string .* or a pose coordinate \(x, y, psi\)", proc.stderr)


def _in_current(tmp_path, root, law):
    """The tuned scenario with the current alone: no noise, continuous control, no mismatch."""
    text = (root / TUNED).read_text()
    text = re.sub(r"^\[(noise|control)\]\n(?:(?!^\[).*\n?)*", "", text, flags=re.M)
    text = text.replace('law = "current_observer"', f'law = "{law}"')
    path = tmp_path / f"{law}.toml"
    path.write_text(text)
    return path


def test_the_estimate_meets_the_current_the_test_sets(current, tmp_path, root):
    """Current (0.3, -0.1) m/s (not the tuned 0.2, 0), from the scenario's start 3 m away, run to
    t = 60 s (e_stop 1e-9): within 5 cm of the target, and V_hat = V_c to 1e-3 m/s."""
    with paths.using(current):
        scn = scenario.load(_in_current(tmp_path, root, "current_observer"),
                            overrides=["current_x=0.3", "current_y=-0.1", "e_stop=1e-9"])
        samples, metrics = truth.run(scn)
    assert metrics["status"] == 0 and abs(samples[-1, 0] - 60.0) < 1e-9, metrics
    assert np.hypot(*samples[-1, 1:3]) < 0.05, samples[-1]
    vh = samples[-1, 9:11]
    assert np.abs(vh - (0.3, -0.1)).max() < 1e-3, vh


# make campaign's mismatch draw 91 (seed 1): the observer that cancelled the damping at nu ran away
# there (v = 1.3e13 m/s at t = 2.1 s, status underflow): the water's sway damping is 16 % below the model's
DRAW_91 = {"delta_m": 0.10355106684026404, "delta_I_z": 0.020253405869643793, "delta_m_au": -0.17758970318326234,
           "delta_m_av": 0.07703249391517027, "delta_m_ar": 0.040411102784515235, "delta_d_u": -0.09254877090997807,
           "delta_d_v": 0.11396092298545697, "delta_d_r": -0.15760247221119206, "delta_d_uu": -0.07035147142856579,
           "delta_d_vv": -0.15666557003201553, "delta_d_rr": -0.07649250531286454}
START_91 = (-0.6734988891686938, -5.32399293188458, 0.6595639713359773)


@pytest.mark.parametrize("deltas", [DRAW_91, {k: -0.2 for k in DRAW_91 if k.startswith("delta_d")}],
                         ids=["draw-91", "every-damping-20-percent-low"])
def test_a_damping_below_the_models_does_not_run_away(current, tmp_path, root, deltas):
    """The damping is cancelled at alpha (derivations/damping.py): with the water's damping below the
    model's, from 5.4 m at rest, no current, the vehicle arrives and stays within 5 cm over the last
    10 s of 60 s (e_stop 1e-9 so the run goes on)."""
    x, y, psi = START_91
    theta = math.atan2(-y, -x)
    phi = (psi - theta + math.pi) % (2 * math.pi) - math.pi
    with paths.using(current):
        overrides = ["current_x=0", "current_y=0", "e_stop=1e-9", f"e0={math.hypot(x, y)!r}", f"theta0={theta!r}",
                     f"phi0={phi!r}", *(f"{k}={v!r}" for k, v in deltas.items())]
        scn = scenario.load(_in_current(tmp_path, root, "current_observer"), overrides=overrides)
        samples, metrics = truth.run(scn)
    assert metrics["status"] == 0 and abs(samples[-1, 0] - 60.0) < 1e-9, metrics
    assert np.abs(samples[:, 4:7]).max() < 2.0, "a velocity through the water above 2 m/s"
    last = samples[samples[:, 0] >= 50.0]
    assert np.hypot(last[:, 1], last[:, 2]).max() < 0.05


def test_export_fmu_refuses_the_observer(current, tmp_path):
    from auvpolar.fmu import export
    with paths.using(current):
        scn = scenario.load(_in_current(tmp_path, paths.ROOT, "current_observer"))
        with pytest.raises(export.FmuError, match="start at the vehicle's measured start"):
            export.build("current_observer", "closed-loop", tmp_path / "o.fmu", scn)


def test_the_same_laws_on_the_papers_vehicle_hold(derived_example):
    """examples/yang_current.py builds the observer and integral action for the paper's vehicle in an
    unknown current with current_laws(model), and the observer with its speed bound: every obligation
    of the three holds there too, with its own forces."""
    folder = derived_example("yang_current")
    obs = json.loads((folder / "proofs.json").read_text())["obligations"]
    assert {o["law"] for o in obs} >= {"current_observer", "linear_integral", "bounded_observer"}
    assert [o["id"] for o in obs if o["verdict"] != "holds"] == []
    spec = json.loads((folder / "spec.json").read_text())
    assert {p["name"] for p in spec["model"]["parameters"]} >= {"m_u", "V_cx", "V_cy"}


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _los_axis(x, y, psi_d=0.0):
    """The line of sight's direction from (x, y) to the target, or its opposite, whichever is
    nearer psi_d: the heading los_observer's schedule follows far from the target."""
    bearing = np.arctan2(-y, -x) - psi_d
    return (bearing + np.pi / 2) % np.pi - np.pi / 2 + psi_d


@pytest.mark.parametrize("law", ["los_observer", "current_observer"])
def test_the_los_observer_heads_along_the_line_of_sight_far_away(current, tmp_path, root, law):
    """From 9 m at rest, bearing 135 deg (the line of sight 45 deg off psi_d = 0), in the current
    (0.3, -0.1) m/s alone, while e > 3 m after t = 4 s: los_observer's heading is within 0.1 rad of
    its schedule's angle, angle(h), h = (a^2/rho_h^2 + kappa_h, a b/rho_h^2), a and b the position
    along and across d = (1, 0), computed here from the positions with the scenario's gains (0.061 rad
    measured on 25 Dec 2026: the reference's lag behind h and the heading error, which decays at k2),
    and so within 0.1 rad more than angle(h)'s own distance from the line of sight's axis (0.17 rad
    on this path) of that axis; the observer's heading stays within 0.1 rad of psi_d. Both arrive,
    end within 0.05 rad of psi_d and estimate the current to 1e-3 m/s. (From a bearing near 90 deg
    the path crosses a = 0, where angle(h) turns through psi_d within a metre and the heading lags
    it by more than a radian: docs/bluerov2.md.)"""
    x0, y0 = 9 * math.cos(3 * math.pi / 4), 9 * math.sin(3 * math.pi / 4)
    theta = math.atan2(-y0, -x0)
    phi = (0.0 - theta + math.pi) % (2 * math.pi) - math.pi
    with paths.using(current):
        scn = scenario.load(_in_current(tmp_path, root, law),
                            overrides=["current_x=0.3", "current_y=-0.1", "e_stop=1e-9", "e0=9",
                                       f"theta0={theta!r}", f"phi0={phi!r}"])
        samples, metrics = truth.run(scn)
    assert metrics["status"] == 0 and abs(samples[-1, 0] - 60.0) < 1e-9, metrics
    t, x, y, psi = samples[:, 0], samples[:, 1], samples[:, 2], samples[:, 3]
    e = np.hypot(x, y)
    assert abs(x[0] - x0) < 1e-9 and abs(y[0] - y0) < 1e-9
    far = (t >= 4.0) & (e > 3.0)
    assert far.sum() > 100, "the far approach is too short to judge"
    wrap = _wrap(psi)
    if law == "los_observer":
        kappa, rho = scn.gains["kappa_h"], scn.gains["rho_h"]
        schedule = np.arctan2(x * y / rho**2, x**2 / rho**2 + kappa)    # angle(h), d = (1, 0)
        lag = np.abs(_wrap(psi - schedule)[far]).max()
        assert lag < 0.1, lag
        spread = np.abs(_wrap(schedule - _los_axis(x, y))[far]).max()
        off = np.abs(_wrap(psi - _los_axis(x, y))[far]).max()
        assert spread < 0.2 and off < spread + 0.1, (spread, off)
    else:
        assert np.abs(wrap[far]).max() < 0.1
    assert e[-1] < 0.05 and abs(wrap[-1]) < 0.05, (e[-1], wrap[-1])
    vh = samples[-1, 9:11]
    assert np.abs(vh - (0.3, -0.1)).max() < 1e-3, vh


def _los_tau(current, s, delta, psi_d=0.0):
    """los_observer's tau at state s, the observer on the vehicle, no current estimate, heading
    reference delta, at the tuned scenario's gains."""
    from auvpolar import clib
    with paths.using(current):
        lib, reg = clib.load(), registry.load(current)
        spec = reg.law("los_observer")
        p = np.array([d.default for d in reg.params], dtype=float)
        gains = scenario.load(Path(__file__).resolve().parents[1] / LOS_TUNED).gains
        k = np.array([gains[g.name] for g in spec.gains], dtype=float)
        xc = np.array([s[0], s[1], 0.0, 0.0, delta])
        assert spec.xc_names == ("ph_x", "ph_y", "Vh_x", "Vh_y", "delta_h")
        rc, tau = lib.tau("los_observer", np.asarray(s, float), p, k, {"psi_d": psi_d}, xc=xc)
        assert rc == clib.status()["OK"]
    return tau


def test_the_los_heading_error_is_wrapped(current):
    """The heading asked is psi_d + delta_h, and its error wrap(eps - delta_h) lies in (-pi, pi]: tau is
    the same with delta_h + 2 pi for delta_h (every other use of delta_h, in its rate, is through sin
    and cos), at random states; an unwrapped eps - delta_h would change by 2 pi k2 in alpha_r."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        s = np.concatenate([rng.uniform(-5, 5, 2), rng.uniform(-np.pi, np.pi, 1), rng.uniform(-0.5, 0.5, 3)])
        delta = rng.uniform(-1.5, 1.5)
        a, b = _los_tau(current, s, delta), _los_tau(current, s, delta + 2 * np.pi)
        assert np.allclose(a, b, rtol=1e-9, atol=1e-9), (s, delta, a, b)


@pytest.mark.parametrize("eps, delta", [(-math.pi + 0.1, 0.5), (math.pi - 0.1, -0.5)])
def test_the_los_observer_turns_the_short_way_to_its_heading_reference(current, eps, delta):
    """At the target, at rest, heading psi = psi_d + eps near psi_d + pi and the reference psi_d + delta:
    the short turn to it is of pi - 0.4 rad through +-pi, in eps's direction (decreasing psi from
    -pi + 0.1 to 0.5, increasing it from pi - 0.1 to -0.5), the long one of pi + 0.4 against it. At rest
    the yaw force has alpha_r's sign (tau_r = k5 alpha_r + d_rr |alpha_r| alpha_r + ..., nu = 0), and
    alpha_r = -k2 wrap(eps - delta) + delta_dot, wrap(eps - delta) = -sign(eps) (pi - 0.4), with
    |delta_dot| = k_h kappa_h |sin delta| < 0.01 here: tau_r has eps's sign. Unwrapped,
    eps - delta = sign(eps) (pi + 0.4) would push the long way."""
    tau = _los_tau(current, [0.0, 0.0, eps, 0.0, 0.0, 0.0], delta)
    assert np.sign(tau[2]) == np.sign(eps), tau


def test_tau_without_xc_starts_the_observer_at_the_vehicle(current):
    """clib.tau with xc=None puts the observer's position at the state's x, y (initial="x", "y"), as
    registry.x0 does: the forces equal those with that xc given, not those with x_c = 0."""
    from auvpolar import clib
    with paths.using(current):
        lib = clib.load()
        reg = registry.load(current)
        spec = reg.law("current_observer")
        p = np.array([d.default for d in reg.params], dtype=float)
        k = np.array([g.default for g in spec.gains], dtype=float)
        s = np.array([3.0, -2.0, 0.4, 0.1, 0.05, -0.02])
        rc, tau = lib.tau("current_observer", s, p, k, {"psi_d": 0.0})
        xc = np.array(spec.x0(s))[6:]
        assert xc[0] == 3.0 and xc[1] == -2.0
        rc_x, tau_x = lib.tau("current_observer", s, p, k, {"psi_d": 0.0}, xc=xc)
        rc_0, tau_0 = lib.tau("current_observer", s, p, k, {"psi_d": 0.0}, xc=np.zeros_like(xc))
        ok = clib.status()["OK"]
    assert rc == rc_x == rc_0 == ok
    assert np.array_equal(tau, tau_x) and not np.allclose(tau, tau_0)
