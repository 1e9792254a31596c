"""`roa-saturated-<law>`: a region of attraction where the saturation is active. roa-saturation's
c* bounds the set on which no force reaches its limit; this obligation looks beyond it, at the
forces the vehicle applies, sigma_i = clip(tau_i, -L_i, L_i).

Along the plant driven by sigma, V-dot differs from the designed one only through nu-dot, which is
affine in the force (M nu_dot = sigma - C nu - D nu), so

    V-dot_sat = V-dot(tau) + sum_i g_i (sigma_i - tau_i),   g = M^-1 grad_nu V,

exactly, with V-dot(tau) the derived V-dot of the law (its target where vdot-target-<law> holds:
the residual is 0). The claim decided is: V-dot_sat < 0 at every state with c* <= V <= C. Then
{V <= C} is invariant, V falls at a rate bounded away from 0 on that compact shell until the state
enters {V <= c*}, where no force is clipped and roa-saturation's argument takes over: every start
in {V <= C} converges, the thrusters saturated on the way.

Each C is decided by branch and bound on intervals (derivations.certify_interval's enclosures) over
the box of {V <= C}:
- a box with V's lower bound above C, or its upper bound below c*, is dropped (outside the shell,
  or inside the set roa-saturation certified);
- a box whose enclosure of V-dot_sat lies below 0 is proved. sigma - tau is a non-increasing
  function of tau, so over tau's enclosure [a, b] it lies in [s(b), s(a)], s(t) = min(0, L - t) +
  max(0, -L - t), each end rounded outward;
- otherwise the box's centre, if in the shell with V-dot_sat >= 0 in doubles, is checked exactly in
  V and at DIGITS digits in V-dot_sat (with the true clip): validated, C is refuted (`sat`);
  else the box is split across its widest side.
After MAX_BOXES boxes, SLSQP maximizes V-dot_sat on the shell from the most positive open boxes'
centres; a maximizer at V-dot_sat >= 0 is checked the same way, or C is `unknown`. Bisection on C
from 2 c* up: the largest C proved, the smallest refuted.
"""
import time

import numpy as np
import sympy as sp

from . import certify_interval as iv
from .algebra import canonical
from .backstepping import nu_to_z
from .certify_roa import bisect, body_frame, initial_set, level_box
from .certify_vdot import scenario_values, wrapped_angles
from .obligations import DIGITS

METHOD = "interval branch and bound on V-dot under the clipped forces"
REL_TOL = sp.Rational(1, 100)      # bisection on C stops at (hi - lo) <= REL_TOL * hi
MAX_DOUBLINGS = 12                 # C up to 2^12 c*
MAX_BOXES = 4_000_000              # boxes per level, at most: then a local search
LOCAL_STARTS = 16


def pieces(ctx, derived, values):
    """(V, rate, g, tau) in the errors at the scenario's values, in the body frame when the heading
    drops out there (certify_roa.body_frame): V-dot_sat = rate + sum_i g_i (clip(tau_i) - tau_i)."""
    law, model = derived.spec, ctx.model
    sub = nu_to_z(law, model)
    grad = sp.Matrix([sp.diff(derived.lyapunov, n) for n in model.nu])
    g = sp.Matrix(model.mass).inv() * grad        # M symmetric: grad^T M^-1 (sigma - tau) = g . (sigma - tau)
    residual_zero = law.target is not None and canonical(derived.residual) == 0
    rate = law.target if residual_zero else derived.v_dot      # in (q, z) both
    v = canonical(derived.lyapunov.xreplace(sub).xreplace(values))
    tau = [canonical(t.xreplace(sub).xreplace(values)) for t in derived.tau]
    g = [canonical(x.xreplace(sub).xreplace(values)) for x in g]
    rate = canonical(sp.sympify(rate).xreplace(values))
    n = len(tau)
    v_b, rest = body_frame(model, law, v, [*tau, rate, *g])
    return v_b, rest[n], rest[n + 1:], rest[:n], "target" if residual_zero else "v_dot"


def _s_bounds(t_lo, t_hi, lim):
    """Outward bounds of s(t) = clip(t, -L, L) - t over [t_lo, t_hi]: s is non-increasing."""
    l_lo, l_hi = iv._const(lim)
    low = np.minimum(0.0, iv._down(l_lo - t_hi)) + np.maximum(0.0, iv._down(-l_hi - t_hi))
    high = np.minimum(0.0, iv._up(l_hi - t_lo)) + np.maximum(0.0, iv._up(-l_lo - t_lo))
    return low, high


def _rate_below_zero(env, memo, count, rate, g, tau, limits, exact):
    """Per box: is the enclosure of V-dot_sat below 0? Where tau_i's enclosure lies wholly below -L_i,
    within the limits or above L_i, clip(tau_i) - tau_i is the polynomial -L_i - tau_i, 0 or
    L_i - tau_i, and enters V-dot_sat's expression before it is enclosed (so rate's -k z_i^2 meets the
    +k z_i^2 of g_i (L_i - tau_i) symbolically, not as two intervals); only a tau_i whose enclosure
    crosses a limit is bounded by g_i times [s(b), s(a)]. `exact` caches each pattern's expression."""
    cls = np.empty((len(tau), count), dtype=np.int8)
    straddle = []
    for i, (ti, lim) in enumerate(zip(tau, limits, strict=True)):
        t_lo, t_hi = iv.enclosure(ti, env, memo)
        l_lo, l_hi = iv._const(lim)
        cls[i] = np.where(t_hi < -l_hi, -1, np.where((t_lo >= -l_lo) & (t_hi <= l_lo), 0,
                                                     np.where(t_lo > l_hi, 1, 2)))
        straddle.append(iv._mul(iv.enclosure(g[i], env, memo), _s_bounds(t_lo, t_hi, lim))[1])
    ok = np.zeros(count, dtype=bool)
    patterns, which = np.unique(cls.T, axis=0, return_inverse=True)
    for k, pattern in enumerate(patterns):
        key = tuple(int(c) for c in pattern)
        if key not in exact:
            expr = rate + sum(g[i] * ((-limits[i] - tau[i]) if c == -1 else (limits[i] - tau[i]))
                              for i, c in enumerate(key) if c in (-1, 1))
            exact[key] = sp.expand(expr)
        rows = np.flatnonzero(which.ravel() == k)
        sub = {s: (lo[rows], hi[rows]) for s, (lo, hi) in env.items()}
        hi_ = iv.enclosure(exact[key], sub)[1]
        for i, c in enumerate(key):
            if c == 2:
                hi_ = iv._up(hi_ + straddle[i][rows])
        ok[rows] = hi_ < 0
    return ok


def _value(rate, g, tau, limits, point):
    """V-dot_sat at the rational point, at DIGITS digits, with the exact clip."""
    out = sp.N(rate.xreplace(point), DIGITS)
    for gi, ti, lim in zip(g, tau, limits, strict=True):
        t = sp.N(ti.xreplace(point), DIGITS)
        out += sp.N(gi.xreplace(point), DIGITS) * (min(max(t, -lim), lim) - t)
    return out


def _validated(v, rate, g, tau, limits, inner, level, point):
    """The witness record when the rational point is in the shell with V-dot_sat >= 0, else None."""
    vv = v.xreplace(point)
    if not inner <= vv <= level:
        return None
    val = _value(rate, g, tau, limits, point)
    return {"point": point, "v": vv, "v_dot_sat": val} if val >= 0 else None


def _functions(names, v, rate, g, tau, limits):
    v_f = sp.lambdify([names], v, "numpy")
    r_f = sp.lambdify([names], rate, "numpy")
    g_f = [sp.lambdify([names], x, "numpy") for x in g]
    t_f = [sp.lambdify([names], x, "numpy") for x in tau]
    lims = [float(x) for x in limits]

    def vdot_f(cols, size):
        out = iv.at(r_f, cols, size)
        for gf, tf, lim in zip(g_f, t_f, lims, strict=True):
            t = iv.at(tf, cols, size)
            out = out + iv.at(gf, cols, size) * (np.clip(t, -lim, lim) - t)
        return out
    return v_f, vdot_f


def decide_shell(v, rate, g, tau, limits, wrapped, inner, level, max_boxes=MAX_BOXES):
    """Is there a state with inner <= V <= level and V-dot_sat >= 0? (verdict, [one record]): unsat
    a proof, sat with a validated witness, unknown after max_boxes boxes and the local search."""
    t0 = time.perf_counter()
    names, lo, hi = iv._box_bounds(level_box(v, level), set(wrapped))
    scale = hi - lo
    c_hi, c_in = iv._up(np.float64(float(level))), iv._down(np.float64(float(inner)))
    v_f, vdot_f = _functions(names, v, rate, g, tau, limits)
    exact = {}
    boxes_lo, boxes_hi = lo[None, :], hi[None, :]
    seen = proved = dropped = covered = rounds = 0
    verdict, witness, local = "unsat", None, False
    while boxes_lo.shape[0]:
        if seen >= max_boxes:
            verdict = "unknown"
            break
        blo, bhi = boxes_lo[:iv.BATCH], boxes_hi[:iv.BATCH]
        rest_lo, rest_hi = boxes_lo[iv.BATCH:], boxes_hi[iv.BATCH:]
        seen += blo.shape[0]
        env = {s: (blo[:, j], bhi[:, j]) for j, s in enumerate(names)}
        memo = {}
        v_lo, v_hi = iv.enclosure(v, env, memo)
        outside, inside = v_lo > c_hi, v_hi < c_in
        ok = _rate_below_zero(env, memo, blo.shape[0], rate, g, tau, limits, exact)
        keep = ~outside & ~inside
        dropped += int(outside.sum())
        covered += int((inside & ~outside).sum())
        proved += int((keep & ok).sum())
        open_ = keep & ~ok
        olo, ohi = blo[open_], bhi[open_]
        if olo.shape[0]:
            centre, cols = iv.centres(olo, ohi)
            v_c = iv.at(v_f, cols, len(centre))
            bad = (v_c <= float(level)) & (v_c >= float(inner)) & (vdot_f(cols, len(centre)) >= 0)
            witness = iv.first_witness(centre, names, bad,
                                       lambda point: _validated(v, rate, g, tau, limits, inner, level, point))
            if witness is not None:
                verdict = "sat"
                break
            boxes_lo, boxes_hi = iv.split(olo, ohi, scale, rest_lo, rest_hi)
            rounds += 1
        else:
            boxes_lo, boxes_hi = rest_lo, rest_hi
    if verdict == "unknown" and boxes_lo.shape[0]:
        centre, cols = iv.centres(boxes_lo, boxes_hi)
        starts = centre[np.argsort(-vdot_f(cols, len(centre)))[:LOCAL_STARTS]]
        witness = _local_witness(names, v, rate, g, tau, limits, inner, level, v_f, vdot_f, starts,
                                 list(zip(lo, hi, strict=True)))
        if witness is not None:
            verdict, local = "sat", True
    rec = {"verdict": verdict, "method": METHOD, "inner": str(inner), "level": str(level), "boxes": seen,
           "proved_boxes": proved, "dropped_boxes": dropped, "covered_boxes": covered, "split_rounds": rounds,
           "local_search": local, "seconds": round(time.perf_counter() - t0, 4)}
    if witness is not None:
        rec.update({"witness": {s.name: str(x) for s, x in witness["point"].items()},
                    "values": {"V": str(sp.N(witness["v"], 20)), "V_dot_sat": str(sp.N(witness["v_dot_sat"], 20))}})
    return verdict, [rec]


def _local_witness(names, v, rate, g, tau, limits, inner, level, v_f, vdot_f, starts, bounds):
    """SLSQP on max V-dot_sat subject to inner <= V <= level from each start; the first maximizer
    that _validated confirms, or None."""
    from scipy.optimize import minimize
    cons = [{"type": "ineq", "fun": lambda z: float(level) - float(v_f(z))},
            {"type": "ineq", "fun": lambda z: float(v_f(z)) - float(inner)}]
    for x0 in starts:
        res = minimize(lambda z: -float(vdot_f(list(z), 1)[0]), x0, method="SLSQP", bounds=bounds,
                       constraints=cons, options={"ftol": 1e-14, "maxiter": 300})
        if np.all(np.isfinite(res.x)) and vdot_f(list(res.x), 1)[0] >= 0:
            for shrink in (1.0, 1 - 1e-9, 1 - 1e-6):
                found = _validated(v, rate, g, tau, limits, inner, level,
                                   {s: sp.Rational(float(z) * shrink) for s, z in zip(names, res.x, strict=True)})
                if found:
                    return found
    return None


def largest_shell(v, rate, g, tau, limits, wrapped, inner, rel_tol=REL_TOL, max_boxes=MAX_BOXES):
    """C* by doubling from 2 inner, then bisection: the largest level proved, the smallest refuted."""
    steps = []

    def ask(level):
        verdict, decisions = decide_shell(v, rate, g, tau, limits, wrapped, inner, level, max_boxes)
        steps.append({"level": str(level), "verdict": verdict, "seconds": decisions[0]["seconds"],
                      "decisions": decisions})
        return verdict

    lo, hi, hi_verdict = inner, None, None
    level = 2 * inner
    for _ in range(MAX_DOUBLINGS):
        verdict = ask(level)
        if verdict != "unsat":
            hi, hi_verdict = level, verdict
            break
        lo, level = level, 2 * level
    if hi is None:
        return {"verdict": "certified", "c_sat": str(lo), "c_sat_float": float(lo), "not_certified_at": None,
                "steps": steps, "message": f"proved up to {MAX_DOUBLINGS} doublings of c*; not tried beyond"}
    lo, hi, hi_verdict = bisect(ask, lo, hi, hi_verdict, rel_tol)
    return {"verdict": "certified" if lo > inner else "none", "c_sat": str(lo), "c_sat_float": float(lo),
            "not_certified_at": str(hi), "not_certified_verdict": hi_verdict, "steps": steps}


def certify(ctx, derived, limits, roa):
    """The record of roa-saturated-<law>, beyond roa-saturation's record `roa` (its c*)."""
    law = derived.spec
    t0 = time.perf_counter()
    record = {"id": f"roa-saturated-{law.name}", "law": law.name, "limits": [str(x) for x in limits],
              "claim": "largest C with V-dot < 0 under the clipped forces on {c* <= V <= C}: every start in "
                       "{V <= C} converges, saturating on the way"}
    c_star = sp.Rational(roa.get("c_star", "0"))
    if roa.get("verdict") != "holds" or c_star <= 0:
        record.update({"verdict": "not-applicable", "seconds": 0.0,
                       "message": f"roa-saturation-{law.name} certified no level (verdict {roa.get('verdict')})"})
        return record
    values = scenario_values(ctx)
    v, rate, g, tau, rate_from = pieces(ctx, derived, values)
    wrapped = wrapped_angles(law)
    supported = iv.applies(v, [rate, *g, *tau], level_box(v, 2 * c_star))
    record.update({"c_star": str(c_star), "rate": rate_from, "v_dot_unsaturated": sp.sstr(rate, order="lex"),
                   "g": [sp.sstr(x, order="lex") for x in g]})
    if not supported:
        record.update({"verdict": "unknown", "seconds": round(time.perf_counter() - t0, 3),
                       "message": "V is not a diagonal quadratic form, or V-dot holds an operation the interval "
                                  "enclosures do not cover"})
        return record
    res = largest_shell(v, rate, g, tau, limits, wrapped, c_star)
    record.update(res)
    record["method"] = METHOD
    record["verdict"] = "holds" if res["verdict"] == "certified" else res["verdict"]
    if res["verdict"] == "certified":
        record["initial_set"] = initial_set(ctx, derived, values, res["c_sat"])
    record["seconds"] = round(time.perf_counter() - t0, 3)
    return record
