"""`v2dot-nonpositive-<law>`: is V-dot <= 0 at every state (every state with e > 0 for a law
singular at e = 0)? Decided by z3 over the polynomialized V-dot (derivations.certify_smt), at the
scenario's gains and with the gains and parameters as free positive symbols. Where V-dot can be
positive, the region is bounded by bisection on the distance: the largest e at which V-dot > 0
is possible, overall and with the angle and |z| pinned.
"""
import dataclasses
import random
import time
import zlib

import mpmath
import sympy as sp

from .algebra import canonical, negative_sum_of_squares
from .certify_smt import RELAXATION_FACTS, SOLVER, TIMEOUT, Atom, Question, decide, z3_version
from .obligations import DIGITS, POINTS, Obligation, magnitude
from .spec import Wrap, wrap_value

REL_TOL = sp.Rational(1, 1000)    # bisection stops when (hi - lo) <= REL_TOL * hi
MAX_DOUBLINGS = 30                # the search for a distance beyond which V-dot <= 0



def wrapped_angles(law):
    """The law's coordinates that are angles wrapped to (-pi, pi]: a chart coordinate defined as
    Wrap(...), or an angle (rad) of the built-in polar chart (theta and phi come from atan2 and wrap)."""
    out = set()
    for c in law.chart.coordinates:
        if c.symbol not in law.coordinates:
            continue
        if law.chart.polar and c.unit == "rad":
            out.add(c.symbol)
        elif law.chart.of_state and isinstance(law.chart.of_state.get(c.symbol), Wrap):
            out.add(c.symbol)
    return frozenset(out)


def scenario_values(ctx):
    """{symbol: Rational} of the spec's parameters and gains (its defaults TOML)."""
    named = {**ctx.defaults_params, **ctx.defaults_gains}
    decls = list(ctx.model.parameters) + [g for law in ctx.spec.laws for g in law.gains]
    return {d.symbol: sp.Rational(named[d.name]) for d in decls if d.name in named}


def _verdict(decision):
    return {"unsat": "holds", "sat": "fails", "unknown": "unknown"}[decision.verdict]


def relaxed_wraps(expr):
    """expr with each Wrap(a) of the law's own (an angle error to a controller state's reference, say)
    replaced by a fresh variable wrap_i in (-pi, pi]: a relaxation (wrap_i is free of a), so an unsat
    is a proof and a sat is checked against wrap(a) at its witness (relaxed_witness_holds).
    (expr relaxed, {variable: a})."""
    found = sorted(expr.atoms(Wrap), key=sp.default_sort_key)
    taken = {s.name for s in expr.free_symbols}
    fresh = {w: sp.Symbol(f"wrap_{i}", real=True) for i, w in enumerate(found)}
    clash = sorted(f.name for f in fresh.values() if f.name in taken)
    if clash:
        raise ValueError(f"cannot relax Wrap(...) to {', '.join(clash)}: the name is the spec's own")
    return expr.xreplace(fresh), {f: w.args[0] for w, f in fresh.items()}


def relaxed_witness_holds(witness, relaxed, digits=DIGITS):
    """Whether a witness of the relaxed question is a state: each wrap_i equals wrap(a) of the others.
    A witness that leaves a variable of some a unset (V-dot holds it only inside the Wrap) is not
    judged one: no state is constructed for it, so the caller says "unknown"."""
    with mpmath.workdps(digits + 10):
        at = {sp.Symbol(k, real=True): sp.Rational(v) for k, v in witness.items()}
        for var, arg in relaxed.items():
            if not sp.sympify(arg).free_symbols <= set(at):
                return False
            wrapped = wrap_value(mpmath.mpf(sp.N(sp.sympify(arg).xreplace(at), digits + 10)))
            if abs(mpmath.mpf(sp.N(at[var], digits + 10)) - wrapped) > mpmath.mpf(10) ** (-digits // 2):
                return False
    return True


def nonpositive(ctx, derived, values=None, timeout=TIMEOUT):
    """One decision: is there a state with V-dot > 0? `values` fixes parameters and gains. A law's own
    Wrap(...) is decided through relaxed_wraps: a witness that is no state is "unknown", not "sat"."""
    law = derived.spec
    v_dot = derived.v_dot if values is None else derived.v_dot.xreplace(values)
    v_dot, relaxed = relaxed_wraps(v_dot)
    d = decide(Question([Atom(v_dot, ">", 0)], wrapped_angles(law) | frozenset(relaxed)), timeout)
    if d.verdict == "sat" and relaxed and not relaxed_witness_holds(d.witness, relaxed):
        d = dataclasses.replace(d, verdict="unknown", witness=None, values=None,
                                reason="the relaxed question's witness is no state: its wrap_i is not wrap(...) there")
    return d


def _bisect_distance(v_dot, dist, wrapped, pins, timeout):
    """Largest distance at which V-dot > 0 is possible: lo has a validated witness, hi is proved
    (no state with distance >= hi has V-dot > 0). Returns a record with every decision's time."""
    steps = []

    def ask(level):
        q = Question([Atom(v_dot, ">", 0), Atom(dist, ">=", level)] + pins, wrapped)
        d = decide(q, timeout)
        steps.append({"distance_at_least": str(level), "verdict": d.verdict, "seconds": round(d.seconds, 4),
                      "witness": d.witness, "spurious_candidates": len(d.spurious)})
        return d

    first = decide(Question([Atom(v_dot, ">", 0)] + pins, wrapped), timeout)
    steps.append({"distance_at_least": "0", "verdict": first.verdict, "seconds": round(first.seconds, 4),
                  "witness": first.witness, "spurious_candidates": len(first.spurious)})
    if first.verdict != "sat":
        return {"verdict": first.verdict, "steps": steps, "smtlib": first.smtlib}
    lo = sp.Rational(first.witness[dist.name])
    hi = None
    for _ in range(MAX_DOUBLINGS):
        level = 2 * lo
        d = ask(level)
        if d.verdict == "sat":
            lo = max(lo, sp.Rational(d.witness[dist.name]))
        elif d.verdict == "unsat":
            hi = level
            break
        else:
            return {"verdict": "unknown", "lo": str(lo), "steps": steps, "smtlib": d.smtlib}
    if hi is None:
        return {"verdict": "unbounded", "lo": str(lo), "steps": steps}
    smtlib = ""
    while hi - lo > REL_TOL * hi:
        mid = (lo + hi) / 2
        mid = sp.nsimplify(sp.Float(mid, 8), rational=True)   # short numbers in the formulas
        d = ask(mid)
        smtlib = d.smtlib
        if d.verdict == "sat":
            lo = max(mid, sp.Rational(d.witness[dist.name]))
        elif d.verdict == "unsat":
            hi = mid
        else:
            return {"verdict": "unknown", "lo": str(lo), "hi": str(hi), "steps": steps, "smtlib": d.smtlib}
    return {"verdict": "bounded", "lo": str(lo), "hi": str(hi), "lo_float": float(lo), "hi_float": float(hi),
            "steps": steps, "last_smtlib": smtlib}


def region(ctx, derived, values, timeout=TIMEOUT, pinned=()):
    """Where V-dot > 0 for a law singular at its distance: the largest distance overall, and with
    each wrapped angle's |.| and |z| pinned to the (|angle|, |z|) pairs of `pinned` (slow: z3 often
    times out on these, so make certify asks for none)."""
    law = derived.spec
    if not law.singular:
        return None
    dist = law.singular[0]
    v_dot = derived.v_dot.xreplace(values)
    wrapped = wrapped_angles(law)
    z = sp.Matrix(ctx.model.z)
    out = {"distance": dist.name, "overall": _bisect_distance(v_dot, dist, wrapped, [], timeout), "pinned": []}
    for ang, rho in pinned:
        pins = [Atom(a**2, "<=", ang**2) for a in wrapped] + [Atom(a**2, ">=", ang**2) for a in wrapped]
        pins += [Atom((z.T * z)[0], "<=", rho**2), Atom((z.T * z)[0], ">=", rho**2)]
        res = _bisect_distance(v_dot, dist, wrapped, pins, timeout)
        res.update({"abs_angle": str(ang), "abs_z": str(rho), "angles": sorted(a.name for a in wrapped)})
        out["pinned"].append(res)
    return out


def certify(ctx, derived, timeout=TIMEOUT, with_region=True):
    """The obligation record of one law: the scenario decision, the symbolic one, the region."""
    law = derived.spec
    values = scenario_values(ctx)
    t0 = time.perf_counter()
    at_scenario = nonpositive(ctx, derived, values, timeout)
    symbolic = nonpositive(ctx, derived, None, timeout)
    domain = f"every state with {law.singular[0]} > 0" if law.singular else "every state"
    record = {
        "id": f"v2dot-nonpositive-{law.name}", "law": law.name,
        "claim": f"V-dot <= 0 at {domain}",
        "v_dot": sp.sstr(derived.v_dot, order="lex"),
        "wrapped_angles": sorted(a.name for a in wrapped_angles(law)),
        "verdict": _verdict(at_scenario),
        "at_scenario": {**at_scenario.as_record(), "scenario_values": {s.name: str(v) for s, v in values.items()}},
        "symbolic": {**symbolic.as_record(), "verdict_obligation": _verdict(symbolic)},
    }
    if with_region and at_scenario.verdict == "sat" and law.singular:
        record["region"] = region(ctx, derived, values, timeout)
    record["seconds"] = round(time.perf_counter() - t0, 3)
    return record


# --------------------------------------------------------------------------- the obligation of `make derive`
def _by_structure(derived):
    """V-dot <= 0 without z3: V-dot equals the target identically (the residual of vdot-target is
    exactly 0) and the target has the sign structure of target-negative. z3 times out on V-dots
    whose |.| and trigonometric relations expand into many monomials (a damping cancelled at the
    virtual control, derivations/damping.py); the structure is the Lyapunov argument itself."""
    law = derived.spec
    return (law.target is not None and derived.residual == 0 and not derived.correction_failure
            and negative_sum_of_squares(law.target) is not None)


def _untimed(x):
    """A record without its "seconds" entries: generated files hold no times (they vary by run;
    `make certify` keeps them in out/certificates.json)."""
    if isinstance(x, dict):
        return {k: _untimed(v) for k, v in x.items() if k != "seconds"}
    if isinstance(x, list):
        return [_untimed(v) for v in x]
    return x


def _sampled_sign(ctx, v_dot, id_):
    """The independent cross-check: V-dot at DIGITS digits at POINTS random states of the spec's
    sampler (scenario values fixed). Returns (largest V-dot / (1 + |V-dot|), where, how many > 0)."""
    syms = sorted(v_dot.free_symbols, key=lambda t: t.name)
    f = sp.lambdify(syms, v_dot, modules="mpmath")
    rng = random.Random(zlib.crc32(id_.encode()))
    tol = mpmath.mpf(10) ** (-(DIGITS - 5))
    worst, where, positive = None, None, 0
    with mpmath.workdps(DIGITS + 15):
        for _ in range(POINTS):
            pt = [ctx.sampler.draw(t, rng) for t in syms]
            val = f(*pt)
            rel = val / (1 + abs(val))
            if rel > tol:
                positive += 1
            if worst is None or rel > worst:
                worst, where = rel, pt
    return worst, {t.name: mpmath.nstr(x, 12) for t, x in zip(syms, where, strict=True)}, positive


def obligation(ctx, derived, timeout=TIMEOUT):
    """`v2dot-nonpositive-<law>` as a proof obligation of `make derive` (PROOFS.md, proofs.json):
    the verdict at the scenario's values decided by z3, cross-checked by sampling at DIGITS digits.
    An unsat that sampling contradicts stops the derivation, as an identity verdict does."""
    law = derived.spec
    record = certify(ctx, derived, timeout)
    ob = Obligation(
        record["id"], f"{law.source}; Lyapunov argument (z3)", law.name,
        f"{record['claim']}, at the scenario's parameters and gains (z3, "
        "over the polynomialized V-dot; unsat is a proof)",
        r"\dot V \le 0", derived.v_dot, sp.Integer(0))
    v_dot = derived.v_dot.xreplace(scenario_values(ctx))
    worst, where, positive = _sampled_sign(ctx, v_dot, ob.id)
    ob.verdict = record["verdict"]
    if ob.verdict == "holds" and positive:
        raise AssertionError(f"{ob.id}: z3 proves V-dot <= 0, mpmath finds V-dot > 0 at {where}")
    if ob.verdict == "unknown" and positive:
        ob.verdict = "fails"         # a sampled state at DIGITS digits is a counterexample too
    by_structure = ob.verdict == "unknown" and _by_structure(derived)
    if by_structure:
        ob.verdict = "holds"
    witness = record["at_scenario"]["witness"]
    ob.numeric_check = {"method": "mpmath", "points": POINTS, "digits": DIGITS, "positive_points": positive,
                        "max_relative_value": magnitude(worst) if worst > 0 else "<= 0",
                        "verdict": "unknown" if ob.verdict == "unknown" else
                        ("fails" if positive or witness else "holds")}
    if ob.verdict == "fails":
        # the part of V-dot outside the negative target form: what can make it positive
        ob.residual = canonical(derived.v_dot - law.target)
        ob.counterexample = ({"point": witness, "V_dot": record["at_scenario"]["values"]["0"],
                              "validated_digits": DIGITS} if witness else {"point": where, "sampled": True})
        at = ", ".join(f"{k} = {v}" for k, v in (witness or ob.counterexample["point"]).items())
        ob.note = (f"z3 finds V-dot = {float(record['at_scenario']['values']['0']):.4g} > 0 at {at} "
                   f"(validated at {DIGITS} digits)"
                   if witness else f"V-dot > 0 at {positive} of {POINTS} sampled states, e.g. {at}")
        overall = record.get("region", {}).get("overall", {})
        if overall.get("verdict") == "bounded":
            ob.note += (f"; V-dot > 0 is possible only for {record['region']['distance']} < "
                        f"{float(sp.Rational(overall['hi'])):.4g} (proved)")
        ob.note += "."
    elif by_structure:
        ob.note = (f"z3 gave up on the expanded V-dot ({record['at_scenario'].get('reason') or 'unknown'}); V-dot <= 0 "
                   f"follows from vdot-target-{law.name} (V-dot - target reduces to 0 modulo the trigonometric and "
                   f"|.| relations) and target-negative-{law.name} (the target is -sum c_i w_i^2, each c_i >= 0 by "
                   "its form), and no sampled state has V-dot > 0.")
    elif ob.verdict == "unknown":
        ob.note = f"z3 gave up ({record['at_scenario'].get('reason') or 'unknown'}) and no sampled state has V-dot > 0."
    ob.certificate = _untimed({k: record[k] for k in ("at_scenario", "symbolic", "region", "wrapped_angles")
                               if k in record})
    ob.certificate.update({"solver": SOLVER, "version": z3_version(), "timeout_seconds": timeout,
                           "relaxation": list(RELAXATION_FACTS)})
    if by_structure:
        ob.certificate["decided_by"] = f"vdot-target-{law.name} and target-negative-{law.name} (z3: unknown)"
    return ob
