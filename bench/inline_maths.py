"""One Section 4 trajectory (the paper's law, to t*) with the kernels' proven inline sin and cos
against the same library built with -DAUVPOLAR_LIBM_MATHS (libm's calls), round-robin in one
process: RK4 at dt 1e-3 and DOP853 at rtol 1e-12. Run: .venv/bin/python -m bench.inline_maths
"""
import numpy as np

from auvpolar import clib

from . import baselines, trajectory
from .measure import interleave, med, timed

RTOL = {"rk4": None, "dop853": 1e-12}


def main(reps=15):
    s0, p, k = baselines.scenario()
    t_end = trajectory.capture_time(s0, p, k)
    libs = {"inline": clib.load(), "libm": clib.load(flags=list(clib.STRICT) + ["-DAUVPOLAR_LIBM_MATHS"])}
    fns = {f"{m} {v}": timed(lambda solve=trajectory.library(m, s0, p, k, t_end, lib), r=r: solve(r)[0])
           for m, r in RTOL.items() for v, lib in libs.items()}
    res = interleave(fns, reps)
    for m in RTOL:
        a, b = res[f"{m} inline"], res[f"{m} libm"]
        diff = float(np.abs(a["result"] - b["result"]).max())
        print(f"{m}: inline {med(a['wall']) * 1e3:.3f} ms (cpu {med(a['cpu']) * 1e3:.3f}), libm {med(b['wall']) * 1e3:.3f} ms "
              f"(cpu {med(b['cpu']) * 1e3:.3f}); inline / libm {med(a['cpu']) / med(b['cpu']):.3f} (cpu); "
              f"final states differ by {diff:.2e}")


if __name__ == "__main__":
    main()
