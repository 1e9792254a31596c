"""Controller states, unknown parameters and explicit laws (the spec API's real controllers): the
verdicts of the three example specs against hand derivations written here, V-dot along the true
closed loop by finite differences of the generated V, the runs on the casadi backend, and the
refusals of bad specs."""
import csv
import json
import subprocess
import sys

import casadi
import numpy as np
import pytest
import sympy as sp

from derivations.spec import SpecError
from derivations.validate import validate

# the spec's defaults: the current the controller does not know, and the gains
V_C = np.array([0.2, -0.1])
K1, K2, K3, K4, K5, LAM, GAMMA, K_I = 1.0, 1.0, 3.0, 2.0, 1.0, 1.0, 0.5, 0.25
MASS = np.array([1.1274, 1.8902, 0.1278])       # Section 4's m_u, m_v, m_r


def _proofs(folder):
    return {ob["id"]: ob for ob in json.loads((folder / "proofs.json").read_text())["obligations"]}


def _load(folder, name):
    return casadi.Function.load(str(folder / "casadi" / f"{name}.casadi"))


def _rot(psi):
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _p(folder):
    """The plant's parameter vector at the spec's defaults, in spec.json's order."""
    reg = json.loads((folder / "spec.json").read_text())
    return np.array([float(d["default"]) for d in reg["model"]["parameters"]])


def _gains(folder, law):
    reg = json.loads((folder / "spec.json").read_text())
    return np.array([float(g["default"]) for g in next(x for x in reg["laws"] if x["id"] == law)["gains"]])


def _vdot_by_differences(folder, law, x, h=1e-6):
    """dV/dt along the closed loop at x: V at x +- h f(x), centred (independent of the derived V-dot)."""
    f, lyap = _load(folder, f"closed_loop_{law}"), _load(folder, f"lyapunov_{law}")
    args = (_p(folder), _gains(folder, law), 0.0)      # psi_d = 0
    fx = np.array(f(x, *args)).ravel()
    v = lambda y: float(lyap(y, *args)[0])
    return (v(x + h * fx) - v(x - h * fx)) / (2 * h)


@pytest.fixture(scope="module")
def adaptive(derived_example):
    return derived_example("adaptive_current")


@pytest.fixture(scope="module")
def integral(derived_example):
    return derived_example("integral_backstepping")


@pytest.fixture(scope="module")
def pid(derived_example):
    return derived_example("pid")


def test_the_current_estimate_is_proved_against_the_current_it_cannot_see(adaptive):
    obs = _proofs(adaptive)
    for stem in ("known-only", "vdot-target", "v2dot-nonpositive", "error-dynamics", "states-at-rest"):
        assert obs[f"{stem}-current_estimate"]["verdict"] == "holds", stem
    # V-dot by finite differences of V along the true loop (the plant at V_c = (0.2, -0.1)) against the
    # target written by hand: -k1 |p|^2 - k2 eps^2 - lam z^T K_z z, z = nu - R^T (-K eta - V_c_hat)
    rng = np.random.default_rng(7)
    for _ in range(20):
        x = rng.uniform(-2, 2, 8)       # x, y, psi, u, v, r, Vh_x, Vh_y
        eta = np.array([x[0], x[1], x[2]])
        alpha = _rot(x[2]).T @ (-np.diag([K1, K1, K2]) @ eta - np.array([x[6], x[7], 0.0]))
        z = x[3:6] - alpha
        target = -K1 * (x[0]**2 + x[1]**2) - K2 * x[2]**2 - LAM * (K3 * z[0]**2 + K4 * z[1]**2 + K5 * z[2]**2)
        assert _vdot_by_differences(adaptive, "current_estimate", x) == pytest.approx(target, rel=1e-6, abs=1e-8)


def test_integral_action_is_proved_and_the_textbook_integrator_and_no_integrator_are_not(integral):
    obs = _proofs(integral)
    assert obs["vdot-target-integral_action"]["verdict"] == "holds"
    assert obs["v2dot-nonpositive-integral_action"]["verdict"] == "holds"
    textbook = obs["vdot-target-textbook_integral"]
    assert textbook["verdict"] == "fails"
    assert "reads the unknown V_cx, V_cy" in textbook["note"]
    assert obs["v2dot-nonpositive-textbook_integral"]["verdict"] == "fails"
    assert obs["v2dot-nonpositive-textbook_integral"]["counterexample"]
    without = obs["vdot-target-without_integral"]
    assert without["verdict"] == "fails" and "free of z" in without["note"]
    # the residual's part free of z is p . V_c by hand: V1 = |eta|^2/2 along p_dot = -k1 p + V_c
    names = ("x", "y", "psi", "epsilon_psi", "z_u", "z_v", "z_r", "V_cx", "V_cy", "k1", "k2", "lambda_z")
    syms = {n: sp.Symbol(n, real=True) for n in names}
    residual = sp.sympify(without["residual"]["sympy"], locals=syms)
    at_z0 = residual.xreplace({syms[z]: 0 for z in ("z_u", "z_v", "z_r")})
    hand = syms["x"] * syms["V_cx"] + syms["y"] * syms["V_cy"]
    assert sp.simplify(at_z0 - hand) == 0


def test_every_law_reads_only_what_it_knows(adaptive, integral):
    """The forces and x_c_dot do not change with the unknown current (known-only, here numerically)."""
    for folder, law, n_xc in ((adaptive, "current_estimate", 2), (integral, "integral_action", 2),
                              (integral, "without_integral", 0)):
        tau = _load(folder, f"tau_{law}")
        p, k = _p(folder), _gains(folder, law)
        s = np.array([0.7, -1.2, 0.4, 0.3, -0.2, 0.1])
        xc = (np.array([0.05, 0.3]),) if n_xc else ()
        other = p.copy()
        other[-2:] = [-3.0, 5.0]                  # V_cx, V_cy: the last two parameters
        assert np.array_equal(np.array(tau(s, *xc, p, k, 0.0)), np.array(tau(s, *xc, other, k, 0.0)))


# scenarios of their own (the examples' TOMLs start from Section 4, as tests/test_examples_runtime.py wants)
HOLD = """name = "hold"
description = "1 m off the target, at rest, in the unknown current, to the horizon"
[initial]
x0 = 1.0
y0 = 0.0
psi0 = 0.0
u0 = 0.0
v0 = 0.0
r0 = 0.0
[run]
t_final = 80.0
e_stop = 1e-12
"""
ESTIMATE = """name = "estimate"
description = "(5, -3) m, heading 0.5 rad, at rest, in the unknown current"
[initial]
x0 = 5.0
y0 = -3.0
psi0 = 0.5
u0 = 0.0
v0 = 0.0
r0 = 0.0
[run]
t_final = 60.0
e_stop = 1e-9
"""


def _scenario(tmp_path, text):
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return path


def _run(folder, scenario, law, out):
    proc = subprocess.run([sys.executable, "-m", "auvpolar", "simulate", "--generated", str(folder), "--scenario",
                           str(scenario), "--law", law, "--out", str(out), "--no-progress"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return list(csv.DictReader(open(out / "trajectory.csv")))


def test_integral_action_holds_position_in_the_current_and_no_integrator_keeps_an_offset(integral, tmp_path):
    scenario = _scenario(tmp_path, HOLD)
    rows = _run(integral, scenario, "integral_action", tmp_path / "ia")
    last = rows[-1]
    assert float(last["e"]) < 1e-9
    # at rest over ground the integral is the current: k_i xi = V_c (the equilibrium of xi_dot and p_dot)
    assert K_I * float(last["xi_x"]) == pytest.approx(V_C[0], abs=1e-9)
    assert K_I * float(last["xi_y"]) == pytest.approx(V_C[1], abs=1e-9)
    # and the velocity through the water holds against the current: R nu = -V_c
    ground = _rot(float(last["psi"])) @ np.array([float(last[n]) for n in ("u", "v", "r")])
    assert ground[:2] == pytest.approx(-V_C, abs=1e-9)
    rows = _run(integral, scenario, "without_integral", tmp_path / "wi")
    e = np.array([float(r["e"]) for r in rows])
    t = np.array([float(r["t"]) for r in rows])
    assert rows[-1]["t"] and float(rows[-1]["t"]) == pytest.approx(80.0)
    assert np.ptp(e[t > 60]) < 1e-6 and e[-1] > 0.3          # a steady offset, never the target


def test_the_estimate_converges_to_the_current(adaptive, tmp_path):
    rows = _run(adaptive, _scenario(tmp_path, ESTIMATE), "current_estimate", tmp_path / "ac")
    last = rows[-1]
    assert float(last["e"]) <= 1e-9 + 1e-15
    assert [float(last["Vh_x"]), float(last["Vh_y"])] == pytest.approx(V_C, abs=1e-6)


def test_the_pid_is_locally_stable_where_its_eigenvalues_say(pid):
    ob = _proofs(pid)["linear-stable-pid"]
    assert ob["verdict"] == "holds"
    # eigenvalues of the closed loop's Jacobian at the target by central differences of closed_loop:
    # pole placement put a triple pole at -1 on every axis (M_j s^3 + (K_d + d_j) s^2 + K_p s + K_i = M_j (s+1)^3)
    f = _load(pid, "closed_loop_pid")
    args = (_p(pid), _gains(pid, "pid"), 0.0)
    n, h = 9, 1e-6
    jac = np.column_stack([(np.array(f(h * np.eye(n)[i], *args)) - np.array(f(-h * np.eye(n)[i], *args))).ravel()
                           / (2 * h) for i in range(n)])
    eig = np.linalg.eigvals(jac)
    assert np.allclose(eig.real, -1.0, atol=2e-2) and np.allclose(eig.imag, 0.0, atol=2e-2)


# ---------------------------------------------------------------------------------------- refusals
def _spec(**edit):
    """examples/adaptive_current.py's spec with the law's fields replaced."""
    from dataclasses import replace

    sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[1] / "examples"))
    try:
        import adaptive_current as ac
    finally:
        sys.path.pop(0)
    return replace(ac.SPEC, laws=(replace(ac.ADAPTIVE, **edit),)), ac


def _params():
    from derivations.pipeline import defaults_of
    spec, _ = _spec()
    return defaults_of(spec)[0]


@pytest.mark.parametrize("case", ["shape", "unit", "estimate-of-known", "initial", "lyapunov-on-backstepping"])
def test_a_bad_controller_state_is_a_spec_error_naming_the_field(case):
    spec, ac = _spec()
    edits = {
        "shape": ({"state_dynamics": sp.Matrix([ac.x])}, "state_dynamics: must be a 2x1 Matrix"),
        "unit": ({"state_dynamics": sp.Matrix([ac.x, ac.y])},   # m where m/s^2 is due
                 "state_dynamics[0] (the rate of the controller state Vh_x)"),
        "estimate-of-known": ({"estimates": {ac.MODEL.p[0]: ac.Vh_x}}, "is not an unknown parameter"),
        "initial": ({"states": (replace_initial(ac.ADAPTIVE.states[0], "zero"), ac.ADAPTIVE.states[1])},
                    "initial 'zero' is not a decimal string"),
        "lyapunov-on-backstepping": ({"lyapunov": ac.x**2}, "lyapunov is the whole V of an explicit law"),
    }
    edit, message = edits[case]
    spec, _ = _spec(**edit)
    with pytest.raises(SpecError, match=".*") as err:
        validate(spec, _params())
    assert message in str(err.value), str(err.value)


def replace_initial(state, initial):
    from dataclasses import replace
    return replace(state, initial=initial)


def test_an_explicit_law_refuses_backstepping_fields_and_a_target_without_v(root):
    sys.path.insert(0, str(root / "examples"))
    try:
        import pid
    finally:
        sys.path.pop(0)
    from dataclasses import replace

    from derivations.pipeline import defaults_of
    params = defaults_of(pid.SPEC)[0]
    for edit, message in (({"error_dynamics": sp.zeros(3, 1)}, "has no error_dynamics"),
                          ({"target": -sp.Symbol("x", real=True)**2}, "gives lyapunov and target together")):
        spec = replace(pid.SPEC, laws=(replace(pid.PID, **edit),))
        with pytest.raises(SpecError) as err:
            validate(spec, params)
        assert message in str(err.value)
