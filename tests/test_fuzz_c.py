"""Issue 8, "Fuzzing that stays": the libFuzzer target of tests/fuzz over every function of auvpolar.h.

Both builds (double and float) are compiled with clang under ASan + UBSan (float-cast-overflow
included, no recovery); the harness aborts on any violated property (its header lists them).
Here: the seed corpus (issue 8's inputs and ordinary Section 4 calls) replays clean, then each
build fuzzes for FUZZ_SECONDS from it. `make fuzz` runs the same for longer.
"""
import importlib.util
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import pytest
import toolchains

FUZZ = Path(__file__).parent / "fuzz"
SEEDS = FUZZ / "seeds"
BUILDS = ("double", "single")
FUZZ_SECONDS = 30     # per build; the two run side by side
TIMEOUT = 10          # libFuzzer's per-input watchdog, s: a correct library answers in milliseconds
REPLAY_SLOW = TIMEOUT / 4   # s: a timed-out unit replayed alone must finish within this (a 4x load margin)
ENV = {**os.environ, "UBSAN_OPTIONS": "print_stacktrace=1", "ASAN_OPTIONS": "detect_leaks=1"}


def _seeds_module():
    spec = importlib.util.spec_from_file_location("fuzz_seeds", FUZZ / "seeds.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def targets(tmp_path_factory):
    toolchains.require("clang")
    toolchains.require("libfuzzer")
    build = tmp_path_factory.mktemp("fuzz-build")
    proc = subprocess.run(["make", "-s", "-C", str(FUZZ), f"BUILD={build}", "all"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    # the harness compiles without a diagnostic (the library's own clang warnings are issue 8.12's)
    assert "fuzz_auvpolar.c" not in proc.stderr, proc.stderr
    return {b: build / f"fuzz_{b}" for b in BUILDS}


def test_seed_files_are_the_ones_seeds_py_writes(tmp_path):
    _seeds_module().main(tmp_path)
    written = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    committed = {p.name: p.read_bytes() for p in SEEDS.iterdir()}
    assert written == committed, "run `python tests/fuzz/seeds.py` and commit tests/fuzz/seeds/"


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("seed", sorted(p.name for p in SEEDS.iterdir()))
def test_seed_replays_clean(targets, build, seed, tmp_path):
    """Each of issue 8's inputs (and the ordinary calls) passes every property, and returns."""
    proc = subprocess.run([str(targets[build]), f"-timeout={TIMEOUT}", f"-artifact_prefix={tmp_path}/",
                           str(SEEDS / seed)],
                          capture_output=True, text=True, env=ENV, timeout=10 * TIMEOUT)
    report = [ln for ln in proc.stderr.splitlines() if re.search(r"PROPERTY|ERROR|runtime error|arguments:", ln)]
    assert proc.returncode == 0, f"{build} build, seed {seed}:\n" + "\n".join(report[:8])


def _replay_alone(target, unit, prefix):
    """The unit run by itself, with the same watchdog: (exit status, seconds); a run that outlives
    the watchdog ten times over counts as a timeout (exit None)."""
    start = time.monotonic()
    try:
        proc = subprocess.run([str(target), f"-timeout={TIMEOUT}", f"-artifact_prefix={prefix}", str(unit)],
                              capture_output=True, text=True, env=ENV, timeout=10 * TIMEOUT)
    except subprocess.TimeoutExpired:
        return None, time.monotonic() - start
    return proc.returncode, time.monotonic() - start


def test_fuzz_both_builds_for_a_bounded_time(targets, tmp_path):
    """FUZZ_SECONDS of libFuzzer per build, from the seeds, with no finding and no timeout.

    libFuzzer's watchdog counts wall-clock time, which a loaded CI machine stretches (the two builds
    and another test's processes share 2 cores). A unit it reports as a timeout is replayed once both
    builds have ended, by itself, with the same watchdog: it fails the test if it times out there or
    takes more than REPLAY_SLOW. Every finding's bytes are in the message (hex), so a CI log is
    enough to reproduce it (docs/testing.md)."""
    runs = {}
    for build in BUILDS:
        corpus = tmp_path / f"corpus-{build}"
        shutil.copytree(SEEDS, corpus)
        cmd = [str(targets[build]), str(corpus), f"-max_total_time={FUZZ_SECONDS}", f"-timeout={TIMEOUT}",
               "-max_len=1024", "-print_final_stats=1", f"-artifact_prefix={tmp_path}/{build}-"]
        runs[build] = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    start, finished = time.monotonic(), {}
    # every build ends before a timeout is replayed, so the replay runs alone
    for build, proc in runs.items():
        _, err = proc.communicate(timeout=FUZZ_SECONDS + 20 * TIMEOUT)
        execs = re.search(r"stat::number_of_executed_units:\s*(\d+)", err)
        print(f"{build}: {execs.group(1) if execs else '?'} executions, {time.monotonic() - start:.0f} s")
        finished[build] = (proc.returncode, err)
    failures = []
    for build, (returncode, err) in finished.items():
        if returncode == 0:
            continue
        units = sorted(tmp_path.glob(f"{build}-*"))
        if units and all(u.name.startswith(f"{build}-timeout-") for u in units):
            replays = {u: _replay_alone(targets[build], u, f"{tmp_path}/replay-{build}-") for u in units}
            for u, (rc, seconds) in replays.items():
                print(f"{build}: {u.name} timed out under load; alone it exits {rc} in {seconds:.2f} s")
            # alone, a correct library answers in milliseconds: a unit slower than REPLAY_SLOW is a finding
            if all(rc == 0 and seconds <= REPLAY_SLOW for rc, seconds in replays.values()):
                continue
        lines = [ln for ln in err.splitlines()
                 if re.search(r"PROPERTY|ERROR|runtime error|arguments:|Test unit", ln)]
        found = [f"{u.name}: {u.read_bytes().hex()}" for u in units]
        failures.append(f"{build} build (exit {returncode}):\n" + "\n".join(lines[:10] + found))
    assert not failures, "\n".join(failures)
