"""The SymForce peer: its C++ of the paper law's forces (Eq. 9) from the library's own SymPy
expressions, as SymForce prints it by default (its backend and CSE; CppConfig: Eigen types), built
with g++ at the library's strict flags (-O2), timed by a loop shaped as harness.c's (bench/README.md)."""
import ctypes
import hashlib
import os
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

import symforce

# SymForce's default backend (its SymEngine fork; sf.sympify converts the SymPy forces term for term):
# its CSE prints 57 operations where its SymPy backend prints 61, ~3 % faster. The forces hold no
# epsilon, so setting it (before symforce.symbolic is imported) only silences a warning.
symforce.set_epsilon_to_number()

import symforce.symbolic as sf
from symforce import codegen
from symforce.values import Values

from auvpolar import clib
from derivations.pipeline import derived_laws
from specs import yang as sy

from . import clibs, measure

EIGEN = Path("/usr/include/eigen3")     # Debian's libeigen3-dev: SymForce's C++ takes Eigen matrices
if not (EIGEN / "Eigen" / "Core").is_file():
    raise ImportError(f"no Eigen headers in {EIGEN} (apt-get install libeigen3-dev)")
FLAGS = (*(f for f in clib.STRICT if not f.startswith("-std=")), "-std=c++14")
LOOP = r"""#include <time.h>
#include "tau_paper.h"
typedef Eigen::Matrix<double, 5, 1> V5; typedef Eigen::Matrix<double, 6, 1> V6;
static double now(clockid_t id) { timespec ts; clock_gettime(id, &ts); return ts.tv_sec + 1e-9 * ts.tv_nsec; }
static double last_cpu_s;
extern "C" double bench_last_cpu(void) { return last_cpu_s; }
/* out of line, as harness.c calls every kernel, so nothing of it is hoisted out of the loop */
__attribute__((noinline)) static Eigen::Vector3d call(const V5 &x, const V6 &p, const V5 &k) { return sym::TauPaper(x, p, k); }
/* harness.c's TAU_LOOP_BODY: passes over n states (rows of 5), the forces summed into acc */
extern "C" double bench_tau_symforce(long n, long passes, const double *xi, const double *p, const double *k, double *acc) {
  const V6 pv(p); const V5 kv(k);  /* a SymForce user's p and k: Eigen vectors, made once */
  double a0 = 0, a1 = 0, a2 = 0, w = now(CLOCK_MONOTONIC), c = now(CLOCK_THREAD_CPUTIME_ID);
  for (long pass = 0; pass < passes; ++pass)
    for (long i = 0; i < n; ++i) {
      const Eigen::Vector3d tau = call(Eigen::Map<const V5>(xi + 5 * i), pv, kv);
      a0 += tau[0]; a1 += tau[1]; a2 += tau[2];
    }
  last_cpu_s = now(CLOCK_THREAD_CPUTIME_ID) - c, w = now(CLOCK_MONOTONIC) - w;
  acc[0] = a0, acc[1] = a1, acc[2] = a2;
  return w;
}
"""


@lru_cache(maxsize=None)
def library():
    """SymForce's tau_paper.h (sym::TauPaper(xi, p, k) -> tau) and LOOP built into out/symforce/<hash>/, loaded."""
    def v(xs):
        return sf.Matrix([sf.sympify(x) for x in xs])
    inputs, tau = Values(xi=v(sy.XI), p=v(sy.P), k=v(sy.K)), derived_laws(sy.SPEC)["paper"].tau
    cg = codegen.Codegen(inputs=inputs, outputs=Values(tau=v(tau)), config=codegen.CppConfig(), name="tau_paper", return_key="tau")
    with tempfile.TemporaryDirectory() as tmp:
        header = cg.generate_function(output_dir=tmp, skip_directory_nesting=True).generated_files[0].read_text()
    out = measure.ROOT / "out" / "symforce" / hashlib.sha256("\0".join((*FLAGS, header, LOOP)).encode()).hexdigest()[:16]
    lib, part = out / "libsymforce_tau.so", out / f"part{os.getpid()}.so"
    if not lib.is_file():
        out.mkdir(parents=True, exist_ok=True)
        (out / "tau_paper.h").write_text(header)
        (out / "loop.cc").write_text(LOOP)
        subprocess.run(["g++", *FLAGS, "-fPIC", "-shared", "-isystem", str(EIGEN), "-I", str(out), str(out / "loop.cc"),
                        "-o", str(part)], check=True)
        part.replace(lib)   # atomic: a half-built library is never loaded
    d = ctypes.CDLL(str(lib))
    d.bench_last_cpu.restype, d.bench_last_cpu.argtypes = clibs.D, []
    d.bench_tau_symforce.restype, *d.bench_tau_symforce.argtypes = clibs.SIGNATURES["bench_tau_kernel"]
    return d
