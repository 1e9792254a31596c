"""auvpolar.control for laws with controller states: the controller is a dynamic python-control system
whose states are the law's x_c, the closed loop runs on x = (s, x_c), and a parameter the controller
cannot read (an unknown current) is the plant's alone. Against scipy on the generated closed loop,
a hand-written characteristic polynomial of the PID loop and finite differences of closed_loop_pid."""
import math

import casadi
import numpy as np
import pytest
from scipy.integrate import solve_ivp

ct = pytest.importorskip("control", reason="needs the control extra: pip install 'auvpolar[control]'")

from auvpolar import control as ac  # noqa: E402
from auvpolar import registry  # noqa: E402

T_FINAL = 20.0
STATES = ("x", "y", "psi", "u", "v", "r")
XC = {"current_estimate": ("Vh_x", "Vh_y"), "pid": ("xi_x", "xi_y", "xi_psi")}
AXES = ("u", "v", "r")


@pytest.fixture(scope="module")
def folders(derived_example):
    return {"current_estimate": derived_example("adaptive_current"), "pid": derived_example("pid")}


def _casadi(folder, name):
    return casadi.Function.load(str(folder / "casadi" / f"{name}.casadi"))


def _pk(law, folder, params=None):
    """(p, k) in the registry's order at the scenario's defaults (Section 4), `params` replacing some."""
    values = {**ac.scenario_params(law, generated=folder), **(params or {})}
    reg = registry.load(folder)
    return ([values[n] for n in reg.param_names], [values[n] for n in reg.law(law).gain_names])


@pytest.mark.parametrize("law", list(XC))
def test_the_closed_loop_runs_on_s_and_the_controller_states(law, folders):
    folder = folders[law]
    ctrl = ac.controller(law, generated=folder)
    assert ctrl.state_labels == list(XC[law]) and ctrl.nstates == len(XC[law])
    assert ctrl.input_labels == [*STATES, "psi_d"] and ctrl.output_labels == ["tau_u", "tau_v", "tau_r"]
    loop = ac.closed_loop(law, generated=folder)
    assert loop.state_labels == [f"plant_{n}" for n in STATES] + [f"controller_{n}" for n in XC[law]]
    x0 = ac.initial_state(generated=folder, law=law)
    assert np.array_equal(x0[:6], ac.initial_state(generated=folder)) and np.array_equal(x0[6:], np.zeros(len(XC[law])))
    units = ac.units(law, generated=folder)
    assert [units[n] for n in XC[law]] == (["m/s", "m/s"] if law != "pid" else ["m s", "m s", "rad s"])


@pytest.mark.parametrize("law", list(XC))
def test_response_agrees_with_scipy_on_the_generated_closed_loop(law, folders):
    """input_output_response of the interconnection (DOP853, rtol 1e-11) vs scipy's DOP853 (rtol 1e-12) on
    the generated closed_loop_<law>(x, p, k, psi_d), from Section 4's start (the PID saturates its
    thrust box there: 338 N asked of 100). The reference is at 1e-12, not 1e-10: the saturation's kinks
    (Abs) cost DOP853 accuracy, and at rtol 1e-10 the PID reference is itself 5e-6 m off (against rtol 1e-13)."""
    folder = folders[law]
    x0 = ac.initial_state(generated=folder, law=law)
    t = np.linspace(0.0, T_FINAL, 201)
    resp = ct.input_output_response(ac.closed_loop(law, generated=folder), t, inputs=0.0, initial_state=x0,
                                    solve_ivp_method="DOP853", solve_ivp_kwargs=dict(rtol=1e-11, atol=1e-11))
    f = _casadi(folder, f"closed_loop_{law}")
    p, k = _pk(law, folder)
    ref = solve_ivp(lambda _, x: np.array(f(x, p, k, 0.0)).ravel(), (0.0, T_FINAL), x0, method="DOP853",
                    t_eval=t, rtol=1e-12, atol=1e-12)
    assert ref.success
    assert resp.states.shape == (6 + len(XC[law]), len(t))
    assert np.max(np.abs(resp.states - ref.y)) < 1e-6
    assert np.max(np.abs(resp.outputs - ref.y[:6])) < 1e-6
    assert np.hypot(*ref.y[:2, -1]) < 0.05 * np.hypot(*x0[:2])       # the vehicle went to the target
    assert np.max(np.abs(ref.y[6:, -1])) > 1e-3                      # and the controller states moved


def test_the_controller_takes_no_unknown_parameter(folders):
    folder = folders["current_estimate"]
    assert registry.load(folder).unknown_param_names == ("V_cx", "V_cy")
    ctrl = ac.controller("current_estimate", generated=folder)
    assert not {"V_cx", "V_cy"} & set(ctrl.params)
    assert {"m_u", "d_r", "k1", "lambda_z", "gamma_c"} <= set(ctrl.params)
    assert {"V_cx", "V_cy"} <= set(ac.plant(generated=folder).params)   # the plant runs at them
    assert ac.closed_loop("current_estimate", generated=folder).params["V_cx"] == 0.2


def test_an_unknown_in_the_controllers_p_leaves_tau_and_its_rates_unchanged(folders):
    """tau_<law> and xc_dot_<law> take the full p: any value of V_cx, V_cy there (NaN too, what the
    controller system passes) gives the same numbers, at random states, estimates and headings."""
    folder = folders["current_estimate"]
    reg = registry.load(folder)
    at = [reg.param_names.index(n) for n in ("V_cx", "V_cy")]
    tau, xc_dot = _casadi(folder, "tau_current_estimate"), _casadi(folder, "xc_dot_current_estimate")
    p, k = _pk("current_estimate", folder)
    rng = np.random.default_rng(22)
    ctrl = ac.controller("current_estimate", generated=folder)
    for _ in range(20):
        s, xc, psi_d = rng.normal(0.0, 3.0, 6), rng.normal(0.0, 0.5, 2), rng.uniform(-math.pi, math.pi)
        base = [np.array(fn(s, xc, p, k, psi_d)).ravel() for fn in (tau, xc_dot)]
        for vc in ((0.0, 0.0), (1.5, -2.0), (-40.0, 7.0), (math.nan, math.nan)):
            q = list(p)
            for i, v in zip(at, vc, strict=True):
                q[i] = v
            for fn, want in zip((tau, xc_dot), base, strict=True):
                assert np.array_equal(np.array(fn(s, xc, q, k, psi_d)).ravel(), want)
        u = np.concatenate([s, [psi_d]])
        assert np.array_equal(ctrl._out(0.0, xc, u), base[0]) and np.array_equal(ctrl._rhs(0.0, xc, u), base[1])
    # the plant reads them: the same state under another current moves otherwise
    pl, s = ac.plant(generated=folder), np.array([1.0, 2.0, 0.3, 0.5, -0.2, 0.1])
    pl._update_params({"V_cx": 0.5})
    moved = pl._rhs(0.0, s, np.zeros(3))
    pl._update_params({})
    assert not np.allclose(moved, pl._rhs(0.0, s, np.zeros(3)))


def _pid_gains(folder, params=None):
    values = {**ac.scenario_params("pid", generated=folder), **(params or {})}
    return values


def _hand_charpoly(values):
    """The PID loop at the target, by hand: at psi = 0 (R = I) inside the thrust box the anti-windup
    term is zero and per axis j (eta_j, nu_j, xi_j) obeys eta_dot = nu, M_j nu_dot = -K_p eta - K_d nu
    - K_i xi - d_j nu (Coriolis and any quadratic damping are second order at rest), xi_dot = eta:
    M_j l^3 + (K_d + d_j) l^2 + K_p l + K_i. The three, monic (the loop's polynomial is their product)."""
    return [np.array([m, values[f"kd_{a}"] + d, values[f"kp_{a}"], values[f"ki_{a}"]]) / m
            for a in AXES for m, d in [(values[f"m_{a}"], values[f"d_{a}"])]]


def _fd_jacobian(f, x, p, k, h=1e-6):
    cols = []
    for i in range(len(x)):
        dx = np.zeros(len(x))
        dx[i] = h
        cols.append((np.array(f(x + dx, p, k, 0.0)).ravel() - np.array(f(x - dx, p, k, 0.0)).ravel()) / (2 * h))
    return np.array(cols).T


OTHER = {"kp_u": 2.0, "kd_u": 4.0, "ki_u": 0.5, "kp_v": 6.0, "kd_v": 3.0, "ki_v": 1.0, "kp_r": 0.5, "kd_r": 0.2,
         "ki_r": 0.05}


@pytest.mark.parametrize("gains", [None, OTHER], ids=["pole-placement", "other-gains"])
def test_linearized_pid_loop_is_stable_with_the_hand_eigenvalues(gains, folders):
    folder = folders["pid"]
    loop = ac.closed_loop("pid", generated=folder)
    lin = ct.linearize(loop, xeq=np.zeros(9), ueq=0.0, params=gains, copy_names=True)
    assert lin.nstates == 9 and lin.state_labels == loop.state_labels
    got = np.linalg.eigvals(lin.A)
    assert np.all(got.real < 0)
    # python-control's A against central differences of the generated closed_loop_pid (x = (s, xi))
    p, k = _pk("pid", folder, gains)
    fd = _fd_jacobian(_casadi(folder, "closed_loop_pid"), np.zeros(9), p, k)
    assert np.max(np.abs(lin.A - fd)) < 1e-5 * np.max(np.abs(fd))
    # and the hand-written characteristic polynomial: its coefficients (well conditioned in A), and
    # its roots (a triple root per axis at the pole placement's -1 1/s moves as the cube root of the
    # finite-difference error of linearize, so there to 1e-2; distinct roots to 1e-4)
    axes = _hand_charpoly(_pid_gains(folder, gains))
    want_poly = np.polymul(np.polymul(axes[0], axes[1]), axes[2])
    assert np.max(np.abs(np.poly(lin.A) - want_poly)) < 1e-5 * np.max(np.abs(want_poly))
    want = np.sort_complex(np.concatenate([np.roots(c) for c in axes]))
    got = np.sort_complex(got)
    if gains is None:        # the pole placement: each axis (l + 1)^3
        assert all(np.allclose(c, [1.0, 3.0, 3.0, 1.0], rtol=1e-12, atol=0) for c in axes)
        assert np.max(np.abs(got + 1.0)) < 1e-2
    else:
        assert np.max(np.abs(got - want)) < 1e-4 * np.max(np.abs(want))
