"""The truth plant and the sampled controller in C (issue 11): one run, and the batch a campaign chunk runs.

    cond = truth.Conditions.ideal()                        # or Conditions.of(scn), from the scenario's tables
    out = truth.run_batch("paper", s0, p_nominal=p, k=k, inputs=None, conditions=cond, p_truth=P,
                          seed=1, index=np.arange(n, dtype=np.uint64), t_final=30, dt=1e-3, e_stop=1e-3,
                          check_every=10, check_rtol=1e-6)  # {column: array of n}, columns METRIC_COLUMNS
    samples, metrics = truth.run(scn, "paper")             # one trajectory of a scenario
    samples, controls, res, metrics = truth.trace(scn, "paper")   # with the applied tau and the measurements

The controller is the verified law on the nominal parameters, fed the measured state; the plant
is the generated truth kernel at p_truth with the current (docs/truth-plant.md). Everything about
the C comes from spec.json's "c"."truth" block: the settings' names and ranges, the metrics struct
(and from it METRIC_COLUMNS and METRIC_UNITS), the status codes; nothing is typed again here.
A trajectory depends only on (seed, index): split a batch any way.

A law with controller states x_c (the controller's memory) runs on its x = (s, x_c): s0 is then the
law's x0 (clib's n_x(law) wide: the scenario's s0 followed by the law's initial x_c, as the ideal
run's), and the sample rows are (t, x). Only s is measured; sampled, x_c is stepped by forward
Euler at the control period and held; continuous, with the plant in the RK4 stages.
"""
import ctypes
import math
from dataclasses import dataclass, fields

import numpy as np

from . import clib, registry
from .result import RunResult, RunStatus

_CTYPES = {"int": ctypes.c_int, "long": ctypes.c_long, "double": ctypes.c_double}
_R = ctypes.POINTER(ctypes.c_double)


def block(reg=None):
    """spec.json's "c"."truth"; ValueError when the spec has no truth plant."""
    reg = reg or registry.load()
    tb = reg.c.get("truth")
    if not tb:
        raise ValueError("this spec has no truth plant (spec.json c.truth is null: its model is not planar with "
                         "eta_dot = R(psi) nu, or R(psi) nu + an unknown current, see derivations/truth.py); run "
                         "the ideal backends instead")
    return tb


def _columns():
    try:
        cols = block()["columns"]
    except (ValueError, FileNotFoundError):
        return (), {}
    return tuple(c["name"] for c in cols), {c["name"]: c["unit"] for c in cols}


# One row per trajectory of a campaign: the metrics' columns and units, from the registry.
METRIC_COLUMNS, METRIC_UNITS = _columns()


def _options_type(n_s, n_p, n_tau, real=ctypes.c_double):
    """<prefix>truth_options; real is the build's real type (p_truth is float in the float build)."""
    class TruthOptions(ctypes.Structure):
        _fields_ = [("tau_max", ctypes.c_double * n_tau), ("tau_rate_max", ctypes.c_double * n_tau),
                    ("p_truth", real * n_p), ("vc_x", ctypes.c_double), ("vc_y", ctypes.c_double),
                    ("gm_tau", ctypes.c_double), ("gm_sigma", ctypes.c_double),
                    ("noise_sigma", ctypes.c_double * n_s), ("f_c", ctypes.c_double), ("delay", ctypes.c_int),
                    ("hold_radius", ctypes.c_double), ("seed", ctypes.c_ulonglong), ("index", ctypes.c_ulonglong)]
    return TruthOptions


def _metrics_type(metrics):
    class TruthMetrics(ctypes.Structure):
        _fields_ = [(m["field"], _CTYPES[m["ctype"]] * m["n"] if m["n"] else _CTYPES[m["ctype"]]) for m in metrics]
    return TruthMetrics


@dataclass(frozen=True)
class Conditions:
    """What the truth plant and the controller differ by, besides the parameters (p_truth):
    per-force limits, the current, per-state noise, the controller's rate and delay."""
    tau_max: tuple            # per force, N / N m; inf: none
    tau_rate_max: tuple       # per force, per s; inf: none
    current_x: float = 0.0    # m/s, inertial
    current_y: float = 0.0
    current_tau: float = 0.0  # s, 0: constant
    current_sigma: float = 0.0
    noise_sigma: tuple = ()   # per state, state units
    f_c: float = 0.0          # Hz, 0: continuous
    delay: int = 0            # samples

    @classmethod
    def ideal(cls, reg=None):
        reg = reg or registry.load()
        n_tau, n_s = len(reg.forces), len(reg.states)
        return cls((math.inf,) * n_tau, (math.inf,) * n_tau, noise_sigma=(0.0,) * n_s)

    @classmethod
    def from_settings(cls, values, reg=None):
        """From {scenario key: value} of the truth tables (missing keys at their defaults)."""
        tb = block(reg)
        per = {}
        scalars = {}
        for st in tb["settings"]:
            if st["field"] in ("p_truth", "seed"):
                continue
            v = float(values.get(st["key"], st["default"]))
            if st["index"] is None:
                scalars[st["field"]] = v
            else:
                per.setdefault(st["field"], []).append(v)
        return cls(tuple(per["tau_max"]), tuple(per["tau_rate_max"]), scalars["vc_x"], scalars["vc_y"],
                   scalars["gm_tau"], scalars["gm_sigma"], tuple(per["noise_sigma"]), scalars["f_c"],
                   int(scalars["delay"]))

    @property
    def is_ideal(self):
        return (all(math.isinf(x) for x in self.tau_max + self.tau_rate_max) and self.current_x == 0
                and self.current_y == 0 and self.current_sigma == 0 and not any(self.noise_sigma)
                and self.f_c == 0 and self.delay == 0)

    def settings(self):
        return {f.name: list(getattr(self, f.name)) if isinstance(getattr(self, f.name), tuple)
                else getattr(self, f.name) for f in fields(self)}


class TruthLib:
    """ctypes over <prefix>truth_*: the double build of the generated library (clib.load())."""

    def __init__(self, lib=None):
        self.lib = lib or clib.load()
        self.tb = block(self.lib.reg)
        n_s, n_p, n_tau = self.lib.n_s, self.lib.n_p, self.lib.n_tau
        self.Options = _options_type(n_s, n_p, n_tau)
        self.Metrics = _metrics_type(self.tb["metrics"])
        dll, pre = self.lib.dll, self.lib.prefix
        opt, res = ctypes.POINTER(self.Options), ctypes.POINTER(clib.SimOptions)
        met = ctypes.POINTER(self.Metrics)

        def sig(name, argtypes, restype=ctypes.c_int):
            fn = getattr(dll, pre + "truth_" + name)
            fn.argtypes, fn.restype = argtypes, restype
            return fn

        self._check = sig("check", [ctypes.c_int, _R, _R, _R, _R, opt, res])
        self._simulate = sig("simulate", [ctypes.c_int, _R, _R, _R, _R, opt, res, _R, ctypes.c_long, _R,
                                          ctypes.POINTER(clib.SimResult), met])
        self._batch = sig("batch", [ctypes.c_int, ctypes.c_long, _R, _R, _R, _R, opt, res, met])
        self._noise = sig("noise", [opt, ctypes.c_long, _R])
        self._current = sig("vc", [opt, ctypes.c_long, ctypes.c_double, _R])
        self._plant = sig("plant", [_R, _R, _R, _R, _R, _R])
        for name, cls in (("options_size", self.Options), ("metrics_size", self.Metrics)):
            size = sig(name, [], ctypes.c_ulong)()
            if size != ctypes.sizeof(cls):     # a layout out of step with the header: never read garbage
                raise RuntimeError(f"{pre}truth_{name} = {size} bytes, ctypes has {ctypes.sizeof(cls)}: "
                                   f"src/auvpolar/truth.py is out of step with the generated header")
        self.columns = tuple(c["name"] for c in self.tb["columns"])
        self.codes_truth = {self.lib.codes[name.removeprefix(self.lib.macro)] for name in self.tb["status"].values()}

    def check_p_truth(self, p_truth):
        """Each row of p_truth finite and within the model's declared constraints (ValueError naming it)."""
        p_truth = np.atleast_2d(np.asarray(p_truth, dtype=np.float64))
        for d, col in zip(self.lib.reg.params, p_truth.T, strict=True):
            bad = ~np.isfinite(col)
            if d.constraint == "> 0":
                bad |= ~(col > 0)
            elif d.constraint == ">= 0":
                bad |= ~(col >= 0)
            if bad.any():
                i = int(np.argmax(bad))
                raise ValueError(f"p_truth: row {i}: {d.name} = {col[i]!r} must be finite and {d.constraint} "
                                 f"(the model's constraint; with a mismatch delta_{d.name} > -1)")

    def options(self, conditions, p_truth, seed, index, hold_radius=0.0):
        """The C struct; hold_radius > 0 runs on after the arrival and measures the hold (0: first passage)."""
        o = self.Options()
        o.tau_max[:] = [float(x) for x in conditions.tau_max]
        o.tau_rate_max[:] = [float(x) for x in conditions.tau_rate_max]
        o.p_truth[:] = [float(x) for x in p_truth]
        o.vc_x, o.vc_y = float(conditions.current_x), float(conditions.current_y)
        o.gm_tau, o.gm_sigma = float(conditions.current_tau), float(conditions.current_sigma)
        o.noise_sigma[:] = [float(x) for x in conditions.noise_sigma]
        o.f_c, o.delay = float(conditions.f_c), int(conditions.delay)
        o.hold_radius = float(hold_radius)
        o.seed, o.index = _uint64("seed", seed), _uint64("index", index)
        return o

    def refused(self, rc, where):
        """A ValueError naming the field, from the manifest's status list."""
        entry = self.lib.messages.get(rc, {})
        return ValueError(f"{self.lib.prefix}truth_{where}: {entry.get('message', self.lib.strerror(rc))} "
                          f"(status {rc})")

    def metrics_dict(self, ms):
        """{column: array} of a sequence of metrics structs."""
        out = {}
        for c in self.tb["columns"]:
            if c["index"] is None:
                out[c["name"]] = np.array([getattr(m, c["field"]) for m in ms])
            else:
                out[c["name"]] = np.array([getattr(m, c["field"])[c["index"]] for m in ms])
        return out

    def noise(self, conditions, seed, index, j):
        o = self.options(conditions, [1.0] * self.lib.n_p, seed, index)
        out = np.zeros(self.lib.n_s)
        rc = self._noise(ctypes.byref(o), int(j), out.ctypes.data_as(_R))
        if rc:
            raise self.refused(rc, "noise")
        return out

    def current(self, conditions, seed, index, n, h):
        o = self.options(conditions, [1.0] * self.lib.n_p, seed, index)
        out = np.zeros(2)
        rc = self._current(ctypes.byref(o), int(n), float(h), out.ctypes.data_as(_R))
        if rc:
            raise self.refused(rc, "vc")
        return out

    def plant(self, s, tau, p, vc, vc_dot):
        lib = self.lib
        out = np.full(lib.n_s, np.nan)
        rc = self._plant(*(lib.ptr(lib.arr(a, n)) for a, n in ((s, lib.n_s), (tau, lib.n_tau), (p, lib.n_p),
                                                                 (vc, 2), (vc_dot, 2))), out.ctypes.data_as(_R))
        return rc, out

    def simulate(self, law, s0, *, p_nominal, k, inputs, conditions, p_truth, seed=0, index=0, t_final, dt,
                 e_stop, sample_dt, check_every=10, check_rtol=1e-6, method="rk4", rtol=1e-10, atol=None,
                 hold_radius=0.0):
        """One trajectory: (samples (t, x_true) rows, controls (t, tau applied, measured s) rows,
        SimResult, {column: value}); s0 is the law's x0 (n_x(law) wide: s0, then x_c0). method: rk4 at
        dt (check_every, check_rtol its step-doubling watch), or dopri5, dop853, auto at rtol, atol
        (None: 1e-9 e_stop) between the dt grid's breaks (docs/truth-plant.md). hold_radius > 0: the
        run goes on after the arrival to t_final, and t_left, e_hold_max measure the hold."""
        lib = self.lib
        spec = lib.law(law)
        n_x = lib.n_x(spec)
        opt = lib.options(t_final, dt, e_stop, sample_dt, check_every, check_rtol, method, rtol, atol)
        arrays = [lib.arr(s0, n_x), lib.arr(p_nominal, lib.n_p), lib.arr(k, len(spec.gains))]
        in_ = lib.law_inputs(spec, inputs)
        self.check_p_truth(lib.arr(p_truth, lib.n_p))
        o = self.options(conditions, lib.arr(p_truth, lib.n_p), seed, index, hold_radius)
        rows = max(int(lib._c_max_samples(ctypes.byref(opt))), 1)
        samples = np.zeros((rows, 1 + n_x))
        controls = np.zeros((rows, 1 + lib.n_tau + lib.n_s))
        res, met = clib.SimResult(), self.Metrics()
        rc = self._simulate(spec.index, *(lib.ptr(a) for a in arrays), lib.ptr(in_), ctypes.byref(o), ctypes.byref(opt),
                            samples.ctypes.data_as(_R), rows, controls.ctypes.data_as(_R), ctypes.byref(res),
                            ctypes.byref(met))
        if rc not in lib.run_ends:
            raise self._why(rc, opt, arrays, in_, "simulate")
        n = res.n_samples
        return samples[:n].copy(), controls[:n].copy(), res, {c: v[0] for c, v in self.metrics_dict([met]).items()}

    def _why(self, rc, opt, arrays, in_, where):
        """The ideal checks' reasons (clib.why) for the run's own arguments, the manifest's for the truth's."""
        if rc in self.codes_truth:
            return self.refused(rc, where)
        why = self.lib.why(rc, opt, dict(zip(("s0", "p", "k"), arrays, strict=True)), in_)
        return ValueError(f"{self.lib.prefix}truth_{where}: {why} ({self.lib.strerror(rc)}, status {rc})")

    def batch(self, law, s0, *, p_nominal, k, inputs, conditions, p_truth, seed, index, t_final, dt, e_stop,
              check_every=10, check_rtol=1e-6, method="rk4", rtol=1e-10, atol=None, hold_radius=0.0):
        lib = self.lib
        spec = lib.law(law)
        s0 = np.ascontiguousarray(s0, dtype=np.float64)
        n = s0.shape[0] if s0.ndim == 2 else -1
        n_x = lib.n_x(spec)     # a law with controller states: each row is its x0 = (s0, x_c0)
        if s0.ndim != 2 or s0.shape[1] != n_x:
            raise ValueError(f"s0: must be an (N, {n_x}) array"
                             + (f" (the states, then the {law} law's controller states)" if n_x != lib.n_s else "")
                             + f", got shape {s0.shape}")
        p_truth = np.ascontiguousarray(p_truth, dtype=np.float64)
        if p_truth.shape != (n, lib.n_p):
            raise ValueError(f"p_truth: must be an (N, {lib.n_p}) array with N = {n} (s0's rows), got shape "
                             f"{p_truth.shape}")
        index = np.asarray(index)
        if index.shape != (n,) or not (np.issubdtype(index.dtype, np.integer)) or (index.size and index.min() < 0):
            raise ValueError(f"index: must be an (N,) array of integers >= 0 with N = {n}, got shape {index.shape} "
                             f"of {index.dtype}")
        self.check_p_truth(p_truth)
        opt = lib.options(t_final, dt, e_stop, t_final, check_every, check_rtol, method, rtol, atol)
        arrays = [lib.arr(p_nominal, lib.n_p), lib.arr(k, len(spec.gains))]
        in_ = lib.law_inputs(spec, inputs)
        opts = (self.Options * max(n, 1))()
        if n:   # one struct filled and checked, then copied to every row with its p_truth and index (numpy)
            rows = np.frombuffer(memoryview(opts).cast("B"), dtype=np.dtype(self.Options))
            rows[:] = np.frombuffer(bytes(self.options(conditions, p_truth[0], seed, int(index[0]), hold_radius)),
                                    dtype=rows.dtype)[0]
            rows["p_truth"] = p_truth
            rows["index"] = index.astype(np.uint64)
        mets = (self.Metrics * max(n, 1))()
        rc = self._batch(spec.index, n, s0.ctypes.data_as(_R), *(lib.ptr(a) for a in arrays), lib.ptr(in_), opts,
                         ctypes.byref(opt), mets)
        if rc:
            raise self._why(rc, opt, [s0, *arrays], in_, "batch")
        return self.metrics_dict(mets[:n])


def _uint64(name, x):
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or not 0 <= int(x) < 2**64:
        raise ValueError(f"{name}: must be an integer in [0, 2^64), got {x!r}")
    return int(x)


_libs = {}


def lib():
    """The TruthLib of the generated folder's double build (built once)."""
    key = id(clib.load())
    if key not in _libs:
        _libs[key] = TruthLib(clib.load())
    return _libs[key]


def run_batch(law, s0, *, p_nominal, k, inputs, conditions, p_truth, seed, index, t_final, dt, e_stop,
              check_every=10, check_rtol=1e-6, method="rk4", rtol=1e-10, atol=None, hold_radius=0.0):
    """N trajectories through <prefix>truth_batch: {column: (N,) array} for METRIC_COLUMNS. s0 is
    (N, NS), or (N, n_x(law)) for a law with controller states (x0 = (s0, x_c0) per row), p_truth
    (N, NP) (the truth plant's parameters of each), index (N,) uint64: with seed, the key of each
    trajectory's noise and current. hold_radius > 0: station keeping, each run goes on after its
    arrival (t_left, e_hold_max). ValueError naming the field for bad input."""
    return lib().batch(law, s0, p_nominal=p_nominal, k=k, inputs=inputs, conditions=conditions, p_truth=p_truth,
                       seed=seed, index=index, t_final=t_final, dt=dt, e_stop=e_stop, check_every=check_every,
                       check_rtol=check_rtol, method=method, rtol=rtol, atol=atol, hold_radius=hold_radius)


def p_truth_of(p_nominal, delta):
    """truth = nominal * (1 + delta), per parameter."""
    return np.asarray(p_nominal, dtype=float) * (1.0 + np.asarray(delta, dtype=float))


def deltas_of(settings, reg=None):
    """The mismatch delta of each parameter, in declared order, from the truth settings (scenario keys)."""
    keyed = sorted((st["index"], st["key"]) for st in block(reg)["settings"] if st["field"] == "p_truth")
    return np.array([float(settings.get(key, 0.0)) for _, key in keyed])


def integration(scn):
    """The integrator settings a truth run of `scn` takes (TruthLib.simulate and batch, run_batch):
    t_final, dt, e_stop, the RK4 watch, the method and its tolerances."""
    return dict(t_final=scn.t_final, dt=scn.dt, e_stop=scn.e_stop, check_every=scn.check_every,
                check_rtol=scn.check_rtol, method=scn.method, rtol=scn.rtol, atol=scn.atol_value)


def trace(scn, law=None):
    """One trajectory of a scenario on the truth plant: (samples, controls, SimResult, metrics).
    The scenario's [plant], [current], [noise], [control] tables and [run] seed give the truth;
    the trajectory's index is 0. controls: rows (t, tau applied, measured state) beside the samples."""
    law = law or scn.laws[0]
    scn = scn.with_law(law)
    settings = scn.truth
    x0 = np.asarray(registry.load().law(law).x0(scn.s0), dtype=float)   # (s0, x_c0)
    return lib().simulate(law, x0, p_nominal=scn.p, k=scn.k, inputs=scn.input_values,
                          conditions=Conditions.from_settings(settings), p_truth=p_truth_of(scn.p, deltas_of(settings)),
                          seed=int(settings.get("seed", 0)), index=0, sample_dt=scn.sample_dt, **integration(scn))


def run(scn, law=None):
    """One trajectory of a scenario on the truth plant: (samples (t, x_true) rows, {column: value})."""
    samples, _, _, metrics = trace(scn, law)
    return samples, metrics


def result(scn, law):
    """The RunResult of a truth run (what `simulate --backend c` gives with any non-ideal setting):
    the true state at the samples, the applied tau beside it, the metrics in stats["truth"]."""
    samples, controls, res, metrics = trace(scn, law)
    t, s = samples[:, 0].copy(), samples[:, 1:].copy()
    status = RunStatus.from_c(res.status, lib().lib.c, res.arrived)
    if status is RunStatus.STIFF:     # RK4's watch (an adaptive truth run goes on when stiff)
        message = (f"the truth run stopped at t = {res.t_end:.6g} s, e = {res.e_end:.3g} m: the RK4 step dt = "
                   f"{scn.dt:g} s is too large for the dynamics there (step-doubling error "
                   f"{res.error_estimate:.3g} x check_rtol = {scn.check_rtol:g}; about dt <= {res.dt_needed:.3g} s)")
    elif status is RunStatus.NONFINITE:
        message = f"the truth run's state became non-finite after t = {res.t_end:.6g} s"
    elif status is RunStatus.ARRIVED:
        message = f"the true e < e_stop = {scn.e_stop:g} m at t = {metrics['t_arrival']:.6g} s (truth plant)"
    elif status is RunStatus.HORIZON:
        message = f"reached the horizon t_final = {scn.t_final:g} s (truth plant)"
    else:       # UNDERFLOW, MAX_STEPS or RUNAWAY (the adaptive methods'; RK4 within MAX_STEPS reaches none)
        message = (f"the truth run stopped at t = {res.t_end:.6g} s, e = {res.e_end:.3g} m: "
                   f"{lib().lib.strerror(res.status)}")
    n_tau = len(lib().lib.reg.forces)
    clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v.item() if hasattr(v, "item") else v)
             for k, v in metrics.items()}
    rk4 = scn.method == "rk4"
    stats = {"method": "truth plant, RK4" if rk4 else f"truth plant, {scn.method}", "dt": scn.dt,
             "n_steps": res.n_steps, "check_every": scn.check_every, "check_rtol": scn.check_rtol,
             "error_estimate": res.error_estimate,
             **({} if rk4 else {"rtol": scn.rtol, "atol": scn.atol_value, "n_rejected": res.n_rejected,
                                "n_rhs": res.n_rhs, "method_used": lib().lib.methods[res.method_used]}),
             "arrival_resolution": "linear in the step" if rk4 else "bisected on the dense output to 2.5e-13 s",
             "truth": {"settings": dict(scn.truth), "metrics": clean,
                       "units": {c: METRIC_UNITS[c] for c in clean}}}
    stiff = ({"t": res.t_end, "e": res.e_end, "dt": scn.dt, "dt_needed": res.dt_needed,
              "error_estimate": res.error_estimate, "dt_advised": None} if status is RunStatus.STIFF else None)
    return RunResult(law, "c", t, s, status, message, metrics["t_arrival"] if res.arrived else None, stiff=stiff,
                  stats=stats, tau_applied=controls[:, 1:1 + n_tau].copy())
