"""The change to polar coordinates, Eq. (3)-(5), derived by the chain rule from Eq. (1).

Convention (DESIGN.md): x = -e cos(theta), y = -e sin(theta), phi = wrap(psi - theta).
"""
from functools import lru_cache

import sympy as sp

from . import symbols as sy
from .algebra import canonical


def cartesian_to_polar():
    """e and theta as functions of (x, y), inverting Eq. (3)."""
    return sp.sqrt(sy.x**2 + sy.y**2), sp.atan2(-sy.y, -sy.x)


def polar_substitution(phi_of_psi_theta):
    """x, y by Eq. (3), and theta eliminated through the convention for phi."""
    theta_sol = sp.solve(sp.Eq(sy.phi, phi_of_psi_theta), sy.theta)[0]
    return {sy.x: -sy.e * sp.cos(theta_sol), sy.y: -sy.e * sp.sin(theta_sol)}


@lru_cache(maxsize=None)   # models are frozen: the obligations and both polar laws share one derivation
def polar_kinematics(model, phi_of_psi_theta=sy.psi - sy.theta):
    """(e_dot, phi_dot) in (e, phi, u, v, r), derived by the chain rule along Eq. (1).

    `phi_of_psi_theta` is the angle convention: psi - theta (DESIGN.md) or, to test Eq. (4),
    the relation that Eq. (4) implies.
    """
    e_expr, theta_expr = cartesian_to_polar()
    pose_dot = model.kinematics()
    grad = lambda f: sp.Matrix([[sp.diff(f, sy.x), sp.diff(f, sy.y)]])
    e_dot = (grad(e_expr) * pose_dot[:2, 0])[0]
    theta_dot = (grad(theta_expr) * pose_dot[:2, 0])[0]
    # phi = g(psi, theta): chain rule, with psi_dot from Eq. (1)
    phi_dot = sp.diff(phi_of_psi_theta, sy.psi) * pose_dot[2] + sp.diff(phi_of_psi_theta, sy.theta) * theta_dot
    sub = polar_substitution(phi_of_psi_theta)
    out = []
    for expr in (e_dot, phi_dot):
        # psi drops out for the true model; under a perturbed model it stays, and the
        # comparison with Eq. (5) then fails, as it should
        out.append(canonical(expr.subs(sub)))
    return sp.ImmutableMatrix(out)   # cached: callers must not mutate it


def eq4_phi_relation():
    """phi as a function of (psi, theta) implied by Eq. (4): theta = beta - alpha + psi + pi and
    phi = alpha - beta, solved by SymPy for phi with alpha and beta eliminated."""
    th_eq = sp.Eq(sy.theta, sy.beta - sy.alpha_fig + sy.psi + sp.pi)   # Eq. (4)
    ph_eq = sp.Eq(sy.phi, sy.alpha_fig - sy.beta)                      # Eq. (4)
    sol = sp.solve([th_eq, ph_eq], [sy.phi, sy.alpha_fig], dict=True)[0]
    return sol[sy.phi]


def phi_trig_from_cartesian():
    """cos(phi), sin(phi) and the pair atan2 needs, by algebra from x, y, psi (no atan2 of theta):
    cos(phi) = -(x cos psi + y sin psi)/e, sin(phi) = (y cos psi - x sin psi)/e."""
    e_expr, _ = cartesian_to_polar()
    theta_c, theta_s = -sy.x / e_expr, -sy.y / e_expr           # Eq. (3)
    c_num = -(sy.x * sp.cos(sy.psi) + sy.y * sp.sin(sy.psi))
    s_num = sy.y * sp.cos(sy.psi) - sy.x * sp.sin(sy.psi)
    # checked, not assumed: cos(psi - theta) and sin(psi - theta) expanded with theta's cos and sin
    cphi = sp.cos(sy.psi) * theta_c + sp.sin(sy.psi) * theta_s
    sphi = sp.sin(sy.psi) * theta_c - sp.cos(sy.psi) * theta_s
    assert sp.simplify(cphi - c_num / e_expr) == 0 and sp.simplify(sphi - s_num / e_expr) == 0
    return e_expr, c_num, s_num
