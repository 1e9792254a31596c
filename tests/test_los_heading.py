"""los_observer's heading direction (examples/bluerov2_current.py, los_heading_direction): h(p) never
vanishes, so the heading schedule is smooth in the whole plane; far from the target its angle is the
line of sight's axis (the end nearer the final heading), near it the final heading. Checked here
against the geometry computed with numpy from the positions alone, not from the example's formula.
"""
import sys
from pathlib import Path

import numpy as np
import sympy as sp

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))   # the example's sibling imports
try:
    import bluerov2_current as example
finally:
    sys.path.pop(0)

RNG = np.random.default_rng(20261225)


def _h(values):
    h1, h2 = example.los_heading_direction()
    syms = (example.x, example.y, example.psi_d, example.kappa_h, example.rho_h)
    f = sp.lambdify(syms, (h1, h2), modules="numpy")
    return np.array(f(*values))


def _draws(n, e_lo, e_hi, kappa=1.0, rho=2.0):
    e = np.exp(RNG.uniform(np.log(e_lo), np.log(e_hi), n))
    bearing = RNG.uniform(-np.pi, np.pi, n)
    psi_d = RNG.uniform(-np.pi, np.pi, n)
    return e * np.cos(bearing), e * np.sin(bearing), psi_d, np.full(n, kappa), np.full(n, rho)


def _wrap(a, period):
    return (a + period / 2) % period - period / 2


def test_h_never_vanishes_and_points_within_a_right_angle_of_the_final_heading():
    """h . d > 0 at every point (its first component in the final heading's frame), from 1 mm to 1 km."""
    draws = _draws(20000, 1e-3, 1e3)
    h1, _ = _h(draws)
    assert (h1 > 0).all()


def test_far_from_the_target_h_lies_along_the_line_of_sight():
    """Beyond 20 rho sqrt(kappa), within 60 degrees of the final heading's axis: the angle of h is
    the line of sight's (atan2(-y, -x), or its opposite, whichever is nearer psi_d) to 0.01 rad
    (tan delta = tan(bearing) a^2 / (a^2 + kappa rho^2), a >= |p|/2: a relative error below 0.01)."""
    x, y, psi_d, kappa, rho = _draws(20000, 40.0, 1e3)
    line_of_sight = _wrap(np.arctan2(-y, -x) - psi_d, 2 * np.pi)
    axis = _wrap(line_of_sight, np.pi)                  # the end of the line nearer the final heading
    near_axis = np.abs(np.cos(line_of_sight)) >= 0.5
    h1, h2 = _h((x, y, psi_d, kappa, rho))
    delta = np.arctan2(h2, h1)
    assert near_axis.sum() > 10000
    assert np.abs(delta - axis)[near_axis].max() < 0.01


def test_near_the_target_h_is_the_final_heading():
    """Within rho sqrt(kappa) / 10 the angle of h is below 0.01 rad (|a b| / (kappa rho^2) <= 0.005)."""
    draws = _draws(20000, 1e-4, 0.2)
    h1, h2 = _h(draws)
    assert np.abs(np.arctan2(h2, h1)).max() < 0.01
