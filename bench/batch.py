"""The batch part of `make bench` (bench/README.md). Called directly, the library's rows alone; with
--against / --diffrax, DOP853 built from another generated folder and diffrax Dopri8 (docs/integrators.md
quotes both):
    .venv/bin/python -m bench.batch [--n 2000] [--reps 3] [--against OLD/generated] [--diffrax N]
"""
import argparse

import numpy as np

from auvpolar import clib

from . import baselines, checks
from .measure import interleave, log, med, peer, row, timed
from .trajectory import DT, E_CAPTURE

T_BATCH, THREADS = 30.0, 2
METHODS = ("dopri5", "dop853", "auto")


def _arrived(s_end):
    # the library locates the arrival on its dense output, where e = e_stop to rounding
    return int((np.hypot(s_end[:, 0], s_end[:, 1]) <= E_CAPTURE * (1 + 1e-9)).sum())


def _tol(method, rtol):
    return dict(t_final=T_BATCH, e_stop=E_CAPTURE, method=method, rtol=rtol, atol=checks.ATOL, check_every=0)


def _library_runs(lib, s0, p, k, chosen_rtol):
    """{name: (trajectories, fn, RHS evaluations per trajectory)} of the library's batch methods."""
    sub = s0[:max(1, min(len(s0), 200))]
    rk4_steps = lambda: np.ceil(lib.simulate_batch("paper", sub, p, k, t_final=T_BATCH, dt=DT, e_stop=E_CAPTURE,
                                                   check_every=0)[1] / DT - 1e-9)
    runs = {"library rk4 batch": (len(s0), lambda: lib.simulate_batch(
        "paper", s0, p, k, t_final=T_BATCH, dt=DT, e_stop=E_CAPTURE, check_every=0, threads=THREADS)[0],
        4 * float(rk4_steps().mean()))}
    for m in METHODS:     # that the lanes end where simulate ends: tests/test_batch_lanes.py
        r = chosen_rtol.get(f"library {m}")
        if r is None:
            continue
        tol = _tol(m, r)
        n_rhs = float(np.mean([lib.simulate("paper", x, p, k, sample_dt=T_BATCH, **tol).n_rhs for x in sub]))
        runs[f"library {m} batch rtol {r:g}"] = (len(s0), lambda tol=tol: lib.simulate_batch(
            "paper", s0, p, k, threads=THREADS, **tol)[0], n_rhs)
    return runs


def measure(cfg, p, k, chosen_rtol):
    n, n_peer = cfg["n_batch"], cfg["n_peer"]
    s0 = baselines.random_states(n)
    sub = s0[:n_peer]
    notes = []
    runs = _library_runs(clib.load(), s0, p, k, chosen_rtol)
    nb, jx = (peer("numba", notes.append), peer("jax", notes.append)) if n_peer else (None, None)
    r = chosen_rtol.get("numba dopri5")
    if nb and r:
        runs[f"numba dopri5 prange rtol {r:g}"] = (n_peer, lambda r=r: nb.solve_batch(
            sub, p, k, T_BATCH, r, checks.ATOL, E_CAPTURE, THREADS)[0], None)
    for name in jx.SOLVERS if jx and cfg["diffrax_batch"] else ():
        r = chosen_rtol.get(f"diffrax {name}")
        if r is not None:
            runs[f"diffrax {name} pmap(vmap) rtol {r:g}"] = (n_peer, lambda name=name, r=r: jx.solve_batch(
                name, sub, p, k, T_BATCH, r, checks.ATOL, E_CAPTURE)[0], None)
    for name, (_, fn, _) in runs.items():       # compile (numba, jax) and warm up, untimed
        if not name.startswith("library"):
            log(f"  warming up {name}")
            fn()
    log(f"  timing {len(runs)} batch methods, {cfg['reps_batch']} rounds")
    res = interleave({name: timed(fn) for name, (_, fn, _) in runs.items()}, cfg["reps_batch"])
    rows = {}
    for name, (m, _, per) in runs.items():
        s_end = res[name]["result"]
        extra = {} if per is None else {"rhs": per * n, "ns_per_lane_eval": med(res[name]["wall"]) * THREADS / (per * m) * 1e9}
        rows[name] = row(res[name], n / m, unit="s", measured_on=m, scaled_to=n, arrived=_arrived(s_end),
                         finite=bool(np.isfinite(s_end).all()), **extra)
    ok = all(r_["arrived"] == r_["measured_on"] and r_["finite"] for r_ in rows.values())
    return {"n": n, "n_peer": n_peer, "t_final": T_BATCH, "e_stop": E_CAPTURE, "threads": THREADS, "rows": rows,
            "notes": notes, "check": {"every trajectory arrived, finite": ok, "ok": ok}}


# Section 4's rtol where each method meets checks.ACCURACY (bench/RESULTS.md, aff9215), for the direct call
RTOL = {"library dopri5": 1e-13, "library dop853": 1e-12, "library auto": 1e-12}


def builds(s0, p, k, reps, threads, rtol, other=None, n_diffrax=0):
    """DOP853 at rtol on threads over s0, built as the library is and from another generated folder
    (e.g. an older commit's); diffrax Dopri8 pmap(vmap) on the first n_diffrax starts. Prints the
    medians per 10^4 starts and their ratios to the library's as built."""
    from auvpolar import paths
    libs = {"as built (O3, native, 512-bit on AVX-512)": clib.load()}
    if other:
        paths.use(other)
        libs[f"batch of {other}"] = clib.load()
        paths.use(None)
    fns = {name: timed(lambda lib=lib: lib.simulate_batch("paper", s0, p, k, threads=threads,
                                                          **_tol("dop853", rtol))[0]) for name, lib in libs.items()}
    scale = {name: 1e4 / len(s0) for name in fns}
    if n_diffrax:
        from . import peer_jax
        sub = s0[:n_diffrax]
        fns["diffrax Dopri8"] = timed(lambda: peer_jax.solve_batch("Dopri8", sub, p, k, T_BATCH, rtol, checks.ATOL,
                                                                   E_CAPTURE)[0])
        scale["diffrax Dopri8"] = 1e4 / len(sub)
        fns["diffrax Dopri8"]()   # compiled, untimed
    res, first = interleave(fns, reps), next(iter(fns))
    t = {c: {n: med(res[n][c]) * scale[n] for n in fns} for c in ("wall", "cpu")}
    print(f"DOP853 rtol {rtol:g}, {threads} thread(s), per 10^4 trajectories, medians of {reps} rounds (round-robin):")
    for n in fns:
        print(f"  {n:47s} wall {t['wall'][n]:7.3f} s  cpu {t['cpu'][n]:7.3f} s  time / as built: "
              + "  ".join(f"{c} {t[c][n] / t[c][first]:5.2f}" for c in ("wall", "cpu")))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--against", metavar="GENERATED", help="also time the batch of another generated folder")
    ap.add_argument("--diffrax", type=int, default=0, metavar="N", help="also time diffrax Dopri8 on N starts")
    a = ap.parse_args()
    _, p, k = baselines.scenario()
    s0 = baselines.random_states(a.n)
    if a.against or a.diffrax:       # at make bench's choice of rtol at 5f2b926
        return builds(s0, p, k, a.reps, THREADS, 5e-12, other=a.against, n_diffrax=a.diffrax)
    res = measure({"n_batch": a.n, "n_peer": 0, "reps_batch": a.reps}, p, k, RTOL)
    rows = res["rows"]
    print(f"{a.n} trajectories x {T_BATCH:g} s, {THREADS} threads, medians of {a.reps} rounds (round-robin):")
    for name, x in rows.items():
        print(f"  {name:32s} {x['wall'] * 1e3:9.1f} ms  cpu {x['cpu'] * 1e3:9.1f} ms  {x['ns_per_lane_eval']:6.1f} ns "
              f"per lane-evaluation  ({x['rhs'] / a.n:,.0f} per trajectory)")
    best = min((x["wall"], name) for name, x in rows.items() if "rk4" not in name)
    print(f"goals, best = {best[1]}: at 10^4, {best[0] * 1e4 / a.n:.2f} s (<= 1.5); RK4 batch / best "
          f"{rows['library rk4 batch']['wall'] / best[0]:.2f} (>= 4); notes: {res['notes'] or 'none'}; "
          f"every trajectory arrived, finite: {res['check']['ok']}")


if __name__ == "__main__":
    main()
