"""Control laws as specifications: virtual controls, Lyapunov function, error dynamics and
the form V-dot must take. The pipeline in backstepping.py derives everything else.

Adding a law is adding one LawSpec here.
"""
from dataclasses import dataclass

import sympy as sp

from . import symbols as sy
from .polar import polar_kinematics


@dataclass(frozen=True)
class LawSpec:
    name: str
    source: str                 # where in the paper (or the issue) the law comes from
    coordinates: tuple          # q, the kinematic coordinates the law is written in
    alpha: sp.Matrix            # virtual body velocities alpha(q)
    lyapunov_kinematic: sp.Expr # V1(q)
    error_dynamics: sp.Matrix   # chosen M z_dot in (q, z), before any derived correction
    solve_correction: bool      # derive extra M z_dot terms that cancel V-dot's cross terms
    target: sp.Expr             # the form V-dot must take, a sum of -k_i w_i**2
    polar: bool                 # divides by e: undefined at the target

    def kinematics(self, model):
        """q_dot in (q, nu), derived from the model."""
        if self.polar:
            return polar_kinematics(model)
        eta_dot = model.kinematics()
        # epsilon_psi = wrap(psi - psi_d) moves with psi wherever wrap is smooth
        return eta_dot.col_join(sp.Matrix([eta_dot[2]]))


_zK = -(sy.k3 * sy.z_u**2 + sy.k4 * sy.z_v**2 + sy.k5 * sy.z_r**2)

_POLAR_ALPHA = sp.Matrix([sy.k1 * sy.e * sp.cos(sy.phi),     # Eq. (6)
                          -sy.k1 * sy.e * sp.sin(sy.phi),    # Eq. (6)
                          -sy.k2 * sy.phi])                  # Eq. (8)

PAPER = LawSpec(
    name="paper", source="Eq. (6), (8), (10) -> Eq. (9), Theorem 2",
    coordinates=(sy.e, sy.phi),
    alpha=_POLAR_ALPHA,
    lyapunov_kinematic=sy.phi**2 / 2,                         # Section 3.1
    error_dynamics=sp.Matrix([-sy.k3 * sy.z_u,                # Eq. (10)
                              -sy.k4 * sy.z_v,                # Eq. (10)
                              -sy.phi - sy.k5 * sy.z_r]),     # Eq. (10)
    solve_correction=False,
    target=-sy.k2 * sy.phi**2 + _zK,                          # Theorem 2 proof
    polar=True,
)

CORRECTED = LawSpec(
    name="corrected", source="Eq. (10) plus derived terms that cancel V2-dot's residual",
    coordinates=PAPER.coordinates, alpha=PAPER.alpha,
    lyapunov_kinematic=PAPER.lyapunov_kinematic, error_dynamics=PAPER.error_dynamics,
    solve_correction=True, target=PAPER.target, polar=True,
)


def _cartesian():
    c, s = sp.cos(sy.psi), sp.sin(sy.psi)
    rot = sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])        # J(psi) of Eq. (1)
    eta_err = sp.Matrix([sy.x, sy.y, sy.eps])
    k_eta = sp.diag(sy.k1, sy.k1, sy.k2)
    k_z = sp.diag(sy.k3, sy.k4, sy.k5)
    z = sp.Matrix(sy.Z)
    return LawSpec(
        name="cartesian", source="baseline: smooth Cartesian backstepping with desired heading",
        coordinates=(sy.x, sy.y, sy.psi, sy.eps),
        alpha=-rot.T * k_eta * eta_err,
        lyapunov_kinematic=(eta_err.T * eta_err)[0] / 2,
        error_dynamics=-k_z * z,
        solve_correction=True,
        target=-(eta_err.T * k_eta * eta_err)[0] - (z.T * k_z * z)[0],
        polar=False,
    )


CARTESIAN = _cartesian()
LAWS = (PAPER, CORRECTED, CARTESIAN)
