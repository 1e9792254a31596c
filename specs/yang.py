"""Yang, "Point Stabilization of Full-actuated Autonomous Underwater Vehicle in Polar
Coordinates": the model of Eq. (1)-(2), the paper's law, the corrected law and a Cartesian
baseline, written in the public spec API (derivations.spec), and the paper's own claims as
opt-in extra obligations (Eq. 4 convention, the printed Eq. 5-10, Brockett, Section 4).

    python -m derivations.derive --spec specs/yang.py --out generated     (make derive)
"""
from pathlib import Path

import sympy as sp

from derivations.algebra import canonical, is_identically_zero
from derivations.obligations import DIGITS, POINTS, Obligation, magnitude
from derivations.polar import e, eq4_phi_relation, phi, polar_kinematics
from derivations.spec import (
    Condition,
    Coordinate,
    Gain,
    Input,
    Law,
    Model,
    Param,
    Spec,
    State,
    Wrap,
    chart,
    polar_chart,
)

# --------------------------------------------------------------------------- symbols (DESIGN.md orders)
# Cartesian pose and body velocities, Eq. (1): s = (x, y, psi, u, v, r)
x, y, psi = sp.symbols("x y psi", real=True)
u, v, r = sp.symbols("u v r", real=True)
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
# Backstepping errors z = nu - alpha (proof of Theorem 2); the model names them z_<velocity>
z_u, z_v, z_r = sp.symbols("z_u z_v z_r", real=True)

S = (x, y, psi, u, v, r)
NU = (u, v, r)
XI = (e, phi, u, v, r)
Z = (z_u, z_v, z_r)
P = (m_u, m_v, m_r, d_u, d_v, d_r)
K = (k1, k2, k3, k4, k5)
TAU = (tau_u, tau_v, tau_r)
GAINS = frozenset(K)
M = sp.diag(m_u, m_v, m_r)


# --------------------------------------------------------------------------- the model
def make_model(sway_sign=1):
    """Eq. (1) and Eq. (2). `sway_sign` exists only so a test can perturb Eq. (1) and watch the
    verdicts move: a pipeline that restated the paper would not notice."""
    c, s = sp.cos(psi), sp.sin(psi)
    return Model(
        name="yang-auv", source="Eq. (1) and Eq. (2)",
        pose=(State(x, "m", "north"), State(y, "m", "east"), State(psi, "rad", "heading")),
        velocities=(State(u, "m/s", "surge"), State(v, "m/s", "sway"), State(r, "rad/s", "yaw rate")),
        forces=(Input(tau_u, "N"), Input(tau_v, "N"), Input(tau_r, "N m")),
        parameters=(Param(m_u, "kg"), Param(m_v, "kg"), Param(m_r, "kg m^2"),
                    Param(d_u, "kg/s"), Param(d_v, "kg/s"), Param(d_r, "kg m^2/s")),
        kinematics=sp.Matrix([u * c - v * s,                 # Eq. (1)
                              u * s + sway_sign * v * c,     # Eq. (1)
                              r]),                           # Eq. (1)
        mass=M,                                              # Eq. (2)
        coriolis=sp.Matrix([-m_v * v * r, m_u * u * r, -m_uv * u * v]),   # Eq. (2)
        damping=sp.Matrix([d_u * u, d_v * v, d_r * r]),                   # Eq. (2)
    )


MODEL = make_model()

# --------------------------------------------------------------------------- the laws
POLAR = polar_chart()
CARTESIAN_CHART = chart("cartesian", {Coordinate(x, "m"): x, Coordinate(y, "m"): y, Coordinate(psi, "rad"): psi,
                                      Coordinate(eps, "rad", "wrap(psi - psi_d)"): Wrap(psi - psi_d)})
_GAINS = (Gain(k1, "1/s"), Gain(k2, "1/s"), Gain(k3, "kg/s"), Gain(k4, "kg/s"), Gain(k5, "kg m^2/s"))
_zK = -(k3 * z_u**2 + k4 * z_v**2 + k5 * z_r**2)
# The paper adds phi^2/2 (rad^2) to z^T M z/2 (J) in V2, and -phi (rad) to -k5 z_r (N m) in Eq. (10): both
# carry an implicit weight 1 J/rad^2, which the unit check accepts as declared (derivations/units.py).
PAPER_UNIT_WEIGHTS = ("J",)
CARTESIAN_UNIT_WEIGHTS = ("J", "1/m^2")   # and 1 rad^2/m^2 adding x^2 + y^2 to eps^2 (the Cartesian V1)
_POLAR_ALPHA = sp.Matrix([k1 * e * sp.cos(phi),     # Eq. (6)
                          -k1 * e * sp.sin(phi),    # Eq. (6)
                          -k2 * phi])               # Eq. (8)



_CASCADE_REFERENCES = {"k3": "k3 = k1 m_u", "k4": "k4 = k1 m_v", "k1": "k1 = min(k3/m_u, k4/m_v)",
                       "m_u": "m_u = k3/k1", "m_v": "m_v = k4/k1"}


def cascade(report, surge_mass=m_u, sway_mass=m_v, references=None):
    """Theorem 2 needs z to decay faster than e: with Eq. (10) z_u, z_v decay at k3/m_u, k4/m_v,
    e at k1 (thm2-e-cascade). Another model gives its own M[0,0], M[1,1] and boundary labels."""
    return Condition(name="cascade", id="thm2-e-cascade", title="does z decay faster than e?",
                     rates=(("z_u", k3 / surge_mass), ("z_v", k4 / sway_mass)), than=("e", k1), source="Eq. (10)",
                     references=_CASCADE_REFERENCES if references is None else references, report=report)


PAPER = Law(
    name="paper", source="Eq. (6), (8), (10) -> Eq. (9), Theorem 2",
    description="Eq. (9) as printed",
    chart=POLAR, coordinates=(e, phi), alpha=_POLAR_ALPHA,
    lyapunov_kinematic=phi**2 / 2,                               # Section 3.1
    error_dynamics=sp.Matrix([-k3 * z_u,                         # Eq. (10)
                              -k4 * z_v,                         # Eq. (10)
                              -phi - k5 * z_r]),                 # Eq. (10)
    target=-k2 * phi**2 + _zK,                                   # Theorem 2 proof
    gains=_GAINS, singular=(e,), conditions=(cascade(True),), unit_weights=PAPER_UNIT_WEIGHTS,
)

CORRECTED = Law(
    name="corrected", source="Eq. (10) plus derived terms that cancel V2-dot's residual",
    description="Eq. (9) plus the derived terms that make V2_dot as claimed",
    chart=POLAR, coordinates=PAPER.coordinates, alpha=PAPER.alpha,
    lyapunov_kinematic=PAPER.lyapunov_kinematic, error_dynamics=PAPER.error_dynamics,
    target=PAPER.target, gains=_GAINS, solve_correction=True, singular=(e,), conditions=(cascade(False),),
    unit_weights=PAPER_UNIT_WEIGHTS,
)


def _cartesian():
    c, s = sp.cos(psi), sp.sin(psi)
    rot = sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])        # J(psi) of Eq. (1)
    eta_err = sp.Matrix([x, y, eps])
    k_eta = sp.diag(k1, k1, k2)
    k_z = sp.diag(k3, k4, k5)
    z = sp.Matrix(Z)
    return Law(
        name="cartesian", source="baseline: smooth Cartesian backstepping with desired heading",
        description="smooth Cartesian backstepping baseline with desired heading psi_d",
        chart=CARTESIAN_CHART, coordinates=(x, y, psi, eps),
        alpha=-rot.T * k_eta * eta_err,
        lyapunov_kinematic=(eta_err.T * eta_err)[0] / 2,
        error_dynamics=-k_z * z,
        target=-(eta_err.T * k_eta * eta_err)[0] - (z.T * k_z * z)[0],
        gains=_GAINS, inputs=(Input(psi_d, "rad", "desired heading", default="0", bound="1e6",
                             bound_single="1e3"),), solve_correction=True,
        target_point={x: 0, y: 0, eps: 0},
        # V1 = (x^2 + y^2 + eps^2)/2 adds m^2 to rad^2 (an implicit 1 rad^2/m^2) and V adds V1 to
        # z^T M z/2 in J (an implicit 1 J/rad^2), as the paper's V2 does
        unit_weights=CARTESIAN_UNIT_WEIGHTS,
    )


CARTESIAN = _cartesian()
LAWS = (PAPER, CORRECTED, CARTESIAN)

# --------------------------------------------------------------------------- the paper as printed
# The paper's printed expressions, typed in once, here, and used only to be compared with what
# the derivations compute. Nothing downstream of a verdict reads them.
EQ5 = sp.Matrix([-u * sp.cos(phi) + v * sp.sin(phi),               # Eq. (5)
                 (u * sp.sin(phi) + v * sp.cos(phi)) / e + r])
EQ7 = sp.Matrix([-k1 * e, r])                                       # Eq. (7): Eq. (5) under Eq. (6)
V1_DOT = -k2 * phi**2                                               # Section 3.1: V1-dot under Eq. (8)
ALPHA_DOT = sp.Matrix([-k1 * u - k1 * e * r * sp.sin(phi),          # Theorem 2: the printed alpha-dot
                       -k1 * v - k1 * e * r * sp.cos(phi),
                       -k2 * ((u * sp.sin(phi) + v * sp.cos(phi)) / e + r)])
_alpha = sp.Matrix([k1 * e * sp.cos(phi), -k1 * e * sp.sin(phi), -k2 * phi])   # Theorem 2 proof
_zu, _zv, _zr = sp.Matrix([u, v, r]) - _alpha
EQ9 = sp.Matrix([                                                   # Eq. (9)
    m_u * ALPHA_DOT[0] - k3 * _zu - m_v * v * r + d_u * u,
    m_v * ALPHA_DOT[1] - k4 * _zv + m_u * u * r + d_v * v,
    m_r * ALPHA_DOT[2] - k5 * _zr - phi - m_uv * u * v + d_r * r,
])
EQ10 = sp.Matrix([-k3 * z_u, -k4 * z_v, -phi - k5 * z_r])           # Eq. (10)
V2_DOT = -k2 * phi**2 - k3 * z_u**2 - k4 * z_v**2 - k5 * z_r**2     # Theorem 2 proof: the claimed V2-dot
SEC4_MUV = sp.Rational("-0.7628")                                   # Section 4: the printed m_uv


def paper_claims(ctx):
    """Every claim of the paper as a proof obligation, in the order of the paper."""
    from derivations.algebra import negative_sum_of_squares

    def with_structure(ob, target):
        """A V-dot claim also needs its form to be a sum of -k_i w_i**2 with positive k_i."""
        ob.sign_structure = negative_sum_of_squares(target)
        if ob.sign_structure is None:
            ob.verdict = "fails"
            ob.note = (ob.note + " The target form is not a sum of -k_i w_i^2.").strip()
        return ob

    model, decide = ctx.model, ctx.decide
    obs = []
    kin = polar_kinematics(model)
    obs.append(decide(Obligation(
        "eq5-polar-kinematics", "Eq. (5)", "model",
        "Eq. (1) in the polar coordinates of Eq. (3), phi = wrap(psi - theta), gives Eq. (5)",
        r"\dot e = -u\cos\phi + v\sin\phi,\quad \dot\phi = \frac{u\sin\phi + v\cos\phi}{e} + r",
        kin, EQ5)))

    phi4 = eq4_phi_relation(psi)
    ob = decide(Obligation(
        "eq4-convention", "Eq. (4)", "model",
        "With phi as Eq. (4) defines it, Eq. (5) holds",
        r"\theta = \beta - \alpha + \psi + \pi,\ \phi = \alpha - \beta \ \Rightarrow\ \text{Eq. (5)}",
        polar_kinematics(model, phi4), EQ5))
    ob.note = (f"Eq. (4) implies phi = {sp.sstr(phi4)}, pi away from the convention phi = psi - theta "
               "under which Eq. (5) holds; with Eq. (4)'s phi both right-hand sides of Eq. (5) change sign.")
    obs.append(ob)

    paper = ctx.laws["paper"]
    closed7 = kin.xreplace(dict(zip(NU[:2], PAPER.alpha[:2], strict=True)))
    obs.append(decide(Obligation(
        "eq7-closed-loop", "Eq. (7)", "paper",
        "Eq. (6) substituted in the derived Eq. (5) gives e_dot = -k1 e, phi_dot = r",
        r"\dot e = -k_1 e,\quad \dot\phi = r", closed7, EQ7)))

    v1_dot = canonical((sp.diff(PAPER.lyapunov_kinematic, phi) * closed7[1]).xreplace({r: PAPER.alpha[2]}))
    obs.append(with_structure(decide(Obligation(
        "thm1-kinematic", "Theorem 1, Eq. (8)", "paper",
        "Under Eq. (6) and (8), V1 = phi^2/2 has V1_dot = -k2 phi^2 <= 0 (and e_dot = -k1 e)",
        r"\dot V_1 = -k_2\phi^2", v1_dot, V1_DOT)), V1_DOT))

    obs.append(decide(Obligation(
        "eq9-alpha-dot", "Theorem 2, alpha-dot under Eq. (9)", "paper",
        "The printed alpha-dot is the total derivative of alpha along the true kinematics",
        r"\dot\alpha = " + sp.latex(ALPHA_DOT), paper.alpha_dot, ALPHA_DOT)))   # Eq(symbol, Matrix) is False

    obs.append(decide(Obligation(
        "eq10-error-dynamics", "Eq. (10)", "paper",
        "The plant (2) driven by the derived forces realises the error dynamics (10)",
        r"M\dot z = (-k_3 z_u,\ -k_4 z_v,\ -\phi - k_5 z_r)^T", paper.closed_loop_z_dot, EQ10)))

    obs.append(decide(Obligation(
        "eq9-tau", "Eq. (9)", "paper",
        "Eq. (2) with Eq. (10) and the derived alpha-dot gives the printed forces and torque (9)",
        r"\tau = " + sp.latex(EQ9), paper.tau, EQ9)))

    ob = decide(Obligation(
        "thm2-v2dot-paper", "Theorem 2, proof", "paper",
        "V2 = V1 + z^T M z / 2 has V2_dot = -k2 phi^2 - k3 z_u^2 - k4 z_v^2 - k5 z_r^2 under Eq. (9)",
        sp.latex(sp.Eq(sp.Symbol(r"\dot V_2"), V2_DOT)), paper.v_dot, V2_DOT))
    ob.note = ("V1_dot = phi phi_dot, and phi_dot carries (u sin(phi) + v cos(phi))/e "
               "= (z_u sin(phi) + z_v cos(phi))/e "
               "once u, v are written as z + alpha; the proof replaces phi_dot by r and drops this term.")
    obs.append(with_structure(ob, V2_DOT))

    corrected = ctx.laws["corrected"]
    ob = with_structure(decide(Obligation(
        "v2dot-corrected", "Theorem 2, corrected", "corrected",
        "With the derived extra terms in M z_dot, V2_dot equals the claimed form exactly",
        sp.latex(sp.Eq(sp.Symbol(r"\dot V_2"), CORRECTED.target)), corrected.v_dot, CORRECTED.target)),
        CORRECTED.target)
    ob.note = corrected.correction_failure or \
        "derived correction of M z_dot: " + sp.sstr(corrected.correction.T, order="lex")
    obs.append(ob)

    cart = ctx.laws["cartesian"]
    ob = with_structure(decide(Obligation(
        "vdot-cartesian", "baseline", "cartesian",
        "The Cartesian backstepping law has V_dot = -eta^T K_eta eta - z^T K_z z",
        sp.latex(sp.Eq(sp.Symbol(r"\dot V"), CARTESIAN.target)), cart.v_dot, CARTESIAN.target)),
        CARTESIAN.target)
    ob.note = cart.correction_failure or "derived M z_dot: " + sp.sstr(cart.error_dynamics.T, order="lex")
    obs.append(ob)

    for law in (paper, corrected):
        obs.append(_bounded_at_target(ctx, law))
    obs += theorem2_claims(ctx)
    sec4 = ctx.defaults_params
    obs.append(decide(Obligation(
        "sec4-muv", "Section 4", "model",
        "The printed m_uv = -0.7628 equals m_u - m_v for the printed m_u, m_v",
        r"m_{uv} = m_u - m_v = -0.7628",
        m_uv.xreplace({m_u: sp.Rational(sec4["m_u"]), m_v: sp.Rational(sec4["m_v"])}), SEC4_MUV)))
    return obs


def theorem2_claims(ctx):
    """Claims of Theorem 2 and Section 1 that do not use Eq. (2)'s numbers: V2_dot definite, the
    e-cascade and Brockett's condition. A spec of another vehicle with the same state and laws
    (specs/bluerov2.py) checks them for its model; smoothness at the target is there the generic
    tau-bounded-<law>."""
    return [_v2dot_definite(ctx, ctx.laws["corrected"]), _e_cascade(ctx), _brockett(ctx)]


def _v2dot_definite(ctx, corrected):
    """The proof ends with V2_dot < 0. V2 has no e in it, so V2_dot vanishes wherever phi = z = 0,
    at any distance e from the target: it is only negative semi-definite."""
    on_set_values = {phi: 0, z_u: 0, z_v: 0, z_r: 0}
    on_set = canonical(corrected.v_dot.xreplace(on_set_values))
    # numerically: the full V2_dot at random e, gains and masses, with phi and z pinned to 0
    lo, hi = ctx.scan(corrected.v_dot, "thm2-v2dot-definite", pinned=on_set_values)
    holds = not is_identically_zero(on_set)
    return Obligation(
        "thm2-v2dot-definite", "Theorem 2, proof", "corrected",
        "V2_dot < 0 at every state other than the target (even with the corrected law)",
        r"\dot V_2 < 0\ \ \forall (e,\phi,z) \ne 0",
        corrected.v_dot, None, verdict="holds" if holds else "fails", residual=on_set,
        numeric_check={"method": "mpmath", "points": POINTS, "digits": DIGITS,
                       "max_abs_on_set": magnitude(hi),
                       "set": "phi = 0, z = 0; e in [0.01, 100], gains and masses random",
                       "verdict": "fails" if hi == 0 else "holds"},
        counterexample={"point": {"e": "1", "phi": "0", "z_u": "0", "z_v": "0", "z_r": "0"}, "V2_dot": "0"},
        note=("The residual is V2_dot on the set phi = 0, z = 0, where it is 0 at every e > 0 instead of < 0: "
              "V2 has no e in it, so V2_dot is negative semi-definite only; e -> 0 needs the cascade argument "
              "of thm2-e-cascade, which the proof omits."))


def _bounded_at_target(ctx, law):
    """Sections 1 and 5 call the laws smooth. A law bounded near the target has e*tau -> 0 as
    e -> 0; tau is rational in e, so e*tau at e = 0 is that limit."""
    e_tau = (e * law.tau).applyfunc(canonical)
    limit = e_tau.applyfunc(lambda c: canonical(sp.cancel(c).subs(e, 0)))
    ob = ctx.decide(Obligation(
        f"smooth-at-target-{law.spec.name}", "Abstract, Sections 1 and 5 ('smooth control laws')",
        law.spec.name, "The forces and torque stay bounded as the vehicle reaches the target: e*tau -> 0 as e -> 0",
        r"\lim_{e\to 0} e\,\tau(e, \phi, u, v, r) = 0", limit, sp.zeros(3, 1)))
    ob.note = ("The residual is the coefficient of 1/e in tau: wherever it is non-zero the law is unbounded "
               "near the target at fixed (phi, u, v, r); at e = 0 it is undefined, as phi is.")
    return ob


def _e_cascade(ctx):
    """e is not in V2; its convergence hangs on e_dot written in the errors."""
    e_dot = canonical(polar_kinematics(ctx.model)[0].xreplace(dict(zip(NU, sp.Matrix(Z) + PAPER.alpha, strict=True))))
    hand = -k1 * e - z_u * sp.cos(phi) + z_v * sp.sin(phi)
    ob = ctx.decide(Obligation(
        "thm2-e-cascade", "Theorem 2", "paper",
        "In the errors, e_dot = -k1 e - z_u cos(phi) + z_v sin(phi): e -> 0 follows once z -> 0",
        r"\dot e = -k_1 e - z_u\cos\phi + z_v\sin\phi", e_dot, hand))
    rate_u, rate_v = (sp.sstr(k / mass) for k, mass in ((k3, ctx.model.mass[0, 0]), (k4, ctx.model.mass[1, 1])))
    ob.note = ("Not printed in the paper: a hand derivation the proof needs. With Eq. (10), z_u and z_v decay "
               f"at {rate_u} and {rate_v}; phi_dot keeps (z_u sin(phi) + z_v cos(phi))/e, which stays bounded only "
               f"if z decays faster than e, i.e. {rate_u} > k1 and {rate_v} > k1 (the sweep shows it).")
    return ob


def _brockett(ctx):
    """Brockett's necessary condition: f(s, tau) maps every neighbourhood of (0, 0) onto a
    neighbourhood of 0. It holds when d f / d(nu, tau) has rank 6 at the equilibrium."""
    f = ctx.model.plant()
    jac = f.jacobian(sp.Matrix(NU + TAU)).xreplace({x: 0, y: 0, u: 0, v: 0, r: 0})
    det = canonical(jac.det())
    lo, hi = ctx.scan(det, "brockett-full-actuation")
    rank = jac.rank(simplify=True)
    holds = rank == 6 and not is_identically_zero(det) and lo > 0
    return Obligation(
        "brockett-full-actuation", "Section 1, 2.2 (motivation)", "model",
        "Brockett's necessary condition for smooth stabilisation holds for the fully actuated model",
        r"\operatorname{rank}\frac{\partial f}{\partial(\nu,\tau)}\Big|_{0} = 6",
        det, None, verdict="holds" if holds else "fails",
        numeric_check={"method": "mpmath", "points": POINTS, "digits": DIGITS,
                       "min_abs_det": magnitude(lo), "rank": int(rank),
                       "verdict": "holds" if lo > 0 else "fails"},
        note=("det d f/d(nu, tau) at the equilibrium is shown as derived; it is non-zero for positive masses, "
              "so f is open there. The paper's motivation does not apply: a smooth static law exists (the "
              "cartesian law)."))


# --------------------------------------------------------------------------- the spec
DESCRIPTION = ("Each claim of Yang, *Point Stabilization of Full-actuated AUV in Polar Coordinates*, derived "
               "with SymPy from Eq. (1)-(3) and checked exactly (rational-trigonometric normal form modulo "
               "sin^2 + cos^2 = 1), then cross-checked with mpmath at random points.")


DEFAULTS = Path(__file__).resolve().parents[1] / "scenarios" / "paper.toml"   # Section 4's values

# What Section 4's figures show of a run, for the runtime's report
CLAIMS = ({"text": "e -> 0 (Fig. 3, Theorem 2)", "limit": "e"},
          {"text": "phi -> 0 (Fig. 4, Theorem 2)", "limit": "phi"},
          {"text": "u -> 0 (Fig. 5)", "limit": "u"}, {"text": "v -> 0 (Fig. 5)", "limit": "v"},
          {"text": "r -> 0 (Fig. 5)", "limit": "r"}, {"text": "tau -> 0 (problem statement, Fig. 6)", "limit": "tau"},
          {"text": "V2_dot < 0 along the motion (Theorem 2)", "limit": "V_dot"},
          {"text": "reaches the target (Fig. 7)", "limit": "arrival"})
# The paper's claims `auvpolar verify` insists on finding in proofs.json
REQUIRED_OBLIGATIONS = ("eq5-polar-kinematics", "eq4-convention", "thm1-kinematic", "eq9-alpha-dot", "eq9-tau",
                        "thm2-v2dot-paper", "v2dot-corrected", "vdot-cartesian", "brockett-full-actuation")


def make_spec(sway_sign=1):
    model = MODEL if sway_sign == 1 else make_model(sway_sign)
    return Spec(name="yang", model=model, laws=LAWS, c_prefix="auvpolar_", description=DESCRIPTION,
                defaults=str(DEFAULTS), extra_obligations=paper_claims, claims=CLAIMS,
                required_obligations=REQUIRED_OBLIGATIONS)


SPEC = make_spec()
