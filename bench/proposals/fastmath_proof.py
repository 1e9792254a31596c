"""The parts of the accuracy proof of fastmath.h's sin and cos that are done (issue 10), in exact
rational arithmetic on the constants as the C header spells them (read from it: one source).

Proved here:
- `reduction_products_exact`: k * C is exact for every integer |k| < 2^K and each part C of the
  three-part pi/2 of am_reduce, because C's significand has at most 53 - K significant bits (its
  trailing zero bits, counted exactly).
- `sin_poly_error` / `cos_poly_error`: the approximation error of the two polynomials on the reduced
  interval |y| <= Y (Y a rational above pi/4), rigorously: with z = y^2, poly(y)/y - sin(y)/y and
  poly_c(y) - cos(y) are power series in z whose first coefficients are exact rationals (the double
  coefficients minus 1/(2n+1)! or 1/(2n)!, the series' own terms up to z^15) and whose tail is alternating with decreasing terms for
  z <= 1, so bounded by its first term. The polynomial part is bounded on [0, Y^2] piece by piece by
  its exact Taylor expansion at each piece's midpoint (a polynomial's expansion is finite: no
  remainder). Relative to the result: |y|/|sin y| <= 1/(1 - Y^2/6) and cos y >= 1 - Y^2/2.

- `sin_eval_error` / `cos_eval_error`: the rounding errors of the two kernels for an exact double y
  on 2^-26 <= |y| <= Y, a priori, monomial by monomial with Higham's gamma_n (exact rationals).

Not proved (so the inline maths stay a proposal): the rounding of am_reduce's two last subtractions (about 2u relative, which with the
final rounding leaves no room under 3 ulp: the reduction needs a double-double tail as fdlibm's
__kernel_sin(x, y, iy) takes), the lower bound of |x - k pi/2| over the doubles of each binade
(continued fractions of 2^e/pi) that turns the pi/2 tail's absolute error into ulps, the round-to-
nearest of k near half-integers, and the libm fallback above AM_TRIG_MAX, below 2^-26 and for
NaN/Inf. See README.md.

Run: .venv/bin/python -m bench.proposals.fastmath_proof
"""
from fractions import Fraction
from math import factorial
from pathlib import Path
import re

HEADER = Path(__file__).with_name("fastmath.h")
U = Fraction(1, 2 ** 53)            # the unit roundoff of binary64, round to nearest
Y_MAX = Fraction(7854, 10000)       # above pi/4 = 0.78539816...: the reduced interval's end
SERIES_TERMS = 16                   # the series of sin and cos kept exactly; the rest is the tail


def constants(path=HEADER):
    """{name: exact value} of every `NAME = literal` in the header."""
    text = Path(path).read_text()
    return {m[1]: Fraction(float(m[2])) for m in re.finditer(r"\b(\w+)\s*=\s*([-+]?\d\.\d+e[-+]\d+)", text)}


def significant_bits(c):
    """The number of bits between the leading and the last non-zero bit of the double c."""
    num, den = c.numerator, c.denominator
    assert den & (den - 1) == 0, "a double is dyadic"
    num = abs(num)
    return num.bit_length() - (num & -num).bit_length() + 1


def reduction_products_exact(k_bits=20, path=HEADER):
    """{part: significant bits}; raises unless k * part is exact for |k| < 2^k_bits."""
    c = constants(path)
    parts = {n: significant_bits(c[n]) for n in ("pio2_1", "pio2_2", "pio2_3")}
    for name, bits in parts.items():
        if bits + k_bits > 53:
            raise AssertionError(f"{name}: {bits} significant bits, k * {name} is not exact for |k| < 2^{k_bits}")
    return parts


def _taylor_bound(coeffs, lo, hi):
    """An upper bound of |sum coeffs[i] z^i| on [lo, hi]: the exact expansion at the midpoint,
    sum |q^(j)(m)| / j! r^j."""
    m, r = (lo + hi) / 2, (hi - lo) / 2
    n = len(coeffs)
    total = Fraction(0)
    for j in range(n):
        # q^(j)(m) / j! = sum_i C(i, j) coeffs[i] m^(i - j)
        dj = sum(Fraction(_binom(i, j)) * coeffs[i] * m ** (i - j) for i in range(j, n))
        total += abs(dj) * r ** j
    return total


def _binom(n, k):
    return factorial(n) // (factorial(k) * factorial(n - k))


def _sup(coeffs, z_max, pieces):
    return max(_taylor_bound(coeffs, z_max * i / pieces, z_max * (i + 1) / pieces) for i in range(pieces))


def sin_poly_error(pieces=64, path=HEADER):
    """An upper bound of |poly(y) - sin y| / |sin y| on 0 < |y| <= Y_MAX (exact rational)."""
    c = constants(path)
    s = [c[f"S{i}"] for i in range(1, 7)]
    z_max = Y_MAX ** 2
    # poly(y)/y = 1 + sum S_i z^i; sin(y)/y = sum (-1)^n z^n / (2n+1)!
    coeffs = [Fraction(0)] + [(s[i - 1] if i <= 6 else 0) - Fraction((-1) ** i, factorial(2 * i + 1))
                              for i in range(1, SERIES_TERMS)]
    tail = z_max ** SERIES_TERMS / factorial(2 * SERIES_TERMS + 1)
    return (_sup(coeffs, z_max, pieces) + tail) / (1 - z_max / 6)


def cos_poly_error(pieces=64, path=HEADER):
    """An upper bound of |poly_c(y) - cos y| / cos y on |y| <= Y_MAX (exact rational)."""
    c = constants(path)
    cc = [c[f"C{i}"] for i in range(1, 7)]
    z_max = Y_MAX ** 2
    # poly_c = 1 - z/2 + sum C_i z^(i+1); cos y = sum (-1)^n z^n / (2n)!
    coeffs = [Fraction(0), Fraction(0)] + [(cc[i - 1] if i <= 6 else 0) - Fraction((-1) ** (i + 1), factorial(2 * i + 2))
                                           for i in range(1, SERIES_TERMS - 1)]
    tail = z_max ** SERIES_TERMS / factorial(2 * SERIES_TERMS)
    return (_sup(coeffs, z_max, pieces) + tail) / (1 - z_max / 2)


def gamma(n):
    """Higham's gamma_n = n u / (1 - n u): |prod of n factors (1 + d_i)^(+-1) - 1| <= gamma_n."""
    return n * U / (1 - n * U)


def sin_eval_error():
    """An a-priori bound, relative to |sin y| in units of u, of am_sin_poly's rounding errors (with the
    polynomial's error only in the last rounding's second-order term) for
    an exact double y with 2^-26 <= |y| <= Y_MAX (no underflow there). The scheme
    y + ((y z) (S1 + z r)), z = fl(y^2), r = Horner(S2..S6): the monomial S_i y^(2i+1) of the sum T
    carries at most 2 (z, y z) + (i - 1) (z's powers) + 2 (i - 1) (Horner) + 2 (S1 + z r, the product)
    roundings, so |T_hat - T| <= sum gamma_(n_i) |S_i| Y^(2i+1) / |y| per |y|; the last add rounds once.
    The bound is at its largest at |y| = Y_MAX (each term grows with z), divided by sin y / y >= 1 - Y^2/6."""
    c = constants()
    z = Y_MAX ** 2
    t = sum(gamma(2 + (i - 1) + 2 * (i - 1) + 2) * abs(c[f"S{i}"]) * z ** i for i in range(1, 7))
    # |fl(v) - sin y| <= |fl(v) - v| + |T_hat - T| + |poly - sin y|, v = y + T_hat, |fl(v) - v| <= u |v|
    t_rel, pe = t / (1 - z / 6), sin_poly_error()
    return (t_rel + U * (1 + t_rel + pe)) / U


def cos_eval_error():
    """The same for am_cos_poly, relative to cos y: hz = z/2 (exact), w = fl(1 - hz), e = (1 - w) - hz
    exact (Sterbenz, then the representable rounding error), z r with the C_i monomials carrying
    1 (z) + i (powers of z) + 2 i (Horner and z r) roundings, fl(e + z r) one more (relative to
    |e| + |z r| <= u + Y^4 max), fl(w + .) the last; z = fl(y^2) puts u y^2 / 2 into hz."""
    c = constants()
    z = Y_MAX ** 2
    zr = sum(gamma(1 + i + 2 * i + 1) * abs(c[f"C{i}"]) * z ** (i + 1) for i in range(1, 7))
    zr_abs = sum(abs(c[f"C{i}"]) * z ** (i + 1) for i in range(1, 7)) * (1 + gamma(20))
    rel, pe = (zr + U * (U + zr_abs) + U * z / 2) / (1 - z / 2), cos_poly_error()
    return (rel + U * (1 + rel + pe)) / U


def main():
    parts = reduction_products_exact()
    print("k * C exact for |k| < 2^20:", ", ".join(f"{n} has {b} significant bits" for n, b in parts.items()))
    for name, fn in (("sin", sin_poly_error), ("cos", cos_poly_error)):
        b = fn()
        print(f"{name}: polynomial error <= {float(b):.3e} relative = {float(b / U):.4f} u on |y| <= {float(Y_MAX)}")
    for name, fn in (("sin", sin_eval_error), ("cos", cos_eval_error)):
        print(f"{name}: evaluation error (exact y) <= {float(fn()):.4f} u relative")


if __name__ == "__main__":
    main()
