"""How a run ends, in one place: src/auvpolar/result.py's RunStatus (issue 26, item 2).

- No module of src/auvpolar/ but result.py types a status's string: every status, comparison and
  dispatch goes through the enum (an ast scan; the few strings that only share a status's spelling,
  such as the campaign's boolean column `arrived`, are listed with their count and why).
- result.py imports the standard library and numpy, nothing of the package.
- A member the C library defines takes its message from spec.json's c.status, for both generated
  folders, and that is the compiled library's own auvpolar_strerror text.
- The statuses table of docs/cli.md is the enum's: status, exit status, message.
- `auvpolar simulate` and `auvpolar sweep` exit with the documented status for a run that ends each way.
"""
import ast
import csv
import dataclasses
import json
import re
import sys

import numpy as np
import pytest
from conftest import ROOT

import auvpolar
from auvpolar import cli, clib, registry, simulation
from auvpolar.result import RunResult, RunStatus

SRC = ROOT / "src" / "auvpolar"
FOLDERS = [ROOT / "generated", ROOT / "generated" / "bluerov2"]

# (module, string): (how many times, why it is not a run status). A new status literal anywhere, or one
# of these used once more, changes a count and fails.
NOT_A_STATUS = {
    ("campaign/chunk.py", "arrived"): (2, "the truth batch's boolean column, and station_keeping's input"),
    ("campaign/figures.py", "arrived"): (2, "the campaign's boolean column"),
    ("campaign/report.py", "arrived"): (1, "the campaign's boolean column"),
    ("tune/objective.py", "arrived"): (2, "the campaign's boolean column"),
    ("html/campaign.py", "arrived"): (3, "the campaign's boolean column, read for the map and the arrival times"),
    ("html/campaign.py", "stiff"): (1, "report.table's share of stiff stops, in the page's table"),
    ("campaign/report.py", "stiff"): (2, "the report row's share of stiff stops (the status column's RK4 stops)"),
    ("certified_set.py", "arrived"): (2, "the campaign's boolean column"),
    ("fmu/variables.py", "arrived"): (2, "the FMU's Boolean output variable and its causality name"),
    ("scenario/keyset.py", "horizon"): (1, "t_final's kind in the keys table"),
    ("summary.py", "nonfinite"): (1, "summary.json's list of the figures that were not finite"),
    ("sweep.py", "arrived"): (2, "the sweep CSV's boolean column"),
}


def status_strings(path):
    """[value] of the string constants in `path` equal to a status's string."""
    values = {m.value for m in RunStatus}
    return [n.value for n in ast.walk(ast.parse(path.read_text()))
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and n.value in values]


def test_no_status_literal_outside_result():
    found = {}
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).as_posix()
        if rel == "result.py":
            continue
        for value in status_strings(path):
            found[rel, value] = found.get((rel, value), 0) + 1
    expected = {k: n for k, (n, _) in NOT_A_STATUS.items()}
    extra = {k: n for k, n in found.items() if expected.get(k) != n}
    assert not extra, (f"status strings outside result.py (use RunStatus): {extra}; the allowed names: "
                       f"{expected}")
    assert found == expected, f"NOT_A_STATUS is stale: {set(expected) - set(found)}"


def test_the_scan_sees_a_literal(tmp_path):
    """The scan's own check: a comparison, a tuple and an assignment of a status string are found."""
    p = tmp_path / "m.py"
    p.write_text('"""doc"""\nif s == "stiff" or s in ("arrived", "horizon"):\n    status = "interrupted"\n')
    assert sorted(status_strings(p)) == ["arrived", "horizon", "interrupted", "stiff"]


def test_result_imports_only_the_standard_library_and_numpy():
    tree = ast.parse((SRC / "result.py").read_text())
    tops = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.ImportFrom):
            assert n.level == 0, f"result.py imports from the package: from {'.' * n.level}{n.module or ''}"
            tops.add(n.module.split(".")[0])
        elif isinstance(n, ast.Import):
            tops.update(a.name.split(".")[0] for a in n.names)
    assert tops and tops - {"numpy"} <= set(sys.stdlib_module_names), tops


def _c_section(folder):
    """spec.json's c section read as JSON, not through the registry."""
    return json.loads((folder / "spec.json").read_text())["c"]


@pytest.mark.parametrize("folder", FOLDERS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_c_defined_messages_are_spec_json_s(folder):
    c = _c_section(folder)
    by_name = {s["name"]: s for s in c["status"]}
    macro = c["prefix"].upper()
    defined = [m for m in RunStatus if m.c_name]
    assert {m.c_name for m in defined} == {"ERR_STIFF", "ERR_NONFINITE_RESULT", "ERR_UNDERFLOW", "ERR_MAX_STEPS_RUN",
                                              "ERR_RUNAWAY"}
    for m in defined:
        entry = by_name[macro + m.c_name]
        assert m.message(c) == entry["message"]
        assert m.message(registry.load(folder).c) == entry["message"]
        assert RunStatus.from_c(entry["value"], c, arrived=False) is m
    ok = by_name[macro + "OK"]["value"]
    assert RunStatus.from_c(ok, c, arrived=True) is RunStatus.ARRIVED
    assert RunStatus.from_c(ok, c, arrived=False) is RunStatus.HORIZON
    with pytest.raises(ValueError, match=r"C status \d+ \(ERR_ARG\) is not how a run ends: one of OK, ERR_STIFF"):
        RunStatus.from_c(by_name[macro + "ERR_ARG"]["value"], c, arrived=False)
    for m in RunStatus:          # the others have a message of their own, none empty
        assert m.message(c).strip()


def test_c_defined_messages_are_the_library_s():
    lib = clib.load()
    for m in RunStatus:
        if m.c_name:
            assert lib.strerror(lib.codes[m.c_name]) == m.message(lib.c)


def test_a_run_result_takes_only_a_status():
    res = RunResult("paper", "c", np.zeros(1), np.zeros((1, 6)), "stiff", "", None)
    assert res.status is RunStatus.STIFF and not res.ok and not res.arrived
    with pytest.raises(ValueError, match=r"RunResult.status: 'stuck' is not one of arrived, horizon, stiff"):
        RunResult("paper", "c", np.zeros(1), np.zeros((1, 6)), "stuck", "", None)


def test_a_status_reads_and_writes_as_its_string(tmp_path):
    s = RunStatus.ARRIVED
    assert s == "arrived" and str(s) == f"{s}" == "arrived" and repr(s) == "'arrived'"
    assert json.dumps({"status": s}) == '{"status": "arrived"}'
    with open(tmp_path / "x.csv", "w", newline="") as fh:
        csv.writer(fh).writerow([s, RunStatus.MAX_STEPS])
    assert (tmp_path / "x.csv").read_bytes() == b"arrived,max_steps\r\n"
    assert auvpolar.RunStatus is RunStatus


def documented():
    """{status: (exit, message)} of docs/cli.md's statuses table."""
    text = (ROOT / "docs" / "cli.md").read_text()
    head = text.index("| status | exit | meaning |")
    rows = {}
    for line in text[head:].splitlines()[2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        rows[cells[0].strip("`")] = (int(cells[1]), cells[2])
    return rows


def test_the_docs_table_is_the_enum():
    c = registry.load(ROOT / "generated").c
    want = {m.value: (m.exit_code, m.message(c)) for m in RunStatus}
    table = "\n".join(f"| `{m}` | {m.exit_code} | {m.message(c).replace('|', chr(92) + '|')} |" for m in RunStatus)
    assert documented() == want, f"docs/cli.md's statuses table should read:\n{table}"


def _ending(monkeypatch, status):
    """simulation.run as it is, but every run ends with `status`."""
    real = simulation.run

    def run(scn, law=None, **kw):
        return dataclasses.replace(real(scn, law, **kw), status=status)
    monkeypatch.setattr(simulation, "run", run)


@pytest.mark.parametrize("status", list(RunStatus), ids=str)
def test_the_cli_exits_as_documented(status, monkeypatch, tmp_path, capsys):
    _ending(monkeypatch, status)
    want = documented()[status.value][0]
    assert cli.main(["simulate", "--law", "paper", "--t-final", "0.05", "--no-plots", "--no-progress",
                     "--out", tmp_path / "s"]) == want
    assert json.loads((tmp_path / "s" / "summary.json").read_text())["status"] == status.value
    assert cli.main(["sweep", "--vary", "k4=0.5:1:2", "--law", "paper", "--t-final", "0.05", "--no-plots",
                     "--no-progress",
                     "--out", tmp_path / "w"]) == want
    capsys.readouterr()
