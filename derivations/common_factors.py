"""Sums rewritten with their common factors taken out, for kernels whose op count matters.

The controller's call and the closed loop (to_sx(..., factor=True)) pay for every op, so
`d_u u - k1 m_u u - k3 u` costs less as `(d_u - k1 m_u - k3) u`. `factored` does it for every
spec at once: a sum's terms are split into a state-free coefficient and a monomial of varying
factors; terms with the same monomial add their coefficients; then, greedily (a multivariate
Horner pass), the varying factor shared by the most terms is taken out of them and both parts
recurse; last, a state-free factor common to every coefficient of a sum is taken out. Terms
with a late factor (sin, cos: a function of the state) are left out of the pass, so the factoring
adds no op to the critical path: the call is bound by its op count and its critical path both
(its ~200 instructions are more than the reorder buffer holds twice). Each step is an identity
of rational functions, so a result changes by rounding only.
"""
from collections import Counter

import sympy as sp


def factored(expr, fixed):
    """expr (or each entry of a matrix) with its sums' common factors taken out.

    fixed: the state-free symbols; only the other factors are taken out of terms, a state-free
    coefficient stays with its term (or goes out when every term of the sum has it)."""
    fixed = frozenset(fixed)
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(lambda c: _factored(c, fixed))
    return _factored(sp.sympify(expr), fixed)


def _factored(expr, fixed):
    # a quotient (N / e) distributes over N's terms, so that each term's e cancels where it can
    expr = sp.expand(expr)
    if not expr.is_Add or expr.free_symbols <= fixed:
        return expr
    by_monomial = {}      # dict keeps the terms' order: the result does not depend on hashing
    for term in expr.args:
        coeff, monomial = _split(term, fixed)
        by_monomial.setdefault(monomial, []).append(coeff)
    # a state-free sum as one term of its common factor: (k2 k5 + 1) / m_r, not k2 k5 / m_r + 1 / m_r
    entries = [(sp.factor_terms(sp.Add(*coeffs)), dict(monomial)) for monomial, coeffs in by_monomial.items()]
    # a factor taken out of a term with a late factor (sin(phi): a function of the state) would
    # put a product after it, on the call's critical path; such terms keep their own product,
    # whose early factors meet before the late one (to_sx's trees)
    early = [(c, m) for c, m in entries if not _late(m)]
    late = [c * sp.Mul(*(b ** x for b, x in m.items())) for c, m in entries if _late(m)]
    return sp.Add(_horner(early), *late) if early else sp.Add(*late)


def _late(monomial):
    return any(not base.is_Symbol for base in monomial)


def _split(term, fixed):
    """(state-free coefficient, varying monomial as sorted (base, integer exponent) pairs)."""
    coeff, monomial = [], Counter()
    for f in sp.Mul.make_args(term):
        if f.free_symbols <= fixed:
            coeff.append(f)
        elif f.is_Pow and f.exp.is_Integer:
            monomial[f.base] += int(f.exp)
        else:
            monomial[f] += 1
    return sp.Mul(*coeff), tuple(sorted(monomial.items(), key=lambda be: sp.default_sort_key(be[0])))


def _horner(entries):
    """Sum of coeff * monomial over entries, the most shared varying factor taken out first.

    A factor is a base and the sign of its exponent (e in e*u and e**2*v, 1/e in u/e and v/e**2);
    the smallest power the terms share goes out. Ties go to a denominator (a division saved is
    worth more than a product), then to the earlier base in SymPy's sort order."""
    counts = Counter((base, exp > 0) for _, monomial in entries for base, exp in monomial.items())
    if not counts or max(counts.values()) < 2:
        return _with_common_coefficient(entries)
    by_base = sorted(counts.items(), key=lambda kv: sp.default_sort_key(kv[0][0]))
    (base, positive), _ = max(by_base, key=lambda kv: (kv[1], not kv[0][1]))   # max keeps the first
    has = lambda m: base in m and (m[base] > 0) == positive
    inside, outside = [(c, m) for c, m in entries if has(m)], [(c, m) for c, m in entries if not has(m)]
    power = min(abs(m[base]) for _, m in inside) * (1 if positive else -1)
    reduced = [(c, {b: x - power * (b == base) for b, x in m.items() if b != base or x != power})
               for c, m in inside]
    taken_out = base ** power * _horner(reduced)
    return sp.Add(taken_out, _horner(outside)) if outside else taken_out


def _negative(c):
    """Whether -c is the cheaper form of a state-free coefficient: a negative product, or a sum
    of negative terms only (-k2 k5 - 1)."""
    return all(t.could_extract_minus_sign() for t in sp.Add.make_args(c))


def _with_common_coefficient(entries):
    """The sum of entries that share no varying factor: terms whose coefficients are equal up to
    sign share it (c x - c y = c (x - y)), then a state-free factor every coefficient has goes out.
    Signs go to the front of each term, where the sum that takes the term subtracts it."""
    groups = {}
    for c, m in entries:
        sign = -1 if _negative(c) else 1
        groups.setdefault(sign * c, []).append((sign, sp.Mul(*(b ** x for b, x in m.items()))))
    terms = []        # (sign, state-free coefficient, varying part)
    for c, signed in groups.items():
        sign = -1 if all(s < 0 for s, _ in signed) else 1     # -c x - c y = -(c (x + y))
        terms.append((sign, c, sp.Add(*(sign * s * m for s, m in signed))))
    if len(terms) > 1:
        splits = [c.as_coeff_mul() for _, c, _ in terms]
        common = Counter(splits[0][1])
        for _, factors in splits[1:]:
            common &= Counter(factors)
        numbers = {n for n, _ in splits}
        outer = (numbers.pop() if len(numbers) == 1 else 1) * sp.Mul(*common.elements())
        sign = -1 if all(s < 0 for s, _, _ in terms) else 1
        if outer != 1 or sign < 0:
            return sign * outer * sp.Add(*(sign * s * (c / outer) * v for s, c, v in terms))
    return sp.Add(*(sp.Mul(s, c, v) for s, c, v in terms))
