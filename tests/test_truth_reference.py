"""An independent reference for the truth plant (src/auvpolar/truth.py, derivations/c/runtime/truth.c):
SciPy's DOP853 at rtol 1e-12 of the truth closed loop, with the C loop's semantics written again here.

The right-hand side is the CasADi files' (generated/casadi/truth_plant.casadi and truth_tau_<law>.casadi),
never the C truth kernel: each SX function's instruction list is written out once as straight-line Python
(`_python_of`, checked against CasADi's own evaluation and tests/test_truth_plant.py's hand-typed plant):
10 us for the plant and the law, where a CasADi call from Python costs 80-400 us. The reference restarts the
integration wherever the C's right-hand side is not smooth:

- sampled control (f_c > 0): at every control instant t_j = j n_c dt (measure s(t_j) + noise_j, command,
  delay, rate limit, saturation, then hold the applied force over [t_j, t_j+1));
- a Gauss-Markov current (current_tau > 0): at every point of the dt grid, the current linear in between
  (its values tl.current(n) at the grid points, its rate the slope of the interval);
- continuous control with noise: at every point of the dt grid (the step's noise draw is held over it);
- continuous control with saturation: at every crossing of a force's raw command through its limit, found
  by a terminal solve_ivp event, with the saturation pattern frozen within each segment; each segment's dense
  output is then read at 1/4, 1/2 and 3/4 of every step, and a pattern broken there (a limit crossed and
  crossed back within one step, which no sign change at the step ends shows) runs the segment again with a
  smaller max_step.

The arrival (the first e = e_stop) is an event on the dense output, and also looked for at each minimum of e,
where a vehicle passing by the target dips below e_stop inside one step.

The reference is validated against today's C (fixed-step RK4, dt = 1e-4 or finer); the acceptance tests of the
adaptive C (method="dop853", what the default auto runs, at its default tolerances; "dopri5" to 30 times
that) compare its sample rows with it to 1e-8 m, or, where the closed loop amplifies integration errors
beyond that, to 100 times the reference's own spread (SPREAD below).
"""
import math
from functools import cache

import casadi
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from test_truth_plant import _xi, hand_plant

from auvpolar import paths, scenario, truth
from auvpolar.campaign import chunk, config

LAWS = ("paper", "corrected", "cartesian")
CAMPAIGN = "campaign-section4.toml"
DELTA = np.array([0.2, -0.2, 0.2, -0.2, 0.2, -0.2])     # the fixed mismatch: 20 % of each parameter
RTOL, ATOL = 1e-12, 1e-14
BOUND = 1e-8            # m: the adaptive C against the reference, max over the sample rows
ADAPTIVE = ("dop853", "dopri5")
# The default method, auto, is DOP853 at the default rtol 1e-10 (<= 1e-8): the bounds above are its. DOPRI5, the
# lower-order pair at the same tolerances, is measured up to 21 times as far off (cartesian `all` 2.0e-7 m against
# 1e-8; the Gauss-Markov case 2.1e-7; paper `all` 3.6e-4 against the spread's 2.2e-4): its bounds are 30 times.
METHOD_FACTOR = {"dop853": 1.0, "dopri5": 30.0}


# ------------------------------------------------------------------ the CasADi functions as Python
_BINARY = {casadi.OP_ADD: "{0} + {1}", casadi.OP_SUB: "{0} - {1}", casadi.OP_MUL: "{0} * {1}",
           casadi.OP_DIV: "{0} / {1}", casadi.OP_ATAN2: "_m.atan2({0}, {1})", casadi.OP_HYPOT: "_m.hypot({0}, {1})",
           casadi.OP_FMIN: "min({0}, {1})", casadi.OP_FMAX: "max({0}, {1})", casadi.OP_POW: "{0} ** {1}"}
_UNARY = {casadi.OP_ASSIGN: "{0}", casadi.OP_NEG: "-{0}", casadi.OP_SQ: "{0} * {0}", casadi.OP_TWICE: "2.0 * {0}",
          casadi.OP_INV: "1.0 / {0}", casadi.OP_SQRT: "_m.sqrt({0})", casadi.OP_SIN: "_m.sin({0})",
          casadi.OP_COS: "_m.cos({0})", casadi.OP_EXP: "_m.exp({0})", casadi.OP_LOG: "_m.log({0})",
          casadi.OP_FABS: "abs({0})", casadi.OP_CEIL: "float(_m.ceil({0}))", casadi.OP_FLOOR: "float(_m.floor({0}))",
          casadi.OP_TANH: "_m.tanh({0})"}


def _python_of(f):
    """A CasADi SXFunction as a Python function of its inputs (sequences) returning its first output (a
    list), instruction by instruction in CasADi's own order (so in its operation order, in double)."""
    n_out = f.numel_out(0)
    lines = [f"def fn({', '.join(f'i{k}' for k in range(f.n_in()))}):", f"    o = [0.0] * {n_out}"]
    lines += [f"    i{k} = i{k}.tolist() if hasattr(i{k}, 'tolist') else i{k}" for k in range(f.n_in())]
    for k in range(f.n_instructions()):
        op, ins, outs = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == casadi.OP_INPUT:
            lines.append(f"    w{outs[0]} = float(i{ins[0]}[{ins[1]}])")
        elif op == casadi.OP_OUTPUT:
            assert outs[0] == 0, f"{f.name()}: one output only"
            lines.append(f"    o[{outs[1]}] = w{ins[0]}")
        elif op == casadi.OP_CONST:
            lines.append(f"    w{outs[0]} = {float(f.instruction_constant(k))!r}")
        elif op in _BINARY:
            lines.append(f"    w{outs[0]} = " + _BINARY[op].format(f"w{ins[0]}", f"w{ins[1]}"))
        elif op in _UNARY:
            lines.append(f"    w{outs[0]} = " + _UNARY[op].format(f"w{ins[0]}"))
        else:
            raise NotImplementedError(f"{f.name()}: CasADi operation {op} at instruction {k}")
    lines.append("    return o")
    scope = {"_m": math}
    exec(compile("\n".join(lines), f"<{f.name()}>", "exec"), scope)
    return scope["fn"]


def _casadi(name):
    return casadi.Function.load(str(paths.generated_dir() / "casadi" / f"{name}.casadi"))


@cache
def plant_fn():
    return _python_of(_casadi("truth_plant"))


@cache
def law_fn(law):
    return _python_of(_casadi(f"truth_tau_{law}"))


# ------------------------------------------------------------------ the reference
class Reference:
    """The reference trajectory: DOP853 segments [t0, t1] with their dense outputs; .at(t) the state,
    .t_cross the first time e = e_stop (an event on the dense output; None: never)."""

    def __init__(self):
        self.t0, self.t1, self.sols, self.t_cross, self.n_fev, self.retries = [], [], [], None, 0, 0

    def add(self, sol, t0, t1, e_events):
        self.t0.append(t0)
        self.t1.append(t1)
        self.sols.append(sol.sol)
        self.n_fev += sol.nfev
        if self.t_cross is None and e_events is not None and len(e_events):
            self.t_cross = float(e_events[0])

    def at(self, t):
        i = min(max(int(np.searchsorted(self.t0, t, side="right")) - 1, 0), len(self.t0) - 1)
        return self.sols[i](t)

    @property
    def t_end(self):
        return self.t1[-1]


def reference(tl, law, s0, *, p_nominal, k, inputs, conditions, p_truth, seed=0, index=0, t_final, dt,
              e_stop=None, e_escape=1e6, rtol=None, atol=None):
    """The truth closed loop from s0 over [0, t_final], the C's semantics (run_truth in truth.c), by DOP853.
    e_stop: record the first crossing of e = e_stop (.t_cross); the integration goes on to e = e_stop / 2, past
    the C's last step (the caller compares up to the C's t_end), and ends early too when e exceeds e_escape
    (a diverging loop)."""
    c = conditions
    rtol, atol = rtol or RTOL, atol or ATOL
    plant, tau_of = plant_fn(), law_fn(law)
    p_nom, kk, ins = list(map(float, p_nominal)), list(map(float, k)), list(map(float, inputs or ()))
    p_tr = list(map(float, p_truth))
    tau_max = np.array(c.tau_max, dtype=float)
    rate = np.array(c.tau_rate_max, dtype=float)
    n_s, n_tau = len(s0), len(tau_max)

    def law_at(meas):
        return np.array(tau_of(meas, p_nom, kk, ins) if ins else tau_of(meas, p_nom, kk))

    # the grid of restarts: the dt grid when the current varies (or, continuous, the noise does)
    gm = c.current_tau > 0 and c.current_sigma > 0
    noisy = any(x > 0 for x in c.noise_sigma)
    n_steps = int(round(t_final / dt))
    assert abs(n_steps * dt - t_final) <= 1e-9 * dt, "t_final a whole number of steps (no last short step)"
    vc_mean = np.array([c.current_x, c.current_y])

    @cache
    def vc_grid(n):
        return tl.current(c, seed, index, n, dt)

    def current_on(t0):
        """(vc at t0, vc_dot) on the dt interval that starts at t0 (constant current: vc_dot = 0)."""
        if not gm:
            return vc_mean, np.zeros(2)
        n = int(round(t0 / dt))
        v0, v1 = vc_grid(n), vc_grid(n + 1)
        return v0, (v1 - v0) / dt

    ref = Reference()
    e_event = None
    if e_stop is not None:
        def e_event(t, s):
            return math.hypot(s[0], s[1]) - e_stop
        e_event.direction = -1

    def escape(t, s):
        """the end: past e_stop (at half of it, beyond the C's last step) or diverging"""
        e = math.hypot(s[0], s[1])
        return max(e - e_escape, e_stop / 2 - e) if e_stop is not None else e - e_escape
    escape.terminal = True
    escape.direction = 1

    def radial(t, s):
        """d(e^2)/dt / 2 from the state (eta_dot = R(psi) nu): its upward zeros are e's minima"""
        c_, s_ = math.cos(s[2]), math.sin(s[2])
        return s[0] * (s[3] * c_ - s[4] * s_) + s[1] * (s[3] * s_ + s[4] * c_)
    radial.direction = 1

    def dips(sol):
        """The first crossing of e = e_stop inside a step whose ends are both above it (passing the target at
        speed, e's minimum is a sharp V: a sign change at the step ends cannot see it), at e's minima."""
        for tm in sol.t_events[-1]:
            e_at = lambda tt: math.hypot(*sol.sol(tt)[:2]) - e_stop
            if not e_at(tm) < 0:
                continue
            i = min(max(int(np.searchsorted(sol.t, tm)) - 1, 0), len(sol.t) - 2)
            ta = sol.t[i]
            if e_at(ta) > 0:
                return brentq(e_at, ta, tm, xtol=1e-15, rtol=4 * np.finfo(float).eps)
        return None

    def run(fun, t0, t1, s, events=(), check=None):
        """One segment; check(sol) -> a max_step to run it again with (a missed kink), or None."""
        evs = ([e_event] if e_event else []) + [escape, *events] + ([radial] if e_event else [])
        max_step = math.inf
        while True:
            sol = solve_ivp(fun, (t0, t1), s, method="DOP853", rtol=rtol, atol=atol, dense_output=True, events=evs,
                            max_step=max_step)
            assert sol.status >= 0, sol.message
            max_step = check(sol) if check else None
            if max_step is None:
                break
            ref.retries += 1
            assert ref.retries <= 100, "the saturation pattern keeps breaking"
        crossings = list(sol.t_events[0]) if e_event else []
        if e_event and (dip := dips(sol)) is not None:
            crossings = sorted([*crossings, dip])
        ref.add(sol, t0, float(sol.t[-1]), crossings if e_event else None)
        escaped = len(sol.t_events[1 if e_event else 0]) > 0
        return sol, escaped

    def breaks(t0, t1):
        """[t0, t1] cut at the dt grid when the current varies."""
        if not gm:
            return [(t0, t1)]
        n0, n1 = int(round(t0 / dt)), int(round(t1 / dt))
        return [(n * dt, (n + 1) * dt) for n in range(n0, n1)]

    s = np.array(s0, dtype=float)
    if c.f_c > 0:
        n_c = round(1.0 / (c.f_c * dt))
        assert abs(1.0 / (c.f_c * dt) - n_c) <= 1e-9 * n_c
        T_c = n_c * dt
        applied, pending, cmd = np.zeros(n_tau), np.zeros(n_tau), np.zeros(n_tau)
        j = 0
        while j * n_c < n_steps:
            t_j, t_next = j * n_c * dt, min((j + 1) * n_c, n_steps) * dt
            meas = s[:n_s] + (tl.noise(c, seed, index, j) if noisy else 0.0)
            assert math.hypot(meas[0], meas[1]) >= 1e-9, "the E_MIN hold is not modelled here"
            cmd = law_at(meas)
            want = pending if c.delay else cmd
            applied = applied + np.clip(want - applied, -rate * T_c, rate * T_c)
            pending = cmd
            applied = np.clip(applied, -tau_max, tau_max)
            held = list(applied)
            for a, b in breaks(t_j, t_next):
                vc0, vcd = current_on(a)

                def fun(t, x, a=a, vc0=vc0, vcd=vcd, held=held):
                    return plant(x, held, p_tr, vc0 + vcd * (t - a), vcd)

                sol, escaped = run(fun, a, b, s)
                s = sol.y[:, -1]
                if escaped:
                    return ref
            j += 1
        return ref

    # continuous control: tau = clip(law(s + noise_n)) in every evaluation, the pattern frozen per segment
    def pattern_at(x, noise):
        raw = law_at(x + noise)
        return np.where(raw > tau_max, 1, np.where(raw < -tau_max, -1, 0))

    grid = [(n * dt, (n + 1) * dt) for n in range(n_steps)] if (gm or noisy) else [(0.0, t_final)]
    for a, b in grid:
        noise = tl.noise(c, seed, index, int(round(a / dt))) if noisy else np.zeros(n_s)
        vc0, vcd = current_on(a)
        pat = pattern_at(s, noise)
        t = a
        while t < b:
            def fun(tt, x, pat=pat, noise=noise, a=a, vc0=vc0, vcd=vcd):
                raw = law_at(x + noise)
                tau = np.where(pat == 0, raw, np.where(pat > 0, tau_max, -tau_max))
                return plant(x, tau, p_tr, vc0 + vcd * (tt - a), vcd)

            events = []
            for i in range(n_tau):
                if not math.isfinite(tau_max[i]):
                    continue
                for side in (1, -1):
                    if pat[i] == 0 or pat[i] == side:
                        def ev(tt, x, i=i, side=side, noise=noise):
                            return law_at(x + noise)[i] - side * tau_max[i]
                        ev.terminal = True
                        # free: leaving through the side (raw rising through +max, falling through -max);
                        # saturated at the side: coming back in
                        ev.direction = side if pat[i] == 0 else -side
                        ev.flip = (i, side)
                        events.append(ev)
            def check(sol, pat=pat, noise=noise):
                """A kink the events missed (raw crossing a limit and back within a step): the frozen pattern
                broken inside a step, looked at on its dense output at 1/4, 1/2 and 3/4 of each step."""
                steps = np.diff(sol.t)
                for q, h in zip(sol.t[:-1], steps, strict=True):
                    for x in sol.sol(q + h * np.array([0.25, 0.5, 0.75])).T:
                        raw = law_at(x + noise)
                        slack = 1e-9 * tau_max + 1e-12
                        free_bad = (pat == 0) & (np.abs(raw) > tau_max + slack)
                        sat_bad = (pat != 0) & (pat * raw < tau_max - slack)
                        if (free_bad | sat_bad).any():
                            return h / 8
                return None

            sol, escaped = run(fun, t, b, s, events, check if events else None)
            s = sol.y[:, -1]
            if escaped:
                return ref
            t = float(sol.t[-1])
            if events and sol.status == 1 and t < b:       # a saturation kink: flip that force's pattern, go on
                kinks = sol.t_events[2:2 + len(events)] if e_event else sol.t_events[1:1 + len(events)]
                fired = [ev for ev, te in zip(events, kinks, strict=True) if len(te)]
                pat = pat.copy()
                for ev in fired:
                    i, side = ev.flip
                    pat[i] = side if pat[i] == 0 else 0
    return ref


# ------------------------------------------------------------------ the cases
@pytest.fixture(scope="module")
def tl():
    return truth.lib()


@cache
def campaign_scenario():
    return scenario.load(paths.scenarios_dir() / CAMPAIGN)


def campaign_case(law, condition):
    """Section 4's start, gains and vehicle for `law`, and the campaign's truth conditions for `condition`
    (the campaign's own chunk.conditions of scenarios/campaign-section4.toml), p_truth with DELTA under a
    mismatch."""
    s4 = scenario.section4().with_law(law)
    cond = chunk.conditions(campaign_scenario(), condition)
    p_truth = truth.p_truth_of(s4.p, DELTA if "mismatch" in config.CONDITIONS[condition] else np.zeros(len(s4.p)))
    return s4, cond, p_truth


def conditions(tl, **kw):
    base = {k: tuple(v) if isinstance(v, list) else v for k, v in truth.Conditions.ideal(tl.lib.reg).settings().items()}
    base.update(kw)
    return truth.Conditions(**base)


def run_both(tl, law, s, cond, p_truth, *, t_final, dt, e_stop, sample_dt=0.1, seed=0, index=0, **method):
    """(sample rows, metrics) of the C and the reference over the same horizon."""
    S, _, res, m = tl.simulate(law, s.s0, p_nominal=s.p, k=s.k, inputs=s.input_values, conditions=cond,
                               p_truth=p_truth, seed=seed, index=index, t_final=t_final, dt=dt, e_stop=e_stop,
                               sample_dt=sample_dt, check_every=0, **method)
    ref = reference(tl, law, s.s0, p_nominal=s.p, k=s.k, inputs=s.input_values, conditions=cond, p_truth=p_truth,
                    seed=seed, index=index, t_final=t_final, dt=dt, e_stop=e_stop)
    return S, m, ref


def position_error(S, ref):
    """max over the C's sample rows (up to its t_end, within the reference's horizon) of |(x, y)_C - (x, y)_ref|,
    and the number of rows compared."""
    rows = S[S[:, 0] <= ref.t_end]
    err = [math.hypot(*(row[1:3] - ref.at(row[0])[:2])) for row in rows]
    return max(err), len(rows)


# ------------------------------------------------------------------ the reference's own checks
def test_the_python_right_hand_sides_are_the_casadi_files_and_the_hand_plant(tl):
    rng = np.random.default_rng(5)
    f = _casadi("truth_plant")
    for _ in range(100):
        s = rng.uniform(-5, 5, 6)
        tau, p = rng.uniform(-10, 10, 3), rng.uniform(0.05, 5, 6)
        vc, vcd = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        got = np.array(plant_fn()(s, tau, p, vc, vcd))
        np.testing.assert_allclose(got, np.array(f(s, tau, p, vc, vcd)).ravel(), rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(got, hand_plant(s, tau, p, vc, vcd), rtol=1e-13, atol=1e-13)
    s4 = scenario.section4()
    for law in LAWS:
        s = s4.with_law(law)
        g = _casadi(f"truth_tau_{law}")
        for _ in range(50):
            x = np.array(s.s0) + rng.uniform(-20, 20, 6) * [1, 1, 0.3, 0.1, 0.1, 0.1]
            args = [x, s.p, s.k, *([s.input_values] if s.input_values else [])]
            got = np.array(law_fn(law)(*args))
            np.testing.assert_allclose(got, np.array(g(*args)).ravel(), rtol=1e-15, atol=1e-15 * np.abs(got).max())
            xi = x if tl.lib.law(law).xi is None else _xi(tl, x)      # the Cartesian law takes the state
            rc, lib_tau = tl.lib.tau(law, xi, s.p, s.k, s.input_values or None)
            assert rc == 0
            np.testing.assert_allclose(got, lib_tau, rtol=1e-11, atol=1e-11 * np.abs(got).max())


# (law, conditions, dt, t_final, bound). Measured, rows every 0.1 s, the mismatch on: sampled (rate limit, delay,
# noise, limits, current) 3.7e-10 m at dt = 1e-4 (7.7e-9 at 2e-4, then a plateau of 1e-10: the paper law's 10 Hz
# loop amplifies the reference's own 1e-12 error that far, see SPREAD below); continuous (current, no limits)
# 8.4e-12 m, RK4's fourth order (2.1e-9, 1.3e-10, 8.4e-12, 9.0e-13 m at dt = 4e-4, 2e-4, 1e-4, 5e-5). Continuous
# with saturation, RK4 meets each kink of the clip inside a step and falls to low order: 2.3e-6 m at dt = 1e-4,
# 6.0e-8 at 5e-5, 3.1e-8 at 1e-5, 4.6e-9 at 5e-6, so that case runs at dt = 2.5e-6: 6.3e-11 m. A Gauss-Markov
# current (the reference restarting at every dt), sampled, over 1 s: 4.0e-10, 2.5e-11, 1.5e-12 m at dt = 1e-3,
# 5e-4, 2.5e-4 (fourth order: the current is linear over each RK4 step).
VALIDATION = {
    "sampled": ("paper", dict(f_c=10.0, tau_max=(20.0, 20.0, 5.0), current_x=0.2, tau_rate_max=(100.0, 100.0, 20.0),
                              noise_sigma=(0.01,) * 6, delay=1), 1e-4, 4.0, 1e-9),
    "continuous": ("corrected", dict(current_x=0.2, current_y=-0.1), 1e-4, 4.0, 1e-10),
    "continuous_saturated": ("corrected", dict(tau_max=(20.0, 20.0, 5.0), current_x=0.2, current_y=-0.1), 2.5e-6,
                             4.0, 1e-9),
    "sampled_gauss_markov": ("cartesian", dict(f_c=10.0, tau_max=(20.0, 20.0, 5.0), current_x=0.2, current_tau=5.0,
                                               current_sigma=0.05, noise_sigma=(0.01,) * 6), 5e-4, 1.0, 1e-10),
}


@pytest.mark.parametrize("case", sorted(VALIDATION))
def test_the_reference_is_the_rk4_c_to_rk4s_accuracy(tl, case):
    """Against today's C (fixed-step RK4) with the mismatch: the two agree to RK4's own error."""
    law, kw, dt, t_final, bound = VALIDATION[case]
    s = scenario.section4().with_law(law)
    cond = conditions(tl, **kw)
    p_truth = truth.p_truth_of(s.p, DELTA)
    S, m, ref = run_both(tl, law, s, cond, p_truth, t_final=t_final, dt=dt, e_stop=1e-9, seed=3, index=2)
    assert m["status"] == 0 and m["t_end"] == t_final
    err, n = position_error(S, ref)
    assert n == round(t_final / 0.1) + 1
    print(f"{case}: max position error {err:.3g} m over {n} rows")
    assert err <= bound, f"{case}: max position error {err:.3g} m over {n} rows"


def test_the_reference_arrival_is_the_rk4_cs_to_its_interpolation(tl):
    """The C's t_arrival is linear in the step between the last two true distances: at dt = 1e-4 that is the
    reference's event time to 3.7e-9 s (measured), and the same interpolation of the reference's own distances
    at those step ends to 3.2e-12 s."""
    law, s, cond, p_truth = ARRIVAL["sampled"][0], *campaign_case(*ARRIVAL["sampled"])
    dt = 1e-4
    S, m, ref = run_both(tl, law, s, cond, p_truth, t_final=T_ARRIVAL, dt=dt, e_stop=E_ARRIVAL, seed=1, index=4)
    assert m["arrived"] == 1 and ref.t_cross is not None
    t1 = m["t_end"]
    e0, e1 = (math.hypot(*ref.at(t)[:2]) for t in (t1 - dt, t1))
    assert e1 < E_ARRIVAL <= e0
    linear = t1 - dt + dt * (e0 - E_ARRIVAL) / (e0 - e1)
    gap, gap_linear = abs(m["t_arrival"] - ref.t_cross), abs(m["t_arrival"] - linear)
    print(f"rk4 t_arrival {m['t_arrival']!r}, reference {ref.t_cross!r}: {gap:.3g} s, "
          f"its interpolation {gap_linear:.3g} s")
    assert gap <= 1e-8 and gap_linear <= 1e-9


# ------------------------------------------------------------------ the adaptive C's acceptance
# Where the closed loop amplifies an integration error, no solver at rtol 1e-10 can meet 1e-8 m, and neither can
# the reference at 1e-12: sampled at 10 Hz under `all` (noise, limits), the paper and corrected laws grow the
# difference between DOP853 at rtol 1e-11 and at 1e-12 to 2.2e-6 and 3.2e-6 m (measured; 1e-12 against 1e-13:
# 2.2e-7 and 3.2e-7 m), most of it within the first 5 s. So every case measures that amplification, SPREAD = the
# reference at LOOSE against the reference at RTOL over the 0.1 s rows, and the bound is max(BOUND, SLACK * SPREAD):
# a solver 10 times looser than LOOSE with 10 times its error constant. Measured SPREAD (seed 1, index 0):
#   paper:     ideal 2.4e-11, saturation 2.5e-9, current 4.3e-12, mismatch 2.2e-13, noise 1.4e-10, all 2.2e-6
#   corrected: ideal 2.4e-11, saturation 2.5e-9, current 1.4e-12, mismatch 1.7e-13, noise 1.4e-10, all 3.2e-6
#   cartesian: ideal 4.8e-11, saturation 3.1e-10, current 7.5e-12, mismatch 1.9e-12, noise 2.0e-10, all 9.8e-11
# so the bound is BOUND but for saturation (paper, corrected: 2.5e-7 m; cartesian 3.1e-8), noise (1.4e-8..2.0e-8)
# and the paper's and corrected's `all` (2.2e-4, 3.2e-4 m). For scale, today's RK4 at the campaign's dt = 1e-3
# is off the reference by 9.4e-3 m (paper, saturation), 1.2e-3 (cartesian, saturation), 8.3e-4 (paper, all),
# 12.7 m (paper, noise: its 0.3 s of a diverging loop), 4.5e-7 (cartesian, all), 8.1e-8 (paper, mismatch).
LOOSE = (1e-11, 1e-13)
SLACK = 100.0


def spread_of(ref, loose, times):
    return max((math.hypot(*(ref.at(t)[:2] - loose.at(t)[:2])) for t in times
                if t <= min(ref.t_end, loose.t_end)), default=0.0)


# Section 4's start, the campaign's conditions, one trajectory key. The corrected law's continuous loop stiffens
# like 1/e (docs/truth-plant.md): DOP853 at rtol 1e-12 takes 2.4 times as many steps for each further second once
# e < 3 cm (13 s to reach 4.8e-4 m), so its continuous runs stop at e_stop = 2 cm. Sampled at 10 Hz without
# limits (`noise`), Section 4's start (thousands of N) makes the held loop diverge: the reference's speed is 390
# m/s at 0.2 s, 6e4 m/s at 0.5 s, so that condition is compared over its first three control periods.
T_FINAL, DT, SEED, INDEX = 60.0, 1e-3, 1, 0
T_OF = {"noise": 0.3}
# ... and on that diverging loop DOP853's error at the default rtol 1e-10 is 1.1e-7 to 2.1e-7 m at 0.3 s (the
# vehicle spinning up: its positions' tolerance rtol e grows with it), falling tenfold per decade of rtol
# (cartesian: 2.1e-7, 1.7e-8, 1.5e-9 at 1e-10, 1e-11, 1e-12, measured): that condition runs at rtol 1e-12.
RTOL_OF = {"noise": 1e-12}
E_STOP = {"paper": 1e-9, "corrected": 2e-2, "cartesian": 1e-9}
CONDITIONS = tuple(config.CONDITIONS)
REPRESENTATIVE = tuple([("cartesian", c, "dop853") for c in CONDITIONS]
                       + [(law, "all", "dop853") for law in LAWS if law != "cartesian"])
GRID = tuple((law, c, m) for law in LAWS for c in CONDITIONS for m in ADAPTIVE
             if (law, c, m) not in REPRESENTATIVE)


@cache
def campaign_reference(law, condition):
    """(the reference, its SPREAD over the 0.1 s rows) of one campaign case."""
    s, cond, p_truth = campaign_case(law, condition)
    kw = dict(p_nominal=s.p, k=s.k, inputs=s.input_values, conditions=cond, p_truth=p_truth, seed=SEED,
              index=INDEX, t_final=T_OF.get(condition, T_FINAL), dt=DT, e_stop=E_STOP[law])
    ref = reference(truth.lib(), law, s.s0, **kw)
    loose = reference(truth.lib(), law, s.s0, **kw, rtol=LOOSE[0], atol=LOOSE[1])
    return ref, spread_of(ref, loose, np.arange(0, int(round(kw["t_final"] / 0.1)) + 1) * 0.1)


def check_campaign_case(tl, law, condition, method):
    s, cond, p_truth = campaign_case(law, condition)
    t_final = T_OF.get(condition, T_FINAL)
    S, _, res, m = tl.simulate(law, s.s0, p_nominal=s.p, k=s.k, inputs=s.input_values, conditions=cond,
                               p_truth=p_truth, seed=SEED, index=INDEX, t_final=t_final, dt=DT, e_stop=E_STOP[law],
                               sample_dt=0.1, check_every=0, method=method, rtol=RTOL_OF.get(condition, 1e-10))
    ref, spread = campaign_reference(law, condition)
    err, n = position_error(S, ref)
    bound = max(BOUND, SLACK * spread) * METHOD_FACTOR[method]
    msg = (f"{law} {condition} {method}: max position error {err:.3g} m over {n} of {len(S)} rows to "
           f"t = {S[n - 1, 0]:.4g} s (C status {m['status']}, t_end {m['t_end']:.6g}); the reference's spread "
           f"{spread:.3g} m, bound {bound:.3g} m")
    print(msg)
    assert n == len(S), msg      # the reference reaches the C's last row
    assert err <= bound, msg


@pytest.mark.parametrize(("law", "condition", "method"), REPRESENTATIVE)
def test_the_adaptive_c_is_the_reference_on_the_campaign_conditions(tl, law, condition, method):
    check_campaign_case(tl, law, condition, method)


@pytest.mark.parametrize(("law", "condition", "method"), GRID)
def test_the_adaptive_c_is_the_reference_on_the_whole_campaign_grid(tl, law, condition, method):
    check_campaign_case(tl, law, condition, method)


GM = dict(current_tau=5.0, current_sigma=0.05)


@pytest.mark.parametrize("method", ADAPTIVE)
def test_the_adaptive_c_is_the_reference_in_a_gauss_markov_current(tl, method):
    """Sampled at 10 Hz under the campaign's `all` with the current a Gauss-Markov process about its mean: the
    reference restarts at every point of the dt grid (1e-2 s here: 1000 restarts), the current linear between
    the C's draws (tl.current)."""
    law = "cartesian"
    s, base, p_truth = campaign_case(law, "all")
    cond = conditions(tl, **{**base.settings(), **GM})
    kw = dict(t_final=10.0, dt=1e-2, e_stop=E_STOP[law], seed=SEED, index=7)
    S, m, ref = run_both(tl, law, s, cond, p_truth, **kw, method=method)
    err, n = position_error(S, ref)
    msg = f"{method}: max position error {err:.3g} m over {n} rows (C status {m['status']})"
    print(msg)
    assert n == 101 and err <= BOUND * METHOD_FACTOR[method], msg


# The arrival: e_stop = 5 cm (the campaign's) from Section 4's start, continuous and sampled
E_ARRIVAL, T_ARRIVAL = 0.05, 40.0
ARRIVAL = {"continuous": ("paper", "current"), "sampled": ("cartesian", "all")}


@cache
def arrival_reference(case):
    law, s, cond, p_truth = ARRIVAL[case][0], *campaign_case(*ARRIVAL[case])
    return reference(truth.lib(), law, s.s0, p_nominal=s.p, k=s.k, inputs=s.input_values, conditions=cond,
                     p_truth=p_truth, seed=1, index=4, t_final=T_ARRIVAL, dt=DT, e_stop=E_ARRIVAL)


@pytest.mark.parametrize("method", ADAPTIVE)
@pytest.mark.parametrize("case", sorted(ARRIVAL))
def test_the_adaptive_cs_arrival_is_the_references_event(tl, case, method):
    law, s, cond, p_truth = ARRIVAL[case][0], *campaign_case(*ARRIVAL[case])
    _, _, _, m = tl.simulate(law, s.s0, p_nominal=s.p, k=s.k, inputs=s.input_values, conditions=cond,
                             p_truth=p_truth, seed=1, index=4, t_final=T_ARRIVAL, dt=DT, e_stop=E_ARRIVAL,
                             sample_dt=0.1, check_every=0, method=method)
    ref = arrival_reference(case)
    assert ref.t_cross is not None
    # the C locates its own crossing to 2.5e-13 s; against the reference, the instant is as good as the position:
    # BOUND over the speed there (the sampled case: 1.3e-8 s measured, DOP853)
    speed = math.hypot(*ref.at(ref.t_cross)[3:5])
    bound = max(1e-9, BOUND / speed) * METHOD_FACTOR[method]
    msg = (f"{case} {method}: C t_arrival {m['t_arrival']!r}, reference {ref.t_cross!r}, bound {bound:.3g} s "
           f"(speed {speed:.3g} m/s)")
    print(msg)
    assert m["arrived"] == 1 and abs(m["t_arrival"] - ref.t_cross) <= bound, msg


def test_the_reference_sees_an_arrival_inside_one_step(tl):
    """Section 4's Cartesian run passes by the target (y through 0 at 16.39 s, x = -1.3e-11 m) with e below 1e-9 m
    for a fraction of a millisecond: the reference's crossing comes from e's minimum (`radial`), as no step end of
    DOP853 falls inside the dip; today's RK4 C at dt = 1e-4, whose step ends do, arrives 2.2e-9 s from it."""
    law = "cartesian"
    s, cond, p_truth = campaign_case(law, "ideal")
    S, m, ref = run_both(tl, law, s, cond, p_truth, t_final=T_FINAL, dt=1e-4, e_stop=1e-9, seed=SEED, index=INDEX)
    assert m["arrived"] == 1 and ref.t_cross is not None
    gap = abs(m["t_arrival"] - ref.t_cross)
    print(f"rk4 t_arrival {m['t_arrival']!r}, reference {ref.t_cross!r}: {gap:.3g} s")
    assert gap <= 1e-7


def test_a_diverging_loop_runs_away_within_its_step_budget(tl):
    """The `noise` condition's loop (10 Hz, no force limits, Section 4's start) diverges: the reference's speed
    passes 100 m/s within 0.3 s. The adaptive C follows it until its budget of TRUTH_STEP_BUDGET attempts per
    simulated second is spent, and ends ERR_RUNAWAY there, long before t_final, its state the diverged one."""
    law = "cartesian"
    ref, _ = campaign_reference(law, "noise")
    assert math.hypot(*ref.at(0.3)[3:5]) > 100.0
    s, cond, p_truth = campaign_case(law, "noise")
    t_final = 10.0
    _, _, res, m = tl.simulate(law, s.s0, p_nominal=s.p, k=s.k, inputs=s.input_values, conditions=cond,
                               p_truth=p_truth, seed=SEED, index=INDEX, t_final=t_final, dt=DT, e_stop=1e-6,
                               sample_dt=0.1, check_every=0, method="dop853")
    budget = float(tl.lib.reg.c["constants"]["TRUTH_STEP_BUDGET"])
    assert m["status"] == tl.lib.codes["ERR_RUNAWAY"], m["status"]
    assert m["t_end"] < 0.5 * t_final
    assert res.n_steps + res.n_rejected == pytest.approx(budget * t_final, rel=1e-3)
    assert max(m["abs_u_end"], m["abs_v_end"]) > 100.0 or m["abs_r_end"] > 100.0
