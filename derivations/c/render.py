"""Writes the CasADi functions (.casadi) and the C library of a spec: the kernels from CasADi's
code generator, the plain API around them rendered from the Jinja templates of
derivations/c/templates/ fed by derivations.c.api.registry (the template holds the layout, the
spec the names, as SymForce renders its C++)."""
import math
import os
import tempfile
from pathlib import Path

import casadi as ca
import jinja2
import sympy as sp

from .. import to_casadi
from ..casadi_functions import op_count
from ..report import GENERATOR, banner, repo_path
from ..section4 import read_defaults
from . import fastmath, fastmath_atan2, tableaus
from .inline import inline_kernel, prepared_kernel
from .soa import soa_kernel

TEMPLATES = Path(__file__).parent / "templates"
# the hand-written C, the same for every spec: copied as it is into the library, never rendered
RUNTIME = Path(__file__).parent / "runtime"


def _ops_line(fn):
    ops = op_count(fn)
    return f"{sum(ops.values())} ops (" + ", ".join(f"{k} {v}" for k, v in ops.items()) + ")"


def casadi_files(specs, spec_path):
    files, manifest = {}, [f"# {banner([__file__], spec_path)}", "#",
                           "# CasADi functions serialized with casadi " + ca.__version__
                           + "; load with casadi.Function.load or auvpolar.generated.", "#",
                           "# name | signature | cost | source"]
    with tempfile.TemporaryDirectory() as tmp:
        for spec in specs:
            fn = spec.function()
            path = os.path.join(tmp, spec.name + ".casadi")
            fn.save(path)
            files[f"casadi/{spec.name}.casadi"] = Path(path).read_bytes()
            manifest.append(f"{spec.name} | {fn} | {_ops_line(fn)} | {spec.doc}")
    files["casadi/MANIFEST.txt"] = "\n".join(manifest) + "\n"
    return files


def _environment():
    return jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), undefined=jinja2.StrictUndefined,
                              trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True,
                              autoescape=False)


def _kernel_functions(reg):
    """(CasADi function name, C kernel name) of every kernel the API calls."""
    out = [("to_polar", reg["prefix"] + "k_to_polar")] if reg["polar"] else []
    out.append(("plant", reg["prefix"] + "k_plant"))
    out += [(f"tau_{law['id']}", law["kernels"]["tau"]) for law in reg["laws"]]
    out += [(f"rk4_step_{law['id']}", law["kernels"]["rk4_step"]) for law in reg["laws"]]
    # the adaptive integrators' right-hand side and (RODAS4) Jacobian
    out += [(f"closed_loop_{law['id']}", law["kernels"]["rhs"]) for law in reg["laws"]]
    out += [(f"jac_closed_loop_{law['id']}", law["kernels"]["jac"]) for law in reg["laws"]]
    # a law with controller states: their rates x_c_dot
    out += [(f"xc_dot_{law['id']}", law["kernels"]["xc_dot"]) for law in reg["laws"] if law["n_xc"]]
    return out


def _state_named_s(fn):
    """fn with its first input named s: a closed loop on x = (s, x_c) reads its state as the batch's
    lanes read s (their arrays are NX_MAX wide in a spec whose laws carry controller states)."""
    if fn.name_in(0) == "s":
        return fn
    ins = fn.sx_in()
    return ca.Function(fn.name(), ins, fn.call(ins), ["s"] + [fn.name_in(i) for i in range(1, fn.n_in())],
                       [fn.name_out(i) for i in range(fn.n_out())])


def _dense(fn, cname):
    """fn renamed, its outputs densified: the C reads a Jacobian as NS x NS, column-major."""
    ins = fn.sx_in()
    return ca.Function(cname, ins, [ca.densify(o) for o in fn.call(ins)],
                       [fn.name_in(i) for i in range(fn.n_in())], [fn.name_out(i) for i in range(fn.n_out())])


def _kernels(reg, by_name, spec_path, name=None, kernel_functions=None):
    name = name or reg["stem"] + "_kernels"   # CasADi prefixes its non-static helpers with it
    cg = ca.CodeGenerator(name, {"with_header": True, "verbose": False})
    cg.add_include(reg["private_header"], True)
    cg.add_include(reg["fastmath_header"], True)   # inline sin and cos (issue 10), proved in fastmath.py
    lines = []
    for fn_name, cname in kernel_functions or _kernel_functions(reg):
        fn = _dense(by_name[fn_name].function(), cname)
        cg.add(fn)
        lines.append(f" *   {cname}: {_ops_line(fn)}")
    with tempfile.TemporaryDirectory() as tmp:
        cg.generate(tmp + os.sep)
        c_src = Path(tmp, name + ".c").read_text()
        h_src = Path(tmp, name + ".h").read_text()
    head = (f"/* {banner([__file__], spec_path)}\n"
            f" * Kernels written by CasADi {ca.__version__}'s code generator from the SX graphs of\n"
            f" * {GENERATOR}; operation counts (one call):\n" + "\n".join(lines) + "\n */\n")
    # CasADi's kernels take work pointers (iw, w, mem) that straight-line SX code never reads
    pragma = "#if defined(__GNUC__)\n#pragma GCC diagnostic ignored \"-Wunused-parameter\"\n#endif\n"
    return head + pragma + c_src, head + h_src


def _tableau_literals(value):
    """A tableau's numbers (nested tuples, Fractions) as C double literals; other values as they are."""
    if isinstance(value, dict):
        return {k: _tableau_literals(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return [_tableau_literals(v) for v in value]
    if isinstance(value, (int, str)) and not isinstance(value, bool):
        return value
    return tableaus.c_literal(value)


def _literal(value):
    return sp.ccode(sp.N(sp.sympify(value), 17))


def _example(spec, ctx, reg):
    """The values example.c starts from: the defaults' parameters, gains and inputs, and s(0)
    from the defaults' [initial] table (polar e0, theta0, phi0 and <velocity>0) where it has one."""
    model = spec.model
    doc = read_defaults(Path(spec.defaults))[2] if spec.defaults else {}
    ini = doc.get("initial", {})
    p = [_literal(ctx.defaults_params.get(d.name, "0")) for d in model.parameters]
    if {"e0", "theta0", "phi0"} <= set(ini):
        e0, th, ph = (sp.sympify(str(ini[n])) for n in ("e0", "theta0", "phi0"))
        pose = [-e0 * sp.cos(th), -e0 * sp.sin(th), th + ph] + [0] * (len(model.pose) - 3)
    else:
        pose = [d.default or 0 for d in model.pose]
    nu = [ini.get(f"{d.name}0", d.default or 0) for d in model.velocities]
    s0 = [_literal(v if not isinstance(v, float) else repr(v)) for v in pose + nu]
    k, inputs, k_ptrs, in_ptrs = {}, {}, [], []
    for law in spec.laws:
        k[law.name] = [_literal(ctx.defaults_gains.get(g.name, "1")) for g in law.gains]
        inputs[law.name] = [_literal(i.default or 0) for i in law.inputs]
        k_ptrs.append(f"k_{law.name}")
        in_ptrs.append(f"in_{law.name}" if law.inputs else "NULL")
    return {"p": p, "s0": s0, "k": k, "inputs": inputs, "k_ptrs": k_ptrs, "in_ptrs": in_ptrs}


def _fastmath(prefix):
    """What fastmath.h.j2 prints: the constants and the proved bound (prove() raises if it fails)."""
    b, b2 = fastmath.prove(), fastmath_atan2.prove()
    up = lambda q: f"{math.ceil(float(q) * 100) / 100:.2f}"
    return {"c": fastmath.c_literals() | fastmath_atan2.c_literals(), "ulp": up(b["ulp_bound"]),
            "ulp_atan2": up(b2["ulp_atan2"]), "ulp_hypot": up(b2["ulp_hypot"]),
            "atan2": fastmath_atan2.template_values(),
            "x_max": fastmath.X_MAX, "part_bits": fastmath.PART_BITS, "k_bits": fastmath.K_BITS,
            "poly": fastmath.c_polys(prefix), "fma": _fastmath_fma(prefix)}


def _fastmath_fma(prefix):
    """The FMA form's constants, polynomials and bound (fastmath.prove(fma=True) raises if it fails)."""
    b = fastmath.prove(fma=True)
    return {"c": fastmath.c_literals(fma=True), "poly": fastmath.c_polys(prefix, fma=True),
            "ulp": f"{math.ceil(float(b['ulp_bound']) * 100) / 100:.2f}"}


# A spec whose laws carry controller states steps x = (s, x_c): the runtime's integrators run on
# arrays NX_MAX wide (their template heads redefine NS as NX_MAX for the hand-written part), and
# the sample row writer writes the run's law's own width, 1 + NX_<LAW>: these lines of the runtime,
# each found exactly once, are what changes (a spec without controller states copies it as it is).
_XC_ROWS = {
    "adaptive.c": (
        ("  row = run->samples + MP_(ROW) * run->res.n_samples;",
         "  row = run->samples + (1 + NX_OF_RUN(run)) * run->res.n_samples;"),
        ("  for (i = 0; i < MP_(NS); ++i) row[1 + i] = (double)s[i];",
         "  for (i = 0; i < NX_OF_RUN(run); ++i) row[1 + i] = (double)s[i];"),
    ),
}


XC_FLAG = "TRUTH_XC"


def _unifdef(text, on, where):
    """The text with each `#if TRUTH_XC` ... [`#else` ...] `#endif` block resolved: the first branch
    when `on` (a spec whose laws carry controller states), else the `#else` branch; no directive is
    left. A block holds no other conditional (raises)."""
    out, branch = [], None      # None: outside a block; True: its #if part; False: its #else part
    for line in text.splitlines(keepends=True):
        word = line.strip()
        if word == f"#if {XC_FLAG}":
            if branch is not None:
                raise RuntimeError(f"{where}: a nested #if {XC_FLAG}")
            branch = True
        elif branch is not None and word == "#else":
            branch = False
        elif branch is not None and word == "#endif":
            branch = None
        elif branch is not None and word.startswith("#if"):
            raise RuntimeError(f"{where}: a conditional inside an #if {XC_FLAG} block")
        elif branch is None or branch == on:
            out.append(line)
    if branch is not None:
        raise RuntimeError(f"{where}: an #if {XC_FLAG} without its #endif")
    return "".join(out)


def _runtime_text(runtime, reg):
    text = _unifdef((RUNTIME / runtime).read_text(), bool(reg["controller_states"]), f"derivations/c/runtime/{runtime}")
    if not reg["controller_states"]:
        return text
    for old, new in _XC_ROWS.get(runtime, ()):
        if text.count(old) != 1:
            raise RuntimeError(f"derivations/c/runtime/{runtime}: expected one line {old.strip()!r} to widen for "
                               "controller states (render._XC_ROWS)")
        text = text.replace(old, new)
    return text


def c_files(spec, ctx, fn_specs, reg):
    """{path: text} of the C library: header, private header, kernels, API, batch, example, Makefile."""
    by_name = {f.name: f for f in fn_specs}
    kernels_c, kernels_h = _kernels(reg, by_name, spec.path)
    soa = "\n".join(soa_kernel(_state_named_s(by_name[f"rk4_step_{law['id']}"].function()), law["soa"], reg["prefix"])
                    for law in reg["laws"])
    soa_rhs = "\n".join(soa_kernel(_state_named_s(by_name[f"closed_loop_{law['id']}"].function()), law["soa_rhs"],
                                    reg["prefix"],
                                  step=False, reciprocals=True) for law in reg["laws"])
    # the call-free copies of the kernels that the API's and the adaptive steppers' files inline; the
    # public tau calls write the forces only when finite, so their copies test that on registers; they
    # are always inlined into the calls (inline.h.j2's TAU_INLINE: measured faster than gcc's call)
    tau_inline = reg["macro_prefix"] + "TAU_INLINE"
    # (a law with controller states has no inline tau: its public calls take CasADi's kernel)
    inline = {kind: "\n".join(inline_kernel(_dense(by_name[f"{fn}_{law['id']}"].function(), law[kind]), law[kind],
                                            reg["prefix"], finite_output=finite, qualifier=qualifier)
                              for law in reg["laws"] if kind == "inline_rhs" or not law["n_xc"])
              for kind, fn, finite, qualifier in (("inline_rhs", "closed_loop", False, "static inline"),
                                                  ("inline_tau", "tau", True, tau_inline))}
    # the prepared calls' copies: the laws' parameter-only nodes computed once by prepare
    prepared = [prepared_kernel(_dense(by_name[f"tau_{law['id']}"].function(), law["inline_tau"]), law["inline_tau"],
                                reg["prefix"], finite_output=True, qualifier=tau_inline) for law in reg["laws"]
                if not law["n_xc"]]
    scale = [{"position": 0, "angle": 1, "velocity": 2}[s["scale"]] for s in reg["states"]]
    # the adaptive methods' weights: the same groups, an angular rate apart (3, tableaus.ERROR_NORM)
    norm_scale = [3 if k == 2 and s["unit"] == tableaus.ERROR_NORM["rate_unit"] else k
                  for k, s in zip(scale, reg["states"], strict=True)]
    cs = reg["controller_states"]
    if cs:   # the controller states after s, weighed as an angle (against 1), as the casadi backend does
        norm_scale += [1] * (reg["n_x_max"] - reg["n_s"])
    env = _environment()
    common = {"c": reg, "P": reg["prefix"], "MP": reg["macro_prefix"], "stem": reg["stem"],
              "spec_name": spec.name, "spec_file": Path(spec.path).name if spec.path else spec.name,
              "model_source": spec.model.source or spec.model.name,
              "forces": [d.name for d in spec.model.forces], "scale": scale, "norm_scale": norm_scale,
              "kernels": soa, "rhs_kernels": soa_rhs,
              "inline_rhs": inline["inline_rhs"], "inline_tau": inline["inline_tau"],
              "inline_tau_prepared": "\n".join(f"{pre}\n{call}" for call, pre, _ in prepared),
              "n_pre_max": max((n for _, _, n in prepared), default=1),
              # the width of the closed loop's state inside the run functions: x = (s, x_c), padded to
              # NX_MAX in a spec whose laws carry controller states (docs/c-api.md)
              "cs": cs, "SX": reg["macro_prefix"] + ("NX_MAX" if cs else "NS"),
              "NXL": "NX[law]" if cs else reg["macro_prefix"] + "NS",   # the width of law's x, in the C
              "example": _example(spec, ctx, reg), "fm": _fastmath(reg["prefix"]),
              # the kernels' half-open atan2 (to_casadi.atan2_half_open), for a C that has no to_polar
              "half_open_tiny": repr(to_casadi._TINY),
              "t": {name.lower(): _tableau_literals(getattr(tableaus, name))
                    for name in ("DOPRI5", "DOP853", "RODAS4", "CONTROLLER", "ERROR_NORM", "LOCATION")}}

    def render(template, *sources):
        return env.get_template(template).render(**common, banner=banner([TEMPLATES / template, *sources], spec.path))

    def part(source, text):
        """A part of a file from another source: a line naming it, then its text."""
        return f"\n/* ---- {repo_path(source)}: */\n" + text

    def assembled(head, runtime, tail=None):
        """A file of hand-written C (derivations/c/runtime/<runtime>, copied as it is; a tuple of names:
        each in turn) after the spec's part (the template head: its includes, tables and kernel calls)
        and before the per-law part (the template tail, if any); the banner names them all, a line
        names each later part."""
        runtimes = runtime if isinstance(runtime, tuple) else (runtime,)
        sources = [RUNTIME / r for r in runtimes] + ([TEMPLATES / tail] if tail else [])
        text = render(head, *sources) + "".join(part(RUNTIME / r, _runtime_text(r, reg)) for r in runtimes)
        if tail:
            text += part(TEMPLATES / tail, env.get_template(tail).render(**common))
        return text

    stem = reg["stem"]
    files = {}
    truth = reg.get("truth")
    if truth:   # issue 11: the truth plant's kernels in their own file, and the loop around them
        pairs = [("truth_plant", truth["kernels"]["plant"])] + [(f"truth_tau_{law}", cname)
                                                               for law, cname in truth["kernels"]["tau"].items()]
        pairs += [(f"truth_xc_dot_{law}", cname) for law, cname in truth["kernels"].get("xc_dot", {}).items()]
        tk_c, tk_h = _kernels(reg, by_name, spec.path, truth["kernels_source"][:-2], pairs)
        files[f"c/{truth['kernels_source']}"] = tk_c
        files[f"c/{truth['kernels_header']}"] = tk_h
        files[f"c/{truth['source']}"] = assembled("truth.c.j2", ("truth.c", "truth_adaptive.c"))
    return files | {
        f"c/{stem}_kernels.c": kernels_c,
        f"c/{stem}_kernels.h": kernels_h,
        f"c/{reg['header']}": render("api.h.j2"),
        f"c/{reg['private_header']}": render("private.h.j2"),
        f"c/{reg['fastmath_header']}": render("fastmath.h.j2"),
        f"c/{reg['inline_header']}": render("inline.h.j2"),
        f"c/{reg['sources'][0]}": render("api.c.j2"),
        f"c/{reg['batch_source']}": assembled("batch.c.j2", "batch.c"),
        f"c/{reg['adaptive_source']}": assembled("adaptive.c.j2", "adaptive.c", "adaptive_laws.c.j2"),
        "c/example.c": render("example.c.j2"),
        "c/Makefile": render("Makefile.j2"),
    }
