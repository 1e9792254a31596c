"""Issue 9, the examples end to end through the command line, as a user runs them:

    auvpolar derive --spec examples/<ex>.py --out DIR
    auvpolar verify --generated DIR
    auvpolar simulate --generated DIR --law <its law> --scenario examples/<ex>.toml --backend casadi|c

Both backends run from Section 4's start to e_stop and must agree with each other: CVODES (BDF with
an adaptive step, rtol 1e-10, on the CasADi functions) and the generated C's fixed-step RK4 (dt =
1e-4 s) are independent integrations of the same closed loop. At every common sample before the
arrival all six states agree within STATE_TOL (m, rad, m/s, rad/s; measured: at most 3e-6, in r of
the Aicardi law near the target), and the arrival times within the C's step (its arrival is the
first step with e < e_stop; CVODES's is found to 1e-12 s).
"""
import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import EXAMPLES, ROOT, example_names

STATE_TOL = 1e-5
# CVODES loses order at the kinks of a saturated law (examples/pid.py clips its demand with Abs): measured
# against the C's RK4 at dt = 1e-5, CVODES is 3.0e-5 off in r and 1.5e-5 in u, the C's auto 4.2e-6
KINKED_TOL = {"pid": 5e-5}
ARRIVAL_TOL = 1e-4     # s: the arrival instants of the two backends (3.4e-6 s at most, measured)
pytestmark = pytest.mark.slow      # three derivations and six runs: about half a minute


def cli(*argv):
    return subprocess.run([sys.executable, "-m", "auvpolar", *map(str, argv)], capture_output=True, text=True,
                          cwd=ROOT)


def scenario_law(name):
    import tomllib
    return tomllib.loads((EXAMPLES / f"{name}.toml").read_text())["run"]


@pytest.fixture(scope="module", params=example_names())
def example(request, derived_example, tmp_path_factory):
    """(name, generated folder, {backend: (summary, trajectory)}) of one example run with both backends."""
    name = request.param
    gen = derived_example(name)
    law = scenario_law(name)["law"]
    runs = {}
    for backend in ("casadi", "c"):
        out = tmp_path_factory.mktemp(f"{name}-{backend}")
        proc = cli("simulate", "--generated", gen, "--law", law, "--scenario", EXAMPLES / f"{name}.toml",
                   "--backend", backend, "--no-plots", "--no-progress", "--out", out)
        assert proc.returncode == 0, f"{name} ({backend}): exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
        summary = json.loads((out / "summary.json").read_text())
        trajectory = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
        runs[backend] = (summary, trajectory)
    return name, gen, runs


def test_examples_have_scenarios():
    assert {"weighted", "aicardi", "current"} <= set(example_names())


def test_verify_passes(example):
    name, gen, _ = example
    proc = cli("verify", "--generated", gen)
    assert proc.returncode == 0, proc.stderr
    assert "obligations:" in proc.stdout


def test_both_backends_arrive_at_e_stop(example):
    name, _, runs = example
    e_stop = scenario_law(name)["e_stop"]
    for backend, (summary, traj) in runs.items():
        assert summary["status"] == "arrived", (name, backend, summary["message"])
        assert summary["backend"] == backend and summary["law"] == scenario_law(name)["law"]
        e = np.hypot(traj["x"], traj["y"])
        assert e[-1] < e_stop * (1 + 1e-9) and np.all(e[:-1] >= e_stop), (name, backend)
        assert e[0] == pytest.approx(100.0, rel=1e-14)          # Section 4's e0


def test_backends_agree(example):
    name, _, runs = example
    (_, a), (_, b) = runs["casadi"], runs["c"]
    ta, tb = np.round(a["t"][:-1], 9), np.round(b["t"][:-1], 9)   # the sample grids, without the arrival row
    common = np.intersect1d(ta, tb)
    assert len(common) > 500, (name, len(common))
    ia, ib = np.searchsorted(ta, common), np.searchsorted(tb, common)
    for col in ("x", "y", "psi", "u", "v", "r"):
        diff = np.max(np.abs(a[col][ia] - b[col][ib]))
        assert diff <= KINKED_TOL.get(name, STATE_TOL), f"{name}: {col} differs by {diff:.3g} between casadi and c"
    # both adaptive (CVODES, the c backend's auto), both locating e = e_stop between steps
    assert abs(a["t"][-1] - b["t"][-1]) <= ARRIVAL_TOL, (name, a["t"][-1], b["t"][-1])
