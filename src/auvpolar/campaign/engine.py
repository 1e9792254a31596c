"""The Dask side of a campaign: a client, one task per chunk, results written as they finish.

    client = engine.connect(None, workers=2)             # a LocalCluster, one process per worker
    client = engine.connect("tcp://host:8786")           # an existing cluster, used unchanged, once a
                                                         # worker has joined (within worker_timeout)
    engine.run(client, cfg, out, generated)              # skips the chunks DIR already holds

At most WINDOW tasks per worker thread are in flight, so the client holds a bounded number of
futures and one chunk's rows at a time however large the campaign: memory stays flat in N.
A Ctrl-C cancels the tasks not yet finished; the chunks written stay (store.py).
"""
import contextlib
import logging
import os
import signal
import time
from pathlib import Path

from .. import paths
from . import chunk, config, store

CONNECT_TIMEOUT = 10.0     # s: an unreachable scheduler is reported within this
WINDOW = 2                 # tasks in flight per worker thread
SCHEME = "tcp"             # the one transport --scheduler takes (tls:// would need certificates passed in)
PROGRESS_EVERY = 1.0       # s between two looks at the worker count for the progress bar


class EngineError(RuntimeError):
    """The cluster could not be reached or started: the message names the flag."""


def parse_scheduler(text):
    """--scheduler as given -> 'tcp://HOST:PORT' (EngineError naming the flag and the allowed form)."""
    form = f"{SCHEME}://HOST:PORT of a running `dask scheduler` (leave --scheduler out for a LocalCluster here)"
    addr = str(text).strip()
    if not addr:
        raise EngineError(f"--scheduler: is empty: expected {form}")
    scheme, sep, rest = addr.partition("://")
    if not sep:
        scheme, rest = SCHEME, addr
    if scheme != SCHEME:
        raise EngineError(f"--scheduler: the scheme {scheme}:// of {addr!r} is not supported: expected {form}")
    host, colon, port = rest.rpartition(":")
    if not colon or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise EngineError(f"--scheduler: {addr!r} has no HOST:PORT (PORT in [1, 65535]): expected {form}")
    return f"{SCHEME}://{host}:{int(port)}"


def connect(scheduler=None, workers=1, worker_timeout=config.WORKER_TIMEOUT):
    """A Client of the scheduler at `scheduler` (once one worker has joined), else of a new LocalCluster.
    A Ctrl-C while a LocalCluster starts takes effect once it has started: it is closed, and
    KeyboardInterrupt raised."""
    from multiprocessing import resource_tracker

    from dask.distributed import Client, LocalCluster
    if scheduler:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:
            raise EngineError(f"--scheduler: cannot reach a Dask scheduler at {scheduler!r} within "
                              f"{CONNECT_TIMEOUT:g} s (expected tcp://HOST:PORT of a running `dask scheduler`): "
                              f"{exc}") from None
        try:
            client.wait_for_workers(1, timeout=worker_timeout)
        except (TimeoutError, OSError) as exc:
            close(client)
            raise EngineError(f"--worker-timeout: no worker joined the scheduler at {scheduler} within "
                              f"{worker_timeout:g} s: start one there (`dask worker {scheduler}`), or wait longer "
                              f"(--worker-timeout SECONDS){f' ({exc})' if str(exc) else ''}") from None
        except BaseException:
            close(client)
            raise
        return client
    # While the cluster starts, SIGINT is blocked and, should a thread started earlier (Arrow's, say)
    # take it, only noted: the threads and worker processes the cluster starts inherit the mask, so a
    # Ctrl-C reaches this process alone (no worker dies mid-import with its own traceback, and no
    # KeyboardInterrupt lands inside distributed's start-up, whose exit hook then trips on a worker
    # still in Status.init). The Ctrl-C takes effect once the cluster has started: it is closed whole.
    # multiprocessing's resource tracker is started first, as starting it unblocks SIGINT in its thread.
    resource_tracker.ensure_running()
    interrupted = []
    # a process that inherited SIGINT ignored (`nohup auvpolar campaign &`) keeps ignoring it here too
    ignored = signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    handler = signal.signal(signal.SIGINT, signal.SIG_IGN if ignored else lambda *_: interrupted.append(True))
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    cluster = None
    try:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)        # runs the handler of a pending SIGINT
        signal.signal(signal.SIGINT, handler)
        if interrupted and cluster is not None:
            _silence()
            with contextlib.suppress(Exception):
                cluster.close(timeout=CONNECT_TIMEOUT)
    if interrupted:
        raise KeyboardInterrupt
    try:
        return Client(cluster)
    except BaseException:
        _silence()
        with contextlib.suppress(Exception):
            cluster.close(timeout=CONNECT_TIMEOUT)
        raise


def _silence():
    """From now on, distributed's loggers in this process say nothing: a client whose scheduler is gone
    logs reconnect tracebacks while it closes and after (its background tasks), and the campaign has
    already said what happened. Each logger set: distributed gives some (distributed.client) a level
    of their own."""
    names = [n for n in logging.root.manager.loggerDict if n == "distributed" or n.startswith("distributed.")]
    for name in {"distributed", "distributed.client", "distributed.batched", *names}:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def close(client):
    """Close the client (and its LocalCluster): quietly and without raising, as the campaign's outcome
    is decided when this runs."""
    cluster = client.cluster
    _silence()
    with contextlib.suppress(Exception):
        client.close(timeout=CONNECT_TIMEOUT)
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=CONNECT_TIMEOUT)


def lost_scheduler(client, exc):
    """Whether a task's error is the client's connection to the scheduler lost (a killed scheduler)."""
    from distributed.comm import CommClosedError
    return isinstance(exc, CommClosedError) or "scheduler-connection-lost" in str(exc) or client.status != "running"


def threads(client):
    return max(1, sum(client.nthreads().values()))


def workers(client):
    return len(client.nthreads())


def run(client, cfg, out, generated=None, progress=True, on_chunk=None):
    """Run every chunk not yet finished; returns (chunks run, rows written). Raises the first task's
    error (the other tasks cancelled) and KeyboardInterrupt (likewise). `generated`: the folder the
    workers read (default: this process's, paths.generated_dir())."""
    from dask.distributed import as_completed
    from tqdm import tqdm

    # absolute here, on the client: a relative path would be resolved in each worker's own directory
    generated = str(Path(os.path.abspath(generated or paths.generated_dir())))

    done = store.finished(out)
    todo = (c for c in chunk.plan(cfg) if c.name not in done)
    total = cfg.samples * len(cfg.laws) * len(cfg.conditions)
    in_flight = {}
    pending = as_completed()

    def submit():
        c = next(todo, None)
        if c is not None:
            fut = client.submit(chunk.run, cfg, generated, c.law, c.condition, c.lo, c.hi, pure=False)
            in_flight[fut] = c
            pending.add(fut)

    n_chunks = n_rows = 0
    looked = 0.0
    with tqdm(total=total, initial=sum(done.values()), unit="traj", desc=f"campaign {out}",
              disable=not progress, smoothing=0.1) as bar:
        if progress:
            bar.set_postfix(workers=workers(client))
        try:
            for _ in range(WINDOW * threads(client)):
                submit()
            for fut in pending:
                c = in_flight.pop(fut)
                table = fut.result()
                fut.release()
                store.write_chunk(out, c.name, table)
                n_chunks, n_rows = n_chunks + 1, n_rows + table.num_rows
                bar.update(table.num_rows)
                if progress and time.monotonic() - looked > PROGRESS_EVERY:
                    looked = time.monotonic()
                    bar.set_postfix(workers=workers(client), refresh=False)
                if on_chunk:
                    on_chunk(c)
                submit()
        except BaseException:
            with contextlib.suppress(Exception):          # a lost scheduler cannot cancel: the error stands
                client.cancel(list(in_flight))
            raise
    return n_chunks, n_rows


def run_in(client, cfg, out, generated):
    """The campaign `cfg` in folder `out` under its lock, continuing (or only reading back) the same
    campaign there; a different one raises store.FolderError. For the commands that run campaigns
    of their own (campaign --sweep, tune)."""
    lock = store.lock(out)
    try:
        store.check(out, cfg, True)
        store.create(out, cfg)
        return run(client, cfg, out, generated, progress=False)
    finally:
        lock.release()
