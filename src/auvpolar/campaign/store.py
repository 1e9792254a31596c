"""The output folder of a campaign.

    DIR/campaign.json            the configuration, versions, seed, spec hash (config.Config.record)
    DIR/chunks/NAME.parquet      one file per finished chunk, written atomically
    DIR/finished.jsonl           the manifest: one line per finished chunk (its rows and the file's
                                 sha256), appended after its file
    DIR/campaign.lock            the PID of the run that holds the folder (an flock while it runs)

A chunk is finished when its line is in the manifest and its file exists. A client killed between
the file's rename and the line's append leaves a file without a line: that chunk runs again and its
file is replaced whole, so no row is ever lost or duplicated. A torn last line is ignored. On
--resume, verify() checks each finished chunk's file against its line (size, sha256, rows), so a
truncated, emptied or swapped file is run again rather than trusted.

One run at a time per folder: lock() takes an exclusive flock on DIR/campaign.lock before any work
and holds it to the end. The kernel drops an flock when its process dies, so a lock file left by a
killed run is seen as stale (free, with a PID in it) and taken over.
"""
import errno
import fcntl
import hashlib
import json
import os
from collections import defaultdict
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from .. import atomic
from . import config
from .layout import CHUNKS, LOCK, MANIFEST, RECORD, chunk_group


class FolderError(ValueError):
    """--out cannot hold this campaign: the message says why."""

    def __init__(self, message):
        super().__init__(f"--out: {message}")


class FolderInUse(FolderError):
    """Another run holds the folder's lock."""


class Lock:
    """The exclusive lock of a campaign folder (lock()): release() ends it and, when this run made the
    folder and left nothing else in it, removes the folder too."""

    def __init__(self, out, fd, made_folder, stale_pid):
        self.out, self.fd, self.made_folder, self.stale_pid = out, fd, made_folder, stale_pid

    def release(self):
        if self.fd is None:
            return
        try:
            os.unlink(self.out / LOCK)           # unlinked while held: a waiter re-checks the inode (lock())
        except FileNotFoundError:
            pass
        os.close(self.fd)
        self.fd = None
        if self.made_folder:
            try:
                self.out.rmdir()                 # only when empty: nothing else was written
            except OSError:
                pass


def _read_pid(fd):
    try:
        text = os.pread(fd, 64, 0).decode("ascii", "replace").strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def lock(out):
    """Create the folder if need be and take its exclusive lock, before any work; FolderError when the
    folder cannot be written (a read-only mount, a file in the way), FolderInUse naming the PID of the
    run that holds it. The returned Lock's stale_pid is the PID of a dead run whose lock was taken over."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise FolderError(f"{out} exists and is not a folder")
    made_folder = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        while True:
            fd = os.open(out / LOCK, os.O_RDWR | os.O_CREAT, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                pid = _read_pid(fd)
                os.close(fd)
                raise FolderInUse(f"{out} is in use by PID {pid if pid is not None else '(not yet recorded)'}, "
                                  f"another campaign on this folder: wait for it to end, or choose another folder"
                                  ) from None
            try:
                same = os.fstat(fd).st_ino == os.stat(out / LOCK).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)                        # its holder unlinked it on release: lock the new file
        stale = _read_pid(fd)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        os.fsync(fd)
    except FolderError:
        if made_folder:
            _remove_if_empty(out)
        raise
    except OSError as exc:
        if made_folder:
            _remove_if_empty(out)
        reason = exc.strerror or str(exc)
        hint = " (a read-only file system)" if exc.errno == errno.EROFS else ""
        raise FolderError(f"cannot write {out}: {reason}{hint}; choose a writable folder") from None
    return Lock(out, fd, made_folder, stale if stale != os.getpid() else None)


def _remove_if_empty(out):
    try:
        out.rmdir()
    except OSError:
        pass


def read_record(out):
    path = Path(out) / RECORD
    try:
        rec = json.loads(path.read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        raise FolderError(f"{path} is not a readable campaign record: {exc}") from None
    if not isinstance(rec, dict) or not isinstance(rec.get("campaign"), dict):
        got = type(rec).__name__ if not isinstance(rec, dict) else f'"campaign" is {type(rec.get("campaign")).__name__}'
        raise FolderError(f"{path} is not a campaign record: expected a JSON object whose \"campaign\" is an "
                          f"object, got {got}")
    return rec


def _differences(old, new):
    """The configuration fields that differ; not the scenario file's name (config.Config.identity)."""
    a, b = old["campaign"], new["campaign"]
    return sorted(k for k in set(a) | set(b) if k != "source" and a.get(k) != b.get(k))


def check(out, cfg, resume):
    """Whether `out` can take this campaign; 'new' or 'resume'. Reads only: nothing is written."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise FolderError(f"{out} exists and is not a folder")
    if not out.exists() or not any(p.name != LOCK for p in out.iterdir()):
        return "new"
    old = read_record(out)
    if old is None:
        raise FolderError(f"{out} is not empty and holds no campaign ({RECORD}): choose an empty or new folder")
    new = json.loads(json.dumps(cfg.record()))        # tuples as the file holds them: lists
    diff = _differences(old, new)
    if diff:
        raise FolderError(f"{out} holds a different campaign (spec hash {old.get('spec_hash', '?')[:12]}, this one "
                          f"{new['spec_hash'][:12]}; they differ in {', '.join(diff)}): choose another folder")
    if not resume:
        raise FolderError(f"{out} already holds this campaign: pass --resume to continue it, or choose another folder")
    return "resume"


def create(out, cfg):
    """Make the folder and write campaign.json (the campaign's first file)."""
    out = Path(out)
    (out / CHUNKS).mkdir(parents=True, exist_ok=True)
    atomic.remove_stale_temps(out / CHUNKS)
    atomic.write_text(out / RECORD, json.dumps(cfg.record(), indent=2, allow_nan=False) + "\n")


def chunk_path(out, name):
    return Path(out) / CHUNKS / f"{name}.parquet"


def _manifest(out):
    """{chunk name: its last manifest line} (a chunk run again has a later line)."""
    entries = {}
    try:
        lines = (Path(out) / MANIFEST).read_text().splitlines()
    except FileNotFoundError:
        return entries
    for line in lines:
        try:
            entry = json.loads(line)
            entry["rows"] = int(entry["rows"])
            entries[str(entry["chunk"])] = entry
        except (ValueError, KeyError, TypeError):
            continue                        # a line torn by a kill mid-append
    return entries


def finished(out):
    """{chunk name: rows} of the chunks finished before (manifest line and file both present)."""
    return {name: e["rows"] for name, e in _manifest(out).items() if chunk_path(out, name).is_file()}


def _sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _fault(path, entry):
    """Why a finished chunk's file does not match its manifest line, or None."""
    size = path.stat().st_size
    if size == 0:
        return "its file is empty (0 bytes)"
    if "sha256" in entry:
        if "bytes" in entry and size != entry["bytes"]:
            return f"its file holds {size} bytes, the manifest says {entry['bytes']} (truncated or replaced)"
        if _sha256(path) != entry["sha256"]:
            return "its file's sha256 differs from the manifest's (replaced by another file)"
    try:
        rows = pq.read_metadata(path).num_rows
    except (OSError, pa.ArrowException) as exc:
        return f"its file is not readable Parquet ({exc})"
    if rows != entry["rows"]:
        return f"its file holds {rows} rows, the manifest says {entry['rows']}"
    return None


def verify(out):
    """Check every finished chunk's file against its manifest line; remove each bad file (its chunk then
    runs again) and return [(chunk name, why)] of those removed."""
    bad = []
    for name, entry in _manifest(out).items():
        path = chunk_path(out, name)
        if not path.is_file():
            continue
        why = _fault(path, entry)
        if why is not None:
            path.unlink()
            bad.append((name, why))
    return bad


def write_chunk(out, name, table):
    """The chunk's Parquet file (atomically), then its manifest line with its rows, size and sha256."""
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    data = sink.getvalue().to_pybytes()
    atomic.write_bytes(chunk_path(out, name), data)
    line = {"chunk": name, "rows": table.num_rows, "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    fd = os.open(Path(out) / MANIFEST, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    try:
        # a newline first: a line torn by an earlier kill stays on its own line
        os.write(fd, ("\n" + json.dumps(line) + "\n").encode())
        os.fsync(fd)
    finally:
        os.close(fd)


def dataset(out, names=None):
    """The finished chunks as one pyarrow dataset (read lazily, column by column)."""
    names = sorted(finished(out)) if names is None else names
    return ds.dataset([str(chunk_path(out, n)) for n in names], format="parquet")


def load_config(out):
    rec = read_record(out)
    if rec is None:
        raise FolderError(f"{out} holds no campaign ({RECORD})")
    try:
        return config.from_record(rec)
    except ValueError as exc:
        raise FolderError(f"{Path(out) / RECORD}: {exc}") from None


def groups(out):
    """{(law, condition): [finished chunk names, sorted]}, from the names alone (no file read)."""
    found = defaultdict(list)
    for name in sorted(finished(out)):
        found[chunk_group(name)].append(name)
    return dict(found)


def group_chunks(out, names, columns):
    """Each of the chunks `names` as {column: numpy array}, one file read at a time. A string column
    (status) comes as an object array whose rows share one str per distinct value (8 bytes a row)."""
    for name in names:
        # ParquetFile.read, not read_table: no dataset discovery per file (half the time per chunk)
        with pq.ParquetFile(chunk_path(out, name)) as f:
            t = f.read(columns=list(columns), use_threads=False)
        yield {n: _numpy(t.column(n)) for n in columns}


def values(out, names, column, where=None):
    """One column over the chunks `names` (where: only the rows whose boolean column `where` is true),
    concatenated: what a median needs, 8 bytes per row of one column of one group."""
    parts = [c[column] if where is None else c[column][c[where].astype(bool)]
             for c in group_chunks(out, names, [column] if where is None else [column, where])]
    return np.concatenate(parts) if parts else np.empty(0)


def histogram(out, names, column, edges, where=None):
    """(counts in `edges` as numpy.histogram gives them, rows counted) of one column over the chunks
    `names` (where: only the rows whose boolean column `where` is true), summed chunk by chunk."""
    counts, rows = np.zeros(len(edges) - 1, dtype=np.int64), 0
    for c in group_chunks(out, names, [column] if where is None else [column, where]):
        rows += c[column].size
        counts += np.histogram(c[column] if where is None else c[column][c[where].astype(bool)], bins=edges)[0]
    return counts, rows


class GroupColumns(Mapping):
    """{(law, condition): {column: numpy array}} of a campaign folder, read when a group is looked up
    and not kept, so a caller that takes one group at a time holds one group's columns."""

    def __init__(self, out, names):
        self.out, self.names, self.chunks = out, list(names), groups(out)

    def __getitem__(self, key):
        if not self.chunks.get(key):
            raise KeyError(key)
        parts = list(group_chunks(self.out, self.chunks[key], self.names))
        return {n: np.concatenate([p[n] for p in parts]) for n in self.names}

    def __iter__(self):
        return iter(self.chunks)

    def __len__(self):
        return len(self.chunks)


def _numpy(column):
    if pa.types.is_string(column.type) or pa.types.is_large_string(column.type):
        coded = pc.dictionary_encode(column.combine_chunks())
        return np.asarray(coded.dictionary.to_pylist(), dtype=object)[coded.indices.to_numpy()]
    return column.to_numpy()


def columns_by_group(out, names):
    """Per (law, condition): {column: concatenated numpy array}, read lazily per group (GroupColumns)."""
    return GroupColumns(out, names)
