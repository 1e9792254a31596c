"""Validation: a Scenario from a flat key -> value mapping, every value checked against its key's
range and against the others (dt and t_final, f_c and dt, the model's constraints); the backend
chosen when none is given; the checks of one run (check_run) and of a Scenario however it was
built (check)."""
import math
import os
import sys
from collections.abc import Mapping, Sequence
from typing import Any

from .. import clib, constraints
from .builtin_keys import CERTIFY_DEFAULTS, LIMIT_KEYS, POLAR_KEYS, RUN_DEFAULTS
from .keyset import (
    BACKENDS,
    MAX_SAMPLES,
    TRUTH_INTEGER_KEYS,
    TRUTH_NEUTRAL_KEYS,
    Keys,
    ScenarioError,
    _show,
    allowed,
    keys,
    parse_number,
)
from .record import Scenario

PERIOD_TOL = 1e-9                    # 1/(f_c dt) within this relative distance of a whole number

# Why c is the default: the generated C library (built once, cached) with its adaptive auto runs the
# same closed loop to the same tolerances tens of times faster than CVODES through CasADi (the corrected
# law to e_stop = 1e-6: 1.6 s against 76.5 s), and the two agree (tests/test_runtime_simulate.py).
BACKEND_WHY = ("c (the generated C library, built once with gcc or $CC and cached: tens of times faster than "
               "CVODES at the same tolerances, the default when a C compiler is found) or casadi (CVODES through "
               "CasADi: no compiler needed, the default without one)")
_warned: set[str] = set()


def default_backend() -> str:
    """The backend when none is given: c when a C compiler is found (clib.compiler_found: $CC, else gcc),
    else casadi, said once per process on stderr."""
    if clib.compiler_found():
        return "c"
    if "backend" not in _warned:
        _warned.add("backend")
        print(f"auvpolar: warning: no C compiler found ({os.environ.get('CC') or 'gcc'}; set CC or install gcc): "
              f"running the casadi backend (CVODES), tens of times slower than the c backend", file=sys.stderr)
    return "casadi"


def _in_range(key: str, x: float, ks: Keys) -> float:
    rng = ks.keys[key].range
    assert rng is not None, f"{key}: a key without a range is not a number"
    if x not in rng:
        raise ScenarioError(key, f"must be {allowed(key, ks)} ({ks.keys[key].unit}), got {x!r}")
    return x


def _check_every(value: object, ks: Keys) -> int:
    ce = value
    if isinstance(ce, str):
        try:
            ce = int(ce)
        except ValueError:
            ce = None
    if isinstance(ce, bool) or not isinstance(ce, int) or not 0 <= ce <= ks.max_steps():
        raise ScenarioError("check_every", f"must be {allowed('check_every', ks)}, got {_show(value)}")
    return ce


def _laws(value: object, ks: Keys) -> tuple[str, ...]:
    if isinstance(value, str):
        items = [v.strip() for v in value.split(",")]
    elif isinstance(value, (list, tuple)):
        items = list(value)
    else:
        raise ScenarioError("law", f"must be {allowed('law', ks)}, got {_show(value)}")
    if not items or any(not isinstance(v, str) or v not in ks.laws for v in items):
        raise ScenarioError("law", f"must be {allowed('law', ks)}, got {_show(value)}")
    if len(set(items)) != len(items):
        raise ScenarioError("law", f"lists a law twice: {value!r}")
    return tuple(items)


def _blame(values: Mapping[str, Any], key: str, other: str) -> str:
    """Which of two keys a bound on their quotient names: the one the user gave, `other` if both or neither."""
    return key if key in values and other not in values else other


def _model_constraints(params: Mapping[str, float], given: Mapping[str, Any], ks: Keys) -> None:
    """The model's constraints beyond signs (spec.json "model"."constraints", e.g. M positive
    definite) at the parameters; the error names the parameters, a given one first."""
    bad = constraints.first_violated(ks.reg.data.get("model", {}).get("constraints", ()), params)
    if bad:
        text, names, value = bad
        key = next((n for n in names if n in given), names[0] if names else "params")
        raise ScenarioError(key, f"with {', '.join(f'{n} = {params[n]!r}' for n in names)} the model's constraint "
                            f"{text} does not hold (the left side is {value:.6g}): the mass matrix M must stay "
                            f"positive definite")


def _derived_param(key: str) -> None:
    if key == "m_uv":           # Section 4 prints m_uv; it is m_u - m_v of the model
        raise ScenarioError("m_uv", "is derived (m_u - m_v), not an input: remove it")


def validate(values: Mapping[str, Any], source: str = "Section 4 of the paper",
             overrides: Sequence[str] = ()) -> Scenario:
    """A Scenario from a flat key -> value mapping; raises ScenarioError on the first bad value."""
    ks = keys()
    table_of = ks.table_of
    for key in values:
        _derived_param(key)
        if key not in table_of:
            raise ScenarioError(str(key).strip() or "scenario", f"unknown key {key!r} (known: {', '.join(table_of)})")
    v = {k: d for k, d in ks.defaults.items() if d is not None}
    given_cart = [k for k in ks.cartesian if k in values]
    given_polar = [k for k in POLAR_KEYS if k in values]
    if given_cart:
        if given_polar:
            raise ScenarioError(given_cart[0], f"the initial position is either polar ({', '.join(POLAR_KEYS)}) or "
                                f"Cartesian ({', '.join(ks.cartesian)}), not both "
                                f"(also given: {', '.join(given_polar)})")
        missing = [k for k in ks.cartesian if k not in values]
        if missing:
            raise ScenarioError(missing[0], f"a Cartesian initial position needs all of {', '.join(ks.cartesian)}")
        for k in POLAR_KEYS:
            v.pop(k, None)
    v.update(values)
    if v.get("backend") is None:
        v["backend"] = default_backend()
    num = {key: _in_range(key, parse_number(key, v[key]), ks) for key in ks.numeric if key in v}
    frame = "cartesian" if given_cart else "polar"
    if not isinstance(v["method"], str) or v["method"] not in ks.methods():
        raise ScenarioError("method", f"must be {allowed('method', ks)}, got {_show(v['method'])}")
    c_backend = v["backend"] == "c"
    fixed_step = c_backend and v["method"] == "rk4"   # dt matters to RK4 alone
    rtol_min = float(ks.reg.c.get("constants", {}).get("RTOL_MIN", 0.0))
    if c_backend and not fixed_step and not num["rtol"] >= rtol_min:
        raise ScenarioError("rtol", f"must be in [{rtol_min:g}, 1) with the c backend's {v['method']} (10 machine "
                            f"epsilons: below, the error test sees only rounding), got {num['rtol']!r}")
    if fixed_step and num["dt"] > num["t_final"]:     # the casadi backend has no fixed step
        raise ScenarioError("dt", f"must not exceed t_final = {num['t_final']!r} with the c backend, got {num['dt']!r}")
    if num["t_final"] / num["sample_dt"] > MAX_SAMPLES:
        raise ScenarioError(_blame(values, "sample_dt", "t_final"),
                            f"t_final / sample_dt must be at most {MAX_SAMPLES} samples, got "
                            f"{num['t_final']!r} / {num['sample_dt']!r} = {num['t_final'] / num['sample_dt']:.3g}")
    if "atol" in num and not num["atol"] <= 1e-3 * num["e_stop"]:
        raise ScenarioError("atol", f"must be in (0, e_stop / 1000 = {1e-3 * num['e_stop']:g}] to sit far below the "
                            f"states near the target, got {num['atol']!r}")
    if "hold_radius" in num and not num["hold_radius"] >= num["e_stop"]:
        raise ScenarioError("hold_radius",
                            f"hold_radius must be at least e_stop = {num['e_stop']!r} m (station keeping starts at the "
                            f"arrival within e_stop), got {num['hold_radius']!r}")
    if not num["hold_time"] < num["t_final"]:
        raise ScenarioError("hold_time",
                            f"hold_time must be less than t_final = {num['t_final']!r} s (the run holds after it "
                            f"arrives), got {num['hold_time']!r}")
    ce = _check_every(v["check_every"], ks)
    laws = _laws(v["law"], ks)
    if not isinstance(v["backend"], str) or v["backend"] not in BACKENDS:
        raise ScenarioError("backend", f"must be {allowed('backend', ks)}, got {_show(v['backend'])}")
    if fixed_step:
        if num["sample_dt"] < num["dt"]:
            raise ScenarioError("sample_dt", f"must be at least dt = {num['dt']!r} with the c backend (it samples "
                                f"at its steps), got {num['sample_dt']!r}")
        if num["t_final"] / num["dt"] > ks.max_steps():
            raise ScenarioError(_blame(values, "t_final", "dt"),
                                f"t_final / dt must be at most {ks.max_steps():.0e} steps with the c backend, got "
                                f"{num['t_final']!r} / {num['dt']!r} = {num['t_final'] / num['dt']:.3g}")
    for law in laws:                     # an input the spec gives no default must be given
        for name in ks.reg.law(law).input_names:
            if name not in num:
                raise ScenarioError(name, f"the {law} law needs {name} ({allowed(name, ks)}, {ks.keys[name].unit}); "
                                    f"the spec gives it no default: set it in [run]")
    _model_constraints({k: num[k] for k in ks.param_keys}, values, ks)
    truth = _truth_values(values, v, num, ks, c_backend)
    initial = {k: num[k] for k in (POLAR_KEYS if frame == "polar" else ks.cartesian) + ks.velocity}
    scn = Scenario(params={k: num[k] for k in ks.param_keys}, gains={k: num[k] for k in ks.gain_keys},
                   inputs={k: num[k] for k in ks.input_keys if k in num},
                   initial=initial, frame=frame, laws=laws, backend=v["backend"], t_final=num["t_final"],
                   dt=num["dt"], e_stop=num["e_stop"], sample_dt=num["sample_dt"], rtol=num["rtol"],
                   atol=num.get("atol"), check_every=ce, check_rtol=num["check_rtol"],
                   limits={k: num[k] for k in LIMIT_KEYS}, source=source, overrides=tuple(overrides),
                   certify={k: num[k] for k in CERTIFY_DEFAULTS}, truth=truth,
                   method=v["method"], hold_radius=num.get("hold_radius"), hold_time=num["hold_time"])
    if not scn.e0 > scn.e_stop:
        key = "e0" if frame == "polar" else ks.cartesian[0]
        raise ScenarioError(key, f"the initial distance e0 = {scn.e0!r} m must exceed e_stop = {scn.e_stop!r} m")
    return scn


def _truth_integer(key: str, value: object, lo: int, hi: int, ks: Keys) -> int:
    x = value
    if isinstance(x, str):
        try:
            x = int(x.strip())
        except ValueError:
            x = None
    elif isinstance(x, float) and x.is_integer():
        x = int(x)
    if isinstance(x, bool) or not isinstance(x, int) or not lo <= x <= hi:
        raise ScenarioError(key, f"must be {allowed(key, ks)}, got {_show(value)}")
    return x


def _truth_values(given: Mapping[str, Any], v: Mapping[str, Any], num: dict[str, float], ks: Keys,
                  c_backend: bool) -> dict[str, Any]:
    """Every truth key's value, checked together: f_c against dt, what needs f_c > 0, and the
    casadi backend's refusal of anything but the ideal plant."""
    names = [k for table in ("plant", "current", "noise", "control") for k in ks.tables.get(table, ())]
    names += [k for k in TRUTH_INTEGER_KEYS if k in ks.keys and k not in names]
    if not names:
        return {}
    out = {k: num[k] for k in names if k in num}
    if "delay" in names:
        out["delay"] = _truth_integer("delay", v["delay"], 0, 1, ks)
    if "seed" in names:
        out["seed"] = _truth_integer("seed", v["seed"], 0, 2**64 - 1, ks)
    f_c, dt = out["f_c"], num["dt"]
    if f_c > 0:
        q = 1.0 / (f_c * dt)
        n = round(q)
        if n < 1 or abs(q - n) > PERIOD_TOL * n:
            raise ScenarioError("f_c", f"must be 0 (continuous) or a rate whose period 1/f_c is a whole number of "
                                f"steps dt = {dt!r} s (at most 1/dt = {1 / dt:g} Hz), got {f_c!r} "
                                f"(1/(f_c dt) = {q:.6g})")
    rates = [k for k in names if ks.keys[k].unit.endswith("/s") and k.endswith("_rate_max")]
    for k in rates:
        if math.isfinite(out[k]) and f_c == 0:
            raise ScenarioError(k, f"a rate limit needs sampled control: set f_c > 0 in [control] (got {k} = "
                                f"{out[k]!r} with f_c = 0, continuous)")
    if out["delay"] == 1 and f_c == 0:
        raise ScenarioError("delay", "a one-sample delay needs sampled control: set f_c > 0 in [control]")
    if out["current_sigma"] > 0 and out["current_tau"] == 0:
        raise ScenarioError("current_sigma", f"must be 0 for a constant current (current_tau = 0); give "
                            f"current_tau > 0 for a Gauss-Markov current, got {out['current_sigma']!r}")
    off = [k for k in names if k not in TRUTH_NEUTRAL_KEYS and out[k] != ks.defaults[k]]
    if off and not c_backend:
        raise ScenarioError("backend", f"the casadi backend integrates the ideal plant only; the truth plant's "
                            f"settings ({', '.join(off)}) need backend = \"c\" (--backend c)")
    return out


def steps_at_dt(scn: Scenario) -> bool:
    """True when a run of `scn` reads dt: the c backend's rk4, and the truth plant (its RK4 steps at
    dt; its adaptive methods keep dt as the grid of the noise, the current and the control period)."""
    return scn.backend == "c" and (scn.method == "rk4" or not scn.truth_ideal)


def check_run(scn: Scenario) -> Scenario:
    """Refuse, for one run (simulate, sweep, the API), the settings it would ignore: a dt other than
    the default where nothing steps at dt, and a method other than the default on the casadi backend.
    (A campaign always runs the truth plant, which reads dt: validate() accepts dt for it.)"""
    if scn.backend != "c" and scn.method != RUN_DEFAULTS["method"]:
        raise ScenarioError("method", f"the casadi backend always runs CVODES; method = {scn.method!r} is for "
                            f"the c backend (--backend c), got backend = {scn.backend!r}")
    if scn.dt != RUN_DEFAULTS["dt"] and not steps_at_dt(scn):
        who = (f"the c backend's {scn.method} chooses its own steps" if scn.backend == "c"
               else "the casadi backend's CVODES chooses its own steps")
        raise ScenarioError("dt", f"is the fixed step of the c backend's rk4 (and of the truth plant), but "
                            f"{who} (rtol and atol set its accuracy): give --method rk4 (with --backend c) to step "
                            f"at dt = {scn.dt!r} s, or leave dt at its default {RUN_DEFAULTS['dt']:g}")
    return scn


def check(scn: Scenario) -> Scenario:
    """Validate a Scenario however it was built (dataclasses.replace included) by the rules of
    validate(); returns the validated copy. simulation.run calls it, so the library API refuses what
    the command line refuses."""
    if not isinstance(scn, Scenario):
        raise ScenarioError("scenario", f"must be a scenario.Scenario, got {type(scn).__name__}")
    ks = keys()
    for name, names in (("params", ks.param_keys), ("gains", ks.gain_keys), ("limits", LIMIT_KEYS)):
        d = getattr(scn, name)
        if not isinstance(d, dict) or set(d) != set(names):
            raise ScenarioError(name, f"must be a dict of exactly {', '.join(names) or 'no keys'}")
    if not isinstance(scn.inputs, dict) or not set(scn.inputs) <= set(ks.input_keys):
        raise ScenarioError("inputs", f"must be a dict of the laws' inputs ({', '.join(ks.input_keys) or 'none'})")
    frames = {"polar": POLAR_KEYS + ks.velocity, "cartesian": ks.cartesian + ks.velocity}
    if scn.frame not in frames or not isinstance(scn.initial, dict) or set(scn.initial) != set(frames[scn.frame]):
        raise ScenarioError("initial", f"a {scn.frame!r} start needs exactly "
                            f"{', '.join(frames.get(scn.frame, frames['polar']))} (frame polar or cartesian)")
    if not isinstance(scn.laws, (tuple, list)):
        raise ScenarioError("law", f"must be {allowed('law', ks)}, got {_show(scn.laws)}")
    return validate(scn.values(), source=scn.source, overrides=scn.overrides)
