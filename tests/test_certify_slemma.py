"""Level decisions by the S-lemma (derivations/certify_slemma.py): a hand example with its true largest
level, refusals above it, and the Cartesian law's certified level against an independent search."""
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp

from derivations import certify_roa, certify_slemma

x, y = sp.symbols("x y", real=True)
# V = x^2 + y^2; tau_1 = x y (max c/2 on {V <= c}), tau_2 = x + y^2 (max c + 1/4 at x = 1/2,
# y^2 = c - 1/4; min -sqrt(c) at x = -sqrt(c), and sqrt(c) <= c + 1/4): with L = (1, 2) the
# levels hold up to c = 2 and c = 7/4, so the true largest level is 7/4, set by tau_2 (a convex
# function maximized: not a convex problem).
V_HAND = x**2 + y**2
TAU_HAND = [x * y, x + y**2]
L_HAND = [sp.Integer(1), sp.Integer(2)]
C_HAND = sp.Rational(7, 4)


def test_exact_positive_definiteness():
    F = Fraction
    assert certify_slemma.positive_definite([[F(2), F(1)], [F(1), F(2)]]) == (True, F(3, 2))
    assert certify_slemma.positive_definite([[F(1), F(2)], [F(2), F(1)]])[0] is False
    # x^2 + x y + 2 = [1, x, y]^T Q [1, x, y]
    q = certify_slemma.quadratic_matrix(x**2 + x * y + 2, [x, y])
    assert q == [[2, 0, 0], [0, 1, F(1, 2)], [0, F(1, 2), 0]]


def test_proves_the_hand_level_just_below_the_true_one():
    level = C_HAND - sp.Rational(1, 100)
    verdict, decisions = certify_slemma.decide_level(V_HAND, TAU_HAND, level, L_HAND)
    assert verdict == "unsat" and len(decisions) == 4
    for d in decisions:
        # the certificate re-checked here: L_i - s tau_i - lambda (c - V) is positive definite
        i, s, lam = d["component"], d["sign"], sp.Rational(d["lambda"])
        assert lam >= 0
        form = sp.expand(L_HAND[i] - s * TAU_HAND[i] - lam * (level - V_HAND))
        m = sp.Matrix(certify_slemma.quadratic_matrix(form, [x, y]))
        assert m.is_positive_definite


def test_refuses_the_hand_level_just_above_the_true_one():
    level = C_HAND + sp.Rational(1, 100)
    verdict, decisions = certify_slemma.decide_level(V_HAND, TAU_HAND, level, L_HAND, stop_on_sat=False)
    assert verdict == "sat"
    # tau_1 still holds there (c/2 < 1); tau_2 > 2 has the witness near x = 1/2, y^2 = c - 1/4
    assert {(d["component"], d["sign"]): d["verdict"] for d in decisions} == {
        (0, 1): "unsat", (0, -1): "unsat", (1, 1): "sat", (1, -1): "unsat"}
    w = next(d["witness"] for d in decisions if d["verdict"] == "sat")
    wx, wy = sp.Rational(w["x"]), sp.Rational(w["y"])
    assert wx**2 + wy**2 <= level and wx + wy**2 > 2
    assert abs(wx - sp.Rational(1, 2)) < sp.Rational(1, 100)
    # tau_1 alone: the true level is 2, refused just above it
    verdict, _ = certify_slemma.decide_level(V_HAND, TAU_HAND[:1], 2 + sp.Rational(1, 100), L_HAND[:1])
    assert verdict == "sat"


def test_bisection_ends_within_its_tolerance_below_the_hand_level():
    res = certify_roa.largest_level(V_HAND, TAU_HAND, L_HAND, frozenset(), decider=certify_slemma.decide_level,
                                    rel_tol=certify_roa.SLEMMA_REL_TOL)
    c_star, hi = sp.Rational(res["c_star"]), sp.Rational(res["not_certified_at"])
    assert res["verdict"] == "certified"
    assert (1 - certify_roa.SLEMMA_REL_TOL) * C_HAND <= c_star < C_HAND <= hi
    # the bisection 1, 2, 3/2, 7/4 lands on the true level itself, where max tau_2 = L_2: no strict
    # certificate and no state beyond the limit, so unknown (never certified), and the search goes below
    assert hi == C_HAND and res["not_certified_verdict"] == "unknown"
    assert {s["level"]: s["verdict"] for s in res["steps"]}["2"] == "sat"


def test_not_quadratic_is_not_decided():
    assert not certify_slemma.applies(x**2, [x**3])
    assert not certify_slemma.applies(x**2, [sp.sin(x)])
    with pytest.raises(ValueError, match="quadratic"):
        certify_slemma.decide_level(x**2, [x**3], 1, [1])


# --------------------------------------------------------------------------- the Cartesian law
@pytest.fixture(scope="module")
def cartesian():
    from derivations import certify, certify_vdot
    from derivations.pipeline import context
    from specs.yang import SPEC
    ctx = context(SPEC)
    limits = certify.scenario_limits("scenarios/campaign-section4.toml", SPEC)[0]
    rec = certify_roa.certify(ctx, ctx.laws["cartesian"], limits, with_z3=False)
    v, tau = certify_roa.in_errors(ctx, ctx.laws["cartesian"], certify_vdot.scenario_values(ctx))
    return rec, v, tau, limits


def _violation(v, tau, limits, level, seed=7, starts=40):
    """Independent of the S-lemma: SLSQP maximizes |tau_i| / L_i on V = level from random starts;
    the best state, scaled into {V <= level} and checked in exact rationals, or None."""
    from scipy.optimize import minimize
    gens = sorted(v.free_symbols, key=lambda s: s.name)
    a = np.array([float(sp.Poly(v, *gens).coeff_monomial(g**2)) for g in gens])
    fv = sp.lambdify(gens, v)
    rng = np.random.default_rng(seed)
    for i, (t, lim) in enumerate(zip(tau, limits, strict=True)):
        ft, gt = sp.lambdify(gens, t), sp.lambdify(gens, [sp.diff(t, g) for g in gens])
        for _ in range(starts):
            u = rng.normal(size=len(gens))
            x0 = u / np.sqrt(np.dot(a, u * u) / float(level))
            for s in (1, -1):
                r = minimize(lambda z, s=s, ft=ft: -s * ft(*z), x0, method="SLSQP",
                             jac=lambda z, s=s, gt=gt: -s * np.array(gt(*z)),
                             constraints=[{"type": "ineq", "fun": lambda z: float(level) - np.dot(a, z * z),
                                           "jac": lambda z: -2 * a * z}], options={"ftol": 1e-14, "maxiter": 300})
                zs = r.x * (1 - 1e-9) / max(1.0, np.sqrt(fv(*r.x) / float(level)))
                state = {g: sp.Rational(Fraction(float(z)).limit_denominator(10**12))
                         for g, z in zip(gens, zs, strict=True)}
                if v.xreplace(state) <= level and abs(t.xreplace(state)) > lim:
                    return i, state
    return None


@pytest.mark.slow
def test_cartesian_level_below_the_true_one_and_close(cartesian):
    rec, v, tau, limits = cartesian
    assert rec["verdict"] == "holds" and rec["method"] == "s-lemma" and "z3" not in rec
    c_star = sp.Rational(rec["c_star"])
    # the search finds a state beyond the limits just above c*: c_true < 1.002 c* (so c* > 0.998 c_true)
    above = c_star * sp.Rational(1002, 1000)
    found = _violation(v, tau, limits, above)
    assert found is not None and found[0] == 2          # tau_r sets the level
    # and none at c* itself (a check, not a proof: the proof is the S-lemma's)
    assert _violation(v, tau, limits, c_star, starts=10) is None
    # by hand: on the (epsilon_psi, z_r) plane tau_r = -g . w is linear and V = w^T D w, so
    # max |tau_r| on {V <= c} there is sqrt(c g^T D^-1 g): that plane alone bounds the level by
    # L_r^2 / (g^T D^-1 g) = 1.22168...
    eps, z_r = sp.Symbol("epsilon_psi", real=True), sp.Symbol("z_r", real=True)
    p_t, p_v = sp.Poly(tau[2], *sorted(v.free_symbols, key=lambda s: s.name)), sp.Poly(v, eps, z_r)
    g = [p_t.coeff_monomial(eps), p_t.coeff_monomial(z_r)]
    d = [p_v.coeff_monomial(eps**2), p_v.coeff_monomial(z_r**2)]
    c_plane = limits[2]**2 / (g[0]**2 / d[0] + g[1]**2 / d[1])
    assert c_star < c_plane < sp.Rational(rec["not_certified_at"])
    assert c_star >= (1 - certify_roa.SLEMMA_REL_TOL) * c_plane
    # the certified starts at rest grew with c*
    assert rec["initial_set"]["level"] == rec["c_star"]


def test_the_two_methods_must_agree():
    step = lambda level, verdict: {"level": level, "verdict": verdict}
    slemma = {"steps": [step("1", "unsat"), step("2", "sat")]}
    certify_roa._consistent(slemma, {"steps": [step("1/2", "unsat"), step("1", "unknown")]})
    with pytest.raises(RuntimeError, match="disagree"):       # z3 proving a level the S-lemma refuted
        certify_roa._consistent(slemma, {"steps": [step("2", "unsat")]})
    with pytest.raises(RuntimeError, match="disagree"):       # a z3 witness below a level the S-lemma proved
        certify_roa._consistent(slemma, {"steps": [step("1/2", "sat")]})
