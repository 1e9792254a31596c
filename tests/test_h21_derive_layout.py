"""derivations/ as a package: no modules of it import each other in a circle, of two files or more
(a lazy import inside a function counts: it is the same circle, only hidden), and its docstring says what it derives."""
import ast
from pathlib import Path

import derivations

from conftest import ROOT
from import_graph import a_cycle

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


def test_no_derivations_modules_import_each_other_in_a_circle():
    """Two files or more: validate -> reserved -> c_api -> validate failed a fresh import of pipeline."""
    graph = {p.stem: _imports(p) for p in PACKAGE.glob("*.py")}
    assert a_cycle(graph) is None, f"an import circle in derivations/: {' -> '.join(a_cycle(graph))}"


def test_the_cycle_search_finds_a_three_file_circle():
    assert a_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a", "b", "c", "a"]
    assert a_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_the_package_docstring_says_it_derives_any_spec():
    first = derivations.__doc__.splitlines()[0]
    assert "Yang" not in first and "spec" in first, first
