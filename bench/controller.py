"""One controller evaluation (the paper law, Eq. 9): the public call against the bare kernel.

Each C row is one C loop over n varied states, summing the forces so nothing is hoisted; the
time per evaluation is the loop's thread CPU time over n. The bare kernel (BARE, the goal's
reference) is CasADi's own generated code (auvpolar_k_tau_paper with libm's sin and cos, the build
-DAUVPOLAR_LIBM_MATHS). The public call (API) runs the input checks, then the law's forces printed
again as an inline, call-free kernel (auvpolar_inline.h, derivations/inline_c.py), which is timed
alone too (PRINTED), and CasADi's kernel only when an angle leaves the inline maths' domain.
"""
import ctypes
import math

import numpy as np

from . import checks, clibs, report
from .measure import interleave, row


# the rows the goals read (bench/run.py): one name each
API, BARE, PRINTED = "c_api", "c_kernel", "c_api_inline_kernel"


def _loop(fn, getter, n, xi, p, k, api):
    acc, nerr = np.zeros(3), ctypes.c_long()

    def run():
        args = (n, clibs.ptr(xi), clibs.ptr(p), clibs.ptr(k), clibs.ptr(acc))
        w = fn(*args, ctypes.byref(nerr)) if api else fn(*args)
        return (w / n, getter() / n), (acc.copy(), nerr.value if api else 0)
    return run


def states(n, seed=7):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.1, 100, n), rng.uniform(-math.pi, math.pi, n), rng.uniform(-3, 3, (n, 3))])


def measure(cfg, p, k):
    import auvpolar.generated as g

    h, hl = clibs.harness(), clibs.harness(libm=True)
    n = cfg["n_eval"]
    xi = states(n)
    rows = {  # name: (library, loop, an API call (counts its error codes), what it runs)
        API: (h, "api", True, "`auvpolar_tau_paper`, the public call: checks (fast path) + its printed call-free kernel "
                              "(CasADi's kernel outside the inline domain)"),
        PRINTED: (h, "inline", True, "the public call's own printed kernel alone: `inline_tau_paper`, call-free proven "
                                     "sin/cos, no checks"),
        "c_api_prepared": (h, "prepared", True, "`auvpolar_tau_paper_prepared`: p, k checked once by `auvpolar_prepare`, "
                                                "x per call (another API, not the public call of the goal)"),
        "c_api_kernel": (h, "kernel", False, "`auvpolar_k_tau_paper` with the inline sin/cos and their libm fallback "
                                             "(its fallback path)"),
        BARE: (hl, "kernel", False, "`auvpolar_k_tau_paper` as CasADi generates it (libm's sin/cos), alone (no checks)"),
        "c_api_libm": (hl, "api", True, "the public call built with -DAUVPOLAR_LIBM_MATHS (libm's sin/cos)"),
    }
    res = interleave({name: _loop(getattr(lib, f"bench_tau_{loop}"), lib.bench_last_cpu, n, xi, p, k, api)
                      for name, (lib, loop, api, _) in rows.items()}, cfg["reps_c"])
    out = {"n_states": n, "rows": {name: row(res[name], 1e9, unit="ns", via=r[3]) for name, r in rows.items()}}
    # every loop computed the forces CasADi computes (sums over the states), with no error code
    tau = np.array(g.tau_paper.map(n)(xi.T, p, k))
    ref, scale = tau.sum(axis=1), np.abs(tau).sum(axis=1).max()
    err = max(float(np.abs(res[name]["result"][0] - ref).max() / scale) for name in rows)
    api_errors = sum(res[name]["result"][1] for name in rows)
    out["check"] = {"loop_sums_vs_casadi": err, "tolerance": checks.TAU_TOL, "c_api_errors": api_errors,
                    "ok": bool(err <= checks.TAU_TOL and api_errors == 0)}
    return out


def main(argv=None):
    """`PYTHONPATH=. .venv/bin/python -m bench.controller [--reps N] [--n N]`: the rows alone."""
    import argparse
    from . import baselines
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=11)
    ap.add_argument("--n", type=int, default=10**6)
    a = ap.parse_args(argv)
    _, p, k = baselines.scenario()
    out = measure({"n_eval": a.n, "reps_c": a.reps}, p, k)
    rows = out["rows"]
    print(report.table(["loop", "ns wall", "ns cpu", "via"], [[n, f"{r['wall']:.1f}", f"{r['cpu']:.1f}", r["via"]]
                                                            for n, r in rows.items()]))
    print(f"\n{API} / {BARE} (cpu): {rows[API]['cpu'] / rows[BARE]['cpu']:.3f}; checks ok: {out['check']['ok']}")
    return 0 if out["check"]["ok"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
