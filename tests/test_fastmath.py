"""The kernels' inline sin and cos (issue 10, generated/c/auvpolar_fastmath.h): the proof
derivations/fastmath.py runs at `make derive` is re-run here, and the C is checked against
independent computations: glibc's sin and cos (within the proved bound plus glibc's documented
1 ulp, so within 4 ulp) densely near the multiples of pi/2, at the ends of the reduced interval and
of the inline range, on subnormals and huge values (libm's own result, bit for bit, where the
header falls back), and mpmath at 40 digits (within the proved bound itself)."""
import ctypes
import math
import subprocess

import mpmath as mp
import numpy as np
import pytest

from derivations import fastmath
from auvpolar import clib
from auvpolar.paths import generated_dir

PROBE = r"""
#include "auvpolar_fastmath.h"
#ifndef AUVPOLAR_INLINE_MATHS
#error "the inline maths are off in this build"
#endif
void probe(int which, long n, const double *x, double *out) {
  long i;
  for (i = 0; i < n; ++i) out[i] = which ? cos(x[i]) : sin(x[i]);
}
"""


@pytest.fixture(scope="module", params=["gcc", "clang"])
def probe(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(request.param)
    (tmp / "probe.c").write_text(PROBE)
    lib = tmp / "probe.so"
    subprocess.run([request.param, *clib.STRICT, "-fPIC", "-shared", "-I", str(generated_dir() / "c"),
                    str(tmp / "probe.c"), "-lm", "-o", str(lib)], check=True, capture_output=True)
    d = ctypes.CDLL(str(lib))
    d.probe.argtypes = [ctypes.c_int, ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p]

    def run(which, x):
        x = np.ascontiguousarray(x, dtype=np.float64)
        out = np.empty_like(x)
        d.probe(which, len(x), x.ctypes.data, out.ctypes.data)
        return out
    return run


def ulp_of(v):
    """The ulp of each |v|'s binade (the spacing of the doubles at v, below it at a power of 2)."""
    a = np.abs(v)
    return np.spacing(np.where(a == 0, 5e-324, a))


def test_the_proof_holds_as_derive_runs_it():
    b = fastmath.prove()
    assert b["ulp_bound"] <= fastmath.ULP_BUDGET
    assert b["ulp_bound"] + fastmath.GLIBC_ULP <= 4
    # the C prints the constants the proof is about
    text = (generated_dir() / "c" / "auvpolar_fastmath.h").read_text()
    for name, lit in fastmath.c_literals().items():
        if name in ("X_MAX", "TINY", "BIG", "INVPIO2") or name.startswith("PIO2") or name[0] in "SC":
            assert lit in text, name


def test_the_least_reduced_argument_is_a_lower_bound():
    """Independent: near each k pi/2 the doubles closest to it, in 40-digit arithmetic, are never
    closer than the continued-fraction bound of their binade."""
    mp.mp.dps = 60
    for k in range(1, 653):
        c = k * mp.pi / 2
        x = float(c)
        for cand in (x, np.nextafter(x, 0), np.nextafter(x, 2e3)):
            b = math.frexp(cand)[1] - 1
            lb = fastmath.least_reduced(b)
            # 60 digits here against the bound's 2^-690: the double nearest pi/2 attains it
            assert abs(mp.mpf(cand) - c) >= mp.mpf(lb.numerator) / lb.denominator * (1 - mp.mpf(10) ** -40)


def _points(rng):
    k = np.arange(-652, 653)
    near = (k * (np.pi / 2))[:, None] + np.arange(-40, 41)[None, :] * np.spacing(np.maximum(np.abs(k * np.pi / 2), 1))[:, None]
    ends = np.concatenate([(k + 0.5) * (np.pi / 2) + d for d in (-1e-12, -1e-15, 0.0, 1e-15, 1e-12)])
    return np.concatenate([near.ravel(), ends, rng.uniform(-1024, 1024, 400000),
                           rng.choice([-1, 1], 100000) * 2.0 ** rng.uniform(-26, 10, 100000),
                           [1024.0, -1024.0, np.nextafter(1024.0, 0), 2.0 ** -26, -(2.0 ** -26)]])


def test_within_4_ulp_of_glibc_and_libm_outside_the_range(probe):
    rng = np.random.default_rng(10)
    x = _points(rng)
    x = x[(np.abs(x) >= 2.0 ** -26) & (np.abs(x) <= 1024)]
    for which, ref in ((0, np.sin), (1, np.cos)):
        got, want = probe(which, x), ref(x)
        err = np.abs(got - want) / ulp_of(want)
        assert err.max() <= float(fastmath.prove()["ulp_bound"]) + fastmath.GLIBC_ULP, (which, err.max(), x[err.argmax()])
    # outside: libm's result itself (numpy calls the same glibc), including -0, subnormals, NaN, Inf
    out = np.array([0.0, -0.0, 5e-324, -5e-324, 2.2e-308, 1e-10, -3e-9, np.nextafter(2.0 ** -26, 0),
                    np.nextafter(1024.0, 2e3), 1025.0, -1e6, 1e22, 1.7e308, np.inf, -np.inf, np.nan])
    with np.errstate(invalid="ignore"):
        for which, ref in ((0, np.sin), (1, np.cos)):
            got, want = probe(which, out), ref(out)
            assert np.array_equal(got.view(np.int64)[:-1], want.view(np.int64)[:-1]) and np.isnan(got[-1])


def test_within_the_proved_bound_of_mpmath(probe):
    rng = np.random.default_rng(11)
    x = np.concatenate([rng.uniform(-1024, 1024, 3000), (np.arange(1, 653) * np.pi / 2),
                        rng.choice([-1, 1], 1000) * 2.0 ** rng.uniform(-26, 0, 1000)])
    mp.mp.dps = 40
    bound = float(fastmath.prove()["ulp_bound"])
    for which, fn in ((0, mp.sin), (1, mp.cos)):
        got = probe(which, x)
        for g, v in zip(got, x):
            true = fn(mp.mpf(float(v)))
            ulp = mp.mpf(float(ulp_of(np.array([float(true)]))[0]))
            assert abs(mp.mpf(float(g)) - true) <= bound * ulp, (which, v)


def test_the_proof_fails_where_it_should(monkeypatch):
    """Not vacuous: past 2^10 the products k P1 are no longer exact, and a coefficient off by
    1e-12 (a wrong polynomial) breaks the ulp budget."""
    fastmath.prove.cache_clear()
    try:
        monkeypatch.setattr(fastmath, "X_MAX", 4096)
        with pytest.raises(AssertionError):
            fastmath.prove()
        monkeypatch.setattr(fastmath, "X_MAX", 1024)
        fastmath.prove.cache_clear()
        wrong = list(fastmath.SIN_COEFFS)
        wrong[1] = repr(float(wrong[1]) + 1e-12)
        monkeypatch.setattr(fastmath, "SIN_COEFFS", tuple(wrong))
        with pytest.raises(AssertionError, match="budget"):
            fastmath.prove()
    finally:
        fastmath.prove.cache_clear()
