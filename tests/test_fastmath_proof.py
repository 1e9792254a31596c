"""The proved parts of the inline maths proposal (bench/proposals/fastmath_proof.py), re-checked by
independent computations: the exactness of k * C by multiplying in double and comparing with the
exact product, the polynomial error bounds against mpmath at 40 digits on a dense grid (the bound
must hold there, and be tight: within 3x of the largest sampled error, so a bound that is true
only because it is vacuous fails too)."""
from fractions import Fraction
import random

import mpmath as mp
import numpy as np
import pytest

from bench.proposals import fastmath_proof as proof


def test_reduction_parts_have_the_counted_bits():
    c = proof.constants()
    # a hand count: the parts are the 33-bit chunks of pi/2 fdlibm documents, so at most 33 bits
    parts = proof.reduction_products_exact(20)
    assert set(parts) == {"pio2_1", "pio2_2", "pio2_3"} and max(parts.values()) <= 33
    for name in parts:
        v = c[name]
        # the significand of the double, shifted so the last set bit is bit 0, is odd and < 2^bits
        n = abs(v.numerator) * (2 ** 1100) // v.denominator
        while n % 2 == 0:
            n //= 2
        assert n.bit_length() == parts[name]
    with pytest.raises(AssertionError, match="pio2_2"):
        proof.reduction_products_exact(53 - parts["pio2_2"] + 1)


def test_products_are_exact_in_double_for_every_k_below_2_20():
    c = proof.constants()
    rng = random.Random(10)
    ks = [1, 2, 3, 2 ** 20 - 1, -(2 ** 20 - 1), 2 ** 19 + 1] + [rng.randrange(-(2 ** 20) + 1, 2 ** 20) for _ in range(20000)]
    for name in ("pio2_1", "pio2_2", "pio2_3"):
        part = float(c[name])
        prods = np.array(ks, dtype=np.float64) * part
        assert all(Fraction(float(pr)) == k * c[name] for k, pr in zip(ks, prods)), name
    # and the bit count is what makes it so: with more bits in k some product rounds
    part = float(c["pio2_2"])
    big = [rng.randrange(2 ** 40, 2 ** 41) | 1 for _ in range(200)]
    assert any(Fraction(float(k) * part) != k * c["pio2_2"] for k in big)


def _sampled(kind):
    mp.mp.dps = 40
    c = proof.constants()
    ys = [mp.mpf(i) / 4000 * mp.mpf(float(proof.Y_MAX)) for i in range(1, 4001)]
    worst = mp.mpf(0)
    for y in ys:
        z = y * y
        if kind == "sin":
            poly = y * (1 + sum(mp.mpf(c[f"S{i}"].numerator) / c[f"S{i}"].denominator * z ** i for i in range(1, 7)))
            ref = mp.sin(y)
        else:
            poly = 1 - z / 2 + sum(mp.mpf(c[f"C{i}"].numerator) / c[f"C{i}"].denominator * z ** (i + 1) for i in range(1, 7))
            ref = mp.cos(y)
        worst = max(worst, abs(poly - ref) / abs(ref))
    return float(worst)


@pytest.mark.parametrize("kind, bound", [("sin", proof.sin_poly_error), ("cos", proof.cos_poly_error)])
def test_polynomial_bound_holds_and_is_tight(kind, bound):
    proved = float(bound())
    sampled = _sampled(kind)
    assert sampled <= proved <= 3 * sampled, (kind, sampled, proved)
    assert proved < 2 ** -56   # what the ulp budget of issue 10 leaves the polynomial


def test_the_c_kernels_meet_the_proved_bound_where_no_reduction_rounds():
    """|x| <= pi/4: am_reduce's k is 0 and y = x exactly, so the C's error against mpmath must stay
    within the polynomial plus evaluation bounds (relative, in u)."""
    from bench import clibs
    fm = clibs.fastmath()
    rng = np.random.default_rng(10)
    x = np.concatenate([rng.uniform(2 ** -26, np.pi / 4, 6000), 2.0 ** rng.uniform(-26, -1, 2000),
                        np.nextafter(np.pi / 4, 0) - np.arange(200) * 2 ** -53])
    x = np.concatenate([x, -x])
    out = np.empty_like(x)
    mp.mp.dps = 30
    for which, fn, bound in ((0, mp.sin, proof.sin_poly_error() / proof.U + proof.sin_eval_error()),
                             (1, mp.cos, proof.cos_poly_error() / proof.U + proof.cos_eval_error())):
        fm.bench_fm_eval(which, 1, len(x), clibs.ptr(x), clibs.ptr(x), clibs.ptr(out))
        worst = max(abs(mp.mpf(float(o)) - fn(mp.mpf(float(v)))) / abs(fn(mp.mpf(float(v)))) for o, v in zip(out, x))
        assert float(worst) * 2 ** 53 <= float(bound), (which, float(worst) * 2 ** 53, float(bound))
