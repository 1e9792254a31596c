"""The runtime's layout: simulation.py and truth.py do not import each other both ways (the result type
lives in run_result.py, which imports nothing of the package), and the two result classes have two
names: auvpolar.Result (what auvpolar.simulate returns) holds a simulation.RunResult as .run."""
import ast
from pathlib import Path

import auvpolar
from auvpolar import run_result, simulation

SRC = Path(auvpolar.__file__).parent


def imported(module):
    """The package modules a source file imports, at the top or inside a function (relative imports)."""
    tree = ast.parse((SRC / f"{module}.py").read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:
                names.add(node.module.split(".")[0])
            else:
                names.update(a.name for a in node.names)
    return names


def test_no_simulation_truth_circle():
    assert "truth" in imported("simulation")
    assert "simulation" not in imported("truth")
    assert imported("run_result") == set()


def test_two_result_classes_two_names():
    assert not hasattr(simulation, "Result")
    assert simulation.RunResult is run_result.RunResult
    res = auvpolar.simulate(law="paper", t_final=0.1)
    assert type(res) is auvpolar.Result and isinstance(res.run, simulation.RunResult)
