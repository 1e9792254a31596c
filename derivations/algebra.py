"""Exact simplification of rational trigonometric expressions.

sin(a) and cos(a) of each angle symbol become polynomial variables S_a, C_a; numerator and
denominator are reduced modulo S_a**2 + C_a**2 - 1 (a Groebner basis, since the angles are
independent). A numerator reduces to 0 exactly when the expression vanishes identically, so
`is_identically_zero` is a decision procedure, not a heuristic like `simplify`.
"""
import sympy as sp

from . import symbols as sy


def _angles(expr):
    return sorted({f.args[0] for f in expr.atoms(sp.sin, sp.cos)}, key=sp.default_sort_key)


def _to_polynomial_trig(expr):
    expr = sp.expand_trig(sp.sympify(expr))
    angles = _angles(expr)
    for a in angles:
        if not a.is_Symbol:
            raise ValueError(f"trigonometric argument {a} is not a symbol after expand_trig")
    sc = {}
    for a in angles:
        sc[sp.sin(a)] = sp.Symbol(f"S__{a}", real=True)
        sc[sp.cos(a)] = sp.Symbol(f"C__{a}", real=True)
    gens = []
    ideal = []
    for a in angles:
        s_, c_ = sc[sp.sin(a)], sc[sp.cos(a)]
        gens += [s_, c_]
        ideal.append(s_**2 + c_**2 - 1)
    back = {val: key for key, val in sc.items()}
    return expr.xreplace(sc), gens, ideal, back


def _reduce(poly_expr, gens, ideal):
    poly_expr = sp.expand(poly_expr)
    if not gens or poly_expr == 0:
        return poly_expr
    _, rem = sp.reduced(poly_expr, ideal, *gens, order="lex")
    return sp.expand(rem)


def _canon_powers(expr):
    """Reduce the base of every fractional power first, so sqrt(e**2*(sin**2+cos**2)) is e."""
    def fix(node):
        return sp.Pow(canonical(node.base), node.exp)
    return expr.replace(lambda n: n.is_Pow and not n.exp.is_Integer, fix)


def canonical(expr):
    """A normal form: reduced numerator over reduced denominator, trig functions restored."""
    expr = _canon_powers(sp.sympify(expr))
    poly, gens, ideal, back = _to_polynomial_trig(expr)
    num, den = sp.fraction(sp.cancel(sp.together(poly)))
    num, den = _reduce(num, gens, ideal), _reduce(den, gens, ideal)
    out = sp.cancel(num / den) if num != 0 else sp.Integer(0)
    if gens and out != 0:
        n2, d2 = sp.fraction(out)
        out = _reduce(n2, gens, ideal) / _reduce(d2, gens, ideal)
    return out.xreplace(back)


def is_identically_zero(expr):
    expr = _canon_powers(sp.sympify(expr))
    poly, gens, ideal, _ = _to_polynomial_trig(expr)
    num, _ = sp.fraction(sp.cancel(sp.together(poly)))
    return _reduce(num, gens, ideal) == 0


def pretty(expr):
    """A short readable form for the report; the verdicts never depend on it."""
    expr = canonical(expr)
    return sp.factor_terms(sp.collect(sp.expand(expr), [sy.z_u, sy.z_v, sy.z_r, sy.u, sy.v, sy.r]))


def negative_sum_of_squares(expr, gains=sy.GAINS):
    """Structural sign check: expr is a sum of -k_i * w_i**2 with positive gain symbols k_i.

    Returns the list of (k_i, w_i) or None when expr is not of that form. Expanded, each
    term must be -1 times one gain times even powers (or squares) of other factors.
    """
    terms = sp.Add.make_args(sp.expand(expr))
    found = []
    for t in terms:
        coeff, factors = t.as_coeff_mul()
        if coeff != -1:
            return None
        ks = [f for f in factors if f in gains]
        rest = [f for f in factors if f not in gains]
        if len(ks) != 1 or not rest:
            return None
        for f in rest:
            if not (f.is_Pow and f.exp.is_Integer and f.exp > 0 and f.exp % 2 == 0):
                return None
        w = sp.Mul(*[f.base ** (f.exp // 2) for f in rest])
        found.append((ks[0], w))
    return found or None
