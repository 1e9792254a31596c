"""The benchmark's correctness checks: the methods it times must compute the same thing.

Used by bench/run.py (recorded in results.json) and by tests/test_bench_correctness.py (CI,
quick form). Final states are compared with the weighting of the library's own step-doubling
estimate (generated/c/auvpolar.c): positions against e, velocities against |u|+|v|+|r|+e, the
heading against 1, so that an error is judged against the size of what it is an error of, even
at 1e-10 m from the target.
"""
import numpy as np

# C RK4 (dt = 1e-3), CVODES (rtol 1e-10) and lambdify + solve_ivp (RK45, rtol 1e-8) at the
# capture time of Section 4; measured agreement is ~1e-7 (CVODES) and ~3e-9 (solve_ivp)
SECTION4_TOL = 1e-6
# the structure-of-arrays batch (libmvec sin/cos/atan2, <= 4 ulp) and the numpy batch against
# the scalar C, trajectory by trajectory; measured ~1e-12 over 30 s
BATCH_TOL = 1e-9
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
