"""Every claim of the paper as a proof obligation, in the order of the paper."""
import sympy as sp

from . import paper_printed as printed
from . import symbols as sy
from .algebra import canonical, is_identically_zero, negative_sum_of_squares
from .backstepping import derive
from .laws import CARTESIAN, CORRECTED, PAPER
from .model import PAPER_MODEL
from .obligations import Obligation, decide, magnitude, scan, DIGITS, POINTS
from .polar import eq4_phi_relation, polar_kinematics


def _with_structure(ob, target):
    """A V-dot claim also needs its form to be a sum of -k_i w_i**2 with positive k_i."""
    ob.sign_structure = negative_sum_of_squares(target)
    if ob.sign_structure is None:
        ob.verdict = "fails"
        ob.note = (ob.note + " The target form is not a sum of -k_i w_i^2.").strip()
    return ob


def build(model=PAPER_MODEL):
    """All obligations for a model. Tests pass a perturbed model and watch the verdicts move."""
    obs = []
    kin = polar_kinematics(model)
    obs.append(decide(Obligation(
        "eq5-polar-kinematics", "Eq. (5)", "model",
        "Eq. (1) in the polar coordinates of Eq. (3), phi = wrap(psi - theta), gives Eq. (5)",
        r"\dot e = -u\cos\phi + v\sin\phi,\quad \dot\phi = \frac{u\sin\phi + v\cos\phi}{e} + r",
        kin, printed.EQ5)))

    phi4 = eq4_phi_relation()
    ob = decide(Obligation(
        "eq4-convention", "Eq. (4)", "model",
        "With phi as Eq. (4) defines it, Eq. (5) holds",
        r"\theta = \beta - \alpha + \psi + \pi,\ \phi = \alpha - \beta \ \Rightarrow\ \text{Eq. (5)}",
        polar_kinematics(model, phi4), printed.EQ5))
    ob.note = (f"Eq. (4) implies phi = {sp.sstr(phi4)}, pi away from the convention phi = psi - theta "
               "under which Eq. (5) holds; with Eq. (4)'s phi both right-hand sides of Eq. (5) change sign.")
    obs.append(ob)

    paper = derive(PAPER, model)
    closed7 = kin.xreplace(dict(zip(sy.NU[:2], PAPER.alpha[:2])))
    obs.append(decide(Obligation(
        "eq7-closed-loop", "Eq. (7)", "paper",
        "Eq. (6) substituted in the derived Eq. (5) gives e_dot = -k1 e, phi_dot = r",
        r"\dot e = -k_1 e,\quad \dot\phi = r", closed7, printed.EQ7)))

    v1_dot = canonical((sp.diff(PAPER.lyapunov_kinematic, sy.phi) * closed7[1]).xreplace({sy.r: PAPER.alpha[2]}))
    obs.append(_with_structure(decide(Obligation(
        "thm1-kinematic", "Theorem 1, Eq. (8)", "paper",
        "Under Eq. (6) and (8), V1 = phi^2/2 has V1_dot = -k2 phi^2 <= 0 (and e_dot = -k1 e)",
        r"\dot V_1 = -k_2\phi^2", v1_dot, printed.V1_DOT)), printed.V1_DOT))

    obs.append(decide(Obligation(
        "eq9-alpha-dot", "Theorem 2, alpha-dot under Eq. (9)", "paper",
        "The printed alpha-dot is the total derivative of alpha along the true kinematics",
        sp.latex(sp.Eq(sp.Symbol(r"\dot\alpha"), printed.ALPHA_DOT)), paper.alpha_dot, printed.ALPHA_DOT)))

    obs.append(decide(Obligation(
        "eq10-error-dynamics", "Eq. (10)", "paper",
        "The plant (2) driven by the derived forces realises the error dynamics (10)",
        r"M\dot z = (-k_3 z_u,\ -k_4 z_v,\ -\phi - k_5 z_r)^T", paper.closed_loop_z_dot, printed.EQ10)))

    obs.append(decide(Obligation(
        "eq9-tau", "Eq. (9)", "paper",
        "Eq. (2) with Eq. (10) and the derived alpha-dot gives the printed forces and torque (9)",
        sp.latex(sp.Eq(sp.Symbol(r"\tau"), printed.EQ9)), paper.tau, printed.EQ9)))

    ob = decide(Obligation(
        "thm2-v2dot-paper", "Theorem 2, proof", "paper",
        "V2 = V1 + z^T M z / 2 has V2_dot = -k2 phi^2 - k3 z_u^2 - k4 z_v^2 - k5 z_r^2 under Eq. (9)",
        sp.latex(sp.Eq(sp.Symbol(r"\dot V_2"), printed.V2_DOT)), paper.v_dot, printed.V2_DOT))
    ob.note = ("V1_dot = phi phi_dot, and phi_dot carries (u sin(phi) + v cos(phi))/e = (z_u sin(phi) + z_v cos(phi))/e "
               "once u, v are written as z + alpha; the proof replaces phi_dot by r and drops this term.")
    obs.append(_with_structure(ob, printed.V2_DOT))

    corrected = derive(CORRECTED, model)
    ob = _with_structure(decide(Obligation(
        "v2dot-corrected", "Theorem 2, corrected", "corrected",
        "With the derived extra terms in M z_dot, V2_dot equals the claimed form exactly",
        sp.latex(sp.Eq(sp.Symbol(r"\dot V_2"), CORRECTED.target)), corrected.v_dot, CORRECTED.target)),
        CORRECTED.target)
    ob.note = corrected.correction_failure or \
        "derived correction of M z_dot: " + sp.sstr(corrected.correction.T, order="lex")
    obs.append(ob)

    cart = derive(CARTESIAN, model)
    ob = _with_structure(decide(Obligation(
        "vdot-cartesian", "baseline", "cartesian",
        "The Cartesian backstepping law has V_dot = -eta^T K_eta eta - z^T K_z z",
        sp.latex(sp.Eq(sp.Symbol(r"\dot V"), CARTESIAN.target)), cart.v_dot, CARTESIAN.target)),
        CARTESIAN.target)
    ob.note = cart.correction_failure or "derived M z_dot: " + sp.sstr(cart.error_dynamics.T, order="lex")
    obs.append(ob)

    for law in (paper, corrected):
        obs.append(_bounded_at_target(law))
    obs.append(_v2dot_definite(corrected))
    obs.append(_e_cascade(model))
    obs.append(_brockett(model))
    obs.append(decide(Obligation(
        "sec4-muv", "Section 4", "model",
        "The printed m_uv = -0.7628 equals m_u - m_v for the printed m_u, m_v",
        r"m_{uv} = m_u - m_v = -0.7628",
        sy.m_uv.xreplace({sy.m_u: sp.Rational("1.1274"), sy.m_v: sp.Rational("1.8902")}),
        printed.SEC4_MUV)))
    return obs


def _v2dot_definite(corrected):
    """The proof ends with V2_dot < 0. V2 has no e in it, so V2_dot vanishes wherever phi = z = 0,
    at any distance e from the target: it is only negative semi-definite."""
    on_set_values = {sy.phi: 0, sy.z_u: 0, sy.z_v: 0, sy.z_r: 0}
    on_set = canonical(corrected.v_dot.xreplace(on_set_values))
    # numerically: the full V2_dot at random e, gains and masses, with phi and z pinned to 0
    lo, hi = scan(corrected.v_dot, "thm2-v2dot-definite", pinned=on_set_values)
    holds = not is_identically_zero(on_set)
    return Obligation(
        "thm2-v2dot-definite", "Theorem 2, proof", "corrected",
        "V2_dot < 0 at every state other than the target (even with the corrected law)",
        r"\dot V_2 < 0\ \ \forall (e,\phi,z) \ne 0",
        corrected.v_dot, None, verdict="holds" if holds else "fails", residual=on_set,
        numeric_check={"method": "mpmath", "points": POINTS, "digits": DIGITS,
                       "max_abs_on_set": magnitude(hi), "set": "phi = 0, z = 0; e in [0.01, 100], gains and masses random",
                       "verdict": "fails" if hi == 0 else "holds"},
        counterexample={"point": {"e": "1", "phi": "0", "z_u": "0", "z_v": "0", "z_r": "0"}, "V2_dot": "0"},
        note=("The residual is V2_dot on the set phi = 0, z = 0, where it is 0 at every e > 0 instead of < 0: "
              "V2 has no e in it, so V2_dot is negative semi-definite only; e -> 0 needs the cascade argument "
              "of thm2-e-cascade, which the proof omits."))


def _bounded_at_target(law):
    """Sections 1 and 5 call the laws smooth. A law bounded near the target has e*tau -> 0 as
    e -> 0; tau is rational in e, so e*tau at e = 0 is that limit."""
    e_tau = (sy.e * law.tau).applyfunc(canonical)
    limit = e_tau.applyfunc(lambda c: canonical(sp.cancel(c).subs(sy.e, 0)))
    ob = decide(Obligation(
        f"smooth-at-target-{law.spec.name}", "Abstract, Sections 1 and 5 ('smooth control laws')",
        law.spec.name, "The forces and torque stay bounded as the vehicle reaches the target: e*tau -> 0 as e -> 0",
        r"\lim_{e\to 0} e\,\tau(e, \phi, u, v, r) = 0", limit, sp.zeros(3, 1)))
    ob.note = ("The residual is the coefficient of 1/e in tau: wherever it is non-zero the law is unbounded "
               "near the target at fixed (phi, u, v, r); at e = 0 it is undefined, as phi is.")
    return ob


def _e_cascade(model):
    """e is not in V2; its convergence hangs on e_dot written in the errors."""
    e_dot = canonical(polar_kinematics(model)[0].xreplace(
        dict(zip(sy.NU, sp.Matrix(sy.Z) + PAPER.alpha))))
    hand = -sy.k1 * sy.e - sy.z_u * sp.cos(sy.phi) + sy.z_v * sp.sin(sy.phi)
    ob = decide(Obligation(
        "thm2-e-cascade", "Theorem 2", "paper",
        "In the errors, e_dot = -k1 e - z_u cos(phi) + z_v sin(phi): e -> 0 follows once z -> 0",
        r"\dot e = -k_1 e - z_u\cos\phi + z_v\sin\phi", e_dot, hand))
    ob.note = ("Not printed in the paper: a hand derivation the proof needs. With Eq. (10), z_u and z_v decay "
               "at k3/m_u and k4/m_v; phi_dot keeps (z_u sin(phi) + z_v cos(phi))/e, which stays bounded only "
               "if z decays faster than e, i.e. k3/m_u > k1 and k4/m_v > k1 (the sweep shows it).")
    return ob


def _brockett(model):
    """Brockett's necessary condition: f(s, tau) maps every neighbourhood of (0, 0) onto a
    neighbourhood of 0. It holds when d f / d(nu, tau) has rank 6 at the equilibrium."""
    f = model.plant()
    jac = f.jacobian(sp.Matrix(sy.NU + sy.TAU)).xreplace({sy.x: 0, sy.y: 0, sy.u: 0, sy.v: 0, sy.r: 0})
    det = canonical(jac.det())
    lo, hi = scan(det, "brockett-full-actuation")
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


def derived_laws(model=PAPER_MODEL):
    return {spec.name: derive(spec, model) for spec in (PAPER, CORRECTED, CARTESIAN)}
