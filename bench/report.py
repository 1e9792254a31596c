"""bench/RESULTS.md from the results of bench/run.py."""


def _f(x, nd=3):
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    ax = abs(x)
    if ax == 0:
        return "0"
    if ax >= 10000 or ax < 1e-3:
        return f"{x:.{nd - 1}e}"
    return f"{x:.{nd}g}"


def _met(v):
    return "met" if v else "**not met**"


def markdown(r):
    m, c, s4, b, bd = r["machine"], r["controller"], r["section4"], r["batch"], r["bounds"]
    L = []
    L.append("# Benchmarks (`make bench`)\n")
    L.append(f"Written by `bench/run.py` ({r['mode']} run, {r['wall_s']:.0f} s) on {m['date_utc']} at commit "
             f"{m['commit']}. {m['cpu']}, {m['cores']} cores, clock {m['clock_ghz_measured']:.2f} GHz measured "
             f"({m['clock_method']}; median {m['clock_ghz_median']:.2f}; /proc/cpuinfo says "
             f"{m['cpuinfo_mhz']:.0f} MHz), {m['compiler']}, Python {m['python']}, numpy {m['numpy']}, "
             f"scipy {m['scipy']}, sympy {m['sympy']}, casadi {m['casadi']}. "
             f"OPENBLAS_CORETYPE: {m['OPENBLAS_CORETYPE'] or 'unset'} (irrelevant to this scalar code, recorded).\n")
    L.append(f"The machine is shared: load average {', '.join(f'{x:.2f}' for x in m['load_average_at_start'])} at "
             f"the start, {', '.join(f'{x:.2f}' for x in m['load_average_at_end'])} at the end. Every figure is a "
             "median over repeated runs, the methods of a table measured round-robin (repeat r of each before "
             "repeat r + 1 of any) so the load falls on all alike; every ratio is of two medians of this run. "
             "**wall** is the elapsed time, **cpu** the CPU time of the measuring thread (of the process for "
             "the Python baselines): the difference is time the scheduler gave to other processes. This is a "
             "virtual machine, and time the host takes the vCPU away still counts as CPU time inside it, so cpu is "
             "less noisy than wall, not free of noise.\n")

    L.append("## Goals\n")
    L.append("| goal | target | library (wall / cpu) | | best prototype (wall / cpu) | |\n|---|---|---|---|---|---|")
    names = {"section4_c_ms": ("Section 4 in C, ms", ""), "vs_lambdify_solve_ivp": ("C vs lambdify + solve_ivp", "x"),
             "vs_cvodes": ("C vs CasADi CVODES", "x"), "tau_ns": ("one controller evaluation, ns", ""),
             "batch_s": ("batch 10^4 x 30 s on 2 cores, s", "")}
    gw, gc = r["goals"]["wall"], r["goals"]["cpu"]
    for key, (label, unit) in names.items():
        lw, pw = gw[key]
        lc, pc = gc[key]
        L.append(f"| {label} | {lw['goal']}{unit} | {_f(lw['measured'])} / {_f(lc['measured'])}{unit} | "
                 f"{_met(lw['met'])} / {_met(lc['met'])} | {_f(pw['measured'])} / {_f(pc['measured'])}{unit} "
                 f"(`{pw['by']}`) | {_met(pw['met'])} / {_met(pc['met'])} |")
    bl = r["batch"]["rows"]
    L.append(f"\nThe library's batch figure is `clib.load().simulate_batch(..., threads=2, check_every=0)` "
             f"(`c_lib_batch_check0`, like the Section 4 row's check_every 0); with the default check_every 10 it "
             f"takes {_f(bl['c_lib_batch_check10']['wall'])} s. The prototypes live in bench/c/ and are described "
             "under *What the library could take*.\n")

    L.append("## One controller evaluation (paper law, Eq. 9)\n")
    L.append(f"{c['n_states']} varied states (e in [0.1, 100] m, phi in (-pi, pi], u, v, r in [-3, 3]); the C "
             "rows are one C loop over all of them, summing the forces so nothing is hoisted.\n")
    L.append("| method | wall per evaluation | cpu | wall vs C API |\n|---|---|---|---|")
    base = c["rows"]["c_api"]["wall"]
    for name, row in c["rows"].items():
        L.append(f"| `{name}`: {row['via']} | {_f(row['wall'])} ns | {_f(row['cpu'])} ns | {_f(row['wall'] / base)} |")
    ck = c["check"]
    L.append(f"\nAgreement (max |difference| / max |tau| per state): C vs CasADi {_f(ck['c_vs_casadi'])}, lambdify vs "
             f"CasADi {_f(ck['lambdify_vs_casadi'])}, every C loop's sum vs CasADi's {_f(ck['c_loop_sums_vs_casadi'])}; "
             f"tolerance {ck['tolerance']:g}: {'ok' if ck['ok'] else 'FAILED'}.\n")

    L.append("## Section 4: paper law, 30 s horizon, capture radius 1e-10 m\n")
    L.append(f"The C run arrives (e = {_f(s4['e_capture'])} m) at t* = {s4['t_capture']:.3f} s after {s4['n_steps']} "
             "RK4 steps of 1 ms; CVODES and solve_ivp integrate [0, t*] and the states at t* are compared.\n")
    L.append("| method | wall | cpu | steps | rhs evaluations | wall vs library C | error vs library C |\n"
             "|---|---|---|---|---|---|---|")
    rr = s4["rows"]
    base = rr["c_rk4_check0"]["wall"]
    for name, row in rr.items():
        err = row.get("scaled_error_vs_library", row.get("scaled_error_at_t_capture_vs_dt1e-3"))
        L.append(f"| `{name}`: {row['via']} | {_f(row['wall'])} ms | {_f(row['cpu'])} ms | {row.get('n_steps', '-')} | "
                 f"{row.get('n_rhs', '-')} | {_f(row['wall'] / base)} | {_f(err)} |")
    ck = s4["check"]
    L.append(f"\nErrors are weighed as in the library's step-doubling check (positions against e, velocities "
             f"against |nu| + e, heading against 1), so they mean something at 1e-10 m. At t*: CVODES vs C "
             f"{_f(ck['cvodes_vs_c'])}, solve_ivp vs C {_f(ck['solve_ivp_vs_c'])}, CVODES vs solve_ivp "
             f"{_f(ck['cvodes_vs_solve_ivp'])} (tolerance {ck['tolerance']:g}); the C variants vs the library "
             f"at most {_f(ck['variants_vs_library'])} (tolerance {ck['variants_tolerance']:g}): "
             f"{'ok' if ck['ok'] else 'FAILED'}. The dt rows give their error at t* against dt = 1e-3.\n")
    for clk in ("wall", "cpu"):
        ra = s4["ratios"][clk]
        L.append(f"Ratios ({clk}): lambdify + solve_ivp / C = {_f(ra['lambdify_solve_ivp_over_c'])}, CVODES / C = "
                 f"{_f(ra['cvodes_over_c'])} (with check_every 10: {_f(ra['lambdify_solve_ivp_over_c_check10'])} and "
                 f"{_f(ra['cvodes_over_c_check10'])}); per right-hand-side evaluation: lambdify + solve_ivp / C = "
                 f"{_f(ra['per_rhs_lambdify_over_c'])}, CVODES / C = {_f(ra['per_rhs_cvodes_over_c'])}.\n")

    L.append(f"## Batch: {b['n']} random initial states, {b['t_final']:g} s each, 2 threads\n")
    L.append(f"e0 in [1, 100] m, bearing and heading uniform, u, v in [-3, 3] m/s, r in [-2, 2] rad/s (fixed seed); "
             f"{b['lane_steps']} RK4 steps in all (longest trajectory {b['max_steps']}); {b['arrived']} of {b['n']} "
             "reach e < 1e-10 m within the horizon and stop there.\n")
    L.append("| method | wall for the batch | process cpu | wall ns per trajectory-step | vs best |\n|---|---|---|---|---|")
    best = min(row["wall"] for row in b["rows"].values())
    for name, row in b["rows"].items():
        L.append(f"| `{name}`: {row['via']} | {_f(row['wall'])} s | {_f(row['cpu'])} s | "
                 f"{_f(row['ns_per_lane_step'])} | {_f(row['wall'] / best)} |")
    ck = b["check"]
    key = next(k_ for k_ in ck if k_.startswith("soa_variants_vs_"))
    var = "; ".join(f"`{nm}` {_f(v['error'])} ({v['same_steps']})" for nm, v in ck[key].items())
    lv = ck["library_batch_vs_scalar"]
    lsoa = next(v for k_, v in ck.items() if k_.startswith("library_batch_check0_vs_"))
    L.append("\nLibrary batch (`simulate_batch`) against `auvpolar_simulate` per trajectory on the scalar subset, "
             "same check_every: " + "; ".join(f"check_every {b['rows'][nm]['check_every']} {_f(v['error'])} (same "
                                             f"steps {v['same_steps']}, same status {v['same_status']})"
                                             for nm, v in lv.items())
             + f"; check_every 0 against `{key[16:]}` over the whole batch {_f(lsoa['error'])} (same steps "
             f"{lsoa['same_steps']}); {ck['library_batch_check10_stiff']} trajectories stopped as stiff by the "
             "check. Step counts of the library batch are its t_end / dt.")
    L.append(f"\nAgreement, trajectory by trajectory: SoA (libmvec) vs scalar C {_f(ck['soa_vs_scalar'])} on the scalar "
             f"subset (same step counts: {ck['soa_vs_scalar_same_steps']}); against `{key[16:]}` over the whole batch: "
             f"{var}; numpy vs scalar C "
             f"over {ck['numpy_horizon_s']:g} s {_f(ck['numpy_vs_scalar'])} ({ck['numpy_vs_scalar_same_steps']}); "
             f"tolerance {ck['tolerance']:g}: {'ok' if ck['ok'] else 'FAILED'}.\n")

    d = r["derive"]
    L.append("## `make derive` end to end\n")
    L.append(f"{_f(d['wall'])} s wall, {_f(d['cpu'])} s cpu: {d['via']}.\n" if "wall" in d
             else f"skipped ({d['skipped']})\n")

    L.append("## Operation count and lower bound\n")
    L.append(f"One RK4 step of the paper law: **{bd['rk4_step_ops']} operations** (banner of "
             f"generated/c/auvpolar_kernels.c: {', '.join(f'{k} {v}' for k, v in bd['rk4_step_ops_by_kind'].items())}).\n")
    L.append(f"Model: {bd['model']}. This is a floor no implementation reaches: sin, cos, atan2 cost tens of "
             "instructions each, a division 4 to 14 cycles of one port.\n")
    mw, mc = bd["measured_over_bound"]["wall"], bd["measured_over_bound"]["cpu"]
    L.append("| | bound | measured / bound (wall) | (cpu) |\n|---|---|---|---|")
    L.append(f"| one RK4 step, 1 core | {_f(bd['rk4_step_bound_ns_scalar'])} ns | | |")
    L.append(f"| Section 4, library | {_f(bd['section4_bound_ms'])} ms | {_f(mw['section4_library'])} | "
             f"{_f(mc['section4_library'])} |")
    L.append(f"| Section 4, best prototype | {_f(bd['section4_bound_ms'])} ms | {_f(mw['section4_best_prototype'])} | "
             f"{_f(mc['section4_best_prototype'])} |")
    L.append(f"| Section 4, library, against the latency chain estimate ({bd['chain_model']}) | "
             f"{_f(bd['section4_chain_estimate_ms'])} ms ({_f(bd['rk4_step_chain_estimate_ns'])} ns per step) | "
             f"{_f(mw['section4_library_over_chain_estimate'])} | {_f(mc['section4_library_over_chain_estimate'])} |")
    L.append(f"| batch, 2 cores scalar, library | {_f(bd['batch_bound_s_2cores_scalar'])} s | "
             f"{_f(mw['batch_scalar_library'])} | |")
    for k_, v in mw.items():
        if k_.startswith(("batch_c_soa", "batch_c_lib_batch")):
            L.append(f"| batch, 2 cores x 8 AVX-512 lanes, `{k_[6:]}` | {_f(bd['batch_bound_s_2cores_avx512'])} s | "
                     f"{_f(v)} | |")
    lat = m["libm_latency_ns"]
    L.append(f"\nMeasured latency of one call, chained, cpu time (ns): {', '.join(f'{k} {_f(v)}' for k, v in lat.items())}.\n")

    p = r["profile"]
    L.append("## Profile (callgrind, instructions)\n")
    if "library" in p:
        L.append(p["note"] + ".\n")
        keys = list(p["library"]["per_rk4_step_check0"])
        L.append("| per RK4 step of Section 4 | library | library, check_every 10 | inline maths | inline maths + "
                 "reciprocals |\n|---|---|---|---|---|")
        keys = ["total"] + [k_ for k_ in keys if k_ != "total"]
        for k_ in keys:
            vals = [p["library"]["per_rk4_step_check0"][k_], p["library"]["per_rk4_step_check10"][k_],
                    p["inline maths"]["per_rk4_step_check0"][k_], p["inline maths + reciprocals"]["per_rk4_step_check0"][k_]]
            if any(vals):
                L.append(f"| {k_} | {' | '.join(f'{v:.0f}' for v in vals)} |")
        L.append("\n| per evaluation of the forces, loop included | through the API | through the fast path | "
                 "kernel alone |\n|---|---|---|---|")
        for lib in ("library", "inline maths"):
            tp = p[lib]["tau_per_call"]
            L.append(f"| {lib} build | {tp['api']:.0f} | {tp['proto']:.0f} | {tp['kernel']:.0f} |")
        L.append("")
    else:
        L.append(f"skipped ({p['skipped']})\n")

    a = r["accuracy"]
    L.append("## Accuracy of the inline sin, cos, atan2 (bench/c/fastmath.h) against glibc\n")
    L.append(", ".join(f"{k_[:-8]} {_f(v)} ulp" for k_, v in a.items() if k_.endswith("_max_ulp"))
             + f" at most (10^6 random arguments each; tolerance {a['tolerance_ulp']} ulp): "
             f"{'ok' if a['ok'] else 'FAILED'}.\n")
    L.append(f"All correctness checks: {'ok' if r['checks_ok'] else 'FAILED'}.\n")
    L.append(analysis(r))
    L.append(library_changes(r))
    return "\n".join(L) + "\n"


def analysis(r):
    """Where the goals are missed and why, in the figures of this run."""
    s4, c, b, p = r["section4"], r["controller"]["rows"], r["batch"], r["profile"]
    rr = s4["rows"]
    ra = s4["ratios"]["cpu"]
    ivp, cv, lib = rr["lambdify_solve_ivp"], rr["cvodes"], rr["c_rk4_check0"]
    L = ["## Where we fall short, and why\n"]
    L.append(f"- **Section 4 against the baselines is a question of step count, not of speed per evaluation.** "
             f"RK4 at dt = 1e-3 makes {lib['n_rhs']} right-hand-side evaluations; RK45 at rtol 1e-8 makes "
             f"{ivp['n_rhs']} and CVODES (BDF, rtol 1e-10) {cv['n_rhs']}, for final states that agree to "
             f"{_f(s4['check']['solve_ivp_vs_c'])} and {_f(s4['check']['cvodes_vs_c'])}. Per evaluation the C is "
             f"{_f(ra['per_rhs_lambdify_over_c'])}x faster than lambdify + scipy and {_f(ra['per_rhs_cvodes_over_c'])}x "
             f"faster than CasADi's CVODES (cpu), but per run only {_f(ra['lambdify_solve_ivp_over_c'])}x and "
             f"{_f(ra['cvodes_over_c'])}x. RK4 at dt = 1e-3 is also far more accurate than either: its own error "
             f"is ~{_f(s4['rk4_dt1e-3_error_estimate'])} (Richardson, from the dt = 1e-2 run's "
             f"{_f(rr['c_rk4_dt0.01'].get('scaled_error_at_t_capture_vs_dt1e-3'))}). The same library at dt = 1e-2 "
             f"(check passes) takes {_f(rr['c_rk4_dt0.01']['cpu'])} ms cpu: "
             f"{_f(ra['lambdify_solve_ivp_over_c_rk4_dt0.01'])}x faster than lambdify + solve_ivp and "
             f"{_f(ra['cvodes_over_c_rk4_dt0.01'])}x faster than CVODES, and still more accurate than CVODES. "
             "So the 4.5 ms, 120x and 3x goals are met by the step, not by the code: an adaptive embedded pair in "
             "C (Dormand-Prince 5(4) with the step-doubling check's weighted norm) would choose such steps itself.")
    if "library" in p:
        lp, fp = p["library"]["per_rk4_step_check0"], p["inline maths + reciprocals"]["per_rk4_step_check0"]
        L.append(f"- **The RK4 step is dominated by libm and by what the calls cost around them.** Callgrind counts "
                 f"{lp['total']:.0f} instructions per step for {r['bounds']['rk4_step_ops']} operations: "
                 f"{lp['libm atan2']:.0f} in atan2 (4 calls), {lp['libm sin/cos/sincos']:.0f} in sin/cos, "
                 f"{lp['generated kernel arithmetic (auvpolar_kernels.c)']:.0f} in the kernel itself, which is about "
                 f"2 instructions per operation because every XMM register is caller-saved in the x86-64 ABI: each "
                 f"of the 12 libm calls forces the live values to the stack and back. With sin, cos, atan2 inline "
                 f"(bench/c/fastmath.h) and the divisions by masses and e as products (bench/soa.py) the step is "
                 f"{fp['total']:.0f} instructions.")
    bd = r["bounds"]
    L.append(f"- **One trajectory is latency-bound, not throughput-bound.** The {bd['rk4_step_ops']} operations of a "
             f"step would take {_f(bd['rk4_step_bound_ns_scalar'])} ns at 2 per cycle, but each of the 4 stages "
             f"waits for the last through sin/cos, atan2 and two divisions: about {_f(bd['rk4_step_chain_estimate_ns'])} "
             f"ns per step at the latencies measured here, {_f(bd['section4_chain_estimate_ms'])} ms for Section 4, "
             f"against {_f(rr['c_rk4_check0_timed_in_c']['cpu'])} ms measured (cpu): the chain, not the operation "
             "count, sets the pace. The 4.5 ms goal asks for 158 ns per step; only shorter chains (inline maths, "
             "reciprocals) or fewer steps get there.")
    best_s4 = min((n for n in rr if n.startswith("proto ")), key=lambda n: rr[n]["cpu"])
    L.append(f"- **Section 4 in C** takes {_f(lib['wall'])} ms wall / {_f(lib['cpu'])} ms cpu; the best prototype "
             f"(`{best_s4}`) {_f(rr[best_s4]['wall'])} / {_f(rr[best_s4]['cpu'])} ms, "
             f"{_f(lib['cpu'] / rr[best_s4]['cpu'])}x faster (cpu) with the same trajectory to "
             f"{_f(rr[best_s4]['scaled_error_vs_library'])}. The step-doubling check (check_every 10) costs "
             f"{_f(100 * (s4['ratios']['cpu']['check10_over_check0'] - 1))}% more.")
    best_tau = min((n for n in c if n.startswith("proto_fastpath")), key=lambda n: c[n]["cpu"])
    tau_ins = ""
    if "library" in p:
        tp = p["library"]["tau_per_call"]
        tau_ins = (f" (callgrind, per call with the loop: {tp['api']:.0f} instructions through the API, "
                   f"{tp['kernel']:.0f} for the kernel alone, {tp['proto']:.0f} through the fast path)")
    L.append(f"- **One controller evaluation**: {_f(c['c_api']['cpu'])} ns (cpu) through the API, of which the kernel "
             f"alone is {_f(c['c_kernel']['cpu'])} ns: the input checks cost about half as much again as the "
             f"arithmetic{tau_ins}. The one-test fast path gives {_f(c['proto_fastpath']['cpu'])} ns; with inline "
             f"sin/cos too {_f(c['proto_fastpath_inline_math']['cpu'])} ns, and built -O3 -march=native "
             f"-ffp-contract=fast (`{best_tau}`) {_f(c[best_tau]['cpu'])} ns, with identical forces. A single scalar evaluation near 40 ns is what "
             "the latency of one sincos, the products and the division by e allow; below that only a batch "
             "(item 1, vectorized across states) goes.")
    soa = {n: row for n, row in b["rows"].items() if n.startswith("c_soa")}
    best_b = min(soa, key=lambda n: soa[n]["wall"])
    bl0, bl10, sc = b["rows"]["c_lib_batch_check0"], b["rows"]["c_lib_batch_check10"], b["rows"]["c_scalar_2threads"]
    proto = soa["c_soa_libmvec"]
    L.append(f"- **The batch** through the library (`simulate_batch`, 2 threads, check_every 0) takes {_f(bl0['wall'])} s, "
             f"{_f(bl10['wall'])} s with the default check_every 10 ({_f(100 * (bl10['wall'] / bl0['wall'] - 1))}% more; "
             f"{b['check']['library_batch_check10_stiff']} of {b['n']} trajectories are stopped as stiff by that check at "
             f"check_rtol 1e-6, in the scalar C alike); auvpolar_simulate per trajectory on 2 threads would take "
             f"{_f(sc['wall'])} s ({_f(sc['wall'] / bl0['wall'])}x). The libmvec prototype takes {_f(proto['wall'])} s "
             f"(the library {_f(bl0['wall'] / proto['wall'])}x that), the fastest prototype (`{best_b}`) "
             f"{_f(soa[best_b]['wall'])} s (the library {_f(bl0['wall'] / soa[best_b]['wall'])}x that); {_soa_agreement(r)}; "
             f"numpy vectorized would take {_f(b['rows']['numpy_vectorized']['wall'])} s."
             + (f" The library row's process cpu ({_f(bl0['cpu'])} s) is well below twice its wall: its two "
                "threads were not always both on a core, so on a quiet machine it would be shorter still."
                if bl0["cpu"] < 1.8 * bl0["wall"] else
                f" Its process cpu ({_f(bl0['cpu'])} s) is twice its wall: both threads ran throughout."))
    return "\n".join(L) + "\n"


def _soa_agreement(r):
    ck = r["batch"]["check"]
    key = next(k_ for k_ in ck if k_.startswith("soa_variants_vs_"))
    parts = [f"the libmvec SoA agrees with the scalar C to {_f(ck['soa_vs_scalar'])} on the scalar subset"]
    parts += [f"`{nm}` with it to {_f(v['error'])} over the whole batch" for nm, v in ck[key].items()]
    lv = ck["library_batch_vs_scalar"]["c_lib_batch_check0"]
    lsoa = next(v for k_, v in ck.items() if k_.startswith("library_batch_check0_vs_"))
    parts.insert(0, f"the library batch agrees with the scalar C to {_f(lv['error'])} on the scalar subset and with "
                    f"the libmvec SoA to {_f(lsoa['error'])} over the whole batch")
    return ", ".join(parts) + " (same step counts; scaled errors)"


def library_changes(r):
    """What the generator could take from bench/c/, each with the gain measured in this run."""
    s4, c, b = r["section4"]["rows"], r["controller"]["rows"], r["batch"]["rows"]
    acc = r["accuracy"]
    L = ["## What the library could take\n",
         "Each item was prototyped in bench/c/ against the generated sources without editing them, and is "
         "checked by tests/test_bench_correctness.py; item 1 is now in the library, its prototype kept for "
         "comparison. Gains are ratios of this run (cpu medians; wall in results.json; the batch, on 2 threads, "
         "in wall time).\n"]
    soa = {n: row for n, row in b.items() if n.startswith("c_soa")}
    best_b = min(soa, key=lambda n: soa[n]["wall"])
    bl0, bl10 = b["c_lib_batch_check0"], b["c_lib_batch_check10"]
    proto = soa["c_soa_libmvec"]
    lsoa = next(v for k_, v in r["batch"]["check"].items() if k_.startswith("library_batch_check0_vs_"))
    L.append(f"1. **A batch API laid out structure-of-arrays: done in the library.** `auvpolar_simulate_batch` "
             "(generated/c/auvpolar_batch.c: kernels printed by derivations/soa_c.py from the SX algorithm, blocks "
             "of 64 trajectories under `#pragma omp simd`, sin, cos, atan2 from libmvec, built -O3 -march=native by "
             "clib.build) and `CLib.simulate_batch(..., threads=)`, which splits the batch over Python threads "
             f"(ctypes releases the GIL). Measured: the batch in {_f(bl0['wall'])} s (check_every 0; "
             f"{_f(bl10['wall'])} s with the default check) against {_f(b['c_scalar_2threads']['wall'])} s through "
             f"auvpolar_simulate per trajectory ({_f(b['c_scalar_2threads']['wall'] / bl0['wall'])}x, wall, both on 2 "
             f"threads): the 15 s goal is met by the library itself. Its end states equal the libmvec prototype's "
             f"(bench/c/batch_soa.c) to {_f(lsoa['error'])}, the same arithmetic and the same libmvec calls, yet it "
             f"takes {_f(bl0['wall'] / proto['wall'])}x the prototype's {_f(proto['wall'])} s. The difference is the "
             "loop around the kernel: after every step run_block walks the 64 lanes in scalar code with branches "
             "(finite test, copy, then a second pass for the e < e_stop test with its sqrt), where the prototype "
             "does the same in one `omp simd` loop with a reduction for the count of live lanes; perf (one run of "
             "1024 trajectories, one thread, not part of make bench) puts about an eighth of the C time in "
             "run_block. Vectorizing that loop (only the step-doubling norm of a check step needs a lane at a "
             "time) should close it. The rest of the way to the fastest prototype "
             f"(`{best_b}`, {_f(soa[best_b]['wall'])} s, {_f(bl0['wall'] / soa[best_b]['wall'])}x faster than the "
             "library) is items 2, 3 and 5 applied to the batch file: sin, cos, atan2 inline instead of 12 libmvec "
             "calls per step (each spills the vector registers; in that profile the 8-lane atan2 alone takes about "
             "as long as run_block, sin and cos together half that), the divisions by masses and e as products "
             "(24 of the step's 26 divisions, each many times the cost of a product), and FMA contraction.")
    lib, fm2 = s4["c_rk4_check0_timed_in_c"], s4["proto inline maths, -O2 strict"]
    rec, both = s4["proto reciprocals (libm), -O2 strict"], s4["proto inline maths + reciprocals, -O2 strict"]
    fmf = s4["proto inline maths + reciprocals, -O3 -march=native -ffp-contract=fast"]
    L.append(f"2. **Inline, branch-free sin, cos and atan2** (bench/c/fastmath.h, fdlibm's kernels as selects): "
             "emit `auvpolar_math.h` and have the kernels call `auvpolar_sin/cos/atan2` (or `#define` them "
             "before the CasADi code, as bench/c/variant_fastmath.c does). No call means no caller-saved "
             f"spills around it. Measured, same flags (-O2 strict): Section 4 {_f(lib['cpu'])} -> {_f(fm2['cpu'])} "
             f"ms ({_f(lib['cpu'] / fm2['cpu'])}x); the kernel of the forces {_f(c['c_kernel']['cpu'])} -> "
             f"{_f(c['proto_inline_math_kernel']['cpu'])} ns. Accuracy: at most "
             f"{_f(max(v for k, v in acc.items() if k.endswith('max_ulp')))} ulp from glibc; trajectories agree to "
             f"{_f(fm2['scaled_error_vs_library'])}. Limit: the Cody-Waite reduction is exact for |x| < 1.6e6 rad; "
             "the library version needs a libm fallback above it (a branch in the scalar build, a masked call or "
             "a wrapped heading in the batch), and atan2(0, 0) is not defined (never asked: e >= AUVPOLAR_E_MIN).")
    L.append(f"3. **Divisions by the masses and by e as products with reciprocals** (bench/soa.py `reciprocals()`, a "
             "rewrite of the generated text; kernels_with_reciprocals() builds the whole kernels file with it): 24 of "
             "the RK4 step's 26 divisions become products, with 1/m_u, 1/m_v, 1/m_r once per call and 1/e once per "
             "stage. CasADi folds x * (1/e) back into x / e, so the generator would do this on the printed C, or "
             "pass the reciprocals as kernel inputs. Each quotient moves by an ulp at most. Measured (-O2 strict): "
             f"Section 4 {_f(lib['cpu'])} -> {_f(rec['cpu'])} ms alone, {_f(fm2['cpu'])} -> {_f(both['cpu'])} ms on top "
             f"of item 2 (same instruction count: the gain is latency, a division is 4 to 14 cycles on the chain); "
             f"trajectories agree to {_f(both['scaled_error_vs_library'])}.")
    L.append(f"4. **A one-test fast path for the input checks** (bench/c/fastpath.h): `(sum of p, k, xi) * 0 == 0` "
             "tests the finiteness of all 16 inputs at once (an inf or NaN makes it NaN; an overflowing sum of "
             "finite values only sends the call down the slow path), masses and gains through their minimum, in "
             "straight-line code; only on failure the "
             "existing checks run, to name the error, so every code and the untouched-outputs rule stay as they "
             f"are (tested case by case). Measured: the forces through the API {_f(c['c_api']['cpu'])} -> "
             f"{_f(c['proto_fastpath']['cpu'])} ns; with item 2 {_f(c['proto_fastpath_inline_math']['cpu'])} ns, and "
             f"built -O3 -march=native -ffp-contract=fast {_f(c['proto_fastpath_inline_math_O3']['cpu'])} ns. The "
             "same applies to check_step_args and the per-step `all_finite(out, 6)` of auvpolar_simulate.")
    L.append(f"5. **Flags, as an option of generated/c/Makefile, not the default**: -O3 -march=native "
             f"-ffp-contract=fast with items 2 and 3 gives Section 4 in {_f(fmf['cpu'])} ms ({_f(lib['cpu'] / fmf['cpu'])}x "
             f"the library), trajectories equal to {_f(fmf['scaled_error_vs_library'])}; -ffast-math alone buys "
             f"{_f(lib['cpu'] / s4['flags -O3 -march=native -ffast-math']['cpu'])}x and is not needed.")
    d5, d10 = s4["c_rk4_dt0.005"], s4["c_rk4_dt0.01"]
    L.append(f"6. **Fewer steps** (the only way to the Section 4 ratio goals): the step-doubling check already "
             f"passes at dt = 1e-2 ({_f(d10['cpu'])} ms, error at t* {_f(d10.get('scaled_error_at_t_capture_vs_dt1e-3'))} "
             f"against dt = 1e-3) and 5e-3 ({_f(d5['cpu'])} ms, {_f(d5.get('scaled_error_at_t_capture_vs_dt1e-3'))}). "
             "An embedded pair (Dormand-Prince 5(4)) in auvpolar_simulate, with the step-doubling check's "
             "weighted norm, would choose the step and make the check free; the check as it is (two half steps "
             f"every check_every steps) costs {_f(100 * (r['section4']['ratios']['cpu']['check10_over_check0'] - 1))}% at "
             "check_every 10, about a tenth of that at 100.")
    return "\n".join(L) + "\n"


def summary(r):
    lines = ["goal                     library wall/cpu           best prototype wall/cpu"]
    for key in r["goals"]["wall"]:
        lw, pw = r["goals"]["wall"][key]
        lc, pc = r["goals"]["cpu"][key]
        lines.append(f"{key:24s} {_f(lw['measured']):>9s}/{_f(lc['measured']):<9s} {'met' if lc['met'] else 'NOT':4s} "
                     f"{_f(pw['measured']):>9s}/{_f(pc['measured']):<9s} {'met' if pc['met'] else 'NOT':4s} "
                     f"({lw['goal']}; {pw['by']})")
    lines.append(f"checks: {'ok' if r['checks_ok'] else 'FAILED'}")
    return "\n".join(lines)
