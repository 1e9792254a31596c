"""The paper's equations typed from the paper, for the runtime tests: nothing here comes from the package.

Eq. (1) kinematics, Eq. (2) dynamics (with m_uv = m_u - m_v), Eq. (3) polar coordinates with
phi = psi - theta wrapped to (-pi, pi], Eq. (9) forces and torque with the printed alpha-dot,
V2 = phi^2/2 + z^T M z/2 of Theorem 2.
"""
import math

import numpy as np
from scipy.integrate import solve_ivp


def polar(x, y, psi):
    """Eq. (3): x = -e cos(theta), y = -e sin(theta); phi = psi - theta in (-pi, pi]."""
    e = math.hypot(x, y)
    theta = math.atan2(-y, -x)
    phi = math.remainder(psi - theta, 2 * math.pi)
    return e, theta, phi


def errors(e, phi, u, v, r, k):
    k1, k2 = k[0], k[1]
    return u - k1 * e * math.cos(phi), v + k1 * e * math.sin(phi), r + k2 * phi


def tau_eq9(e, phi, u, v, r, p, k):
    """Eq. (9) as printed."""
    m_u, m_v, m_r, d_u, d_v, d_r = p
    k1, k2, k3, k4, k5 = k
    m_uv = m_u - m_v
    z_u, z_v, z_r = errors(e, phi, u, v, r, k)
    ad_u = -k1 * u - k1 * e * r * math.sin(phi)
    ad_v = -k1 * v - k1 * e * r * math.cos(phi)
    ad_r = -k2 * ((u * math.sin(phi) + v * math.cos(phi)) / e + r)
    return (m_u * ad_u - k3 * z_u - m_v * v * r + d_u * u,
            m_v * ad_v - k4 * z_v + m_u * u * r + d_v * v,
            m_r * ad_r - k5 * z_r - phi - m_uv * u * v + d_r * r)


def v2_paper(e, phi, u, v, r, p, k):
    """Theorem 2: V2 = phi^2/2 + (m_u z_u^2 + m_v z_v^2 + m_r z_r^2)/2."""
    z_u, z_v, z_r = errors(e, phi, u, v, r, k)
    return 0.5 * phi ** 2 + 0.5 * (p[0] * z_u ** 2 + p[1] * z_v ** 2 + p[2] * z_r ** 2)


def rhs(s, tau, p):
    """Eq. (1) and Eq. (2) solved for the accelerations."""
    x, y, psi, u, v, r = s
    m_u, m_v, m_r, d_u, d_v, d_r = p
    t_u, t_v, t_r = tau
    return [u * math.cos(psi) - v * math.sin(psi),
            u * math.sin(psi) + v * math.cos(psi),
            r,
            (t_u + m_v * v * r - d_u * u) / m_u,
            (t_v - m_u * u * r - d_v * v) / m_v,
            (t_r + (m_u - m_v) * u * v - d_r * r) / m_r]


def closed_loop_paper(t, s, p, k):
    e, _, phi = polar(s[0], s[1], s[2])
    return rhs(s, tau_eq9(e, phi, s[3], s[4], s[5], p, k), p)


def integrate_paper(s0, p, k, t_eval, e_stop, t_final, rtol=1e-12, atol=1e-15):
    """scipy's DOP853 on the paper's closed loop from 0 to t_final, stopping at e = e_stop."""
    def arrive(t, s, p, k):
        return math.hypot(s[0], s[1]) - e_stop
    arrive.terminal = True
    arrive.direction = -1
    sol = solve_ivp(closed_loop_paper, (0, t_final), s0, method="DOP853", t_eval=t_eval, args=(p, k),
                    rtol=rtol, atol=atol, events=arrive, dense_output=False)
    assert sol.status in (0, 1), sol.message
    t_arr = float(sol.t_events[0][0]) if sol.t_events[0].size else None
    return sol.t, np.array(sol.y), t_arr
