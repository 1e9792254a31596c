"""REPORT.md names the integrator and its tolerances (or its step): CVODES with rtol/atol, the c backend's
method and what auto ran, rk4 and the truth plant with dt. Before: it named the backend only."""
import re
import subprocess
import sys

import pytest


def report(tmp_path, *args):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "auvpolar", "simulate", "--law", "paper", "--t-final", "1",
                           "--no-plots", "--no-progress", "--out", str(out), *args],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return next(line for line in (out / "REPORT.md").read_text().splitlines() if line.startswith("Integrator:"))


@pytest.mark.parametrize("args, want", [
    (("--backend", "casadi", "--rtol", "1e-8"), r"casadi backend's CVODES .*rtol = 1e-08, atol = 1e-12"),
    (("--backend", "c", "--rtol", "1e-9", "--atol", "1e-13"),
     r"c backend's auto \(it ran dop853\), rtol = 1e-09, atol = 1e-13"),
    (("--backend", "c", "--method", "rk4", "--dt", "0.002"), r"c backend's rk4 at the fixed step dt = 0.002 s"),
    (("--backend", "c", "--set", "tau_u_max=5"), r"truth plant, auto \(it ran dop853\), rtol = 1e-10, atol = 1e-12"),
    (("--backend", "c", "--method", "rk4", "--set", "tau_u_max=5"), r"truth plant, RK4 at the fixed step dt = 0.001 s"),
])
def test_report_names_the_integrator(tmp_path, args, want):
    line = report(tmp_path, *args)
    assert re.search(want, line), line
