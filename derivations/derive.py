"""`make derive`: derive everything, check every claim, and write generated/.

    python -m derivations.derive [--out DIR]

The hash seed is pinned (the process re-executes itself with PYTHONHASHSEED=0) so SymPy's
set iteration, and with it the printed and generated order, is the same on every run.
"""
import argparse
import os
import sys
from pathlib import Path


def _pin_hash_seed():
    if os.environ.get("PYTHONHASHSEED") != "0":
        env = dict(os.environ, PYTHONHASHSEED="0")
        os.execve(sys.executable, [sys.executable, "-m", "derivations.derive", *sys.argv[1:]], env)


def write(out_dir):
    from . import casadi_functions, codegen_c, report
    from .model import PAPER_MODEL
    from .proofs import build, derived_laws

    out = Path(out_dir)
    obligations = build(PAPER_MODEL)
    specs = casadi_functions.build(derived_laws(PAPER_MODEL), PAPER_MODEL)
    files = {}
    files.update(codegen_c.casadi_files(specs))
    files.update(codegen_c.c_files(specs))
    files["proofs.json"] = report.proofs_json(obligations)
    files["PROOFS.md"] = report.proofs_markdown(obligations)
    for rel, text in sorted(files.items()):
        path = out / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    return sorted(files)


def main(argv=None):
    _pin_hash_seed()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="generated", help="folder to write (default: generated)")
    args = ap.parse_args(argv)
    for rel in write(args.out):
        print(f"wrote {Path(args.out) / rel}")


if __name__ == "__main__":
    main()
