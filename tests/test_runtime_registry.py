"""Issue 9's acceptance for the runtime: nothing in src/ dispatches on a law's name.

Every law the runtime knows comes from the registry (spec.json); the check reads src/ with the
comments and docstrings removed and looks, for every law id of the project's manifest and of the
examples' specs, for the law's name as a quoted string ("paper", 'cartesian') or as a part of a name
built from it (tau_paper, paper_figures), the two ways code dispatches on a law. One allowance,
stated: scenario/validation.py's start frame "cartesian" (x0, y0, psi0) is the frame of the initial position,
not the law of that name.
"""
import ast
import io
import json
import re
import tokenize
from pathlib import Path

import pytest

from auvpolar import registry, scenario

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "auvpolar"
ALLOWED = {("scenario/validation.py", '"cartesian"'): "the frame of a start given as x0, y0, psi0",
           ("figure_options.py", '"paper"'): "--figure-style paper, the figures' style for print (the issue's name)",
           ("html/page.py", '"paper"'): "Plotly's coordinate reference: xref/yref relative to the figure",
           ("html/page.py", "paper_bgcolor"): "Plotly's layout key: the figure's background"}


def law_ids():
    """Every law id of the project's manifest and of the example specs (read without SymPy)."""
    ids = set(registry.load(ROOT / "generated").law_ids)
    for spec in (ROOT / "examples").glob("*.py"):
        ids |= set(re.findall(r"\bLaw\(\s*name=\"(\w+)\"", spec.read_text()))
        ids |= set(re.findall(r"_law\(\"(\w+)\"", spec.read_text()))
    return ids


def code_without_docs(text):
    """The source with comments and docstrings removed (their words are not dispatch)."""
    docs = set()
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and node.body:
            first = node.body[0]
            if (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
                    and isinstance(first.value.value, str)):
                docs.add((first.lineno, first.col_offset))
    out = []
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type == tokenize.COMMENT or (tok.type == tokenize.STRING and tok.start in docs):
            continue
        out.append(tok.string)
    return " ".join(out)


def offences(folder, ids):
    found = []
    for path in sorted(Path(folder).rglob("*.py")):     # the sub-packages too
        rel = path.relative_to(folder).as_posix()
        code = code_without_docs(path.read_text())
        for law in sorted(ids):
            for m in re.finditer(rf"""(["']){law}\1|\b\w+_{law}\b|\b{law}_\w+""", code):
                text = m.group(0).replace("'", '"')
                if (rel, text) not in ALLOWED:
                    found.append(f"{rel}: {m.group(0)}")
    return found


def test_the_laws_of_the_check_are_those_of_the_manifests():
    ids = law_ids()
    assert {"paper", "corrected", "cartesian", "weighted", "aicardi", "feedforward"} <= ids


def test_nothing_in_src_dispatches_on_a_law_name():
    assert offences(SRC, law_ids()) == []


@pytest.mark.parametrize("line", ['if law == "paper": pass', "fn = g.tau_cartesian", "y = paper_figures(x)",
                                  "if s['law'] != 'corrected': pass", 'LAWS = ("paper", "corrected")'])
def test_the_check_finds_dispatch(tmp_path, line):
    (tmp_path / "m.py").write_text(f'"""A module about the paper law."""\n# the cartesian law\n{line}\n')
    assert offences(tmp_path, law_ids())


def test_docstrings_and_comments_are_not_dispatch(tmp_path):
    (tmp_path / "m.py").write_text('"""The "paper" law, tau_paper."""\n\n\ndef f():\n    """paper_x"""\n'
                                   '    return 1  # "cartesian"\n')
    assert offences(tmp_path, law_ids()) == []


def test_the_runtime_tables_come_from_the_manifest():
    """The law list, the scenario keys, their units and defaults are the manifest's (spec.json), read
    here with json, not through the runtime."""
    spec = json.loads((ROOT / "generated" / "spec.json").read_text())
    keys = scenario.keys()
    assert keys.laws == tuple(law["id"] for law in spec["laws"])
    assert keys.param_keys == tuple(p["name"] for p in spec["model"]["parameters"])
    gains = [g["name"] for law in spec["laws"] for g in law["gains"]]
    assert keys.gain_keys == tuple(dict.fromkeys(gains))
    for p in spec["model"]["parameters"]:
        assert keys.keys[p["name"]].unit == p["unit"] and keys.defaults[p["name"]] == p["default"]
    inputs = [d["name"] for law in spec["laws"] for d in law["inputs"]]
    assert set(keys.tables["run"]) >= set(inputs)
    assert keys.e_min == spec["c"]["constants"]["E_MIN"]
