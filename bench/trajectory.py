"""One trajectory: Section 4 with the paper's law, from s0 to t*, where the library's RK4 at dt 1e-3
first has e < 1e-10 m (28.555 s). Every method integrates [0, t*]; its error is its state at t*
against scipy DOP853 at rtol 1e-13 (checks.scaled_error). Each adaptive method runs once at every
rtol of checks.RTOL_LADDER; the loosest that meets checks.ACCURACY is the one timed for the goals,
next to the tolerances issue 10's table names. The corrected law runs to e < 1e-6 m, near the
target where it turns stiff, against the project's CVODES at the runtime's tolerances.
"""
import numpy as np

from auvpolar import clib

from . import baselines, checks
from .measure import interleave, log, row, timed

DT = 1e-3
E_CAPTURE = 1e-10            # Section 4's capture radius (below 1e-9 m)
E_CORRECTED = 1e-6           # the corrected law's stop, where the goal table puts it
# (method, rtol) pairs of issue 10's table, timed whatever their error
ISSUE_TABLE = (("numba dopri5", 1e-10), ("diffrax Tsit5", 1e-10), ("diffrax Dopri8", 1e-12),
               ("scipy DOP853", 1e-12), ("library dopri5", 1e-10))


def capture_time(s0, p, k):
    o = clib.load().simulate("paper", s0, p, k, t_final=30.0, dt=DT, e_stop=E_CAPTURE, sample_dt=30.0, check_every=0)
    if not (o.status == 0 and o.arrived):
        raise RuntimeError(f"Section 4 with RK4 did not arrive: {o.message}")
    return o.t_end


def library(method, s0, p, k, t_end, law="paper", e_stop=None, atol=checks.ATOL):
    """The library's C: solve(rtol) -> (state at t_end, RHS evaluations)."""
    lib = clib.load()
    e_min = lib.constant("E_MIN")

    def solve(rtol):
        tol = {"dt": DT} if method == "rk4" else {"rtol": rtol, "atol": atol}
        o = lib.simulate(law, s0, p, k, t_final=t_end, e_stop=e_stop or e_min, sample_dt=t_end, check_every=0,
                         method=method, **tol)
        if o.status:
            raise RuntimeError(f"library {method}: {o.message}")
        return o.samples[-1, 1:].copy(), int(o.n_rhs)
    return solve


def methods(s0, p, k, t_end):
    """{name: solve(rtol)} of every adaptive method installed here."""
    out = {f"library {m}": library(m, s0, p, k, t_end) for m in ("dopri5", "dop853", "rodas4", "auto")}
    out["scipy DOP853"] = lambda r: baselines.dop853(s0, p, k, t_end, r, checks.ATOL)
    try:
        from . import peer_numba
        out["numba dopri5"] = lambda r: peer_numba.solve(s0, p, k, t_end, r, checks.ATOL)
    except ImportError:
        log("  numba not installed (the bench extra): no numba row")
    try:
        from . import peer_jax
        for name in peer_jax.SOLVERS:
            out[f"diffrax {name}"] = lambda r, name=name: peer_jax.solve(name, s0, p, k, t_end, r, checks.ATOL)
    except ImportError:
        log("  jax/diffrax not installed (the bench extra): no diffrax rows")
    return out


def ladder(solvers, ref, rtols):
    """Each method at each rtol once (the first call also compiles, and is not timed):
    {name: {rtol: {error, n_rhs}}} and the loosest rtol per method that meets checks.ACCURACY."""
    errs, chosen = {}, {}
    for name, solve in solvers.items():
        errs[name] = {}
        for r in rtols:
            s, n = solve(r)
            errs[name][r] = {"error": float(checks.scaled_error(s, ref)[0]), "n_rhs": n}
        meets = [r for r in rtols if errs[name][r]["error"] <= checks.ACCURACY]
        chosen[name] = max(meets) if meets else None
    return errs, chosen


def measure(cfg, s0, p, k):
    t_star = capture_time(s0, p, k)
    ref = baselines.reference(t_star)
    solvers = methods(s0, p, k, t_star)
    log("  the rtol ladder")
    errs, chosen = ladder(solvers, ref, cfg["rtols"])
    runs = {"library rk4 dt 1e-3": (library("rk4", s0, p, k, t_star), None)}
    for name, r in chosen.items():
        if r is not None:
            runs[f"{name} rtol {r:g}"] = (solvers[name], r)
    for name, r in ISSUE_TABLE:
        if name in solvers:
            runs.setdefault(f"{name} rtol {r:g}", (solvers[name], r))
    F = baselines.cvodes(t_star)
    fns = {name: timed(lambda s=s, r=r: s(r)) for name, (s, r) in runs.items()}
    fns["CVODES"] = timed(lambda: baselines.cvodes_run(F, s0, p, k))
    log(f"  timing {len(fns)} methods, {cfg['reps']} rounds")
    res = interleave(fns, cfg["reps"])
    rows = {}
    for name, samples in res.items():
        s, n = samples["result"]
        rtol = runs[name][1] if name in runs else baselines.CVODES_RTOL
        rows[name] = row(samples, 1e3, unit="ms", rtol=rtol, n_rhs=n, error=float(checks.scaled_error(s, ref)[0]))
    rows["CVODES"]["atol"] = baselines.CVODES_ATOL
    return {"t_star": t_star, "reference": {"rtol": baselines.REF_RTOL, "atol": baselines.REF_ATOL},
            "atol": checks.ATOL, "ladder": {n: {f"{r:g}": v for r, v in e.items()} for n, e in errs.items()},
            "chosen_rtol": chosen, "rows": rows, "corrected": corrected(cfg, s0, p, k)}


def corrected(cfg, s0, p, k):
    """The corrected law to e < 1e-6 m: the library's auto method (meant to switch to Rosenbrock where
    the law turns stiff) and RK4 at dt 1e-3, against CVODES at the runtime's tolerances (rtol 1e-10,
    atol 1e-9 e_stop) to the same time. Slow (seconds per run): cfg["reps_corrected"] rounds."""
    from auvpolar.scenario import RUN_DEFAULTS

    if not cfg["reps_corrected"]:
        return {"skipped": "quick mode"}
    rtol, atol, lib = RUN_DEFAULTS["rtol"], 1e-9 * E_CORRECTED, clib.load()
    run = {"library auto": lambda: lib.simulate("corrected", s0, p, k, t_final=60.0, e_stop=E_CORRECTED,
                                                sample_dt=60.0, check_every=0, method="auto", rtol=rtol, atol=atol),
           "library rk4 dt 1e-3": lambda: lib.simulate("corrected", s0, p, k, t_final=60.0, dt=DT,
                                                       e_stop=E_CORRECTED, sample_dt=60.0)}
    res = interleave({n: timed(fn) for n, fn in run.items()}, cfg["reps_corrected"])
    out = {"rtol": rtol, "atol": atol, "e_stop": E_CORRECTED, "rows": {}}
    for name, samples in res.items():
        o = samples["result"]
        out["rows"][name] = row(samples, 1e3, unit="ms", n_rhs=int(o.n_rhs), status=o.message, arrived=bool(o.arrived),
                                t_end=o.t_end, e_end=o.e_end, method_used=o.method, t_switch=o.t_switch)
    t_end = out["rows"]["library auto"]["t_end"]
    F = baselines.cvodes(t_end, rtol, atol, law="corrected")
    samples = interleave({"CVODES": timed(lambda: _try(baselines.cvodes_run, F, s0, p, k))}, cfg["reps_corrected"])
    (s_cv, n_cv), failed = samples["CVODES"]["result"]
    out["rows"]["CVODES"] = row(samples["CVODES"], 1e3, unit="ms", n_rhs=n_cv, status=failed or "ok",
                                arrived=not failed, t_end=t_end, max_num_steps=baselines.CVODES_MAX_STEPS)
    if not failed:
        s_lib = res["library auto"]["result"].samples[-1, 1:]
        out["library_auto_vs_cvodes"] = float(checks.scaled_error(s_lib, s_cv)[0])
    return out


def _try(fn, *args):
    """(fn(*args), None), or ((None, -1), the first line of the error) when it raises."""
    try:
        return fn(*args), None
    except RuntimeError as exc:
        return (None, -1), str(exc).strip().splitlines()[-1]
