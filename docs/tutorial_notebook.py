"""docs/tutorial.ipynb, written from docs/tutorial.md: the markdown is the one source, the notebook its copy.

    python docs/tutorial_notebook.py            # (re)write docs/tutorial.ipynb
    python docs/tutorial_notebook.py --check    # exit 1 when docs/tutorial.ipynb is not what tutorial.md gives

Each ```python block of the page becomes a code cell, in order; the text between them becomes markdown
cells, one per `## ` section (a ```python no-run block, like any other fence, stays in the text: shown,
not run). The notebook has no outputs and no execution counts, and its cell ids are digests of the
cells' sources, so the same page always gives the same bytes (tests/test_tutorial_notebook.py reruns
this and compares). Needs nbformat (the `notebook` extra).
"""
import argparse
import hashlib
import re
import sys
from pathlib import Path

import nbformat
from nbformat import v4

HERE = Path(__file__).resolve().parent
PAGE, NOTEBOOK = HERE / "tutorial.md", HERE / "tutorial.ipynb"
# a ```python block run by tests/test_docs_executed.py: the same fence, and no `no-run` in its info string
FENCE = re.compile(r"^```python([^\n]*)\n(.*?)^```\s*$", re.MULTILINE | re.DOTALL)


def cells(text):
    """[(kind, source)] of the page, kind "markdown" or "code", in the page's order."""
    out, start = [], 0
    for m in FENCE.finditer(text):
        if "no-run" in m.group(1).split():
            continue
        out += [("markdown", s) for s in _sections(text[start:m.start()])]
        out.append(("code", m.group(2).rstrip("\n")))
        start = m.end()
    return out + [("markdown", s) for s in _sections(text[start:])]


def _sections(text):
    """The text cut before each `## ` heading, outside fences, each piece stripped of blank edge lines."""
    pieces, current, fenced = [], [], False
    for line in text.split("\n"):
        if line.startswith("```"):
            fenced = not fenced
        if line.startswith("## ") and not fenced and current:
            pieces.append(current)
            current = []
        current.append(line)
    pieces.append(current)
    return [s for s in ("\n".join(p).strip("\n") for p in pieces) if s.strip()]


def notebook(text):
    """The notebook of the page `text`, as the bytes of its .ipynb file (str)."""
    nb = v4.new_notebook(metadata={
        "kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"},
        "language_info": {"name": "python"},
    })
    seen = set()
    for kind, source in cells(text):
        new = v4.new_code_cell if kind == "code" else v4.new_markdown_cell
        cell_id = base = hashlib.sha256(f"{kind}\n{source}".encode()).hexdigest()[:12]
        n = 1
        while cell_id in seen:             # the same source twice: its ids still unique, still stable
            n += 1
            cell_id = f"{base}-{n}"
        seen.add(cell_id)
        nb.cells.append(new(source=source, id=cell_id))
    nbformat.validate(nb)
    return nbformat.writes(nb) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description="write docs/tutorial.ipynb from docs/tutorial.md")
    parser.add_argument("--check", action="store_true", help="exit 1 when docs/tutorial.ipynb is stale")
    args = parser.parse_args(argv)
    want = notebook(PAGE.read_text(encoding="utf-8"))
    have = NOTEBOOK.read_text(encoding="utf-8") if NOTEBOOK.is_file() else None
    if args.check:
        if have != want:
            print(f"{NOTEBOOK} is not what {PAGE.name} gives: run `python docs/tutorial_notebook.py`", file=sys.stderr)
            return 1
        return 0
    if have != want:
        tmp = NOTEBOOK.with_name(f".{NOTEBOOK.name}.tmp")
        tmp.write_text(want, encoding="utf-8")
        tmp.replace(NOTEBOOK)              # atomic: a reader sees the old notebook or the new one
        print(f"wrote {NOTEBOOK}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
