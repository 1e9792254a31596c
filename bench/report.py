"""bench/RESULTS.md from the results of bench/run.py."""


def _f(x, nd=3):
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    ax = abs(x)
    if ax == 0:
        return "0"
    if ax >= 1000 or ax < 1e-3:
        return f"{x:.{nd - 1}e}"
    return f"{x:.{nd}g}"


def _goal_line(g, key, label, unit=""):
    v = g[key]
    return f"| {label} | {_f(v['measured'])}{unit} | {v['goal']}{unit} | {'met' if v['met'] else '**not met**'} |"


def markdown(r):
    m, c, s4, b, bd = r["machine"], r["controller"], r["section4"], r["batch"], r["bounds"]
    g = r["goals"]
    L = []
    L.append("# Benchmarks (`make bench`)\n")
    L.append(f"Written by `bench/run.py` ({r['mode']} run, {r['wall_s']:.0f} s) on {m['date_utc']}, commit "
             f"{m['commit']}: {m['cpu']}, {m['cores']} cores, clock {m['clock_ghz_measured']:.2f} GHz measured "
             f"({m['clock_method']}; /proc/cpuinfo says {m['cpuinfo_mhz']:.0f} MHz), {m['compiler']}, "
             f"numpy {m['numpy']}, scipy {m['scipy']}, sympy {m['sympy']}, casadi {m['casadi']}. "
             f"OPENBLAS_CORETYPE={m['OPENBLAS_CORETYPE'] or 'unset'}. Load average at start "
             f"{', '.join(f'{x:.2f}' for x in m['load_average_at_start'])}: the machine is shared, so every "
             "figure is a median over repeated runs and every ratio is of two medians of this run.\n")
    L.append("## Goals\n")
    L.append("| goal | measured | target | |\n|---|---|---|---|")
    L.append(_goal_line(g, "section4_c_ms", "Section 4 in C (RK4 dt 1e-3, check_every 0)", " ms"))
    L.append(_goal_line(g, "vs_lambdify_solve_ivp", "C vs lambdify + solve_ivp", "x"))
    L.append(_goal_line(g, "vs_cvodes", "C vs CasADi CVODES", "x"))
    L.append(_goal_line(g, "tau_ns", "one controller evaluation (C API)", " ns"))
    L.append(_goal_line(g, "batch_s", "batch of 10^4 x 30 s, 2 cores (SoA prototype)", " s"))
    L.append("")

    L.append("## One controller evaluation (paper law, Eq. 9)\n")
    L.append(f"{c['n_states']} varied states (e in [0.1, 100], phi in (-pi, pi], u, v, r in [-3, 3]).\n")
    L.append("| method | time per evaluation | vs C API |\n|---|---|---|")
    ra = c["ratios"]
    L.append(f"| C `auvpolar_tau_paper` (checks + kernel), one C loop | {_f(c['c_api_ns'])} ns | 1 |")
    L.append(f"| C kernel `auvk_tau_paper` alone | {_f(c['c_kernel_ns'])} ns | {_f(1 / ra['c_api_over_kernel'])} |")
    L.append(f"| CasADi `g.tau_paper` from Python, one call | {_f(c['casadi_one_call_us'])} us | "
             f"{_f(ra['casadi_one_call_over_c'])} |")
    L.append(f"| CasADi `Function.map({c['n_states']})` | {_f(c['casadi_map_ns'])} ns | {_f(ra['casadi_map_over_c'])} |")
    L.append(f"| lambdify (numpy), one call | {_f(c['lambdify_one_call_us'])} us | "
             f"{_f(ra['lambdify_one_call_over_c'])} |")
    L.append(f"| lambdify (numpy), vectorized over {c['n_states']} | {_f(c['lambdify_vectorized_ns'])} ns | "
             f"{_f(ra['lambdify_vectorized_over_c'])} |")
    ck = c["check"]
    L.append(f"\nAgreement: C vs CasADi {_f(ck['c_vs_casadi'])}, lambdify vs CasADi {_f(ck['lambdify_vs_casadi'])} "
             f"(max |difference| / max |tau| per state; tolerance {ck['tolerance']:g}): "
             f"{'ok' if ck['ok'] else 'FAILED'}.\n")

    L.append("## Section 4, paper law, 30 s horizon, capture radius 1e-10 m\n")
    L.append(f"The C run arrives (e = {_f(s4['e_capture'])} m < 1e-10 m) at t* = {s4['t_capture']:.3f} s after "
             f"{s4['n_steps']} RK4 steps; CVODES and solve_ivp integrate [0, t*] and the final states are compared.\n")
    L.append("| method | median | steps | rhs evaluations | slower than C (check 0) |\n|---|---|---|---|---|")
    base = s4["rows"]["c_rk4_check0"]["ms"]
    for name, row in s4["rows"].items():
        L.append(f"| `{name}`: {row['via']} | {_f(row['ms'])} ms | {row.get('n_steps', '-')} | "
                 f"{row.get('n_rhs', '-') if 'n_rhs' in row else (4 * row['n_steps'] if 'n_steps' in row else '-')} | "
                 f"{_f(row['ms'] / base)} |")
    ck = s4["check"]
    L.append(f"\nAgreement at t* (error weighed as in the library's step-doubling check: positions against e, "
             f"velocities against |nu| + e, heading against 1): CVODES vs C {_f(ck['cvodes_vs_c'])}, solve_ivp vs C "
             f"{_f(ck['solve_ivp_vs_c'])}, CVODES vs solve_ivp {_f(ck['cvodes_vs_solve_ivp'])}; tolerance "
             f"{ck['tolerance']:g}: {'ok' if ck['ok'] else 'FAILED'}. Variant rows give their error against the "
             "strict -O2 build (`scaled_error_vs_strict` in results.json); the dt rows their error at t* against "
             "dt = 1e-3.\n")
    ra = s4["ratios"]
    L.append(f"Ratios: lambdify + solve_ivp / C = {_f(ra['lambdify_solve_ivp_over_c'])}, CVODES / C = "
             f"{_f(ra['cvodes_over_c'])}; with the default check_every 10: {_f(ra['lambdify_solve_ivp_over_c_check10'])} "
             f"and {_f(ra['cvodes_over_c_check10'])}. Per right-hand-side evaluation: lambdify + solve_ivp / C = "
             f"{_f(ra['per_rhs_lambdify_over_c'])}, CVODES / C = {_f(ra['per_rhs_cvodes_over_c'])}.\n")

    L.append(f"## Batch: {b['n']} random initial states, {b['t_final']:g} s each, 2 threads\n")
    L.append(f"{b['lane_steps']} RK4 steps in all (longest trajectory {b['max_steps']}); {b['arrived']} of {b['n']} "
             "arrive within the horizon.\n")
    L.append("| method | time for the batch | ns per trajectory-step | vs SoA |\n|---|---|---|---|")
    soa = b["rows"]["c_soa_simd_2threads"]["s"]
    for name, row in b["rows"].items():
        per = row.get("ns_per_lane_step", row.get("ms_per_step", 0) * 1e6 / b["n"])
        L.append(f"| `{name}`: {row['via']} | {_f(row['s'])} s | {_f(per)} | {_f(row['s'] / soa)} |")
    ck = b["check"]
    L.append(f"\nAgreement: SoA vs scalar C {_f(ck['soa_vs_scalar'])} (same step counts: {ck['soa_vs_scalar_same_steps']}), "
             f"numpy vs scalar C over {ck['numpy_horizon_s']:g} s {_f(ck['numpy_vs_scalar'])} (same step counts: "
             f"{ck['numpy_vs_scalar_same_steps']}); tolerance {ck['tolerance']:g}: {'ok' if ck['ok'] else 'FAILED'}.\n")

    d = r["derive"]
    L.append("## `make derive` end to end\n")
    L.append(f"{_f(d['s'])} s ({d['command']})\n" if "s" in d else f"skipped ({d['skipped']})\n")

    L.append("## Operation count and lower bound\n")
    L.append(f"One RK4 step of the paper law: {bd['rk4_step_ops']} operations (banner of "
             f"generated/c/auvpolar_kernels.c: {', '.join(f'{k} {v}' for k, v in bd['rk4_step_ops_by_kind'].items())}).\n")
    L.append(f"Model: {bd['model']}.\n")
    L.append("| | bound | measured | measured / bound |\n|---|---|---|---|")
    L.append(f"| one RK4 step, 1 core, scalar | {_f(bd['rk4_step_bound_ns_scalar'])} ns | {_f(bd['rk4_step_measured_ns'])} ns "
             f"| {_f(bd['rk4_step_measured_over_bound'])} |")
    L.append(f"| Section 4 ({s4['n_steps']} steps) | {_f(bd['section4_bound_ms'])} ms | "
             f"{_f(s4['rows']['c_rk4_check0']['ms'])} ms | {_f(bd['section4_measured_over_bound'])} |")
    L.append(f"| batch, 2 cores x 8 AVX-512 lanes | {_f(bd['batch_bound_s_2cores_avx512'])} s | {_f(soa)} s | "
             f"{_f(bd['batch_soa_measured_over_bound'])} |")
    L.append(f"| batch, 2 cores scalar | {_f(bd['batch_bound_s_2cores_scalar'])} s | "
             f"{_f(b['rows']['c_scalar_2threads']['s'])} s | {_f(bd['batch_scalar_measured_over_scalar_bound'])} |")
    lat = m["libm_latency_ns"]
    L.append(f"\nMeasured latency of one call (chained, ns): {', '.join(f'{k} {_f(v)}' for k, v in lat.items())}.\n")

    p = r["profile"]
    L.append("## Profile (callgrind, instructions)\n")
    if "per_rk4_step_instructions" in p:
        per = p["per_rk4_step_instructions"]
        tot = sum(per.values())
        L.append("| per RK4 step of Section 4 | instructions | share |\n|---|---|---|")
        for k_, v in per.items():
            L.append(f"| {k_} | {v:.0f} | {100 * v / tot:.0f}% |")
        L.append(f"\n{p['note']}. Public tau API: {p['tau_api_instructions_per_call']:.0f} instructions per call "
                 "outside the kernel (checks, copies).\n")
    else:
        L.append(f"skipped ({p['skipped']})\n")
    L.append(f"All correctness checks: {'ok' if r['checks_ok'] else 'FAILED'}.\n")
    if r.get("notes"):
        L.append("## Notes\n")
        L.extend(r["notes"])
    return "\n".join(L) + "\n"


def summary(r):
    lines = ["goal                     measured      target"]
    for k, v in r["goals"].items():
        lines.append(f"{k:24s} {_f(v['measured']):>12s}  {v['goal']:10s} {'met' if v['met'] else 'NOT MET'}")
    lines.append(f"checks: {'ok' if r['checks_ok'] else 'FAILED'}")
    return "\n".join(lines)
