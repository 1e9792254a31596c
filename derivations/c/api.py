"""The C library of a spec as data: its names, sizes, status codes, constants and compiler flags.

One source each: the templates of derivations/c/templates/ render the header, the sources and the
Makefile from `registry(spec)`, and spec.json carries the same dict under "c", so the runtime reads
the flags, the constants and the status list from there and never types them again.
"""
import sympy as sp

from ..algebra import undecided_minors
from ..spec import SpecError
from . import fast_path

# The codes every spec's library has, at the same values in every library.
GENERIC_STATUS = (
    ("OK", "ok"),
    ("ERR_NONFINITE_INPUT", "an input is NaN or infinite"),
    ("ERR_STEP", "dt, t_final or sample_dt is not > 0, dt > t_final, or t_final/dt > {MP}MAX_STEPS"),
    ("ERR_LAW", "unknown law"),
    ("ERR_NONFINITE_RESULT", "the result is NaN or infinite"),
    ("ERR_STIFF", "the step is too large for the dynamics (step-doubling estimate)"),
    ("ERR_ARG", "a null pointer, too small an output buffer, or a run not started"),
    ("ERR_ROWS", "t_final/sample_dt > {MP}MAX_ROWS: too many samples"),
)

# The integrators of <prefix>simulate, by their enum value (docs/integrators.md): the runtime's
# scenario key `method` and clib read these names from spec.json, never type them again.
METHODS = (
    ("rk4", "RK4", "classical RK4 at the fixed step dt (what a controller on a vehicle runs): today's loop"),
    ("dopri5", "DOPRI5", "Dormand-Prince 5(4), PI step control, 4th-order continuous extension"),
    ("dop853", "DOP853", "Dormand-Prince 8(5,3), PI step control, 7th-order dense output"),
    ("rodas4", "RODAS4", "Rosenbrock RODAS4 (order 4(3), L-stable) on the generated Jacobian, cubic Hermite output"),
    ("auto", "AUTO", "an explicit pair (DOP853 for rtol <= 1e-8, else DOPRI5) that switches to RODAS4 once "
                     "Hairer's stiffness test fires"),
)

# The option and result structs: (type, name, comment), in ABI order. The header renders them
# and spec.json carries them, from which clib builds its ctypes layout: one list of fields.
SIM_OPTIONS = (
    ("double", "t_final", "horizon, s, > 0"),
    ("double", "dt", "RK4 step, s, 0 < dt <= t_final, t_final / dt <= {MP}MAX_STEPS (rk4 only)"),
    ("double", "e_stop", "stop when e < e_stop (m); singular laws need e_stop >= {MP}E_MIN"),
    ("double", "sample_dt", "a sample every sample_dt (s, > 0, t_final / sample_dt <= {MP}MAX_ROWS), "
                            "plus the last instant"),
    ("int", "check_every", "rk4: a step-doubling error estimate every check_every steps (0: never)"),
    ("double", "check_rtol", "rk4: the estimate's relative tolerance; the run stops above it"),
    ("int", "method", "{P}method: {MP}METHOD_RK4 (0, the default of a zeroed struct) or an adaptive one"),
    ("double", "rtol", "adaptive: relative tolerance, finite, in [{MP}RTOL_MIN, 1)"),
    ("double", "atol", "adaptive: absolute tolerance, finite, > 0 (in the state's own units, docs/integrators.md)"),
    ("double", "h0", "adaptive: first step, s (0: chosen from f(s0), Hairer's hinit), 0 <= h0 <= t_final"),
    ("long", "max_steps", "step attempts the run may take (0: {MP}MAX_STEPS), 0 <= max_steps <= {MP}MAX_STEPS"),
)
SIM_RESULT = (
    ("int", "status", "{MP}OK, {MP}ERR_STIFF, {MP}ERR_NONFINITE_RESULT, {MP}ERR_UNDERFLOW or {MP}ERR_MAX_STEPS_RUN"),
    ("int", "arrived", "1 when e < e_stop was reached"),
    ("double", "t_end", "time reached, s (once finished: the time of the last sample)"),
    ("double", "e_end", "e at t_end, m"),
    ("long", "n_steps", "steps taken (accepted ones for an adaptive method)"),
    ("long", "n_samples", "rows written to samples"),
    ("double", "error_estimate", "rk4: the largest step-doubling estimate over the tolerance (1 = at it)"),
    ("double", "dt_needed", "with {MP}ERR_STIFF: the step the estimate asks for, s"),
    ("long", "n_dropped", "rows the buffer had no room for: 0 whenever max_samples >= {P}max_samples(opt), "
                          "which {P}simulate requires"),
    ("int", "finished", "1 when the run has ended (always, from {P}simulate)"),
    ("long", "n_rejected", "adaptive: steps the error test rejected"),
    ("long", "n_rhs", "evaluations of the closed loop's right-hand side (rk4: 4 per step)"),
    ("long", "n_jac", "evaluations of the generated Jacobian (RODAS4)"),
    ("double", "t_arrival", "when arrived: the instant e = e_stop, located on the dense output to 1e-12 s "
                            "(rk4: on the cubic Hermite of its last step); else -1"),
    ("int", "method_used", "the method that took the last step (auto: the explicit pair or {MP}METHOD_RODAS4)"),
    ("double", "t_switch", "auto: when it switched to RODAS4 (-1: never)"),
    ("double", "h_last", "adaptive: the step size the controller proposes next, s"),
)
# the codes of the adaptive integrators, after the spec's own (so that theirs keep their values)
ADAPTIVE_STATUS = (
    ("ERR_METHOD", "method: unknown integrator (one of the {P}method enum)", "method"),
    ("ERR_RTOL", "rtol: must be finite and in [{MP}RTOL_MIN, 1)", "rtol"),
    ("ERR_ATOL", "atol: must be finite and > 0", "atol"),
    ("ERR_H0", "h0: must be finite, >= 0 and <= t_final", "h0"),
    ("ERR_MAX_STEPS", "max_steps: must be in [0, {MP}MAX_STEPS]", "max_steps"),
    ("ERR_UNDERFLOW", "the step size underflowed (h < 16 eps |t|): res.t_end and res.e_end say where", None),
    ("ERR_MAX_STEPS_RUN", "the run took max_steps step attempts before t_final: res.t_end and res.e_end say where",
     None),
    ("ERR_RUNAWAY", "the truth run's adaptive steps used up their budget of {MP}TRUTH_STEP_BUDGET attempts per "
                    "simulated second: dynamics far faster than any vehicle's (a diverging loop); res.t_end and "
                    "res.e_end say where", None),
)

# (name, double value, float value or None, why): rendered as #ifndef-guarded macros.
CONSTANTS = (
    ("E_MIN", "1e-12", "1e-6f", "The polar laws divide by the distance: below this one they are not evaluated."),
    ("MAX_STEPS", "1e9", None, "A run refuses more RK4 steps than this (t_final / dt): every loop's bound is an "
                               "integer count fixed before the first step."),
    ("MAX_ROWS", "1e9", None, "A run refuses more sampling instants than this (t_final / sample_dt), so the row "
                              "count is an integer computed before the run (and fits a long on every target)."),
    ("RTOL_MIN", "2.220446049250313e-15", "1.1920929e-06f", "The smallest rtol an adaptive method accepts: 10 "
                                                             "machine epsilons of the real type."),
    ("TRUTH_STEP_BUDGET", "1000", None, "Step attempts per simulated second an adaptive truth run may take when "
                                         "max_steps is 0: a run that needs more has left every vehicle's time "
                                         "scale (a diverging loop spinning up) and ends ERR_RUNAWAY."),
    ("BLOCK", "64", None, "Trajectories per vectorized block of the batch: about 13 KB of stack in double; "
                          "define it 2 on a microcontroller."),
)

# -ffp-contract=off: one rounding per operation, as the proofs and the bit-for-bit tests count them.
# clang fuses a * b + c into an FMA by default where the target has one (every aarch64, x86-64 with
# -mfma): in the integrators' stage sums, the schedule, the batch (docs/packaging.md, "aarch64").
STRICT = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off")
# The batch kernels vectorize across trajectories with OpenMP's simd pragma (no threads, no
# runtime): no errno from sqrt, and sin/cos not fused into sincos, which has no vector variant.
SIMD = ("-fopenmp-simd", "-D{MP}OMP_SIMD", "-fno-math-errno", "-fno-builtin-sin", "-fno-builtin-cos")
# The batch built for this machine's vector width (AVX2/AVX-512 lanes instead of SSE2's two).
NATIVE = ("-O3", "-march=native")
# clang has no -fsingle-precision-constant: its float build keeps CasADi's double literals.
SINGLE, SINGLE_GCC = ("-D{MP}SINGLE",), ("-fsingle-precision-constant",)

# how the step-doubling estimate weighs a state, by its unit: a position against the distance e,
# an angle against 1, a velocity against |nu| + e
_SCALE = {"m": "position", "rad": "angle"}


def _number(text):
    value = float(text)
    return int(value) if value.is_integer() and "e" not in text else value


def _c_literal(text, single=False):
    return text + ("f" if single and not text.endswith("f") else "")


def _bound_check(decl):
    """The C comparison that enforces a declared sign constraint, or None."""
    return fast_path.CONSTRAINT_OPS.get(decl.constraint)


def registry(spec):
    """Everything the C templates and spec.json's "c" need, as plain data (JSON-able)."""
    model = spec.model
    prefix = spec.c_prefix   # checked by derivations.validate: a C identifier ending in '_'
    mp = prefix.upper()
    stem = prefix[:-1]
    fmt = {"MP": mp}

    status = [{"name": mp + n, "value": i, "message": m.format(**fmt), "field": None}
              for i, (n, m) in enumerate(GENERIC_STATUS)]

    def code(name, message, field):
        for st in status:
            if st["name"] == mp + name:
                return st["name"]
        status.append({"name": mp + name, "value": len(status), "message": message, "field": field})
        return mp + name

    constants = [{"name": n, "macro": mp + n, "value": v, "single": s, "doc": d} for n, v, s, d in CONSTANTS]
    n_pose = len(model.pose)
    if n_pose < 2 or any(d.unit != "m" for d in model.pose[:2]):
        raise SpecError("model.pose: the C measures the distance to the target as hypot of the first two pose "
                        "states, which must be positions in m")

    singular = {}
    for law in spec.laws:
        if law.singular:
            if not law.chart.polar or tuple(law.singular) != (law.chart.distance,):
                raise SpecError(f"law {law.name}: singular: the C evaluates a singular law only in the polar chart, "
                                f"singular at its distance e (got {', '.join(c.name for c in law.singular)})")
            d = law.chart.distance.name
            singular[d] = code(f"ERR_{d.upper()}_SMALL",
                               f"{d}: must be >= {mp}E_MIN (the law divides by {d}), and e_stop too", d)

    param_checks = []
    for i, d in enumerate(model.parameters):
        op = _bound_check(d)
        if op:
            param_checks.append({"index": i, "op": op, "name": d.name,
                                 "status": code(f"ERR_{d.name.upper()}", f"{d.name}: must be {d.constraint}", d.name)})

    mass_checks = mass_block(model, mp, code)

    laws = []
    n_in_max = n_k_max = 0
    for index, law in enumerate(spec.laws):
        gain_checks = []
        for i, g in enumerate(law.gains):
            op = _bound_check(g)
            if op:
                gain_checks.append({"index": i, "op": op, "name": g.name,
                                    "status": code(f"ERR_{g.name.upper()}", f"{g.name}: must be {g.constraint}",
                                                   g.name)})
        inputs = []
        for i, d in enumerate(law.inputs):
            item = {"index": i, "name": d.name, "macro": None, "status": None}
            if d.bound is not None:
                cname = f"{d.name.upper()}_MAX"
                if not any(c["name"] == cname for c in constants):
                    constants.append({"name": cname, "macro": mp + cname, "value": d.bound,
                                      "single": d.bound_single,
                                      "doc": f"The law input {d.name} ({d.description or d.unit}, {d.unit}): the C "
                                             f"refuses |{d.name}| above this bound, which the spec declares."})
                item["macro"] = mp + cname
                item["status"] = code(f"ERR_{d.name.upper()}_RANGE",
                                      f"{d.name}: must satisfy |{d.name}| <= {mp}{cname}", d.name)
            inputs.append(item)
        n_xi = len(law.coordinates) + len(model.velocities) if law.singular else len(model.states)
        uid = law.name.upper()
        n_xc = len(law.states)
        laws.append({
            "id": law.name, "index": index, "enum": f"{mp}LAW_{uid}", "description": law.description,
            "n_k": len(law.gains), "n_in": len(law.inputs), "n_xi": n_xi,
            "nk_macro": f"{mp}NK_{uid}", "nin_macro": f"{mp}NIN_{uid}", "nxi_macro": f"{mp}NXI_{uid}",
            "tau_input": "xi" if law.singular else "s",
            "xi": [c.name for c in law.coordinates] + [d.name for d in model.velocities] if law.singular
            else [d.name for d in model.states],
            "singular": law.chart.distance.name if law.singular else None,
            "singular_index": list(law.coordinates).index(law.chart.distance) if law.singular else None,
            "singular_status": singular.get(law.chart.distance.name) if law.singular else None,
            "gain_checks": gain_checks, "inputs": inputs, "gains": [g.name for g in law.gains],
            # issue 10: the public call's fast path, p and k two per load (c/fast_path.py)
            "fast_pairs": fast_path.plan(len(model.parameters), param_checks, len(law.gains), gain_checks),
            "soa": f"soa_rk4_step_{law.name}",
            "functions": {"tau": f"{prefix}tau_{law.name}", "tau_prepared": f"{prefix}tau_{law.name}_prepared",
                          "rk4_step": f"{prefix}rk4_step",
                          "simulate": f"{prefix}simulate", "simulate_batch": f"{prefix}simulate_batch",
                          "check_run": f"{prefix}check_run", "run_start": f"{prefix}run_start",
                          "to_polar": f"{prefix}to_polar" if law.chart.polar else None},
            "kernels": {"tau": f"{prefix}k_tau_{law.name}", "rk4_step": f"{prefix}k_rk4_step_{law.name}",
                        "rhs": f"{prefix}k_rhs_{law.name}", "jac": f"{prefix}k_jac_{law.name}"},
            "soa_rhs": f"soa_rhs_{law.name}",
            "inline_rhs": f"inline_rhs_{law.name}",   # the adaptive steppers' own copy (inline.py)
            "inline_tau": f"inline_tau_{law.name}",   # the public call's own copy (inline.py)
            # the closed loop's state x = (s, x_c): the law's controller states after s
            "n_xc": n_xc, "nxc_macro": f"{mp}NXC_{uid}", "nx_macro": f"{mp}NX_{uid}",
            "n_x": len(model.states) + n_xc, "xc": [d.name for d in law.states],
            "xc0": [d.initial for d in law.states],
        })
        if n_xc:
            laws[-1]["functions"]["xc_dot"] = f"{prefix}xc_dot_{law.name}"
            laws[-1]["kernels"]["xc_dot"] = f"{prefix}k_xc_dot_{law.name}"
        n_in_max, n_k_max = max(n_in_max, len(law.inputs)), max(n_k_max, len(law.gains))

    fmt_p = {"MP": mp, "P": prefix}
    for name, message, field in ADAPTIVE_STATUS:
        code(name, message.format(**fmt_p), field)
    methods = [{"id": m, "enum": f"{mp}METHOD_{e}", "index": i, "description": d}
               for i, (m, e, d) in enumerate(METHODS)]

    def fields(table):
        return [{"type": t, "name": n, "doc": d.format(**fmt_p)} for t, n, d in table]

    states = [{"name": d.name, "unit": d.unit, "scale": _SCALE.get(d.unit, "velocity") if i < n_pose else "velocity"}
              for i, d in enumerate(model.states)]
    polar = any(law.chart.polar for law in spec.laws)
    sources = [f"{stem}.c", f"{stem}_kernels.c", f"{stem}_batch.c", f"{stem}_adaptive.c"]
    exported = [f"{prefix}{n}" for n in ("strerror", "plant", "rk4_step", "schedule_of", "max_samples",
                                         "check_run", "simulate", "run_start", "run_advance", "run_size",
                                         "doubling_norm", "simulate_batch")]
    exported += [law["functions"]["tau"] for law in laws] + ([f"{prefix}to_polar"] if polar else [])
    # issue 10: a controller prepared once per vehicle (p and k checked once), x checked per call
    exported += [f"{prefix}prepare", f"{prefix}controller_size"] + [law["functions"]["tau_prepared"] for law in laws]
    n_xc_max = max(law["n_xc"] for law in laws)
    if n_xc_max:   # a spec whose laws carry controller states: their xc_dot and the width of x per law
        exported += [law["functions"]["xc_dot"] for law in laws if law["n_xc"]] + [f"{prefix}n_x"]
    truth = truth_block(spec, prefix, code)   # issue 11: None for a model the truth plant does not apply to
    if truth:
        sources += truth["sources"]
        exported += truth["functions"]
    return {
        "prefix": prefix, "macro_prefix": mp, "stem": stem,
        "header": f"{stem}.h", "private_header": f"{stem}_private.h", "kernels_header": f"{stem}_kernels.h",
        "sources": sources, "batch_source": sources[2], "adaptive_source": sources[3], "library": f"lib{stem}.a",
        "flags": {"strict": list(STRICT), "simd": [f.format(**fmt) for f in SIMD], "native": list(NATIVE),
                  "single": [f.format(**fmt) for f in SINGLE], "single_gcc": list(SINGLE_GCC)},
        "constants": constants, "status": status,
        "n_s": len(model.states), "n_p": len(model.parameters), "n_tau": len(model.forces), "n_pose": n_pose,
        "row": 1 + len(model.states), "n_x_max": len(model.states) + n_xc_max,
        "controller_states": n_xc_max > 0, "n_k_max": n_k_max, "n_in_max": n_in_max,
        "states": states, "parameters": [d.name for d in model.parameters], "param_checks": param_checks,
        "mass_checks": mass_checks,
        "polar": polar, "laws": laws, "functions": sorted(exported),
        "headers": [f"{stem}.h", f"{stem}_private.h", f"{stem}_kernels.h"] + (truth["headers"] if truth else [])
        + [f"{stem}_fastmath.h", f"{stem}_inline.h"],
        # issue 10: the inline sin and cos every kernels file includes (derivations/c/fastmath.py)
        "fastmath_header": f"{stem}_fastmath.h",
        # issue 10: the kernels printed again, inline and call-free, for the API and the steppers (inline.py)
        "inline_header": f"{stem}_inline.h",
        "truth": truth,
        "methods": methods, "sim_options": fields(SIM_OPTIONS), "sim_result": fields(SIM_RESULT),
    }


def mass_block(model, mp, code):
    """M positive definite at run time, by Sylvester's criterion: one check per leading principal
    minor the derivation could not prove positive by signs (the constraints spec.json's
    "model"."constraints" records, algebra.undecided_minors), each a C expression in double of p
    with its own status naming the parameters it reads."""
    index = {d.symbol: i for i, d in enumerate(model.parameters)}
    checks = []
    for order, minor in undecided_minors(model.mass):
        params = sorted(minor.free_symbols, key=lambda s: index[s])
        names = ", ".join(s.name for s in params)
        text = f"{sp.sstr(minor)} > 0"
        c_expr = sp.ccode(minor.xreplace({s: sp.Symbol(f"((double)p[{index[s]}])") for s in params}))
        status = code(f"ERR_MASS_MINOR_{order}", f"{names}: the mass matrix M must be positive definite: its leading "
                      f"principal minor {order} must satisfy {text}", names)
        checks.append({"order": order, "constraint": text, "c": c_expr, "params": [s.name for s in params],
                       "status": status})
    return checks


def manifest_view(reg):
    """spec.json's "c": the registry, with the constants as {NAME: number, NAME_SINGLE: number}."""
    # n_x_max and controller_states only for a spec whose laws carry controller states (so the
    # manifest of one without them keeps its bytes)
    hidden = ("constants", "laws", "states", "param_checks") + (() if reg["controller_states"]
                                                                 else ("n_x_max", "controller_states"))
    out = {k: v for k, v in reg.items() if k not in hidden}
    consts = {}
    for c in reg["constants"]:
        consts[c["name"]] = _number(c["value"])
        if c["single"] is not None:
            consts[c["name"] + "_SINGLE"] = _number(c["single"].rstrip("f"))
    out["constants"] = consts
    out["laws"] = {law["id"]: {k: law[k] for k in ("enum", "index", "n_k", "n_in", "n_xi", "tau_input",
                                                    "functions", "kernels")
                               + (("n_xc", "n_x", "xc", "xc0") if law["n_xc"] else ())}
                   for law in reg["laws"]}
    return out


# --------------------------------------------------------------------------- issue 11: the truth plant
# Its settings by scenario table, declared here once (spec.json "c"."truth"): (key pattern, C field,
# per what, unit pattern, constraint, default, what). A pattern's {} is the spec's own symbol name;
# the scenario reads these keys, the C reads the fields of <prefix>truth_options.
TRUTH_SETTINGS = dict(
    plant=(
        ("{}_max", "tau_max", "forces", "{}", "> 0", "inf", "saturation limit of the applied force"),
        ("{}_rate_max", "tau_rate_max", "forces", "{}/s", "> 0", "inf",
         "rate limit of the applied force (needs f_c > 0)"),
        ("delta_{}", "p_truth", "parameters", "-", "> -1", "0",
         "parameter mismatch delta (truth = nominal * (1 + delta))"),
    ),
    current=(
        ("current_x", "vc_x", None, "m/s", "real", "0", "mean water velocity, inertial x"),
        ("current_y", "vc_y", None, "m/s", "real", "0", "mean water velocity, inertial y"),
        ("current_tau", "gm_tau", None, "s", ">= 0", "0", "time constant of the Gauss-Markov process (0: constant)"),
        ("current_sigma", "gm_sigma", None, "m/s", ">= 0", "0",
         "stationary standard deviation about the mean (0 when current_tau = 0)"),
    ),
    noise=(("sigma_{}", "noise_sigma", "states", "{}", ">= 0", "0", "standard deviation of the measurement noise"),),
    control=(
        ("f_c", "f_c", None, "Hz", ">= 0", "0", "controller rate with a zero-order hold (0: continuous, inside every "
                                                  "RK4 stage)"),
        ("delay", "delay", None, "samples", "0 or 1", "0", "one-sample delay of the applied tau"),
    ),
    run=(("seed", "seed", None, "-", "integer >= 0", "0", "seed of the counter-based noise and water velocity"),),
)

# The metrics of one trajectory, accumulated in C (<prefix>truth_metrics): (C field, C type, per
# what, column pattern, unit pattern, what). A column pattern's {} is the spec's symbol name.
TRUTH_METRICS = (
    ("status", "int", None, "status", "-", "the run's status: OK, ERR_STIFF, ERR_NONFINITE_RESULT or "
                                          "ERR_MAX_STEPS_RUN"),
    ("arrived", "int", None, "arrived", "-", "1 when the TRUE e fell below e_stop"),
    ("t_arrival", "double", None, "t_arrival", "s", "first time the true e < e_stop: rk4, linear in the step; the "
                                                    "adaptive methods, on the dense output (NaN: never)"),
    ("t_end", "double", None, "t_end", "s", "time reached"),
    ("e_end", "double", None, "e_end", "m", "true e at t_end"),
    ("e_min", "double", None, "e_min", "m", "smallest true e at a step's end (adaptive: and inside "
                                            "a step near e_stop)"),
    ("abs_phi_end", "double", None, "abs_phi_end", "rad", "final |phi| = |wrap(psi - theta)|"),
    ("abs_nu_end", "double", "velocities", "abs_{}_end", "{}", "final |velocity|"),
    ("peak", "double", "forces", "peak_{}", "{}", "peak |applied tau| (after saturation)"),
    ("sat_time", "double", "forces", "sat_time_{}", "s", "time the applied tau spent at its limit"),
    ("energy", "double", None, "energy", "N^2 s", "integral of |applied tau|^2 dt (torque^2 in N^2 m^2 s)"),
    ("tv", "double", "forces", "tv_{}", "{}", "total variation of the applied tau over its updates"),
    ("stiff_fired", "int", None, "stiff_fired", "-", "1 when the stiffness check fired (rk4: step-doubling, it stopped "
                                                  "the run; adaptive: Hairer's test, the run went on)"),
    ("error_estimate", "double", None, "error_estimate", "-", "rk4: largest step-doubling estimate / "
                                                             "check_rtol (adaptive: 0)"),
    ("n_steps", "long", None, "n_steps", "-", "steps taken (adaptive: accepted ones)"),
    ("n_updates", "long", None, "n_updates", "-", "controller updates (continuous: law evaluations)"),
    ("n_held", "long", None, "n_held", "-", "updates whose measured e < E_MIN: the last command held"),
    ("t_left", "double", None, "t_left", "s", "hold_radius > 0: first time after the arrival the true e > "
                                             "hold_radius (rk4: linear in the step; adaptive: on the dense "
                                             "output); NaN: it never left, or no hold was measured"),
    ("e_hold_max", "double", None, "e_hold_max", "m", "hold_radius > 0: the largest true e after the arrival, the "
                                                     "worst excursion (at step ends; adaptive: and inside a step "
                                                     "that comes within reach of hold_radius); NaN: no arrival, or "
                                                     "no hold was measured"),
    ("t_settled", "double", None, "t_settled", "s", "hold_radius > 0: the start of the final hold, the last time "
                                                    "the true e fell below e_stop after which it never rose above "
                                                    "hold_radius (t_arrival when it never left; rk4: linear in the "
                                                    "step; adaptive: on the dense output); NaN: after its last exit "
                                                    "e did not fall below e_stop again, or no hold was measured"),
)

TRUTH_STATUS = (
    ("TAU_MAX", "tau_max: every entry must be > 0 (INFINITY: no limit)", "tau_max"),
    ("TAU_RATE_MAX", "tau_rate_max: every entry must be > 0 (INFINITY: no limit), and finite only with f_c > 0",
     "tau_rate_max"),
    ("VC", "vc_x, vc_y: the mean water velocity must be finite", "vc_x"),
    ("GM_TAU", "gm_tau: must be finite and >= 0 (0: a constant current)", "gm_tau"),
    ("GM_SIGMA", "gm_sigma: must be finite and >= 0, and 0 when gm_tau = 0", "gm_sigma"),
    ("NOISE_SIGMA", "noise_sigma: every entry must be finite and >= 0", "noise_sigma"),
    ("F_C", "f_c: must be 0 (continuous) or > 0 with 1/(f_c dt) a whole number >= 1 of RK4 steps",
     "f_c"),
    ("DELAY", "delay: must be 0 or 1, and 1 only with f_c > 0", "delay"),
    ("TRUTH_METHOD", "method: the truth plant steps with rk4, dopri5, dop853 or auto (it has no Jacobian for "
                     "rodas4)", "method"),
    ("HOLD_RADIUS", "hold_radius: must be 0 (the run ends at the arrival) or finite and >= e_stop", "hold_radius"),
)


def truth_block(spec, prefix, code):
    """The truth plant's C names, settings, metrics and status codes; None when it does not apply."""
    from .. import truth
    if truth.applies(spec.model) is not None:
        return None
    model, stem = spec.model, prefix[:-1]
    # a kinematic current (a, b): the truth plant reads V_c in their place, so their mismatch must be 0
    current = [str(q) for q in truth.current_parameters(model) or ()]
    per = {"forces": model.forces, "parameters": model.parameters, "states": model.states,
           "velocities": model.velocities}
    settings = []
    for table, key, fld, over, unit, constraint, default, doc in ((tb, *row) for tb, rows in TRUTH_SETTINGS.items()
                                                                  for row in rows):
        items = list(enumerate(per[over])) if over else [(None, None)]
        for index, d in items:
            fixed = fld == "p_truth" and d.name in current
            settings.append({"key": key.format(d.name) if d else key, "table": table, "field": fld, "index": index,
                             "unit": unit.format(d.unit) if d else unit, "constraint": "0" if fixed else constraint,
                             "default": default,
                             "doc": "parameter mismatch delta (0 only: the model's current, which the truth plant "
                                    "takes from [current])" if fixed else doc})
    metrics, columns = [], []
    for fld, ctype, over, col, unit, doc in TRUTH_METRICS:
        items = list(per[over]) if over else [None]
        metrics.append({"field": fld, "ctype": ctype, "n": len(items) if over else None, "doc": doc})
        for d in items:
            columns.append({"name": col.format(d.name) if d else col, "field": fld,
                            "index": None if d is None else items.index(d),
                            "unit": unit.format(d.unit) if d else unit, "doc": doc})
    status = {name: code(f"ERR_{name}", message, fld) for name, message, fld in TRUTH_STATUS}
    extra = {"current_parameters": current} if current else {}   # absent for eta_dot = R(psi) nu
    return {**extra, "sources": [f"{stem}_truth.c", f"{stem}_truth_kernels.c"],
            "headers": [f"{stem}_truth_kernels.h"], "source": f"{stem}_truth.c",
            "kernels_source": f"{stem}_truth_kernels.c", "kernels_header": f"{stem}_truth_kernels.h",
            "kernels": {"plant": f"{prefix}k_truth_plant",
                        "tau": {law.name: f"{prefix}k_truth_tau_{law.name}" for law in spec.laws},
                        # a law's controller states x_c: their rates at the measured state (only in such a spec)
                        **({"xc_dot": {law.name: f"{prefix}k_truth_xc_dot_{law.name}" for law in spec.laws
                                       if law.states}} if any(law.states for law in spec.laws) else {})},
            "functions": [f"{prefix}truth_{n}" for n in ("simulate", "batch", "check", "noise", "vc",
                                                         "plant", "options_size", "metrics_size")],
            "settings": settings, "metrics": metrics, "columns": columns, "status": status}
