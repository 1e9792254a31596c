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

from . import checks, clibs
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

    h, hl, fm = clibs.harness(), clibs.harness(libm=True), clibs.fastmath()
    n = cfg["n_eval"]
    xi = states(n)
    loops = {
        API: (_loop(h.bench_tau_api, h.bench_last_cpu, n, xi, p, k, True),
              "`auvpolar_tau_paper`, the public call: checks (fast path) + its printed call-free kernel (CasADi's "
              "kernel outside the inline domain)"),
        PRINTED: (_loop(h.bench_tau_inline, h.bench_last_cpu, n, xi, p, k, True),
                  "the public call's own printed kernel alone: `inline_tau_paper`, call-free proven sin/cos, no checks"),
        "c_api_prepared": (_loop(h.bench_tau_prepared, h.bench_last_cpu, n, xi, p, k, True),
                           "`auvpolar_tau_paper_prepared`: p, k checked once by `auvpolar_prepare`, x per call "
                           "(another API, not the public call of the goal)"),
        "c_api_kernel": (_loop(h.bench_tau_kernel, h.bench_last_cpu, n, xi, p, k, False),
                         "`auvpolar_k_tau_paper` with the inline sin/cos and their libm fallback (its fallback path)"),
        BARE: (_loop(hl.bench_tau_kernel, hl.bench_last_cpu, n, xi, p, k, False),
               "`auvpolar_k_tau_paper` as CasADi generates it (libm's sin/cos), alone (no checks)"),
        "c_api_libm": (_loop(hl.bench_tau_api, hl.bench_last_cpu, n, xi, p, k, True),
                       "the public call built with -DAUVPOLAR_LIBM_MATHS (libm's sin/cos)"),
        "proposal_inline_maths_kernel": (_loop(fm.bench_fm_tau_kernel, fm.bench_fm_last_cpu, n, xi, p, k, False),
                                         "proposal: the kernel with fdlibm-style sin/cos/atan2 (bench/proposals/)"),
    }
    res = interleave({name: fn for name, (fn, _) in loops.items()}, cfg["reps_c"])
    out = {"n_states": n, "rows": {name: row(res[name], 1e9, unit="ns", via=via) for name, (_, via) in loops.items()}}
    # every loop computed the forces CasADi computes (sums over the states), with no error code
    tau = np.array(g.tau_paper.map(n)(xi.T, p, k))
    ref, scale = tau.sum(axis=1), np.abs(tau).sum(axis=1).max()
    err = max(float(np.abs(res[name]["result"][0] - ref).max() / scale) for name in loops)
    ulps = checks.fastmath_ulps(fm, cfg["n_ulp"])
    api_errors = sum(res[name]["result"][1] for name in (API, PRINTED, "c_api_prepared", "c_api_libm"))
    out["check"] = {"loop_sums_vs_casadi": err, "tolerance": checks.TAU_TOL, "c_api_errors": api_errors,
                    "proposal_max_ulp_sampled": ulps, "ok": bool(err <= checks.TAU_TOL and api_errors == 0)}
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
    out = measure({"n_eval": a.n, "reps_c": a.reps, "n_ulp": 10**4}, p, k)
    print("| loop | ns wall | ns cpu | via |\n|---|---|---|---|")
    for name, r in out["rows"].items():
        print(f"| {name} | {r['wall']:.1f} | {r['cpu']:.1f} | {r['via']} |")
    rows = out["rows"]
    print(f"\n{API} / {BARE} (cpu): {rows[API]['cpu'] / rows[BARE]['cpu']:.3f}; checks ok: {out['check']['ok']}")
    return 0 if out["check"]["ok"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
