"""Level decisions by the S-lemma, exactly, when V and tau are quadratic (docs/certificates.md).

"No state with V <= c asks for s tau_i > L_i" (s = +1, -1) is, for f = L_i - s tau_i and
g = c - V, "f >= 0 wherever g >= 0". With quadratic f and g written as [1, x]^T F [1, x] and
[1, x]^T G [1, x] (symmetric rational matrices), a multiplier lambda >= 0 with F - lambda G
positive definite proves it: f(x) > lambda g(x) >= 0 on {g >= 0}. The proof is checked in exact
rational arithmetic (an LDL^T factorization whose pivots are all > 0), so `unsat` is a proof over
the reals, a set that contains every true state (a wrapped angle's range is dropped: sound).
Floating point only proposes lambda. The S-lemma (Yakubovich; g(x) > 0 at x = 0 for c > 0) says
such a lambda exists whenever the claim holds with some margin, so the method is not conservative:
unlike z3's nlsat, it certifies levels as close to the true largest one as the bisection goes.

`sat` carries a witness: the maximizer of s tau_i on {V <= c} from the stationarity condition at
the best lambda, then local searches from a fixed number of starts; it counts only when exact
rational arithmetic gives V <= c and s tau_i > L_i there (and every wrapped angle in [-3, 3],
inside (-pi, pi]). Neither a proof nor such a witness: `unknown`, never certified.
"""
import math
import time
from fractions import Fraction

import numpy as np
import sympy as sp

METHOD = "s-lemma"
LAMBDA_ITERATIONS = 200       # bounded golden-section search for lambda
LAMBDA_DENOMINATOR = 10**12   # lambda is rounded to a rational with at most this denominator
WITNESS_STARTS = 24           # local searches for a witness when the stationary point is not one
WITNESS_SEED = 20261213
ANGLE_INSIDE = Fraction(3)    # a witness's wrapped angle must lie in [-3, 3] (inside (-pi, pi])


def quadratic_matrix(expr, gens):
    """The symmetric rational matrix Q with expr = [1, x]^T Q [1, x] over gens, or None when expr is
    not a polynomial of degree <= 2 in gens with rational coefficients."""
    try:
        poly = sp.Poly(sp.expand(expr), *gens)
    except sp.PolynomialError:
        return None
    if poly.total_degree() > 2:
        return None
    n = len(gens)
    q = [[Fraction(0)] * (n + 1) for _ in range(n + 1)]
    for monom, coeff in poly.terms():
        if not coeff.is_Rational:
            return None
        c = Fraction(int(coeff.p), int(coeff.q))
        idx = [k + 1 for k, e in enumerate(monom) for _ in range(e)] + [0, 0]
        i, j = idx[0], idx[1]
        if i == j:
            q[i][j] += c
        else:
            q[i][j] += c / 2
            q[j][i] += c / 2
    return q


def variables(v, tau):
    """The gens of V and tau (sorted by name), or None when some is not quadratic there."""
    gens = sorted(set().union(v.free_symbols, *[t.free_symbols for t in tau]), key=lambda s: s.name)
    if any(quadratic_matrix(e, gens) is None for e in [v, *tau]):
        return None
    return gens


def applies(v, tau):
    """The method applies when V and every tau_i are quadratic polynomials with rational coefficients."""
    return variables(v, tau) is not None


def positive_definite(m):
    """(True, smallest pivot) when the rational symmetric matrix m is positive definite, by an exact
    LDL^T factorization; (False, the first pivot <= 0) otherwise."""
    a = [row[:] for row in m]
    n = len(a)
    smallest = None
    for k in range(n):
        p = a[k][k]
        if p <= 0:
            return False, p
        smallest = p if smallest is None else min(smallest, p)
        for i in range(k + 1, n):
            f = a[i][k] / p
            if f:
                for j in range(k + 1, n):
                    a[i][j] -= f * a[k][j]
    return True, smallest


def _floats(m):
    return np.array([[float(x) for x in row] for row in m])


def _best_lambda(f, g):
    """lambda in [0, F00 / G00] maximizing the least eigenvalue of F - lambda G (a concave function):
    golden-section search, LAMBDA_ITERATIONS steps. (lambda, that eigenvalue)."""
    ff, gf = _floats(f), _floats(g)
    score = lambda lam: np.linalg.eigvalsh(ff - lam * gf)[0]
    lo, hi = 0.0, max(float(f[0][0]) / float(g[0][0]), 0.0) if g[0][0] > 0 else 1.0
    r = (math.sqrt(5) - 1) / 2
    a, b = hi - r * (hi - lo), lo + r * (hi - lo)
    sa, sb = score(a), score(b)
    for _ in range(LAMBDA_ITERATIONS):
        if hi - lo <= 1e-15 * max(1.0, hi):
            break
        if sa < sb:
            lo, a, sa = a, b, sb
            b = lo + r * (hi - lo)
            sb = score(b)
        else:
            hi, b, sb = b, a, sa
            a = hi - r * (hi - lo)
            sa = score(a)
    lam = (lo + hi) / 2
    return lam, score(lam)


def _quad_value(q, x):
    """[1, x]^T Q [1, x], exactly for Fractions."""
    y = [Fraction(1), *x]
    return sum(q[i][j] * y[i] * y[j] for i in range(len(y)) for j in range(len(y)))


def _rational(x):
    return Fraction(x).limit_denominator(10**15)


def _candidates(f, g, lam, level):
    """Float candidates for the maximizer of -f (= s tau_i - L_i) on {g >= 0}: the stationary point of
    f - lam g, then local searches (SLSQP) from WITNESS_STARTS starts on the ellipsoid."""
    from scipy.optimize import minimize
    ff, gf = _floats(f), _floats(g)
    n = len(ff) - 1
    out = []
    try:
        out.append(-np.linalg.solve(ff[1:, 1:] - lam * gf[1:, 1:], ff[1:, 0] - lam * gf[1:, 0]))
    except np.linalg.LinAlgError:
        pass
    fun = lambda x: ff[0, 0] + 2 * ff[0, 1:] @ x + x @ ff[1:, 1:] @ x
    jac = lambda x: 2 * ff[0, 1:] + 2 * ff[1:, 1:] @ x
    con = {"type": "ineq", "fun": lambda x: gf[0, 0] + 2 * gf[0, 1:] @ x + x @ gf[1:, 1:] @ x,
           "jac": lambda x: 2 * gf[0, 1:] + 2 * gf[1:, 1:] @ x}
    rng = np.random.default_rng(WITNESS_SEED)
    axes = np.sqrt(np.maximum(float(level), 0.0) / np.maximum(-np.diag(gf)[1:], 1e-300))
    starts = list(out)
    for _ in range(WITNESS_STARTS):
        u = rng.normal(size=n)
        starts.append(u / max(np.linalg.norm(u / np.where(axes > 0, axes, 1.0)), 1e-300))
    for x0 in starts:
        if not np.all(np.isfinite(x0)):
            continue
        res = minimize(fun, x0, jac=jac, constraints=[con], method="SLSQP",
                       options={"ftol": 1e-15, "maxiter": 500})
        if np.all(np.isfinite(res.x)):
            out.append(res.x)
    return out


def _witness(f, g, lam, level, gens, wrapped):
    """A state with g >= 0 and f < 0, checked exactly (and each wrapped angle in [-3, 3]), or None."""
    for x in _candidates(f, g, lam, level):
        for shrink in (Fraction(1), Fraction(1) - Fraction(1, 10**9)):
            xr = [_rational(float(t)) * shrink for t in x]
            if any(s in wrapped and abs(xi) > ANGLE_INSIDE for s, xi in zip(gens, xr, strict=True)):
                continue
            if _quad_value(g, xr) >= 0 and _quad_value(f, xr) < 0:
                return xr
    return None


def _str(x):
    return str(sp.Rational(x.numerator, x.denominator))


def _dec(x):
    return sp.Float(sp.Rational(x.numerator, x.denominator), 20).__str__()


def decide(v, t, sign, level, limit, gens, wrapped=frozenset()):
    """One component and sign at one level: a record with verdict unsat (lambda proves it), sat (a
    witness checked exactly) or unknown."""
    t0 = time.perf_counter()
    f = quadratic_matrix(limit - sign * t, gens)
    g = quadratic_matrix(level - v, gens)
    lam, eig = _best_lambda(f, g)
    lam_q = Fraction(max(lam, 0.0)).limit_denominator(LAMBDA_DENOMINATOR)
    m = [[f[i][j] - lam_q * g[i][j] for j in range(len(f))] for i in range(len(f))]
    pd, pivot = positive_definite(m)
    rec = {"solver": METHOD, "verdict": "unknown", "lambda": _str(lam_q), "least_eigenvalue": float(eig),
           "witness": None, "values": None, "reason": ""}
    if pd:
        rec.update(verdict="unsat", smallest_pivot=_str(pivot),
                   certificate=(f"{_str(lam_q)} * ({sp.sstr(level)} - V) <= {sp.sstr(limit)} - ({sign}) * tau, "
                                "for every real state: F - lambda G is positive definite (exact LDL^T)"))
    else:
        w = _witness(f, g, lam, level, gens, wrapped)
        if w is not None:
            # exact rationals (checked as such); values: V and tau_i there, to 20 digits
            rec.update(verdict="sat", witness={s.name: _str(x) for s, x in zip(gens, w, strict=True)},
                       values={"0": _dec(Fraction(level.p, level.q) - _quad_value(g, w)),
                               "1": _dec(sign * (Fraction(limit.p, limit.q) - _quad_value(f, w)))})
        else:
            rec["reason"] = "lambda not proved (least pivot <= 0) and no witness checked exactly"
    rec["seconds"] = round(time.perf_counter() - t0, 4)
    return rec


def decide_level(v, tau, level, limits, wrapped=frozenset(), stop_on_sat=True):
    """certify_roa.decide_level's question by the S-lemma: (verdict, decisions), each decision a record
    with its component and sign; the first sat ends it, any unknown left makes the level unknown."""
    gens = variables(v, tau)
    if gens is None:
        raise ValueError("the S-lemma needs V and tau quadratic with rational coefficients")
    level = sp.Rational(level)
    decisions = []
    for i, (t, lim) in enumerate(zip(tau, limits, strict=True)):
        for sign in (1, -1):
            d = decide(v, t, sign, level, sp.Rational(lim), gens, wrapped)
            decisions.append({"component": i, "sign": sign, **d})
            if d["verdict"] == "sat" and stop_on_sat:
                return "sat", decisions
    if any(d["verdict"] == "sat" for d in decisions):
        return "sat", decisions
    return "unknown" if any(d["verdict"] == "unknown" for d in decisions) else "unsat", decisions
