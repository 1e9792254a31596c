"""spec.json: the machine-readable registry of a derived spec, read by every later stage (the CasADi
loader, the C and its header, the runtime's law list, scenario keys, CLI choices, the tests).
Sorted keys, no paths outside the repository, no timestamps: the same spec gives the same bytes."""
import json

import sympy as sp

from .c.api import manifest_view
from .report import GENERATOR, banner, relative, versions


def _number(text):
    if text is None:
        return None
    value = sp.Rational(text)
    return int(value) if value.is_integer else float(value)


def _state_decl(d):
    """A controller state's entry: its initial value as "default", or the pose coordinate whose measured
    start it takes as "initial_from" (default 0, the value no run uses)."""
    try:
        return {**_decl(d), "default": _number(d.initial)}
    except (TypeError, ValueError, sp.SympifyError):
        return {**_decl(d), "default": 0, "initial_from": d.initial}


def _decl(d, defaults=None):
    out = {"name": d.name, "unit": d.unit, "constraint": d.constraint, "description": d.description}
    if getattr(d, "known", True) is False:    # an unknown parameter: the plant's, never the controller's
        out["known"] = False
    if defaults is not None:
        out["default"] = _number(defaults.get(d.name))
    return out


def _signature(fn):
    return {"inputs": [[n, int(sx.numel())] for n, sx in fn.inputs],
            "outputs": [[n, int(sx.size1()), int(sx.size2())] for n, sx in fn.outputs],
            "doc": fn.doc}


def _input(d):
    out = _decl(d)
    out["default"] = _number(d.default)
    out["bound"] = _number(d.bound)
    out["bound_single"] = _number(d.bound_single if d.bound_single is not None else d.bound)
    return out


def manifest(spec, ctx, fn_specs, c_reg, obligations):
    model = spec.model
    fn_names = {f.name for f in fn_specs}
    charts, laws = {}, []
    for i, law in enumerate(spec.laws):
        ch = law.chart
        charts[ch.name] = {"coordinates": [_decl(c) for c in ch.coordinates],
                           "function": "to_polar" if ch.polar else None,
                           "singular": f"{ch.distance} = 0" if ch.distance is not None else None,
                           "of_state": None if ch.of_state is None else
                           {c.name: sp.sstr(expr) for c, expr in ch.of_state.items()}}
        kinds = ("tau", "closed_loop", "rk4_step", "jac_closed_loop", "lyapunov", "xc_dot")
        functions = {kind: f"{kind}_{law.name}" for kind in kinds if f"{kind}_{law.name}" in fn_names}
        assert {"tau", "closed_loop", "rk4_step", "jac_closed_loop"} <= set(functions)
        entry = {
            "id": law.name, "index": i, "source": law.source, "description": law.description,
            "c_enum": f"{spec.c_prefix.upper()}LAW_{law.name.upper()}",
            "chart": ch.name, "coordinates": [c.name for c in law.coordinates],
            "xi": [c.name for c in law.coordinates + model.nu] if law.singular else None,
            "tau_input": "xi" if law.singular else "s",
            "inputs": [_input(d) for d in law.inputs],
            "n_k": len(law.gains), "n_in": len(law.inputs),
            "n_xi": c_reg["laws"][i]["n_xi"], "c_functions": c_reg["laws"][i]["functions"],
            "gains": [_decl(g, ctx.defaults_gains) for g in law.gains],
            "singularities": [f"{c} = 0" for c in law.singular],
            "solve_correction": law.solve_correction,
            "z_weight": None if law.z_weight is None else sp.sstr(law.z_weight.tolist()),
            "functions": functions,
            "obligations": [ob.id for ob in obligations if ob.law == law.name],
            "conditions": [{"id": c.id, "title": c.title, "report": c.report, "function": f"{c.name}_{law.name}",
                            "rates": [f"{label}: {sp.sstr(expr)}" for label, expr in c.rates],
                            "than": f"{c.than[0]}: {sp.sstr(c.than[1])}", "source": c.source,
                            "references": dict(c.references or {})} for c in law.conditions],
        }
        # issue 22: written only when they differ from a backstepping law without controller states, so
        # the manifest of a spec that uses neither keeps its bytes
        if law.kind != "backstepping":
            entry["kind"] = law.kind
        if law.states:
            entry["controller_states"] = [_state_decl(d) for d in law.states]
        if law.estimates:
            entry["estimates"] = {u.name: sp.sstr(e) for u, e in law.estimates.items()}
        laws.append(entry)
    doc = {
        "_banner": banner([__file__], spec.path), "generator": GENERATOR, "versions": versions(),
        "spec": {"name": spec.name, "file": relative(spec.path), "defaults": relative(spec.defaults)},
        "model": {"name": model.name, "source": model.source,
                  "states": [_decl(d) for d in model.states],
                  "pose": [d.name for d in model.pose], "velocities": [d.name for d in model.velocities],
                  "forces": [_decl(d) for d in model.forces],
                  "parameters": [_decl(d, ctx.defaults_params) for d in model.parameters],
                  "constraints": ctx.model_constraints,
                  "n_s": len(model.states), "n_p": len(model.parameters), "n_tau": len(model.forces),
                  "n_pose": len(model.pose)},
        "charts": charts,
        "laws": laws,
        "casadi": {f.name: _signature(f) for f in fn_specs},
        "c": manifest_view(c_reg),
        "obligations": {ob.id: ob.verdict for ob in obligations},
        "claims": [dict(c) for c in spec.claims],
        "required_obligations": list(spec.required_obligations),
    }
    return json.dumps(doc, indent=2, sort_keys=True, ensure_ascii=True) + "\n"
