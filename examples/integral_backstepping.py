"""Cartesian backstepping with integral action on the position error, against a constant current the
controller does not know (the model is examples/unknown_current's).

Three laws, each derived and decided along the true closed loop with V_cx, V_cy as symbols:
- integral_action: the integral xi = int (x, y) dt (two controller states, m s) enters alpha as
  -k_i xi, and the controller's kinematics take the current to be k_i xi (its integral action is
  an estimate of the current, Law.estimates). With |V_c - k_i xi|^2 / (2 k_i) in V, the integrator
  that makes V-dot free of the current is xi_dot = (x, y) + lam k1 (R(psi) M z)_xy: the position error
  plus a velocity-error term the proof derives. Proved: V-dot = -k1 |p|^2 - k2 eps^2 - lam z^T K_z z.
  It holds position in the current with zero steady error.
- textbook_integral: the textbook integrator xi_dot = (x, y) alone. vdot-target fails: V-dot keeps
  the cross term of the estimation error with the velocity error z, whose residual PROOFS.md shows.
- without_integral: the Cartesian baseline (no integrator, current believed 0). vdot-target fails with a
  part free of z, (x, y) . V_c: the steady offset |V_c| / k1 of the position.

    python -m derivations.derive --spec examples/integral_backstepping.py --out build/integral_backstepping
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

xi_x, xi_y = sp.symbols("xi_x xi_y", real=True)
k_i = sp.Symbol("k_i", positive=True)
XI = sp.Matrix([xi_x, xi_y, 0])
RMZ = R * M * Z
STATES = (ControllerState(xi_x, "m s", "integral of x", initial="0"),
          ControllerState(xi_y, "m s", "integral of y", initial="0"))
V1 = (ETA_ERR.T * ETA_ERR)[0] / 2
V1_INTEGRAL = V1 + ((V_cx - k_i * xi_x)**2 + (V_cy - k_i * xi_y)**2) / (2 * k_i)
I_GAINS = GAINS + (Gain(k_i, "1/s^2", "integral gain", default="0.25"),)


def _law(name, description, alpha, lyapunov_kinematic, gains, **extra):
    return Law(name=name, source="Cartesian backstepping with integral action (examples/integral_backstepping.py)",
               description=description, chart=CHART, coordinates=Q, alpha=alpha,
               lyapunov_kinematic=lyapunov_kinematic, error_dynamics=ERROR_DYNAMICS, target=TARGET, gains=gains,
               inputs=(HEADING,), z_weight=lam * sp.eye(3), solve_correction=True, target_point=TARGET_POINT,
               unit_weights=UNIT_WEIGHTS, **extra)


INTEGRAL = _law("integral_action",
                "integral action on the position error, with the velocity-error term the proof needs",
                R.T * (-K_ETA * ETA_ERR - k_i * XI), V1_INTEGRAL, I_GAINS, states=STATES,
                state_dynamics=sp.Matrix([x + lam * k1 * RMZ[0], y + lam * k1 * RMZ[1]]),
                estimates={V_cx: k_i * xi_x, V_cy: k_i * xi_y})
PLAIN_INTEGRAL = _law("textbook_integral", "the textbook integrator of the position error alone",
                      R.T * (-K_ETA * ETA_ERR - k_i * XI), V1_INTEGRAL, I_GAINS, states=STATES,
                      state_dynamics=sp.Matrix([x, y]), estimates={V_cx: k_i * xi_x, V_cy: k_i * xi_y})
NO_INTEGRAL = _law("without_integral", "the Cartesian baseline without integral action", R.T * (-K_ETA * ETA_ERR), V1,
                   GAINS)

SPEC = Spec(name="integral_backstepping", model=MODEL, laws=(INTEGRAL, PLAIN_INTEGRAL, NO_INTEGRAL),
            c_prefix="integral_",
            description="Cartesian backstepping with integral action against a current the controller does not know "
                        "(examples/integral_backstepping.py).",
            defaults=str(DEFAULTS))
