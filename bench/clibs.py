"""The bench's C, built through auvpolar.clib.build (which caches by the content it compiles):

- `harness()`: the generated C with the library's strict flags (-O2, what the runtime loads) plus
  bench/c/harness.c (timing loops over the public call and the bare kernel, the clock);
  `harness(libm=True)` the same with libm's sin and cos in the kernels, as CasADi generates them;
- `fastmath()`: the same plus the proposal bench/proposals/variant_fastmath.c (the kernels again,
  with the inline sin, cos, atan2 of bench/proposals/fastmath.h).
"""
import ctypes
import hashlib
from pathlib import Path

from auvpolar import clib

HERE = Path(__file__).resolve().parent
D, L = ctypes.c_double, ctypes.c_long
PD, PL = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_long)


def _headers_key():
    """clib.build hashes the sources it compiles; the bench headers go into the key as a flag."""
    h = hashlib.sha256()
    for f in sorted([*(HERE / "c").glob("*.h"), *(HERE / "proposals").glob("*.h")]):
        h.update(f.name.encode() + f.read_bytes())
    return "-DBENCH_HEADERS=0x" + h.hexdigest()[:12]


def ptr(a, t=PD):
    return a.ctypes.data_as(t)


def _sig(d, name, restype, *argtypes):
    fn = getattr(d, name)
    fn.restype, fn.argtypes = restype, list(argtypes)


_libs = {}


def harness(libm=False):
    """libm: the library built with -D<PREFIX>LIBM_MATHS, its kernels calling libm's sin and cos as
    CasADi writes them (the default build inlines the proven ones, derivations/fastmath.py)."""
    key = "harness_libm" if libm else "harness"
    if key not in _libs:
        flags = ("-DAUVPOLAR_LIBM_MATHS",) if libm else ()
        path = clib.build(flags=tuple(clib.STRICT) + flags + ("-I", str(HERE / "c"), _headers_key()),
                          extra_sources=[HERE / "c" / "harness.c"])
        d = ctypes.CDLL(str(path))
        _sig(d, "bench_last_cpu", D)
        _sig(d, "bench_tau_api", D, L, PD, PD, PD, PD, PL)
        _sig(d, "bench_tau_kernel", D, L, PD, PD, PD, PD)
        _sig(d, "bench_tau_inline", D, L, PD, PD, PD, PD, PL)
        _sig(d, "bench_tau_prepared", D, L, PD, PD, PD, PD, PL)
        _sig(d, "bench_clock", D, L, PL)
        _libs[key] = d
    return _libs[key]


def fastmath():
    if "fm" not in _libs:
        path = clib.build(flags=tuple(clib.STRICT) + ("-I", str(HERE / "c"), "-I", str(HERE / "proposals"),
                                                      _headers_key()),
                          extra_sources=[HERE / "c" / "harness.c", HERE / "proposals" / "variant_fastmath.c"])
        d = ctypes.CDLL(str(path))
        _sig(d, "bench_fm_last_cpu", D)
        _sig(d, "bench_fm_tau_kernel", D, L, PD, PD, PD, PD)
        _sig(d, "bench_fm_eval", None, ctypes.c_int, ctypes.c_int, L, PD, PD, PD)
        _libs["fm"] = d
    return _libs["fm"]
