"""The registry: spec.json of the generated folder, the one thing the runtime knows about the laws.

    reg = registry.load()                  # generated_dir()/spec.json, read once per folder
    reg.law_ids                            # ("paper", "corrected", "cartesian") for specs/yang.py
    law = reg.law("paper")                 # ValueError naming the known laws for anything else
    law.gains, law.inputs, law.xi, law.chart, law.functions["tau"], law.c_functions["tau"]

Every law, parameter, gain, input, unit, sign constraint, default, chart and C name the runtime
uses is read here from the manifest derive wrote (docs/spec-api.md); nothing in src/ names a law.
"""
import json
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .paths import generated_dir


@dataclass(frozen=True)
class Decl:
    """One declared symbol: a state, parameter, gain or law input."""
    name: str
    unit: str
    constraint: str            # "real", "> 0", ...
    description: str = ""
    default: float | None = None
    bound: float | None = None  # |x| <= bound, when the manifest gives one
    known: bool = True         # a parameter the controller may read (False: the plant's alone)
    initial_from: int | None = None  # a controller state that starts at the state of this index

    @classmethod
    def of(cls, d: dict[str, Any]) -> "Decl":
        return cls(d["name"], d.get("unit", ""), d.get("constraint", "real"), d.get("description", ""),
                   d.get("default"), d.get("bound"), bool(d.get("known", True)))


@dataclass(frozen=True)
class Law:
    id: str
    index: int                 # the C enum value
    description: str
    chart: str
    coordinates: tuple[str, ...]
    xi: tuple[str, ...] | None           # the tau kernel's first argument when it is not the state
    inputs: tuple[Decl, ...]   # Decl of the law's extra scalar inputs, in order
    gains: tuple[Decl, ...]    # Decl of k, in order
    singular: bool             # divides by the distance e: never evaluated below E_MIN
    functions: dict[str, str]  # kind -> CasADi function name
    c_functions: dict[str, str]  # the law's C function names (tau, rk4_step, ...)
    conditions: tuple[dict[str, Any], ...] = ()  # paper-specific conditions the report explains (spec data)
    obligations: tuple[str, ...] = ()
    kind: str = "backstepping"  # or "explicit": tau given, not derived
    # the controller's own states x_c (Decl.default is the initial value): the closed loop runs on (s, x_c)
    controller_states: tuple[Decl, ...] = ()

    @property
    def xc_names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.controller_states)

    @property
    def xc0(self) -> tuple[float, ...]:
        """The controller states' initial values, in order."""
        return tuple(float(d.default or 0.0) for d in self.controller_states)

    def x0(self, s0: Any) -> tuple[float, ...]:
        """The closed loop's initial state: s0, then the controller states at their initial values."""
        return tuple(self.x0_rows(np.asarray([s0], dtype=float))[0])

    def x0_rows(self, s0: Any) -> Any:
        """x0 = (s0, x_c0) per row of s0 (n x n_s): a controller state declared to start at a state
        (initial_from) takes that row's value of it, the others their initial values."""
        s0 = np.asarray(s0, dtype=float)
        xc = np.tile(np.asarray(self.xc0, dtype=float), (s0.shape[0], 1))
        for j, d in enumerate(self.controller_states):
            if d.initial_from is not None:
                xc[:, j] = s0[:, d.initial_from]
        return np.hstack([s0, xc])

    @property
    def gain_names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.gains)

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.inputs)


@dataclass(frozen=True)
class Registry:
    folder: Path
    data: dict[str, Any] = field(repr=False)
    states: tuple[Decl, ...]
    params: tuple[Decl, ...]
    forces: tuple[Decl, ...]
    pose: tuple[str, ...]
    velocities: tuple[str, ...]
    laws: tuple[Law, ...]
    charts: dict[str, dict[str, Any]]

    @property
    def law_ids(self) -> tuple[str, ...]:
        return tuple(law.id for law in self.laws)

    def law(self, law_id: str) -> Law:
        for law in self.laws:
            if law.id == law_id:
                return law
        raise ValueError(f"law: unknown {law_id!r} (known: {', '.join(self.law_ids)})")

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.states)

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.params)

    @property
    def unknown_param_names(self) -> tuple[str, ...]:
        """The parameters no law reads (spec.json's "known": false): the plant runs at their value."""
        return tuple(d.name for d in self.params if not d.known)

    @property
    def gains(self) -> tuple[Decl, ...]:
        """Every gain of every law, first declaration first (laws may share gains)."""
        seen: dict[str, Decl] = {}
        for law in self.laws:
            for g in law.gains:
                seen.setdefault(g.name, g)
        return tuple(seen.values())

    @property
    def inputs(self) -> tuple[Decl, ...]:
        seen: dict[str, Decl] = {}
        for law in self.laws:
            for d in law.inputs:
                seen.setdefault(d.name, d)
        return tuple(seen.values())

    @property
    def c(self) -> dict[str, Any]:
        return self.data.get("c", {})

    @property
    def polar_function(self) -> str | None:
        """The CasADi function state -> (e, theta, phi) of the spec's distance chart, or None."""
        for chart in self.charts.values():
            if chart.get("function") and chart.get("singular"):
                return chart["function"]
        return None

    @property
    def claims(self) -> list[dict[str, Any]]:
        """The spec's claims about its simulation for the report ([] when it states none)."""
        return self.data.get("claims", [])

    @property
    def required_obligations(self) -> tuple[str, ...]:
        return tuple(self.data.get("required_obligations", ()))


def _controller_state(x: dict[str, Any], state_names: list[str]) -> Decl:
    """A controller state's Decl; "initial_from" (a state's name in spec.json) as that state's index."""
    decl = Decl.of(x)
    if x.get("initial_from") is None:
        return decl
    return replace(decl, initial_from=state_names.index(x["initial_from"]))


def _law(d: dict[str, Any], state_names: list[str]) -> Law:
    return Law(id=d["id"], index=int(d["index"]), description=d.get("description", ""), chart=d["chart"],
               coordinates=tuple(d["coordinates"]), xi=None if d.get("xi") is None else tuple(d["xi"]),
               inputs=tuple(Decl.of(x) for x in d.get("inputs", ())),
               gains=tuple(Decl.of(x) for x in d["gains"]), singular=bool(d.get("singularities")),
               functions=dict(d["functions"]), c_functions=dict(d.get("c_functions", {})),
               conditions=tuple(d.get("conditions", ())), obligations=tuple(d.get("obligations", ())),
               kind=d.get("kind", "backstepping"),
               controller_states=tuple(_controller_state(x, state_names) for x in d.get("controller_states", ())))


def parse(folder: str | os.PathLike[str], data: dict[str, Any]) -> Registry:
    """A Registry from the parsed spec.json of `folder`; ValueError naming what is missing."""
    try:
        model = data["model"]
        return Registry(folder=Path(folder), data=data, states=tuple(Decl.of(d) for d in model["states"]),
                        params=tuple(Decl.of(d) for d in model["parameters"]),
                        forces=tuple(Decl.of(d) for d in model["forces"]), pose=tuple(model["pose"]),
                        velocities=tuple(model["velocities"]),
                        laws=tuple(_law(d, [s["name"] for s in model["states"]]) for d in data["laws"]),
                        charts=dict(data.get("charts", {})))
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{Path(folder) / 'spec.json'}: not a manifest this runtime reads (missing {exc})") from None


_cache: dict[str, tuple[int, Registry]] = {}


def load(folder: str | os.PathLike[str] | None = None) -> Registry:
    """The registry of `folder` (default: generated_dir()), re-read when spec.json changes."""
    folder = Path(folder) if folder is not None else generated_dir()
    path = folder / "spec.json"
    try:
        stamp = path.stat().st_mtime_ns
    except FileNotFoundError:
        raise FileNotFoundError(f"no spec.json in {folder}: run `make derive` or `auvpolar derive`") from None
    key = str(path.resolve())
    if key not in _cache or _cache[key][0] != stamp:
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path}: cannot be read as JSON: {exc}") from None
        _cache[key] = (stamp, parse(folder, data))
    return _cache[key][1]
