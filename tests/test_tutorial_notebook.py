"""docs/tutorial.ipynb: tutorial.md's copy (written by docs/tutorial_notebook.py), committed clean, and run
in a Jupyter kernel of this venv by nbclient, its printed results checked against facts read here."""
import json
import os
import re
import runpy
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.test_docs_executed import blocks

nbformat = pytest.importorskip("nbformat", reason="the notebook extra: pip install 'auvpolar[notebook]'")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "docs" / "tutorial.ipynb"
PAGE = ROOT / "docs" / "tutorial.md"
STATE = ("x", "y", "psi", "u", "v", "r")


def generator():
    return runpy.run_path(str(ROOT / "docs" / "tutorial_notebook.py"), run_name="tutorial_notebook")


def test_the_committed_notebook_is_what_the_page_gives():
    have = NOTEBOOK.read_text(encoding="utf-8")
    assert have == generator()["notebook"](PAGE.read_text(encoding="utf-8")), (
        "docs/tutorial.ipynb differs from docs/tutorial.md: run `python docs/tutorial_notebook.py` and commit both")


def test_the_notebook_is_valid_clean_and_holds_every_block_of_the_page():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.outputs == [] and c.execution_count is None for c in code), "commit the notebook without outputs"
    # the page's parser is test_docs_executed's own, not the generator's
    runnable = [src.rstrip("\n") for _, info, src in blocks(PAGE.read_text(encoding="utf-8"))
                if "no-run" not in info.split()]
    assert [c.source for c in code] == runnable
    text = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    for heading in re.findall(r"^## .*$", PAGE.read_text(encoding="utf-8"), re.M):
        assert heading in text.splitlines()


def test_the_generator_splits_text_and_code_as_the_page_reads():
    cells = generator()["cells"]
    page = "# T\n\nintro\n\n```python\nx = 1\n```\n\n## A\n\ntext\n\n```python no-run\ny = 2\n```\n\n## B\n"
    assert cells(page) == [("markdown", "# T\n\nintro"), ("code", "x = 1"),
                           ("markdown", "## A\n\ntext\n\n```python no-run\ny = 2\n```"), ("markdown", "## B")]
    # a `## ` line inside a fence is code, not a heading
    assert cells("a\n```bash\n## not a heading\n```\n") == [("markdown", "a\n```bash\n## not a heading\n```")]


def test_check_names_the_command_on_a_stale_notebook_and_the_script_writes_it(tmp_path):
    # a copy of the script beside a page of its own: the repository's notebook is never touched
    shutil.copy(ROOT / "docs" / "tutorial_notebook.py", tmp_path)
    (tmp_path / "tutorial.md").write_text("# T\n\n```python\nprint(1)\n```\n")
    script = [sys.executable, str(tmp_path / "tutorial_notebook.py")]
    missing = subprocess.run([*script, "--check"], capture_output=True, text=True)
    assert missing.returncode == 1 and "run `python docs/tutorial_notebook.py`" in missing.stderr
    assert subprocess.run(script, capture_output=True, text=True).returncode == 0
    assert subprocess.run([*script, "--check"]).returncode == 0
    code = [c for c in nbformat.read(tmp_path / "tutorial.ipynb", as_version=4).cells if c.cell_type == "code"]
    assert [c.source for c in code] == ["print(1)"]
    (tmp_path / "tutorial.md").write_text("# T\n\n```python\nprint(2)\n```\n")
    assert subprocess.run([*script, "--check"], capture_output=True).returncode == 1


def _stdout(cell):
    return "".join(o.get("text", "") for o in cell.outputs if o.output_type == "stream" and o.name == "stdout")


def _cell(nb, fragment):
    found = [c for c in nb.cells if c.cell_type == "code" and fragment in c.source]
    assert len(found) == 1, f"one code cell with {fragment!r}, found {len(found)}"
    return found[0]


def _counts(proofs):
    """(obligations, holding) from a proofs.json, read here."""
    obligations = json.loads(Path(proofs).read_text())["obligations"]
    return len(obligations), sum(ob["verdict"] == "holds" for ob in obligations)


@pytest.mark.slow
@pytest.mark.needs("gcc")
def test_the_notebook_runs_in_a_kernel_of_this_venv(tmp_path, monkeypatch):
    nbclient = pytest.importorskip("nbclient")
    from ipykernel.kernelspec import install

    # a kernelspec whose argv is this Python (ipykernel writes sys.executable into it), found by name on
    # JUPYTER_PATH: whatever kernels the machine has, the notebook runs in this venv
    install(kernel_name="auvpolar-test", prefix=str(tmp_path / "kernel"))
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "kernel" / "share" / "jupyter"))
    # the kernel (and the commands it starts) import this checkout, as this test does (pyproject's pythonpath)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT / "src"), str(ROOT),
                                                      *filter(None, [os.environ.get("PYTHONPATH")])]))
    monkeypatch.delenv("MPLBACKEND", raising=False)      # the kernel's own default: matplotlib inline
    work = tmp_path / "work"
    work.mkdir()

    nb = nbformat.read(NOTEBOOK, as_version=4)
    probe = nbformat.v4.new_code_cell("import os, sys\nprint(sys.executable)\nprint(sys.prefix)\nprint(os.getcwd())")
    nb.cells.insert(0, probe)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="auvpolar-test",
                                     resources={"metadata": {"path": str(work)}})
    try:
        client.execute()
    except nbclient.exceptions.CellExecutionError as exc:
        pytest.fail(f"a cell of docs/tutorial.ipynb failed:\n{exc}")
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors, errors

    executable, prefix, cwd = _stdout(probe).splitlines()
    assert Path(executable) == Path(sys.executable) and Path(prefix) == Path(sys.prefix), (executable, prefix)
    assert Path(cwd) == work

    # section 3 and section 6: the counts printed are those of the proofs.json each one read
    total, held = _counts(ROOT / "generated" / "proofs.json")
    section3 = _stdout(_cell(nb, "obs = auvpolar.obligations()"))
    assert f"{total} obligations: {held} hold, {total - held} fail" in section3
    total, held = _counts(work / "build" / "weighted" / "proofs.json")
    verify = _stdout(_cell(nb, 'auvpolar_cli("verify"'))
    assert f"{total} obligations: {held} hold, {total - held} do not hold" in verify
    assert f"{total} obligations: {held} hold\n" in verify

    # the plot shows inline
    plot = _cell(nb, "plt.subplots")
    assert any("image/png" in o.get("data", {}) for o in plot.outputs), "the figure did not show below its cell"

    # the campaign: 2 laws x 2 conditions x 4 samples, each start once
    import auvpolar
    rows = auvpolar.load_campaign(work / "campaign")
    assert len(rows) == 16 and sorted(set(zip(rows.law, rows.condition, strict=True))) == [
        ("cartesian", "ideal"), ("cartesian", "mismatch"), ("paper", "ideal"), ("paper", "mismatch")]

    # the tune: trial 0 is the scenario's own gains (Section 4's k1..k5), three trials in trials.csv
    import pandas as pd
    trials = pd.read_csv(work / "tuned" / "trials.csv")
    assert list(trials.number) == [0, 1, 2]
    assert trials.loc[0, ["k1", "k2", "k3", "k4", "k5"]].tolist() == [1.0, 1.0, 3.0, 2.0, 1.0]

    # the FMU's final state, as printed, against the c backend's RK4 run here
    fmu_out = _stdout(_cell(nb, "fmpy.simulate_fmu"))
    m = re.search(r"FMU at t = (\S+) s: (\[.*\])", fmu_out)
    assert m, fmu_out
    ref = auvpolar.simulate(law="weighted", generated=work / "build" / "weighted", backend="c", method="rk4",
                            t_final=5.0)
    end = ref.to_pandas()[list(STATE)].iloc[-1].to_numpy()
    fmu_end = json.loads(m.group(2))
    assert float(m.group(1)) == pytest.approx(5.0) and ref.summary.t_end == pytest.approx(5.0)
    assert max(abs(a - b) / (1 + abs(b)) for a, b in zip(fmu_end, end, strict=True)) < 1e-9
