"""The generic backstepping pipeline: one LawSpec in, alpha-dot, forces and V-dot out.

alpha-dot is the total derivative along the true kinematics (not along alpha), the forces
follow from Eq. (2) and the chosen error dynamics, and V-dot is differentiated from the
definition of V along the closed loop, then written in the errors z = nu - alpha.
"""
from dataclasses import dataclass

import sympy as sp

from . import symbols as sy
from .algebra import canonical, is_identically_zero

DELTA = sp.Matrix(sp.symbols("delta_u delta_v delta_r", real=True))


@dataclass(frozen=True)
class DerivedLaw:
    spec: object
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


def nu_to_z(spec):
    """{u: z_u + alpha_u, ...}: the substitution nu = z + alpha(q)."""
    return dict(zip(sy.NU, sp.Matrix(sy.Z) + spec.alpha))


def z_to_nu(spec):
    return dict(zip(sy.Z, sp.Matrix(sy.NU) - spec.alpha))


def _in_z(expr, spec):
    return expr.xreplace(nu_to_z(spec)) if not isinstance(expr, sp.MatrixBase) \
        else expr.applyfunc(lambda c: c.xreplace(nu_to_z(spec)))


_derived = {}


def derive(spec, model):
    """The derivation of one law under one model, computed once: the obligations and the
    code generator share it (specs are named uniquely, models are frozen)."""
    key = (spec.name, model)
    if key not in _derived:
        _derived[key] = _derive(spec, model)
    return _derived[key]


def _derive(spec, model):
    q = sp.Matrix(spec.coordinates)
    nu = sp.Matrix(sy.NU)
    q_dot = spec.kinematics(model)
    # alpha-dot: the total derivative of alpha(q) along the true kinematics
    alpha_dot = (spec.alpha.jacobian(q) * q_dot).applyfunc(canonical)
    z_of_nu = nu - spec.alpha
    lyap = spec.lyapunov_kinematic + (z_of_nu.T * sy.M * z_of_nu)[0] / 2

    def close(m_z_dot):
        """Forces from Eq. (2) for nu_dot = alpha_dot + M^-1 (M z_dot), and V-dot along them."""
        m_z_dot_nu = m_z_dot.applyfunc(lambda c: c.xreplace(z_to_nu(spec)))
        nu_dot_wanted = alpha_dot + sy.M.inv() * m_z_dot_nu
        tau = model.forces(nu_dot_wanted)
        nu_dot = model.accelerations(tau)     # the plant, Eq. (2), driven by tau
        v_dot = (sp.Matrix([lyap]).jacobian(q) * q_dot + sp.Matrix([lyap]).jacobian(nu) * nu_dot)[0]
        z_dot_real = (spec.alpha.jacobian(q) * q_dot)  # d/dt alpha along the plant
        m_z_dot_real = sy.M * (nu_dot - z_dot_real)
        return tau, canonical(_in_z(v_dot, spec)), m_z_dot_real

    correction, failure = sp.zeros(3, 1), ""
    if spec.solve_correction:
        _, v_dot_free, _ = close(spec.error_dynamics + DELTA)
        cross = canonical(v_dot_free.xreplace(dict(zip(DELTA, [0, 0, 0]))) - spec.target)
        z = sp.Matrix(sy.Z)
        # the cross terms must be linear in z with no z-free part, else no such correction exists;
        # then the law keeps its chosen error dynamics and its V-dot obligation fails
        if not is_identically_zero(cross.xreplace(dict(zip(sy.Z, [0, 0, 0])))):
            failure = "V-dot residual has a part free of z: no change of M z_dot cancels it"
        elif not all(is_identically_zero(h) for h in sp.hessian(cross, z)):
            failure = "V-dot residual is not linear in z"
        else:
            # V-dot = target + cross + z^T delta, so delta = -grad_z(cross) cancels it
            correction = (-sp.Matrix([cross]).jacobian(z).T).applyfunc(canonical)
    error_dynamics = spec.error_dynamics + correction
    tau, v_dot, m_z_dot_real = close(error_dynamics)
    tau = tau.applyfunc(canonical)
    residual = canonical(v_dot - spec.target)
    m_z_dot_real = _in_z(m_z_dot_real, spec).applyfunc(canonical)
    return DerivedLaw(spec, q_dot, alpha_dot, correction, error_dynamics, tau, lyap,
                      v_dot, residual, m_z_dot_real, failure)
