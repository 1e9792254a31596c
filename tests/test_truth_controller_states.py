"""The truth plant steps a law's controller states x_c (the controller's memory) with the plant.

- examples/pid.py's PID (3 states) sampled at f_c = 10 Hz, no noise, no current: the truth C
  against a reference written here: SciPy's DOP853 (rtol 1e-12) of the paper's model between the
  samples with tau held, and the controller's update in numpy from the CasADi tau_pid and
  xc_dot_pid at the sample (tau_k = tau(y_k, x_c,k), x_c,k+1 = x_c,k + T_c xc_dot(y_k, x_c,k));
- continuous control with nothing else set: the truth run is the ideal C run (RK4 at the same dt);
- examples/integral_backstepping.py on the truth plant in a current (0.2, -0.1) m/s ([current]
  alone): integral_action's e falls below 1e-6 m by t = 80 s with k_i xi -> V_c; without_integral
  keeps its 0.337 m offset; the simulate command's CSV carries the xi columns;
- a small Dask campaign of pid_bluerov2's pid and of integral_action writes its Parquet;
- a non-finite controller-state entry of x0 is refused with its status, and the C builds strictly.
"""
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest
from oracles import check
from scipy.integrate import solve_ivp

from auvpolar import clib, paths, scenario, truth

pytestmark = pytest.mark.slow      # derivations of three examples, their C built (tests/slow_tests.py)

X0_PID = np.array([-3.0, 2.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])   # s0, then xi = 0
T_C = 0.1         # s: f_c = 10 Hz
DT = 1e-3


@pytest.fixture(scope="module")
def pid(derived_example):
    return derived_example("pid")


@pytest.fixture(scope="module")
def integral(derived_example):
    return derived_example("integral_backstepping")


def _defaults(lib, law):
    spec = lib.law(law)
    return spec, [d.default for d in lib.reg.params], [g.default for g in spec.gains], [i.default for i in spec.inputs]


def _paper_rhs(s, tau, p):
    """The paper's model, Eq. (1)-(2), by hand: eta_dot = R(psi) nu and the 3-DOF kinetics."""
    _, _, psi, u, v, r = s
    m_u, m_v, m_r, d_u, d_v, d_r = p
    c, sn = np.cos(psi), np.sin(psi)
    return np.array([u * c - v * sn, u * sn + v * c, r,
                     (tau[0] + m_v * v * r - d_u * u) / m_u,
                     (tau[1] - m_u * u * r - d_v * v) / m_v,
                     (tau[2] + (m_u - m_v) * u * v - d_r * r) / m_r])


def test_the_pid_builds_strictly_and_runs_on_the_truth_plant(pid, tmp_path):
    """The truth C of a spec whose only law carries controller states builds with the strict flags
    (gcc), and its status list has no controller-state refusal any more."""
    _, stderr = check.compile_c(pid, "gcc", tmp_path)
    assert stderr == ""
    names = {st["name"] for st in check.c_registry(pid)["status"]}
    assert not any("CONTROLLER_STATES" in n for n in names)


@pytest.mark.parametrize("method", ["rk4", "dop853", "dopri5"])
def test_sampled_pid_is_the_hand_written_sampled_controller(pid, method):
    """f_c = 10 Hz, no noise, no current, no limits: every 0.1 s sample of x = (s, xi) against the
    reference (the plant by DOP853 between samples with tau held; the controller's update by hand), for
    the truth plant's RK4 at dt and its adaptive pairs between the samples."""
    with paths.using(pid):
        tl = truth.lib()
        spec, p, k, inputs = _defaults(tl.lib, "pid")
        assert tl.lib.reg.law("pid").xc_names == ("xi_x", "xi_y", "xi_psi")
        cond = truth.Conditions.from_settings({"f_c": 1 / T_C})
        samples, controls, res, met = tl.simulate("pid", X0_PID, p_nominal=p, k=k, inputs=inputs, conditions=cond,
                                                  p_truth=p, t_final=20.0, dt=DT, e_stop=0.0, sample_dt=T_C,
                                                  check_every=0, method=method, atol=1e-11)   # e_stop 0: atol given
    assert res.status == 0 and samples.shape == (201, 10) and met["n_updates"] == 200
    tau_f = ca.Function.load(str(pid / "casadi" / "tau_pid.casadi"))
    xc_dot_f = ca.Function.load(str(pid / "casadi" / "xc_dot_pid.casadi"))
    plant = ca.Function.load(str(pid / "casadi" / "plant.casadi"))
    rng = np.random.default_rng(5)          # the hand-written plant is the spec's (a guard on the reference)
    for _ in range(5):
        s, tau = rng.normal(size=6), rng.normal(size=3) * 10
        assert np.allclose(np.array(plant(s, tau, p)).ravel(), _paper_rhs(s, tau, p), rtol=1e-13, atol=1e-13)
    s, xc = X0_PID[:6].copy(), X0_PID[6:].copy()
    worst = peak = 0.0
    for j in range(200):
        tau = np.array(tau_f(s, xc, p, k, *inputs)).ravel()          # at the sample y_k = s_k (no noise)
        xc = xc + T_C * np.array(xc_dot_f(s, xc, p, k, *inputs)).ravel()   # forward Euler at T_c
        ref = solve_ivp(lambda _, z, tau=tau: _paper_rhs(z, tau, p), (j * T_C, (j + 1) * T_C), s,
                        method="DOP853", rtol=1e-12, atol=1e-13)
        assert ref.success
        s = ref.y[:, -1]
        assert abs(samples[j + 1, 0] - (j + 1) * T_C) < 1e-12
        assert np.abs(controls[j + 1, 1:4] - tau).max() < 1e-8      # tau_k applied over the period
        worst = max(worst, np.abs(samples[j + 1, 1:] - np.concatenate([s, xc])).max())
        peak = max(peak, np.abs(xc).max())
    print(f"sampled pid, {method}: worst |x_C - x_ref| = {worst:.3g}, peak |xi| = {peak:.3g}")
    assert worst < 1e-8, worst
    assert peak > 0.1          # the integral did act


# the truth loop against the ideal C at the same method: RK4 at the same dt differs only in CasADi's operation
# order; DOP853 (the truth plant's own stepper against the ideal's inline one, each at rtol 1e-12) by the two
# runs' errors, measured 1.0e-12
CONTINUOUS_TOL = {"rk4": 1e-10, "dop853": 1e-9}


@pytest.mark.parametrize("method", sorted(CONTINUOUS_TOL))
def test_continuous_pid_is_the_ideal_c_run(pid, method):
    """f_c = 0 and nothing else set: the truth loop on x = (s, x_c) is the ideal C's run at the same method."""
    tol = dict(rtol=1e-12, atol=1e-12) if method != "rk4" else {}
    with paths.using(pid):
        tl = truth.lib()
        lib = clib.load()
        _, p, k, inputs = _defaults(lib, "pid")
        samples, _, res, _ = tl.simulate("pid", X0_PID, p_nominal=p, k=k, inputs=inputs,
                                         conditions=truth.Conditions.ideal(), p_truth=p, t_final=20.0, dt=DT,
                                         e_stop=0.0, sample_dt=0.1, check_every=10, method=method, **tol)
        ideal = lib.simulate("pid", X0_PID, p, k, inputs, t_final=20.0, dt=DT, e_stop=0.0, sample_dt=0.1,
                             check_every=10, method=method, **tol)
    assert res.status == 0 and ideal.status == 0
    assert ideal.samples.shape == samples.shape == (201, 10)
    err = np.abs(ideal.samples - samples).max()
    print(f"continuous pid, {method}: truth - ideal C = {err:.3g}")
    assert err < CONTINUOUS_TOL[method], err
    assert np.abs(samples[:, 7:]).max() > 0.1          # xi moved and was compared


def _integral_scenario(tmp_path, law, current=True):
    text = (f'name = "integral-truth"\ndescription = "1 m off, at rest, in a current"\n\n[initial]\nx0 = 1.0\n'
            f'y0 = 0.0\npsi0 = 0.0\nu0 = 0.0\nv0 = 0.0\nr0 = 0.0\n\n[run]\nlaw = "{law}"\nt_final = 80.0\n'
            f'e_stop = 1e-12\nsample_dt = 0.5\n')
    if current:
        text += "\n[current]\ncurrent_x = 0.2\ncurrent_y = -0.1\n"
    path = tmp_path / f"{law}.toml"
    path.write_text(text)
    return path


def test_integral_action_meets_the_truth_current(integral, tmp_path, root):
    """[current] (0.2, -0.1) m/s alone (the model's own V_cx, V_cy play no part on the truth plant):
    integral_action arrives with k_i xi = V_c; without_integral stalls at its offset; the CSV of
    `auvpolar simulate` carries xi_x, xi_y."""
    with paths.using(integral):
        scn = scenario.load(_integral_scenario(tmp_path, "integral_action"), overrides=["V_cx=0", "V_cy=0"])
        assert not scn.truth_ideal
        samples, metrics = truth.run(scn)
        k_i = scn.gains["k_i"]
        plain, plain_m = truth.run(scenario.load(_integral_scenario(tmp_path, "without_integral"),
                                                 overrides=["V_cx=0", "V_cy=0"]))
    assert samples.shape[1] == 1 + 6 + 2 and metrics["status"] == 0
    e80 = np.hypot(*samples[-1, 1:3])
    assert abs(samples[-1, 0] - 80.0) < 1e-12 and e80 < 1e-6, e80
    estimate = k_i * samples[-1, 7:9]
    assert np.abs(estimate - (0.2, -0.1)).max() < 1e-6, estimate
    assert abs(plain_m["e_end"] - 0.3369676) < 1e-6, plain_m["e_end"]
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "auvpolar", "simulate", "--generated", str(integral), "--scenario",
                           str(_integral_scenario(tmp_path, "integral_action")), "--set", "t_final=5", "--out",
                           str(out), "--no-progress"], capture_output=True, text=True, cwd=root, timeout=300,
                          check=False)
    assert proc.returncode == 0, (proc.stdout, proc.stderr)
    data = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    assert "xi_x" in data.dtype.names and "xi_y" in data.dtype.names
    assert np.all(np.isfinite(data["xi_x"])) and np.abs(data["xi_x"][-1]) > 0


def test_a_non_finite_controller_state_is_refused(pid):
    with paths.using(pid):
        tl = truth.lib()
        lib = tl.lib
        _, p, k, inputs = _defaults(lib, "pid")
        bad_code = lib.codes["ERR_NONFINITE_INPUT"]
        for i in (6, 8):
            x0 = X0_PID.copy()
            x0[i] = np.nan
            with pytest.raises(ValueError, match=rf"status {bad_code}\)"):
                tl.simulate("pid", x0, p_nominal=p, k=k, inputs=inputs, conditions=truth.Conditions.ideal(),
                            p_truth=p, t_final=1.0, dt=DT, e_stop=0.0, sample_dt=0.1)
            with pytest.raises(ValueError, match=rf"status {bad_code}\)"):
                truth.run_batch("pid", np.array([X0_PID, x0]), p_nominal=p, k=k, inputs=inputs,
                                conditions=truth.Conditions.ideal(), p_truth=np.array([p, p]), seed=0,
                                index=np.arange(2, dtype=np.uint64), t_final=1.0, dt=DT, e_stop=0.0)
        with pytest.raises(ValueError, match=r"\(N, 9\) array \(the states, then the pid law's controller states\)"):
            truth.run_batch("pid", np.array([X0_PID[:6]]), p_nominal=p, k=k, inputs=inputs,
                            conditions=truth.Conditions.ideal(), p_truth=np.array([p]), seed=0,
                            index=np.arange(1, dtype=np.uint64), t_final=1.0, dt=DT, e_stop=0.0)
        # the batch is the single run, controller states included in the metrics' trajectory
        one = tl.simulate("pid", X0_PID, p_nominal=p, k=k, inputs=inputs, conditions=truth.Conditions.from_settings(
            {"f_c": 10}), p_truth=p, t_final=2.0, dt=DT, e_stop=0.0, sample_dt=0.1)[3]
        many = truth.run_batch("pid", np.array([X0_PID] * 2), p_nominal=p, k=k, inputs=inputs,
                               conditions=truth.Conditions.from_settings({"f_c": 10}), p_truth=np.array([p, p]),
                               seed=0, index=np.zeros(2, dtype=np.uint64), t_final=2.0, dt=DT, e_stop=0.0)
    assert all(many["e_end"] == one["e_end"])


def _campaign(root, gen, scn, law, conditions, out, vary):
    argv = [sys.executable, "-m", "auvpolar", "campaign", "--generated", str(gen), "--scenario", str(scn),
            "--law", law, "--samples", "8", "--vary", vary, "--seed", "1", "--conditions", conditions,
            "--workers", "1", "--out", str(out), "--no-plots", "--no-progress"]
    proc = subprocess.run(argv, capture_output=True, text=True, cwd=root, timeout=600, check=False)
    assert proc.returncode == 0, (proc.stdout, proc.stderr)
    pq = pytest.importorskip("pyarrow.parquet")
    return {f.name.split("__")[1]: pq.read_table(f).to_pandas() for f in sorted((out / "chunks").glob("*.parquet"))}


def test_small_campaigns_of_laws_with_controller_states(derived_example, integral, tmp_path, root):
    """8 draws, 20 s, on real Dask: pid_bluerov2's pid at the truth plant's thrust box (its own
    saturation is that box) and integral_action in the current; the rows' success counts."""
    pytest.importorskip("distributed")
    rov = derived_example("pid_bluerov2")
    scn = tmp_path / "rov.toml"
    scn.write_text('name = "pid-rov"\ndescription = "3 m off, at rest"\n\n[initial]\nx0 = 3.0\ny0 = -1.0\n'
                   'psi0 = 0.5\nu0 = 0.0\nv0 = 0.0\nr0 = 0.0\n\n[run]\nlaw = "pid"\nt_final = 20.0\ne_stop = 1e-2\n\n'
                   '[plant]\ntau_u_max = 28.284271247461902\ntau_v_max = 28.284271247461902\n'
                   'tau_r_max = 7.551900423072327\n')
    rows = _campaign(root, rov, scn, "pid", "ideal,saturation", tmp_path / "rov", "x0=uniform:1:3")
    assert set(rows) == {"ideal", "saturation"} and all(len(t) == 8 for t in rows.values())
    counts = {c: int((t["status"] == "ok").sum()) for c, t in rows.items()}
    arrived = {c: int(t["arrived"].sum()) for c, t in rows.items()}
    print("pid_bluerov2 pid: ok", counts, "arrived", arrived)
    assert counts == {"ideal": 8, "saturation": 8}
    scn_i = _integral_scenario(tmp_path, "integral_action")
    text = scn_i.read_text().replace("t_final = 80.0", "t_final = 20.0")
    scn_i.write_text(text)
    rows_i = _campaign(root, integral, scn_i, "integral_action", "ideal,current", tmp_path / "int", "x0=uniform:0.5:2")
    counts_i = {c: int((t["status"] == "ok").sum()) for c, t in rows_i.items()}
    print("integral_action: ok", counts_i, "median e_end", {c: float(t["e_end"].median()) for c, t in rows_i.items()})
    assert counts_i == {"ideal": 8, "current": 8}
    assert (rows_i["current"]["e_end"] < 0.2).all()      # the integral meets the current (without: 0.337 m)
