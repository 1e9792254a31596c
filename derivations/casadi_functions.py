"""The CasADi function set, built from a spec's derived SymPy expressions (never from typed formulas).

Vectors: s = the model's states, p = its parameters, k = the law's gains, each in declared order;
a law's extra inputs (a desired heading) are scalar arguments after k. Per law:
- tau_<law>: (xi, p, k, inputs) with xi = (q, nu) when the law is singular (the caller keeps the
  distance above its minimum), else (s, p, k, inputs);
- closed_loop_<law>, jac_closed_loop_<law>, lyapunov_<law>: (s, p, k, inputs); rk4_step_<law>: (..., dt).
A law with controller states x_c (issue 22) takes them as the argument xc after s (or xi) in
tau_<law>, and its closed loop runs on the augmented state x = (s, x_c): closed_loop_<law>(x, p, k,
inputs) -> x_dot, and likewise rk4_step, jac_closed_loop and lyapunov; xc_dot_<law>(s, xc, p, k,
inputs) gives the controller states' rates alone.
The polar chart adds to_polar(s) -> (e, theta, phi); every spec has plant(s, tau, p).
"""
from dataclasses import dataclass

import casadi as ca
import sympy as sp

from . import polar
from .spec import SpecError
from .to_casadi import atan2_half_open, to_sx


@dataclass(frozen=True)
class FunctionSpec:
    name: str
    inputs: tuple      # (name, SX)
    outputs: tuple     # (name, SX)
    doc: str           # what it computes and from which equations

    def function(self, name=None):
        return ca.Function(name or self.name, [sx for _, sx in self.inputs], [sx for _, sx in self.outputs],
                           [n for n, _ in self.inputs], [n for n, _ in self.outputs])


def _polar_env(model, s, env_s):
    """Eq. (3) inverted, with sin and cos of phi (and theta) by algebra from x, y, psi: one sqrt, one atan2."""
    e_expr, c_num, s_num = polar.phi_trig_from_xy(model)
    e_sx = to_sx(e_expr, env_s)
    c_sx, s_sx = to_sx(c_num, env_s), to_sx(s_num, env_s)
    inv_e = 1 / e_sx
    theta_sx = to_sx(polar.cartesian_to_polar(model)[1], env_s)
    env = {polar.e: e_sx, polar.phi: atan2_half_open(s_sx, c_sx),   # phi in (-pi, pi], DESIGN.md
           sp.cos(polar.phi): c_sx * inv_e, sp.sin(polar.phi): s_sx * inv_e,
           polar.theta: theta_sx,
           sp.cos(polar.theta): -s[0] * inv_e, sp.sin(polar.theta): -s[1] * inv_e}   # Eq. (3)
    return env, e_sx, theta_sx


def _chart_env(law, model, env_s, env_in):
    env = {}
    for c, expr in law.chart.of_state.items():
        if c not in model.s:     # a state is its own coordinate
            env[c] = to_sx(expr, {**env_s, **env_in})
    return env


def build(spec, laws):
    model = spec.model
    s = ca.SX.sym("s", len(model.s))
    p = ca.SX.sym("p", len(model.p))
    tau = ca.SX.sym("tau", len(model.tau))
    dt = ca.SX.sym("dt")
    env_p = dict(zip(model.p, ca.vertsplit(p), strict=True))
    env_s = dict(zip(model.s, ca.vertsplit(s), strict=True))
    n_pose = len(model.pose)

    specs = []
    env_polar = None
    if any(law.chart.polar for law in spec.laws):
        env_polar, e_sx, theta_sx = _polar_env(model, s, env_s)
        specs.append(FunctionSpec("to_polar", (("s", s),),
                                  (("e", e_sx), ("theta", theta_sx), ("phi", env_polar[polar.phi])),
                                  "Eq. (3) inverted: e, theta, phi = wrap(psi - theta) to (-pi, pi]"))
    plant = model.plant()
    specs.append(FunctionSpec("plant", (("s", s), ("tau", tau), ("p", p)),
                              (("s_dot", to_sx(plant, {**env_s, **env_p,
                                                       **dict(zip(model.tau, ca.vertsplit(tau), strict=True))},
                                               model.p)),),
                              f"{model.source}: s_dot = f(s, tau)"))

    for spec_law in spec.laws:
        name = spec_law.name
        law = laws[name]
        k = ca.SX.sym("k", len(spec_law.k))
        env_k = dict(zip(spec_law.k, ca.vertsplit(k), strict=True))
        extra = tuple((i.name, ca.SX.sym(i.name)) for i in spec_law.inputs)
        env_in = {i.symbol: sx for i, (_, sx) in zip(spec_law.inputs, extra, strict=True)}
        env_q = env_polar if spec_law.chart.polar else _chart_env(spec_law, model, env_s, env_in)
        n_xc = len(spec_law.xc)
        xc = ca.SX.sym("xc", n_xc)
        env_xc = dict(zip(spec_law.xc, ca.vertsplit(xc), strict=True))
        env_state = {**env_s, **env_p, **env_k, **env_in, **env_q, **env_xc}
        ins = (("s", s), ("p", p), ("k", k)) + extra
        with_xc = (("xc", xc),) if n_xc else ()
        state = ca.vertcat(s, xc) if n_xc else s     # the closed loop's state: x = (s, x_c)
        ins_x = (("x", state), ("p", p), ("k", k)) + extra if n_xc else ins
        fixed = set(model.p) | set(spec_law.k) | set(env_in)    # state-free: off the critical path
        if spec_law.singular:
            known = set(spec_law.coordinates) | set(model.nu) | set(model.p) | set(spec_law.k) | set(env_in)
            missing = sorted(law.tau.free_symbols - known, key=lambda t: t.name)
            if missing:
                raise SpecError(f"law {name}: coordinates: tau depends on {', '.join(t.name for t in missing)}, "
                                f"which is not among the law's coordinates "
                                f"({', '.join(c.name for c in spec_law.coordinates)}); add it to coordinates")
            xi = ca.SX.sym("xi", len(spec_law.coordinates) + len(model.nu))
            env_xi = {**dict(zip(spec_law.coordinates + model.nu, ca.vertsplit(xi), strict=True)), **env_p, **env_k,
                      **env_in, **env_xc}
            specs.append(FunctionSpec(f"tau_{name}", (("xi", xi),) + with_xc + (("p", p), ("k", k)) + extra,
                                      (("tau", to_sx(law.tau, env_xi, fixed, factor=True)),),
                                      f"forces and torque of the {name} law, {model.source} + error dynamics"))
        else:     # the controller's call: its op count matters
            specs.append(FunctionSpec(f"tau_{name}", ins[:1] + with_xc + ins[1:],
                                      (("tau", to_sx(law.tau, env_state, fixed, factor=True)),),
                                      f"forces and torque of the {name} law, {model.source} + error dynamics"))
        # the plant closed by the law in SymPy: the law's terms that the plant's cancel (m_v r v,
        # d_u u, the Coriolis u v (m_u - m_v), ~1e304 each at far states) are gone before any
        # rounding, and the sums are factored as the controller's are (fewer ops, none after sin)
        closed = plant.xreplace(dict(zip(model.tau, law.tau, strict=True)))
        s_dot = to_sx(closed, env_state, fixed, factor=True)
        if n_xc:    # the controller states' dynamics, in the same measured state
            xc_dot = to_sx(law.xc_dot, env_state, fixed)
            specs.append(FunctionSpec(f"xc_dot_{name}", (("s", s), ("xc", xc), ("p", p), ("k", k)) + extra,
                                      (("xc_dot", ca.cse(xc_dot)),),
                                      f"the {name} law's controller states' rates x_c_dot"))
            s_dot = ca.vertcat(s_dot, xc_dot)
        out_name = "x_dot" if n_xc else "s_dot"
        cl = FunctionSpec(f"closed_loop_{name}", ins_x, ((out_name, ca.cse(s_dot)),),
                          f"{model.source} closed by the {name} law" + (" with its controller states" if n_xc else ""))
        specs.append(cl)
        f = cl.function()
        args = [sx for _, sx in ins[1:]]
        k1_ = f(state, *args)
        k2_ = f(state + dt / 2 * k1_, *args)
        k3_ = f(state + dt / 2 * k2_, *args)
        k4_ = f(state + dt * k3_, *args)
        s_next = state + dt / 6 * (k1_ + 2 * k2_ + 2 * k3_ + k4_)
        specs.append(FunctionSpec(f"rk4_step_{name}", ins_x + (("dt", dt),),
                                  (("x_next" if n_xc else "s_next", ca.cse(s_next)),),
                                  f"one classical RK4 step of closed_loop_{name}"))
        specs.append(FunctionSpec(f"jac_closed_loop_{name}", ins_x, (("J", ca.cse(ca.jacobian(s_dot, state))),),
                                  f"d {out_name} / d {'x' if n_xc else 's'} of closed_loop_{name}"))
        for cond in spec_law.conditions:
            env_pk = {**env_p, **env_k}
            rates = ca.vertcat(*[to_sx(expr, env_pk) for _, expr in cond.rates])
            specs.append(FunctionSpec(f"{cond.name}_{name}", (("p", p), ("k", k)),
                                      (("rates", rates), ("than", to_sx(cond.than[1], env_pk))),
                                      f"{cond.id} of the {name} law ({cond.source}): holds when min(rates) > than"))
        env_z = {**env_state}
        alpha_sx = to_sx(spec_law.alpha, env_state)
        env_z.update(dict(zip(model.z, ca.vertsplit(s[n_pose:] - alpha_sx), strict=True)))
        if law.lyapunov is None:    # an explicit law without a Lyapunov candidate
            continue
        # V and V-dot read the unknowns (the estimation error is in V): evaluated at p, the plant's values
        specs.append(FunctionSpec(f"lyapunov_{name}", ins_x,
                                  (("V", to_sx(law.lyapunov, env_state)), ("V_dot", to_sx(law.v_dot, env_z))),
                                  f"the {name} law's Lyapunov function and its derived derivative"))
    return specs


_FLOP_FREE = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER}
_NAMES = {getattr(ca, n): n[3:].lower() for n in dir(ca) if n.startswith("OP_")}


def op_count(fn):
    """Operations of an SX function by kind, constants and copies excluded."""
    counts = {}
    for i in range(fn.n_instructions()):
        op = fn.instruction_id(i)
        if op in _FLOP_FREE or op == ca.OP_ASSIGN:
            continue
        counts[_NAMES.get(op, str(op))] = counts.get(_NAMES.get(op, str(op)), 0) + 1
    return dict(sorted(counts.items()))
