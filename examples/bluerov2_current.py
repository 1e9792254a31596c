"""The BlueROV2 Heavy (specs/bluerov2.py's model) in a constant ocean current it does not know, with three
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

los_observer: the observer's translation, with the heading along the line of sight far from the
target and psi_d near it (a polar-far law without the polar chart's 1/e). The heading asked is
psi_d + delta_h, delta_h a controller state turning toward the angle of
h(p) = (p . d) p / rho_h^2 + kappa_h d (d the final heading's direction):

    delta_h_dot = k_h (h_2 cos delta_h - h_1 sin delta_h),   alpha_r = -k2 eta + delta_h_dot,
    eta = wrap(eps - delta_h),   V = |p|^2/2 + eta^2/2 + (the observer's terms),

so V-dot is the observer's with eta^2 for eps^2 (Wrap differentiates as its argument). eta, the
error to the heading asked, lies in (-pi, pi]: the vehicle turns the short way to psi_d + delta_h,
and V is continuous (eta^2 is pi^2 on both sides of the one jump of eta). h . d > 0 everywhere: h has no zero,
and no smooth schedule can follow the directed line of sight all round the target and end at psi_d
(the winding numbers differ), so h follows its axis: the vehicle faces the target, or backs toward
it when the target lies behind the final heading. No switch, so no chattering to rule out. h is
polynomial, so delta_h's rate grows as |p|^2 / rho_h^2 far away (up to 4.5 rad/s at 10 m with the
defaults k_h = 0.1 1/s, rho_h = 1.5 m, kappa_h = 1, for the moments delta_h is off h's angle) and is
k_h kappa_h near the target: with the normalised h(p) = (p . d) p / (|p|^2 + rho_h^2) + kappa_h d the
BlueROV2's derivation stayed in canonical() (the rational terms under |alpha_r| of the damping at
alpha) for more than 25 minutes.

The shipped gains of each law are the tuner's (docs/tune.md): current_observer's in
examples/bluerov2_current_observer.toml, los_observer's in examples/bluerov2_los_observer.toml and
linear_integral's in examples/bluerov2_linear_integral.toml; the defaults below are where the tuner
started.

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
    psi_d,
    x,
    y,
)

from derivations.damping import at_virtual_control
from derivations.spec import ControllerState, Gain, Law, Spec, Wrap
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
kappa_h = sp.Symbol("kappa_h", positive=True)
rho_h = sp.Symbol("rho_h", positive=True)
k_h = sp.Symbol("k_h", positive=True)
DELTA = sp.Symbol("delta_h", real=True)        # los_observer's heading reference, from psi_d


def los_heading_direction():
    """(h_1, h_2), los_observer's heading direction in the frame of the final heading d = (cos psi_d, sin psi_d):

        h(p) = (p . d) p / rho_h^2 + kappa_h d,   angle atan(a b / (a^2 + kappa_h rho_h^2)), a = p . d, b = p . d_perp.

    h . d = (p . d)^2 / rho_h^2 + kappa_h > 0 everywhere, so h never vanishes and its angle lies in
    (-pi/2, pi/2): beyond about rho_h sqrt(kappa_h) from the target it lies along the line of sight,
    the end of it nearer the final heading (the vehicle faces the target, or backs toward it), and
    within it, the final heading d. A heading field equal to the directed line of sight on a large
    circle and to psi_d at the target must vanish somewhere (winding number 1 on the circle, 0 near
    the target): the undirected axis is what a smooth schedule can follow."""
    a = x * sp.cos(psi_d) + y * sp.sin(psi_d)
    b = -x * sp.sin(psi_d) + y * sp.cos(psi_d)
    return a**2 / rho_h**2 + kappa_h, a * b / rho_h**2


def alpha_of(estimate):
    """R(psi)^T (-k1 p - estimate, -k2 eps): the body velocities that ask the world velocity -k1 p
    and cancel the estimated current."""
    return R.T * sp.Matrix([-k1 * x - estimate[0], -k1 * y - estimate[1], -k2 * eps])


def current_laws(model, speed_bound=False, los_heading=False):
    """(current_observer, linear_integral, ...) on `model`: a model whose kinematics are
    R(psi) nu + (V_cx, V_cy, 0), pose (x, y, psi), V_cx and V_cy unknown (this file's MODEL, or
    examples/unknown_current's paper vehicle: examples/yang_current.py). speed_bound: and
    bounded_observer, the observer with the ground speed asked bounded by k1 ell. los_heading: and
    los_observer, the observer whose heading follows the line of sight far from the target."""
    z = sp.Matrix(model.z)
    mass = sp.Matrix(model.mass)

    def law(name, description, alpha, lyapunov_kinematic, target, gains, states, state_dynamics, estimate,
            heading_error=eps):
        # the damping cancelled at alpha: the water's own damping works for the law under mismatch
        damping = at_virtual_control(model, alpha, lam)
        return Law(name=name, source="Cartesian backstepping with a current estimate (examples/bluerov2_current.py)",
                   description=description, chart=CHART, coordinates=Q, alpha=alpha,
                   lyapunov_kinematic=lyapunov_kinematic, error_dynamics=-K_Z * z + damping.m_z_dot,
                   target=target - k2 * heading_error**2 - lam * (z.T * K_Z * z)[0] + damping.v_dot,
                   gains=GAINS + gains,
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

    def observer(name, description, alpha, v1_position, gradient, target_position, extra_gains=(),
                 heading_error=eps, extra_states=(), extra_dynamics=()):
        return law(
            name, description, alpha,
            v1_position + heading_error**2 / 2 + rho_c * (ev.T * ev)[0] / 2 + L_2 * rho_c * (ep.T * ep)[0] / 2,
            # each residual's square kept whole: expanded, (x - ph_x)^2 is no sum of squares
            target_position - L_2 * L_o * rho_c * (x - PH[0])**2 - L_2 * L_o * rho_c * (y - PH[1])**2,
            (Gain(L_o, "1/s", "observer gain on the ground-track residual", default="1"),
             Gain(L_2, "1/s^2", "current estimate's gain on the residual", default="0.25"),
             Gain(rho_c, "s^2", "weight of the estimate's error in V (1 / the adaptation gain)", default="100"),
             *extra_gains),
            (ControllerState(PH[0], "m", "observer's x, from the measured start", initial="x"),
             ControllerState(PH[1], "m", "observer's y, from the measured start", initial="y"),
             ControllerState(VH[0], "m/s", "estimate of V_cx", initial="0"),
             ControllerState(VH[1], "m/s", "estimate of V_cy", initial="0"), *extra_states),
            sp.Matrix([*(nu_world + sp.Matrix(VH) + L_o * ep), *(L_2 * ep + estimate_rate(alpha, gradient) / rho_c),
                       *extra_dynamics]),
            VH, heading_error)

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

    if los_heading:
        # the heading reference psi_d + delta_h, delta_h a controller state turning toward h's angle
        # (which lies in (-pi/2, pi/2), as delta_h does from 0: at +-pi/2 its rate points inward);
        # alpha_r feeds its rate forward, so V1 = |p|^2/2 + (eps - delta_h)^2/2 + ... loses no term
        h1, h2 = los_heading_direction()
        # k_h |h| sin(angle(h) - delta_h): |h| grows as |p|^2 / rho_h^2 (polynomial, so that the
        # BlueROV2's derivation stays in minutes)
        delta_rate = k_h * (h2 * sp.cos(DELTA) - h1 * sp.sin(DELTA))
        eta = Wrap(eps - DELTA)       # the error to the heading asked, in (-pi, pi]: the short way round
        los = R.T * sp.Matrix([-k1 * x - VH[0], -k1 * y - VH[1], -k2 * eta + delta_rate])
        laws.append(observer(
            "los_observer",
            "the current observer with its heading along the line of sight far from the target, psi_d near it",
            los, (x**2 + y**2) / 2, P, -k1 * (x**2 + y**2),
            (Gain(kappa_h, "1", "weight of the final heading in the heading direction h", default="1"),
             Gain(rho_h, "m", "scale of the distance within which the final heading takes over", default="1.5"),
             Gain(k_h, "1/s", "rate of the heading reference per unit |h|", default="0.1")),
            heading_error=eta,
            extra_states=(ControllerState(DELTA, "rad", "heading reference, from psi_d", initial="0"),),
            extra_dynamics=(delta_rate,)))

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


OBSERVER, LINEAR_INTEGRAL, LOS_OBSERVER = current_laws(MODEL, los_heading=True)

SPEC = Spec(name="bluerov2_current", model=MODEL, laws=(OBSERVER, LINEAR_INTEGRAL, LOS_OBSERVER),
            c_prefix="bluerov2_current_",
            description="The BlueROV2 Heavy in a current it does not know, with backstepping laws that estimate it "
                        "(examples/bluerov2_current.py).",
            defaults=str(bluerov2.DEFAULTS))
