"""What one integration returns and how it ended, in a module that imports nothing of the package (the
standard library and numpy only), so every other module can depend on it without a cycle: simulation.py
(the backends) and truth.py (the truth plant's runs) both build a RunResult without importing each other.

RunStatus is the one list of the ways a run ends: each member is its string ("arrived", ...: what
summary.json, the CSVs and REPORT.md write, and what `status == "arrived"` compares with), its message
and the CLI's exit status for it. A member the C library defines (a status code such as ERR_STIFF) has
no message here: it reads spec.json's status table, handed in as the manifest's "c" section
(`registry.load().c`), the way diffrax's RESULTS keeps one message per member.

RunResult is the integrator's output; auvpolar.simulate's result (api.Result) holds one as `.run`
beside the scenario, the derived columns and the summary.
"""
import enum
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

__all__ = ["EXIT_INTERRUPTED", "EXIT_OK", "EXIT_STOPPED", "EXIT_USAGE", "RunResult", "RunStatus"]

EXIT_OK = 0              # the run ended as asked: at the target or at the horizon
EXIT_STOPPED = 1         # the run was stopped (the files say where)
EXIT_INTERRUPTED = 130   # Ctrl-C stopped it (128 + SIGINT), the samples so far written
EXIT_USAGE = 2           # bad input: nothing run, nothing written (every command)


class RunStatus(enum.StrEnum):
    """How a run ended. ``member.exit_code`` is the CLI's exit status, ``member.ok`` says it ended as
    asked, ``member.c_name`` is the C status code it stands for (None: the C has no code of its own),
    ``member.message(c)`` its message (spec.json's for a C-defined member)."""

    # value, exit code, C status code (without the prefix), message when the C does not define one
    ARRIVED = "arrived", EXIT_OK, None, "e fell below e_stop: the run ends at the target's stop radius"
    HORIZON = "horizon", EXIT_OK, None, "the run reached t_final before e fell below e_stop"
    STIFF = "stiff", EXIT_STOPPED, "ERR_STIFF", None
    NONFINITE = "nonfinite", EXIT_STOPPED, "ERR_NONFINITE_RESULT", None
    SOLVER_FAILED = "solver_failed", EXIT_STOPPED, None, (
        "CVODES gave up, or its steps would outgrow max_num_steps before e_stop or t_final (casadi backend)")
    INTERRUPTED = "interrupted", EXIT_INTERRUPTED, None, "Ctrl-C stopped the run; the samples so far are kept"
    UNDERFLOW = "underflow", EXIT_STOPPED, "ERR_UNDERFLOW", None
    MAX_STEPS = "max_steps", EXIT_STOPPED, "ERR_MAX_STEPS_RUN", None
    RUNAWAY = "runaway", EXIT_STOPPED, "ERR_RUNAWAY", None

    def __new__(cls, value, exit_code, c_name, text):
        member = str.__new__(cls, value)
        member._value_ = value
        member.exit_code = exit_code
        member.c_name = c_name
        member._text = text
        return member

    def __repr__(self):
        """The string's repr ('arrived'), so reprs, doctests and printed tuples read as before."""
        return repr(self.value)

    @property
    def ok(self):
        """True when the run ended as asked: at the target or at the horizon."""
        return self.exit_code == EXIT_OK

    def message(self, c):
        """The member's message; `c` is the manifest's "c" section (its "prefix" and "status" table),
        where a C-defined member's message is read."""
        if self.c_name is None:
            return self._text
        entry = _c_table(c)[1].get(self.c_name)
        if entry is None:
            raise KeyError(f"RunStatus.{self.name}: spec.json's c.status has no {self.c_name} "
                           f"(prefix {c['prefix'].upper()!r})")
        return entry["message"]

    @classmethod
    def from_c(cls, code, c, arrived):
        """The run status of a C run's status `code` (an int): OK is ARRIVED or HORIZON by `arrived`,
        a C-defined member its code; `c` is the manifest's "c" section. Any other code is not the end
        of a run (a refused input): ValueError naming it."""
        names, _ = _c_table(c)
        name = names.get(int(code))
        if name == "OK":
            return cls.ARRIVED if arrived else cls.HORIZON
        for member in cls:
            if member.c_name is not None and member.c_name == name:
                return member
        ends = ", ".join(["OK", *(m.c_name for m in cls if m.c_name)])
        raise ValueError(f"C status {int(code)} ({name or 'unknown'}) is not how a run ends: one of {ends}")


def _c_table(c: Mapping):
    """({value: name without the prefix}, {name without the prefix: entry}) of c["status"]."""
    macro = c["prefix"].upper()
    entries = {s["name"].removeprefix(macro): s for s in c["status"]}
    return {int(s["value"]): name for name, s in entries.items()}, entries


@dataclass
class RunResult:
    law: str
    backend: str
    t: np.ndarray             # (n,)
    s: np.ndarray             # (n, n_s): the model's states (x, y, psi, u, v, r)
    status: RunStatus         # how the run ended (a str given is checked and made a RunStatus)
    message: str              # this run's account of it: where and why
    t_arrival: float | None   # s, when e < e_stop was reached
    stiff: dict | None = None # with status STIFF: t, e, dt, dt_needed, error_estimate
    stats: dict = field(default_factory=dict)
    tau_applied: np.ndarray | None = None   # (n, n_tau): a truth run's applied tau at the samples

    def __post_init__(self):
        try:
            self.status = RunStatus(self.status)
        except ValueError:
            raise ValueError(f"RunResult.status: {self.status!r} is not one of {', '.join(RunStatus)}") from None

    @property
    def arrived(self):
        return self.status is RunStatus.ARRIVED

    @property
    def ok(self):
        """True when the run ended as asked: at the target or at the horizon."""
        return self.status.ok
