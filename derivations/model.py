"""The AUV model in the horizontal plane: Eq. (1) kinematics, Eq. (2) dynamics."""
from dataclasses import dataclass

import sympy as sp

from . import symbols as sy

u_dot, v_dot, r_dot = sp.symbols("u_dot v_dot r_dot", real=True)


@dataclass(frozen=True)
class Model:
    """Eq. (1) and Eq. (2). `sway_sign` exists only so a test can perturb Eq. (1) and watch
    the verdicts move: a pipeline that restated the paper would not notice."""

    sway_sign: int = 1

    def kinematics(self):
        """Eq. (1): (x_dot, y_dot, psi_dot) in terms of psi and the body velocities."""
        c, s = sp.cos(sy.psi), sp.sin(sy.psi)
        return sp.Matrix([
            sy.u * c - sy.v * s,                    # Eq. (1)
            sy.u * s + self.sway_sign * sy.v * c,   # Eq. (1)
            sy.r,                                   # Eq. (1)
        ])

    def rotation(self):
        """J(psi) with eta_dot = J(psi) nu, read off Eq. (1) as a Jacobian."""
        return self.kinematics().jacobian(sp.Matrix(sy.NU))

    @staticmethod
    def forces(nu_dot):
        """Eq. (2): tau as a function of nu and nu_dot, with m_uv = m_u - m_v."""
        ud, vd, rd = nu_dot
        return sp.Matrix([
            sy.m_u * ud - sy.m_v * sy.v * sy.r + sy.d_u * sy.u,      # Eq. (2)
            sy.m_v * vd + sy.m_u * sy.u * sy.r + sy.d_v * sy.v,      # Eq. (2)
            sy.m_r * rd - sy.m_uv * sy.u * sy.v + sy.d_r * sy.r,     # Eq. (2)
        ])

    def accelerations(self, tau):
        """Eq. (2) solved for nu_dot given tau."""
        eqs = self.forces((u_dot, v_dot, r_dot)) - sp.Matrix(tau)
        sol = sp.solve(list(eqs), [u_dot, v_dot, r_dot], dict=True)[0]
        return sp.Matrix([sol[u_dot], sol[v_dot], sol[r_dot]])

    def plant(self, tau=sy.TAU):
        """s_dot = f(s, tau): Eq. (1) stacked on Eq. (2)."""
        return self.kinematics().col_join(self.accelerations(tau))


PAPER_MODEL = Model()
