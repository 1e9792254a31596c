"""Scenarios: TOML files of parameters, gains, law inputs, initial values and run settings, validated.

    scn = scenario.load("scenarios/paper.toml", overrides=["k3=2.5"], law="paper,corrected")
    scn = scenario.section4()                    # Section 4's start with the spec's defaults, without a file

Every value is checked before anything runs; a bad one raises ScenarioError naming the key and
the allowed range. Keys are flat (`k3`, `e0`, `t_final`) so `--set key=value` reaches any of
them; in a TOML file they sit in the tables [params], [gains], [initial], [run] and [limits].

Where the keys come from: the model's parameters ([params]), every law's gains ([gains]) and every
law's inputs (in [run], e.g. psi_d) are read from the registry (registry.py: spec.json), with their
units, sign constraints and defaults; the run and limit keys are the runtime's own (RUN_DEFAULTS,
LIMIT_DEFAULTS of scenario_keys.py); the initial keys are the model's pose and velocities with a 0 (x0, u0, ...)
or the polar start e0, phi0, theta0, and their defaults are Section 4's start, read from
scenarios/paper.toml. Polar convention (the spec API's polar chart): x = -e cos(theta),
y = -e sin(theta), psi = theta + phi. Angles may be written as numbers or as multiples of pi:
"-pi/4", "2*pi/3".
"""
import math
import re
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

from . import constraints, registry, scenario_keys
from .paths import scenarios_dir
# the runtime's own keys, in a data module derivations/reserved.py reads too (re-exported here)
from .scenario_keys import (CERTIFY_DEFAULTS, CERTIFY_TIMEOUT_MAX, LIMIT_DEFAULTS, LIMIT_KEYS,  # noqa: F401
                            LIMIT_UNITS, POLAR_KEYS, RUN_DEFAULTS, initial_key)

BACKENDS = ("casadi", "c")
MAX_SAMPLES = 2_000_000   # output rows per run
# |angle| bound (rad) of every angle given (phi0, theta0, psi0, a law input in rad): beyond it cos and
# sin carry no digits of the angle.
ANGLE_MAX = 1e6
POSITION_MAX = 1e9        # m, |x0|, |y0| and e0: keeps e = hypot(x, y) and its square finite
# the run keys the command line takes as options (--t-final ...); every other key goes by --set
OPTION_KEYS = ("law", "backend", "method", "t_final", "dt", "e_stop", "sample_dt", "rtol", "atol")
SECTION4_FILE = "paper.toml"   # scenarios/paper.toml: Section 4 as printed, the default start

# Why c is the default: the generated C library (built once, cached) with its adaptive auto runs the
# same closed loop to the same tolerances tens of times faster than CVODES through CasADi (the corrected
# law to e_stop = 1e-6: 1.6 s against 76.5 s), and the two agree (tests/test_runtime_simulate.py).
BACKEND_WHY = ("c (the generated C library, built once with gcc or $CC and cached: tens of times faster than "
               "CVODES at the same tolerances, the default when a C compiler is found) or casadi (CVODES through "
               "CasADi: no compiler needed, the default without one)")
_warned = set()


def default_backend():
    """The backend when none is given: c when a C compiler is found (clib.compiler_found: $CC, else gcc),
    else casadi, said once per process on stderr."""
    from . import clib
    if clib.compiler_found():
        return "c"
    if "backend" not in _warned:
        _warned.add("backend")
        import os
        import sys
        print(f"auvpolar: warning: no C compiler found ({os.environ.get('CC') or 'gcc'}; set CC or install gcc): "
              f"running the casadi backend (CVODES), tens of times slower than the c backend", file=sys.stderr)
    return "casadi"


@dataclass(frozen=True)
class Range:
    """A set of finite reals: (lo, hi) with either end closed; infinite ends mean unbounded."""
    lo: float = -math.inf
    hi: float = math.inf
    lo_closed: bool = False
    hi_closed: bool = False

    def __contains__(self, x):
        return (math.isfinite(x) and (x >= self.lo if self.lo_closed else x > self.lo)
                and (x <= self.hi if self.hi_closed else x < self.hi))

    def __str__(self):
        if self.lo == -math.inf and self.hi == math.inf:
            return ""
        if self.hi == math.inf:
            return f"{'>=' if self.lo_closed else '>'} {self.lo:g}"
        if self.lo == -self.hi and self.lo_closed and self.hi_closed:
            return f"with |x| <= {self.hi:g}"
        return (f"{'>=' if self.lo_closed else '>'} {self.lo:g} and {'<=' if self.hi_closed else '<'} "
                f"{self.hi:g}")


POSITIVE = Range(0.0)
ANY = Range()
ANGLE = Range(-ANGLE_MAX, ANGLE_MAX, True, True)
COORD = Range(-POSITION_MAX, POSITION_MAX, True, True)
# the manifest's sign constraints (docs/spec-api.md) as ranges
CONSTRAINTS = {"real": ANY, "> 0": POSITIVE, ">= 0": Range(0.0, math.inf, True), "< 0": Range(-math.inf, 0.0),
               "<= 0": Range(-math.inf, 0.0, False, True)}


@dataclass(frozen=True)
class Key:
    """One scenario key: its unit, what it is, and the values it takes (`range`, or `choices`)."""
    unit: str
    noun: str
    range: Range | None = None
    text: str = ""            # the allowed values in words, for keys that are not a plain range


def _declared(d, noun):
    """The Key of a declared symbol: its sign constraint, and |x| <= bound (or ANGLE_MAX for an angle)."""
    if d.constraint not in CONSTRAINTS:
        raise ValueError(f"{d.name}: the manifest's constraint {d.constraint!r} is not one of {', '.join(CONSTRAINTS)}")
    rng = CONSTRAINTS[d.constraint]
    bound = d.bound if d.bound is not None else ANGLE_MAX if d.unit == "rad" else None
    if bound is not None:
        rng = Range(max(rng.lo, -bound), min(rng.hi, bound), rng.lo_closed or -bound > rng.lo,
                    rng.hi_closed or bound < rng.hi)
    return Key(d.unit or "-", "angle" if d.unit == "rad" else noun, rng)


@dataclass(frozen=True)
class Keys:
    """The scenario keys of one registry: tables, the Key of each, defaults (read by validation,
    `auvpolar keys` and `simulate --help`)."""
    reg: registry.Registry
    tables: dict              # table -> keys in order
    keys: dict                # key -> Key
    defaults: dict            # key -> default value (numbers, names), None when derived
    cartesian: tuple          # x0, y0, psi0 (the pose with a 0)
    velocity: tuple           # u0, v0, r0
    e_min: float

    @property
    def table_of(self):
        return {key: table for table, keys in self.tables.items() for key in keys}

    @property
    def numeric(self):
        return tuple(k for k in self.table_of if k not in ("law", "backend", "check_every", "method", *TRUTH_INTEGER_KEYS))

    def methods(self):
        """The C library's integrators, by name (spec.json's "c"."methods")."""
        return tuple(m["id"] for m in self.reg.c.get("methods", ()))

    @property
    def param_keys(self):
        return self.tables["params"]

    @property
    def gain_keys(self):
        return self.tables["gains"]

    @property
    def input_keys(self):
        return tuple(d.name for d in self.reg.inputs)

    @property
    def laws(self):
        return self.reg.law_ids

    def max_steps(self):
        return self.reg.c["constants"]["MAX_STEPS"]


def _section4_initial():
    """[initial] of scenarios/paper.toml: Section 4's start, the default of every initial key."""
    path = scenarios_dir() / SECTION4_FILE
    with open(path, "rb") as fh:
        return {k: parse_number(k, v) for k, v in tomllib.load(fh)["initial"].items()}


_keys_cache = {}


def _keys_of(reg):
    """The Keys of a registry, built once per registry object (registry.load re-reads a changed spec.json)."""
    hit = _keys_cache.get(id(reg))
    if hit is None or hit[0] is not reg:
        hit = _keys_cache[id(reg)] = (reg, _build_keys(reg))
    return hit[1]


def _build_keys(reg):
    c = reg.c.get("constants", {})
    if "E_MIN" not in c or "MAX_STEPS" not in c:
        raise ValueError(f"{reg.folder / 'spec.json'}: c.constants has no E_MIN or MAX_STEPS: run `make derive`")
    e_min, max_steps = float(c["E_MIN"]), float(c["MAX_STEPS"])
    cartesian = tuple(initial_key(n) for n in reg.pose)
    velocity = tuple(initial_key(n) for n in reg.velocities)
    inputs = tuple(d.name for d in reg.inputs)
    tables = {"params": reg.param_names, "gains": tuple(g.name for g in reg.gains),
              "initial": POLAR_KEYS + cartesian + velocity, "run": tuple(RUN_DEFAULTS) + inputs, "limits": LIMIT_KEYS,
              "certify": tuple(CERTIFY_DEFAULTS)}
    states = {d.name: d for d in reg.states}
    keys = {
        **{d.name: _declared(d, "parameter") for d in reg.params},
        **{d.name: _declared(d, "gain") for d in reg.gains},
        "e0": Key("m", "distance", Range(0.0, POSITION_MAX, False, True)),
        "phi0": Key("rad", "angle", ANGLE), "theta0": Key("rad", "angle", ANGLE),
        **{k: (Key("rad", "angle", ANGLE) if states[k[:-1]].unit == "rad" else
               Key(states[k[:-1]].unit, "position", COORD)) for k in cartesian},
        **{k: Key(states[k[:-1]].unit, "velocity", ANY) for k in velocity},
        "law": Key("", "law", text=f"one of {', '.join(reg.law_ids)}, or several comma-separated"),
        "backend": Key("", "backend", text=f"one of {', '.join(BACKENDS)}"),
        "method": Key("", "integrator", text=f"one of {', '.join(m['id'] for m in reg.c.get('methods', ()))} "
                                             f"(c backend; casadi runs CVODES)"),
        "t_final": Key("s", "horizon", POSITIVE, f"> 0, at most {MAX_SAMPLES} samples (and {max_steps:.0e} c steps)"),
        "dt": Key("s", "step", POSITIVE, "> 0 and <= t_final (the c backend's rk4 only)"),
        "e_stop": Key("m", "radius", Range(e_min, math.inf, True)),
        "sample_dt": Key("s", "sampling interval", POSITIVE, "> 0, >= dt with the c backend's rk4"),
        "rtol": Key("-", "tolerance", Range(0.0, 1.0), "in (0, 1)"),
        "atol": Key("m", "tolerance", POSITIVE, "in (0, e_stop / 1000] (default 1e-9 e_stop): the floor of the error weights, "
                                                 "rtol times each state's scale (e for a position)"),
        "check_every": Key("steps", "count", text=f"an integer >= 0 and <= {int(max_steps)} (0: no stiffness check)"),
        "check_rtol": Key("-", "tolerance", POSITIVE),
        **{d.name: _declared(d, "input") for d in reg.inputs},
        **{k: Key(LIMIT_UNITS[k], "threshold", POSITIVE) for k in LIMIT_KEYS},
        "timeout": Key("s", "seconds per z3 decision", Range(0.0, CERTIFY_TIMEOUT_MAX, False, True),
                       f"> 0 and <= {CERTIFY_TIMEOUT_MAX:g} (make certify; a timeout is the verdict unknown)"),
    }
    defaults = {**{d.name: d.default for d in (*reg.params, *reg.gains)}, **_section4_initial(),
                **RUN_DEFAULTS, "law": reg.law_ids[:1], **{d.name: d.default for d in reg.inputs},
                **LIMIT_DEFAULTS, **CERTIFY_DEFAULTS}
    truth_tables, truth_keys, truth_defaults = _truth_keys(reg)      # issue 11
    for table, names in truth_tables.items():
        tables[table] = tables.get(table, ()) + names
    keys.update(truth_keys)
    defaults.update(truth_defaults)
    table_of = {key: table for table, ks in tables.items() for key in ks}
    assert set(keys) == set(table_of), "every key of the tables has one row in keys"
    missing = [k for k in (*reg.param_names, *tables["gains"]) if defaults[k] is None]
    if missing:
        raise ValueError(f"{reg.folder / 'spec.json'}: no default for {', '.join(missing)} (give one in the spec)")
    return Keys(reg, tables, keys, defaults, cartesian, velocity, e_min)


def keys(reg=None):
    """The scenario keys of `reg` (default: the generated folder's registry)."""
    return _keys_of(reg or registry.load())


def allowed(key, ks=None):
    """The allowed values of `key`, in words (as errors and `auvpolar keys` state them)."""
    k = (ks or keys()).keys[key]
    return k.text or (f"a finite {k.noun} {k.range}".rstrip())


def default(key, ks=None):
    ks = ks or keys()
    d = ks.defaults.get(key)
    if key == "atol":
        return "1e-9 e_stop"
    if key == "backend":
        return "c (casadi without a C compiler)"
    if isinstance(d, tuple):
        return ",".join(d)
    return "-" if d is None else f"{d:.6g}" if isinstance(d, float) else str(d)


def key_rows(ks=None):
    """(key, table, unit, allowed values, default) for every key, in table order."""
    ks = ks or keys()
    return [(key, table, ks.keys[key].unit, allowed(key, ks), default(key, ks)) for key, table in ks.table_of.items()]


class ScenarioError(ValueError):
    """A bad scenario value: `key` names it, the message gives the allowed range."""

    def __init__(self, key, message):
        super().__init__(f"{key}: {message}")
        self.key = key


@dataclass(frozen=True)
class Scenario:
    params: dict              # the model's parameters, in declared order
    gains: dict               # every law's gains (a run uses its law's, law.gains)
    inputs: dict              # the laws' inputs (psi_d, ...) given or with a default in the spec
    initial: dict             # the keys given: polar (e0, phi0, theta0) or Cartesian (x0, y0, psi0), + u0, v0, r0
    frame: str                # "polar" or "cartesian"
    laws: tuple
    backend: str
    t_final: float
    dt: float
    e_stop: float
    sample_dt: float
    rtol: float
    atol: float | None
    check_every: int
    check_rtol: float
    limits: dict
    source: str = "Section 4 of the paper"
    overrides: tuple = field(default=())
    method: str = RUN_DEFAULTS["method"]   # the c backend's integrator
    certify: dict = field(default_factory=lambda: dict(CERTIFY_DEFAULTS))   # [certify]: z3's timeout
    truth: dict = field(default_factory=dict)   # issue 11: every truth-plant key ([plant] ... [control], seed)

    @property
    def truth_ideal(self):
        """True when the truth plant is the model itself: every truth key but the seed at its default."""
        defaults = keys().defaults
        return all(v == defaults[k] for k, v in self.truth.items() if k not in TRUTH_NEUTRAL_KEYS)

    @property
    def law(self):
        """The registry's entry of the scenario's (first) law: a run has one."""
        return registry.load().law(self.laws[0])

    @property
    def p(self):
        return list(self.params.values())

    @property
    def k(self):
        """The gains of the (first) law, in its declared order."""
        return [self.gains[g] for g in self.law.gain_names]

    @property
    def input_values(self):
        """The (first) law's inputs, in its declared order."""
        return [self.inputs[n] for n in self.law.input_names]

    @property
    def s0(self):
        """Initial state, in the model's order (pose, then velocities)."""
        i = self.initial
        if self.frame == "polar":
            pose = (-i["e0"] * math.cos(i["theta0"]), -i["e0"] * math.sin(i["theta0"]), i["theta0"] + i["phi0"])
        else:
            pose = tuple(v for k, v in i.items() if k in keys().cartesian)
        return [*pose, *(i[k] for k in keys().velocity)]

    @property
    def e0(self):
        s = self.s0
        return math.hypot(s[0], s[1])

    @property
    def atol_value(self):
        """The absolute tolerance, the floor of the error weights (rtol times each state's scale above it):
        given, or 1e-9 e_stop, far below the states near the target."""
        return self.atol if self.atol is not None else 1e-9 * self.e_stop

    def with_law(self, law):
        return replace(self, laws=(law,))

    def settings(self):
        """Everything the run depends on, as plain JSON-able values."""
        return {"source": self.source, "overrides": list(self.overrides), "params": dict(self.params),
                "gains": dict(self.gains), "initial": dict(self.initial), "frame": self.frame,
                "s0": self.s0, "e0": self.e0, "backend": self.backend, "t_final": self.t_final,
                "dt": self.dt, "e_stop": self.e_stop, "sample_dt": self.sample_dt, "rtol": self.rtol,
                "atol": self.atol_value, "method": self.method, **self.inputs, "check_every": self.check_every,
                "check_rtol": self.check_rtol, "limits": dict(self.limits),
                # JSON has no inf: a limit that is not there is written "inf"
                "truth": {k: "inf" if v == math.inf else v for k, v in self.truth.items()},
                "certify": dict(self.certify)}

    def values(self):
        """The flat key -> value mapping this scenario was built from (for re-validation)."""
        out = {**self.params, **self.gains, **self.inputs, **self.initial, **self.limits, **self.certify,
               "law": ",".join(self.laws),
               "backend": self.backend, "t_final": self.t_final, "dt": self.dt, "e_stop": self.e_stop,
               "sample_dt": self.sample_dt, "rtol": self.rtol, "check_every": self.check_every,
               "check_rtol": self.check_rtol, "method": self.method}
        if self.atol is not None:
            out["atol"] = self.atol
        out.update(self.truth)
        return out


_PI = re.compile(r"^\s*([+-]?)\s*(\d+(?:\.\d*)?(?:[eE][+-]?\d+)?)?\s*\*?\s*pi\s*(?:/\s*(\d+(?:\.\d*)?))?\s*$")


def parse_number(key, value):
    """A float from a TOML number, a numeric string, or a multiple of pi ("-pi/4", "2*pi/3")."""
    if isinstance(value, bool):
        raise ScenarioError(key, f"must be a number, not the boolean {value!r}")
    if isinstance(value, int):
        try:
            return float(value)
        except OverflowError:            # a TOML integer has no size limit, a float has
            raise ScenarioError(key, f"must be {allowed(key)}, got an integer of {len(str(abs(value)))} digits, "
                                "beyond the float range") from None
    if isinstance(value, float):
        return value
    if isinstance(value, str):
        m = _PI.match(value)
        if m:
            sign = -1.0 if m.group(1) == "-" else 1.0
            num = float(m.group(2)) if m.group(2) else 1.0
            den = float(m.group(3)) if m.group(3) else 1.0
            if den == 0:
                raise ScenarioError(key, f"{value!r} divides by zero")
            return sign * num * math.pi / den
        try:
            return float(value)
        except ValueError:
            pass
    raise ScenarioError(key, f"must be a number (or a multiple of pi such as \"-pi/4\"), got {_show(value)}")


def _show(value, limit=60):
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def _in_range(key, x, ks):
    if x not in ks.keys[key].range:
        raise ScenarioError(key, f"must be {allowed(key, ks)} ({ks.keys[key].unit}), got {x!r}")
    return x


def _check_every(value, ks):
    ce = value
    if isinstance(ce, str):
        try:
            ce = int(ce)
        except ValueError:
            ce = None
    if isinstance(ce, bool) or not isinstance(ce, int) or not 0 <= ce <= ks.max_steps():
        raise ScenarioError("check_every", f"must be {allowed('check_every', ks)}, got {_show(value)}")
    return ce


def _laws(value, ks):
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


def _blame(values, key, other):
    """Which of two keys a bound on their quotient names: the one the user gave, `other` if both or neither."""
    return key if key in values and other not in values else other


def _model_constraints(params, given, ks):
    """The model's constraints beyond signs (spec.json "model"."constraints", e.g. M positive
    definite) at the parameters; the error names the parameters, a given one first."""
    bad = constraints.first_violated(ks.reg.data.get("model", {}).get("constraints", ()), params)
    if bad:
        text, names, value = bad
        key = next((n for n in names if n in given), names[0] if names else "params")
        raise ScenarioError(key, f"with {', '.join(f'{n} = {params[n]!r}' for n in names)} the model's constraint "
                            f"{text} does not hold (the left side is {value:.6g}): the mass matrix M must stay "
                            f"positive definite")


def _derived_param(key):
    if key == "m_uv":           # Section 4 prints m_uv; it is m_u - m_v of the model
        raise ScenarioError("m_uv", "is derived (m_u - m_v), not an input: remove it")


def validate(values, source="Section 4 of the paper", overrides=()):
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
                                f"Cartesian ({', '.join(ks.cartesian)}), not both (also given: {', '.join(given_polar)})")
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
                   method=v["method"])
    if not scn.e0 > scn.e_stop:
        key = "e0" if frame == "polar" else ks.cartesian[0]
        raise ScenarioError(key, f"the initial distance e0 = {scn.e0!r} m must exceed e_stop = {scn.e_stop!r} m")
    return scn


# --------------------------------------------------------------------------- issue 11: the truth plant's tables
# The keys of [plant], [current], [noise], [control] and [run] seed come from the registry
# (spec.json c.truth.settings, derivations/c_api.py TRUTH_SETTINGS), named after the spec's symbols.
TRUTH_INTEGER_KEYS = ("delay", "seed")
TRUTH_NEUTRAL_KEYS = ("seed",)       # a seed alone leaves the plant ideal
PERIOD_TOL = 1e-9                    # 1/(f_c dt) within this relative distance of a whole number


@dataclass(frozen=True)
class Unbounded(Range):
    """A Range that also holds +inf: a limit given as inf is no limit."""

    def __contains__(self, x):
        return x == math.inf or Range.__contains__(self, x)


_TRUTH_RANGES = {"> 0": Unbounded(0.0), ">= 0": Range(0.0, math.inf, True), "> -1": Range(-1.0), "real": ANY}
_TRUTH_TEXT = {"> 0": "> 0, or inf (no limit)", "0 or 1": "0 or 1", "integer >= 0": "an integer in [0, 2^64)"}


def _truth_keys(reg):
    """({table: keys}, {key: Key}, {key: default}) of the truth plant's settings; empty for a spec without one."""
    tb = reg.c.get("truth") or {}
    tables, out, defaults = {}, {}, {}
    for st in tb.get("settings", ()):
        key, con = st["key"], st["constraint"]
        tables[st["table"]] = tables.get(st["table"], ()) + (key,)
        rng = _TRUTH_RANGES.get(con)
        text = _TRUTH_TEXT.get(con, "")
        noun = st["doc"].split(" (")[0]
        out[key] = Key(st["unit"], noun, rng, f"a {noun} {text}" if rng is not None and text else text)
        value = float(st["default"])
        defaults[key] = int(value) if key in TRUTH_INTEGER_KEYS else value
    return tables, out, defaults


def _truth_integer(key, value, lo, hi, ks):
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


def _truth_values(given, v, num, ks, c_backend):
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


def steps_at_dt(scn):
    """True when a run of `scn` steps at dt: the c backend's rk4, and the truth plant (RK4 at dt
    whatever the method)."""
    return scn.backend == "c" and (scn.method == "rk4" or not scn.truth_ideal)


def check_run(scn):
    """Refuse, for one run (simulate, sweep, the API), the settings it would ignore: a dt other than
    the default where nothing steps at dt, and a method other than the default on the casadi backend.
    (A campaign always runs the truth plant's RK4 at dt: validate() accepts dt for it.)"""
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


def check(scn):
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


def read_toml(path):
    """The flat key -> value mapping of a scenario file (tables [params], [gains], ...)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError("scenario", f"no such file: {path}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError("scenario", f"cannot read {path}: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError("scenario", f"{path} is not valid TOML: {exc}") from None
    ks = keys()
    tables, table_of = ks.tables, ks.table_of
    flat = {}
    for table, body in data.items():
        if table in ("name", "description"):
            continue
        if table not in tables:
            raise ScenarioError(table, f"unknown table in {path.name} (known: {', '.join(tables)}, name, description)")
        if not isinstance(body, dict):
            raise ScenarioError(table, f"must be a table [{table}]")
        for key, value in body.items():
            _derived_param(key)
            if table_of.get(key) != table:
                where = f" (it belongs in [{table_of[key]}])" if key in table_of else ""
                raise ScenarioError(key if key.strip() else table,
                                    f"unknown key {key!r} in [{table}]{where}; known: {', '.join(tables[table])}")
            flat[key] = value
    return flat


def parse_override(text):
    """'key=value' or 'table.key=value' -> (key, value); the value is validated with the rest."""
    if "=" not in text:
        raise ScenarioError("set", f"expected key=value, got {text!r}")
    key, value = (t.strip() for t in text.split("=", 1))
    if not key:
        raise ScenarioError("set", f"expected key=value, got {text!r} (no key)")
    ks = keys()
    tables, table_of = ks.tables, ks.table_of
    if "." in key:                       # params.m_u is m_u; the table must be the key's own
        table, name = key.split(".", 1)
        if table not in tables:
            raise ScenarioError(key, f"unknown table {table!r} (known: {', '.join(tables)})")
        if name != "m_uv" and table_of.get(name) != table:
            where = f"it belongs in {table_of[name]}" if name in table_of else f"known in {table}: {', '.join(tables[table])}"
            raise ScenarioError(key, f"{name!r} is not a key of {table} ({where})")
        key = name
    _derived_param(key)
    if key not in table_of:
        raise ScenarioError(key, f"unknown key (known: {', '.join(table_of)})")
    if not value:
        raise ScenarioError(key, "needs a value: key=value")
    return key, value


def apply_overrides(values, overrides):
    """`values` (a flat key -> value mapping) with the `--set key=value` texts applied: a Cartesian
    start key drops the polar start keys and the other way round."""
    values = dict(values)
    cartesian = keys().cartesian
    for text in overrides:
        key, value = parse_override(text)
        if key in cartesian:
            for k in POLAR_KEYS:
                values.pop(k, None)
        elif key in POLAR_KEYS:
            for k in cartesian:
                values.pop(k, None)
        values[key] = value
    return values


def load(path=None, overrides=(), **settings):
    """Read (or take Section 4), apply `--set` overrides and explicit settings (None = keep), validate."""
    values = apply_overrides(read_toml(path) if path else {}, overrides)
    source = str(path) if path else "Section 4 of the paper"
    table_of = keys().table_of
    for key, value in settings.items():
        if key not in table_of:
            raise ScenarioError(key, "unknown setting")
        if value is not None:
            values[key] = value
    return validate(values, source=source, overrides=overrides)


def section4(**settings):
    return load(None, **settings)
