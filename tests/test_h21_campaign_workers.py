"""What the workers run, and the scheduler they run under: real `dask scheduler` / `dask worker`
processes on localhost and real LocalClusters.
- a relative --generated is the client's folder, not whatever a worker's directory holds under that name;
- a worker whose generated folder is another derivation fails its chunk, naming both spec.json digests;
- a scheduler without workers is reported within --worker-timeout, naming its address;
- --scheduler '' and tls://... are refused before any work; a killed scheduler gives one message, no
  distributed traceback; Ctrl-C while the LocalCluster starts exits 130 with nothing left running."""
import os
import shutil
import signal
import subprocess
import time

import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from campaign_util import direct, rows, same, unique_keys
from h21_campaign_util import (
    WAIT,
    argv,
    cfg,
    children,
    group_gone,
    scheduler,
    spawn,
    stop,
    wait_for,
    wait_for_workers,
    worker,
)

from auvpolar import paths
from auvpolar.campaign import engine, store

GENERATED = paths.bundled("generated")
OTHER = GENERATED / "bluerov2"           # another derivation, with the same law names


@pytest.fixture
def no_workers():
    address, proc = scheduler()
    try:
        yield address
    finally:
        stop(proc)


def test_a_relative_generated_is_the_clients_folder_on_every_worker(no_workers, tmp_path):
    """The worker runs in a directory whose generated/ is the BlueROV2's derivation: it must still run
    the client's generated/ (the Section 4 vehicle), so the rows are those computed here."""
    if not (OTHER / "spec.json").is_file():
        pytest.skip("needs generated/bluerov2 (make derive)")
    wdir = tmp_path / "worker"
    wdir.mkdir()
    (wdir / "generated").symlink_to(OTHER)
    w = worker(no_workers, cwd=wdir)
    out = tmp_path / "c"
    try:
        wait_for_workers(no_workers, 1)
        run = subprocess.run(argv(out, "--scheduler", no_workers, "--generated", "generated"), capture_output=True,
                             text=True, timeout=WAIT * 2, cwd=GENERATED.parent)
    finally:
        stop(w)
    assert run.returncode == 0, run.stderr
    got = rows(out)
    assert unique_keys(got) and same(got, direct(cfg()))


def test_a_worker_on_another_derivation_fails_the_chunk_naming_both_digests(tmp_path):
    """The client configured the campaign on generated/ (cfg.generated: its spec.json's sha256); the
    workers are handed a folder whose spec.json differs (a re-derivation since, say)."""
    other = tmp_path / "generated"
    shutil.copytree(GENERATED, other, ignore=shutil.ignore_patterns("bluerov2"))
    (other / "spec.json").write_text((other / "spec.json").read_text() + "\n")
    c = cfg()
    from auvpolar.campaign import config
    theirs = config.spec_digest(other)
    assert theirs != c.generated
    out = tmp_path / "c"
    store.create(out, c)
    client = engine.connect(None, 1)
    try:
        with pytest.raises(Exception) as err:
            engine.run(client, c, out, other, progress=False)
    finally:
        engine.close(client)
    assert c.generated[:16] in str(err.value) and theirs[:16] in str(err.value), str(err.value)
    assert not store.finished(out)


def test_a_scheduler_without_workers_is_reported_within_the_timeout(no_workers, tmp_path):
    out = tmp_path / "c"
    t0 = time.monotonic()
    run = subprocess.run(argv(out, "--scheduler", no_workers, "--worker-timeout", "2"), capture_output=True,
                         text=True, timeout=WAIT)
    assert run.returncode == 2, run.stderr
    assert "no worker" in run.stderr and no_workers in run.stderr and "--worker-timeout" in run.stderr, run.stderr
    assert "Traceback" not in run.stderr
    assert time.monotonic() - t0 < WAIT
    assert not out.exists()                                  # nothing written


@pytest.mark.parametrize("address,word", [("", "empty"), ("tls://127.0.0.1:8786", "tls://"),
                                          ("tcp://127.0.0.1", "HOST:PORT")])
def test_a_bad_scheduler_address_is_refused_before_any_work(tmp_path, address, word):
    out = tmp_path / "c"
    run = subprocess.run(argv(out, "--scheduler", address), capture_output=True, text=True, timeout=WAIT)
    assert run.returncode == 2, run.stderr
    assert "--scheduler" in run.stderr and word in run.stderr and "tcp://HOST:PORT" in run.stderr, run.stderr
    assert "workers" not in run.stderr                       # no cluster started (its line names the workers)
    assert not out.exists()


def test_a_killed_scheduler_gives_one_message_and_no_traceback(tmp_path):
    address, sched = scheduler()
    w = worker(address)
    out = tmp_path / "c"
    client = None
    try:
        wait_for_workers(address, 1)
        client = spawn(argv(out, "--scheduler", address, samples=400))
        wait_for(lambda: len(store.finished(out)) >= 2 if (out / store.MANIFEST).exists() else client.poll()
                 is not None, "the first chunks")
        os.killpg(sched.pid, signal.SIGKILL)
        _, stderr = client.communicate(timeout=WAIT)
    finally:
        if client is not None:
            stop(client)
        stop(w)
        stop(sched)
    assert client.returncode == 2, stderr
    assert "Traceback" not in stderr and "distributed" not in stderr, stderr
    errors = [ln for ln in stderr.splitlines() if "error" in ln.lower()]
    assert len(errors) == 1 and "--scheduler" in errors[0] and address in errors[0] and "--resume" in errors[0], stderr


def test_a_campaign_that_inherited_sigint_ignored_is_not_interrupted_while_its_cluster_starts(tmp_path):
    """nohup or `&` from a script hands the campaign SIGINT ignored: a SIGINT to its group while the
    LocalCluster starts (0.3 s after its worker is spawned) is ignored as it is later on, and the
    campaign ends with all its rows."""
    out = tmp_path / "c"
    client = spawn(argv(out, "--workers", "1"), sigint_ignored=True)
    try:
        wait_for(lambda: any("spawn_main" in c for c in children(client.pid)) or client.poll() is not None,
                 "the LocalCluster's first worker process", wait=WAIT)
        time.sleep(0.3)
        os.killpg(client.pid, signal.SIGINT)
        _, stderr = client.communicate(timeout=WAIT)
    finally:
        stop(client, signal.SIGKILL)
    assert client.returncode == 0, stderr
    assert sum(store.finished(out).values()) == 8 and "interrupted" not in stderr


@pytest.mark.parametrize("delay", [0.3, 0.8])
def test_ctrl_c_while_the_local_cluster_starts_exits_130_cleanly(tmp_path, delay):
    """SIGINT to the whole group (as a terminal's Ctrl-C) `delay` s after the first worker process is
    spawned (still importing: the cluster is starting)."""
    out = tmp_path / "c"
    client = spawn(argv(out, "--workers", "1"))
    try:
        def spawned():
            return any("spawn_main" in c for c in children(client.pid)) or client.poll() is not None
        wait_for(spawned, "the LocalCluster's first worker process", wait=WAIT)
        time.sleep(delay)
        os.killpg(client.pid, signal.SIGINT)
        _, stderr = client.communicate(timeout=WAIT)
    finally:
        stop(client, signal.SIGKILL)
    assert client.returncode == 130, stderr
    assert "Traceback" not in stderr and "AssertionError" not in stderr, stderr
    assert "interrupted" in stderr
    wait_for(lambda: group_gone(client.pid), "the LocalCluster's processes to end", wait=30)
