"""`make derive`: derive a spec, check every claim, and write its artifacts.

    python -m derivations.derive --spec specs/yang.py --out generated

Writes proofs.json, PROOFS.md, spec.json (the manifest), casadi/ and c/ (the C library rendered
from derivations/templates/). A spec that cannot be used exits 2 with a message naming the law
or field, and nothing is written: the files go to a temporary folder renamed into place at the end.
The hash seed is pinned (the process re-executes itself with PYTHONHASHSEED=0) so SymPy's set
iteration, and with it the printed and generated order, is the same on every run.
"""
import argparse
import os
from pathlib import Path
import shutil
import sys
import tempfile

INSTALL_HINT = "derive needs SymPy and mpmath: pip install 'auvpolar[derive]'"


def _pin_hash_seed():
    if os.environ.get("PYTHONHASHSEED") != "0":
        env = dict(os.environ, PYTHONHASHSEED="0")
        os.execve(sys.executable, [sys.executable, "-m", "derivations.derive", *sys.argv[1:]], env)


def artifacts(spec_path):
    """{relative path: text or bytes} of everything derive writes for the spec."""
    from . import c_api, casadi_functions, codegen_c, fastmath, fastmath_atan2, manifest, pipeline, report, truth
    from .spec import load_spec

    spec = load_spec(spec_path)
    ctx = pipeline.context(spec)          # validates: a SpecError stops here
    obligations = pipeline.build(spec)
    fn_specs = casadi_functions.build(spec, ctx.laws) + truth.functions(spec, ctx.laws)
    c_reg = c_api.registry(spec)
    files = {}
    files.update(codegen_c.casadi_files(fn_specs))
    files.update(codegen_c.c_files(spec, ctx, fn_specs, c_reg))
    files["proofs.json"] = report.proofs_json(obligations, inline_maths=fastmath.proof_record())
    # issue 10: the inline maths' proof (fastmath.prove raises, stopping the derivation, if it fails)
    files["PROOFS.md"] = (report.proofs_markdown(obligations, spec.description) + fastmath.proof_markdown(fastmath.prove())
                          + fastmath_atan2.proof_markdown(fastmath_atan2.prove()))
    files["spec.json"] = manifest.manifest(spec, ctx, fn_specs, c_reg, obligations)
    return files


def write(spec_path, out_dir):
    """Write into a fresh temporary folder beside out_dir, then swap it into place. A sub-folder of
    out_dir with its own spec.json (another spec's derivation, generated/bluerov2/) is kept."""
    from .freshness import nested_derivations

    files = artifacts(spec_path)
    out = Path(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-", dir=out.parent))
    try:
        for rel, text in sorted(files.items()):
            path = tmp / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
        old = None
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
            os.replace(out, old / out.name)
        os.replace(tmp, out)
        if old is not None:       # another spec's derivation inside the old folder: move it over
            for nested in nested_derivations(old / out.name):
                keep = out / nested.relative_to(old / out.name)
                if not keep.exists():
                    keep.parent.mkdir(parents=True, exist_ok=True)
                    os.replace(nested, keep)
        if old is not None:
            shutil.rmtree(old)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
    return sorted(files)


def main(argv=None):
    _pin_hash_seed()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", required=True, help="the spec file (a Python file that defines SPEC)")
    ap.add_argument("--out", required=True, help="folder to write (replaced as a whole)")
    args = ap.parse_args(argv)
    try:
        import mpmath  # noqa: F401
        import sympy  # noqa: F401
    except ModuleNotFoundError:
        print(f"derive: {INSTALL_HINT}", file=sys.stderr)
        return 2
    from .spec import SpecError
    try:
        written = write(args.spec, args.out)
    except SpecError as exc:
        print(f"derive: error: {exc}", file=sys.stderr)
        print(f"derive: nothing written to {args.out}", file=sys.stderr)
        return 2
    for rel in written:
        print(f"wrote {Path(args.out) / rel}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
