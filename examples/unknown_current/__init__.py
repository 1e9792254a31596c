"""The paper's vehicle in a constant ocean current the controller does not know, shared by
integral_backstepping.py and adaptive_current.py (a sibling package the specs import: a
folder, so that every examples/*.py is a spec).

Model (as examples/current.py): nu = (u, v, r) is the velocity through the water and the ground
velocity adds the current, x_dot = u cos(psi) - v sin(psi) + V_cx, y_dot = u sin(psi) + v cos(psi) + V_cy,
with the dynamics of Eq. (2) in the relative velocity (the irrotational constant current of Fossen
2011 Sec. 8.3). V_cx and V_cy are declared unknown (Param(..., known=False)): the plant runs at their
values, no law may read them (obligation known-only-<law>), and V-dot is decided with them as symbols.

Also the Cartesian chart and the pieces the laws share: the heading error eps = wrap(psi - psi_d), the
explicit weight lam of the velocity errors in V (V = V1 + lam z^T M z / 2, every term in m^2), and
the rotation R(psi).
"""
import sympy as sp

from derivations.spec import Coordinate, Gain, Input, Param, Wrap, chart
from specs.yang import make_model

PAPER_MODEL = make_model()
x, y, psi, u, v, r = PAPER_MODEL.s
V_cx, V_cy = sp.symbols("V_cx V_cy", real=True)


def in_unknown_current(base, name, source, defaults=("0", "0")):
    """`base` (kinematics R(psi) nu) with eta_dot = R(psi) nu + (V_cx, V_cy, 0), V_cx and V_cy two
    parameters the controller does not know (their defaults: the ideal plant's current)."""
    return base.__class__(
        name=name, source=source, pose=base.pose, velocities=base.velocities, forces=base.forces,
        parameters=base.parameters + (
            Param(V_cx, "m/s", "current, inertial x (unknown to the controller)", default=defaults[0], known=False),
            Param(V_cy, "m/s", "current, inertial y (unknown to the controller)", default=defaults[1], known=False)),
        kinematics=base.kinematics + sp.Matrix([V_cx, V_cy, 0]),
        mass=base.mass, coriolis=base.coriolis, damping=base.damping)


MODEL = in_unknown_current(PAPER_MODEL, "yang-auv-in-unknown-current",
                           "Eq. (1) plus a constant current the controller does not know, Eq. (2)", ("0.2", "-0.1"))
z_u, z_v, z_r = MODEL.z
psi_d = sp.Symbol("psi_d", real=True)
eps = sp.Symbol("epsilon_psi", real=True)
CHART = chart("cartesian", {Coordinate(x, "m"): x, Coordinate(y, "m"): y, Coordinate(psi, "rad"): psi,
                            Coordinate(eps, "rad", "wrap(psi - psi_d)"): Wrap(psi - psi_d)})
Q = (x, y, psi, eps)
HEADING = Input(psi_d, "rad", "desired heading", default="0", bound="1e6", bound_single="1e3")
TARGET_POINT = {x: 0, y: 0, eps: 0}

k1, k2, k3, k4, k5 = sp.symbols("k1 k2 k3 k4 k5", positive=True)
lam = sp.Symbol("lambda_z", positive=True)
GAINS = (Gain(k1, "1/s", default="1"), Gain(k2, "1/s", default="1"), Gain(k3, "kg/s", default="3"),
         Gain(k4, "kg/s", default="2"), Gain(k5, "kg m^2/s", default="1"),
         Gain(lam, "s^2/kg", "weight of the velocity errors in V (V in m^2)", default="1"))
# eps^2 (rad^2) adds to x^2 + y^2 (m^2) in V1: an implicit 1 m^2/rad^2
UNIT_WEIGHTS = ("1/m^2",)

c, s = sp.cos(psi), sp.sin(psi)
R = sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])     # J(psi) of Eq. (1): body to inertial
ETA_ERR = sp.Matrix([x, y, eps])
K_ETA = sp.diag(k1, k1, k2)
Z = sp.Matrix(MODEL.z)
K_Z = sp.diag(k3, k4, k5)
M = sp.Matrix(MODEL.mass)
ERROR_DYNAMICS = -K_Z * Z
TARGET = -(ETA_ERR.T * K_ETA * ETA_ERR)[0] - lam * (Z.T * K_Z * Z)[0]
