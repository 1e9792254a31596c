"""The variables of an FMU of one law, read from the registry: names, value references, causality,
variability, units and start values -- the one table that modelDescription.xml and fmu_model.h
are both written from.

Real value references are consecutive in this order (fmu_core.c reads the groups by offset):
    s       the state            controller: input        closed loop: output
    xc      the law's controller states (Law.controller_states), when it has any: output (both kinds);
            right after s, so that r[] holds x = (s, x_c) as the C run functions take it
    in      the law's inputs     input (both kinds)
    tau     the forces           output
    p       the model's params   tunable parameter
    k       the law's gains      tunable parameter
    tau_max the saturation limits of the applied forces (tau_u_max, ...: the truth plant's keys of
            the scenario, INF: none)   tunable parameter, when the spec has a truth plant (a closed loop
            of a law with controller states has none: the c backend's truth plant does not run it)
    s0      initial state        closed loop only: fixed parameter, named <state>0 as the scenario keys
    xc0     initial controller states (the law's declared initial values)   fixed parameter, named
            <state>0 too (both kinds: in the controller after tau_max, in the closed loop after s0)
    dt      RK4 step (s)         closed loop only: fixed parameter
    e_stop  capture radius (m)   closed loop only: fixed parameter
    chart   the singular chart's coordinates of the state (e, theta, phi)   closed loop only: output
    check_rtol  the step-doubling check's tolerance: closed loop only, fixed parameter
The closed loop has one Boolean output, `arrived` (e < e_stop: integration has stopped), and one
Integer fixed parameter, `check_every` (a step-doubling check every so many steps, 0: never): the
c backend's accuracy check, which refuses a step too large for the dynamics.
"""
import math
from dataclasses import dataclass

KINDS = ("controller", "closed-loop")
SATURATION_FIELD = "tau_max"   # spec.json's c.truth.settings field of the saturation limits (tau_u_max, ...)


@dataclass(frozen=True)
class Var:
    name: str
    group: str                 # s, xc, in, tau, p, k, tau_max, s0, xc0, dt, e_stop, chart, arrived
    causality: str             # input, output, parameter
    variability: str           # continuous, tunable, fixed, discrete
    unit: str
    description: str
    start: float               # the C start value (outputs: their value before the first evaluation)
    type: str = "Real"

    @property
    def initial(self):
        """FMI initial: outputs are calculated, everything else has an exact start."""
        return "calculated" if self.causality == "output" else None


def layout(reg, law, kind, scn):
    """The Var list of an FMU of `law` (a registry Law) of `kind`, with the start values of the
    validated scenario `scn`; ValueError naming a clash of two names."""
    if kind not in KINDS:
        raise ValueError(f"kind: must be one of {', '.join(KINDS)}, got {kind!r}")
    closed = kind == "closed-loop"
    s0 = scn.s0
    out = [Var(d.name, "s", "output" if closed else "input", "continuous", d.unit, d.description or "state", s0[i])
           for i, d in enumerate(reg.states)]
    out += [Var(d.name, "xc", "output", "continuous", d.unit, d.description or "controller state", x0)
            for d, x0 in zip(law.controller_states, law.xc0, strict=True)]
    xc0 = [Var(f"{d.name}0", "xc0", "parameter", "fixed", d.unit, f"initial {d.name}", x0)
           for d, x0 in zip(law.controller_states, law.xc0, strict=True)]
    out += [Var(d.name, "in", "input", "continuous", d.unit, d.description or "law input", scn.inputs[d.name])
            for d in law.inputs]
    out += [Var(d.name, "tau", "output", "continuous", d.unit, d.description or "force of the law", 0.0)
            for d in reg.forces]
    out += [Var(d.name, "p", "parameter", "tunable", d.unit, d.description or "model parameter", scn.params[d.name])
            for d in reg.params]
    out += [Var(d.name, "k", "parameter", "tunable", d.unit, d.description or "gain", scn.gains[d.name])
            for d in law.gains]
    out += [Var(st["key"], "tau_max", "parameter", "tunable", st["unit"],
                f"{st['doc']}: |{reg.forces[st['index']].name}| <= {st['key']} (INF: no limit)",
                scn.truth.get(st["key"], math.inf))
            for st in saturation_settings(reg) if not (closed and law.controller_states)]
    if not closed:
        out += xc0
    if closed:
        out += [Var(f"{d.name}0", "s0", "parameter", "fixed", d.unit, f"initial {d.name}", s0[i])
                for i, d in enumerate(reg.states)]
        out += xc0
        out += [Var("dt", "dt", "parameter", "fixed", "s", "RK4 step of the library (auvpolar_rk4_step)", scn.dt),
                Var("e_stop", "e_stop", "parameter", "fixed", "m",
                    "capture radius: integration stops once e = hypot(x, y) < e_stop", scn.e_stop),
                Var("check_rtol", "check_rtol", "parameter", "fixed", "",
                    "relative tolerance of the step-doubling check", scn.check_rtol)]
        for d in (chart_of(reg) or {}).get("coordinates", ()):
            out.append(Var(d["name"], "chart", "output", "continuous", d.get("unit", ""),
                           d.get("description", "") or "chart coordinate", 0.0))
        out.append(Var("arrived", "arrived", "output", "discrete", "", "e < e_stop was reached", 0.0, "Boolean"))
        out.append(Var("check_every", "check_every", "parameter", "fixed", "",
                       "a step-doubling check of the RK4 step every check_every steps (0: never)",
                       scn.check_every, "Integer"))
    seen = {}
    for v in out:
        if v.name in seen:
            raise ValueError(f"{v.name}: names both a {seen[v.name]} and a {v.group} variable of the FMU; "
                             f"rename one in the spec")
        seen[v.name] = v.group
    return out


def saturation_settings(reg):
    """The truth plant's saturation limits (spec.json c.truth.settings), one per force in force order;
    empty for a spec without a truth plant."""
    found = sorted((st for st in (reg.c.get("truth") or {}).get("settings", ()) if st["field"] == SATURATION_FIELD),
                   key=lambda st: st["index"])
    if found and [st["index"] for st in found] != list(range(len(reg.forces))):
        raise ValueError(f"spec.json: the truth plant's {SATURATION_FIELD} settings are not one per force")
    return found


def chart_of(reg):
    """The singular chart with a C conversion (the polar chart), when the spec has one."""
    return next((c for c in reg.charts.values() if c.get("function") and c.get("singular")), None)


def reals(variables):
    return [v for v in variables if v.type == "Real"]


def of_type(variables, type_):
    return [v for v in variables if v.type == type_]


def value_reference(variables, var):
    """FMI value references count within each type: Real, Integer and Boolean from 0."""
    return next(i for i, v in enumerate(of_type(variables, var.type)) if v is var)


def offsets(variables):
    """{group: (first value reference, count)} of the Real groups, in layout order."""
    groups = {}
    for vr, v in enumerate(reals(variables)):
        first, n = groups.get(v.group, (vr, 0))
        groups[v.group] = (first, n + 1)
    return groups
