"""Scenarios: TOML files of parameters, gains, initial values and run settings, validated.

    scn = scenario.load("scenarios/paper.toml", overrides=["k3=2.5"], law="paper,corrected")
    scn = scenario.section4()                    # the paper's Section 4, without a file

Every value is checked before anything runs; a bad one raises ScenarioError naming the key and
the allowed range. Keys are flat (`k3`, `e0`, `t_final`) so `--set key=value` reaches any of
them; in a TOML file they sit in the tables [params], [gains], [initial], [run] and [limits].

Initial values are polar as in Section 4 (e0, phi0, theta0) or Cartesian (x0, y0, psi0), plus the
body velocities u0, v0, r0. Polar convention: x = -e cos(theta), y = -e sin(theta),
psi = theta + phi. Angles may be written as numbers or as multiples of pi: "-pi/4", "2*pi/3".
"""
import math
import re
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

LAWS = ("paper", "corrected", "cartesian")
POLAR_LAWS = ("paper", "corrected")
BACKENDS = ("casadi", "c")
PARAM_KEYS = ("m_u", "m_v", "m_r", "d_u", "d_v", "d_r")
GAIN_KEYS = ("k1", "k2", "k3", "k4", "k5")
POLAR_KEYS = ("e0", "phi0", "theta0")
CARTESIAN_KEYS = ("x0", "y0", "psi0")
VELOCITY_KEYS = ("u0", "v0", "r0")
LIMIT_KEYS = ("limit_e", "limit_phi", "limit_u", "limit_v", "limit_r", "limit_tau")
E_MIN = 1e-12          # AUVPOLAR_E_MIN of the generated C: the polar laws are not evaluated below it
MAX_SAMPLES = 2_000_000   # output rows per run
MAX_STEPS = 1_000_000_000 # fixed RK4 steps per run of the c backend

# The paper's Section 4, as printed (and as scenarios/paper.toml holds it).
SECTION4 = {
    "m_u": 1.1274, "m_v": 1.8902, "m_r": 0.1278, "d_u": 0.0385, "d_v": 0.1183, "d_r": 0.0308,
    "k1": 1.0, "k2": 1.0, "k3": 3.0, "k4": 2.0, "k5": 1.0,
    "e0": 100.0, "phi0": -math.pi / 4, "theta0": math.pi / 3, "u0": 3.0, "v0": 1.0, "r0": 2.0,
}

# Run settings and their defaults; None means "derived" (see Scenario.atol_value).
RUN_DEFAULTS = {
    "law": ("paper",), "backend": "casadi", "t_final": 30.0, "dt": 1e-3, "e_stop": 1e-3,
    "sample_dt": 0.01, "rtol": 1e-10, "atol": None, "psi_d": 0.0, "check_every": 10, "check_rtol": 1e-6,
}
# The thresholds "-> 0 at the end" is judged by (SI units: m, rad, m/s, rad/s, N and N m).
LIMIT_DEFAULTS = {"limit_e": 1e-2, "limit_phi": 1e-2, "limit_u": 1e-2, "limit_v": 1e-2, "limit_r": 1e-2,
                  "limit_tau": 1e-2}

TABLES = {"params": PARAM_KEYS, "gains": GAIN_KEYS,
          "initial": POLAR_KEYS + CARTESIAN_KEYS + VELOCITY_KEYS,
          "run": tuple(RUN_DEFAULTS), "limits": LIMIT_KEYS}
TABLE_OF = {key: table for table, keys in TABLES.items() for key in keys}
NUMERIC_KEYS = tuple(k for k in TABLE_OF if k not in ("law", "backend", "check_every"))


class ScenarioError(ValueError):
    """A bad scenario value: `key` names it, the message gives the allowed range."""

    def __init__(self, key, message):
        super().__init__(f"{key}: {message}")
        self.key = key


@dataclass(frozen=True)
class Scenario:
    params: dict              # m_u .. d_r
    gains: dict               # k1 .. k5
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
    psi_d: float
    check_every: int
    check_rtol: float
    limits: dict
    source: str = "Section 4 of the paper"
    overrides: tuple = field(default=())

    @property
    def p(self):
        return [self.params[k] for k in PARAM_KEYS]

    @property
    def k(self):
        return [self.gains[k] for k in GAIN_KEYS]

    @property
    def s0(self):
        """Initial Cartesian state (x, y, psi, u, v, r)."""
        i = self.initial
        if self.frame == "polar":
            xy = (-i["e0"] * math.cos(i["theta0"]), -i["e0"] * math.sin(i["theta0"]), i["theta0"] + i["phi0"])
        else:
            xy = (i["x0"], i["y0"], i["psi0"])
        return [*xy, i["u0"], i["v0"], i["r0"]]

    @property
    def e0(self):
        s = self.s0
        return math.hypot(s[0], s[1])

    @property
    def atol_value(self):
        """CVODES absolute tolerance: given, or 1e-9 e_stop, far below the states near the target."""
        return self.atol if self.atol is not None else 1e-9 * self.e_stop

    def with_law(self, law):
        return replace(self, laws=(law,))

    def settings(self):
        """Everything the run depends on, as plain JSON-able values."""
        return {"source": self.source, "overrides": list(self.overrides), "params": dict(self.params),
                "gains": dict(self.gains), "initial": dict(self.initial), "frame": self.frame,
                "s0": self.s0, "e0": self.e0, "backend": self.backend, "t_final": self.t_final,
                "dt": self.dt, "e_stop": self.e_stop, "sample_dt": self.sample_dt, "rtol": self.rtol,
                "atol": self.atol_value, "psi_d": self.psi_d, "check_every": self.check_every,
                "check_rtol": self.check_rtol, "limits": dict(self.limits)}

    def values(self):
        """The flat key -> value mapping this scenario was built from (for re-validation)."""
        out = {**self.params, **self.gains, **self.initial, **self.limits, "law": ",".join(self.laws),
               "backend": self.backend, "t_final": self.t_final, "dt": self.dt, "e_stop": self.e_stop,
               "sample_dt": self.sample_dt, "rtol": self.rtol, "psi_d": self.psi_d,
               "check_every": self.check_every, "check_rtol": self.check_rtol}
        if self.atol is not None:
            out["atol"] = self.atol
        return out


_PI = re.compile(r"^\s*([+-]?)\s*(\d+(?:\.\d*)?(?:[eE][+-]?\d+)?)?\s*\*?\s*pi\s*(?:/\s*(\d+(?:\.\d*)?))?\s*$")


def parse_number(key, value):
    """A float from a TOML number, a numeric string, or a multiple of pi ("-pi/4", "2*pi/3")."""
    if isinstance(value, bool):
        raise ScenarioError(key, f"must be a number, not the boolean {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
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
    raise ScenarioError(key, f"must be a number (or a multiple of pi such as \"-pi/4\"), got {value!r}")


def _finite(key, x):
    if not math.isfinite(x):
        raise ScenarioError(key, f"must be a finite number, got {x!r}")
    return x


def _positive(key, x, what="a finite number > 0"):
    if not (math.isfinite(x) and x > 0):
        raise ScenarioError(key, f"must be {what}, got {x!r}")
    return x


def _laws(value):
    if isinstance(value, str):
        items = [v.strip() for v in value.split(",")]
    elif isinstance(value, (list, tuple)):
        items = list(value)
    else:
        raise ScenarioError("law", f"must be one of {', '.join(LAWS)} or a comma-separated list, got {value!r}")
    if not items or any(not isinstance(v, str) or v not in LAWS for v in items):
        raise ScenarioError("law", f"must be one of {', '.join(LAWS)} (or several, comma-separated), got {value!r}")
    if len(set(items)) != len(items):
        raise ScenarioError("law", f"lists a law twice: {value!r}")
    return tuple(items)


def validate(values, source="Section 4 of the paper", overrides=()):
    """A Scenario from a flat key -> value mapping; raises ScenarioError on the first bad value."""
    for key in values:
        if key == "m_uv":
            raise ScenarioError("m_uv", "is derived (m_u - m_v), not an input: remove it")
        if key not in TABLE_OF:
            raise ScenarioError(key, f"unknown key (known: {', '.join(TABLE_OF)})")
    v = {**SECTION4, **{k: d for k, d in RUN_DEFAULTS.items() if d is not None}, **LIMIT_DEFAULTS}
    given_cart = [k for k in CARTESIAN_KEYS if k in values]
    given_polar = [k for k in POLAR_KEYS if k in values]
    if given_cart:
        if given_polar:
            raise ScenarioError(given_cart[0], f"the initial position is either polar ({', '.join(POLAR_KEYS)}) or "
                                f"Cartesian ({', '.join(CARTESIAN_KEYS)}), not both (also given: {', '.join(given_polar)})")
        missing = [k for k in CARTESIAN_KEYS if k not in values]
        if missing:
            raise ScenarioError(missing[0], f"a Cartesian initial position needs all of {', '.join(CARTESIAN_KEYS)}")
        for k in POLAR_KEYS:
            v.pop(k)
    v.update(values)
    num = {}
    for key in NUMERIC_KEYS:
        if key in v:
            num[key] = parse_number(key, v[key])
    for key in ("m_u", "m_v", "m_r"):
        _positive(key, num[key], "a finite mass > 0")
    for key in ("d_u", "d_v", "d_r"):
        _finite(key, num[key])
    for key in GAIN_KEYS:
        _positive(key, num[key], "a finite gain > 0")
    for key in ("phi0", "theta0", "x0", "y0", "psi0", "u0", "v0", "r0", "psi_d"):
        if key in num:
            _finite(key, num[key])
    frame = "cartesian" if given_cart else "polar"
    if frame == "polar":
        _positive("e0", num["e0"], "a finite distance > 0 (m)")
    _positive("t_final", num["t_final"], "a finite horizon > 0 (s)")
    _positive("dt", num["dt"], "a finite step > 0 (s)")
    if num["dt"] > num["t_final"]:
        raise ScenarioError("dt", f"must not exceed t_final = {num['t_final']!r}, got {num['dt']!r}")
    _positive("sample_dt", num["sample_dt"], "a finite sampling interval > 0 (s)")
    if num["t_final"] / num["sample_dt"] > MAX_SAMPLES:
        raise ScenarioError("sample_dt", f"t_final / sample_dt must be at most {MAX_SAMPLES}, got "
                            f"{num['t_final'] / num['sample_dt']:.3g}")
    if not (math.isfinite(num["e_stop"]) and num["e_stop"] >= E_MIN):
        raise ScenarioError("e_stop", f"must be a finite radius >= {E_MIN} m (the polar laws are not evaluated "
                            f"below it), got {num['e_stop']!r}")
    if not (math.isfinite(num["rtol"]) and 0 < num["rtol"] < 1):
        raise ScenarioError("rtol", f"must be in (0, 1), got {num['rtol']!r}")
    if "atol" in num and not (math.isfinite(num["atol"]) and 0 < num["atol"] <= 1e-3 * num["e_stop"]):
        raise ScenarioError("atol", f"must be in (0, e_stop / 1000 = {1e-3 * num['e_stop']:g}] to sit far below the "
                            f"states near the target, got {num['atol']!r}")
    if not (math.isfinite(num["check_rtol"]) and num["check_rtol"] > 0):
        raise ScenarioError("check_rtol", f"must be a finite tolerance > 0, got {num['check_rtol']!r}")
    ce = v["check_every"]
    if isinstance(ce, str):
        try:
            ce = int(ce)
        except ValueError:
            raise ScenarioError("check_every", f"must be an integer >= 0 (0: no stiffness check), got {ce!r}") from None
    if isinstance(ce, bool) or not isinstance(ce, int) or ce < 0:
        raise ScenarioError("check_every", f"must be an integer >= 0 (0: no stiffness check), got {ce!r}")
    for key in LIMIT_KEYS:
        _positive(key, num[key], "a finite threshold > 0")
    laws = _laws(v["law"])
    if v["backend"] not in BACKENDS:
        raise ScenarioError("backend", f"must be one of {', '.join(BACKENDS)}, got {v['backend']!r}")
    if v["backend"] == "c":
        if num["sample_dt"] < num["dt"]:
            raise ScenarioError("sample_dt", f"must be at least dt = {num['dt']!r} with the c backend (it samples "
                                f"at its steps), got {num['sample_dt']!r}")
        if num["t_final"] / num["dt"] > MAX_STEPS:
            raise ScenarioError("dt", f"t_final / dt must be at most {MAX_STEPS:.0e} steps with the c backend, got "
                                f"{num['t_final'] / num['dt']:.3g}")
    initial = {k: num[k] for k in (POLAR_KEYS if frame == "polar" else CARTESIAN_KEYS) + VELOCITY_KEYS}
    scn = Scenario(params={k: num[k] for k in PARAM_KEYS}, gains={k: num[k] for k in GAIN_KEYS},
                   initial=initial, frame=frame, laws=laws, backend=v["backend"], t_final=num["t_final"],
                   dt=num["dt"], e_stop=num["e_stop"], sample_dt=num["sample_dt"], rtol=num["rtol"],
                   atol=num.get("atol"), psi_d=num["psi_d"], check_every=ce, check_rtol=num["check_rtol"],
                   limits={k: num[k] for k in LIMIT_KEYS}, source=source, overrides=tuple(overrides))
    if not scn.e0 > scn.e_stop:
        key = "e0" if frame == "polar" else "x0"
        raise ScenarioError(key, f"the initial distance e0 = {scn.e0!r} m must exceed e_stop = {scn.e_stop!r} m")
    return scn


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
    flat = {}
    for table, body in data.items():
        if table in ("name", "description"):
            continue
        if table not in TABLES:
            raise ScenarioError(table, f"unknown table in {path.name} (known: {', '.join(TABLES)}, name, description)")
        if not isinstance(body, dict):
            raise ScenarioError(table, f"must be a table [{table}]")
        for key, value in body.items():
            if key == "m_uv":
                raise ScenarioError("m_uv", "is derived (m_u - m_v), not an input: remove it")
            if TABLE_OF.get(key) != table:
                where = f" (it belongs in [{TABLE_OF[key]}])" if key in TABLE_OF else ""
                raise ScenarioError(key, f"unknown key in [{table}]{where}; known: {', '.join(TABLES[table])}")
            flat[key] = value
    return flat


def parse_override(text):
    """'key=value' -> (key, value); the value is validated with the rest."""
    if "=" not in text:
        raise ScenarioError("set", f"expected key=value, got {text!r}")
    key, value = (t.strip() for t in text.split("=", 1))
    if "." in key:                       # params.m_u is accepted as m_u
        key = key.split(".", 1)[1]
    if key == "m_uv":
        raise ScenarioError("m_uv", "is derived (m_u - m_v), not an input")
    if key not in TABLE_OF:
        raise ScenarioError(key, f"unknown key (known: {', '.join(TABLE_OF)})")
    if not value:
        raise ScenarioError(key, "needs a value: key=value")
    return key, value


def load(path=None, overrides=(), **settings):
    """Read (or take Section 4), apply `--set` overrides and explicit settings (None = keep), validate."""
    values = read_toml(path) if path else {}
    source = str(path) if path else "Section 4 of the paper"
    for text in overrides:
        key, value = parse_override(text)
        if key in CARTESIAN_KEYS:
            for k in POLAR_KEYS:
                values.pop(k, None)
        elif key in POLAR_KEYS:
            for k in CARTESIAN_KEYS:
                values.pop(k, None)
        values[key] = value
    for key, value in settings.items():
        if key not in TABLE_OF:
            raise ScenarioError(key, "unknown setting")
        if value is not None:
            values[key] = value
    return validate(values, source=source, overrides=overrides)


def section4(**settings):
    return load(None, **settings)
