"""The output folder and its manifest: what each command wrote there, and with which settings.

    out = manifest.prepare("out")                # create, probe-write, read the manifest: before any work
    manifest.begin(out, "simulate", planned)     # before writing: the manifest covers old and new files
    ... write the files (atomic.*) ...
    manifest.finish(out, "simulate", entry)      # remove the old files not written again, record the entry

The rule. `manifest.json` holds one entry per command, "simulate", "sweep" and "certify" (the figure
of make certify, src/auvpolar/certified.py), so `make run`'s sweep and simulate and `make certify`
share a folder and make one report. A new run of a command replaces that
command's entry: the files its previous run wrote and this one does not (a law no longer run, figures
after --no-plots, a sweep of another key) are removed. Files no entry lists are never removed and never
read: REPORT.md is built from the manifest alone. While a run is writing, its entry lists the old and
the new files (complete: false), so a run killed half-way is cleaned up by the next one.
"""
import contextlib
import json
import os
import tempfile
from pathlib import Path

from . import atomic

NAME = "manifest.json"
FORMAT = "auvpolar-manifest"
VERSION = 1
COMMANDS = ("simulate", "sweep", "certify")


class OutputError(ValueError):
    """A bad output folder or manifest: `key` is "out", the message names the folder."""

    def __init__(self, message):
        super().__init__(f"out: {message}")
        self.key = "out"


def _safe(name):
    """A plain file name inside the folder (a manifest is read from disk: never follow a path out)."""
    return (isinstance(name, str) and name and name == Path(name).name and not name.startswith(".")
            and name != NAME)


def read(out):
    """The entries of out/manifest.json ({} when there is none); OutputError when it is not ours."""
    path = Path(out) / NAME
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return {}
    except (OSError, UnicodeDecodeError) as exc:
        raise OutputError(f"cannot read {path}: {exc}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError:
        data = None
    entries = data.get("entries") if isinstance(data, dict) and data.get("format") == FORMAT else None
    if (not isinstance(entries, dict) or data.get("version") != VERSION
            or any(c not in COMMANDS or not isinstance(e, dict) or not isinstance(e.get("files"), list)
                   or not all(_safe(f) for f in e["files"]) for c, e in entries.items())):
        raise OutputError(f"{path} is not a manifest this version of auvpolar wrote: remove it (and the files "
                          f"of that run) or choose another --out")
    return entries


def prepare(out):
    """Create the folder, prove a file can be written in it, read its manifest: all before any work."""
    out = Path(out)
    try:
        if out.exists() and not out.is_dir():
            raise OutputError(f"{out} exists and is not a folder")
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=out, prefix=".probe.", suffix=atomic.TMP_SUFFIX)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(f"cannot write in the output folder {out}: {exc.strerror or exc}") from None
    read(out)
    atomic.remove_stale_temps(out)
    return out


def _write(out, entries):
    doc = {"format": FORMAT, "version": VERSION, "entries": {c: entries[c] for c in COMMANDS if c in entries}}
    atomic.write_text(Path(out) / NAME, json.dumps(doc, indent=2, allow_nan=False) + "\n")


def begin(out, command, planned):
    """Record, before anything is written, that `command` may leave its old files and `planned`."""
    entries = read(out)
    old = entries.get(command, {}).get("files", [])
    files = list(dict.fromkeys([*old, *planned]))
    entries[command] = {**entries.get(command, {}), "complete": False, "files": files}
    _write(out, entries)


def complete(out):
    """The entries of out/manifest.json whose run finished (what a report may be drawn from)."""
    return {c: e for c, e in read(out).items() if e.get("complete")}


def finish(out, command, entry):
    """Remove the files of `command`'s earlier run that `entry["files"]` does not list, then record entry."""
    out = Path(out)
    entries = read(out)
    keep = set(entry["files"])
    for other, e in entries.items():
        if other != command:
            keep.update(e["files"])
    for name in entries.get(command, {}).get("files", []):
        if name not in keep:
            with contextlib.suppress(FileNotFoundError):
                (out / name).unlink()
    entries[command] = {**entry, "complete": True}
    _write(out, entries)


def discard_if_empty(out):
    """Remove a folder prepare() created when the command then stops before writing into it."""
    with contextlib.suppress(OSError):
        Path(out).rmdir()
