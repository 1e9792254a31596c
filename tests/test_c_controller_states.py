"""The generated C runs laws with controller states: x = (s, x_c) through every run function.

examples/adaptive_current.py (current_estimate: an estimate of the current, 2 states) and
examples/integral_backstepping.py (integral_action and textbook_integral with 2 states each, and
without_integral with none) are derived once per session and built strictly (the manifest's flags,
-Werror), then called through clib from a Cartesian start:

- RK4 and every adaptive method agree with an independent reference, scipy's DOP853 at rtol 1e-12
  on the CasADi closed_loop_<law> function, at every sample to TOL (states and x_c);
- the casadi backend (CVODES) and the c backend agree through `auvpolar simulate`;
- current_estimate's estimate converges to the true current (V_cx, V_cy) = (0.2, -0.1), the
  spec's defaults, within 1e-6 by t = 60 s;
- a non-finite x_c is refused with the library's non-finite input code by every call that takes
  it; n_x gives each law's width; simulate_batch gives simulate's end state; the law without
  controller states keeps its width NS.
"""
import ctypes
import json
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest
from conftest import ROOT
from oracles import check
from scipy.integrate import solve_ivp
from toolchains import compilers

from auvpolar import clib, paths
from auvpolar import truth as truth_module

TOL = 1e-6          # m, rad, m/s, rad/s and the controller states' units, at every sample
T_FINAL = 30.0
SAMPLE_DT = 0.5
S0 = (-3.0, 2.0, 0.5, 0.0, 0.0, 0.0)     # x0 y0 psi0 u0 v0 r0: a Cartesian start
CASES = {"adaptive_current": ("current_estimate",),
         "integral_backstepping": ("integral_action", "textbook_integral")}
ADAPTIVE = ("dopri5", "dop853", "rodas4", "auto")


@pytest.fixture(scope="module", params=sorted(CASES))
def built(request, derived_example, tmp_path_factory):
    """(example, generated folder, clib.CLib of its strictly built C, the compiler's stderr)."""
    gen = derived_example(request.param)
    lib_path, stderr = check.compile_c(gen, "gcc", tmp_path_factory.mktemp(request.param))
    with paths.using(gen):
        lib = clib.CLib(lib_path)
    return request.param, gen, lib, stderr


def defaults(lib, law):
    spec = lib.law(law)
    p = [d.default for d in lib.reg.params]
    k = [g.default for g in spec.gains]
    inputs = [i.default for i in spec.inputs]
    return spec, p, k, inputs


def x0_of(spec):
    return np.concatenate([S0, spec.xc0])


def scipy_reference(gen, law, x0, p, k, inputs, times):
    """scipy's DOP853 at rtol 1e-12 of the CasADi closed loop x_dot = f(x), at `times` (n x n_x)."""
    f = ca.Function.load(str(gen / "casadi" / f"closed_loop_{law}.casadi"))
    ref = solve_ivp(lambda _t, y: np.asarray(f(y, p, k, *inputs)).ravel(), (0, times[-1]), x0, method="DOP853",
                    rtol=1e-12, atol=1e-13, t_eval=times)
    assert ref.success
    return ref.y.T


def test_compiles_strict_and_silent(built):
    assert built[3] == ""


@pytest.mark.parametrize("cc", compilers("gcc", "clang"))
@pytest.mark.parametrize("single", [False, True])
def test_compiles_strict_and_silent_under_both_compilers_and_in_float(built, cc, single, tmp_path):
    _, gen, _, _ = built
    assert check.compile_c(gen, cc, tmp_path, single=single)[1] == ""


def test_registry_and_manifest_carry_the_widths(built):
    name, gen, lib, _ = built
    c = check.c_registry(gen)
    n_s = c["n_s"]
    assert c["n_x_max"] == n_s + 2
    header = (gen / "c" / c["header"]).read_text()
    assert f"#define {c['macro_prefix']}NX_MAX {n_s + 2}" in header
    for law in lib.reg.laws:
        entry = c["laws"][law.id]
        n_xc = len(law.controller_states)
        assert lib.n_x(law.id) == n_s + n_xc
        assert lib.dll[c["prefix"] + "n_x"](law.index) == n_s + n_xc
        if n_xc:
            assert entry["n_xc"] == n_xc and entry["xc"] == list(law.xc_names)
            assert entry["functions"]["xc_dot"] == f"{c['prefix']}xc_dot_{law.id}"
            assert f"#define {c['macro_prefix']}NX_{law.id.upper()} {n_s + n_xc}" in header
        else:
            assert "n_xc" not in entry and "xc_dot" not in entry["functions"]
            assert f"NX_{law.id.upper()} " not in header
    assert lib.dll[c["prefix"] + "n_x"](len(lib.reg.laws)) < 0     # not a law: a negative status


@pytest.mark.parametrize("method", ("rk4",) + ADAPTIVE)
def test_every_method_agrees_with_scipy_on_the_casadi_closed_loop(built, method):
    name, gen, lib, _ = built
    with paths.using(gen):
        for law in CASES[name]:
            spec, p, k, inputs = defaults(lib, law)
            x0 = x0_of(spec)
            out = lib.simulate(law, x0, p, k, inputs, t_final=T_FINAL, dt=1e-3 if method == "rk4" else None,
                               e_stop=0.0, sample_dt=SAMPLE_DT, check_every=0, method=method, rtol=1e-11,
                               atol=1e-12)
            assert out.status == 0 and not out.arrived, (law, method, out.message)
            t, x = out.samples[:, 0], out.samples[:, 1:]
            assert x.shape[1] == len(x0) and t[-1] == pytest.approx(T_FINAL)
            worst = np.max(np.abs(scipy_reference(gen, law, x0, p, k, inputs, t) - x))
            assert worst < TOL, (law, method, worst)


def test_the_current_estimate_converges_to_the_true_current(built):
    name, gen, lib, _ = built
    if name != "adaptive_current":
        pytest.skip("adaptive_current only")
    with paths.using(gen):
        spec, p, k, inputs = defaults(lib, "current_estimate")
        truth = {d.name: d.default for d in lib.reg.params}
        out = lib.simulate("current_estimate", x0_of(spec), p, k, inputs, t_final=60.0, e_stop=0.0, sample_dt=1.0,
                           method="dop853", rtol=1e-11, atol=1e-12)
    assert out.status == 0
    estimate = out.samples[-1, 1 + lib.n_s:]
    assert out.samples[-1, 0] == pytest.approx(60.0)
    assert np.max(np.abs(estimate - (truth["V_cx"], truth["V_cy"]))) < 1e-6, estimate
    assert (truth["V_cx"], truth["V_cy"]) == (0.2, -0.1)


def test_a_non_finite_controller_state_is_refused(built):
    name, gen, lib, _ = built
    bad_input = lib.codes["ERR_NONFINITE_INPUT"]
    with paths.using(gen):
        for law in CASES[name]:
            spec, p, k, inputs = defaults(lib, law)
            for bad in (np.nan, np.inf, -np.inf):
                xc = np.array(spec.xc0, dtype=float)
                xc[-1] = bad
                assert lib.tau(law, S0, p, k, inputs, xc=xc)[0] == bad_input
                assert lib.xc_dot(law, S0, xc, p, k, inputs)[0] == bad_input
                x = np.concatenate([S0, xc])
                assert lib.rk4_step(law, x, p, k, inputs, dt=1e-3)[0] == bad_input
                with pytest.raises(ValueError, match="finite"):
                    lib.simulate(law, x, p, k, inputs, t_final=1.0, dt=1e-3, e_stop=0.0)
                with pytest.raises(ValueError, match="finite"):
                    lib.simulate(law, x, p, k, inputs, t_final=1.0, e_stop=0.0, method="dopri5", atol=1e-12)
                with pytest.raises(ValueError, match="finite"):
                    lib.simulate_batch(law, np.stack([x0_of(spec), x]), p, k, inputs, t_final=1.0, dt=1e-3, e_stop=0.0)
            # the finite ones give finite forces and rates, and the wrong width is refused before the C
            assert lib.tau(law, S0, p, k, inputs, xc=spec.xc0)[0] == 0
            assert lib.xc_dot(law, S0, spec.xc0, p, k, inputs)[0] == 0
            with pytest.raises(ValueError, match="expected"):
                lib.rk4_step(law, S0, p, k, inputs, dt=1e-3)


def test_xc_dot_and_tau_are_the_casadi_functions(built):
    name, gen, lib, _ = built
    rng = np.random.default_rng(3)
    with paths.using(gen):
        for law in CASES[name]:
            spec, p, k, inputs = defaults(lib, law)
            tau_f = ca.Function.load(str(gen / "casadi" / f"tau_{law}.casadi"))
            xc_f = ca.Function.load(str(gen / "casadi" / f"xc_dot_{law}.casadi"))
            for _ in range(20):
                s, xc = rng.normal(size=6), rng.normal(size=len(spec.xc0))
                rc, tau = lib.tau(law, s, p, k, inputs, xc=xc)
                assert rc == 0 and np.allclose(tau, np.asarray(tau_f(s, xc, p, k, *inputs)).ravel(), rtol=1e-13,
                                               atol=1e-13)
                rc, rate = lib.xc_dot(law, s, xc, p, k, inputs)
                assert rc == 0 and np.allclose(rate, np.asarray(xc_f(s, xc, p, k, *inputs)).ravel(), rtol=1e-13,
                                               atol=1e-13)


@pytest.mark.parametrize("method", ("rk4", "dopri5", "rodas4"))
def test_the_batch_ends_where_simulate_ends(built, method):
    name, gen, lib, _ = built
    with paths.using(gen):
        for law in [law.id for law in lib.reg.laws]:
            spec, p, k, inputs = defaults(lib, law)
            rng = np.random.default_rng(1)
            n_x = lib.n_x(law)
            x0 = np.tile(x0_of(spec), (5, 1)) + np.concatenate([rng.normal(size=(5, 6)), np.zeros((5, n_x - 6))], 1)
            dt = 1e-2 if method == "rk4" else None
            s_end, t_end, status = lib.simulate_batch(law, x0, p, k, inputs, t_final=5.0, dt=dt, e_stop=1e-3,
                                                      check_every=0, method=method)
            assert s_end.shape == (5, n_x) and list(status) == [0] * 5
            for i in range(5):
                one = lib.simulate(law, x0[i], p, k, inputs, t_final=5.0, dt=dt, e_stop=1e-3, check_every=0,
                                   sample_dt=5.0, method=method)
                assert np.array_equal(one.samples[-1, 1:], s_end[i]) and one.t_end == t_end[i], (law, i)


def test_a_law_without_controller_states_keeps_its_width(built):
    name, gen, lib, _ = built
    if name != "integral_backstepping":
        pytest.skip("integral_backstepping's without_integral only")
    with paths.using(gen):
        spec, p, k, inputs = defaults(lib, "without_integral")
        assert lib.n_x("without_integral") == lib.n_s
        for method in ("rk4", "dop853"):
            out = lib.simulate("without_integral", S0, p, k, inputs, t_final=T_FINAL,
                               dt=1e-3 if method == "rk4" else None, e_stop=0.0, sample_dt=SAMPLE_DT, method=method,
                               rtol=1e-11, atol=1e-12)
            assert out.status == 0 and out.samples.shape[1] == 1 + lib.n_s
            ref = scipy_reference(gen, "without_integral", np.array(S0), p, k, inputs, out.samples[:, 0])
            assert np.max(np.abs(ref - out.samples[:, 1:])) < TOL


def test_the_c_and_casadi_backends_agree_through_simulate(built, tmp_path):
    name, gen, lib, _ = built
    law = CASES[name][0]
    scenario = tmp_path / "start.toml"
    scenario.write_text('name = "start"\ndescription = "a Cartesian start"\n[initial]\n'
                        + "".join(f"{k} = {v!r}\n" for k, v in zip(("x0", "y0", "psi0", "u0", "v0", "r0"), S0,
                                                                    strict=True))
                        + f'[run]\nlaw = "{law}"\nt_final = {T_FINAL}\ne_stop = 1e-6\n')
    runs = {}
    for backend in ("c", "casadi"):
        out = tmp_path / backend
        proc = subprocess.run([sys.executable, "-m", "auvpolar", "simulate", "--generated", str(gen), "--scenario",
                               str(scenario), "--backend", backend, "--no-plots", "--no-progress", "--out", str(out)],
                              capture_output=True, text=True, cwd=ROOT)
        assert proc.returncode == 0, proc.stderr
        assert json.loads((out / "summary.json").read_text())
        runs[backend] = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    c, cas = runs["c"], runs["casadi"]
    n = min(len(c), len(cas)) - 1       # the last rows: each backend's own arrival instant
    columns = ["x", "y", "psi", "u", "v", "r", *lib.law(law).xc_names]
    worst = max(np.max(np.abs(c[k][:n] - cas[k][:n])) for k in columns)
    assert np.array_equal(c["t"][:n], cas["t"][:n]) and worst < TOL, worst


def test_the_truth_plant_runs_a_law_with_controller_states(derived_example, tmp_path):
    """examples/pid.py's model is one the truth plant applies to: its truth entry points take the pid
    law's x0 = (s0, x_c0) (3 controller states) and run it, as its ideal plant does
    (tests/test_truth_controller_states.py checks the runs against references)."""
    gen = derived_example("pid")
    lib_path, stderr = check.compile_c(gen, "gcc", tmp_path)
    assert stderr == ""
    c = check.c_registry(gen)
    assert not any("CONTROLLER_STATES" in st["name"] for st in c["status"])
    dll = ctypes.CDLL(str(lib_path))
    with paths.using(gen):
        lib = clib.CLib(lib_path)
        spec, p, k, inputs = defaults(lib, "pid")
        x0 = lib.arr(x0_of(spec), lib.n_x("pid"))
        opt = lib.options(10.0, 1e-3, 0.0, 0.1, 0, 1e-6, "rk4", 1e-10, 1e-12, 0.0, 0)
        truth = truth_module.TruthLib(lib)
        o = truth.options(truth_module.Conditions.from_settings({"f_c": 10}, lib.reg), p, 0, 0)
        rc = dll[c["prefix"] + "truth_check"](0, lib.ptr(x0), lib.ptr(lib.arr(p, lib.n_p)),
                                              lib.ptr(lib.arr(k, len(k))), lib.ptr(lib.law_inputs(spec, inputs)),
                                              ctypes.byref(o), ctypes.byref(opt))
        assert rc == 0
        samples, _, res, _ = truth.simulate("pid", x0, p_nominal=p, k=k, inputs=inputs,
                                            conditions=truth_module.Conditions.from_settings({"f_c": 10}, lib.reg),
                                            p_truth=p, t_final=1.0, dt=1e-3, e_stop=0.0, sample_dt=0.1)
        assert res.status == 0 and samples.shape == (11, 1 + lib.n_x("pid"))
        # and its ideal plant runs
        assert lib.simulate("pid", x0, p, k, inputs, t_final=1.0, dt=1e-3, e_stop=0.0).status == 0
