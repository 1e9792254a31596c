"""The scenario keys of a registry: their tables, units, allowed ranges and defaults, the numbers
they take ("-pi/4" included) and the error a bad value raises. Validation (validation.py), the
files (files.py), `auvpolar keys` and `simulate --help` read them from here."""
import math
import re
import tomllib
from dataclasses import dataclass
from typing import Any

from .. import registry
from ..paths import scenarios_dir
from .builtin_keys import (
    CERTIFY_DEFAULTS,
    CERTIFY_TIMEOUT_MAX,
    LIMIT_DEFAULTS,
    LIMIT_KEYS,
    LIMIT_UNITS,
    POLAR_KEYS,
    RUN_DEFAULTS,
    initial_key,
)

BACKENDS = ("casadi", "c")
MAX_SAMPLES = 2_000_000   # output rows per run
# |angle| bound (rad) of every angle given (phi0, theta0, psi0, a law input in rad): beyond it cos and
# sin carry no digits of the angle.
ANGLE_MAX = 1e6
POSITION_MAX = 1e9        # m, |x0|, |y0| and e0: keeps e = hypot(x, y) and its square finite
# the run keys the command line takes as options (--t-final ...); every other key goes by --set
OPTION_KEYS = ("law", "backend", "method", "t_final", "dt", "e_stop", "sample_dt", "rtol", "atol")
SECTION4_FILE = "paper.toml"   # scenarios/paper.toml: Section 4 as printed, the default start


class ScenarioError(ValueError):
    """A bad scenario value: `key` names it, the message gives the allowed range."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key}: {message}")
        self.key = key


@dataclass(frozen=True)
class Range:
    """A set of finite reals: (lo, hi) with either end closed; infinite ends mean unbounded."""
    lo: float = -math.inf
    hi: float = math.inf
    lo_closed: bool = False
    hi_closed: bool = False

    def __contains__(self, x: float) -> bool:
        return (math.isfinite(x) and (x >= self.lo if self.lo_closed else x > self.lo)
                and (x <= self.hi if self.hi_closed else x < self.hi))

    def __str__(self) -> str:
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


def _declared(d: registry.Decl, noun: str) -> Key:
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
    tables: dict[str, tuple[str, ...]]  # table -> keys in order
    keys: dict[str, Key]      # key -> Key
    defaults: dict[str, Any]  # key -> default value (numbers, names), None when derived
    cartesian: tuple[str, ...]  # x0, y0, psi0 (the pose with a 0)
    velocity: tuple[str, ...]  # u0, v0, r0
    e_min: float

    @property
    def table_of(self) -> dict[str, str]:
        return {key: table for table, keys in self.tables.items() for key in keys}

    @property
    def numeric(self) -> tuple[str, ...]:
        return tuple(k for k in self.table_of
                     if k not in ("law", "backend", "check_every", "method", *TRUTH_INTEGER_KEYS))

    def methods(self) -> tuple[str, ...]:
        """The C library's integrators, by name (spec.json's "c"."methods")."""
        return tuple(m["id"] for m in self.reg.c.get("methods", ()))

    @property
    def param_keys(self) -> tuple[str, ...]:
        return self.tables["params"]

    @property
    def gain_keys(self) -> tuple[str, ...]:
        return self.tables["gains"]

    @property
    def input_keys(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.reg.inputs)

    @property
    def laws(self) -> tuple[str, ...]:
        return self.reg.law_ids

    def max_steps(self) -> int:
        return self.reg.c["constants"]["MAX_STEPS"]


def _section4_initial() -> dict[str, Any]:
    """[initial] of scenarios/paper.toml: Section 4's start, the default of every initial key."""
    path = scenarios_dir() / SECTION4_FILE
    with open(path, "rb") as fh:
        return {k: parse_number(k, v) for k, v in tomllib.load(fh)["initial"].items()}


_keys_cache: dict[int, tuple[registry.Registry, Keys]] = {}


def _keys_of(reg: registry.Registry) -> Keys:
    """The Keys of a registry, built once per registry object (registry.load re-reads a changed spec.json)."""
    hit = _keys_cache.get(id(reg))
    if hit is None or hit[0] is not reg:
        hit = _keys_cache[id(reg)] = (reg, _build_keys(reg))
    return hit[1]


def _build_keys(reg: registry.Registry) -> Keys:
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
        "atol": Key("m", "tolerance", POSITIVE, "in (0, e_stop / 1000] (default 1e-9 e_stop): the floor of the "
                                                 "error weights, rtol times each state's scale (e for a position)"),
        "check_every": Key("steps", "count", text=f"an integer >= 0 and <= {int(max_steps)} (0: no stiffness check)"),
        "check_rtol": Key("-", "tolerance", POSITIVE),
        "hold_radius": Key("m", "radius", POSITIVE, ">= e_stop (default 2 e_stop): a campaign's station keeping "
                                                   "radius, held from the arrival to the end of the run"),
        "hold_time": Key("s", "duration", Range(0.0, math.inf, True), ">= 0 and < t_final: the least time a "
                                                                   "campaign's run must hold station after arriving"),
        **{d.name: _declared(d, "input") for d in reg.inputs},
        **{k: Key(LIMIT_UNITS[k], "threshold", POSITIVE) for k in LIMIT_KEYS},
        "timeout": Key("s", "seconds per z3 decision", Range(0.0, CERTIFY_TIMEOUT_MAX, False, True),
                       f"> 0 and <= {CERTIFY_TIMEOUT_MAX:g} (make certify; a timeout is the verdict unknown)"),
    }
    defaults = {**{d.name: d.default for d in (*reg.params, *reg.gains)}, **_section4_initial(),
                **RUN_DEFAULTS, "law": reg.law_ids[:1], **{d.name: d.default for d in reg.inputs},
                **LIMIT_DEFAULTS, **CERTIFY_DEFAULTS}
    truth_tables, truth_keys, truth_defaults = _truth_keys(reg)      # [plant], [current], [noise], [control]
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


def keys(reg: registry.Registry | None = None) -> Keys:
    """The scenario keys of `reg` (default: the generated folder's registry)."""
    return _keys_of(reg or registry.load())


def allowed(key: str, ks: Keys | None = None) -> str:
    """The allowed values of `key`, in words (as errors and `auvpolar keys` state them)."""
    k = (ks or keys()).keys[key]
    return k.text or (f"a finite {k.noun} {k.range}".rstrip())


def default(key: str, ks: Keys | None = None) -> str:
    ks = ks or keys()
    d = ks.defaults.get(key)
    if key == "atol":
        return "1e-9 e_stop"
    if key == "hold_radius":
        return "2 e_stop"
    if key == "backend":
        return "c (casadi without a C compiler)"
    if isinstance(d, tuple):
        return ",".join(d)
    return "-" if d is None else f"{d:.6g}" if isinstance(d, float) else str(d)


def key_rows(ks: Keys | None = None) -> list[tuple[str, str, str, str, str]]:
    """(key, table, unit, allowed values, default) for every key, in table order."""
    ks = ks or keys()
    return [(key, table, ks.keys[key].unit, allowed(key, ks), default(key, ks)) for key, table in ks.table_of.items()]


# --------------------------------------------------------------------------- the truth plant's tables
# The keys of [plant], [current], [noise], [control] and [run] seed come from the registry
# (spec.json c.truth.settings, derivations/c/api.py TRUTH_SETTINGS), named after the spec's symbols.
TRUTH_INTEGER_KEYS = ("delay", "seed")
TRUTH_NEUTRAL_KEYS = ("seed",)       # a seed alone leaves the plant ideal


@dataclass(frozen=True)
class Unbounded(Range):
    """A Range that also holds +inf: a limit given as inf is no limit."""

    def __contains__(self, x: float) -> bool:
        return x == math.inf or Range.__contains__(self, x)


_TRUTH_RANGES = {"> 0": Unbounded(0.0), ">= 0": Range(0.0, math.inf, True), "> -1": Range(-1.0), "real": ANY,
                 "0": Range(0.0, 0.0, True, True)}
_TRUTH_TEXT = {"> 0": "> 0, or inf (no limit)", "0 or 1": "0 or 1", "integer >= 0": "an integer in [0, 2^64)",
               "0": "of 0 (the parameter is the model's current, which the truth plant takes from [current]: "
                    "current_x, current_y)"}


def _truth_keys(reg: registry.Registry) -> tuple[dict[str, tuple[str, ...]], dict[str, Key], dict[str, Any]]:
    """({table: keys}, {key: Key}, {key: default}) of the truth plant's settings; empty for a spec without one."""
    tb = reg.c.get("truth") or {}
    tables: dict[str, tuple[str, ...]] = {}
    out: dict[str, Key] = {}
    defaults: dict[str, Any] = {}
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


_PI = re.compile(r"^\s*([+-]?)\s*(\d+(?:\.\d*)?(?:[eE][+-]?\d+)?)?\s*\*?\s*pi\s*(?:/\s*(\d+(?:\.\d*)?))?\s*$")


def parse_number(key: str, value: object) -> Any:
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


def _show(value: object, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."
