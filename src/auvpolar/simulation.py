"""The closed loop integrated with the generated functions only.

    res = simulation.run(scn, "paper")          # scn: a validated scenario.Scenario; any law of the registry
    res.t, res.s                              # a RunResult: samples: times (n,) and states (n, n_s)
    cols = simulation.derived(res, scn)         # e, theta, phi, tau, V, V_dot at every sample
    auvpolar.simulate(law="paper")            # the Python API over it (api.py): validated, a Result

Which functions a law runs on, what its tau kernel takes (the state, or xi = the chart's
coordinates and the velocities) and which inputs follow its gains all come from the registry.

Backends:
- `casadi`: CVODES (BDF, Newton with the exact Jacobian) on g.closed_loop_<law>, rtol from the
  scenario and the C library's error weights: rtol times each state's scale (e for a position, so the
  tolerance follows the distance), atol their floor (_Cvodes). It steps over the output grid (one
  sample every sample_dt) and, at the first sample with e < e_stop, finds the crossing time by an
  Illinois root search over integrations from the sample before, so the run ends at e = e_stop and
  never comes near the singular point e = 0.
- `c`: the generated C library's fixed-step RK4 loop (clib), which watches its step with a
  step-doubling error estimate and stops with status RunStatus.STIFF (time, e, and the step needed) rather
  than returning a trajectory it cannot vouch for. Its arrival time is the first step with e < e_stop.

Singular laws divide by e: a run always stops at e < e_stop (>= E_MIN of the manifest) and nothing
is evaluated below it.
"""
import math
import sys
from contextlib import contextmanager
from dataclasses import replace

import casadi
import numpy as np

from . import atomic, registry, scenario, truth
from . import generated as g
from .result import RunResult, RunStatus

__all__ = ["RunResult", "run", "derived", "columns", "write_csv", "BACKENDS"]

POLAR = ("e", "theta", "phi")   # what the distance chart's conversion returns (spec API: polar_chart)
CHUNK = 100                  # samples per CVODES call
ROOT_XTOL = 1e-12            # s, arrival-time resolution of the casadi backend
MAX_NUM_STEPS = 200_000      # CVODES steps per call before it gives up
PROGRESS_DELAY = 2.0         # s: runs shorter than this show no progress bar
MIN_WORK_EXPONENT = 0.5      # CVODES steps growing like e^-k with k above this ...
RUNAWAY_CHUNKS = 3           # ... over this many chunks in a row ...
RUNAWAY_SPAN = 10.0          # ... while e shrank by this factor is a runaway (a burst of three chunks can be transient)


def columns(reg=None, law=None):
    """The CSV columns: t, the states, e, theta, phi, the forces, V, V_dot, then the law's controller
    states (a law without any has none)."""
    reg = reg or registry.load()
    xc = reg.law(law).xc_names if law is not None else ()
    return ("t", *reg.state_names, *POLAR, *(d.name for d in reg.forces), "V", "V_dot", *xc)


def initial_state(scn, law):
    """The closed loop's initial state (registry.Law.x0): s0, then the law's controller states."""
    return np.asarray(registry.load().law(law).x0(scn.s0), dtype=float)


def _args(scn):
    """The arguments of a law's functions after s (or xi): p, k and its inputs, one scalar each."""
    return (scn.p, scn.k, *scn.input_values)


class _Cvodes:
    """Time-scaled CVODES integrators of the autonomous closed loop: ds/dsigma = T f(s), sigma in [0, 1],
    on the state divided by a scale per state, w = s / D.

    CVODES takes one scalar absolute tolerance; a fixed one (1e-9 e_stop) is 1e9 times below the states
    in the middle of a run, and where a state crosses zero its weight falls to it: with e_stop = 1e-12 a
    smooth law then took 1e5 steps per second. Integrating w with abstol = rtol gives each state the
    weight rtol |s_i| + rtol D_i, and D is set at the start of every call from the state there (the C
    library's adaptive weights, docs/integrators.md): rtol times e for a position, the velocities' size
    plus e for a velocity, 1 rad for an angle, so the tolerance follows the distance down to the
    arrival; atol (default 1e-9 e_stop) stays their floor, D_i + atol / rtol."""

    def __init__(self, law, scn):
        closed_loop = g.load(law.functions["closed_loop"])
        n_s = closed_loop.size1_in(0)
        w = casadi.SX.sym("w", n_s)
        D = casadi.SX.sym("D", n_s)
        values = [list(scn.p), list(scn.k), *([x] for x in scn.input_values)]
        par = casadi.SX.sym("par", sum(len(v) for v in values))
        T = casadi.SX.sym("T")
        ends = np.cumsum([0] + [len(v) for v in values])
        ode = T * closed_loop(w * D, *(par[int(a):int(b)] for a, b in zip(ends[:-1], ends[1:], strict=True))) / D
        dae = {"x": w, "p": casadi.vertcat(par, D, T), "ode": ode}
        # SUNDIALS's own messages give its scaled time sigma: silenced, failed_at() gives the real one
        opts = {"reltol": scn.rtol, "abstol": scn.rtol, "max_num_steps": MAX_NUM_STEPS,
                "disable_internal_warnings": True}
        self.grid = casadi.integrator("grid", "cvodes", dae, 0.0, list(np.arange(1, CHUNK + 1) / CHUNK), opts)
        self.one = casadi.integrator("one", "cvodes", dae, 0.0, 1.0, opts)
        self.par = [x for v in values for x in v]
        reg = registry.load()
        units = {d.name: d.unit for d in reg.states}
        # the law's controller states (after s) are scaled like an angle: 1, plus the floor
        names = (*reg.state_names, *law.xc_names)
        self.angle = np.array([(name in reg.pose and units[name] == "rad") or name not in units for name in names])
        self.velocity = np.array([name in reg.velocities for name in names])
        self.floor = scn.atol_value / scn.rtol

    def scales(self, s):
        """D at the state s: e for a position, |nu|_1 + e for a velocity, 1 for an angle; + atol / rtol."""
        s = np.asarray(s, dtype=float).ravel()
        e = _distance(s)
        D = np.where(self.angle, 1.0, np.where(self.velocity, np.abs(s[self.velocity]).sum() + e, e))
        return D + self.floor

    def chunk(self, s, span):
        """States at span/CHUNK, 2 span/CHUNK, ..., span after s: (n_s, CHUNK)."""
        self.last = self.grid
        D = self.scales(s)
        w = np.asarray(s, dtype=float).ravel() / D
        return np.array(self.grid(x0=w, p=self.par + list(D) + [span])["xf"]) * D[:, None]

    def advance(self, s, h):
        self.last = self.one
        D = self.scales(s)
        w = np.asarray(s, dtype=float).ravel() / D
        return np.array(self.one(x0=w, p=self.par + list(D) + [h])["xf"]).ravel() * D

    def steps(self):
        """CVODES steps of the last call."""
        return int(self.last.stats()["nsteps"])

    def failed_at(self, t0, span):
        """The real time (s) the last call had reached: sigma in [0, 1] of its span after t0."""
        return t0 + float(self.last.stats()["tcur"]) * span


def _distance(s):
    return math.hypot(s[0], s[1])


def _arrival(cv, s_prev, h, e_stop):
    """The time tau in (0, h] after s_prev when e = e_stop, and the state there (Illinois method on log e)."""
    f_lo = math.log(_distance(s_prev) / e_stop)          # > 0
    s_hi = cv.advance(s_prev, h)
    f_hi = math.log(_distance(s_hi) / e_stop)            # < 0
    lo, hi, best = 0.0, h, (h, s_hi)
    side = 0
    for _ in range(100):
        if hi - lo <= ROOT_XTOL:
            break
        tau = hi - f_hi * (hi - lo) / (f_hi - f_lo)
        if not (lo < tau < hi):
            tau = 0.5 * (lo + hi)
        s_tau = cv.advance(s_prev, tau)
        f = math.log(_distance(s_tau) / e_stop)
        if f < 0:
            hi, f_hi, best = tau, f, (tau, s_tau)
            if side == -1:
                f_lo *= 0.5
            side = -1
        elif f > 0:
            lo, f_lo = tau, f
            if side == 1:
                f_hi *= 0.5
            side = 1
        else:
            return tau, s_tau
    return best


def _reach(e, e_before, span, t_left, e_stop):
    """The smallest e the run can still come to: e_stop, or e at t_final if it goes on shrinking at
    its rate over the last call (from e_before to e in span s), whichever is larger (reached first)."""
    if not 0 < e < e_before:
        return max(e, e_stop)
    return max(e_stop, e * math.exp(-math.log(e_before / e) * t_left / span))


def _steps_needed(steps, exponents, e, e_stop):
    """CVODES's steps per output interval at e = e_stop (the caller passes _reach's: the earlier of
    e_stop and t_final), extrapolated from its work so far when
    that work grows like a power of 1/e: steps ~ e^-k with k >= MIN_WORK_EXPONENT in each of the
    last RUNAWAY_CHUNKS chunks or more, over a streak in which e shrank by RUNAWAY_SPAN at least.
    That is the signature of dynamics that speed up as e shrinks, as the corrected law's
    oscillation, frequency 1/(sqrt(m_v) e), does near the target. A Cartesian run's work can rise
    for two or three chunks and fall again, over less than a decade of e. `exponents` holds
    (k, e at the chunk's start) per chunk; None when there is no runaway."""
    streak = 0
    while streak < len(exponents) and exponents[-1 - streak][0] >= MIN_WORK_EXPONENT:
        streak += 1
    if e <= e_stop or streak < RUNAWAY_CHUNKS or exponents[-streak][1] < RUNAWAY_SPAN * e:
        return None
    return steps / CHUNK * (e / e_stop) ** exponents[-1][0]


def _run_casadi(law, scn, progress=lambda t: None, interrupted=lambda: False):
    cv = _Cvodes(scn.law, scn)
    steps_prev, e_prev, exponents = None, None, []
    h = scn.sample_dt
    n_full = int(math.floor(scn.t_final / h + 1e-9))
    ts, ss = [0.0], [initial_state(scn, law)]
    status, t_arrival, message = RunStatus.HORIZON, None, f"reached the horizon t_final = {scn.t_final:g} s"
    j = 0
    span = CHUNK * h      # the simulated time of the call in progress, to unscale CVODES's messages
    try:
        while j < n_full:
            m = min(CHUNK, n_full - j)
            if m == CHUNK:
                span = CHUNK * h
                X = cv.chunk(ss[-1], span)
            else:
                X = np.empty((len(ss[-1]), m))
                x = ss[-1]
                span = h
                for i in range(m):
                    x = cv.advance(x, h)
                    X[:, i] = x
            if not np.all(np.isfinite(X)):
                bad = int(np.argmax(~np.all(np.isfinite(X), axis=0)))
                X = X[:, :bad]
                status, message = RunStatus.NONFINITE, f"the state became non-finite after t = {(j + bad) * h:g} s"
            e = np.hypot(X[0], X[1])
            below = np.nonzero(e < scn.e_stop)[0]
            if below.size:
                i = int(below[0])
                for q in range(i):
                    ts.append((j + q + 1) * h)
                    ss.append(X[:, q])
                tau, s_end = _arrival(cv, ss[-1], h, scn.e_stop)
                t_arrival = ts[-1] + tau
                ts.append(t_arrival)
                ss.append(s_end)
                status, message = RunStatus.ARRIVED, f"e < e_stop = {scn.e_stop:g} m at t = {t_arrival:.6g} s"
                break
            for q in range(X.shape[1]):
                ts.append((j + q + 1) * h)
                ss.append(X[:, q])
            if status is RunStatus.NONFINITE:
                break
            j += m
            progress(ts[-1])
            if interrupted():
                status, message = RunStatus.INTERRUPTED, _interrupted_message(ts[-1], ts)
                break
            steps, e = cv.steps(), _distance(ss[-1])
            if steps_prev and e_prev > e:
                exponents.append((math.log(steps / steps_prev) / math.log(e_prev / e), e_prev))
            e_reach = _reach(e, e_prev or e, span, scn.t_final - ts[-1], scn.e_stop)
            steps_prev, e_prev = steps, e
            needed = _steps_needed(steps, exponents, e, e_reach)
            if needed is not None and needed > MAX_NUM_STEPS:
                status = RunStatus.SOLVER_FAILED
                where = (f"e_stop = {scn.e_stop:g} m" if e_reach == scn.e_stop else
                         f"e = {e_reach:.3g} m, where e would be at t_final = {scn.t_final:g} s at its present rate")
                message = (f"CVODES stopped at t = {ts[-1]:g} s, e = {e:.3g} m: its steps grow like "
                           f"e^-{exponents[-1][0]:.2f} as e shrinks ({steps} for the last {span:g} s), so near "
                           f"{where} it would need about {needed:.2g} steps per {h:g} s, above "
                           f"max_num_steps = {MAX_NUM_STEPS}: {'e_stop' if e_reach == scn.e_stop else 't_final'} "
                           f"is out of reach. A larger --e-stop "
                           f"or a shorter --t-final ends the run before the dynamics outrun the solver")
                break
        else:
            rest = scn.t_final - n_full * h
            if rest > 1e-9 * h:
                span = rest
                x = cv.advance(ss[-1], rest)
                if _distance(x) < scn.e_stop:
                    tau, x = _arrival(cv, ss[-1], rest, scn.e_stop)
                    status, t_arrival = RunStatus.ARRIVED, ts[-1] + tau
                    message = f"e < e_stop = {scn.e_stop:g} m at t = {t_arrival:.6g} s"
                    ts.append(t_arrival)
                else:
                    ts.append(scn.t_final)
                ss.append(x)
    except RuntimeError as exc:      # CVODES gave up (too many steps, convergence failure)
        status = RunStatus.SOLVER_FAILED
        message = (f"CVODES failed after t = {ts[-1]:g} s (the last sample, e = {_distance(ss[-1]):.3g} m): "
                   f"it gave up at t = {cv.failed_at(ts[-1], span):.6g} s: {str(exc).splitlines()[-1]}")
    return RunResult(law, "casadi", np.array(ts), np.array(ss), status, message, t_arrival,
                  stats={"rtol": scn.rtol, "atol": scn.atol_value, "integrator": "cvodes"})


def _run_c(law, scn, progress, interrupted):
    if not scn.truth_ideal:     # any non-ideal setting runs the truth plant and the sampled controller
        return truth.result(scn, law)
    from . import clib
    lib = clib.load()
    run = lib.start(law, initial_state(scn, law), scn.p, scn.k, scn.input_values, t_final=scn.t_final, dt=scn.dt,
                    e_stop=scn.e_stop,
                    sample_dt=scn.sample_dt, check_every=scn.check_every, check_rtol=scn.check_rtol,
                    method=scn.method, rtol=scn.rtol, atol=scn.atol_value)
    stopped = False
    while not run.finished:        # pieces of about 0.2 s: a Ctrl-C is seen between two of them
        run.advance()
        progress(run.t)
        if interrupted():
            stopped = True
            break
    out = run.outcome()
    t, s = out.samples[:, 0].copy(), out.samples[:, 1:].copy()
    stiff = None
    status = (RunStatus.INTERRUPTED if stopped and not run.finished else
              RunStatus.from_c(out.status, lib.c, out.arrived))
    if status is RunStatus.INTERRUPTED:
        message = _interrupted_message(out.t_end, t)
    elif status is RunStatus.STIFF:
        advice, verdict = _stiff_advice(lib, law, scn, out)
        stiff = {"t": out.t_end, "e": out.e_end, "dt": scn.dt, "dt_needed": out.dt_needed,
                 "error_estimate": out.error_estimate, "dt_advised": advice}
        message = (f"the C backend stopped at t = {out.t_end:.6g} s, e = {out.e_end:.3g} m: the RK4 step "
                   f"dt = {scn.dt:g} s is too large for the dynamics there (step-doubling error "
                   f"{out.error_estimate:.3g} x check_rtol = {scn.check_rtol:g}); {verdict}")
    elif status is RunStatus.NONFINITE:
        message = f"the C backend's state became non-finite after t = {out.t_end:.6g} s"
    elif status in (RunStatus.UNDERFLOW, RunStatus.MAX_STEPS):
        message = f"the C backend's {scn.method} stopped at t = {out.t_end:.6g} s, e = {out.e_end:.3g} m: {out.message}"
    elif status is RunStatus.ARRIVED:
        message = f"e < e_stop = {scn.e_stop:g} m at t = {out.t_end:.6g} s"
    else:
        message = f"reached the horizon t_final = {scn.t_final:g} s"
    if scn.method == "rk4":
        stats = {"method": "rk4", "dt": scn.dt, "n_steps": out.n_steps, "check_every": scn.check_every,
                 "check_rtol": scn.check_rtol, "error_estimate": out.error_estimate, "arrival_resolution": scn.dt}
    else:   # the run ends at the arrival itself, located on the dense output (ARRIVAL_TOL in the C)
        stats = {"method": scn.method, "method_used": out.method, "rtol": scn.rtol, "atol": scn.atol_value,
                 "n_steps": out.n_steps, "n_rejected": out.n_rejected, "n_rhs": out.n_rhs, "n_jac": out.n_jac,
                 "t_switch": out.t_switch if out.t_switch >= 0 else None, "arrival_resolution": 1e-12}
    return RunResult(law, "c", t, s, status, message, out.t_end if out.arrived else None, stiff=stiff, stats=stats)


ADVICE_TRIES = 8                 # candidate steps tried before advising one
ADVICE_MAX_STEPS = 20_000_000    # RK4 steps spent checking them, all tries together


def _stiff_advice(lib, law, scn, out):
    """(dt, sentence): a fixed step checked in C to pass the rest of the run (from the stop to
    t_final, e_stop or the horizon, no stiff stop), or (None, why none will). The step the
    estimate asks for shrinks with e where the dynamics speed up like 1/e (the corrected law:
    dt_needed / e stays constant), so each failed candidate tells how it scales."""
    s, t0 = out.samples[-1, 1:], out.t_end          # every candidate runs from the stop
    dt, spent, ratios = out.dt_needed, 0, [out.dt_needed / out.e_end]
    rest = scn.t_final - t0
    limit = min(ADVICE_MAX_STEPS, lib.constant("MAX_STEPS"))
    casadi = "use --backend casadi (CVODES, an adaptive step)"
    for _ in range(ADVICE_TRIES):
        if dt > rest:
            dt = rest
        # where dt_needed ~ e, the step that reaches e_stop is about ratio * e_stop
        need_at_stop = min(ratios) * scn.e_stop
        if len(ratios) >= 2 and rest / need_at_stop > lib.constant("MAX_STEPS"):
            return None, (f"no fixed step reaches e_stop = {scn.e_stop:g} m: the step needed shrinks with e "
                          f"(about {min(ratios):.3g} e here), so the run would need dt <= {need_at_stop:.3g} s, "
                          f"more than {lib.macro}MAX_STEPS steps; {casadi}, or a larger --e-stop.")
        if spent + rest / dt > limit:
            break
        spent += rest / dt
        trial = lib.simulate(law, s, scn.p, scn.k, scn.input_values, t_final=rest, dt=dt, e_stop=scn.e_stop,
                             sample_dt=rest, check_every=scn.check_every, check_rtol=scn.check_rtol)
        if trial.status == lib.codes["OK"]:
            return dt, (f"it needs dt <= {dt:.3g} s: that step passes the rest of the run (checked in C from "
                        f"t = {t0:.6g} s); use --dt {dt:.3g} or smaller, or {casadi}.")
        if trial.status != lib.codes["ERR_STIFF"]:
            break
        ratios.append(trial.dt_needed / trial.e_end)
        dt = min(trial.dt_needed, 0.9 * dt)     # strictly smaller: the tries end
    if len(ratios) >= 2:   # the scaling is measured: say what it predicts, unchecked
        need_at_stop = min(ratios) * scn.e_stop
        return None, (f"no fixed step checked in C passes the rest of the run: the step needed shrinks with e "
                      f"(about {min(ratios):.3g} e here), so reaching e_stop = {scn.e_stop:g} m would take "
                      f"dt <= {need_at_stop:.3g} s, {rest / need_at_stop:.3g} steps from t = {t0:.6g} s, more than "
                      f"the {limit:.3g} steps the advice may spend checking it; {casadi}.")
    return None, f"no fixed step checked in C passes the rest of the run; {casadi}."


def _interrupted_message(t_reached, t_samples):
    last = f"; samples kept up to t = {t_samples[-1]:.6g} s" if len(t_samples) else ""
    return f"interrupted (Ctrl-C) at t = {t_reached:.6g} s{last}"


BACKENDS = {"casadi": _run_casadi, "c": _run_c}


def run(scn, law=None, backend=None, progress=False):
    """Integrate one law of a scenario; returns a RunResult (it never raises for a stiff stop).
    The scenario, with `law` and `backend` applied, is validated first by scenario.check and
    scenario.check_run, the rules the command line applies (a dt or method the run would ignore is
    refused): a bad value raises ScenarioError naming the key, before any work.
    progress=True shows a bar on stderr for runs that take more than PROGRESS_DELAY s (the CLI
    passes `not --no-progress`). A Ctrl-C (KeyboardInterrupt) ends the run with status
    "interrupted" and the samples so far."""
    if not isinstance(scn, scenario.Scenario):
        raise scenario.ScenarioError("scenario", f"must be a scenario.Scenario, got {type(scn).__name__}")
    law = law or (scn.laws[0] if scn.laws else None)
    backend = backend or scn.backend
    scn = scenario.check_run(scenario.check(replace(scn, laws=(law,), backend=backend)))
    with _progress(scn, law, backend, progress) as update, _sigint() as interrupted:
        return BACKENDS[backend](law, scn, update, interrupted)


@contextmanager
def _sigint():
    """An interrupted() function: True once a SIGINT (Ctrl-C) has arrived. The handler only sets a
    flag, so the signal never lands as an exception inside a call into CasADi or C (CasADi runs
    Python's signal handlers from within its own calls); the runs look at the flag between pieces.
    Outside the main thread signals cannot be caught: KeyboardInterrupt is left as it is."""
    import signal
    import threading
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False
        return
    hit = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: hit.append(signum))
    try:
        yield lambda: bool(hit)
    finally:
        signal.signal(signal.SIGINT, previous)


@contextmanager
def _progress(scn, law, backend, enabled):
    """An update(t) function: a tqdm bar over simulated time, or nothing."""
    if not enabled:
        yield lambda t: None
        return
    from tqdm import tqdm
    bar = tqdm(total=scn.t_final, unit="s", desc=f"{law} ({backend})", file=sys.stderr, delay=PROGRESS_DELAY,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| t = {n:.4g}/{total:g} s [{elapsed}<{remaining}]")

    def update(t):
        bar.update(min(t, scn.t_final) - bar.n)

    try:
        yield update
    finally:
        bar.close()


def _polar(reg, S):
    """e, theta, phi at the samples: the spec's chart conversion, or (for a spec without a polar
    chart) the same convention in numpy: x = -e cos(theta), y = -e sin(theta), phi = wrap(psi - theta)."""
    n = S.shape[1]
    if reg.polar_function:
        return [np.array(a).ravel() for a in g.load(reg.polar_function).map(n)(S)]
    e, theta = np.hypot(S[0], S[1]), np.arctan2(-S[1], -S[0])
    return [e, theta, np.pi - np.mod(np.pi - (S[2] - theta), 2 * np.pi)]   # wrap to (-pi, pi]


def derived(res, scn):
    """All CSV columns at every sample, computed with the generated functions mapped over the samples."""
    reg = registry.load()
    law = reg.law(res.law)
    scn = scn.with_law(res.law)
    n = len(res.t)
    X = np.ascontiguousarray(res.s.T)                      # (n_s + n_xc, n): the closed loop's state
    n_s = len(reg.state_names)
    S, XC = X[:n_s], X[n_s:]
    named = dict(zip(reg.state_names, S, strict=True))
    named.update(zip(POLAR, _polar(reg, S), strict=True))
    args = _args(scn)
    first = S if law.xi is None else np.vstack([named[name] for name in law.xi])
    with_xc = (XC,) if law.controller_states else ()
    tau = np.array(g.load(law.functions["tau"]).map(n)(first, *with_xc, *args))
    if res.tau_applied is not None:        # a truth run: the forces applied, not the law at the true state
        tau = np.asarray(res.tau_applied, dtype=float).T
    if "lyapunov" in law.functions:
        V, V_dot = (np.array(a).ravel() for a in g.load(law.functions["lyapunov"]).map(n)(X, *args))
    else:          # an explicit law without a Lyapunov candidate
        V = V_dot = np.full(n, np.nan)
    cols = {"t": res.t, **named, **{d.name: tau[i] for i, d in enumerate(reg.forces)}, "V": V, "V_dot": V_dot,
            **dict(zip(law.xc_names, XC, strict=True))}
    return {c: np.asarray(cols[c], dtype=float).ravel() for c in columns(reg, res.law)}


def write_csv(path, cols):
    """All columns at full precision; atomically (the old complete file or the new one, never torn)."""
    table = np.column_stack(list(cols.values()))
    with atomic.open_for_write(path) as fh:
        np.savetxt(fh, table, delimiter=",", header=",".join(cols), comments="", fmt="%.17g")
