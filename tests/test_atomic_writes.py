"""Writes are atomic: a run killed (SIGKILL) at any moment leaves, for every file, the previous
complete version or the new complete version, never a torn CSV, JSON, PNG or Markdown file."""
import json
import os
import random
import signal
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

from auvpolar import atomic

ROOT = Path(__file__).resolve().parents[1]


def test_write_replaces_and_keeps_permissions(tmp_path):
    path = tmp_path / "a.txt"
    atomic.write_text(path, "one\n")
    atomic.write_text(path, "two\n")
    assert path.read_text() == "two\n" and sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]
    mask = os.umask(0o022)
    try:
        atomic.write_bytes(tmp_path / "b.bin", b"\x00\x01")
    finally:
        os.umask(mask)
    assert (tmp_path / "b.bin").stat().st_mode & 0o777 == 0o644       # as open() would create it


def test_an_error_while_writing_keeps_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "a.csv"
    atomic.write_text(path, "t,x\n0,1\n")
    with pytest.raises(RuntimeError):
        with atomic.open_for_write(path) as fh:
            fh.write("t,x\n0,")
            raise RuntimeError("the writer failed half-way")
    assert path.read_text() == "t,x\n0,1\n" and sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]


def test_stale_temporaries_are_removed_and_nothing_else(tmp_path):
    (tmp_path / ".a.csv.x1y2z3.auvpolar-tmp").write_text("t,")
    (tmp_path / ".hidden").write_text("mine")
    (tmp_path / "a.csv").write_text("t\n")
    atomic.remove_stale_temps(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [".hidden", "a.csv"]


def png_complete(data):
    """Every chunk of a PNG with a correct CRC, ending with IEND: a torn file fails this."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        return False
    i = 8
    while i + 8 <= len(data):
        (length,), kind = struct.unpack(">I", data[i:i + 4]), data[i + 4:i + 8]
        body = data[i + 8:i + 8 + length]
        crc = data[i + 8 + length:i + 12 + length]
        if len(body) != length or len(crc) != 4 or zlib.crc32(kind + body) != struct.unpack(">I", crc)[0]:
            return False
        i += 12 + length
        if kind == b"IEND":
            return i == len(data)
    return False


def parses_completely(path):
    data = path.read_bytes()
    if path.suffix == ".png":
        return png_complete(data)
    if path.suffix == ".json":
        def refuse(name):
            raise ValueError(name)
        json.loads(data, parse_constant=refuse)
        return True
    if path.suffix == ".csv":
        lines = data.decode().splitlines()
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        return data.endswith(b"\n") and table.shape == (len(lines) - 1, len(lines[0].split(",")))
    if path.suffix == ".md":
        return data.endswith(b"\n") and b"## Proof obligations" in data
    if path.suffix == ".html":
        return data.endswith(b"</body></html>\n") and b'id="verdicts"' in data
    raise AssertionError(f"unexpected file {path.name}")


# Two runs into one folder: switching between them also removes the other's files.
CONFIGS = {"A": ["--law", "paper,cartesian", "--t-final", "2"], "B": ["--law", "paper", "--t-final", "3"]}
KILLS = 20


def _command(cfg, out):
    return [sys.executable, "-m", "auvpolar", "simulate", *CONFIGS[cfg], "--no-progress", "--out", str(out)]


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir() if not atomic.is_temp(p.name)}


@pytest.mark.slow
def test_sigkill_at_random_moments_never_leaves_a_torn_file(tmp_path):
    out = tmp_path / "o"
    refs, seconds = {}, {}
    for cfg in CONFIGS:              # the complete files of each run, made in the same folder (same argv)
        start = time.monotonic()
        subprocess.run(_command(cfg, out), check=True, capture_output=True, cwd=ROOT)
        seconds[cfg] = time.monotonic() - start
        refs[cfg] = _snapshot(out)
    assert set(refs["A"]) - set(refs["B"]) >= {"trajectory_paper.csv", "summary_cartesian.json"}
    rng = random.Random(8)
    for i in range(KILLS):
        cfg = rng.choice(sorted(CONFIGS))
        proc = subprocess.Popen(_command(cfg, out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
        time.sleep(rng.uniform(0.3, 1.05) * seconds[cfg])   # the first part is imports: no file is written there
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        for name, data in _snapshot(out).items():
            assert parses_completely(out / name), f"kill {i} ({cfg}): {name} is torn"
            if name != "manifest.json":
                assert any(data == r.get(name) for r in refs.values()), f"kill {i} ({cfg}): {name} is no run's"
    subprocess.run(_command("B", out), check=True, capture_output=True, cwd=ROOT)
    assert _snapshot(out) == refs["B"]                  # the next complete run leaves exactly its own files
    assert sorted(p.name for p in out.iterdir()) == sorted(refs["B"])
