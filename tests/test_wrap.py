"""derivations.spec.Wrap, the angle error to (-pi, pi] a chart and a backstepping law may use: exact on
numbers (Wrap(0) = 0 where a target point is substituted), numeric under lambdify by the generated
code's rule (to_casadi.wrap_angle, evaluated here through CasADi), derivative 1; and the relaxation
that lets z3 decide a V-dot holding a law's own Wrap (certify_vdot.relaxed_wraps): a free variable in
(-pi, pi], whose witnesses count only when they are states."""
import math

import casadi as ca
import mpmath
import numpy as np
import pytest
import sympy as sp

from derivations import certify_vdot
from derivations.certify_smt import Atom, Question, decide
from derivations.spec import Wrap
from derivations.to_casadi import wrap_angle

a, b = sp.symbols("a b", real=True)


def _by_hand(v):
    """(-pi, pi] by repeated steps of 2 pi, the definition, in 50-digit arithmetic."""
    with mpmath.workdps(50):
        v = mpmath.mpf(v)
        while v > mpmath.pi:
            v -= 2 * mpmath.pi
        while v <= -mpmath.pi:
            v += 2 * mpmath.pi
        return v


@pytest.mark.parametrize("value", [0, sp.pi, -sp.pi, 4, -4, sp.Rational(7, 2) * sp.pi, sp.Rational(-17, 2),
                                   sp.Rational(-1, 3)])
def test_wrap_of_a_number_is_exact(value):
    got = Wrap(value)
    assert got.is_number and not got.has(Wrap)
    with mpmath.workdps(50):
        assert abs(mpmath.mpf(sp.N(got, 50)) - _by_hand(sp.N(value, 50))) < mpmath.mpf(10) ** -40
    assert Wrap(sp.pi) == sp.pi and Wrap(-sp.pi) == sp.pi and Wrap(3 * sp.pi) == sp.pi     # the half-open end


def test_wrap_stays_symbolic_and_differentiates_as_its_argument():
    assert Wrap(a - b).has(Wrap) and Wrap(a - b).subs({a: 1, b: 1}) == 0
    assert sp.diff(Wrap(a - b) ** 2 / 2, a) == Wrap(a - b)
    assert sp.diff(Wrap(3 * a), a) == 3


def test_lambdify_evaluates_wrap_as_the_generated_code_does():
    x = ca.SX.sym("x")
    generated = ca.Function("w", [x], [wrap_angle(x)])
    values = np.linspace(-20, 20, 801)
    with_numpy = sp.lambdify([a], Wrap(a), modules="numpy")(values)
    with_mpmath = sp.lambdify([a], Wrap(a), modules="mpmath")
    for v, n in zip(values, with_numpy, strict=True):
        assert n == pytest.approx(float(generated(v)), abs=1e-12)
        assert float(with_mpmath(mpmath.mpf(v))) == pytest.approx(float(_by_hand(v)), abs=1e-12)
        assert -math.pi < n <= math.pi + 1e-12


def test_a_relaxed_question_proves_what_holds_for_every_wrap_value():
    """-Wrap(a - b)^2 - b^2 <= 0 whatever the wrap's value: unsat, a proof."""
    v_dot, relaxed = certify_vdot.relaxed_wraps(-Wrap(a - b) ** 2 - b**2)
    assert not v_dot.has(Wrap) and list(relaxed.values()) == [a - b]
    assert decide(Question([Atom(v_dot, ">", 0)], frozenset(relaxed)), 10).verdict == "unsat"


def test_a_relaxed_witness_counts_only_where_it_is_a_state():
    _, relaxed = certify_vdot.relaxed_wraps(Wrap(a - b))
    (var,) = relaxed
    assert certify_vdot.relaxed_witness_holds({var.name: "1", "a": "3", "b": "2"}, relaxed)
    # wrap(3 + 2 - 2 pi) = -1.283..., not 1
    assert not certify_vdot.relaxed_witness_holds({var.name: "1", "a": "3", "b": "-2"}, relaxed)
    # a left unset: no state is constructed, so the witness is not taken
    assert not certify_vdot.relaxed_witness_holds({var.name: "1", "b": "2"}, relaxed)


def test_a_name_the_relaxation_would_take_is_refused():
    taken = sp.Symbol("wrap_0", real=True)
    with pytest.raises(ValueError, match="wrap_0"):
        certify_vdot.relaxed_wraps(Wrap(a) + taken)
