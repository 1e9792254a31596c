"""Exact simplification of rational trigonometric expressions.

sin(a) and cos(a) of each angle symbol become polynomial variables S_a, C_a; numerator and
denominator are reduced modulo S_a**2 + C_a**2 - 1 (a Groebner basis, since the angles are
independent). A numerator reduces to 0 exactly when the expression vanishes identically, so
`is_identically_zero` is a decision procedure, not a heuristic like `simplify`.
"""
import sympy as sp


def _angles(expr):
    return sorted({f.args[0] for f in expr.atoms(sp.sin, sp.cos)}, key=sp.default_sort_key)


def _opaque_abs(expr):
    """|a| becomes a non-negative symbol A with A**2 = a**2: cancellable, never expanded. |a| and
    |-a|, and args that expand alike (|c (x + y)| and |c x + c y|), share one A: a V-dot with the
    damping at the virtual control has |alpha| both as the law wrote it and as SymPy expanded it."""
    found = sorted(expr.atoms(sp.Abs), key=sp.default_sort_key)
    keys = {}
    for f in found:
        key = sp.expand(f.args[0])
        keys[f] = -key if key.could_extract_minus_sign() else key
    distinct = sorted(set(keys.values()), key=sp.default_sort_key)
    symbol = {k: sp.Symbol(f"A__{i}", nonnegative=True) for i, k in enumerate(distinct)}
    return expr.xreplace({f: symbol[keys[f]] for f in found}), [(symbol[k], k) for k in distinct]


def to_polynomial_trig(expr):
    """(polynomial form, generators, ideal, back-substitution) of `expr`: sin a, cos a of each
    angle symbol become S__a, C__a with S__a^2 + C__a^2 - 1 in the ideal, and each |w| an A with
    A^2 - w^2 in it. Every real state maps to a point of the ideal's variety (the certificates of
    derivations/certify_smt.py rely on that to call an unsat a proof)."""
    expr = sp.expand_trig(sp.sympify(expr))
    expr, absolutes = _opaque_abs(expr)
    angles = _angles(expr)
    for a in angles:
        if not a.is_Symbol:
            raise ValueError(f"trigonometric argument {a} is not a symbol after expand_trig")
    sc = {}
    for a in angles:
        sc[sp.sin(a)] = sp.Symbol(f"S__{a}", real=True)
        sc[sp.cos(a)] = sp.Symbol(f"C__{a}", real=True)
    # the A's come first in the lex order: A**2 - a**2 has a leading term prime to the others'
    gens = [a_sym for a_sym, _ in absolutes]
    ideal = [a_sym**2 - sp.expand(arg.xreplace(sc))**2 for a_sym, arg in absolutes]
    for a in angles:
        s_, c_ = sc[sp.sin(a)], sc[sp.cos(a)]
        gens += [s_, c_]
        ideal.append(s_**2 + c_**2 - 1)
    back = {val: key for key, val in sc.items()}
    back.update({a_sym: sp.Abs(arg) for a_sym, arg in absolutes})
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
    poly, gens, ideal, back = to_polynomial_trig(expr)
    num, den = sp.fraction(sp.cancel(sp.together(poly)))
    num, den = _reduce(num, gens, ideal), _reduce(den, gens, ideal)
    out = sp.cancel(num / den) if num != 0 else sp.Integer(0)
    if gens and out != 0:
        n2, d2 = sp.fraction(out)
        out = _reduce(n2, gens, ideal) / _reduce(d2, gens, ideal)
    return out.xreplace(back)


def is_identically_zero(expr):
    expr = _canon_powers(sp.sympify(expr))
    poly, gens, ideal, _ = to_polynomial_trig(expr)
    num, _ = sp.fraction(sp.cancel(sp.together(poly)))
    return _reduce(num, gens, ideal) == 0


def negative_sum_of_squares(expr):
    """Structural sign check: expr is a sum of -c_i * w_i**2, each c_i provably non-negative.

    Returns the list of (c_i, w_i) or None when expr is not of that form. Expanded, each term
    must be a negative number times non-negative weights (to odd powers: they make c_i) times even
    powers of any factors (they make w_i), e.g. -2*k3*z_u**2 is (2*k3, z_u). A weight is a
    positive or non-negative symbol, an |x|, or a sum of products of those and positive numbers
    (|u| + |alpha_u|: a damping cancelled at the virtual control, derivations/damping.py).
    """
    found = _squares(sp.Add.make_args(sp.expand(expr)))
    if found is not None:
        return found
    # else the terms as written, each expanded only if it is not itself -c w**2: a square of a
    # difference, -c (x - x_hat)**2, is kept whole where expanding it leaves cross terms
    found = []
    for t in sp.Add.make_args(expr):
        one = _squares((t,)) or _squares(sp.Add.make_args(sp.expand(t)))
        if one is None:
            return None
        found += one
    return found or None


def _squares(terms):
    """[(c_i, w_i)] of terms each -c_i w_i**2 (a negative number, non-negative weights to odd powers,
    even powers of any factors), or None."""
    found = []
    for t in terms:
        coeff, factors = t.as_coeff_mul()
        if not (coeff.is_Rational and coeff < 0):
            return None
        c, w = [-coeff], []
        for f in factors:
            base, exp = (f.base, f.exp) if f.is_Pow else (f, sp.Integer(1))
            if exp.is_Integer and exp > 0 and exp % 2 == 0:
                w.append(base ** (exp // 2))
            elif nonnegative_by_form(f):    # a weight: k3, |u|, 1/(1 + |p|^2/ell^2)
                c.append(f)
            else:
                return None
        if not w:
            return None
        found.append((sp.Mul(*c), sp.Mul(*w)))
    return found or None


def nonnegative_by_form(f):
    """f >= 0 by its form: a positive or non-negative symbol, an |x|, a positive number, a positive
    even power, a non-negative base to a positive integer power, a positive base to any integer
    power, or sums and products of these."""
    if f.is_Symbol:
        return bool(f.is_positive or f.is_nonnegative)
    if isinstance(f, sp.Abs) or (f.is_Rational and f > 0):
        return True
    if f.is_Pow and f.exp.is_Integer:
        return (f.exp > 0 and (f.exp % 2 == 0 or nonnegative_by_form(f.base))) or positive_by_form(f.base)
    if f.is_Mul or f.is_Add:
        return all(nonnegative_by_form(g) for g in f.args)
    return False


def positive_by_form(f):
    """f > 0 by its form: a positive symbol or number, a product of positive factors, a positive
    base to an integer power, or a sum of non-negative terms one of which is positive (1 + x^2/ell^2)."""
    if f.is_Symbol:
        return bool(f.is_positive)
    if f.is_Rational:
        return f > 0
    if f.is_Pow and f.exp.is_Integer:
        return positive_by_form(f.base)
    if f.is_Mul:
        return all(positive_by_form(g) for g in f.args)
    if f.is_Add:
        return all(nonnegative_by_form(g) for g in f.args) and any(positive_by_form(g) for g in f.args)
    return False


def undecided_minors(mass):
    """(i, minor) for each leading principal minor of M (1-based order i) not provably positive by
    its signs: the constraints beyond signs that the C and the scenario check at run time."""
    mass = sp.Matrix(mass)
    minors = ((i, canonical(mass[:i, :i].det())) for i in range(1, mass.shape[0] + 1))
    return [(i, minor) for i, minor in minors if not minor.is_positive]


# --------------------------------------------------------------------------- smooth bounded functions
# Issue 22 item 4: tanh, log and fractional powers become polynomial variables with the algebraic and
# sign relations that every real state satisfies (so an unsat over them is still a proof):
SMOOTH_FACTS = (
    "T = tanh(w): T^2 < 1, T w >= 0 (the sign of w), T^2 <= w^2 (|tanh w| <= |w|)",
    "R = b^(1/q) for a power b^(p/q) (written R^p): R^q = b, R >= 0 (validate refuses a base not shown >= 0)",
    "L = log(b), b > 0: L <= b - 1 and b L >= b - 1 (1 - 1/b <= log b <= b - 1)",
)


def _is_fractional_power(node):
    return node.is_Pow and node.exp.is_Rational and not node.exp.is_Integer


def smooth_relations(expr):
    """(expr with each tanh(w), log(b) and b^(p/q) replaced by a variable, [(relation, op)], back):
    the relations of SMOOTH_FACTS as expressions `relation op 0` (op one of == < <= >=), polynomial
    or rational in the variables, and back maps each variable to the function it stands for. The
    innermost function is replaced first, so an argument is already polynomial when its own
    function is. Different arguments give independent variables: sound for a proof, and a candidate
    that the relation misses is caught when it is evaluated with the true functions."""
    table, relations, back = {}, [], {}

    def var(key, make, original):
        if key not in table:
            sym = make(len(table))
            table[key] = sym
            back[sym] = original
            return sym, True
        return table[key], False

    def walk(node):
        if node.is_Atom:
            return node
        args = tuple(walk(a) for a in node.args)
        original = node
        node = node.func(*args) if args != node.args else node
        if isinstance(node, sp.tanh):
            w = node.args[0]
            t, new = var(("tanh", w), lambda i: sp.Symbol(f"T__{i}", real=True), original)
            if new:
                relations.extend([(t**2 - 1, "<"), (t * w, ">="), (t**2 - w**2, "<=")])
            return t
        if isinstance(node, sp.log):
            b = node.args[0]
            lg, new = var(("log", b), lambda i: sp.Symbol(f"L__{i}", real=True), original)
            if new:
                relations.extend([(b, ">"), (lg - b + 1, "<="), (b * lg - b + 1, ">=")])
            return lg
        if _is_fractional_power(node):
            b, p, q = node.base, node.exp.p, node.exp.q
            root, new = var(("root", b, q), lambda i: sp.Symbol(f"R__{i}", nonnegative=True),
                            sp.Pow(original.base, sp.Rational(1, q)))
            if new:
                relations.append((root**q - b, "=="))
            return root**p
        return node

    return walk(sp.sympify(expr)), relations, back


def weighted_sum_of_squares(expr):
    """The candidate structures of a target -sum c_i w_i^2 whose weights c_i are any factors, not
    only positive symbols, one per form of expr: expanded, then as written (so -(1 - tanh(w)**2)*z**2
    keeps its weight). In each, every term is a number times even powers (they make w_i) times the
    rest, and c_i is minus that number times the rest (so -(1 - e)*x**2, which SymPy writes
    (e - 1)*x**2, has c_i = 1 - e). Returns a list of [(c_i, w_i)], possibly empty; whether the c_i
    are positive is decided elsewhere (derivations.certify_smt.decided_sum_of_squares)."""
    out = []
    for form in (sp.expand(expr), sp.sympify(expr)):
        found = []
        for t in sp.Add.make_args(form):
            coeff, factors = t.as_coeff_mul()
            c, w = [-coeff], []
            for f in factors:
                if f.is_Pow and f.exp.is_Integer and f.exp > 0 and f.exp % 2 == 0:
                    w.append(f.base ** (f.exp // 2))
                else:
                    c.append(f)
            if not coeff.is_Rational or not w:
                found = None
                break
            found.append((sp.Mul(*c), sp.Mul(*w)))
        if found and found not in out:
            out.append(found)
    return out
