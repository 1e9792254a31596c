"""One Section 4 trajectory (the paper's law, to t*) with the kernels' proven inline sin and cos
against the same library built with -DAUVPOLAR_LIBM_MATHS (libm's calls), round-robin in one
process: RK4 at dt 1e-3 and DOP853 at rtol 1e-12. Run: .venv/bin/python -m bench.inline_maths
"""
import numpy as np

from auvpolar import clib

from . import baselines, checks, trajectory
from .measure import interleave, med, timed


def solve(lib, method, s0, p, k, t_end):
    tol = {"dt": trajectory.DT} if method == "rk4" else {"rtol": 1e-12, "atol": checks.ATOL}
    o = lib.simulate("paper", s0, p, k, t_final=t_end, e_stop=lib.constant("E_MIN"), sample_dt=t_end,
                     check_every=0, method=method, **tol)
    if o.status:
        raise RuntimeError(f"{method}: {o.message}")
    return o.samples[-1, 1:].copy()


def main(reps=15):
    s0, p, k = baselines.scenario()
    t_end = trajectory.capture_time(s0, p, k)
    libs = {"inline": clib.load(), "libm": clib.load(flags=list(clib.STRICT) + ["-DAUVPOLAR_LIBM_MATHS"])}
    fns = {f"{m} {v}": timed(lambda m=m, lib=lib: solve(lib, m, s0, p, k, t_end))
           for m in ("rk4", "dop853") for v, lib in libs.items()}
    res = interleave(fns, reps)
    for m in ("rk4", "dop853"):
        a, b = res[f"{m} inline"], res[f"{m} libm"]
        diff = float(np.abs(a["result"] - b["result"]).max())
        print(f"{m}: inline {med(a['wall']) * 1e3:.3f} ms (cpu {med(a['cpu']) * 1e3:.3f}), libm {med(b['wall']) * 1e3:.3f} ms "
              f"(cpu {med(b['cpu']) * 1e3:.3f}); inline / libm {med(a['cpu']) / med(b['cpu']):.3f} (cpu); "
              f"final states differ by {diff:.2e}")


if __name__ == "__main__":
    main()
