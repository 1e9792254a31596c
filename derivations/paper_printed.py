"""The paper's printed expressions, typed in once, here, and used only to be compared with
what the derivations compute. Nothing downstream of a verdict reads this module."""
import sympy as sp

from .symbols import e, phi, u, v, r, z_u, z_v, z_r, k1, k2, k3, k4, k5
from .symbols import m_u, m_v, m_r, d_u, d_v, d_r, m_uv

# Eq. (5)
EQ5 = sp.Matrix([-u * sp.cos(phi) + v * sp.sin(phi),
                 (u * sp.sin(phi) + v * sp.cos(phi)) / e + r])
# Eq. (7): Eq. (5) under Eq. (6)
EQ7 = sp.Matrix([-k1 * e, r])
# Section 3.1: V1-dot under Eq. (8)
V1_DOT = -k2 * phi**2
# Theorem 2: the printed alpha-dot
ALPHA_DOT = sp.Matrix([-k1 * u - k1 * e * r * sp.sin(phi),
                       -k1 * v - k1 * e * r * sp.cos(phi),
                       -k2 * ((u * sp.sin(phi) + v * sp.cos(phi)) / e + r)])
# Theorem 2 proof: the error variables
_alpha = sp.Matrix([k1 * e * sp.cos(phi), -k1 * e * sp.sin(phi), -k2 * phi])
_zu, _zv, _zr = sp.Matrix([u, v, r]) - _alpha
# Eq. (9)
EQ9 = sp.Matrix([
    m_u * ALPHA_DOT[0] - k3 * _zu - m_v * v * r + d_u * u,
    m_v * ALPHA_DOT[1] - k4 * _zv + m_u * u * r + d_v * v,
    m_r * ALPHA_DOT[2] - k5 * _zr - phi - m_uv * u * v + d_r * r,
])
# Eq. (10)
EQ10 = sp.Matrix([-k3 * z_u, -k4 * z_v, -phi - k5 * z_r])
# Theorem 2 proof: the claimed V2-dot
V2_DOT = -k2 * phi**2 - k3 * z_u**2 - k4 * z_v**2 - k5 * z_r**2
# Section 4: the printed m_uv
SEC4_MUV = sp.Rational("-0.7628")
