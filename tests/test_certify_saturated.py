"""derivations/certify_saturated.py: the region of attraction where the forces are clipped.

- A hand-solved shell. x_dot = a x + sigma, tau = -(a + k) x, sigma = clip(tau, -L, L), V = x^2/2:
  V-dot_sat = a x^2 + x clip(-(a + k) x) is -k x^2 while |x| <= L/(a + k) and a x^2 - L |x| beyond,
  negative exactly while |x| < L/a. So every C below (L/a)^2/2 is proved, every C above it has a
  witness (C = 2 itself too: V-dot_sat = 0 at |x| = 2), and C* sits just below it.
- The s(t) = clip(t) - t bounds hold every value of t's interval (50-digit points).
- Section 4's Cartesian law under make certify's limits: V-dot_sat recomputed here from the generated
  CasADi functions (V's gradient, the plant under the clipped tau) agrees with the pieces; it is
  negative at random states of the proved shell; the witness above C* has V-dot_sat >= 0 there too.
"""
import random

import mpmath
import numpy as np
import pytest
import sympy as sp

from derivations import certify_saturated as cs
from tests.reference import ROOT

x = sp.Symbol("x", real=True)
A, K, L = sp.Integer(1), sp.Integer(1), sp.Integer(2)      # c* = (L/(a+k))^2/2 = 1/2, C_true = (L/a)^2/2 = 2


def _shell(level, inner=sp.Rational(1, 2)):
    v, rate, g, tau = x**2 / 2, -K * x**2 + 0 * x, [x], [-(A + K) * x]
    # rate is V-dot under tau: x (a x + tau) = -k x^2
    return cs.decide_shell(v, rate, g, tau, [L], frozenset(), inner, level)


def test_the_hand_solved_shell_is_proved_below_and_refuted_above_its_true_level():
    assert _shell(sp.Rational(19, 10))[0] == "unsat"
    verdict, rec = _shell(sp.Rational(21, 10))
    assert verdict == "sat"
    point = sp.Rational(rec[0]["witness"]["x"])
    assert abs(point) >= L / A and point**2 / 2 <= sp.Rational(21, 10)
    res = cs.largest_shell(x**2 / 2, -K * x**2, [x], [-(A + K) * x], [L], frozenset(), sp.Rational(1, 2))
    assert res["verdict"] == "certified"
    assert sp.Rational(2) * (1 - cs.REL_TOL) <= sp.Rational(res["c_sat"]) < 2 <= sp.Rational(res["not_certified_at"])


def test_the_clip_bounds_hold_every_value_of_the_interval():
    rng = random.Random(5)
    lim = sp.Rational(7, 3)
    lo = np.array([rng.uniform(-6, 6) for _ in range(500)])
    hi = lo + np.array([rng.choice([0.0, 1e-6, 0.3, 4.0]) * rng.random() for _ in range(500)])
    s_lo, s_hi = cs._s_bounds(lo, hi, lim)
    with mpmath.workdps(50):
        big = mpmath.mpf(7) / 3
        for i in range(500):
            for _ in range(4):
                t = mpmath.mpf(lo[i]) + (mpmath.mpf(hi[i]) - mpmath.mpf(lo[i])) * rng.random()
                s = min(max(t, -big), big) - t
                assert s_lo[i] <= s <= s_hi[i], (lo[i], hi[i], t, s, s_lo[i], s_hi[i])


@pytest.fixture(scope="module")
def section4():
    from derivations import certify
    from derivations.certify_vdot import scenario_values
    from derivations.pipeline import context
    from derivations.spec import load_spec
    spec = load_spec(str(ROOT / "specs" / "yang.py"))
    ctx = context(spec)
    limits = certify.scenario_limits(ROOT / "scenarios" / "campaign-section4.toml", spec)[0]
    derived = ctx.laws["cartesian"]
    values = scenario_values(ctx)
    return ctx, derived, limits, values, cs.pieces(ctx, derived, values)


def _casadi_rate(law, limits):
    """V-dot under the clipped forces from the generated CasADi functions: grad_s V . plant(s, clip(tau))."""
    import casadi

    import auvpolar.generated as g
    from auvpolar import scenario
    scn = scenario.load(ROOT / "scenarios" / "campaign-section4.toml").with_law(law)
    s = casadi.SX.sym("s", 6)
    v = g.load(f"lyapunov_{law}")(s, scn.p, scn.k, 0.0)[0]
    tau = g.load(f"tau_{law}")(s, scn.p, scn.k, 0.0)
    lim = casadi.DM([float(x) for x in limits])
    s_dot = g.load("plant")(s, casadi.fmin(casadi.fmax(tau, -lim), lim), scn.p)
    return casadi.Function("v_dot_sat", [s], [v, casadi.dot(casadi.gradient(v, s), s_dot)])


def _state(derived, values, point):
    """(x, y, psi, u, v, r) of a point in the body-frame errors (x_b, y_b, epsilon_psi, z_u, z_v, z_r), psi_d = 0:
    nu = z + alpha(q), alpha the law's own definition."""
    psi = float(point["epsilon_psi"])
    xb, yb = float(point["x_b"]), float(point["y_b"])
    x, y = np.cos(psi) * xb - np.sin(psi) * yb, np.sin(psi) * xb + np.cos(psi) * yb
    alpha = _alpha(derived, values)(x, y, psi, psi)          # epsilon_psi = psi at psi_d = 0
    return [x, y, psi, *(float(point[f"z_{n}"]) + float(a) for n, a in zip("uvr", alpha, strict=True))]


_ALPHA = {}


def _alpha(derived, values):
    law = derived.spec
    if law.name not in _ALPHA:
        expr = [a.xreplace({**values, sp.Symbol("psi_d", real=True): 0}) for a in law.alpha]
        _ALPHA[law.name] = sp.lambdify(list(law.coordinates), expr, "math")
    return _ALPHA[law.name]


def test_section4s_shell_proved_at_twice_c_star_and_refuted_beyond_as_casadi_computes(section4):
    ctx, derived, limits, values, (v, rate, g, tau, _) = section4
    c_star = sp.Rational(15271, 12500)                # roa-saturation's c* for this law and these limits
    names = sorted(v.free_symbols, key=lambda q: q.name)
    assert [n.name for n in names] == ["epsilon_psi", "x_b", "y_b", "z_r", "z_u", "z_v"]
    wrapped = frozenset(s for s in names if s.name == "epsilon_psi")
    f = _casadi_rate("cartesian", limits)
    # proved at 2 c*: V-dot_sat < 0 at random states of the shell, computed by CasADi
    assert cs.decide_shell(v, rate, g, tau, limits, wrapped, c_star, 2 * c_star)[0] == "unsat"
    rng = np.random.default_rng(3)
    a = np.array([float(sp.Poly(v, *names).coeff_monomial(n**2)) for n in names])
    v_f, vdot_f = cs._functions(names, v, rate, g, tau, limits)
    checked = 0
    while checked < 60:
        d = rng.normal(size=6)
        w = d / np.linalg.norm(d) * np.sqrt(rng.uniform(float(c_star), float(2 * c_star)) / a)   # V(w) = the level
        point = dict(zip([n.name for n in names], w, strict=True))
        if abs(point["epsilon_psi"]) > np.pi:
            continue
        v_cas, rate_cas = (float(x) for x in f(_state(derived, values, point)))
        assert v_cas == pytest.approx(float(v_f(list(w))), rel=1e-9)
        assert rate_cas == pytest.approx(float(vdot_f(list(w), 1)[0]), rel=1e-7, abs=1e-9)
        assert rate_cas < 0
        checked += 1
    # refuted at 8 c*: the witness's V-dot_sat is >= 0 by CasADi too
    verdict, rec = cs.decide_shell(v, rate, g, tau, limits, wrapped, c_star, 8 * c_star)
    assert verdict == "sat"
    point = {k: float(sp.Rational(x)) for k, x in rec[0]["witness"].items()}
    v_cas, rate_cas = (float(x) for x in f(_state(derived, values, point)))
    assert float(c_star) <= v_cas <= float(8 * c_star) and rate_cas >= -1e-9
    assert rate_cas == pytest.approx(float(sp.Float(rec[0]["values"]["V_dot_sat"])), rel=1e-7)


@pytest.mark.slow
def test_section4s_certified_shell_survives_a_search_for_a_counterexample_and_is_near_the_true_level(section4):
    """The whole bisection (about 2 min): no state of {c* <= V <= C*} that SLSQP finds, maximizing the
    CasADi V-dot under the clipped forces from 40 starts, has V-dot_sat >= 0; and C* is at least
    0.7 of the smallest level where that search does find one (measured: 0.765)."""
    from scipy.optimize import minimize
    ctx, derived, limits, values, (v, *_rest) = section4
    c_star = sp.Rational(15271, 12500)
    rec = cs.certify(ctx, derived, limits, {"verdict": "holds", "c_star": str(c_star)})
    assert rec["verdict"] == "holds" and rec["initial_set"]["semi_axes"]["x"] > 0
    c_sat = float(sp.Rational(rec["c_sat"]))
    names = sorted(v.free_symbols, key=lambda q: q.name)
    a = np.array([float(sp.Poly(v, *names).coeff_monomial(n**2)) for n in names])
    f = _casadi_rate("cartesian", limits)
    rng = np.random.default_rng(11)
    bounds = [(-np.pi, np.pi) if n.name == "epsilon_psi" else (None, None) for n in names]

    def at(w):
        return [float(x) for x in f(_state(derived, values, dict(zip([n.name for n in names], w, strict=True))))]

    def worst(level, starts=40):
        best = -np.inf
        for _ in range(starts):
            d = rng.normal(size=6)
            w0 = d / np.linalg.norm(d) * np.sqrt(level / a)
            if abs(w0[0]) > np.pi:
                continue
            res = minimize(lambda w: -at(w)[1], w0, method="SLSQP", bounds=bounds,
                           constraints=[{"type": "eq", "fun": lambda w: at(w)[0] - level}],
                           options={"maxiter": 300, "ftol": 1e-12})
            if abs(at(res.x)[0] - level) <= 1e-6 * level:
                best = max(best, at(res.x)[1])
        return best

    for level in np.linspace(float(c_star), c_sat, 5):
        assert worst(level) < 0, level
    lo, hi = c_sat, 4 * c_sat
    assert worst(hi) >= 0
    while hi - lo > 1e-2 * hi:
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if worst(mid) >= 0 else (mid, hi)
    assert c_sat >= 0.7 * hi, (c_sat, hi)
