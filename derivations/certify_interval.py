"""The levels of `roa-saturation-<law>` decided by branch and bound on interval arithmetic, where V is
a diagonal quadratic form but tau is not quadratic: the |.| of quadratic damping (the BlueROV2's
laws), on which z3's nlsat gives up at every level (docs/certificates.md).

A level c is decided over the box |w| <= sqrt(c / a_w) that holds {V <= c} (certify_roa.level_box),
cut to [-PI_ABOVE, PI_ABOVE] for a wrapped angle. Boxes go in batches through numpy:
- a box whose lower bound on V exceeds c holds no state of the set: dropped;
- a box on which the enclosure of every tau_i lies within [-L_i, L_i]: proved;
- any other box: its centre, if inside {V <= c} with some |tau_i| > L_i, is a candidate witness,
  checked exactly in V and at DIGITS digits in tau (mpmath): validated, the level is `sat`;
  otherwise the box is split in two across its widest side (relative to the level's box).
No box left: `unsat`, a proof. After MAX_BOXES boxes without either, SLSQP maximizes each s tau_i on
{V <= c} from the centres of the LOCAL_STARTS most demanding open boxes: a maximizer beyond a limit
is checked as a centre is (`sat`); otherwise `unknown`, never counted as proved.

Why the enclosures contain the true ranges: every +, * and reciprocal of doubles is rounded to
nearest by IEEE 754, within half an ulp of the exact result, and each result here is moved one ulp
outward (np.nextafter); integer powers are products; |.| is exact; sin and cos are moved SIN_ULPS ulps
outward (glibc's documented error is below one ulp) and take +-1 when an extremum lies inside the
argument's interval. A constant enters as the two doubles around it.
"""
import time

import numpy as np
import sympy as sp

from .certify_smt import PI_ABOVE
from .obligations import DIGITS

METHOD = "interval branch and bound"
MAX_BOXES = 2_000_000      # boxes looked at per level, at most: then a local search for a witness
LOCAL_STARTS = 16          # the open boxes whose centres start it (the highest max_i |tau_i| / L_i)
WITNESS_BOXES = 200_000    # boxes per level of the witness bisection above c*, before its local search
BATCH = 1 << 16            # boxes evaluated together
SIN_ULPS = 4
FUNCTIONS = (sp.Abs, sp.sin, sp.cos)


class Unsupported(ValueError):
    """An expression outside +, *, integer powers, |.|, sin and cos of the box's symbols."""


def _down(a):
    return np.nextafter(a, -np.inf)


def _up(a):
    return np.nextafter(a, np.inf)


def _const(value):
    f = float(value)
    if sp.Rational(f) == value:                 # exactly a double
        return np.float64(f), np.float64(f)
    return _down(np.float64(f)), _up(np.float64(f))


def _mul(a, b):
    (al, ah), (bl, bh) = a, b
    p = (al * bl, al * bh, ah * bl, ah * bh)
    lo = np.minimum(np.minimum(p[0], p[1]), np.minimum(p[2], p[3]))
    hi = np.maximum(np.maximum(p[0], p[1]), np.maximum(p[2], p[3]))
    return _down(lo), _up(hi)


def _sqr(a):
    lo, hi = a
    m = np.maximum(lo * lo, hi * hi)
    low = np.where((lo <= 0) & (hi >= 0), 0.0, _down(np.minimum(lo * lo, hi * hi)))
    return low, _up(m)


def _pow(a, n):
    if n == 0:
        return np.ones_like(a[0]), np.ones_like(a[0])
    if n < 0:
        lo, hi = _pow(a, -n)
        spans_zero = (lo <= 0) & (hi >= 0)
        with np.errstate(divide="ignore"):
            return (np.where(spans_zero, -np.inf, _down(1 / hi)), np.where(spans_zero, np.inf, _up(1 / lo)))
    if n == 1:
        return a
    half = _sqr(_pow(a, n // 2))
    return _mul(half, a) if n % 2 else half


def _abs(a):
    lo, hi = a
    return (np.where(lo >= 0, lo, np.where(hi <= 0, -hi, 0.0)), np.maximum(np.abs(lo), np.abs(hi)))


def _widen(x, ulps, sign):
    for _ in range(ulps):
        x = np.nextafter(x, sign * np.inf)
    return x


def _has_point(lo, hi, phase):
    """Does [lo, hi] hold phase + 2 pi k for an integer k? Generous by 1e-9 rad: an extremum counted
    that is not there only widens the enclosure."""
    k = np.ceil((lo - 1e-9 - phase) / (2 * np.pi))
    return phase + 2 * np.pi * k <= hi + 1e-9


def _sin(a, phase=0.0):
    lo, hi = a
    s_lo, s_hi = np.sin(lo + phase), np.sin(hi + phase)
    low = _widen(np.minimum(s_lo, s_hi), SIN_ULPS, -1)
    high = _widen(np.maximum(s_lo, s_hi), SIN_ULPS, 1)
    whole = (hi - lo) >= 2 * np.pi
    high = np.where(whole | _has_point(lo, hi, np.pi / 2 - phase), 1.0, np.minimum(high, 1.0))
    low = np.where(whole | _has_point(lo, hi, -np.pi / 2 - phase), -1.0, np.maximum(low, -1.0))
    return low, high


def enclosure(expr, env, memo=None):
    """(lo, hi) arrays enclosing expr over the boxes env = {symbol: (lo, hi)}."""
    memo = {} if memo is None else memo
    if expr in memo:
        return memo[expr]
    if expr.is_Symbol:
        if expr not in env:
            raise Unsupported(f"{expr} is not bounded by the box")
        out = env[expr]
    elif expr.is_Rational:
        lo, hi = _const(expr)
        shape = next(iter(env.values()))[0].shape
        out = np.full(shape, lo), np.full(shape, hi)
    elif expr.is_Add:
        out = None
        for arg in expr.args:
            e = enclosure(arg, env, memo)
            out = e if out is None else (_down(out[0] + e[0]), _up(out[1] + e[1]))
    elif expr.is_Mul:
        out = None
        for arg in expr.args:
            e = enclosure(arg, env, memo)
            out = e if out is None else _mul(out, e)
    elif expr.is_Pow and expr.exp.is_Integer:
        out = _pow(enclosure(expr.base, env, memo), int(expr.exp))
    elif isinstance(expr, sp.Abs):
        out = _abs(enclosure(expr.args[0], env, memo))
    elif isinstance(expr, sp.sin):
        out = _sin(enclosure(expr.args[0], env, memo))
    elif isinstance(expr, sp.cos):
        out = _sin(enclosure(expr.args[0], env, memo), np.pi / 2)
    else:
        raise Unsupported(f"{type(expr).__name__} in {sp.sstr(expr)[:80]}")
    memo[expr] = out
    return out


def _supported(expr):
    try:
        for node in sp.preorder_traversal(expr):
            if node.is_Pow and not node.exp.is_Integer:
                raise Unsupported(str(node))
            if isinstance(node, sp.Function) and not isinstance(node, FUNCTIONS):
                raise Unsupported(str(node))
    except Unsupported:
        return False
    return True


def applies(v, tau, box):
    """The method decides these levels: V diagonal quadratic (box is certify_roa.level_box's, not
    None), tau of the supported operations, every symbol of V and tau bounded by the box."""
    if box is None:
        return False
    symbols = set(v.free_symbols).union(*[t.free_symbols for t in tau])
    return symbols <= set(box) and all(_supported(t) for t in tau)


def _box_bounds(box, wrapped):
    """The level's box as float bounds, outward, a wrapped angle cut to [-PI_ABOVE, PI_ABOVE]."""
    names = sorted(box, key=lambda s: s.name)
    half = []
    for s in names:
        r = _up(np.float64(float(box[s])))
        if s in wrapped:
            r = min(r, _up(np.float64(float(PI_ABOVE))))
        half.append(r)
    half = np.array(half)
    return names, -half, half.copy()


def _point_value(expr, point):
    """expr at the rational point, at DIGITS digits (exact where expr is polynomial)."""
    return sp.N(expr.xreplace(point), DIGITS)


def _validated(v, tau, level, limits, point):
    """(V, tau) at the rational point when it is in {V <= level} beyond some limit, else None."""
    if _point_value(v, point) > level:
        return None
    values = [_point_value(t, point) for t in tau]
    if any(abs(val) > lim for val, lim in zip(values, limits, strict=True)):
        return {"point": point, "v": v.xreplace(point), "tau": values}
    return None


def _local_witness(v, tau, level, limits, names, v_f, tau_f, starts, bounds):
    """SLSQP on max s tau_i subject to V <= level, from each start (float rows), each component
    and sign (v_f, tau_f: V and tau as functions of the state vector); the first maximizer beyond
    its limit that _validated confirms, or None."""
    from scipy.optimize import minimize
    for t_f, lim in zip(tau_f, limits, strict=True):
        for sign in (1, -1):
            for x0 in starts:
                inside = {"type": "ineq", "fun": lambda z: float(level) - float(v_f(z))}
                res = minimize(lambda z, t_f=t_f, sign=sign: -sign * float(t_f(z)), x0, method="SLSQP",
                               bounds=bounds, constraints=[inside], options={"ftol": 1e-14, "maxiter": 300})
                if np.all(np.isfinite(res.x)) and sign * float(t_f(res.x)) > float(lim):
                    for shrink in (1.0, 1 - 1e-9, 1 - 1e-6):
                        point = {s: sp.Rational(float(z) * shrink) for s, z in zip(names, res.x, strict=True)}
                        found = _validated(v, tau, level, limits, point)
                        if found:
                            return found
    return None


def centres(lo, hi):
    """The boxes' centres: (rows, the columns a function lambdified over the state vector takes)."""
    centre = (lo + hi) / 2
    return centre, [centre[:, j] for j in range(centre.shape[1])]


def at(f, cols, n):
    """f of the columns as n floats (a constant expression lambdifies to a scalar)."""
    return np.asarray(f(cols), dtype=float) * np.ones(n)


def first_witness(centre, names, candidates, validate, tries=8):
    """validate(point) of the first `tries` candidate centres, each as an exact rational point: the
    first record it returns, or None."""
    for i in np.flatnonzero(candidates)[:tries]:
        found = validate({s: sp.Rational(float(centre[i, j])) for j, s in enumerate(names)})
        if found is not None:
            return found
    return None


def split(olo, ohi, scale, rest_lo, rest_hi):
    """The boxes still to decide: rest, then each open box (olo, ohi) cut in two across its widest
    side relative to `scale` (the level's box)."""
    rows = np.arange(len(olo))
    axis = np.argmax((ohi - olo) / scale, axis=1)
    mid = (olo[rows, axis] + ohi[rows, axis]) / 2
    left_hi, right_lo = ohi.copy(), olo.copy()
    left_hi[rows, axis] = mid
    right_lo[rows, axis] = mid
    return np.concatenate([rest_lo, olo, right_lo]), np.concatenate([rest_hi, left_hi, ohi])


def decide_level(v, tau, level, limits, wrapped, box_of, max_boxes=MAX_BOXES):
    """Is there a state with V <= level asking |tau_i| > L_i for some i? (verdict, [one record]):
    unsat a proof, sat with a validated witness, unknown after max_boxes boxes."""
    t0 = time.perf_counter()
    box = box_of(v, level)
    names, lo, hi = _box_bounds(box, set(wrapped))
    scale = hi - lo
    c_hi = _up(np.float64(float(level)))
    lim_lo = np.array([_down(np.float64(float(x))) for x in limits])
    v_f = sp.lambdify([names], v, "numpy")      # of the state vector: a column list or one point
    tau_f = [sp.lambdify([names], t, "numpy") for t in tau]
    boxes_lo, boxes_hi = lo[None, :], hi[None, :]
    seen = proved = dropped = 0
    rounds = 0
    verdict, witness = "unsat", None
    while boxes_lo.shape[0]:
        if seen >= max_boxes:
            verdict = "unknown"
            break
        blo, bhi = boxes_lo[:BATCH], boxes_hi[:BATCH]
        rest_lo, rest_hi = boxes_lo[BATCH:], boxes_hi[BATCH:]
        seen += blo.shape[0]
        env = {s: (blo[:, j], bhi[:, j]) for j, s in enumerate(names)}
        memo = {}
        v_lo = enclosure(v, env, memo)[0]
        inside = v_lo <= c_hi
        ok = inside.copy()
        for t, lim in zip(tau, lim_lo, strict=True):
            t_lo, t_hi = enclosure(t, env, memo)
            ok &= (t_hi <= lim) & (t_lo >= -lim)
        dropped += int((~inside).sum())
        proved += int((inside & ok).sum())
        open_ = inside & ~ok
        olo, ohi = blo[open_], bhi[open_]
        if olo.shape[0]:
            centre, cols = centres(olo, ohi)
            v_c = at(v_f, cols, len(centre))
            over = np.zeros(len(centre), dtype=bool)
            for f, lim in zip(tau_f, limits, strict=True):
                over |= np.abs(at(f, cols, len(centre))) > float(lim)
            witness = first_witness(centre, names, (v_c <= float(level)) & over,
                                    lambda point: _validated(v, tau, level, limits, point))
            if witness is not None:
                verdict = "sat"
                break
            boxes_lo, boxes_hi = split(olo, ohi, scale, rest_lo, rest_hi)
            rounds += 1
        else:
            boxes_lo, boxes_hi = rest_lo, rest_hi
    local = False
    if verdict == "unknown" and boxes_lo.shape[0]:
        centre, cols = centres(boxes_lo, boxes_hi)
        demand = np.max([np.abs(at(f, cols, len(centre))) / float(lim)
                         for f, lim in zip(tau_f, limits, strict=True)], axis=0)
        starts = centre[np.argsort(-demand)[:LOCAL_STARTS]]
        witness = _local_witness(v, tau, level, limits, names, v_f, tau_f, starts, list(zip(lo, hi, strict=True)))
        if witness is not None:
            verdict, local = "sat", True
    rec = {"component": None, "sign": None, "verdict": verdict, "method": METHOD, "boxes": seen,
           "proved_boxes": proved, "dropped_boxes": dropped, "split_rounds": rounds, "local_search": local,
           "seconds": round(time.perf_counter() - t0, 4)}
    if witness is not None:
        comp = max(range(len(tau)), key=lambda i: abs(witness["tau"][i]) - limits[i])
        rec.update({"component": comp, "witness": {s.name: str(x) for s, x in witness["point"].items()},
                    "values": {"0": str(sp.N(witness["v"], 20)), "1": str(sp.N(witness["tau"][comp], 20))}})
    return verdict, [rec]


