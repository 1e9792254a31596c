"""The truth plant of issue 11: the spec's model with truth parameters and an ocean current acting
through the relative velocity, and the controller's tau as a function of the (measured) state.

Convention (Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, Wiley 2011 (2nd ed.
2021), the ocean-current section of the chapter "Environmental Forces and Moments" (Sec. 8.3 of the
2011 edition), and Fossen, "How to incorporate wind, waves and ocean currents in the marine craft
equations of motion", IFAC MCMC 2012): the
current V_c = (V_cx, V_cy) is given in the inertial frame and is irrotational (no angular part);
its body-frame velocity is nu_c = (R(psi)^T V_c, 0) and the relative velocity nu_r = nu - nu_c.
The pose moves with the velocity over ground, eta_dot = R(psi) nu (the model's kinematics, kept),
and the kinetics of the lumped model (M = M_RB + M_A, the Coriolis and damping force vectors of the
spec, all evaluated at nu_r, where Fossen puts them for a current whose own dynamics are slow):

    M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r = tau,
    nu_dot = nu_r_dot + nu_c_dot,   nu_c_dot = dR^T/dpsi r V_c + R^T V_c_dot.

At V_c = 0 and V_c_dot = 0 this is the model of Eq. (1)-(2) (obligation truth-reduces-to-model,
decided exactly). A model to which this applies has the pose (x, y, psi) in (m, m, rad), three
body velocities and the kinematics eta_dot = R(psi) nu (checked exactly); for any other the truth
plant is not generated (`applies` says why).

A model whose kinematics carry a current of its own that the controller does not know, eta_dot =
R(psi) nu + (a, b, 0) with a and b two distinct unknown parameters in m/s (Param(..., known=False);
`current_parameters`, checked exactly), is written in the velocity through the water: its nu is
already nu_r, its dynamics already those of the relative velocity. Its truth plant is the model
itself with (a, b) -> (V_cx(t), V_cy(t)), the truth current, at p_truth for every other parameter:
eta_dot = R(psi) nu + V_c(t), and the model's dynamics in nu (for a varying current this neglects
the current's own acceleration, the approximation the plant above makes too); the parameters a and
b play no part (obligation truth-reduces-to-model: at a constant current it is the model at
(a, b) = (V_cx, V_cy), decided exactly).
"""
import casadi as ca
import sympy as sp

from .algebra import canonical, is_identically_zero
from .casadi_functions import FunctionSpec, _chart_env, _polar_env
from .obligations import Obligation
from .to_casadi import to_sx

# The current's symbols, inertial frame (m/s) and their rates (m/s^2).
V_cx, V_cy = sp.symbols("V_cx V_cy", real=True)
V_cx_dot, V_cy_dot = sp.symbols("V_cx_dot V_cy_dot", real=True)
CURRENT = (V_cx, V_cy)
CURRENT_DOT = (V_cx_dot, V_cy_dot)


def rotation(psi):
    """R(psi) of the horizontal plane: body to inertial (Eq. (1)'s kinematics is R(psi) nu)."""
    c, s = sp.cos(psi), sp.sin(psi)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _gap(model):
    """eta_dot - R(psi) nu of the model's kinematics."""
    return sp.Matrix(model.kinematics) - rotation(model.pose[2].symbol) * sp.Matrix(model.nu)


def current_parameters(model):
    """(a, b) when the model's kinematics are exactly R(psi) nu + (a, b, 0) with a, b two distinct
    unknown parameters (known=False) in m/s: the model carries a current the controller does not
    know, and its nu is the velocity through the water. None otherwise (R(psi) nu alone included)."""
    if len(model.pose) != 3 or len(model.velocities) != 3:
        return None
    gap = _gap(model)
    unknown = [d.symbol for d in model.parameters if not d.known and d.unit == "m/s"]
    for a in unknown:
        for b in unknown:
            if a != b and all(is_identically_zero(canonical(g - w)) for g, w in zip(gap, (a, b, 0), strict=True)):
                return a, b
    return None


def applies(model):
    """None when the truth plant applies to the model, else the reason it does not."""
    units = tuple(d.unit for d in model.pose), tuple(d.unit for d in model.velocities)
    if units[0] != ("m", "m", "rad") or len(model.velocities) != 3 or len(model.forces) != 3:
        return "the truth plant needs the pose (x, y, psi) in (m, m, rad), three velocities and three forces"
    if all(is_identically_zero(canonical(g)) for g in _gap(model)):
        return None
    kc = current_parameters(model)
    if kc is None:
        return ("the truth plant's current presumes the kinematics eta_dot = R(psi) nu, or R(psi) nu + (a, b, 0) "
                "with a, b two unknown parameters in m/s (a current the controller does not know), which this "
                "model's are not")
    clash = sorted(str(q) for q in set(model.p) - set(kc) if q in CURRENT + CURRENT_DOT)
    if clash:
        return f"the model's parameters {', '.join(clash)} are named as the truth plant's current; rename them"
    return None


def current_body(model):
    """nu_c = (R(psi)^T V_c, 0): the current in the body frame, irrotational."""
    psi = model.pose[2].symbol
    return rotation(psi).T * sp.Matrix([V_cx, V_cy, 0])


def plant(model):
    """s_dot of the truth plant in (s, tau, p, V_c, V_c_dot): the spec's model at nu_r; for a model
    with a kinematic current (a, b), the model itself at (a, b) = V_c(t)."""
    kc = current_parameters(model)
    if kc is not None:
        # nu is already the velocity through the water: eta_dot = R(psi) nu + V_c(t), the dynamics in nu
        return model.plant().xreplace(dict(zip(kc, CURRENT, strict=True)))
    nu = sp.Matrix(model.nu)
    psi, r = model.pose[2].symbol, model.nu[2]
    nu_c = current_body(model)
    at_nu_r = dict(zip(model.nu, nu - nu_c, strict=True))
    # M nu_r_dot = tau - C(nu_r) nu_r - D(nu_r) nu_r: the model's accelerations with nu -> nu_r
    nu_r_dot = model.accelerations(model.tau).xreplace(at_nu_r)
    # d/dt (R^T V_c) = dR^T/dpsi psi_dot V_c + R^T V_c_dot, psi_dot = r (the kinematics' third row)
    nu_c_dot = sp.diff(nu_c, psi) * r + rotation(psi).T * sp.Matrix([V_cx_dot, V_cy_dot, 0])
    return sp.Matrix(model.kinematics).col_join(nu_r_dot + nu_c_dot)


def obligations(ctx):
    """truth-reduces-to-model: at V_c = 0, V_c_dot = 0 the truth plant is Eq. (1)-(2)."""
    model = ctx.model
    if applies(model) is not None:
        return []
    kc = current_parameters(model)
    if kc is not None:
        return [_reduces_kinematic(ctx, model, kc)]
    still = {**dict.fromkeys(CURRENT, 0), **dict.fromkeys(CURRENT_DOT, 0)}
    ob = ctx.decide(Obligation(
        "truth-reduces-to-model", "Eq. (1)-(2); Fossen (2011) Sec. 8.3", "model",
        "The truth plant (the model's M, Coriolis and damping at nu_r = nu - R(psi)^T V_c) is the model of "
        "Eq. (1)-(2) when the current V_c and its rate are zero",
        r"f_{\mathrm{truth}}(s, \tau, p; V_c = 0, \dot V_c = 0) = f(s, \tau, p)",
        plant(model).xreplace(still).applyfunc(canonical), model.plant().applyfunc(canonical)))
    ob.note = ("The current enters through the relative velocity (Fossen's convention); its body-frame rate "
               "dR^T/dpsi r V_c + R^T V_c_dot keeps the velocity over ground continuous.")
    return [ob]


def _reduces_kinematic(ctx, model, kc):
    """truth-reduces-to-model for a kinematic current (a, b): at a constant current (V_c_dot = 0) the
    truth plant is the model with (a, b) = (V_cx, V_cy)."""
    a, b = kc
    ob = ctx.decide(Obligation(
        "truth-reduces-to-model", "Eq. (1)-(2) with the model's current; Fossen (2011) Sec. 8.3", "model",
        f"The truth plant (the model with its unknown current ({a}, {b}) set to the truth current V_c(t)) is, "
        f"at a constant current, the model with ({a}, {b}) = V_c",
        rf"f_{{\mathrm{{truth}}}}(s, \tau, p; V_c, \dot V_c = 0) = f(s, \tau, p)|_{{({sp.latex(a)}, {sp.latex(b)}) = "
        rf"(V_{{cx}}, V_{{cy}})}}",
        plant(model).xreplace(dict.fromkeys(CURRENT_DOT, 0)).applyfunc(canonical),
        model.plant().xreplace({a: V_cx, b: V_cy}).applyfunc(canonical)))
    ob.note = (f"The model's nu is the velocity through the water and its kinematics carry the current: the truth "
               f"plant is the model at the truth current V_c(t) (the scenario's [current]), whatever the "
               f"parameters {a}, {b} say; a constant current the model would meet is exactly its own at those values. "
               f"For a varying current the dynamics in nu neglect the current's acceleration, as the truth plant "
               f"for eta_dot = R(psi) nu does.")
    return ob


def functions(spec, laws):
    """CasADi functions of the truth C: truth_plant(s, tau, p, vc, vc_dot) and, per law,
    truth_tau_<law>(s, p, k, inputs): the law's tau at a (measured) Cartesian state, through the
    same chart conversion as its closed loop (the caller keeps e >= E_MIN for a singular law). A law
    with controller states x_c (the controller's memory) has truth_tau_<law>(s, xc, p, k, inputs) and
    truth_xc_dot_<law>(s, xc, p, k, inputs): its tau and x_c's rates at the measured s and the held
    x_c, on the nominal p. `laws` are the derived laws by name (pipeline.context(spec).laws): passed
    in, so this module does not import the pipeline that imports it."""
    model = spec.model
    if applies(model) is not None:
        return []
    s = ca.SX.sym("s", len(model.s))
    p = ca.SX.sym("p", len(model.p))
    tau = ca.SX.sym("tau", len(model.tau))
    vc = ca.SX.sym("vc", 2)
    vc_dot = ca.SX.sym("vc_dot", 2)
    env_s = dict(zip(model.s, ca.vertsplit(s), strict=True))
    env = {**env_s, **dict(zip(model.p, ca.vertsplit(p), strict=True)),
           **dict(zip(model.tau, ca.vertsplit(tau), strict=True)),
           **dict(zip(CURRENT, ca.vertsplit(vc), strict=True)),
           **dict(zip(CURRENT_DOT, ca.vertsplit(vc_dot), strict=True))}
    out = [FunctionSpec("truth_plant", (("s", s), ("tau", tau), ("p", p), ("vc", vc), ("vc_dot", vc_dot)),
                        (("s_dot", ca.cse(to_sx(plant(model), env))),),
                        f"{model.source} at nu_r = nu - R(psi)^T V_c (Fossen 2011 Sec. 8.3): the truth plant"
                        if current_parameters(model) is None else
                        f"{model.source} at its current = V_c (the truth current): the truth plant")]
    env_polar = _polar_env(model, s, env_s)[0] if any(law.chart.polar for law in spec.laws) else None
    for spec_law in spec.laws:
        k = ca.SX.sym("k", len(spec_law.k))
        extra = tuple((i.name, ca.SX.sym(i.name)) for i in spec_law.inputs)
        env_in = {i.symbol: sx for i, (_, sx) in zip(spec_law.inputs, extra, strict=True)}
        env_q = env_polar if spec_law.chart.polar else _chart_env(spec_law, model, env_s, env_in)
        xc = ca.SX.sym("xc", len(spec_law.states))
        with_xc = (("xc", xc),) if spec_law.states else ()
        env_law = {**env_s, **dict(zip(model.p, ca.vertsplit(p), strict=True)),
                   **dict(zip(spec_law.k, ca.vertsplit(k), strict=True)), **env_in, **env_q,
                   **dict(zip(spec_law.xc, ca.vertsplit(xc), strict=True))}
        ins = (("s", s),) + with_xc + (("p", p), ("k", k)) + extra
        out.append(FunctionSpec(f"truth_tau_{spec_law.name}", ins,
                                (("tau", ca.cse(to_sx(laws[spec_law.name].tau, env_law))),),
                                f"the {spec_law.name} law's tau at a measured state s"
                                + (" and its held controller states x_c" if spec_law.states else "")
                                + ", on the nominal p"))
        if spec_law.states:
            out.append(FunctionSpec(f"truth_xc_dot_{spec_law.name}", ins,
                                    (("xc_dot", ca.cse(to_sx(laws[spec_law.name].xc_dot, env_law))),),
                                    f"the {spec_law.name} law's controller states' rates x_c_dot at a measured "
                                    f"state s and x_c, on the nominal p"))
    return out
