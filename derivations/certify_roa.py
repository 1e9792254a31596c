"""`roa-saturation-<law>`: the largest level c of {V <= c} on which no state asks for more than
the actuator limits |tau_i| <= L_i. There the saturation is never active, V-dot <= 0 holds, and
the set is invariant, so every start inside it converges without hitting a limit.

Each level is decided, when V and tau are quadratic polynomials (the Cartesian law), by the S-lemma
(derivations.certify_slemma: an exact rational certificate, not conservative), with z3's bisection
beside it under "z3"; otherwise by z3 (derivations.certify_smt) alone. Both work in the law's
coordinates and errors z, where V is a diagonal quadratic form for the laws here: its terms bound
every variable (|w| <= sqrt(c/a_w)), bounds z3 is given as extra facts (implied, so sound).
Bisection on c: the lower end is proved, the upper end has a validated state that asks for too
much, or the method gave up there (unknown, never counted as certified).

A law singular at e = 0 is refused: V does not contain e at fixed (angle, z), while the coefficient
of 1/e in tau does not vanish, so every level set holds states with tau as large as one likes.
"""
import math
import time
from functools import partial

import mpmath
import sympy as sp

from . import certify_interval, certify_slemma
from .algebra import canonical
from .backstepping import nu_to_z
from .certify_smt import TIMEOUT, Atom, Question, decide
from .certify_vdot import scenario_values, wrapped_angles
from .obligations import DIGITS

LEVEL_REL_TOL = sp.Rational(1, 50)   # bisection on c stops at (hi - lo) <= LEVEL_REL_TOL * hi
FIRST_LEVEL = sp.Integer(1)
SLEMMA_REL_TOL = sp.Rational(1, 1000)   # the same bisection by the S-lemma: its decisions take milliseconds
INTERVAL_REL_TOL = sp.Rational(1, 100)  # by branch and bound: seconds per level
MAX_DOUBLINGS = 30
MAX_HALVINGS = 30                    # no level proved down to FIRST_LEVEL / 2**MAX_HALVINGS: c* is reported as 0
FAMILY_EXPONENTS = range(1, 9)       # the witness family's distances e = 10^-k


def in_errors(ctx, derived, values):
    """V and tau in (q, z), at the scenario's values, then in the body-frame position when the
    heading drops out there (body_frame)."""
    sub = nu_to_z(derived.spec, ctx.model)
    v = canonical(derived.lyapunov.xreplace(sub).xreplace(values))
    tau = [canonical(t.xreplace(sub).xreplace(values)) for t in derived.tau]
    return body_frame(ctx.model, derived.spec, v, tau)


def pythagoras(expr, angle):
    """expr with sin(angle)^2 replaced by 1 - cos(angle)^2 throughout, inside |.| too (the remainder
    of its polynomial in sin(angle) by sin^2 + cos^2 - 1): an identity, so that a rotation's sin and
    cos cancel where they do (quadratic damping's |x cos psi + y sin psi - z_u| in the body frame)."""
    s, c = sp.Dummy("s", real=True), sp.Dummy("c", real=True)
    inner = expr.replace(lambda a: isinstance(a, sp.Abs), lambda a: sp.Abs(pythagoras(a.args[0], angle)))
    poly = sp.expand(inner.xreplace({sp.sin(angle): s, sp.cos(angle): c}))
    if not poly.has(s):
        return expr if inner == expr else inner
    if any(a.has(s) for a in poly.atoms(sp.Abs)):
        # sin(angle) stays inside a |.| (a current estimate's R(psi)^T V_hat): no polynomial in
        # sin(angle) to reduce; the rewrites inside the |.| are identities, so they are kept
        return inner
    return sp.expand(sp.rem(poly, s**2 + c**2 - 1, s)).xreplace({s: sp.sin(angle), c: sp.cos(angle)})


def body_frame(model, law, v, tau):
    """(x, y) = R(psi) (x_b, y_b) is a bijection for every psi, so a question over (x, y, psi) is
    the same question over (x_b, y_b, psi). When sin and cos of psi then vanish from V and tau
    (a model invariant under rotation), z3 gets two variables and the circle fewer."""
    x, y, psi = (d.symbol for d in model.pose)
    if not {x, y} <= set(law.coordinates):
        return v, tau
    xb, yb = sp.Symbol(f"{x.name}_b", real=True), sp.Symbol(f"{y.name}_b", real=True)
    rot = {x: sp.cos(psi) * xb - sp.sin(psi) * yb, y: sp.sin(psi) * xb + sp.cos(psi) * yb}
    v_b = canonical(pythagoras(v.xreplace(rot), psi))
    tau_b = [canonical(pythagoras(t.xreplace(rot), psi)) for t in tau]
    if any(psi in e.free_symbols for e in [v_b, *tau_b]):
        return v, tau
    return v_b, tau_b


def level_box(v, level):
    """{symbol: rational r} with |w| <= r on {V <= level}, when V is a sum of a_w w^2 with a_w > 0;
    None otherwise. sin and cos are in [-1, 1] whatever V is."""
    poly = sp.Poly(sp.expand(v), *sorted(v.free_symbols, key=lambda s: s.name))
    box = {}
    for monom, coeff in poly.terms():
        if sum(monom) != 2 or max(monom) != 2 or not coeff > 0:
            return None
        w = poly.gens[monom.index(2)]
        r = math.sqrt(float(level / coeff)) * (1 + 1e-9) + 1e-12
        box[w] = sp.Rational(r).limit_denominator(10**9)
        while box[w]**2 < level / coeff:    # rounded up, exactly
            box[w] += sp.Rational(1, 10**9)
    return box


def _box_atoms(box):
    return [Atom(w**2, "<=", r**2) for w, r in box.items()]


def decide_level(v, tau, level, limits, wrapped, timeout, stop_on_unknown=True):
    """Is there a state with V <= level asking |tau_i| > L_i for some i? One z3 decision per
    component and sign (a lower degree than tau_i^2 > L_i^2); the first sat (or unknown, when
    stop_on_unknown) ends it. Any unknown left makes the level unknown, never unsat."""
    box = level_box(v, level) or {}
    decisions = []
    for i, (t, lim) in enumerate(zip(tau, limits, strict=True)):
        for sign in (1, -1):
            q = Question([Atom(v, "<=", level), Atom(sign * t, ">", lim)], wrapped, _box_atoms(box))
            d = decide(q, timeout)
            decisions.append({"component": i, "sign": sign, **d.as_record()})
            if d.verdict == "sat" or (d.verdict == "unknown" and stop_on_unknown):
                return d.verdict, decisions
    return "unknown" if any(d["verdict"] == "unknown" for d in decisions) else "unsat", decisions


def step_record(level, verdict, decisions):
    """One decided level of a bisection, as the records hold it."""
    return {"level": str(level), "verdict": verdict, "seconds": round(sum(d["seconds"] for d in decisions), 4),
            "decisions": decisions}


def smallest_refuted(v, tau, limits, wrapped, decider, lo, hi, rel_tol):
    """Bisection between lo (not refuted) and hi (a validated witness) for the smallest level at
    which `decider` (as largest_level's) finds a validated witness: (level, steps). With c* below
    lo, the largest level that holds lies in [c*, level)."""
    steps = []
    while hi - lo > rel_tol * hi:
        mid = sp.nsimplify(sp.Float((lo + hi) / 2, 6), rational=True)
        verdict, decisions = decider(v, tau, mid, limits, wrapped)
        steps.append(step_record(mid, verdict, decisions))
        if verdict == "sat":
            hi = mid
        else:
            lo = mid
    return hi, steps


def bisect(ask, lo, hi, hi_verdict, rel_tol, go_on=lambda lo, hi: True):
    """Bisection between lo (proved) and hi (not): ask(level) -> verdict, `unsat` moving lo up; stops
    at (hi - lo) <= rel_tol * hi or when go_on(lo, hi) is false. (lo, hi, hi's verdict)."""
    while hi - lo > rel_tol * hi and go_on(lo, hi):
        mid = sp.nsimplify(sp.Float((lo + hi) / 2, 6), rational=True)
        verdict = ask(mid)
        if verdict == "unsat":
            lo = mid
        else:
            hi, hi_verdict = mid, verdict
    return lo, hi, hi_verdict


def largest_level(v, tau, limits, wrapped, timeout=TIMEOUT, keep_smtlib=True, *, decider=None,
                  rel_tol=LEVEL_REL_TOL):
    """c* by bisection: (c*, the smallest level not certified, its verdict, steps). Each level is
    decided by z3 (decide_level), or by `decider(v, tau, level, limits, wrapped)` with the same
    answer, (verdict, decisions): certify_slemma.decide_level."""
    steps = []

    def ask(level):
        if decider is None:
            verdict, decisions = decide_level(v, tau, level, limits, wrapped, timeout)
        else:
            verdict, decisions = decider(v, tau, level, limits, wrapped)
        if not keep_smtlib:
            for d in decisions:
                if "smtlib" in d:
                    d["smtlib"] = f"{len(d['smtlib'])} characters"
        steps.append(step_record(level, verdict, decisions))
        return verdict

    lo, hi, hi_verdict = sp.Integer(0), None, None
    level = FIRST_LEVEL
    for _ in range(MAX_DOUBLINGS):
        verdict = ask(level)
        if verdict == "unsat":
            lo, level = level, 2 * level
        else:
            hi, hi_verdict = level, verdict
            break
    if hi is None:
        return {"verdict": "unbounded", "c_star": str(lo), "steps": steps}
    smallest = FIRST_LEVEL / 2**MAX_HALVINGS
    # with lo = 0 the relative tolerance is never met: the search stops at the smallest level instead
    lo, hi, hi_verdict = bisect(ask, lo, hi, hi_verdict, rel_tol, lambda lo, hi: lo > 0 or hi > smallest)
    out = {"verdict": "certified" if lo > 0 else "none", "c_star": str(lo), "c_star_float": float(lo),
           "not_certified_at": str(hi), "not_certified_verdict": hi_verdict, "steps": steps}
    if lo == 0:
        out["message"] = (f"no level certified: {hi_verdict} at every level tried, down to c = {float(hi):.3g}"
                          + (" (z3 gave up: a longer --timeout may decide)" if hi_verdict == "unknown" else
                             " (a state asking for more than the limits at each)"))
    return out


def initial_set(ctx, derived, values, c_star):
    """The starts at rest, heading 0 (every angle and velocity 0) inside {V <= c*}: V there is a
    quadratic form in the positions (unit m), given with its semi-axes when it is diagonal."""
    law = derived.spec
    positions = [c.symbol for c in law.chart.coordinates if c.unit == "m" and c.symbol in law.coordinates]
    rest = {s: 0 for s in law.coordinates if s not in positions}
    rest.update({n: 0 for n in ctx.model.nu})
    rest.update({i.symbol: 0 for i in law.inputs})
    v0 = canonical(derived.lyapunov.xreplace(values).xreplace(rest))
    poly = sp.Poly(sp.expand(v0), *positions)
    axes = {}
    for p in positions:
        a = poly.coeff_monomial(p**2)
        axes[p.name] = float(sp.sqrt(sp.Rational(c_star) / a)) if a > 0 else None
    diagonal = all(sum(m) == 2 and max(m) == 2 for m in poly.monoms())
    return {"positions": [p.name for p in positions], "v_at_rest": sp.sstr(v0, order="lex"),
            "level": c_star, "semi_axes": axes if diagonal else None,
            "set": f"{sp.sstr(v0, order='lex')} <= {c_star}"}


def _coefficients(ctx, derived, values):
    """tau in (q, z) and its coefficient of 1/e: lim e->0 e*tau, component by component."""
    dist = derived.spec.singular[0]
    sub = nu_to_z(derived.spec, ctx.model)
    tau_z = [canonical(t.xreplace(sub).xreplace(values)) for t in derived.tau]
    return tau_z, [canonical(sp.cancel(canonical(dist * t)).subs(dist, 0)) for t in tau_z]


def family_point(ctx, derived, values, level, wrapped, timeout):
    """z3: an (angle, z) with V <= level where some coefficient of 1/e is non-zero (V has no e)."""
    sub = nu_to_z(derived.spec, ctx.model)
    v_z = canonical(derived.lyapunov.xreplace(sub).xreplace(values))
    _, coef = _coefficients(ctx, derived, values)
    nonzero = [c for c in coef if c != 0]
    if not nonzero:
        return decide(Question([Atom(sp.Integer(1), "<", 0)]), timeout)   # unsat: tau is bounded
    return decide(Question([Atom(v_z, "<=", level), Atom(sum(c**2 for c in nonzero), ">", 0)], wrapped), timeout)


def unbounded_family(ctx, derived, values, witness_state):
    """The coefficient of 1/e in tau written in (q, z), and tau along e = 10^-k at the witness's
    angle and z: e*tau_i tends to that coefficient, so |tau_i| grows as 1/e."""
    law = derived.spec
    dist = law.singular[0]
    sub = nu_to_z(law, ctx.model)
    tau_z, coef = _coefficients(ctx, derived, values)
    v_z = canonical(derived.lyapunov.xreplace(sub).xreplace(values))
    fixed = {s: mpmath.mpf(witness_state[s.name]) for s in set().union(*[t.free_symbols for t in tau_z]) - {dist}
             if s.name in witness_state}
    rows = []
    with mpmath.workdps(DIGITS + 15):
        for k in FAMILY_EXPONENTS:
            e_k = mpmath.mpf(10) ** (-k)
            at = {**fixed, dist: e_k}
            tau_vals = [sp.lambdify(sorted(at, key=lambda s: s.name), t, "mpmath")(
                *[at[s] for s in sorted(at, key=lambda s: s.name)]) for t in tau_z]
            coef_vals = [sp.lambdify(sorted(at, key=lambda s: s.name), c, "mpmath")(
                *[at[s] for s in sorted(at, key=lambda s: s.name)]) for c in coef]
            rows.append({"e": f"1e-{k}", "tau": [mpmath.nstr(t, 12) for t in tau_vals],
                         "e_times_tau": [mpmath.nstr(e_k * t, 12) for t in tau_vals],
                         "coefficient": [mpmath.nstr(c, 12) for c in coef_vals]})
        v_at = sp.lambdify(sorted(fixed, key=lambda s: s.name), v_z.subs(dist, 1), "mpmath")(
            *[fixed[s] for s in sorted(fixed, key=lambda s: s.name)]) if dist not in v_z.free_symbols else None
    return {"distance": dist.name, "coefficient_of_1_over_e": [sp.sstr(c, order="lex") for c in coef],
            "v_depends_on_distance": dist in v_z.free_symbols,
            "fixed": {s.name: mpmath.nstr(x, 12) for s, x in sorted(fixed.items(), key=lambda t: t[0].name)},
            "v_on_family": None if v_at is None else mpmath.nstr(v_at, 12), "family": rows}


def _consistent(slemma, z3_res):
    """Two sound methods cannot disagree: a level z3 proved is below every level where the S-lemma
    has an exactly checked witness, and the other way round."""
    for a, b in ((slemma, z3_res), (z3_res, slemma)):
        proved = [sp.Rational(s["level"]) for s in a["steps"] if s["verdict"] == "unsat"]
        refuted = [sp.Rational(s["level"]) for s in b["steps"] if s["verdict"] == "sat"]
        if proved and refuted and max(proved) >= min(refuted):
            raise RuntimeError(f"certificates disagree: level {max(proved)} proved, {min(refuted)} has a witness")


def certify(ctx, derived, limits, timeout=TIMEOUT, probe_level=sp.Rational(1, 10**6), with_slemma=True,
            with_z3=True):
    law = derived.spec
    values = scenario_values(ctx)
    t0 = time.perf_counter()
    v, tau = in_errors(ctx, derived, values)
    wrapped = wrapped_angles(law)
    record = {"id": f"roa-saturation-{law.name}", "law": law.name,
              "limits": [str(x) for x in limits], "forces": [f.name for f in ctx.model.forces],
              "units": [f.unit for f in ctx.model.forces], "lyapunov_in_errors": sp.sstr(v, order="lex")}
    if law.singular:
        record["claim"] = "no level {V <= c}, c > 0, keeps |tau_i| <= L_i"
        # the smallest level probed: sat there means sat at every larger level (the sets are nested)
        verdict, decisions = decide_level(v, tau, probe_level, limits, wrapped, timeout, stop_on_unknown=False)
        witness = next((d["witness"] for d in decisions if d["verdict"] == "sat"), None)
        record.update({"probe_level": str(probe_level), "probe_verdict": verdict, "decisions": decisions})
        if verdict == "sat":
            record["witness_beyond_limits"] = witness
            point = family_point(ctx, derived, values, probe_level, wrapped, timeout)
            record["family_point"] = point.as_record()
            if point.verdict == "sat":
                record["family"] = unbounded_family(ctx, derived, values, point.witness)
            record["verdict"] = "fails"
        else:
            record["verdict"] = "unknown"
    elif with_slemma and certify_slemma.applies(v, tau):
        # V and tau quadratic: the S-lemma decides each level exactly (certify_slemma), z3 beside it
        t1 = time.perf_counter()
        res = largest_level(v, tau, limits, wrapped, decider=certify_slemma.decide_level, rel_tol=SLEMMA_REL_TOL)
        res["method_seconds"] = round(time.perf_counter() - t1, 3)     # "seconds" is the whole record's
        record.update(res)
        record.update({"method": certify_slemma.METHOD, "rel_tol": str(SLEMMA_REL_TOL)})
        if with_z3:
            t1 = time.perf_counter()
            z = largest_level(v, tau, limits, wrapped, timeout)
            z["seconds"] = round(time.perf_counter() - t1, 3)
            record["z3"] = z
            _consistent(res, z)
    elif certify_interval.applies(v, tau, level_box(v, FIRST_LEVEL)):
        # V diagonal quadratic, tau with |.| (quadratic damping): branch and bound on intervals,
        # z3 asked beside it at the two levels that bracket c*
        t1 = time.perf_counter()
        res = largest_level(v, tau, limits, wrapped, decider=partial(certify_interval.decide_level, box_of=level_box),
                            rel_tol=INTERVAL_REL_TOL)
        res["method_seconds"] = round(time.perf_counter() - t1, 3)
        record.update(res)
        record.update({"method": certify_interval.METHOD, "rel_tol": str(INTERVAL_REL_TOL)})
        refuted = [sp.Rational(st["level"]) for st in res["steps"] if st["verdict"] == "sat"]
        if res["verdict"] == "certified" and refuted:
            # the upper end: the smallest level with a validated witness, above the last one not refuted
            unrefuted = max(sp.Rational(st["level"]) for st in res["steps"] if st["verdict"] != "sat")
            witness_decider = partial(certify_interval.decide_level, box_of=level_box,
                                      max_boxes=certify_interval.WITNESS_BOXES)
            level, steps = smallest_refuted(v, tau, limits, wrapped, witness_decider, unrefuted, min(refuted),
                                            INTERVAL_REL_TOL / 10)
            record["refuted_at"] = str(level)
            record["witness_steps"] = steps
        if with_z3 and res["verdict"] in ("certified", "none"):
            t1 = time.perf_counter()
            steps = []
            for level in (res["c_star"], res["not_certified_at"]):
                if sp.Rational(level) > 0:
                    steps.append(step_record(level, *decide_level(v, tau, sp.Rational(level), limits, wrapped,
                                                                  timeout)))
            record["z3"] = {"steps": steps, "seconds": round(time.perf_counter() - t1, 3),
                            "c_star": next((st["level"] for st in steps if st["verdict"] == "unsat"), "0")}
            _consistent(res, record["z3"])
    else:
        res = largest_level(v, tau, limits, wrapped, timeout)
        record.update(res)
        record["method"] = "z3"
    if not law.singular:     # a bisection on c by one of the three methods above
        record["claim"] = "largest c with |tau_i| <= L_i on {V <= c}"
        record["verdict"] = "holds" if res["verdict"] == "certified" else res["verdict"]
        if res["verdict"] == "certified":
            record["initial_set"] = initial_set(ctx, derived, values, res["c_star"])
    record["seconds"] = round(time.perf_counter() - t0, 3)
    return record
