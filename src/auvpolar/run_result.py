"""What one integration returns, in a module that imports nothing of the package, so simulation.py
(the backends) and truth.py (the truth plant's runs) both build it without importing each other.

RunResult is the integrator's output; auvpolar.simulate's result (api.Result) holds one as `.run`
beside the scenario, the derived columns and the summary.
"""
from dataclasses import dataclass, field

import numpy as np

__all__ = ["RunResult"]


@dataclass
class RunResult:
    law: str
    backend: str
    t: np.ndarray             # (n,)
    s: np.ndarray             # (n, n_s): the model's states (x, y, psi, u, v, r)
    status: str               # "arrived", "horizon", "stiff", "nonfinite", "solver_failed", "interrupted",
                              # "underflow", "max_steps" (the c backend's adaptive methods)
    message: str
    t_arrival: float | None   # s, when e < e_stop was reached
    stiff: dict | None = None # with status "stiff": t, e, dt, dt_needed, error_estimate
    stats: dict = field(default_factory=dict)
    tau_applied: np.ndarray | None = None   # (n, n_tau): a truth run's applied tau at the samples

    @property
    def arrived(self):
        return self.status == "arrived"

    @property
    def ok(self):
        """True when the run ended as asked: at the target or at the horizon."""
        return self.status in ("arrived", "horizon")
