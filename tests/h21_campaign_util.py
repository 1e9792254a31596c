"""Helpers of the campaign process tests (tests/test_h21_campaign_*.py, test_campaign_cluster.py): a
small campaign's command line, run as a real process (its own session, so a test can signal the
whole group as a terminal would)."""
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from auvpolar.campaign import config

DASK = Path(sys.executable).parent / "dask"
WAIT = 90                          # s, the bound on any wait here (a loaded machine is slow, not stuck)
ARGS = dict(laws="paper", samples=8, chunk=2, vary=["e0=log:0.1:100", "theta0=uniform:-pi:pi"], seed=5,
            conditions="ideal", overrides=["t_final=5", "e_stop=0.05"])   # 4 of 8 arrive


def argv(out, *extra, laws=ARGS["laws"], samples=ARGS["samples"], chunk=ARGS["chunk"], seed=ARGS["seed"]):
    return [sys.executable, "-m", "auvpolar", "campaign", "--law", laws, "--samples", str(samples),
            *sum((["--vary", v] for v in ARGS["vary"]), []), "--seed", str(seed), "--conditions",
            ARGS["conditions"], *sum((["--set", o] for o in ARGS["overrides"]), []), "--chunk", str(chunk),
            "--no-progress", "--no-plots", "--out", str(out), *extra]


def cfg(**kw):
    a = {**ARGS, **kw}
    return config.build(None, a["overrides"], laws=a["laws"], samples=a["samples"], vary=a["vary"], mismatch=0.2,
                        seed=a["seed"], conditions=a["conditions"], chunk=a["chunk"])


def _default_sigint():
    # as a terminal's foreground job has it: a suite started in the background (`cmd &` in a
    # non-interactive shell) hands its children SIGINT ignored, and Python then keeps it ignored
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def spawn(cmd, sigint_ignored=False, **kw):
    """cmd in its own session, with SIGINT at its default (a terminal's foreground job) or ignored
    (a job started with nohup or `&` from a script)."""
    return subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_ignore_sigint if sigint_ignored else _default_sigint, **kw)


def stop(proc, sig=signal.SIGTERM):
    """End a process this test started, and its group (its own session: its children only)."""
    if proc.poll() is None:
        os.killpg(proc.pid, sig)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)


def wait_for(pred, what, wait=WAIT):
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > wait:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def scheduler():
    """(address, process) of a real `dask scheduler` on localhost, with no worker."""
    port = free_port()
    proc = spawn([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"])
    address = f"tcp://127.0.0.1:{port}"
    from dask.distributed import Client
    try:
        with Client(address, timeout=WAIT):
            pass
    except BaseException:
        stop(proc)
        raise
    return address, proc


def worker(address, cwd=None, name="w0"):
    return spawn([str(DASK), "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard", "--name", name],
                 cwd=cwd)


def wait_for_workers(address, n):
    from dask.distributed import Client
    with Client(address, timeout=WAIT) as client:
        client.wait_for_workers(n, timeout=WAIT)


def group_gone(pgid):
    """No process of the group `pgid` is left."""
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return True
    return False


def children(pid):
    """The command lines of a process's children (from /proc: ps would cut them to the terminal's width)."""
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*/children"):
        try:
            kids = task.read_text().split()
        except OSError:
            continue
        for kid in kids:
            try:
                out.append(Path(f"/proc/{kid}/cmdline").read_bytes().replace(b"\0", b" ").decode())
            except OSError:
                pass
    return out
