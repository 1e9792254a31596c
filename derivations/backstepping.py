"""The generic law pipeline: one Law and its Model in, alpha-dot, forces and V-dot out.

Two views of the same loop (issue 22, known and unknown):
- the controller's: the kinematics and the model at its belief of each unknown parameter (0, or
  the law's estimate of it from its controller states x_c). alpha-dot is the total derivative of
  alpha(q, x_c) along these kinematics and along x_c_dot, and the forces follow from the believed
  model's dynamics and the chosen error dynamics (a backstepping law) or are given (an explicit law);
- the true closed loop: the plant at the unknowns' true values (kept as symbols), driven by those
  forces, with x_c_dot. V-dot is differentiated from the definition of V along it, then written in
  the errors z = nu - alpha (z = nu for an explicit law), with the unknowns still symbols: a law is
  proved against the current it cannot see.
A law with no unknown parameter and no controller state derives exactly as before.
"""
from dataclasses import dataclass

import sympy as sp

from .algebra import canonical, is_identically_zero
from .polar import polar_rates
from .spec import EXPLICIT, SpecError


@dataclass(frozen=True)
class DerivedLaw:
    spec: object            # the Law this was derived from
    q_dot: sp.Matrix        # kinematics in (q, nu)
    alpha_dot: sp.Matrix    # in (q, nu)
    correction: sp.Matrix   # derived extra M z_dot terms in (q, z); zero when not solved
    error_dynamics: sp.Matrix  # the final M z_dot in (q, z)
    tau: sp.Matrix          # forces and torque in (q, nu)
    lyapunov: sp.Expr       # V in (q, nu)
    v_dot: sp.Expr          # V-dot in (q, z)
    residual: sp.Expr       # V-dot minus the target, in (q, z)
    closed_loop_z_dot: sp.Matrix  # M z_dot realised by the plant under tau, in (q, z)
    correction_failure: str = ""  # why no correction exists, when solving for one failed
    xc_dot: sp.Matrix = None  # the controller states' dynamics in (q, nu, x_c)


def nu_to_z(law, model):
    """{u: z_u + alpha_u, ...}: the substitution nu = z + alpha(q)."""
    return dict(zip(model.nu, sp.Matrix(model.z) + law.alpha, strict=True))


def z_to_nu(law, model):
    return dict(zip(model.z, sp.Matrix(model.nu) - law.alpha, strict=True))


def _in_z(expr, law, model):
    sub = nu_to_z(law, model)
    return expr.xreplace(sub) if not isinstance(expr, sp.MatrixBase) \
        else expr.applyfunc(lambda c: c.xreplace(sub))


def law_kinematics(law, model):
    """q_dot in (q, nu, p): the chart's rates along the model's kinematics, restricted to q. The
    rates may involve other coordinates of the chart (theta, for a model that is not invariant
    under rotation); the code generator then asks for them among the law's coordinates."""
    q = law.coordinates
    if law.chart.polar:
        rates = polar_rates(model)
        q_dot = sp.Matrix([rates[c] for c in q])
    else:
        pose = [d.symbol for d in model.pose]
        pose_dot = dict(zip(pose, model.kinematics, strict=True))
        q_dot = sp.Matrix([sum((sp.diff(law.chart.of_state[c], a) * pose_dot[a] for a in pose), sp.Integer(0))
                           for c in q])
    allowed = set(law.chart.symbols) | set(model.nu) | set(model.p)
    for c, rate in zip(q, q_dot, strict=True):
        extra = sorted(rate.free_symbols - allowed, key=lambda t: t.name)
        if extra:
            raise SpecError(f"law {law.name}: chart {law.chart.name}: the rate of {c} depends on "
                            f"{', '.join(t.name for t in extra)}, which the chart's coordinates do not determine")
    return q_dot


_derived = {}


def derive(law, model):
    """The derivation of one law under one model, computed once: the obligations and the
    code generator share it (laws and models are frozen and compared by identity)."""
    key = (id(law), id(model))
    if key not in _derived:
        _derived[key] = (law, model, _derive(law, model))   # keep law and model alive with their id
    return _derived[key][2]


def beliefs(law, model):
    """{unknown parameter: the controller's value for it}: the law's estimate, else the nominal 0."""
    est = dict(law.estimates or {})
    return {u: sp.sympify(est.get(u, 0)) for u in model.unknowns}


def _correction(law, model, close):
    """The extra M z_dot terms delta that make V-dot equal the target, or why none exists.
    V-dot is affine in delta: V-dot = target + cross(q, z) + b(z)^T delta with b = W^T z, so
    delta = -(B^T)^-1 grad_z(cross), B = d b / d z (the identity for W = I)."""
    n = len(model.nu)
    delta = sp.Matrix(sp.symbols(" ".join(f"delta_{v.name}" for v in model.nu), real=True))
    _, v_dot_free, _ = close(law.error_dynamics + delta)
    no_delta = dict(zip(delta, [0] * n, strict=True))
    cross = canonical(v_dot_free.xreplace(no_delta) - law.target)
    z = sp.Matrix(model.z)
    # the cross terms must be linear in z with no z-free part, else no such correction exists;
    # then the law keeps its chosen error dynamics and its V-dot obligation fails
    if not is_identically_zero(cross.xreplace(dict(zip(model.z, [0] * n, strict=True)))):
        return sp.zeros(n, 1), "V-dot residual has a part free of z: no change of M z_dot cancels it"
    if not all(is_identically_zero(h) for h in sp.hessian(cross, z)):
        return sp.zeros(n, 1), "V-dot residual is not linear in z"
    grad = sp.Matrix([cross]).jacobian(z).T
    if law.z_weight is None:
        return (-grad).applyfunc(canonical), ""
    b = sp.Matrix([v_dot_free]).jacobian(delta).T.applyfunc(canonical)
    big_b = b.jacobian(z).applyfunc(canonical)
    if not all(is_identically_zero(c) for c in b - big_b * z) or big_b.free_symbols & set(model.z):
        return sp.zeros(n, 1), "V-dot is not of the form z^T W delta in the correction delta"
    return (-(big_b.T.inv() * grad)).applyfunc(canonical), ""


def _state_dynamics(law, model):
    """x_c_dot in (q, nu, x_c): the declared dynamics with z = nu - alpha substituted."""
    if not law.xc:
        return sp.zeros(0, 1)
    return sp.Matrix(law.xc_dot).applyfunc(lambda c: canonical(c.xreplace(z_to_nu(law, model))))


def _lyapunov_rate(lyap, q, q_dot, nu, nu_dot, xc, xc_dot):
    """dV/dt along (q_dot, nu_dot, x_c_dot)."""
    grad = sp.Matrix([lyap])
    out = grad.jacobian(q) * q_dot + grad.jacobian(nu) * nu_dot
    if xc:
        out += grad.jacobian(sp.Matrix(xc)) * xc_dot
    return out[0]


def _derive(law, model):
    q = sp.Matrix(law.coordinates)
    nu = sp.Matrix(model.nu)
    mass = sp.Matrix(model.mass)
    xc = law.xc
    q_dot = law_kinematics(law, model)                  # the true kinematics, unknowns as symbols
    believed = beliefs(law, model)

    def known(m):
        return m.applyfunc(lambda c: c.xreplace(believed)) if believed else m

    xc_dot = _state_dynamics(law, model)
    alpha = sp.Matrix(law.alpha)

    def rate_of_alpha(kinematics):
        out = alpha.jacobian(q) * kinematics
        return out + alpha.jacobian(sp.Matrix(xc)) * xc_dot if xc else out

    # alpha-dot: the total derivative of alpha(q, x_c) along the kinematics the controller knows
    alpha_dot = rate_of_alpha(known(q_dot)).applyfunc(canonical)
    alpha_dot_true = rate_of_alpha(q_dot)
    sub_nu = z_to_nu(law, model)
    if law.kind == EXPLICIT:
        lyap = sp.sympify(law.lyapunov) if law.lyapunov is not None else None
    else:
        z_of_nu = nu - alpha
        weight = mass if law.z_weight is None else sp.Matrix(law.z_weight) * mass
        lyap = law.lyapunov_kinematic + (z_of_nu.T * weight * z_of_nu)[0] / 2

    def along(tau):
        """V-dot along the true closed loop under tau, and the M z_dot the true plant realises."""
        nu_dot = model.accelerations(tau)     # the plant at the unknowns' true values, driven by tau
        v_dot = sp.Integer(0) if lyap is None else _lyapunov_rate(lyap, q, q_dot, nu, nu_dot, xc, xc_dot)
        return canonical(_in_z(v_dot, law, model)), mass * (nu_dot - alpha_dot_true)

    def close(m_z_dot):
        """Forces for nu_dot = alpha_dot + M^-1 (M z_dot) on the believed model, and V-dot along them."""
        m_z_dot_nu = m_z_dot.applyfunc(lambda c: c.xreplace(sub_nu))
        tau = known(model.tau_of(alpha_dot + mass.inv() * m_z_dot_nu))
        v_dot, m_z_dot_real = along(tau)
        return tau, v_dot, m_z_dot_real

    correction, failure = sp.zeros(len(model.nu), 1), ""
    if law.kind == EXPLICIT:
        error_dynamics = None
        tau = sp.Matrix(law.tau).applyfunc(lambda c: c.xreplace(sub_nu))   # z, if used, is nu - alpha = nu
        v_dot, m_z_dot_real = along(tau)
    else:
        if law.solve_correction:
            correction, failure = _correction(law, model, close)
            reads = sorted(set().union(*(c.free_symbols for c in correction)) & set(model.unknowns), key=str)
            if reads:
                failure = (f"the correction that cancels V-dot's cross terms reads the unknown "
                           f"{', '.join(s.name for s in reads)}, which the controller does not know")
                correction = sp.zeros(len(model.nu), 1)
        error_dynamics = law.error_dynamics + correction
        tau, v_dot, m_z_dot_real = close(error_dynamics)
        error_dynamics = sp.Matrix(error_dynamics)
    tau = tau.applyfunc(canonical)
    target = sp.Integer(0) if law.target is None else law.target
    residual = canonical(v_dot - target)
    # the realised error dynamics at the controller's beliefs (the plant it designed for)
    m_z_dot_real = known(_in_z(m_z_dot_real, law, model)).applyfunc(canonical)
    return DerivedLaw(law, q_dot, alpha_dot, correction, error_dynamics, tau, lyap,
                      v_dot, residual, m_z_dot_real, failure, xc_dot)
