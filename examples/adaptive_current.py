"""Cartesian backstepping with an estimate of an unknown constant current.

The controller keeps an estimate V_c_hat = (Vh_x, Vh_y) of the current (two controller states) and
uses it where its model needs the current: alpha = R(psi)^T (-K eta_err - (Vh_x, Vh_y, 0)), with
alpha-dot taken along the kinematics at V_c = V_c_hat. With the estimation error
V_c - V_c_hat in V,

    V = |eta_err|^2 / 2 + lam z^T M z / 2 + |V_c - V_c_hat|^2 / (2 gamma),

the update law that cancels every term of V-dot in the estimation error is

    V_c_hat_dot = gamma ((x, y) + lam k1 (R(psi) M z)_xy),

and with the derived correction of M z_dot, V-dot = -k1 |p|^2 - k2 eps^2 - lam z^T K_z z along the
true closed loop, whatever the current (vdot-target-current_estimate). V-dot does not contain the
estimation error, so V is only non-increasing: the pose and z converge (LaSalle), the estimate need
not converge to V_c, and no projection is needed for the proof.

    python -m derivations.derive --spec examples/adaptive_current.py --out build/adaptive_current
"""
import sympy as sp
from unknown_current import (
    CHART,
    ERROR_DYNAMICS,
    ETA_ERR,
    GAINS,
    HEADING,
    K_ETA,
    MODEL,
    TARGET,
    TARGET_POINT,
    UNIT_WEIGHTS,
    M,
    Q,
    R,
    V_cx,
    V_cy,
    Z,
    k1,
    lam,
    x,
    y,
)

from derivations.spec import ControllerState, Gain, Law, Spec
from specs.yang import DEFAULTS

Vh_x, Vh_y = sp.symbols("Vh_x Vh_y", real=True)
gamma = sp.Symbol("gamma_c", positive=True)
ESTIMATE = sp.Matrix([Vh_x, Vh_y, 0])
RMZ = R * M * Z

ADAPTIVE = Law(
    name="current_estimate",
    source="Cartesian backstepping with an adaptive current estimate (Krstic, Kanellakopoulos, Kokotovic 1995)",
    description="backstepping with an estimate of the current and its Lyapunov update law",
    chart=CHART, coordinates=Q,
    alpha=R.T * (-K_ETA * ETA_ERR - ESTIMATE),
    lyapunov_kinematic=(ETA_ERR.T * ETA_ERR)[0] / 2 + ((V_cx - Vh_x)**2 + (V_cy - Vh_y)**2) / (2 * gamma),
    error_dynamics=ERROR_DYNAMICS, target=TARGET,
    gains=GAINS + (Gain(gamma, "1/s^2", "adaptation gain", default="0.5"),), inputs=(HEADING,),
    z_weight=lam * sp.eye(3), solve_correction=True, target_point=TARGET_POINT,
    states=(ControllerState(Vh_x, "m/s", "estimate of V_cx", initial="0"),
            ControllerState(Vh_y, "m/s", "estimate of V_cy", initial="0")),
    state_dynamics=sp.Matrix([gamma * (x + lam * k1 * RMZ[0]), gamma * (y + lam * k1 * RMZ[1])]),
    estimates={V_cx: Vh_x, V_cy: Vh_y},
    unit_weights=UNIT_WEIGHTS)

SPEC = Spec(name="adaptive_current", model=MODEL, laws=(ADAPTIVE,), c_prefix="adaptive_current_",
            description="Backstepping with an adaptive estimate of a current the controller does not know "
                        "(examples/adaptive_current.py).",
            defaults=str(DEFAULTS))
