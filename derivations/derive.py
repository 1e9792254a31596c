"""`make derive`: derive a spec, check every claim, and write its artifacts.

    python -m derivations.derive --spec specs/yang.py --out generated

Writes proofs.json, PROOFS.md, spec.json (the manifest), casadi/ and c/ (the C library rendered
from derivations/c/templates/). A spec that cannot be used exits 2 with a message naming the law
or field, and nothing is written: the files go to a temporary folder renamed into place at the end.
--out must be new, empty or a folder derive wrote (check_out); anything else is refused, untouched.
Each stage, law and obligation is reported on stderr as it starts (--no-progress: none), and
--timeout SECONDS ends derive with exit 2 naming the step it was in, before anything is written.
The hash seed is pinned (the process re-executes itself with PYTHONHASHSEED=0) so SymPy's set
iteration, and with it the printed and generated order, is the same on every run.
"""
import argparse
import importlib
import json
import math
import os
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

INSTALL_HINT = "pip install 'auvpolar[derive]'"
# what derive imports beyond the runtime's own needs (pyproject's derive extra): module -> package
NEEDS = {"sympy": "sympy", "mpmath": "mpmath", "jinja2": "jinja2", "z3": "z3-solver"}


def _pin_hash_seed():
    if os.environ.get("PYTHONHASHSEED") != "0":
        env = dict(os.environ, PYTHONHASHSEED="0")
        os.execve(sys.executable, [sys.executable, "-m", "derivations.derive", *sys.argv[1:]], env)


class Progress:
    """Which step derive is in: each step is reported on stderr (unless quiet) with the seconds
    since the start, and a --timeout ends derive with exit 2 naming the step. The budget covers
    the derivation; once writing starts (finish()) it no longer applies, so the swap into place
    is never cut in half."""

    def __init__(self, label, out, quiet=False, timeout=None, prog="derive"):
        self.label, self.out, self.quiet, self.timeout, self.prog = label, out, quiet, timeout, prog
        self.start, self.current = time.monotonic(), "starting"
        self._lock, self._finished = threading.Lock(), False
        self._timer = None
        if timeout is not None:
            # a thread, not a signal: z3 and CasADi hold the interpreter inside C for long stretches
            self._timer = threading.Timer(timeout, self._expire)
            self._timer.daemon = True
            self._timer.start()

    def __call__(self, text):
        if text == self.current:
            return
        self.current = text
        if not self.quiet:
            print(f"derive {self.label}: {time.monotonic() - self.start:6.1f} s  {text}", file=sys.stderr, flush=True)

    def _expire(self):
        with self._lock:
            if self._finished:
                return
            print(f"{self.prog}: error: --timeout {self.timeout:g} s reached while {self.current} (after "
                  f"{time.monotonic() - self.start:.1f} s); nothing written to {self.out}", file=sys.stderr, flush=True)
            os._exit(2)      # nothing is on disk yet: the files are written only after finish()

    def finish(self):
        with self._lock:
            self._finished = True
            if self._timer is not None:
                self._timer.cancel()


def _quiet(text):
    pass


def artifacts(spec_path, progress=_quiet):
    """{relative path: text or bytes} of everything derive writes for the spec; progress(step)
    is told each stage and obligation as it starts."""
    from . import casadi_functions, manifest, pipeline, report, truth, validate
    from .c import api as c_api
    from .c import fastmath, fastmath_atan2, render
    from .spec import load_spec

    progress("loading the spec")
    spec = load_spec(spec_path)
    progress("validating the spec")
    ctx = pipeline.context(spec, progress)          # validates: a SpecError stops here
    validate.check_defaults(spec, ctx.defaults_params, ctx.defaults_gains)
    obligations = pipeline.build(spec)
    progress("CasADi functions")
    fn_specs = casadi_functions.build(spec, ctx.laws) + truth.functions(spec, ctx.laws)
    progress("C library")
    c_reg = c_api.registry(spec)
    files = {}
    files.update(render.casadi_files(fn_specs, spec.path))
    files.update(render.c_files(spec, ctx, fn_specs, c_reg))
    progress("proofs.json and PROOFS.md (with the inline maths' proofs)")
    files["proofs.json"] = report.proofs_json(obligations, inline_maths=fastmath.proof_record(),
                                              spec_path=spec.path, sources=[fastmath.__file__])
    # issue 10: the inline maths' proof (fastmath.prove raises, stopping the derivation, if it fails)
    files["PROOFS.md"] = (report.proofs_markdown(obligations, spec.description, spec.path,
                                                 [fastmath.__file__, fastmath_atan2.__file__])
                          + fastmath.proof_markdown(fastmath.prove())
                          + fastmath_atan2.proof_markdown(fastmath_atan2.prove()))
    progress("spec.json")
    files["spec.json"] = manifest.manifest(spec, ctx, fn_specs, c_reg, obligations)
    return files


class OutError(Exception):
    """An --out that derive will not replace; the message names it and says why."""


def _derives_own(folder):
    """Whether `folder` holds a manifest derive wrote: spec.json with derive's generator marker."""
    from .report import GENERATOR
    try:
        return json.loads((folder / "spec.json").read_text()).get("generator") == GENERATOR
    except (OSError, ValueError, AttributeError):
        return False


def check_out(out_dir):
    """Refuse an --out that derive would not be replacing its own work in: an existing file, a
    link, the current folder or one of its parents, or a folder that is neither empty nor one
    derive wrote (its spec.json carries derive's marker). Nothing is touched."""
    out = Path(out_dir)
    where = f"--out {out_dir}"
    if out.is_symlink():
        raise OutError(f"{where}: is a symbolic link; name the folder itself")
    if not out.exists():
        return
    if not out.is_dir():
        raise OutError(f"{where}: is a file, not a folder; derive writes a folder (name a new one)")
    here = Path.cwd().resolve()
    if out.resolve() == here or out.resolve() in here.parents:
        raise OutError(f"{where}: is the current folder (or holds it), which derive cannot replace; "
                       "name a sub-folder, e.g. --out generated")
    if any(out.iterdir()) and not _derives_own(out):
        raise OutError(f"{where}: exists and is not a folder derive wrote (no spec.json with derive's marker), "
                       "so derive will not replace it; name a new or empty folder")


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


# renameat2(2)'s flag: swap two existing paths in one step
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a, b):
    """Swap the folders a and b in one atomic step (Linux's renameat2 with RENAME_EXCHANGE), so a
    reader of b sees the old folder or the new one, never none. False where the system has no such
    call (another OS, an old kernel, a file system without it): the caller falls back to two renames."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes
    import errno
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except AttributeError:          # a C library without the wrapper (glibc < 2.28)
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), f"{a} <-> {b}")


def _keep_nested(old, out, nested_derivations):
    """Move another spec's derivation inside the replaced folder (generated/bluerov2/) into the new one."""
    for nested in nested_derivations(old):
        keep = out / nested.relative_to(old)
        if not keep.exists():
            keep.parent.mkdir(parents=True, exist_ok=True)
            os.replace(nested, keep)


def write(spec_path, out_dir, progress=None):
    """Write into a fresh temporary folder beside out_dir, then swap it into place (check_out says
    which out_dir it replaces). A sub-folder of out_dir with its own spec.json (another spec's
    derivation, generated/bluerov2/) is kept. progress: a Progress (steps, budget), or None."""
    from .freshness import nested_derivations

    check_out(out_dir)
    files = artifacts(spec_path, progress or _quiet)
    out = Path(out_dir)
    check_out(out_dir)          # again: the derivation took a while
    if progress is not None:
        progress.finish()       # the budget ends here: a swap is not cut in half
        progress(f"writing {out_dir}")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-", dir=out.parent))
    os.chmod(tmp, 0o777 & ~_umask())     # mkdtemp's 0700 would stay on the folder renamed into place
    old = None
    try:
        for rel, text in sorted(files.items()):
            path = tmp / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
        if out.exists() and _exchange(tmp, out):
            old = tmp                # the exchange left the previous folder under tmp's name
            _keep_nested(old, out, nested_derivations)
        elif out.exists():           # no exchange here: two renames, the old folder put back on failure
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
            os.replace(out, old / out.name)
            try:
                os.replace(tmp, out)
            except OSError:
                os.replace(old / out.name, out)
                raise
            _keep_nested(old / out.name, out, nested_derivations)
        else:
            os.replace(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
        if old is not None and old.exists():
            shutil.rmtree(old)
    return sorted(files)


def main(argv=None):
    _pin_hash_seed()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", required=True, help="the spec file (a Python file that defines SPEC)")
    ap.add_argument("--out", required=True,
                    help="folder to write: a new or empty one, or one derive wrote before (replaced as a whole)")
    ap.add_argument("--timeout", metavar="SECONDS",
                    help="end derive (exit 2, nothing written) if it has not finished deriving after SECONDS")
    ap.add_argument("--no-progress", action="store_true", help="do not report each stage and obligation on stderr")
    # the name errors go under: `auvpolar derive` runs this in a child and passes its own
    ap.add_argument("--prog", default="derive", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    prog = args.prog
    timeout = None
    if args.timeout is not None:
        try:
            timeout = float(args.timeout)
        except ValueError:
            timeout = math.nan
        if not (math.isfinite(timeout) and timeout > 0):
            print(f"{prog}: error: --timeout: must be a finite number of seconds > 0, got {args.timeout!r}",
                  file=sys.stderr)
            return 2
    progress = Progress(args.spec, args.out, quiet=args.no_progress, timeout=timeout, prog=prog)
    progress("checking what derive needs")
    missing = []
    for module, package in NEEDS.items():
        try:
            importlib.import_module(module)
        except ImportError:       # absent, or present but broken: either way derive cannot run
            missing.append(f"{module} ({package})")
    if missing:
        print(f"{prog}: error: derive needs {', '.join(missing)}: {INSTALL_HINT}", file=sys.stderr)
        return 2
    from .spec import SpecError
    try:
        written = write(args.spec, args.out, progress)
    except OutError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except SpecError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        print(f"{prog}: nothing written to {args.out}", file=sys.stderr)
        return 2
    finally:
        progress.finish()     # a refusal is the answer: the budget no longer runs
    for rel in written:
        print(f"wrote {Path(args.out) / rel}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
