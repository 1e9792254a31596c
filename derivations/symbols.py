"""Every symbol of the derivation, in the vector orders of DESIGN.md."""
import sympy as sp

# Cartesian pose and body velocities, Eq. (1): s = (x, y, psi, u, v, r)
x, y, psi = sp.symbols("x y psi", real=True)
u, v, r = sp.symbols("u v r", real=True)
# Polar coordinates, Eq. (3): e > 0 is the distance to the target
e = sp.Symbol("e", positive=True)
theta, phi = sp.symbols("theta phi", real=True)
# Backstepping errors z = nu - alpha (proof of Theorem 2)
z_u, z_v, z_r = sp.symbols("z_u z_v z_r", real=True)
# Model parameters of Eq. (2); m_uv = m_u - m_v is derived, never an input
m_u, m_v, m_r = sp.symbols("m_u m_v m_r", positive=True)
d_u, d_v, d_r = sp.symbols("d_u d_v d_r", positive=True)
m_uv = m_u - m_v
# Gains; the paper requires every one of them > 0
k1, k2, k3, k4, k5 = sp.symbols("k1 k2 k3 k4 k5", positive=True)
# Inputs of Eq. (2)
tau_u, tau_v, tau_r = sp.symbols("tau_u tau_v tau_r", real=True)
# Desired heading of the Cartesian baseline, and its wrapped heading error wrap(psi - psi_d)
psi_d = sp.Symbol("psi_d", real=True)
eps = sp.Symbol("epsilon_psi", real=True)
# Side-slip and the angle alpha of Figure 2, used by Eq. (4)
beta, alpha_fig = sp.symbols("beta alpha", real=True)

S = (x, y, psi, u, v, r)
NU = (u, v, r)
XI = (e, phi, u, v, r)
Z = (z_u, z_v, z_r)
P = (m_u, m_v, m_r, d_u, d_v, d_r)
K = (k1, k2, k3, k4, k5)
TAU = (tau_u, tau_v, tau_r)
GAINS = frozenset(K)
M = sp.diag(m_u, m_v, m_r)
