"""A PID / dynamic-positioning controller with anti-windup, written as an explicit law:
the baseline every law of this project is compared against, as a law of the spec, not a script
beside it. This file holds it on the paper's vehicle; pid_bluerov2.py on the BlueROV2 Heavy.

The controller, in the body frame, for the pose error eta_err = (x, y, eps), eps = wrap(psi - psi_d):

    v   = -K_p R(psi)^T eta_err - K_d nu - K_i R(psi)^T xi      (the unsaturated demand)
    tau = sat(v),  sat_j(v_j) = (|v_j + T_j| - |v_j - T_j|) / 2  (the thruster box T, known to it)
    xi_dot = eta_err - k_aw R(psi) K_p^-1 (v - sat(v))            (integral with back-calculation)

xi (three controller states: m s, m s, rad s) integrates the pose error in the inertial frame, so a
constant current is met by a constant xi. The anti-windup is back-calculation (tracking; Astrom and
Hagglund, Advanced PID Control, 2006, Sec. 3.5): while the demand is saturated, the integrator is
driven back until v leaves the box at the rate k_aw K_i / K_p. Clamping (conditional integration)
switches the integrator off discontinuously, which the exact procedure (Abs, no step functions)
cannot state; back-calculation's rate is a continuous function of the state, and for k_aw = 1 it
is the standard choice T_t = K_p / K_i.

Gains by pole placement on the nominal model, each axis a triple pole at -omega_j of
M_j s^3 + (K_d + d_j) s^2 + K_p s + K_i: K_p = 3 omega^2 M_j, K_d = 3 omega M_j - d_j,
K_i = omega^3 M_j (d_j the linear damping). No Lyapunov candidate is given: the obligations are
what the controller reads, tau = 0 and xi at rest at the target, and linear-stable-pid (the loop's
eigenvalues at the defaults, by Routh-Hurwitz).

    python -m derivations.derive --spec examples/pid.py --out build/pid
"""
import sympy as sp

from derivations.section4 import read_defaults
from derivations.spec import ControllerState, Coordinate, Gain, Input, Law, Spec, Wrap, chart
from specs.yang import DEFAULTS, make_model

_AXES = ("u", "v", "r")


def sat(v, limit):
    """v clipped to [-limit, limit], written with Abs (what the exact procedure decides)."""
    return (sp.Abs(v + limit) - sp.Abs(v - limit)) / 2


def pole_placement(mass, damping, omega):
    """(K_p, K_d, K_i) of one axis with a triple pole at -omega: exact, from the nominal mass and
    linear damping."""
    return 3 * omega**2 * mass, 3 * omega * mass - damping, omega**3 * mass


def pid_law(model, axes, box, name="pid", source="PID / DP with back-calculation anti-windup"):
    """The explicit PID law on `model` (pose x, y, psi; velocities u, v, r). axes: per velocity,
    (nominal mass, linear damping, omega), exact numbers; box: the thrust limits (N, N, N m)."""
    x, y, psi = (d.symbol for d in model.pose)
    psi_d = sp.Symbol("psi_d", real=True)
    eps = sp.Symbol("epsilon_psi", real=True)
    cart = chart("cartesian", {Coordinate(x, "m"): x, Coordinate(y, "m"): y, Coordinate(psi, "rad"): psi,
                               Coordinate(eps, "rad", "wrap(psi - psi_d)"): Wrap(psi - psi_d)})
    kp = sp.symbols("kp_u kp_v kp_r", positive=True)
    kd = sp.symbols("kd_u kd_v kd_r", positive=True)
    ki = sp.symbols("ki_u ki_v ki_r", positive=True)
    t_max = sp.symbols("T_u T_v T_r", positive=True)
    k_aw = sp.Symbol("k_aw", positive=True)
    xi = sp.symbols("xi_x xi_y xi_psi", real=True)
    force_unit = ("N", "N", "N m")
    pose_unit = ("m", "m", "rad")
    gains = []
    for j, (axis, (mass, damping, omega)) in enumerate(zip(_AXES, axes, strict=True)):
        p, d, i = pole_placement(sp.Rational(mass), sp.Rational(damping), sp.Rational(omega))
        gains += [Gain(kp[j], f"{force_unit[j]}/{pose_unit[j]}", f"proportional gain, {axis}", default=str(p)),
                  Gain(kd[j], f"{force_unit[j]} s/{pose_unit[j]}", f"derivative gain, {axis}", default=str(d)),
                  Gain(ki[j], f"{force_unit[j]}/{pose_unit[j]} s", f"integral gain, {axis}", default=str(i))]
    gains += [Gain(t_max[j], force_unit[j], f"thrust limit the controller saturates at, {_AXES[j]}",
                   default=str(box[j])) for j in range(3)]
    gains.append(Gain(k_aw, "1", "back-calculation gain (1: tracking time K_p / K_i)", default="1"))
    c, s = sp.cos(psi), sp.sin(psi)
    rot = sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    eta_err = sp.Matrix([x, y, eps])
    demand = (-sp.diag(*kp) * rot.T * eta_err - sp.diag(*kd) * sp.Matrix(model.nu)
              - sp.diag(*ki) * rot.T * sp.Matrix(xi))
    tau = sp.Matrix([sat(demand[j], t_max[j]) for j in range(3)])
    windup = sp.Matrix([(demand[j] - tau[j]) / kp[j] for j in range(3)])
    return Law(
        name=name, source=source, description="PID / dynamic positioning with anti-windup, the baseline",
        chart=cart, coordinates=(x, y, psi, eps),
        tau=tau, gains=tuple(gains),
        inputs=(Input(psi_d, "rad", "desired heading", default="0", bound="1e6", bound_single="1e3"),),
        target_point={x: 0, y: 0, eps: 0},
        states=tuple(ControllerState(xi[j], f"{pose_unit[j]} s", f"integral of the {('x', 'y', 'heading')[j]} error",
                                     initial="0") for j in range(3)),
        state_dynamics=eta_err - k_aw * rot * windup)


PARAMS = read_defaults(DEFAULTS)[0]
MODEL = make_model()
# the paper's vehicle: omega = 1 rad/s per axis; no thrust box in the paper: 100 N, 100 N, 100 N m
PID = pid_law(MODEL, [(PARAMS["m_u"], PARAMS["d_u"], 1), (PARAMS["m_v"], PARAMS["d_v"], 1),
                      (PARAMS["m_r"], PARAMS["d_r"], 1)], box=(100, 100, 100))

SPEC = Spec(name="pid", model=MODEL, laws=(PID,), c_prefix="pid_",
            description="A PID / DP controller with back-calculation anti-windup on the paper's vehicle, as an "
                        "explicit law with controller states (examples/pid.py).",
            defaults=str(DEFAULTS))
