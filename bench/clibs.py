"""The bench's C, built through auvpolar.clib.build (cached by the content it compiles): `harness()`
the library at its strict flags plus bench/c/harness.c's timing loops, `fastmath()` the same plus
the proposal bench/proposals/variant_fastmath.c (bench/README.md)."""
import ctypes
import hashlib
from functools import lru_cache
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


def _load(flags, sources, **sigs):
    """The library at its strict flags plus flags and sources (under bench/, their folders on the
    include path), with the signatures {name: (restype, *argtypes)}."""
    folders = dict.fromkeys(s.split("/")[0] for s in sources)
    includes = [x for folder in folders for x in ("-I", str(HERE / folder))]
    d = ctypes.CDLL(str(clib.build(flags=(*clib.STRICT, *flags, *includes, _headers_key()),
                                   extra_sources=[HERE / s for s in sources])))
    for name, (restype, *argtypes) in sigs.items():
        fn = getattr(d, name)
        fn.restype, fn.argtypes = restype, argtypes
    return d


@lru_cache(maxsize=None)
def harness(libm=False):
    """libm: the library built with -D<PREFIX>LIBM_MATHS, its kernels calling libm's sin and cos as
    CasADi writes them (the default build inlines the proven ones, derivations/fastmath.py)."""
    return _load(("-DAUVPOLAR_LIBM_MATHS",) if libm else (), ("c/harness.c",), bench_last_cpu=(D,),
                 bench_tau_api=(D, L, PD, PD, PD, PD, PL), bench_tau_kernel=(D, L, PD, PD, PD, PD),
                 bench_tau_inline=(D, L, PD, PD, PD, PD, PL), bench_tau_prepared=(D, L, PD, PD, PD, PD, PL),
                 bench_clock=(D, L, PL))


@lru_cache(maxsize=None)
def fastmath():
    return _load((), ("c/harness.c", "proposals/variant_fastmath.c"), bench_fm_last_cpu=(D,),
                 bench_fm_tau_kernel=(D, L, PD, PD, PD, PD),
                 bench_fm_eval=(None, ctypes.c_int, ctypes.c_int, L, PD, PD, PD))
