"""The two C headers export-fmu writes from the registry for one law and kind: fmu_sizes.h (the
sizes, value references and ids every source reads) and fmu_model.h (start values, settability,
names and the law's calls into the generated library; read by fmu_core.c alone)."""
import math

from .. import __version__
from .variables import chart_of, of_type, offsets, reals

SIZES, MODEL = "fmu_sizes.h", "fmu_model.h"
# The most RK4 steps one doStep of the closed loop takes: a longer communication step (a tiny dt
# under a large step) returns fmi2Discard / fmi3Discard with a logged message and the state untouched,
# so that one call cannot keep a master busy for minutes (docs/fmu.md states it).
MAX_STEPS_PER_DO_STEP = 1_000_000


class XiError(ValueError):
    """The law's tau takes a coordinate the FMU cannot compute from the state."""


def _xi_terms(reg, law, chart):
    """C expressions of the tau kernel's first argument (xi) from the state s and the chart's pol."""
    if law.xi is None:
        return None
    names = [d["name"] for d in chart["coordinates"]] if chart else []
    terms = []
    for name in law.xi:
        if name in reg.state_names:
            terms.append(f"s[{reg.state_names.index(name)}]")
        elif name in names:
            terms.append(f"pol[{names.index(name)}]")
        else:
            raise XiError(f"law: {law.id}'s tau takes {name}, neither a state nor a coordinate of its chart")
    return terms


def model_headers(reg, law, kind, variables, guid, model_id):
    """{SIZES: fmu_sizes.h (sizes, value references, ids), MODEL: fmu_model.h (start values, the
    law's C calls)}: the two files fmi*_cs.c and fmu_core.c read."""
    c = reg.c
    prefix, macro = c["prefix"], c.get("macro_prefix", c["prefix"].upper())
    entry = c["laws"][law.id]
    chart = chart_of(reg)
    chart_fn = f"{prefix}{chart['function']}" if chart else None
    off = offsets(variables)
    rv = reals(variables)
    xi = _xi_terms(reg, law, chart)
    n_chart = off.get("chart", (0, 0))[1]
    ints = of_type(variables, "Integer")
    banner = (f"/* Written by auvpolar export-fmu {__version__} from {reg.folder.name}/spec.json: "
              f"law {law.id}, {kind}. */")
    lines = [banner, "#ifndef FMU_SIZES_H", "#define FMU_SIZES_H",
             f'#define FMU_MODEL_IDENTIFIER "{model_id}"', f'#define FMU_GUID "{guid}"',
             f"#define FMU_CLOSED_LOOP {int(kind == 'closed-loop')}", f"#define FMU_NR {len(rv)}",
             f"#define FMU_NB {len(of_type(variables, 'Boolean'))}", f"#define FMU_NI {len(ints)}",
             f"#define FMU_NS {len(reg.states)}",
             f"#define FMU_NTAU {len(reg.forces)}", f"#define FMU_SINGULAR {int(law.singular)}",
             f"#define FMU_E_MIN {macro}E_MIN", f"#define FMU_MAX_STEPS_PER_DO_STEP {MAX_STEPS_PER_DO_STEP}L"]
    n_xc = len(law.controller_states)
    if n_xc:     # x = (s, x_c): r[] holds x_c right after s (variables.layout), the run functions' width
        lines += [f"#define FMU_NXC {n_xc}  /* the law's controller states ({', '.join(law.xc_names)}) */",
                  "#define FMU_NX (FMU_NS + FMU_NXC)  /* x = (s, x_c) */"]
    for group in ("s", "xc", "in", "tau", "p", "k", "tau_max", "s0", "xc0", "dt", "e_stop", "check_rtol", "chart"):
        if group in off:
            lines.append(f"#define FMU_VR_{group.upper()} {off[group][0]}")
    lines.append(f"#define FMU_NSAT {off.get('tau_max', (0, 0))[1]}  /* saturation limits: one per force, or none */")
    if "tau_max" not in off and n_xc and kind == "closed-loop":
        lines.append("#define FMU_VR_TAU_MAX FMU_VR_TAU  /* no saturation with controller states: never read */")
    elif "tau_max" not in off:
        lines.append("#define FMU_VR_TAU_MAX FMU_VR_TAU  /* no truth plant in the spec: never read */")
    if "in" not in off:
        lines.append("#define FMU_VR_IN FMU_VR_TAU  /* the law has no inputs: a valid pointer, never read */")
    if kind == "closed-loop" and "chart" not in off:
        lines.append("#define FMU_VR_CHART FMU_VR_S  /* the spec has no singular chart: never written */")
    if kind == "closed-loop":
        lines += ["#define FMU_VB_ARRIVED 0", "#define FMU_VI_CHECK_EVERY 0"]
    sizes = "\n".join(lines + ["#endif", ""])
    lines = [banner, "#ifndef FMU_MODEL_H", "#define FMU_MODEL_H", '#include "fmu_sizes.h"',
             f'#include "{c["header"]}"',
             "", "static const double FMU_START[FMU_NR] = {"]
    lines += [f"  {'INFINITY' if v.start == math.inf else repr(v.start)},  /* {v.name} */" for v in rv]
    how = {"output": 0, "input": 1, "tunable": 1, "fixed": 2}
    lines += ["};", "static const signed char FMU_SETTABLE[FMU_NR] = {",
              "  " + ", ".join(str(how[v.causality] if v.causality != "parameter" else how[v.variability]) for v in rv),
              "};", "static const char *const FMU_NAMES[FMU_NR] = {",
              "  " + ", ".join(f'"{v.name}"' for v in rv), "};",
              "static const int FMU_START_INT[FMU_NI + 1] = {" + "".join(f"{int(v.start)}, " for v in ints) + "0};",
              "static const char *const FMU_INT_NAMES[FMU_NI + 1] = {" + "".join(f'"{v.name}", ' for v in ints)
              + "\"\"};", ""]
    n_in = len(law.inputs)
    call_in = "".join(f", in[{i}]" for i in range(n_in))
    body = ["static int fmu_tau(const double *s, const double *p, const double *k, const double *in, double *tau) {"]
    xc = ", s + FMU_NS" if n_xc else ""   # s is x = (s, x_c) for a law with controller states
    if n_xc:
        body[0] = body[0].replace("(const double *s,", "(const double *s /* x = (s, x_c) */,")
    if xi is None:
        body += [] if n_in else ["  (void)in;"]
        body.append(f"  return {law.c_functions['tau']}(s{xc}, p, k{call_in}, tau);")
    else:
        body += [f"  double xi[{len(xi)}];"]
        if any(t.startswith("pol") for t in xi):
            body += [f"  double pol[{len(chart['coordinates'])}];", f"  int rc = {chart_fn}(s, pol);",
                     "  if (rc != 0) return rc;"]
        body += [f"  xi[{i}] = {t};" for i, t in enumerate(xi)]
        if not n_in:
            body.append("  (void)in;")
        body.append(f"  return {law.c_functions['tau']}(xi{xc}, p, k{call_in}, tau);")
    body += ["}", ""]
    if n_xc:     # the controller FMU advances x_c itself (fmu_core.c's advance_xc); the closed loop's library does
        body += ["#if !FMU_CLOSED_LOOP",
                 "/* x_c_dot of the law at x = (s, x_c) and its inputs */",
                 "static int fmu_xc_dot(const double *x, const double *p, const double *k, const double *in, "
                 "double *xc_dot) {", *([] if n_in else ["  (void)in;"]),
                 f"  return {law.c_functions['xc_dot']}(x, x + FMU_NS, p, k{call_in}, xc_dot);", "}", "#endif", ""]
    body += ["#if FMU_CLOSED_LOOP  /* the controller integrates nothing */",
             "static int fmu_step(double *s, const double *p, const double *k, const double *in, double h) {",
             *([] if n_in else ["  (void)in;"]),
             f"  return {law.c_functions['rk4_step']}({entry['enum']}, s, p, k, {'in' if n_in else 'NULL'}, h);",
             "}", "",
             "static double fmu_distance(const double *s) { return hypot(s[0], s[1]); }  /* the library's e */", "",
             "/* the model's right-hand side at an applied tau (the saturated RK4 of the closed loop) */",
             "static int fmu_plant(const double *s, const double *tau, const double *p, double *s_dot) {",
             f"  return {prefix}plant(s, tau, p, s_dot);", "}",
             f"#define FMU_ERR_NONFINITE {macro}ERR_NONFINITE_RESULT", "",
             "static double fmu_doubling_norm(const double *full, const double *two, double rtol) {",
             f"  return {prefix}doubling_norm(full, two, rtol);", "}", "",
             "static int fmu_chart(const double *s, double *out) {"]
    if n_chart:
        body += [f"  return {chart_fn}(s, out);"]
    else:
        body += ["  (void)s;", "  (void)out;", "  return 0;"]
    body += ["}", "#endif", "", f"static const char *fmu_strerror(int rc) {{ return {prefix}strerror(rc); }}", "",
             "#endif", ""]
    return {SIZES: sizes, MODEL: "\n".join(lines + body)}
