"""Scenario: one validated run's values (parameters, gains, inputs, start, run settings, limits,
the truth plant's settings), as validation.validate builds it, with the views a run reads."""
import math
from dataclasses import dataclass, field, replace
from typing import Any

from .. import registry
from .builtin_keys import CERTIFY_DEFAULTS, RUN_DEFAULTS
from .keyset import TRUTH_NEUTRAL_KEYS, Keys, keys


def start_of(frame: str, initial: dict[str, float], ks: Keys) -> list[float]:
    """The initial state of the start keys `initial` in `frame`, in the model's order (pose, then
    velocities); ks: the scenario keys (keyset.keys()), passed in so that a caller with many starts
    looks them up once."""
    i = initial
    if frame == "polar":
        pose: tuple[float, ...] = (-i["e0"] * math.cos(i["theta0"]), -i["e0"] * math.sin(i["theta0"]),
                                   i["theta0"] + i["phi0"])
    else:
        pose = tuple(v for k, v in i.items() if k in ks.cartesian)
    return [*pose, *(i[k] for k in ks.velocity)]


@dataclass(frozen=True)
class Scenario:
    params: dict[str, float]  # the model's parameters, in declared order
    gains: dict[str, float]   # every law's gains (a run uses its law's, law.gains)
    inputs: dict[str, float]  # the laws' inputs (psi_d, ...) given or with a default in the spec
    initial: dict[str, float]  # the keys given: polar (e0, phi0, theta0) or Cartesian (x0, y0, psi0), + u0, v0, r0
    frame: str                # "polar" or "cartesian"
    laws: tuple[str, ...]
    backend: str
    t_final: float
    dt: float
    e_stop: float
    sample_dt: float
    rtol: float
    atol: float | None
    check_every: int
    check_rtol: float
    limits: dict[str, float]
    hold_radius: float | None = None   # None: 2 e_stop (hold_radius_value)
    hold_time: float = float(str(RUN_DEFAULTS["hold_time"]))
    source: str = "Section 4 of the paper"
    overrides: tuple[str, ...] = field(default=())
    method: str = str(RUN_DEFAULTS["method"])   # the c backend's integrator
    certify: dict[str, Any] = field(default_factory=lambda: dict(CERTIFY_DEFAULTS))   # [certify]: z3's timeout
    truth: dict[str, Any] = field(default_factory=dict)   # every truth-plant key ([plant] ... [control], seed)

    @property
    def truth_ideal(self) -> bool:
        """True when the truth plant is the model itself: every truth key but the seed at its default."""
        defaults = keys().defaults
        return all(v == defaults[k] for k, v in self.truth.items() if k not in TRUTH_NEUTRAL_KEYS)

    @property
    def law(self) -> registry.Law:
        """The registry's entry of the scenario's (first) law: a run has one."""
        return registry.load().law(self.laws[0])

    @property
    def p(self) -> list[float]:
        return list(self.params.values())

    @property
    def k(self) -> list[float]:
        """The gains of the (first) law, in its declared order."""
        return [self.gains[g] for g in self.law.gain_names]

    @property
    def input_values(self) -> list[float]:
        """The (first) law's inputs, in its declared order."""
        return [self.inputs[n] for n in self.law.input_names]

    @property
    def s0(self) -> list[float]:
        """Initial state, in the model's order (pose, then velocities)."""
        return start_of(self.frame, self.initial, keys())

    @property
    def e0(self) -> float:
        s = self.s0
        return math.hypot(s[0], s[1])

    @property
    def atol_value(self) -> float:
        """The absolute tolerance, the floor of the error weights (rtol times each state's scale above it):
        given, or 1e-9 e_stop, far below the states near the target."""
        return self.atol if self.atol is not None else 1e-9 * self.e_stop

    @property
    def hold_radius_value(self) -> float:
        """A campaign's station-keeping radius: given, or 2 e_stop."""
        return self.hold_radius if self.hold_radius is not None else 2 * self.e_stop

    def with_law(self, law: str) -> "Scenario":
        return replace(self, laws=(law,))

    def settings(self) -> dict[str, Any]:
        """Everything the run depends on, as plain JSON-able values."""
        return {"source": self.source, "overrides": list(self.overrides), "params": dict(self.params),
                "gains": dict(self.gains), "initial": dict(self.initial), "frame": self.frame,
                "s0": self.s0, "e0": self.e0, "backend": self.backend, "t_final": self.t_final,
                "dt": self.dt, "e_stop": self.e_stop, "sample_dt": self.sample_dt, "rtol": self.rtol,
                "atol": self.atol_value, "method": self.method, **self.inputs, "check_every": self.check_every,
                "check_rtol": self.check_rtol, "hold_radius": self.hold_radius_value, "hold_time": self.hold_time,
                "limits": dict(self.limits),
                # JSON has no inf: a limit that is not there is written "inf"
                "truth": {k: "inf" if v == math.inf else v for k, v in self.truth.items()},
                "certify": dict(self.certify)}

    def values(self) -> dict[str, Any]:
        """The flat key -> value mapping this scenario was built from (for re-validation)."""
        out = {**self.params, **self.gains, **self.inputs, **self.initial, **self.limits, **self.certify,
               "law": ",".join(self.laws),
               "backend": self.backend, "t_final": self.t_final, "dt": self.dt, "e_stop": self.e_stop,
               "sample_dt": self.sample_dt, "rtol": self.rtol, "check_every": self.check_every,
               "check_rtol": self.check_rtol, "method": self.method, "hold_time": self.hold_time}
        if self.atol is not None:
            out["atol"] = self.atol
        if self.hold_radius is not None:
            out["hold_radius"] = self.hold_radius
        out.update(self.truth)
        return out
