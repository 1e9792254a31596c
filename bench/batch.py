"""The batch: random initial states (baselines.random_states) x 30 s on 2 threads, each trajectory
stopping where e < 1e-10 m. The library's batch runs the whole batch; the other methods run its
first cfg["n_peer"] trajectories, scaled to the whole batch by count (the states are i.i.d.), at
the rtol where each met checks.ACCURACY on Section 4 (trajectory.py).

A library row's RHS evaluations are simulate()'s own count over the first 200 trajectories,
scaled by count (the lanes take simulate's steps; RK4: 4 per step to the arrival); ns per
lane-evaluation is wall x threads over them. Called directly, it times the library's rows alone, and with --variants the batch source
built with other flags and BLOCK (one thread, CPU clock):
    .venv/bin/python -m bench.batch [--n 2000] [--reps 3] [--variants]
and with --against DIR / --diffrax N, DOP853 against another generated folder's batch and diffrax:
    .venv/bin/python -m bench.batch --n 2000 --against /path/to/old/generated --diffrax 200
"""
import argparse

import numpy as np

from auvpolar import clib

from . import baselines, checks
from .measure import interleave, log, med, row, timed
from .trajectory import DT, E_CAPTURE

T_BATCH, THREADS = 30.0, 2
METHODS = ("dopri5", "dop853", "auto")


def _arrived(s_end):
    # the library locates the arrival on its dense output, where e = e_stop to rounding
    return int((np.hypot(s_end[:, 0], s_end[:, 1]) <= E_CAPTURE * (1 + 1e-9)).sum())


def _library_runs(lib, s0, p, k, chosen_rtol, notes, threads=THREADS):
    """{name: (trajectories, fn, RHS evaluations per trajectory)} of the library's batch methods."""
    sub = s0[:max(1, min(len(s0), 200))]
    rk4_steps = lambda: np.ceil(lib.simulate_batch("paper", sub, p, k, t_final=T_BATCH, dt=DT, e_stop=E_CAPTURE,
                                                   check_every=0)[1] / DT - 1e-9)
    runs = {"library rk4 batch": (len(s0), lambda: lib.simulate_batch(
        "paper", s0, p, k, t_final=T_BATCH, dt=DT, e_stop=E_CAPTURE, check_every=0, threads=threads)[0],
        4 * float(rk4_steps().mean()))}
    for m in METHODS:
        r = chosen_rtol.get(f"library {m}")
        if r is None:
            continue
        tol = dict(t_final=T_BATCH, e_stop=E_CAPTURE, method=m, rtol=r, atol=checks.ATOL, check_every=0)
        try:      # the batch runs method m only if it ends where simulate(method=m) ends
            b = lib.simulate_batch("paper", s0[:2], p, k, **tol)[0]
            s = [lib.simulate("paper", x, p, k, sample_dt=T_BATCH, **tol).samples[-1, 1:] for x in s0[:2]]
            if checks.scaled_error(b, np.array(s)).max() > 1e-6:
                raise ValueError("simulate_batch accepts it, but its result is not simulate's")
        except (ValueError, TypeError) as exc:
            notes.append(f"library {m} batch: not available ({exc})")
            continue
        n_rhs = float(np.mean([lib.simulate("paper", x, p, k, sample_dt=T_BATCH, **tol).n_rhs for x in sub]))
        runs[f"library {m} batch rtol {r:g}"] = (len(s0), lambda tol=tol: lib.simulate_batch(
            "paper", s0, p, k, threads=threads, **tol)[0], n_rhs)
    return runs


def measure(cfg, p, k, chosen_rtol):
    n, n_peer = cfg["n_batch"], cfg["n_peer"]
    s0 = baselines.random_states(n)
    sub = s0[:n_peer]
    notes = []
    runs = _library_runs(clib.load(), s0, p, k, chosen_rtol, notes)
    try:
        from . import peer_numba
        r = chosen_rtol.get("numba dopri5")
        if r:
            runs[f"numba dopri5 prange rtol {r:g}"] = (n_peer, lambda r=r: peer_numba.solve_batch(
                sub, p, k, T_BATCH, r, checks.ATOL, E_CAPTURE, THREADS)[0], None)
    except ImportError:
        notes.append("numba not installed (the bench extra)")
    try:
        from . import peer_jax
        for name in peer_jax.SOLVERS if cfg["diffrax_batch"] else ():
            r = chosen_rtol.get(f"diffrax {name}")
            if r is None:
                continue
            runs[f"diffrax {name} pmap(vmap) rtol {r:g}"] = (n_peer, lambda name=name, r=r: peer_jax.solve_batch(
                name, sub, p, k, T_BATCH, r, checks.ATOL, E_CAPTURE)[0], None)
    except ImportError:
        notes.append("jax/diffrax not installed (the bench extra)")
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


def variants(s0, p, k, reps):
    """dop853 (rtol 1e-12) with the batch source built otherwise: ratios of CPU time, one thread."""
    base = list(clib.SIMD) + list(clib.NATIVE)
    builds = {"as built (O3, native, 512-bit on AVX-512)": base, "BLOCK 32": base + ["-DAUVPOLAR_BLOCK=32"],
              "BLOCK 128": base + ["-DAUVPOLAR_BLOCK=128"], "no -march=native (SSE2)": list(clib.SIMD) + ["-O3"],
              "-ffp-contract=fast everywhere (RK4 kernels too)": base + ["-ffp-contract=fast"]}
    tol = dict(t_final=T_BATCH, e_stop=E_CAPTURE, method="dop853", rtol=1e-12, atol=checks.ATOL, check_every=0)
    fns = {name: timed(lambda lib=clib.load(simd=flags): lib.simulate_batch("paper", s0, p, k, **tol)[1])
           for name, flags in builds.items()}
    res = interleave(fns, reps)
    first = med(res[next(iter(builds))]["cpu"])
    for name in builds:
        print(f"  {name:45s} cpu {med(res[name]['cpu']):7.3f} s   as built / this {first / med(res[name]['cpu']):5.2f}")


def against(s0, p, k, reps, other, n_diffrax, rtol=5e-12):
    """DOP853 on 2 threads at rtol (make bench's choice at 5f2b926), built from this generated
    folder and from `other` (e.g. an older commit's, checked out), and diffrax Dopri8 pmap(vmap)
    on the first n_diffrax starts, in the same rounds: times per 10^4 and their ratios."""
    from auvpolar import paths
    tol = dict(t_final=T_BATCH, e_stop=E_CAPTURE, method="dop853", rtol=rtol, atol=checks.ATOL, check_every=0)
    libs = {"this folder": clib.load()}
    if other:
        paths.use(other)
        libs[f"batch of {other}"] = clib.load()
        paths.use(None)
    fns = {name: timed(lambda lib=lib: lib.simulate_batch("paper", s0, p, k, threads=THREADS, **tol)[0])
           for name, lib in libs.items()}
    per = {name: 1e4 / len(s0) for name in fns}
    if n_diffrax:
        from . import peer_jax
        sub = s0[:n_diffrax]
        fns["diffrax Dopri8"] = timed(lambda: peer_jax.solve_batch("Dopri8", sub, p, k, T_BATCH, rtol, checks.ATOL,
                                                                   E_CAPTURE)[0])
        per["diffrax Dopri8"] = 1e4 / len(sub)
        fns["diffrax Dopri8"]()   # compiled, untimed
    res = interleave(fns, reps)
    wall = {name: med(res[name]["wall"]) * per[name] for name in fns}
    cpu = {name: med(res[name]["cpu"]) * per[name] for name in fns}
    print(f"DOP853 rtol {rtol:g}, {THREADS} threads, per 10^4 trajectories, medians of {reps} rounds (round-robin):")
    for name in fns:
        print(f"  {name:40s} wall {wall[name]:6.2f} s  cpu {cpu[name]:6.2f} s  time / this folder's: wall "
              f"{wall[name] / wall['this folder']:5.2f}  cpu {cpu[name] / cpu['this folder']:5.2f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--variants", action="store_true")
    ap.add_argument("--against", metavar="GENERATED", help="also time the batch of another generated folder")
    ap.add_argument("--diffrax", type=int, default=0, metavar="N", help="also time diffrax Dopri8 on N starts")
    a = ap.parse_args()
    if a.against or a.diffrax:
        _, p, k = baselines.scenario()
        against(baselines.random_states(a.n), p, k, a.reps, a.against, a.diffrax)
        return
    _, p, k = baselines.scenario()
    s0 = baselines.random_states(a.n)
    notes = []
    runs = _library_runs(clib.load(), s0, p, k, RTOL, notes)
    res = interleave({name: timed(fn) for name, (_, fn, _) in runs.items()}, a.reps)
    wall = {name: med(res[name]["wall"]) for name in runs}
    best = min((w, name) for name, w in wall.items() if "rk4" not in name)
    print(f"{a.n} trajectories x {T_BATCH:g} s, {THREADS} threads, medians of {a.reps} rounds (round-robin):")
    for name, (n, _, per) in runs.items():
        print(f"  {name:32s} {wall[name] * 1e3:9.1f} ms  cpu {med(res[name]['cpu']) * 1e3:9.1f} ms  "
              f"{wall[name] * THREADS / (per * n) * 1e9:6.1f} ns per lane-evaluation  ({per:,.0f} per trajectory)")
    scale = 1e4 / a.n
    print(f"goals, best = {best[1]}: at 10^4, {best[0] * scale:.2f} s (<= 1.5); "
          f"RK4 batch / best {wall['library rk4 batch'] / best[0]:.2f} (>= 4); notes: {notes or 'none'}")
    if a.variants:
        variants(s0[:min(a.n, 600)], p, k, a.reps)


if __name__ == "__main__":
    main()
