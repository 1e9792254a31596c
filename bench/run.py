"""`make bench`: the generated code against what users would use instead.

    .venv/bin/python -m bench.run            # full run, writes bench/results.json and bench/RESULTS.md
    .venv/bin/python -m bench.run --quick    # smoke run (small sizes), writes out/bench-quick.{json,md}

Every figure is a median over repeated runs; every ratio is of two medians measured in this
run. The machine is shared and noisy: compare ratios, not absolute figures across runs.
"""
import argparse
import ctypes
import json
import math
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from auvpolar import clib

from . import baselines, checks, clibs, report
from .clibs import PD, PL, ptr

ROOT = Path(__file__).resolve().parent.parent
GOALS = {"section4_c_ms": 4.5, "vs_lambdify_solve_ivp": 120.0, "vs_cvodes": 3.0, "tau_ns": 40.0, "batch_s": 15.0}

FULL = dict(n_eval=10**6, reps_c=11, reps_py=5, single_calls=2000, reps_s4_c=21, reps_cvodes=11, reps_ivp=5,
            n_batch=10**4, t_batch=30.0, reps_soa=3, n_scalar=2000, reps_scalar=3, numpy_steps=500,
            reps_numpy=3, reps_derive=3, callgrind=True)
QUICK = dict(n_eval=10**4, reps_c=3, reps_py=3, single_calls=200, reps_s4_c=3, reps_cvodes=1, reps_ivp=1,
             n_batch=64, t_batch=1.0, reps_soa=1, n_scalar=64, reps_scalar=1, numpy_steps=50,
             reps_numpy=1, reps_derive=0, callgrind=False)
DT = 1e-3
E_STOP = 1e-10      # capture radius (below 1e-9 m; AUVPOLAR_E_MIN is 1e-12)
T_FINAL = 30.0


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def med(xs):
    return float(statistics.median(xs))


def timed(fn, reps):
    """(median seconds, all samples, last result) of reps calls of fn()."""
    ts, out = [], None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return med(ts), ts, out


def per_call(fn, calls, reps):
    """Median over reps of the mean time of one call, from loops of `calls` calls."""
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        ts.append((time.perf_counter() - t0) / calls)
    return med(ts), ts


# ---------------------------------------------------------------- machine and operation count

def rk4_ops(law="paper"):
    text = (ROOT / "generated" / "c" / "auvpolar_kernels.c").read_text()
    m = re.search(rf"auvk_rk4_step_{law}: (\d+) ops \(([^)]*)\)", text)
    if not m:
        raise RuntimeError("no operation count for the RK4 step in the banner of generated/c/auvpolar_kernels.c")
    return int(m.group(1)), dict((k, int(v)) for k, v in (t.split() for t in m.group(2).split(", ")))


def machine(h, cfg):
    sink = ctypes.c_long()
    n = 2 * 10**7 if cfg is QUICK else 10**8
    # the clock is a property of the core: time-sharing can only make the loop look slower, so
    # the fastest of the repeats estimates it (the median is recorded too)
    clocks = [8 * n / h.bench_clock(n, ctypes.byref(sink)) / 1e9 for _ in range(7)]
    ghz = max(clocks)
    ds = ctypes.c_double()
    lat = {}
    for i, name in enumerate(("sin", "cos", "atan2", "sqrt", "div", "sin_and_cos")):
        lat[name] = med([h.bench_libm(i, 10**6, ctypes.byref(ds)) * 1e3 for _ in range(5)])  # ns per call
    cpu = ""
    try:
        cpu = next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name"))
        mhz = next(float(l.split(":", 1)[1]) for l in open("/proc/cpuinfo") if l.startswith("cpu MHz"))
    except (OSError, StopIteration):
        mhz = float("nan")
    cc = subprocess.run(["gcc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    import casadi
    import scipy
    import sympy
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True).stdout.strip()
    except OSError:
        commit = ""
    return {
        "cpu": cpu, "cores": os.cpu_count(), "cpuinfo_mhz": mhz, "clock_ghz_measured": ghz,
        "clock_ghz_median": med(clocks),
        "clock_method": "a chain of dependent integer adds (1 cycle each) timed in C, fastest of 7",
        "libm_latency_ns": lat, "compiler": cc, "python": platform.python_version(),
        "numpy": np.__version__, "scipy": scipy.__version__, "sympy": sympy.__version__,
        "casadi": casadi.__version__, "commit": commit,
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
        "load_average_at_start": os.getloadavg(),
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


# ---------------------------------------------------------------- one controller evaluation

def controller(h, cfg, s0, p, k):
    import casadi as ca

    import auvpolar.generated as g

    n = cfg["n_eval"]
    rng = np.random.default_rng(7)
    xi = np.column_stack([rng.uniform(0.1, 100, n), rng.uniform(-math.pi, math.pi, n),
                          rng.uniform(-3, 3, (n, 3))])
    acc, nerr = np.zeros(3), ctypes.c_long()
    api = [h.bench_tau_api(n, ptr(xi), ptr(p), ptr(k), ptr(acc), ctypes.byref(nerr)) / n * 1e9
           for _ in range(cfg["reps_c"])]
    acc_api = acc.copy()
    kern = [h.bench_tau_kernel(n, ptr(xi), ptr(p), ptr(k), ptr(acc)) / n * 1e9 for _ in range(cfg["reps_c"])]
    out = {"n_states": n, "c_api_ns": med(api), "c_api_ns_all": api, "c_kernel_ns": med(kern),
           "c_kernel_ns_all": kern, "c_errors": nerr.value}

    # CasADi from Python: one call, and n through Function.map
    f = g.tau_paper
    x1 = xi[0]
    out["casadi_one_call_us"], _ = per_call(lambda: f(x1, p, k), cfg["single_calls"], cfg["reps_py"])
    out["casadi_one_call_us"] *= 1e6
    fm = f.map(n)
    XI = ca.DM(xi.T)
    tm, _, tau_cas = timed(lambda: fm(XI, p, k), cfg["reps_py"])
    out["casadi_map_ns"] = tm / n * 1e9
    tau_cas = np.array(tau_cas).T

    # lambdify + numpy: one call, and vectorized over the n states
    lam = baselines.Lambdified()
    x1t = tuple(float(v) for v in x1)
    pt, kt = tuple(p), tuple(k)
    out["lambdify_one_call_us"], _ = per_call(lambda: lam.tau(x1t, pt, kt), cfg["single_calls"], cfg["reps_py"])
    out["lambdify_one_call_us"] *= 1e6
    cols = tuple(xi.T)
    tl, _, tau_lam = timed(lambda: lam.tau(cols, pt, kt), cfg["reps_py"])
    out["lambdify_vectorized_ns"] = tl / n * 1e9
    tau_lam = np.asarray(tau_lam)[:, 0, :].T

    # agreement on every state: C (one call per state through ctypes on a sample), CasADi, lambdify
    lib = clib.load()
    idx = np.linspace(0, n - 1, min(n, 2000)).astype(int)
    tau_c = np.array([lib.tau("paper", xi[i], p, k)[1] for i in idx])
    out["check"] = {"c_vs_casadi": checks.tau_error(tau_c, tau_cas[idx]),
                    "lambdify_vs_casadi": checks.tau_error(tau_lam, tau_cas),
                    "c_sum_vs_casadi_sum": float(np.abs(acc_api - tau_cas.sum(axis=0)).max()
                                                 / np.abs(tau_cas.sum(axis=0)).max()),
                    "tolerance": checks.TAU_TOL}
    out["check"]["ok"] = bool(max(out["check"]["c_vs_casadi"], out["check"]["lambdify_vs_casadi"]) <= checks.TAU_TOL
                              and nerr.value == 0)
    out["ratios"] = {"lambdify_one_call_over_c": out["lambdify_one_call_us"] * 1e3 / out["c_api_ns"],
                     "casadi_one_call_over_c": out["casadi_one_call_us"] * 1e3 / out["c_api_ns"],
                     "casadi_map_over_c": out["casadi_map_ns"] / out["c_api_ns"],
                     "lambdify_vectorized_over_c": out["lambdify_vectorized_ns"] / out["c_api_ns"],
                     "c_api_over_kernel": out["c_api_ns"] / out["c_kernel_ns"]}
    return out


# ---------------------------------------------------------------- Section 4

def c_simulate_in_c(d, s0, p, k, check_every, dt, reps):
    opt = clib.SimOptions(T_FINAL, dt, E_STOP, 0.01, check_every, 1e-6)
    m = d.auvpolar_max_samples(ctypes.byref(opt))
    rows, res, rc = np.zeros((m, 7)), clib.SimResult(), ctypes.c_int()
    ts = [d.bench_simulate(0, ptr(s0), ptr(p), ptr(k), 0.0, ctypes.byref(opt), ptr(rows), m, ctypes.byref(res),
                           ctypes.byref(rc)) for _ in range(reps)]
    return med(ts), ts, rows[res.n_samples - 1, 1:].copy(), res


def section4(h, cfg, s0, p, k, variants):
    lib = clib.load()
    out = {"t_final": T_FINAL, "dt": DT, "e_stop": E_STOP, "rows": {}}
    reps = cfg["reps_s4_c"]
    runs = {}
    for ce in (0, 10):
        t, ts, o = timed(lambda: lib.simulate("paper", s0, p, k, t_final=T_FINAL, dt=DT, e_stop=E_STOP,
                                              sample_dt=0.01, check_every=ce), reps)
        runs[ce] = o
        out["rows"][f"c_rk4_check{ce}"] = {"ms": t * 1e3, "ms_all": [x * 1e3 for x in ts], "n_steps": o.n_steps,
                                           "via": "auvpolar.clib.load().simulate (one ctypes call), -O2 strict",
                                           "check_every": ce}
    o = runs[0]
    if not (o.status == 0 and o.arrived):
        raise RuntimeError(f"Section 4 in C did not arrive: {o}")
    t_star, s_c = o.t_end, o.samples[-1, 1:].copy()
    out["t_capture"], out["e_capture"], out["n_steps"] = t_star, o.e_end, o.n_steps
    t, ts, s_in, _ = c_simulate_in_c(h, s0, p, k, 0, DT, reps)
    out["rows"]["c_rk4_check0_timed_in_c"] = {"ms": t * 1e3, "ms_all": [x * 1e3 for x in ts], "n_steps": o.n_steps,
                                              "via": "auvpolar_simulate timed inside C (no ctypes)"}

    # CVODES over the output grid of the C run, up to its capture time
    grid = np.append(np.arange(0.0, t_star - 1e-12, 0.01), t_star)
    t0 = time.perf_counter()
    F = baselines.cvodes(grid)
    build = time.perf_counter() - t0
    t, ts, (s_cv, _) = timed(lambda: baselines.cvodes_run(F, s0, p, k), cfg["reps_cvodes"])
    st = F.stats()
    out["rows"]["cvodes"] = {"ms": t * 1e3, "ms_all": [x * 1e3 for x in ts], "construct_ms": build * 1e3,
                             "n_steps": int(st.get("nsteps", -1)), "n_rhs": int(st.get("nfevals", -1)),
                             "via": "casadi.integrator('cvodes', closed_loop_paper), rtol 1e-10, atol 1e-18, "
                                    f"{len(grid)}-point output grid"}

    # lambdify + solve_ivp RK45 rtol 1e-8 over [0, t*]
    lam = baselines.Lambdified()
    t, ts, (s_ivp, sol) = timed(lambda: baselines.solve_ivp_run(lam, s0, p, k, t_star), cfg["reps_ivp"])
    out["rows"]["lambdify_solve_ivp"] = {"ms": t * 1e3, "ms_all": [x * 1e3 for x in ts], "n_rhs": int(sol.nfev),
                                         "n_steps": int(len(sol.t) - 1),
                                         "via": "sympy.lambdify (numpy) + scipy solve_ivp RK45, rtol 1e-8, atol 1e-14"}

    # what the library could do: the same C with other flags, and larger steps
    for name, d in variants.items():
        t, ts, s_v, res = c_simulate_in_c(d, s0, p, k, 0, DT, reps)
        out["rows"][f"c_rk4_check0_{name}"] = {"ms": t * 1e3, "ms_all": [x * 1e3 for x in ts], "n_steps": res.n_steps,
                                               "via": f"auvpolar_simulate timed inside C, built {name}",
                                               "scaled_error_vs_strict": float(checks.scaled_error(s_v, s_c)[0])}
    for dt in (5e-3, 1e-2):
        t, ts, o2 = timed(lambda: lib.simulate("paper", s0, p, k, t_final=T_FINAL, dt=dt, e_stop=E_STOP,
                                               sample_dt=0.01, check_every=10), reps)
        # compared at the capture time of the dt = 1e-3 run, by CVODES's dense grid state nearest t*
        row = {"ms": t * 1e3, "ms_all": [x * 1e3 for x in ts], "n_steps": o2.n_steps, "t_capture": o2.t_end,
               "status": o2.message, "error_estimate": o2.error_estimate,
               "via": f"auvpolar.clib simulate, dt = {dt:g}, check_every 10"}
        if o2.status == 0:
            o3 = lib.simulate("paper", s0, p, k, t_final=t_star, dt=dt, e_stop=AUV_E_MIN, sample_dt=t_star,
                              check_every=0)
            if o3.status == 0 and abs(o3.t_end - t_star) < 1e-9:
                row["scaled_error_at_t_capture_vs_dt1e-3"] = float(checks.scaled_error(o3.samples[-1, 1:], s_c)[0])
        out["rows"][f"c_rk4_dt{dt:g}"] = row

    errs = {"cvodes_vs_c": float(checks.scaled_error(s_cv, s_c)[0]),
            "solve_ivp_vs_c": float(checks.scaled_error(s_ivp, s_c)[0]),
            "cvodes_vs_solve_ivp": float(checks.scaled_error(s_cv, s_ivp)[0]),
            "c_timed_in_c_vs_c": float(checks.scaled_error(s_in, s_c)[0])}
    out["final_states"] = {"c": s_c.tolist(), "cvodes": s_cv.tolist(), "solve_ivp": s_ivp.tolist()}
    out["check"] = {**errs, "tolerance": checks.SECTION4_TOL,
                    "ok": bool(max(errs.values()) <= checks.SECTION4_TOL and o.e_end < 1e-9)}
    c_ms = out["rows"]["c_rk4_check0"]["ms"]
    out["ratios"] = {"lambdify_solve_ivp_over_c": out["rows"]["lambdify_solve_ivp"]["ms"] / c_ms,
                     "cvodes_over_c": out["rows"]["cvodes"]["ms"] / c_ms,
                     "lambdify_solve_ivp_over_c_check10": out["rows"]["lambdify_solve_ivp"]["ms"]
                     / out["rows"]["c_rk4_check10"]["ms"],
                     "cvodes_over_c_check10": out["rows"]["cvodes"]["ms"] / out["rows"]["c_rk4_check10"]["ms"],
                     "check10_over_check0": out["rows"]["c_rk4_check10"]["ms"] / c_ms,
                     # per right-hand-side evaluation: RK4 makes 4 per step
                     "per_rhs_lambdify_over_c": (out["rows"]["lambdify_solve_ivp"]["ms"]
                                                 / out["rows"]["lambdify_solve_ivp"]["n_rhs"])
                     / (c_ms / (4 * o.n_steps)),
                     "per_rhs_cvodes_over_c": (out["rows"]["cvodes"]["ms"] / max(out["rows"]["cvodes"]["n_rhs"], 1))
                     / (c_ms / (4 * o.n_steps))}
    return out


AUV_E_MIN = 1e-12


# ---------------------------------------------------------------- batch of random initial states

def batch(h, s, cfg, p, k):
    n, T = cfg["n_batch"], cfg["t_batch"]
    s0 = baselines.random_states(n)
    out = {"n": n, "t_final": T, "dt": DT, "e_stop": E_STOP, "threads": 2, "rows": {}}

    # SoA, vectorized across trajectories, 2 threads: the full batch
    ts, res = [], None
    for _ in range(cfg["reps_soa"]):
        res = clibs.batch_soa(s, s0, p, k, t_final=T, dt=DT, e_stop=E_STOP, nthreads=2)
        ts.append(res[0])
        log(f"  soa batch {res[0]:.2f} s")
    _, soa_end, soa_steps, soa_status = res
    lane_steps = int(soa_steps.sum())
    out["lane_steps"] = lane_steps
    out["max_steps"] = int(soa_steps.max())
    out["arrived"] = int((np.hypot(soa_end[:, 0], soa_end[:, 1]) < E_STOP).sum())
    out["rows"]["c_soa_simd_2threads"] = {
        "s": med(ts), "s_all": ts, "measured_on": n, "ns_per_lane_step": med(ts) / lane_steps * 1e9,
        "via": f"bench/c/batch_soa.c: SoA blocks of {s.bench_soa_block()} trajectories, the generated RK4 kernel "
               "body in a #pragma omp simd loop, libmvec, -O3 -march=native, 2 pthreads"}

    # scalar: each trajectory one auvpolar_simulate call, 2 pthreads, on the first n_scalar trajectories
    m = min(cfg["n_scalar"], n)
    ts = []
    for _ in range(cfg["reps_scalar"]):
        r = clibs.batch_threads(h, s0[:m], p, k, t_final=T, dt=DT, e_stop=E_STOP, nthreads=2)
        ts.append(r[0])
        log(f"  scalar batch of {m}: {r[0]:.2f} s")
    _, sc_end, sc_steps, sc_status = r
    sub_steps = int(sc_steps.sum())
    out["rows"]["c_scalar_2threads"] = {
        "s": med(ts) * lane_steps / sub_steps, "s_all_measured": ts, "measured_on": m,
        "ns_per_lane_step": med(ts) / sub_steps * 1e9,
        "via": "auvpolar_simulate per trajectory (-O2 strict, the runtime build), 2 pthreads; "
               f"measured on {m} trajectories, scaled to the batch by lane-steps"}

    # numpy vectorized RK4 (lambdify pieces) over the whole batch, a few steps, scaled by steps
    lam = baselines.Lambdified()
    steps = cfg["numpy_steps"]
    t_np = steps * DT
    tn, tss, (np_end, np_steps) = timed(lambda: lam.batch_rk4(s0, p, k, t_final=t_np, dt=DT, e_stop=E_STOP),
                                        cfg["reps_numpy"])
    out["rows"]["numpy_vectorized"] = {
        "s": tn / steps * out["max_steps"], "s_all_measured": tss, "measured_on": n, "measured_steps": steps,
        "ms_per_step": tn / steps * 1e3,
        "via": "lambdify (numpy) closed loop, RK4 vectorized over the batch (1 thread; numpy's ufuncs do not "
               f"thread), {steps} steps measured, scaled to the {out['max_steps']} steps of the full batch"}

    # agreement: SoA vs scalar over the scalar subset (full horizon); numpy vs scalar C over its horizon
    same_steps, err = checks.batch_agreement(soa_end[:m], soa_steps[:m], sc_end, sc_steps)
    c_short = clibs.batch_threads(h, s0, p, k, t_final=t_np, dt=DT, e_stop=E_STOP, nthreads=2)
    same_np, err_np = checks.batch_agreement(np_end, np_steps, c_short[1], c_short[2])
    out["check"] = {"soa_vs_scalar_same_steps": same_steps, "soa_vs_scalar": err,
                    "numpy_vs_scalar_same_steps": same_np, "numpy_vs_scalar": err_np,
                    "numpy_horizon_s": t_np, "tolerance": checks.BATCH_TOL,
                    "nonfinite": int((soa_status != 0).sum() + (sc_status != 0).sum())}
    out["check"]["ok"] = bool(same_steps and same_np and max(err, err_np) <= checks.BATCH_TOL
                              and out["check"]["nonfinite"] == 0)
    soa_s = out["rows"]["c_soa_simd_2threads"]["s"]
    out["ratios"] = {"scalar_over_soa": out["rows"]["c_scalar_2threads"]["s"] / soa_s,
                     "numpy_over_soa": out["rows"]["numpy_vectorized"]["s"] / soa_s,
                     "numpy_over_scalar": out["rows"]["numpy_vectorized"]["s"] / out["rows"]["c_scalar_2threads"]["s"]}
    return out


# ---------------------------------------------------------------- make derive

def derive(cfg):
    if not cfg["reps_derive"]:
        return {"skipped": "quick mode"}
    ts = []
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    for _ in range(cfg["reps_derive"]):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "derivations.derive", "--out", tmp], cwd=ROOT, env=env,
                           check=True, capture_output=True)
            ts.append(time.perf_counter() - t0)
        log(f"  derive {ts[-1]:.1f} s")
    return {"s": med(ts), "s_all": ts, "command": "python -m derivations.derive --out <tmp> (PYTHONHASHSEED=0)"}


# ---------------------------------------------------------------- the profile

def callgrind(cfg, n_steps):
    if not cfg["callgrind"]:
        return {"skipped": "quick mode"}
    if not shutil.which("valgrind"):
        return {"skipped": "valgrind not found"}
    src = ROOT / "generated" / "c"
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "profile"
        subprocess.run(["gcc", *clib.STRICT, "-g", "-I", str(src), str(ROOT / "bench" / "c" / "profile_main.c"),
                        str(ROOT / "bench" / "c" / "harness.c"), str(src / "auvpolar.c"),
                        str(src / "auvpolar_kernels.c"), "-pthread", "-lm", "-o", str(exe)], check=True)
        for ce in (0, 10):
            cg = Path(tmp) / f"cg{ce}.out"
            subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={cg}", str(exe), str(ce)],
                           check=True, capture_output=True)
            ann = subprocess.run(["callgrind_annotate", "--inclusive=no", str(cg)], capture_output=True,
                                 text=True).stdout
            funcs = {}
            for line in ann.splitlines():
                mm = re.match(r"\s*([\d,]+) \([\s\d.]+%\)\s+(\S+):(\S+)", line)
                if mm:
                    name = mm.group(3)
                    funcs[name] = funcs.get(name, 0) + int(mm.group(1).replace(",", ""))
            out[f"check_every_{ce}"] = funcs
    # group per RK4 step of Section 4 (the profile program also evaluates tau 10^5 times, twice)
    f0 = out["check_every_0"]
    groups = {"kernel auvk_rk4_step_paper": ("auvk_rk4_step_paper",),
              "atan2 (libm)": ("atan2", "__ieee754_atan2_fma", "__atan2_fma"),
              "sin, cos, sincos (libm)": ("__sincos_fma", "__sin_fma", "__cos_fma", "sincos", "sin", "cos"),
              "auvpolar_simulate, step (loop, checks)": ("auvpolar_simulate", "step")}
    per = {}
    for g, names in groups.items():
        per[g] = sum(v for kk, v in f0.items() if kk in names) / n_steps
    out["per_rk4_step_instructions"] = per
    out["tau_api_instructions_per_call"] = (f0.get("bench_tau_api", 0) + f0.get("tau_polar", 0)
                                            + f0.get("auvpolar_tau_paper", 0) + f0.get("all_finite", 0)
                                            + f0.get("check_params", 0)) / 1e5
    out["note"] = ("Instruction counts (Ir) by callgrind of bench/c/profile_main.c; libm's functions are "
                   "attributed by name, the tau loops run 10^5 evaluations each")
    return out


# ---------------------------------------------------------------- bounds

def bounds(mach, s4, bat):
    ops, by_kind = rk4_ops()
    ghz = mach["clock_ghz_measured"]
    fp_per_cycle = 2      # two FMA/FP ports per core on this core (scalar: one op each per cycle)
    lanes = 8             # AVX-512: 8 doubles per vector instruction
    step_ns = ops / (fp_per_cycle * ghz)
    s4_bound_ms = s4["n_steps"] * step_ns * 1e-6
    batch_bound_s = bat["lane_steps"] * ops / (2 * fp_per_cycle * lanes * ghz * 1e9)
    batch_scalar_bound_s = bat["lane_steps"] * ops / (2 * fp_per_cycle * ghz * 1e9)
    measured_step = s4["rows"]["c_rk4_check0_timed_in_c"]["ms"] * 1e6 / s4["n_steps"]
    return {
        "rk4_step_ops": ops, "rk4_step_ops_by_kind": by_kind,
        "model": f"time >= ops / (cores x {fp_per_cycle} FP ops per cycle x lanes x clock), every op (even sin, "
                 f"atan2) counted as one instruction, clock {ghz:.2f} GHz measured",
        "rk4_step_bound_ns_scalar": step_ns, "rk4_step_measured_ns": measured_step,
        "rk4_step_measured_over_bound": measured_step / step_ns,
        "section4_bound_ms": s4_bound_ms, "section4_measured_over_bound": s4["rows"]["c_rk4_check0"]["ms"] / s4_bound_ms,
        "batch_bound_s_2cores_avx512": batch_bound_s,
        "batch_soa_measured_over_bound": bat["rows"]["c_soa_simd_2threads"]["s"] / batch_bound_s,
        "batch_bound_s_2cores_scalar": batch_scalar_bound_s,
        "batch_scalar_measured_over_scalar_bound": bat["rows"]["c_scalar_2threads"]["s"] / batch_scalar_bound_s,
    }


def goals(res):
    s4, c = res["section4"], res["controller"]
    r = {
        "section4_c_ms": (s4["rows"]["c_rk4_check0"]["ms"], "<=", GOALS["section4_c_ms"]),
        "vs_lambdify_solve_ivp": (s4["ratios"]["lambdify_solve_ivp_over_c"], ">=", GOALS["vs_lambdify_solve_ivp"]),
        "vs_cvodes": (s4["ratios"]["cvodes_over_c"], ">=", GOALS["vs_cvodes"]),
        "tau_ns": (c["c_api_ns"], "<=", GOALS["tau_ns"]),
        "batch_s": (res["batch"]["rows"]["c_soa_simd_2threads"]["s"], "<=", GOALS["batch_s"]),
    }
    return {k: {"measured": v, "goal": f"{op} {g}", "met": bool(v <= g if op == "<=" else v >= g)}
            for k, (v, op, g) in r.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: small sizes, no derive, no profile")
    ap.add_argument("--out", type=Path, default=None, help="folder for results.json and RESULTS.md")
    a = ap.parse_args(argv)
    cfg = QUICK if a.quick else FULL
    out_dir = a.out or (ROOT / "out" / "bench-quick" if a.quick else ROOT / "bench")
    t_start = time.perf_counter()
    log("building the C")
    h = clibs.harness()
    s = clibs.soa()
    variants = {"-O3 -march=native": clibs.variant(("-std=c99", "-O3", "-march=native")),
                "-O3 -march=native -ffast-math": clibs.variant(("-std=c99", "-O3", "-march=native", "-ffast-math"))}
    s0, p, k = baselines.scenario()
    res = {"mode": "quick" if a.quick else "full", "config": cfg}
    log("machine");        res["machine"] = machine(h, cfg)
    log("controller");     res["controller"] = controller(h, cfg, s0, p, k)
    log("section 4");      res["section4"] = section4(h, cfg, s0, p, k, variants)
    log("batch");          res["batch"] = batch(h, s, cfg, p, k)
    log("derive");         res["derive"] = derive(cfg)
    log("profile");        res["profile"] = callgrind(cfg, res["section4"]["n_steps"])
    res["bounds"] = bounds(res["machine"], res["section4"], res["batch"])
    res["goals"] = goals(res)
    res["checks_ok"] = all(res[s_]["check"]["ok"] for s_ in ("controller", "section4", "batch"))
    res["wall_s"] = time.perf_counter() - t_start
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "results.json").write_text(json.dumps(res, indent=1, default=float) + "\n")
    (out_dir / "RESULTS.md").write_text(report.markdown(res))
    log(f"wrote {out_dir / 'results.json'} and {out_dir / 'RESULTS.md'} in {res['wall_s']:.0f} s")
    print(report.summary(res))
    return 0 if res["checks_ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
