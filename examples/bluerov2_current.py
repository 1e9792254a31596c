"""The BlueROV2 Heavy (specs/bluerov2.py's model) in a constant ocean current it does not know, with two
Cartesian backstepping laws that estimate the current: the laws meant for the vehicle, judged beside
the tuned PID of examples/pid_bluerov2.py on the same truth plant and draws.

Model: nu = (u, v, r) is the velocity through the water, the ground velocity adds the current,

    eta_dot = R(psi) nu + (V_cx, V_cy, 0),   M nu_dot + C(nu) nu + D(nu) nu = tau     (Eq. 1-2 with a current)

the irrotational constant current of Fossen 2011 Sec. 8.3 (Property 8.1), V_cx, V_cy declared unknown
(no law may read them: obligation known-only-<law>). The controller measures the pose over ground
and the velocity through the water (a DVL's water track), as the truth plant feeds it for this model.

current_observer (p = (x, y); controller states: an observer's position p_hat, m, and the current
estimate V_hat, m/s):

    alpha = R(psi)^T (-k1 p - V_hat, -k2 eps)                 the world velocity asked, minus the estimate
    p_hat_dot = R(psi) nu + V_hat + L_o (p - p_hat)           the observer of the ground track
    V_hat_dot = L_2 (p - p_hat) + g / rho_c,   g = p - lam (d alpha / dp)^T M z
    V = |p|^2/2 + eps^2/2 + rho_c |V_c - V_hat|^2/2 + L_2 rho_c |p - p_hat|^2/2 + lam z^T M z/2

- The estimate is driven by the residual of the ground track against the water track, so it
  converges to the current wherever the vehicle is: no windup during a long approach, the failure
  of integral action on the position (linear_integral below).
- g / rho_c cancels V-dot's terms in V_c - V_hat (the true p_dot carries V_c, the controller's
  alpha-dot carries V_hat), and the weight L_2 rho_c of the observer's residual cancels its cross
  term with the estimate's error.
- The damping is cancelled at alpha, not at nu (derivations/damping.py): tau carries D(alpha) alpha
  and M z_dot keeps -(D(nu) nu - D(alpha) alpha), so where the water damps less than the model the
  loop still damps. Cancelled at nu, a sway damping 16 % low left +0.16 d_vv |v| v in the loop, which
  beat k4 z_v above 1.4 m/s: 2 % of make campaign's mismatch draws ran away to v = 1e13 m/s.
- With the derived correction of M z_dot:
  V-dot = -k1 |p|^2 - k2 eps^2 - lam z^T K_z z - L_2 L_o rho_c |p - p_hat|^2
          - lam sum_i (d_i z_i^2 + d_qi (|nu_i| + |alpha_i|)/2 (z_i^2 + (|nu_i| - |alpha_i|)^2))
  along the true closed loop, whatever the current (vdot-target-current_observer). V-dot has no
  term in V_c - V_hat: p, eps, z and the residual converge (LaSalle); at rest at the target
  V_hat = V_c.
- p_hat starts at the vehicle's measured start (ControllerState initial="x"), so the residual
  starts at 0 (the truth plant takes the start without its noise: 1 cm of it would change nothing).

linear_integral: the same alpha with k_i xi for V_hat and xi_dot = p - lam (d alpha/dp)^T M z (the
integral action of examples/integral_backstepping.py on this vehicle); proved the same way, but its
estimate integrates the position error during the approach and overshoots.

The shipped gains of current_observer are the tuner's (examples/bluerov2_current_observer.toml,
docs/tune.md); the defaults below are where the tuner started.

    python -m derivations.derive --spec examples/bluerov2_current.py --out build/bluerov2_current
"""
import sympy as sp
from unknown_current import (
    CHART,
    HEADING,
    K_Z,
    Q,
    R,
    V_cx,
    V_cy,
    eps,
    in_unknown_current,
    k1,
    k2,
    k3,
    k4,
    k5,
    lam,
    x,
    y,
)

from derivations.damping import at_virtual_control
from derivations.spec import ControllerState, Gain, Law, Spec
from specs import bluerov2

BASE = bluerov2.MODEL
MODEL = in_unknown_current(BASE, "bluerov2-heavy-in-unknown-current",
                           BASE.source + ", plus a constant current the controller does not know (Fossen Sec. 8.3)")

# the chart (x, y, psi, eps = wrap(psi - psi_d)), the desired heading, R(psi) and the gains' symbols are
# examples/unknown_current's; the gains' defaults here are the tuner's start (the TOML's [gains] first)
GAINS = (Gain(k1, "1/s", "position rate"), Gain(k2, "1/s", "heading rate"),
         Gain(k3, "kg/s", "surge velocity-error gain"), Gain(k4, "kg/s", "sway velocity-error gain"),
         Gain(k5, "kg m^2/s", "yaw velocity-error gain"),
         Gain(lam, "s^2/kg", "weight of the velocity errors in V (V in m^2)", default="0.05"))
P = sp.Matrix([x, y])


L_o, L_2, rho_c = sp.symbols("L_o L_2 rho_c", positive=True)
PH = sp.symbols("ph_x ph_y", real=True)        # the observer's position
VH = sp.symbols("Vh_x Vh_y", real=True)        # the current estimate
k_i = sp.Symbol("k_i", positive=True)
ell = sp.Symbol("ell", positive=True)
XI = sp.symbols("xi_x xi_y", real=True)


def alpha_of(estimate):
    """R(psi)^T (-k1 p - estimate, -k2 eps): the body velocities that ask the world velocity -k1 p
    and cancel the estimated current."""
    return R.T * sp.Matrix([-k1 * x - estimate[0], -k1 * y - estimate[1], -k2 * eps])


def current_laws(model, speed_bound=False):
    """(current_observer, linear_integral) on `model`: a model whose kinematics are
    R(psi) nu + (V_cx, V_cy, 0), pose (x, y, psi), V_cx and V_cy unknown (this file's MODEL, or
    examples/unknown_current's paper vehicle: examples/yang_current.py). speed_bound: and
    bounded_observer, the observer with the ground speed asked bounded by k1 ell."""
    z = sp.Matrix(model.z)
    mass = sp.Matrix(model.mass)

    def law(name, description, alpha, lyapunov_kinematic, target, gains, states, state_dynamics, estimate):
        # the damping cancelled at alpha: the water's own damping works for the law under mismatch
        damping = at_virtual_control(model, alpha, lam)
        return Law(name=name, source="Cartesian backstepping with a current estimate (examples/bluerov2_current.py)",
                   description=description, chart=CHART, coordinates=Q, alpha=alpha,
                   lyapunov_kinematic=lyapunov_kinematic, error_dynamics=-K_Z * z + damping.m_z_dot,
                   target=target - k2 * eps**2 - lam * (z.T * K_Z * z)[0] + damping.v_dot, gains=GAINS + gains,
                   z_weight=lam * sp.eye(3), solve_correction=True, inputs=(HEADING,),
                   target_point={x: 0, y: 0, eps: 0}, states=states, state_dynamics=state_dynamics,
                   estimates={V_cx: estimate[0], V_cy: estimate[1]},
                   unit_weights=("1/m^2",))   # eps^2 (rad^2) adds to |p|^2 (m^2) in V1: an implicit 1 m^2/rad^2

    def estimate_rate(alpha, gradient=P):
        """g = dV1/dp - lam (d alpha/dp)^T M z: V-dot's coefficient of V_c minus the estimate (V1's
        position part |p|^2/2 unless its gradient is given)."""
        return gradient - lam * alpha.jacobian(P).T * mass * z

    ep = P - sp.Matrix(PH)
    ev = sp.Matrix([V_cx - VH[0], V_cy - VH[1]])
    nu_world = (R * sp.Matrix(model.nu))[:2, 0]   # R(psi) nu: the velocity through the water, inertial

    def observer(name, description, alpha, v1_position, gradient, target_position, extra_gains=()):
        return law(
            name, description, alpha,
            v1_position + eps**2 / 2 + rho_c * (ev.T * ev)[0] / 2 + L_2 * rho_c * (ep.T * ep)[0] / 2,
            # each residual's square kept whole: expanded, (x - ph_x)^2 is no sum of squares
            target_position - L_2 * L_o * rho_c * (x - PH[0])**2 - L_2 * L_o * rho_c * (y - PH[1])**2,
            (Gain(L_o, "1/s", "observer gain on the ground-track residual", default="1"),
             Gain(L_2, "1/s^2", "current estimate's gain on the residual", default="0.25"),
             Gain(rho_c, "s^2", "weight of the estimate's error in V (1 / the adaptation gain)", default="100"),
             *extra_gains),
            (ControllerState(PH[0], "m", "observer's x, from the measured start", initial="x"),
             ControllerState(PH[1], "m", "observer's y, from the measured start", initial="y"),
             ControllerState(VH[0], "m/s", "estimate of V_cx", initial="0"),
             ControllerState(VH[1], "m/s", "estimate of V_cy", initial="0")),
            sp.Matrix([*(nu_world + sp.Matrix(VH) + L_o * ep), *(L_2 * ep + estimate_rate(alpha, gradient) / rho_c)]),
            VH)

    laws = [observer(
        "current_observer",
        "linear virtual controls, the current estimated from the ground track against the water track",
        alpha_of(VH), (x**2 + y**2) / 2, P, -k1 * (x**2 + y**2))]
    if speed_bound:
        # alpha's position part -k1 p / s, s = sqrt(1 + |p|^2/ell^2): at most k1 ell, for V1 = ell^2 (s - 1)
        s = sp.sqrt(1 + (x**2 + y**2) / ell**2)
        weight = 1 / (1 + (x**2 + y**2) / ell**2)
        bounded = R.T * sp.Matrix([-k1 * x / s - VH[0], -k1 * y / s - VH[1], -k2 * eps])
        laws.append(observer(
            "bounded_observer",
            "the current observer with the ground speed asked bounded by k1 ell (far starts under sampling)",
            bounded, ell**2 * (s - 1), P / s, -k1 * weight * x**2 - k1 * weight * y**2,
            (Gain(ell, "m", "distance beyond which the speed asked saturates at k1 ell", default="20"),)))

    # linear_integral
    int_alpha = alpha_of((k_i * XI[0], k_i * XI[1]))
    int_ev = sp.Matrix([V_cx - k_i * XI[0], V_cy - k_i * XI[1]])
    integral = law(
        "linear_integral", "linear virtual controls, integral action on the position as the current estimate",
        int_alpha, (x**2 + y**2 + eps**2) / 2 + (int_ev.T * int_ev)[0] / (2 * k_i), -k1 * (x**2 + y**2),
        (Gain(k_i, "1/s^2", "integral gain: k_i xi is the current estimate", default="0.05"),),
        tuple(ControllerState(sym, "m s", f"integral of {axis}, k_i times it the {axis} current estimate",
                              initial="0") for sym, axis in zip(XI, ("x", "y"), strict=True)),
        estimate_rate(int_alpha), (k_i * XI[0], k_i * XI[1]))
    return (laws[0], integral, *laws[1:])


OBSERVER, LINEAR_INTEGRAL = current_laws(MODEL)

SPEC = Spec(name="bluerov2_current", model=MODEL, laws=(OBSERVER, LINEAR_INTEGRAL), c_prefix="bluerov2_current_",
            description="The BlueROV2 Heavy in a current it does not know, with backstepping laws that estimate it "
                        "(examples/bluerov2_current.py).",
            defaults=str(bluerov2.DEFAULTS))
