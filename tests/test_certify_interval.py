"""derivations/certify_interval.py: the interval enclosures contain every value the expression takes
in the box (checked at random points of random boxes, at 50 digits), and the branch and bound finds
the largest level of hand-solved problems:

- V = x^2 + y^2, tau = x |x| + y^2, limit L: on the circle x^2 + y^2 = r^2 the largest |tau| is r^2
  (x >= 0: x^2 + y^2; x < 0: y^2 - x^2 <= r^2), so c* = L exactly: every level below L is proved,
  every level above has a witness, L itself (where the limit is touched) is not proved;
- V = x^2, tau = 3 sin(x) + cos(2 x): max over |x| <= sqrt(c) found against a dense grid.
"""
import random
from functools import partial

import mpmath
import numpy as np
import pytest
import sympy as sp

from derivations import certify_interval as ci
from derivations import certify_roa as cr

x, y, w = sp.symbols("x y w", real=True)


def _boxes(rng, n, spread):
    lo = np.array([rng.uniform(-spread, spread) for _ in range(n)])
    width = np.array([rng.choice([1e-9, 1e-3, 0.5, 3.0, 9.0]) * rng.random() for _ in range(n)])
    return lo, lo + width


@pytest.mark.parametrize("expr", [
    x * sp.Abs(x) + y**2,
    sp.Rational(141, 10) * x * sp.Abs(x / 10 - y) - sp.Rational(2, 3) * y**3 + x**4 / 7,
    3 * sp.sin(x) * sp.cos(y) + sp.cos(2 * x - y) ** 2,
    (x - y) ** 5 / (1 + 0 * x) - x * y * sp.Abs(sp.sin(x * y)),
    1 / (x**2 + 1) + sp.Abs(y) ** 3,
])
def test_the_enclosure_holds_every_value_of_the_box(expr):
    rng = random.Random(str(expr))
    n = 400
    (xl, xh), (yl, yh) = _boxes(rng, n, 6.0), _boxes(rng, n, 6.0)
    lo, hi = ci.enclosure(expr, {x: (xl, xh), y: (yl, yh)})
    f = sp.lambdify((x, y), expr, "mpmath")
    with mpmath.workdps(50):
        for i in range(n):
            for _ in range(5):
                px = mpmath.mpf(xl[i]) + (mpmath.mpf(xh[i]) - mpmath.mpf(xl[i])) * rng.random()
                py = mpmath.mpf(yl[i]) + (mpmath.mpf(yh[i]) - mpmath.mpf(yl[i])) * rng.random()
                val = f(px, py)
                assert lo[i] <= val <= hi[i], (expr, i, xl[i], xh[i], yl[i], yh[i], val, lo[i], hi[i])


def test_sin_and_cos_take_their_extrema_inside_the_interval():
    lo, hi = np.array([1.0, -2.0, 4.0, 0.1]), np.array([2.0, -1.0, 5.0, 0.2])
    s_lo, s_hi = ci.enclosure(sp.sin(w), {w: (lo, hi)})
    c_lo, c_hi = ci.enclosure(sp.cos(w), {w: (lo, hi)})
    assert s_hi[0] == 1.0 and s_lo[1] == -1.0 and c_lo[0] >= np.cos(2.0) - 1e-15
    # cos rises on [pi, 2 pi]: no extremum in [4, 5], the enclosure is its end values, outward
    assert c_lo[2] < np.cos(4.0) and c_hi[2] > np.cos(5.0) and c_lo[2] > -1 and c_hi[2] < 1
    assert s_lo[3] <= np.sin(0.1) and s_hi[3] >= np.sin(0.2) and s_hi[3] - s_lo[3] < 0.1


def test_an_unsupported_function_is_refused():
    assert not ci.applies(x**2, [sp.exp(x)], {x: 1})
    assert not ci.applies(x**2, [sp.sqrt(x)], {x: 1})
    assert not ci.applies(x**2, [x * y], {x: 1})             # y is not bounded by V
    assert ci.applies(x**2 + y**2, [x * sp.Abs(y)], {x: 1, y: 1})


def _largest(v, tau, limits, rel_tol=sp.Rational(1, 200)):
    return cr.largest_level(v, tau, limits, [], decider=partial(ci.decide_level, box_of=cr.level_box),
                            rel_tol=rel_tol)


@pytest.mark.parametrize("limit", [sp.Rational(3, 2), sp.Integer(7)])
def test_the_largest_level_of_a_hand_solved_problem(limit):
    res = _largest(x**2 + y**2, [x * sp.Abs(x) + y**2], [limit])
    lo, hi = sp.Rational(res["c_star"]), sp.Rational(res["not_certified_at"])
    assert res["verdict"] == "certified" and lo < limit <= hi and lo > limit * (1 - sp.Rational(1, 100))
    for step in res["steps"]:
        level = sp.Rational(step["level"])
        assert (step["verdict"] == "unsat") == (level < limit), step["level"]
        if level > limit:
            assert step["verdict"] == "sat"
            d = step["decisions"][0]
            pt = {x: sp.Rational(d["witness"]["x"]), y: sp.Rational(d["witness"]["y"])}
            assert (x**2 + y**2).xreplace(pt) <= level and abs((x * sp.Abs(x) + y**2).xreplace(pt)) > limit
    # at c = L the limit is reached on the set's boundary: never proved
    assert ci.decide_level(x**2 + y**2, [x * sp.Abs(x) + y**2], limit, [limit], [], cr.level_box)[0] != "unsat"


def test_a_trigonometric_limit_against_a_grid():
    tau = 3 * sp.sin(x) + sp.cos(2 * x)
    limit = sp.Rational(5, 2)
    res = _largest(x**2, [tau], [limit])
    grid = np.linspace(0, 4, 400001)
    f = np.abs(3 * np.sin(grid) + np.cos(2 * grid)) + 0 * grid
    g = np.abs(3 * np.sin(-grid) + np.cos(-2 * grid))
    first = grid[np.argmax(np.maximum(f, g) > float(limit))]      # |tau| first exceeds L at |x| = first
    lo, hi = float(sp.Rational(res["c_star"])), float(sp.Rational(res["not_certified_at"]))
    assert lo <= first**2 <= hi * (1 + 1e-6) and hi - lo <= 0.01 * hi


@pytest.fixture(scope="module")
def roa_of():
    from derivations.certify import scenario_limits
    from derivations.pipeline import context
    from derivations.spec import load_spec

    def run(spec_path, scenario, law, **kw):
        spec = load_spec(spec_path)
        ctx = context(spec)
        limits, _ = scenario_limits(scenario, spec)
        rec = cr.certify(ctx, ctx.laws[law], limits, timeout=5, **kw)
        v, tau = cr.in_errors(ctx, ctx.laws[law], cr.scenario_values(ctx))
        return rec, v, tau, limits
    return run


@pytest.mark.slow          # tests/slow_tests.py
def test_section4_cartesian_within_ten_percent_of_the_s_lemma(roa_of, root):
    """Section 4's Cartesian law, V and tau quadratic: the S-lemma's c* is exact to 1/1000
    (docs/certificates.md); the interval method, made to decide it, certifies a level below it and
    within 10 % of it, and has a validated witness above it."""
    exact, _, _, _ = roa_of(root / "specs" / "yang.py", root / "scenarios" / "campaign-section4.toml", "cartesian",
                            with_z3=False)
    rec, _, _, _ = roa_of(root / "specs" / "yang.py", root / "scenarios" / "campaign-section4.toml", "cartesian",
                          with_slemma=False, with_z3=False)
    assert exact["method"] != rec["method"] == ci.METHOD
    c_exact, c_iv = sp.Rational(exact["c_star"]), sp.Rational(rec["c_star"])
    refuted = [sp.Rational(s["level"]) for s in rec["steps"] if s["verdict"] == "sat"]
    assert c_iv <= c_exact * (1 + sp.Rational(1, 1000)) and c_iv >= sp.Rational(9, 10) * c_exact, (c_iv, c_exact)
    assert refuted and min(refuted) > c_exact


@pytest.mark.slow          # tests/slow_tests.py
def test_the_bluerov2_cartesian_level_where_z3_decides_none(roa_of, root):
    """The BlueROV2's Cartesian law, whose tau holds the |.| of quadratic damping: the interval method
    certifies a level c* > 1 (z3 alone certified none, at any level), 4,000 states drawn in
    {V <= c*} (of 100,000 in its box, 8 % of which the ellipsoid fills in 6 dimensions) stay within the
    limits, and c* is within 10 % of the smallest level with a witness, which is checked here exactly in
    V and at 50 digits in tau."""
    rec, v, tau, limits = roa_of(root / "specs" / "bluerov2.py", root / "scenarios" / "bluerov2-heavy.toml",
                                 "cartesian", with_z3=False)
    assert rec["method"] == ci.METHOD and rec["verdict"] == "holds"
    c = sp.Rational(rec["c_star"])
    assert c > 1
    box = cr.level_box(v, c)
    names = sorted(box, key=lambda s: s.name)
    rng = np.random.default_rng(7)
    pts = rng.uniform(-1, 1, (100000, len(names))) * np.array([float(box[s]) for s in names])
    v_f = sp.lambdify(names, v, "numpy")
    pts = pts[v_f(*pts.T) <= float(c)][:4000]
    assert len(pts) == 4000
    for t, lim in zip(tau, limits, strict=True):
        assert np.abs(sp.lambdify(names, t, "numpy")(*pts.T)).max() <= float(lim)
    # the witness bisection's upper end: c* within 10 % of it, and its witness checked here
    top = sp.Rational(rec["refuted_at"])
    assert c < top and c >= sp.Rational(9, 10) * top, (c, top)
    step = next(s for s in rec["witness_steps"] if s["level"] == rec["refuted_at"])
    d = step["decisions"][0]
    pt = {s: sp.Rational(d["witness"][s.name]) for s in names}
    assert step["verdict"] == "sat" and v.xreplace(pt) <= top
    assert abs(sp.N(tau[d["component"]].xreplace(pt), 50)) > limits[d["component"]]


def test_pythagoras_is_an_identity_and_reduces_only_where_it_can():
    """sin^2 -> 1 - cos^2 outside and inside |.|; a sin(psi) left inside a |.| (a rotated current
    estimate) leaves the polynomial unreduced rather than failing. Checked at 50 digits at random points."""
    psi, a, b = sp.symbols("psi a b", real=True)
    reducible = sp.sin(psi)**2 * a + sp.Abs(sp.sin(psi)**2 + b) + sp.cos(psi)**2
    kept = sp.Abs(a * sp.cos(psi) + b * sp.sin(psi)) * sp.sin(psi)**2 + sp.Abs(sp.sin(psi)**2 - b)
    r1, r2 = cr.pythagoras(reducible, psi), cr.pythagoras(kept, psi)
    assert not r1.has(sp.sin(psi))                     # every sin was squared: all gone
    # the |.| holding sin(psi) is kept whole; the other |.|'s sin^2 is rewritten inside it
    assert r2.has(sp.Abs(a * sp.cos(psi) + b * sp.sin(psi))) and r2.has(sp.Abs(b + sp.cos(psi)**2 - 1))
    rng = random.Random(2)
    for expr, out in ((reducible, r1), (kept, r2)):
        for _ in range(20):
            point = {s: sp.Rational(rng.uniform(-3, 3)) for s in (psi, a, b)}
            assert abs(sp.N(expr.xreplace(point), 50) - sp.N(out.xreplace(point), 50)) < 1e-40
