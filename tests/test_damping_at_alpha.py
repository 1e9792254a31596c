"""derivations/damping.py: the damping cancelled at the virtual control, and the non-negative weights
of derivations.algebra's sign structure that its V-dot terms need.

- the identity z (|u| u - |a| a) = (|u| + |a|)/2 (z^2 + (|u| - |a|)^2), u = z + a, checked at random
  points in floating point and at 50 digits (no SymPy), and the term's sign: never positive;
- at_virtual_control on the BlueROV2 Heavy's model: the error-dynamics term is -(D(nu) nu - D(alpha)
  alpha) at random states (D evaluated by hand from von Benzon's table, not from the model), and
  weight z^T (M z_dot term) equals the V-dot terms at those states;
- the sign structure accepts |x| and non-negative symbols as weights and still refuses a weight of
  no sign; the helper refuses a damping that is not diagonal or not increasing, naming the component.
"""
import random

import mpmath
import pytest
import sympy as sp

from derivations import damping
from derivations.algebra import negative_sum_of_squares
from derivations.spec import SpecError
from specs import bluerov2


def _gap(z, a):
    u = z + a
    return z * (abs(u) * u - abs(a) * a)


def _identity(z, a):
    u = z + a
    return (abs(u) + abs(a)) / 2 * (z**2 + (abs(u) - abs(a))**2)


def test_the_identity_and_the_sign_at_random_points():
    rng = random.Random(3)
    mpmath.mp.dps = 50
    for _ in range(2000):
        z, a = (rng.uniform(-5, 5) * 10 ** rng.randint(-3, 2) for _ in range(2))
        assert _gap(z, a) >= 0
        exact_z, exact_a = mpmath.mpf(z), mpmath.mpf(a)
        assert abs(_gap(exact_z, exact_a) - _identity(exact_z, exact_a)) <= mpmath.mpf(10) ** -40 * (
            1 + abs(_gap(exact_z, exact_a)))


def _by_hand(values, w, i):
    """von Benzon's Table A1 damping, component i at velocity w: (d + d_q |w|) w."""
    lin, quad = [("d_u", "d_uu"), ("d_v", "d_vv"), ("d_r", "d_rr")][i]
    return (values[lin] + values[quad] * abs(w)) * w


def test_the_term_cancels_the_damping_at_alpha_on_the_bluerov2():
    model = bluerov2.MODEL
    syms = {d.name: d.symbol for d in model.parameters}
    a = sp.symbols("a_u a_v a_r", real=True)
    lam = sp.Symbol("lam", positive=True)
    out = damping.at_virtual_control(model, sp.Matrix(a), lam)
    rng = random.Random(5)
    values = {"d_u": 13.7, "d_v": 0.0, "d_r": 0.0, "d_uu": 141.0, "d_vv": 217.0, "d_rr": 1.5}
    for _ in range(200):
        z = [rng.uniform(-2, 2) for _ in range(3)]
        al = [rng.uniform(-2, 2) for _ in range(3)]
        at = {**{syms[k]: v for k, v in values.items()}, **dict(zip(model.z, z, strict=True)),
              **dict(zip(a, al, strict=True)), lam: 0.05}
        term = [float(c.xreplace(at)) for c in out.m_z_dot]
        for i in range(3):
            expect = -(_by_hand(values, z[i] + al[i], i) - _by_hand(values, al[i], i))
            assert term[i] == pytest.approx(expect, rel=1e-12, abs=1e-12)
        power = sum(zi * ti for zi, ti in zip(z, term, strict=True))
        assert float(out.v_dot.xreplace(at)) == pytest.approx(0.05 * power, rel=1e-10, abs=1e-12)
        assert float(out.v_dot.xreplace(at)) <= 1e-12


def test_weights_non_negative_by_form():
    z, x = sp.symbols("z x", real=True)
    lam = sp.Symbol("lam", positive=True)
    d_v = sp.Symbol("d_v", nonnegative=True)
    w = sp.Symbol("w", real=True)
    mean = (sp.Abs(z + x) + sp.Abs(x)) / 2
    found = negative_sum_of_squares(-lam * mean * z**2 - lam * mean * (sp.Abs(z + x) - sp.Abs(x))**2
                                    - d_v * z**2)
    assert found is not None and len(found) == 3 and (d_v, z) in found
    assert negative_sum_of_squares(-w * z**2) is None                # w has no sign
    assert negative_sum_of_squares(-(sp.Abs(x) - 1) * z**2) is None  # a difference has no sign
    # a positive base to a negative power: the bounded observer's 1/(1 + |p|^2/ell^2)
    ell = sp.Symbol("ell", positive=True)
    shaped = 1 / (1 + (x**2 + z**2) / ell**2)
    [(c, w_)] = negative_sum_of_squares(-lam * shaped * x**2)
    assert w_ == x and sp.simplify(c - lam * shaped) == 0
    assert negative_sum_of_squares(-lam * x**2 / (1 - x**2 / ell**2)) is None    # 1 - x^2/ell^2 has no sign
    assert negative_sum_of_squares(-lam * x**2 / w) is None


def _model_with(damping_vector):
    from dataclasses import replace
    return replace(bluerov2.MODEL, damping=damping_vector)


def test_a_damping_that_is_not_diagonal_or_not_increasing_is_refused():
    u, v, r = bluerov2.MODEL.nu
    d_u = next(d.symbol for d in bluerov2.MODEL.parameters if d.name == "d_u")
    with pytest.raises(SpecError, match=r"damping component 0 .*free of nu"):
        damping.components(_model_with(sp.Matrix([d_u * u * v, 0 * v, 0 * r])))
    with pytest.raises(SpecError, match=r"damping component 1: the linear coefficient -d_u .*increase"):
        damping.components(_model_with(sp.Matrix([d_u * u, -d_u * v, 0 * r])))
