"""derivations/ as a package: no modules of it import each other in a circle, of two files or more
(a lazy import inside a function counts: it is the same circle, only hidden), and its docstring says what it derives."""

import derivations

from conftest import ROOT
from import_graph import a_cycle, module_graph

PACKAGE = ROOT / "derivations"


def test_no_derivations_modules_import_each_other_in_a_circle():
    """Two files or more: validate -> reserved -> c_api -> validate failed a fresh import of pipeline."""
    graph = module_graph(PACKAGE)
    assert a_cycle(graph) is None, f"an import circle in derivations/: {' -> '.join(a_cycle(graph))}"


def test_the_cycle_search_finds_a_three_file_circle():
    assert a_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a", "b", "c", "a"]
    assert a_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_the_package_docstring_says_it_derives_any_spec():
    first = derivations.__doc__.splitlines()[0]
    assert "Yang" not in first and "spec" in first, first
