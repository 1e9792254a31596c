"""Deciding real-arithmetic questions about derived expressions with z3, soundly.

An expression with sin and cos of an angle a is polynomialized as derivations.algebra does it
(sin a -> S__a, cos a -> C__a with S^2 + C^2 = 1; |w| -> A >= 0 with A^2 = w^2) and every
quotient N/D is compared through N*D (with D != 0), so the question z3 decides is over a set that
contains every true state: `unsat` is a proof that no state exists. Where the angle itself also
appears, sound bounds tie it to S and C (RELAXATION_FACTS). A `sat` model is only a candidate:
it counts when the original expression, with the true sin and cos, satisfies the question at
DIGITS digits; otherwise it is excluded and the search goes on.
"""
import time
from dataclasses import dataclass, field
from functools import cache, reduce

import mpmath
import sympy as sp
import z3

from .algebra import smooth_relations, to_polynomial_trig, weighted_sum_of_squares
from .obligations import DIGITS

TIMEOUT = 30.0            # seconds per decision, the default of every caller
MAX_CANDIDATES = 20       # spurious candidates excluded before a decision gives up as unknown
EXCLUDE = sp.Rational(1, 1000)   # half-width of the angle interval a spurious candidate removes
PI_ABOVE = sp.Rational(355, 113)  # > pi: a wrapped angle lies in [-PI_ABOVE, PI_ABOVE]
SOLVER = "z3"

# Each fact holds for every real angle a (Taylor bounds with alternating remainders), or, where
# marked, for a in (-pi, pi], the range of a wrapped angle.
RELAXATION_FACTS = (
    "S^2 + C^2 = 1",
    "S^2 <= a^2                                   (|sin a| <= |a|)",
    "a^2 - a^4/6 <= a S <= a^2 - a^4/6 + a^6/120   (x - x^3/6 <= sin x <= x - x^3/6 + x^5/120, x >= 0; sin odd)",
    "1 - a^2/2 + a^4/24 - a^6/720 <= C <= 1 - a^2/2 + a^4/24",
    "wrapped only: a S >= 0 (sin a has the sign of a on (-pi, pi]) and |a| <= 355/113 (> pi)",
)
# and, only where tanh, log or a fractional power appears (issue 22), derivations.algebra.SMOOTH_FACTS


def z3_version():
    return z3.get_version_string()


def to_z3(expr, variables):
    """A polynomial SymPy expression with rational coefficients as a z3 real term."""
    if expr.is_Symbol:
        return variables[expr]
    if expr.is_Rational:
        return z3.RealVal(expr.p) / z3.RealVal(expr.q) if expr.q != 1 else z3.RealVal(expr.p)
    if expr.is_Add:
        return reduce(lambda a, b: a + b, [to_z3(t, variables) for t in expr.args])
    if expr.is_Mul:
        return reduce(lambda a, b: a * b, [to_z3(t, variables) for t in expr.args])
    if expr.is_Pow and expr.exp.is_Integer and expr.exp > 0:
        return to_z3(expr.base, variables) ** int(expr.exp)
    raise ValueError(f"cannot decide {sp.sstr(expr)}: not a polynomial with rational coefficients")


@dataclass
class Atom:
    """expr OP bound, one conjunct of a question: OP is one of > >= < <= !=."""
    expr: object
    op: str
    bound: object = 0

    def holds(self, value, bound):
        return {">": value > bound, ">=": value >= bound, "<": value < bound, "<=": value <= bound,
                "!=": value != bound}[self.op]


@dataclass
class Question:
    """Is there a state where every atom holds? `wrapped` are the angles known to lie in
    (-pi, pi]; `domain` extra polynomial facts of the state (e > 0) as atoms."""
    atoms: list
    wrapped: frozenset = frozenset()
    domain: list = field(default_factory=list)


@dataclass
class Decision:
    verdict: str            # "sat" (a validated state exists), "unsat" (proof: none), "unknown"
    seconds: float
    smtlib: str             # the exact formula decided (the last solver's assertions)
    witness: dict = None    # {symbol name: decimal string}, validated at DIGITS digits
    values: dict = None     # {atom index: value of its expression at the witness}
    spurious: list = field(default_factory=list)   # rejected candidates, each {name: value}
    reason: str = ""

    def as_record(self):
        return {"solver": SOLVER, "version": z3_version(), "verdict": self.verdict,
                "seconds": round(self.seconds, 4), "smtlib": self.smtlib, "witness": self.witness,
                "values": self.values, "spurious_candidates": self.spurious, "reason": self.reason}


class Encoding:
    """A question polynomialized: z3 variables, the relaxation facts, and the asserted atoms."""

    def __init__(self, question):
        self.question = question
        atoms = list(question.atoms) + list(question.domain)
        exprs = [sp.together(sp.sympify(a.expr) - sp.sympify(a.bound)) for a in atoms]
        poly, gens, ideal, back = to_polynomial_trig(sp.ImmutableMatrix(exprs))
        poly, smooth, smooth_back = smooth_relations(poly)   # tanh, log, b^(p/q): SMOOTH_FACTS
        back = {**back, **smooth_back}
        self.back = back                      # polynomial symbol -> sin(a), cos(a), Abs(w), tanh, log, root
        self.originals = exprs
        syms = (set().union(*[sp.sympify(p).free_symbols for p in poly]) | set(gens)
                | set().union(*[sp.sympify(g).free_symbols for g in ideal])   # |w|'s w may hold a symbol of its own
                | set().union(*[sp.sympify(r).free_symbols for r, _ in smooth]))
        self.variables = {s: z3.Real(s.name) for s in sorted(syms, key=lambda t: t.name)}
        self.facts = []
        for g in ideal:   # g = N/D = 0 exactly when N = 0 and D != 0 (an Abs of w with a gain in a denominator)
            num, den = sp.fraction(sp.together(sp.expand(g)))
            self.facts.append(to_z3(sp.expand(num), self.variables) == 0)
            if den.free_symbols:
                self.facts.append(to_z3(sp.expand(den), self.variables) != 0)
        for rel, op in smooth:
            self.facts += self._relation(rel, op)
        for s, v in self.variables.items():
            if s.is_positive:
                self.facts.append(v > 0)
            elif s.is_nonnegative:
                self.facts.append(v >= 0)
        self.angles = {}      # angle symbol -> (S, C) symbols
        for s, f in back.items():
            if isinstance(f, (sp.sin, sp.cos)):
                sc = self.angles.setdefault(f.args[0], [None, None])
                sc[0 if isinstance(f, sp.sin) else 1] = s
        for a, (s_, c_) in self.angles.items():
            if a in syms:     # the angle appears itself: tie it to S and C
                self.facts += self._angle_facts(self.variables[a], self.variables[s_], self.variables[c_],
                                                a in question.wrapped)
        self.asserted = []
        for atom, p in zip(atoms, poly, strict=True):
            num, den = sp.fraction(sp.cancel(sp.together(p)))
            n_, d_ = to_z3(sp.expand(num), self.variables), to_z3(sp.expand(den), self.variables)
            if atom.op == "!=":
                self.asserted.append(n_ != 0)
                continue
            # N/D op 0  <=>  N*D op 0 with D != 0 (the sign of D^2 is positive)
            prod = n_ * d_ if den != 1 else n_
            self.asserted.append({">": prod > 0, ">=": prod >= 0, "<": prod < 0, "<=": prod <= 0}[atom.op])
            if den != 1:
                self.asserted.append(d_ != 0)

    def _relation(self, expr, op):
        """`expr op 0` for a rational expr, as z3 facts over N and D of expr = N/D (with D != 0)."""
        num, den = sp.fraction(sp.cancel(sp.together(expr)))
        n_, d_ = to_z3(sp.expand(num), self.variables), to_z3(sp.expand(den), self.variables)
        if op == "==":
            return [n_ == 0] + ([d_ != 0] if den != 1 else [])
        prod = n_ * d_ if den != 1 else n_
        return [{">": prod > 0, ">=": prod >= 0, "<": prod < 0, "<=": prod <= 0}[op]] + ([d_ != 0] if den != 1 else [])

    @staticmethod
    def _angle_facts(a, s, c, wrapped):
        q = lambda n, d=1: z3.RealVal(n) / z3.RealVal(d)
        facts = [s * s <= a * a,
                 a * s >= a**2 - a**4 / 6, a * s <= a**2 - a**4 / 6 + a**6 / 120,
                 c >= 1 - a**2 / 2 + a**4 / 24 - a**6 / 720, c <= 1 - a**2 / 2 + a**4 / 24]
        if wrapped:
            facts += [a * s >= 0, a <= q(PI_ABOVE.p, PI_ABOVE.q), a >= -q(PI_ABOVE.p, PI_ABOVE.q)]
        return facts

    def point(self, model):
        """The candidate as values of the original symbols: an angle takes its own value when it
        appears, else atan2(S, C); S, C and A are dropped (the true functions replace them)."""
        with mpmath.workdps(DIGITS + 15):
            vals = {}
            for s, v in self.variables.items():
                val = model.eval(v, model_completion=True)
                vals[s] = _mp(val)
            out = {s: x for s, x in vals.items() if s not in self.back}
            for a, (s_, c_) in self.angles.items():
                if a not in out:
                    out[a] = mpmath.atan2(vals[s_], vals[c_])
            return out

    def validate(self, point):
        """Every atom at DIGITS digits with the true sin, cos and |.|: (all hold, values)."""
        values = {}
        ok = True
        with mpmath.workdps(DIGITS + 15):
            for i, (atom, expr) in enumerate(zip(self.question.atoms + self.question.domain, self.originals,
                                                 strict=True)):
                syms = sorted(expr.free_symbols, key=lambda t: t.name)
                f = sp.lambdify(syms, expr, modules="mpmath")
                try:
                    val = f(*[point[t] for t in syms])
                except ZeroDivisionError:
                    return False, values
                if i < len(self.question.atoms):
                    values[str(i)] = mpmath.nstr(val + mpmath.mpf(sp.Float(atom.bound, DIGITS + 15)), 20)
                ok = ok and atom.holds(val, 0)
        return ok, values

    def exclusion(self, point):
        """A spurious candidate is ruled out by an interval of each angle that appears itself
        (the only place the relaxation is loose), else by a box around it in every variable."""
        free_angles = [a for a in self.angles if a in self.variables]
        around = free_angles or [s for s in self.variables if s not in self.back]
        w = z3.RealVal(EXCLUDE.p) / z3.RealVal(EXCLUDE.q)
        return z3.Or(*[z3.Or(self.variables[s] <= _rational(point[s]) - w, self.variables[s] >= _rational(point[s]) + w)
                       for s in around])


def _mp(val):
    if z3.is_rational_value(val):
        return mpmath.mpf(val.numerator_as_long()) / val.denominator_as_long()
    if z3.is_algebraic_value(val):
        approx = val.approx(DIGITS + 15)
        return mpmath.mpf(approx.numerator_as_long()) / approx.denominator_as_long()
    raise ValueError(f"z3 model value {val} is not a real number")


def _rational(x):
    r = sp.Rational(mpmath.nstr(x, DIGITS))
    return z3.RealVal(r.p) / z3.RealVal(r.q)


def decide(question, timeout=TIMEOUT, extra=()):
    """sat with a validated witness, unsat (a proof over the relaxation), or unknown (timeout or
    too many spurious candidates). `extra` are more z3 facts (a box, in certify_roa)."""
    if not 0 < timeout < float("inf"):      # z3 takes whole milliseconds: inf has none
        raise ValueError(f"timeout: must be a finite number of seconds > 0, got {timeout!r}")
    enc = question if isinstance(question, Encoding) else Encoding(question)
    t0 = time.perf_counter()
    solver = z3.Tactic("qfnra-nlsat").solver()
    solver.add(*enc.facts, *enc.asserted, *extra)
    spurious = []
    while True:
        left = timeout - (time.perf_counter() - t0)
        if left <= 0:
            return Decision("unknown", time.perf_counter() - t0, solver.sexpr(), spurious=spurious,
                            reason=f"timeout after {timeout:g} s")
        solver.set("timeout", max(1, int(left * 1000)))
        result = solver.check()
        spent = time.perf_counter() - t0
        if result == z3.unsat:
            return Decision("unsat", spent, solver.sexpr(), spurious=spurious)
        if result == z3.unknown:
            return Decision("unknown", spent, solver.sexpr(), spurious=spurious,
                            reason=solver.reason_unknown() or f"timeout after {timeout:g} s")
        point = enc.point(solver.model())
        ok, values = enc.validate(point)
        named = {s.name: mpmath.nstr(x, 20) for s, x in sorted(point.items(), key=lambda t: t[0].name)}
        if ok:
            return Decision("sat", spent, solver.sexpr(), witness=named, values=values, spurious=spurious)
        spurious.append(named)
        if len(spurious) >= MAX_CANDIDATES:
            return Decision("unknown", spent, solver.sexpr(), spurious=spurious,
                            reason=f"{MAX_CANDIDATES} spurious candidates in a row")
        solver.add(enc.exclusion(point))


@cache
def positivity(expr, timeout=TIMEOUT):
    """z3's decision whether some state has expr <= 0 (unsat: expr > 0 at every state, a proof), made
    once per (expr, timeout): validate's input checks and the target's obligation ask the same."""
    return decide(Question([Atom(expr, "<=", 0)]), timeout)


def positive_weights(terms, timeout=TIMEOUT):
    """The weights c_i of a target's terms [(c_i, w_i)] that are not shown positive: [(c_i, decision)],
    empty when every one is. A product of positive numbers and symbols is positive by its signs;
    any other weight (1/(1 + e^2), sqrt(1 + e^2), 1 - tanh(w)^2) is positive when z3 proves that no
    state has c_i <= 0 (unsat over the polynomialized weight: a proof). A sat carries the validated
    state where c_i <= 0; an unknown is not a proof either."""
    left = []
    for c, _ in terms:
        factors = sp.Mul.make_args(c)
        if all((f.is_Rational and f > 0) or (f.is_Symbol and f.is_positive)
               or (f.is_Pow and f.base.is_Symbol and f.base.is_positive and f.exp.is_Integer) for f in factors):
            continue
        d = positivity(c, timeout)
        if d.verdict != "unsat":
            left.append((c, d))
    return left


def decided_sum_of_squares(expr, timeout=TIMEOUT):
    """(terms, not_shown) of a target -sum c_i w_i^2 with weight functions: the first candidate form
    (derivations.algebra.weighted_sum_of_squares) whose every weight is shown positive, with
    not_shown empty; else the form as written with the weights not shown positive, each with z3's
    decision; (None, None) when expr has no such form at all."""
    candidates = weighted_sum_of_squares(expr)
    if not candidates:
        return None, None
    last = None
    for terms in candidates:
        left = positive_weights(terms, timeout)
        if not left:
            return terms, []
        last = (terms, left)
    return last
