"""The independent fuzzer's findings in the C library (issue 21, section 7), each a contract of
auvpolar.h that a call broke, through ctypes on the double and the float build. Each failed before
its fix; tests/fuzz/seeds.py carries the same inputs for the project's own fuzz target."""
import ctypes
import math
import sys

import numpy as np
import pytest
import sympy as sp

from auvpolar import clib, truth
from derivations import section4

P = [float(section4.PARAMS[k]) for k in ("m_u", "m_v", "m_r", "d_u", "d_v", "d_r")]
K = [float(section4.GAINS[f"k{i}"]) for i in range(1, 6)]
S0 = [float(sp.N(v, 20)) for v in section4.initial_state()]
DBL_MAX = sys.float_info.max
SENTINEL = 1234.5


@pytest.fixture(scope="module", params=["double", "single"])
def lib(request):
    return clib.load(single=request.param == "single")


@pytest.fixture(scope="module")
def lib64():
    return clib.load()


class Truth:
    """ctypes over <prefix>truth_* for either build (p_truth is the build's real type)."""

    def __init__(self, lib):
        self.lib = lib
        real = ctypes.c_float if lib.single else ctypes.c_double
        Options = truth._options_type(lib.n_s, lib.n_p, lib.n_tau, real)     # the runtime's layout, either build
        self.Options = Options
        self.tb = truth.block(lib.reg)
        self.Metrics = truth._metrics_type(self.tb["metrics"])
        R, D = lib._R, ctypes.POINTER(ctypes.c_double)
        opt, res, met = ctypes.POINTER(Options), ctypes.POINTER(lib.SimOptions), ctypes.POINTER(self.Metrics)

        # a handle of its own: argtypes set on the shared lib.dll's functions would stay set for
        # auvpolar.truth, which calls the same functions with its own structures in this process
        dll = ctypes.CDLL(lib.dll._name)

        def sig(name, argtypes):
            fn = getattr(dll, lib.prefix + "truth_" + name)
            fn.argtypes, fn.restype = argtypes, ctypes.c_int
            return fn

        self.check = sig("check", [ctypes.c_int, R, R, R, R, opt, res])
        self._simulate = sig("simulate", [ctypes.c_int, R, R, R, R, opt, res, D, ctypes.c_long, D,
                                          ctypes.POINTER(lib.SimResult), met])
        self._batch = sig("batch", [ctypes.c_int, ctypes.c_long, R, R, R, R, opt, res, met])
        self.noise = sig("noise", [opt, ctypes.c_long, D])
        self.vc = sig("vc", [opt, ctypes.c_long, ctypes.c_double, D])
        assert getattr(dll, lib.prefix + "truth_options_size")() == ctypes.sizeof(Options)

    def options(self, p_truth=P, **kw):
        o = self.Options()
        o.tau_max[:] = [math.inf] * self.lib.n_tau
        o.tau_rate_max[:] = [math.inf] * self.lib.n_tau
        o.p_truth[:] = list(p_truth)
        for name, value in kw.items():
            if name == "noise_sigma":
                o.noise_sigma[:] = value
            else:
                setattr(o, name, value)
        return o

    def simulate(self, law, s0, p, k, o, opt, controls=True):
        lib = self.lib
        spec = lib.law(law)
        rows = max(int(lib._c_max_samples(ctypes.byref(opt))), 1)
        samples = np.full((rows, 1 + lib.n_s), SENTINEL)
        ctl = np.full((rows, 1 + lib.n_tau + lib.n_s), SENTINEL)
        res, met = lib.SimResult(), self.Metrics()
        arrays = [lib.arr(s0, lib.n_s), lib.arr(p, lib.n_p), lib.arr(k, len(spec.gains))]
        in_ = lib.law_inputs(spec, None)
        D = ctypes.POINTER(ctypes.c_double)
        rc = self._simulate(spec.index, *(lib.ptr(a) for a in arrays), lib.ptr(in_), ctypes.byref(o),
                            ctypes.byref(opt), samples.ctypes.data_as(D), rows,
                            ctl.ctypes.data_as(D) if controls else None, ctypes.byref(res), ctypes.byref(met))
        return rc, samples, ctl, res, met

    def batch(self, law, s0, p, k, o, opt):
        lib = self.lib
        spec = lib.law(law)
        s0 = np.ascontiguousarray(s0, dtype=lib.real)
        n = s0.shape[0]
        opts = (self.Options * n)(*([o] * n))
        mets = (self.Metrics * n)()
        rc = self._batch(spec.index, n, lib.ptr(s0), lib.ptr(lib.arr(p, lib.n_p)), lib.ptr(lib.arr(k, len(spec.gains))),
                         lib.ptr(lib.law_inputs(spec, None)), opts, ctypes.byref(opt), mets)
        return rc, list(mets)


def metric_values(met, skip=()):
    out = []
    for name, _ in met._fields_:
        if name in skip:
            continue
        v = getattr(met, name)
        out += list(v) if hasattr(v, "__len__") else [v]
    return out


def finite_metrics(met):
    """Every metric finite (t_arrival is NaN by definition when the run did not arrive; t_left,
    e_hold_max and t_settled without a hold radius, as these runs have none)."""
    hold = ("t_left", "e_hold_max", "t_settled")
    return all(math.isfinite(v) for v in metric_values(met, skip=hold if met.arrived else ("t_arrival", *hold)))


def test_truth_run_refuses_rodas4_and_runs_the_explicit_pairs(lib):
    """truth_check once accepted dopri5 (its checks were check_run's) and truth_simulate returned OK with
    n_steps 0 and one row. The explicit pairs and auto now run the truth plant (steps taken, rows written);
    rodas4, for which the truth plant has no Jacobian, is refused with nothing written."""
    tr = Truth(lib)
    spec = lib.law("corrected")
    for method in lib.methods:
        if method == "rk4":
            continue
        opt = lib.options(1.0, 1e-3, 1e-3, 0.01, 10, 1e-6, method=method, rtol=1e-4, atol=1e-9)
        assert lib._c_check_run(spec.index, lib.ptr(lib.arr(S0, 6)), lib.ptr(lib.arr(P, 6)),
                                lib.ptr(lib.arr(K, 5)), None, ctypes.byref(opt)) == 0   # the ideal run takes it
        o = tr.options()
        rc = tr.check(spec.index, lib.ptr(lib.arr(S0, 6)), lib.ptr(lib.arr(P, 6)), lib.ptr(lib.arr(K, 5)), None,
                      ctypes.byref(o), ctypes.byref(opt))
        rc_run, samples, ctl, _, _ = tr.simulate("corrected", S0, P, K, o, opt)
        if method == "rodas4":
            assert rc == rc_run == lib.codes["ERR_TRUTH_METHOD"], (method, rc, rc_run)
            assert (samples == SENTINEL).all() and (ctl == SENTINEL).all()
        else:
            assert rc == 0 and rc_run in lib.run_ends, (method, rc, rc_run)
            assert (samples[:, 0] != SENTINEL).sum() > 1, method       # rows beyond the start
    assert "rodas4" in lib.messages[lib.codes["ERR_TRUTH_METHOD"]]["message"]


def test_rk4_batch_honours_max_steps(lib):
    """simulate stops with ERR_MAX_STEPS_RUN after max_steps RK4 steps; the batch took all 1000."""
    kw = dict(t_final=1.0, dt=1e-3, e_stop=1e-3, check_every=10, max_steps=10)
    near = [2e-4, 0.0, 0.1, 0.0, 0.0, 0.0]     # arrived at t = 0: OK, whatever max_steps says
    rows = np.array([S0, [-v for v in S0], near])
    s_end, t_end, status = lib.simulate_batch("corrected", rows, P, K, **kw)
    for i, s0 in enumerate(rows):
        one = lib.simulate("corrected", s0, P, K, sample_dt=0.01, **kw)
        assert status[i] == one.status and t_end[i] == one.t_end, i
        # the batch's lanes call libmvec's sin and cos, simulate the inline maths: equal to rounding
        assert np.allclose(s_end[i], one.samples[-1, 1:], rtol=1e-5 if lib.single else 1e-12, atol=1e-12), i
    assert list(status) == [lib.codes["ERR_MAX_STEPS_RUN"]] * 2 + [lib.codes["OK"]]
    assert t_end[0] == pytest.approx(0.01, rel=1e-12)


def test_truth_run_honours_max_steps(lib):
    """The truth run (and its batch) took all 1000 steps with max_steps = 10; now they stop as simulate does."""
    tr = Truth(lib)
    opt = lib.options(1.0, 1e-3, 1e-3, 0.01, 10, 1e-6, max_steps=10)
    rc, samples, _, res, met = tr.simulate("corrected", S0, P, K, tr.options(), opt)
    ideal = lib.simulate("corrected", S0, P, K, t_final=1.0, dt=1e-3, e_stop=1e-3, max_steps=10)
    assert rc == res.status == met.status == lib.codes["ERR_MAX_STEPS_RUN"] == ideal.status
    assert res.t_end == met.t_end == ideal.t_end and met.n_steps == res.n_steps == 10
    assert samples[res.n_samples - 1, 0] == res.t_end
    # the ideal conditions: the truth plant's state is the ideal run's
    assert np.allclose(samples[res.n_samples - 1, 1:], ideal.samples[-1, 1:], rtol=1e-5 if lib.single else 1e-12)
    rc, mets = tr.batch("corrected", np.array([S0, S0]), P, K, tr.options(), opt)
    assert rc == 0 and [m.status for m in mets] == [lib.codes["ERR_MAX_STEPS_RUN"]] * 2
    assert mets[0].t_end == met.t_end and mets[0].n_steps == 10
    # a run that ends first is unaffected
    opt = lib.options(0.005, 1e-3, 1e-3, 0.001, 10, 1e-6, max_steps=10)
    rc, _, _, res, met = tr.simulate("corrected", S0, P, K, tr.options(), opt)
    assert rc == 0 and met.n_steps == 5


# found by a random search with atol in [1e100, 1e300] (the fuzzer's atol = 1e300): DOP853's dense
# output overflows at the sampling instants although every accepted step is finite
DENSE_OVERFLOW = dict(
    law="cartesian",
    s0=[1.2477563124490642e+191, 3.0342748598467216e+45, 3.774354323072336e+50, -1.4342245272989597e+259,
        -1.8845096393956798e+304, -0.6830542873306261],
    p=[0.0014775095264000103, 0.5584657397153081, 0.31061406925612706, 0.0006989796930913625, 0.2192800041402101,
       0.25207249103045143],
    k=[0.00948032609877426, 0.0013318956696970093, 0.0036154499383502046, 62.53833182394425, 0.016610392046588804],
    t_final=1.24215394202458, atol=8.747994416421733e+265, rtol=0.3859151932864964)


def test_adaptive_run_never_returns_ok_with_a_non_finite_row(lib64):
    d = DENSE_OVERFLOW
    out = lib64.simulate(d["law"], d["s0"], d["p"], d["k"], 0.0, t_final=d["t_final"], e_stop=1e-3,
                         sample_dt=d["t_final"] / 16, method="dop853", rtol=d["rtol"], atol=d["atol"], max_steps=2000)
    assert np.isfinite(out.samples).all(), np.nonzero(~np.isfinite(out.samples).all(axis=1))[0]
    assert out.status == lib64.codes["ERR_NONFINITE_RESULT"]
    assert out.t_end == out.samples[-1, 0] < d["t_final"]
    assert np.all(np.diff(out.samples[:, 0]) > 0)


def test_adaptive_rows_are_finite_whenever_a_run_ends(lib64):
    """The property over random extreme draws (the search that found DENSE_OVERFLOW)."""
    rng = np.random.default_rng(21)
    for trial in range(300):
        law = ("paper", "corrected", "cartesian")[trial % 3]
        s0 = np.array(S0) * 10.0 ** rng.uniform(-3, 306, 6) * rng.choice([-1, 1], 6)
        p = np.array(P) * 10.0 ** rng.uniform(-3, 3, 6)
        k = np.array(K) * 10.0 ** rng.uniform(-3, 3, 5)
        tf = 10.0 ** rng.uniform(-2, 1)
        try:
            out = lib64.simulate(law, s0, p, k, 0.0 if law == "cartesian" else None, t_final=tf, e_stop=1e-3,
                                 sample_dt=tf / 16, method=("dop853", "dopri5", "auto")[trial % 3],
                                 rtol=rng.uniform(1e-6, 0.99), atol=10.0 ** rng.uniform(100, 300), max_steps=2000)
        except ValueError:
            continue
        assert np.isfinite(out.samples).all() or out.status != 0, trial


def test_truth_noise_refuses_a_non_finite_draw(lib64):
    tr = Truth(lib64)
    o = tr.options(noise_sigma=[DBL_MAX] * 6)
    out = np.zeros(6)
    codes = [tr.noise(ctypes.byref(o), j, out.ctypes.data_as(ctypes.POINTER(ctypes.c_double))) for j in range(8)]
    assert lib64.codes["ERR_NONFINITE_RESULT"] in codes
    o = tr.options(noise_sigma=[0.01] * 6)
    assert tr.noise(ctypes.byref(o), 3, out.ctypes.data_as(ctypes.POINTER(ctypes.c_double))) == 0
    assert np.isfinite(out).all() and (out != 0).all()


def test_truth_vc_refuses_a_non_finite_current(lib64):
    """gm_tau = 1e-300 gives a = exp(-h / gm_tau) = 0 and gm_sigma = DBL_MAX an infinite b: 0 * inf = NaN."""
    tr = Truth(lib64)
    o = tr.options(gm_tau=1e-300, gm_sigma=DBL_MAX)
    vc = np.zeros(2)
    for n in range(6):
        rc = tr.vc(ctypes.byref(o), n, 1e-3, vc.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
        assert rc in (0, lib64.codes["ERR_NONFINITE_RESULT"])
        if rc == 0:
            assert np.isfinite(vc).all(), n
    rc = tr.vc(ctypes.byref(o), 1, 1e-3, vc.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
    assert rc == lib64.codes["ERR_NONFINITE_RESULT"]


def test_energy_that_overflows_ends_the_run(lib64):
    """m_r = 1e155 (nominal and truth): tau_r ~ 1e155 is finite, tau_r^2 is not; the state stays finite."""
    tr = Truth(lib64)
    p = list(P)
    p[2] = 1e155
    opt = lib64.options(1.0, 1e-3, 1e-3, 0.01, 10, 1e-6)
    for f_c in (0.0, 1000.0):
        rc, samples, _, res, met = tr.simulate("corrected", S0, p, K, tr.options(p_truth=p, f_c=f_c), opt)
        assert rc == lib64.codes["ERR_NONFINITE_RESULT"], (f_c, rc, met.energy)
        assert finite_metrics(met), (f_c, metric_values(met))
        assert np.isfinite(samples[: res.n_samples]).all()


def test_abs_phi_end_stays_in_0_pi_and_is_to_polars(lib):
    """The ceil-based wrap lost the angle for a large heading: psi0 = 1e18 gave |phi| = 128."""
    tr = Truth(lib)
    opt = lib.options(1e-3, 1e-3, 1e-3, 1e-3, 0, 1e-6)
    for psi0 in (0.3, -3.0, 1e3, 1e9, 1e15, 1e18, -1e18, 3e30):
        s0 = [S0[0], S0[1], psi0, *S0[3:]]
        rc, samples, _, res, met = tr.simulate("cartesian", s0, P, K, tr.options(), opt)
        assert rc == 0, psi0
        s_end = samples[res.n_samples - 1, 1:]
        rc, pol = lib.to_polar(s_end)
        assert rc == 0
        assert 0 <= met.abs_phi_end <= math.pi, (psi0, met.abs_phi_end)
        assert met.abs_phi_end == pytest.approx(abs(float(pol[2])), abs=1e-5 if lib.single else 1e-12), psi0


def test_float_energy_does_not_overflow_on_an_ordinary_run():
    """2.0 * tau * tau was float in the float build (-fsingle-precision-constant): inf at |tau| ~ 1.3e19.
    A diverging RK4 run (the Cartesian law at dt = 2 s, every stage's own tau) returned OK with energy = inf."""
    lib = clib.load(single=True)
    tr = Truth(lib)
    dt = 2.0
    opt = lib.options(2 * dt, dt, 1e-3, dt, 0, 1e-6)
    rc, samples, _, res, met = tr.simulate("cartesian", S0, P, K, tr.options(), opt)
    assert rc == 0 and met.n_steps == 2
    peak = max(met.peak)
    assert peak > 1e20       # a float's square overflows
    assert finite_metrics(met), metric_values(met)
    # Simpson's weights: the stage with the peak force alone gives at least dt / 6 peak^2
    assert met.energy >= dt / 6 * peak**2 * (1 - 1e-6)


def test_failed_sample_leaves_no_mixed_control_row(lib64):
    """noise_sigma[2] = DBL_MAX: an update's measured psi is infinite and the run stops; the last control
    row held that psi beside the previous update's tau. Every row holds the measured state its tau came from."""
    tr = Truth(lib64)
    opt = lib64.options(1.0, 1e-3, 1e-3, 0.01, 10, 1e-6)
    o = tr.options(noise_sigma=[0, 0, DBL_MAX, 0, 0, 0], f_c=1000.0)
    rc, samples, ctl, res, met = tr.simulate("corrected", S0, P, K, o, opt)
    assert rc == lib64.codes["ERR_NONFINITE_RESULT"] and res.n_samples >= 2
    rows = ctl[: res.n_samples]
    assert np.isfinite(rows).all()
    for row in rows[1:]:          # no saturation, no rate limit, no delay: tau is the law's at the measured state
        meas = row[4:]
        rc, pol = lib64.to_polar(meas)
        rc, tau = lib64.tau("corrected", [pol[0], pol[2], *meas[3:]], P, K)
        assert rc == 0 and np.allclose(row[1:4], tau, rtol=1e-9, atol=1e-9), row


def test_auto_reports_the_method_that_ran(lib64):
    """The stiffness test fired on the step that reached e_stop: auto reported RODAS4 with t_switch >
    t_end and n_jac = 0. The e_stop between the distances before and after that step, found by stepping."""
    k = [K[0], K[1], 1e3, 1e3, 1e3]
    kw = dict(t_final=60, sample_dt=60, method="auto", rtol=1e-4, atol=1e-9)
    run = lib64.start("paper", S0, P, k, None, e_stop=1e-3, **kw)
    e_now, steps = math.hypot(S0[0], S0[1]), []     # (e before, e after) of each attempt
    for _ in range(10_000):
        run.advance(1)
        steps.append((e_now, run.res.e_end))
        e_now = run.res.e_end
        if run.finished or run.res.n_jac > 0:
            break
    # the attempt that evaluated the first Jacobian is RODAS4's first; the step before it fired the test
    e_before, e_after = steps[-2]
    assert run.res.n_jac == 1 and e_after < e_before
    out = lib64.simulate("paper", S0, P, k, None, e_stop=(e_before + e_after) / 2, **kw)
    assert out.arrived and out.status == 0
    assert out.method == "dopri5" and out.t_switch == -1 and out.n_jac == 0
    # and a run that does switch reports a RODAS4 that stepped
    out = lib64.simulate("paper", S0, P, k, None, e_stop=1e-3, **kw)
    assert out.method == "rodas4" and out.n_jac > 0 and 0 <= out.t_switch <= out.t_end


def test_a_truth_plant_that_overflows_at_the_start_is_a_run_that_stops(lib64):
    """The project's fuzz target found it after the section-7 fixes: a truth plant whose derivative at s0
    overflows (m_r of the water = 5e-315, a subnormal, and d_u = 1.6e209) made truth_check return
    ERR_NONFINITE_RESULT, a run status, before the run wrote anything: the result struct and the rows
    were left as the caller's memory. The check refuses bad inputs; a result that overflows is the run's,
    which writes its start row and stops with the status."""
    tr = Truth(lib64)
    p_truth = [P[0], P[1], 5.3078668119807746e-315, 5.2998088236266445e-315, 1.6331577773877593e+209, P[5]]
    s0 = [S0[0], S0[1], 1e18, *S0[3:]]
    opt = lib64.options(1e-3, 1e-3, 1e-3, 1e-3, 0, 1e-6)
    o = tr.options(p_truth=p_truth)
    assert tr.check(lib64.law("cartesian").index, *(lib64.ptr(lib64.arr(v, n)) for v, n in (
        (s0, lib64.n_s), (P, lib64.n_p), (K, 5))), lib64.ptr(lib64.law_inputs(lib64.law("cartesian"), None)),
        ctypes.byref(o), ctypes.byref(opt)) == 0
    rc, samples, _, res, met = tr.simulate("cartesian", s0, P, K, o, opt)
    assert rc == lib64.codes["ERR_NONFINITE_RESULT"], rc
    assert res.status == rc and met.status == rc and 1 <= res.n_samples <= samples.shape[0], (res.status, res.n_samples)
    assert np.isfinite(samples[: res.n_samples]).all() and samples[0, 0] == 0.0
    assert list(samples[0, 1:]) == s0


def test_the_helpers_own_handle_leaves_auvpolar_truth_working(lib64):
    """Truth's argtypes once went onto the shared library's functions: a truth-plant run of the runtime
    in the same process then failed with a ctypes ArgumentError (tests/test_campaign_conditions.py)."""
    from auvpolar import scenario, simulation
    # check_every=0: a clipped force is a kink within a step, which the step-doubling check reads as stiffness
    scn = scenario.load(overrides=["backend=c", "method=rk4", "t_final=0.2", "tau_r_max=3", "check_every=0"])
    before = simulation.run(scn)          # the runtime sets its argtypes first, as in a test session
    Truth(lib64)
    res = simulation.run(scn)
    assert res.status == "horizon" and res.t[-1] == pytest.approx(0.2) and np.array_equal(res.s, before.s)
