"""derivations/ as a package: no two of its modules import each other (a lazy import inside a
function counts: it is the same circle, only hidden), and its docstring says what it derives."""
import ast
from pathlib import Path

import derivations

from conftest import ROOT

PACKAGE = ROOT / "derivations"


def _imports(path):
    """The derivations modules `path` imports, at the top or inside a function."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1 and node.module:
                out.add(node.module.split(".")[0])
            elif node.level == 1:
                out.update(a.name for a in node.names)
            elif node.module and node.module.startswith("derivations."):
                out.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            out.update(a.name.split(".")[1] for a in node.names if a.name.startswith("derivations."))
    return out


def test_no_two_derivations_modules_import_each_other():
    graph = {p.stem: _imports(p) for p in PACKAGE.glob("*.py")}
    circles = sorted({tuple(sorted((a, b))) for a, deps in graph.items() for b in deps
                      if b != a and a in graph.get(b, ())})
    assert circles == [], f"two-file import circles in derivations/: {circles}"


def test_the_package_docstring_says_it_derives_any_spec():
    first = derivations.__doc__.splitlines()[0]
    assert "Yang" not in first and "spec" in first, first
