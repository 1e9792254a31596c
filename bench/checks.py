"""The benchmark's correctness checks: the methods it times must compute the same thing.

Used by bench/run.py (recorded in results.json) and by tests/test_bench_correctness.py (CI,
quick form). Final states are compared with the weighting of the library's own step-doubling
estimate (generated/c/auvpolar.c): positions against e, velocities against |u|+|v|+|r|+e, the
heading against 1, so that an error is judged against the size of what it is an error of, even
at 1e-10 m from the target.
"""
import ctypes

import numpy as np

PD = ctypes.POINTER(ctypes.c_double)

# C RK4 (dt = 1e-3), CVODES (rtol 1e-10) and lambdify + solve_ivp (RK45, rtol 1e-8) at the
# capture time of Section 4; measured agreement is ~1e-7 (CVODES) and ~3e-9 (solve_ivp)
SECTION4_TOL = 1e-6
# C built other ways (libmvec or inline sin/cos/atan2, a few ulp; reciprocals; FMA) against the
# library, trajectory by trajectory: ulp-level differences, grown along 30 s by the transient of
# a few of 10^4 random trajectories: measured up to 1.6e-9 (Section 4 itself: 5e-14)
BATCH_TOL = 1e-7
# one evaluation of the forces: C, CasADi and lambdify, relative to the largest force component
TAU_TOL = 1e-12


def scaled_error(a, b):
    """max_i |a_i - b_i| / scale_i per row (a, b: (..., 6) states), scale as in the module doc."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    e = np.hypot(b[:, 0], b[:, 1])
    vel = np.abs(b[:, 3:6]).sum(axis=1)
    scale = np.column_stack([e, e, np.ones_like(e), vel + e, vel + e, vel + e])
    return (np.abs(a - b) / (scale + np.finfo(float).tiny)).max(axis=1)


def tau_error(a, b):
    """max |a - b| / max|b| over rows of (N, 3) forces."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    return float((np.abs(a - b).max(axis=1) / np.abs(b).max(axis=1)).max())


def batch_agreement(s_a, steps_a, s_b, steps_b):
    """(all step counts equal, max scaled error) of two batches of final states."""
    return bool(np.array_equal(steps_a, steps_b)), float(scaled_error(s_a, s_b).max())


def steps_of(t_end, dt):
    """Step counts of auvpolar_simulate_batch's trajectories, which report t_end = n_steps * dt
    (t_final after a last short step) rather than n_steps."""
    return np.rint(np.asarray(t_end) / dt).astype(np.int64)


def library_batch_agreement(lib_out, dt, s_ref, steps_ref, status_ref):
    """auvpolar_simulate_batch's (s_end, t_end, status) against per-trajectory auvpolar_simulate
    results: {same_steps, same_status, error} (error as batch_agreement's)."""
    s_end, t_end, status = lib_out
    same, err = batch_agreement(s_end, steps_of(t_end, dt), s_ref, steps_ref)
    return {"same_steps": same, "same_status": bool(np.array_equal(status, status_ref)), "error": err}


# the inline sin, cos, atan2 of bench/c/fastmath.h against glibc's (which are within 1 ulp of
# the true value): measured 1 ulp (sin, cos) and 2 ulp (atan2, cos near 1.6e6 rad)
FASTMATH_ULP = 4


def fastmath_ulps(fm, n, seed=0):
    """max |inline - glibc| / ulp(glibc) over n random arguments per case (fm: clibs.fastmath())."""
    rng = np.random.default_rng(seed)
    cases = {
        "sin_100": (0, rng.uniform(-100, 100, n), None),
        "cos_100": (1, rng.uniform(-100, 100, n), None),
        "sin_small": (0, rng.uniform(-1, 1, n) * 10.0 ** rng.uniform(-12, 0, n), None),
        "cos_1.6e6": (1, rng.uniform(-1.6e6, 1.6e6, n), None),
        "atan2": (2, rng.normal(size=n) * 10.0 ** rng.uniform(-12, 3, n), rng.normal(size=n) * 10.0 ** rng.uniform(-12, 3, n)),
    }
    out = {}
    for name, (which, x, y) in cases.items():
        y = x if y is None else y
        a, b = np.zeros(n), np.zeros(n)
        ptr = lambda v: v.ctypes.data_as(PD)
        fm.bench_fm_eval(which, 1, n, ptr(x), ptr(y), ptr(a))
        fm.bench_fm_eval(which, 0, n, ptr(x), ptr(y), ptr(b))
        out[f"{name}_max_ulp"] = float((np.abs(a - b) / np.spacing(np.abs(b))).max())
        out[f"{name}_fraction_differing"] = float(np.mean(a != b))
    return out
