"""The obligations every law gets, whatever its spec: V-dot equals the target, the target is
negative (semi-)definite by structure, tau is bounded at the target, and the plant realises the
chosen error dynamics; and, decided by z3, whether V-dot <= 0 at every state (the Lyapunov
argument itself, not only its algebra). Ids are <claim>-<law>."""
import sympy as sp

from . import certify_demand, certify_vdot
from .algebra import canonical, negative_sum_of_squares
from .certify_smt import decided_sum_of_squares
from .obligations import Obligation
from .spec import BACKSTEPPING, EXPLICIT, Wrap


def obligations(ctx, derived):
    law = derived.spec
    name = law.name
    has_v = law.kind == BACKSTEPPING or law.lyapunov is not None
    out = []
    for stem, make in _GENERIC:
        if stem in _NEEDS_V and not has_v or stem == "error-dynamics" and law.kind == EXPLICIT:
            continue
        if stem == "known-only" and not ctx.model.unknowns:
            continue
        if stem == "states-at-rest" and (not law.xc or law.singular):   # a singular law has no state at e = 0
            continue
        ctx.report(f"obligation {stem}-{name}")
        out.append(make(ctx, derived))
    if not has_v:    # an explicit law without V: its linearization at the target, decided at the defaults
        if not law.singular:
            ctx.report(f"obligation linear-stable-{name}")
            out.append(_linear_stable(ctx, derived))
        return out
    ctx.report(f"obligation v2dot-nonpositive-{name} (z3, up to {ctx.certify_timeout:g} s per decision)")
    out.append(certify_vdot.obligation(ctx, derived, ctx.certify_timeout))
    if derived.spec.demand_bounds is not None:    # issue 22 item 5: only a law that declares bounds
        ctx.report(f"obligation {certify_demand.ID}-{name} (z3, up to {ctx.certify_timeout:g} s per decision)")
        out.append(certify_demand.obligation(ctx, derived, ctx.certify_timeout))
    return out


def _vdot(ctx, d):
    law = d.spec
    v = "the given V" if law.kind == EXPLICIT else "V = V1 + z^T W M z / 2"
    along = "along the closed loop"
    if ctx.model.unknowns or law.xc:
        along = ("along the true closed loop (the plant at the unknowns' true values, kept as symbols, with the "
                 "controller states' dynamics)")
    ob = ctx.decide(Obligation(
        f"vdot-target-{law.name}", law.source, law.name,
        f"{v} has V_dot equal to the law's target form {along}",
        sp.latex(sp.Eq(sp.Symbol(r"\dot V"), law.target)), d.v_dot, law.target))
    if d.correction_failure:
        ob.note = "A correction was asked for and none exists: " + d.correction_failure + "."
    elif law.solve_correction:
        ob.note = "derived correction of M z_dot: " + sp.sstr(d.correction.T, order="lex")
    elif ob.verdict == "fails":
        z_free = canonical(d.residual.xreplace({z: 0 for z in ctx.model.z}))
        why = ("it has a part free of z, which no change of M z_dot cancels" if z_free != 0 else
               "it vanishes at z = 0, so a correction of M z_dot (solve_correction) may cancel it")
        ob.note = f"No correction was asked for (solve_correction is off); the residual stays in V_dot: {why}."
    return ob


def _target_negative(ctx, d):
    law = d.spec
    terms = negative_sum_of_squares(law.target)   # validate() refused a spec where both are None
    claim = ("The target is a sum of -c_i w_i^2 with each c_i non-negative by its form (a product of positive or "
             "non-negative symbols, positive numbers and absolute values), so it is negative semi-definite")
    if terms is None:   # issue 22: weight functions, each shown positive by z3 (certify_smt.positive_weights)
        terms, left = decided_sum_of_squares(law.target, ctx.certify_timeout)
        if left:
            raise AssertionError(f"target-negative-{law.name}: validate accepted weights z3 does not show positive")
        claim = ("The target is a sum of -c_i w_i^2 with each c_i > 0 at every state (a product of positive symbols, "
                 "or a weight function z3 proves positive: no state has c_i <= 0), so it is negative semi-definite")
    form = sp.Add(*[-c * w**2 for c, w in terms])
    ob = ctx.decide(Obligation(
        f"target-negative-{law.name}", law.source, law.name, claim,
        r"\dot V_{\mathrm{target}} = -\sum_i c_i w_i^2,\ c_i > 0", law.target, form))
    ob.sign_structure = terms
    return ob


def _tau_bounded(ctx, d):
    law = d.spec
    if law.singular:
        dist = law.singular[0]
        e_tau = (dist * d.tau).applyfunc(canonical)
        limit = e_tau.applyfunc(lambda c: canonical(sp.cancel(c).subs(dist, 0)))
        ob = ctx.decide(Obligation(
            f"tau-bounded-{law.name}", law.source, law.name,
            f"tau stays bounded as the vehicle reaches the target: {dist}*tau -> 0 as {dist} -> 0",
            rf"\lim_{{{sp.latex(dist)}\to 0}} {sp.latex(dist)}\,\tau = 0", limit, sp.zeros(*d.tau.shape)))
        ob.note = (f"The residual is the coefficient of 1/{dist} in tau: where it is non-zero the law is unbounded "
                   f"near {dist} = 0, where it is undefined.")
        return ob
    at = {**law.target_point, **{v: 0 for v in ctx.model.nu}, **initial_states(law, law.target_point)}
    at_rest = d.tau.applyfunc(lambda c: canonical(c.xreplace(at)))
    with_states = ", with its controller states at their initial values" if law.xc else ""
    ob = ctx.decide(Obligation(
        f"tau-bounded-{law.name}", law.source, law.name,
        f"At the target, at rest{with_states}, the law asks for no force: tau = 0 there (bounded, and an "
        "equilibrium)",
        r"\tau(q^\ast, \nu = 0) = 0", at_rest, sp.zeros(*d.tau.shape)))
    if ob.verdict != "holds":
        ob.note = ("The residual is tau at the target_point at rest: a non-zero force there means the target "
                   "is not an equilibrium of the closed loop.")
    return ob


def _error_dynamics(ctx, d):
    law = d.spec
    ob = ctx.decide(Obligation(
        f"error-dynamics-{law.name}", law.source, law.name,
        "The plant driven by the derived tau realises the chosen error dynamics (with any derived correction)",
        r"M\dot z = \text{chosen } M\dot z", d.closed_loop_z_dot, d.error_dynamics))
    if ob.verdict != "holds":
        ob.note = ("The residual is the realised M z_dot minus the chosen one: the derived forces do not drive "
                   "the plant along the error dynamics.")
    return ob


def initial_states(law, at):
    """{controller state: its declared initial value}: a number, or the pose coordinate it starts at,
    that coordinate's value in `at` (the target: a run that starts there)."""
    pose = {sym.name: sym for expr in law.chart.of_state.values() for sym in sp.sympify(expr).free_symbols}
    return {d.symbol: pose[d.initial].xreplace(at) if d.initial in pose else sp.Rational(d.initial)
            for d in law.states}


def _known_only(ctx, d):
    """The forces and the controller states' dynamics read no unknown parameter: their derivatives
    with respect to every unknown vanish identically (decided exactly, cross-checked numerically)."""
    law, unknowns = d.spec, sp.Matrix(ctx.model.unknowns)
    reads = sp.Matrix.vstack(d.tau, d.xc_dot) if law.xc else d.tau
    jac = reads.jacobian(unknowns).applyfunc(canonical)
    names = ", ".join(u.name for u in ctx.model.unknowns)
    ob = ctx.decide(Obligation(
        f"known-only-{law.name}", law.source, law.name,
        f"The law reads only what the controller knows: tau{' and x_c_dot' if law.xc else ''} do not depend on "
        f"the unknown {names}",
        r"\partial(\tau, \dot x_c) / \partial \theta_{\mathrm{unknown}} = 0", jac, sp.zeros(*jac.shape)))
    if ob.verdict != "holds":
        read = sorted(set().union(*(c.free_symbols for c in reads)) & set(ctx.model.unknowns), key=str)
        where = [f"{ctx.model.forces[i].name}" for i, c in enumerate(d.tau) if c.free_symbols & set(read)]
        ob.note = (f"The law reads the unknown {', '.join(s.name for s in read)} (in {', '.join(where) or 'x_c_dot'}):"
                   " a controller cannot compute it. The residual is the derivative of each force (then each "
                   "x_c_dot) with respect to each unknown; estimate the unknown with a controller state "
                   "(Law.estimates) or mark it known.")
    return ob


def _states_at_rest(ctx, d):
    """The controller states are at rest at the target at rest: x_c_dot = 0 there, at their initial
    values (so the target, with x_c at its initial value, is an equilibrium of the whole loop)."""
    law = d.spec
    at = {**law.target_point, **{v: 0 for v in ctx.model.nu}, **initial_states(law, law.target_point),
          **{u: 0 for u in ctx.model.unknowns}}
    rest = d.xc_dot.applyfunc(lambda c: canonical(c.xreplace(at)))
    ob = ctx.decide(Obligation(
        f"states-at-rest-{law.name}", law.source, law.name,
        "At the target, at rest, with no unknown disturbance, the controller states stay at their initial values: "
        "x_c_dot = 0 there",
        r"\dot x_c(q^\ast, \nu = 0, x_c(0)) = 0", rest, sp.zeros(*rest.shape)))
    if ob.verdict != "holds":
        ob.note = ("The residual is x_c_dot at the target at rest: a non-zero rate means the controller's memory "
                   "drifts at the target, which is then no equilibrium of the closed loop.")
    return ob


def _hurwitz_minors(coeffs):
    """The leading principal minors of the Hurwitz matrix of a_0 s^n + a_1 s^(n-1) + ... + a_n (a_0 > 0):
    all are > 0 exactly when every root has a negative real part (Routh-Hurwitz)."""
    n = len(coeffs) - 1
    a = lambda i: coeffs[i] if 0 <= i <= n else 0
    hurwitz = sp.Matrix(n, n, lambda i, j: a(2 * j - i + 1))
    return [hurwitz[:k, :k].det() for k in range(1, n + 1)]


def _linear_stable(ctx, d):
    """For an explicit law without a Lyapunov candidate: the closed loop (plant and controller states)
    linearized at the target at rest, at the spec's default parameters, gains and inputs, has every
    eigenvalue in the open left half-plane (Routh-Hurwitz on its characteristic polynomial, exact in
    rationals; cross-checked by the eigenvalues at 50 digits). Local exponential stability only."""
    import mpmath
    law, model = d.spec, ctx.model
    values = {**certify_vdot.scenario_values(ctx), **{i.symbol: sp.Rational(i.default or 0) for i in law.inputs}}
    unwrap = {w: w.args[0] for c in (law.chart.of_state or {}).values() for w in sp.sympify(c).atoms(Wrap)}
    of_state = {c: sp.sympify(e).xreplace(unwrap) for c, e in (law.chart.of_state or {}).items()}
    pose = [p.symbol for p in model.pose]
    eqs = [sp.Eq(of_state.get(c, c), v) for c, v in law.target_point.items()]
    sol = sp.solve([e.xreplace(values) for e in eqs], pose, dict=True)
    at = {**{p: 0 for p in pose}, **(sol[0] if sol else {}), **{v: 0 for v in model.nu}}
    at.update(initial_states(law, at))
    tau = d.tau.applyfunc(lambda c: c.xreplace(of_state))
    f = model.plant(tau).col_join(d.xc_dot.applyfunc(lambda c: c.xreplace(of_state)))
    x = sp.Matrix(list(model.s) + list(law.xc))
    jac = f.jacobian(x).xreplace({**values, **at}).applyfunc(sp.nsimplify).applyfunc(canonical)
    lam = sp.Symbol("lambda")
    coeffs = sp.Poly(jac.charpoly(lam).as_expr(), lam).all_coeffs()
    minors = [canonical(m) for m in _hurwitz_minors(coeffs)]
    holds = coeffs[0] > 0 and all(m > 0 for m in minors)
    with mpmath.workdps(50):
        eig = mpmath.eig(mpmath.matrix(jac.tolist()))[0]
    worst = max(mpmath.re(e) for e in eig)
    ob = Obligation(
        f"linear-stable-{law.name}", law.source, law.name,
        "No Lyapunov candidate is given: the closed loop with its controller states, linearized at the target at "
        "rest at the default parameters, gains and inputs, has every eigenvalue in the open left half-plane "
        "(Routh-Hurwitz, exact): the target is locally exponentially stable",
        r"\Delta_k(\det(\lambda I - \partial f / \partial x)) > 0,\ k = 1..n", sp.Matrix(minors), None)
    ob.verdict = "holds" if holds else "fails"
    ob.residual = sp.Matrix(minors)
    numeric = bool(worst < 0)
    ob.numeric_check = {"method": "mpmath.eig", "points": 1, "digits": 50,   # the one point: the defaults
                        "max_relative_value": f"max Re(lambda) = {mpmath.nstr(worst, 6)}",
                        "verdict": "holds" if numeric else "fails"}
    if numeric != holds:
        raise AssertionError(f"{ob.id}: Routh-Hurwitz says {ob.verdict}, the eigenvalues say {numeric}")
    ob.note = (f"The residual lists the {len(minors)} Hurwitz determinants of the characteristic polynomial; the "
               f"largest real part of an eigenvalue is {mpmath.nstr(worst, 6)} 1/s. Local only: the saturation and the "
               "anti-windup act away from the target, where no V is given to decide.")
    if not holds:
        bad = next(i + 1 for i, m in enumerate(minors) if not m > 0)
        ob.note = f"Hurwitz determinant {bad} is not > 0: an eigenvalue has a non-negative real part. " + ob.note
    return ob


# (id stem, obligation) in their order: the stem names the step derive reports while building it
_GENERIC = (("known-only", _known_only), ("vdot-target", _vdot), ("target-negative", _target_negative),
            ("tau-bounded", _tau_bounded), ("error-dynamics", _error_dynamics), ("states-at-rest", _states_at_rest))
_NEEDS_V = ("vdot-target", "target-negative")
