"""`auvpolar campaign`: every check first (arguments, scenario, output folder, scheduler, C build),
then the folder, then the chunks, then CAMPAIGN.md and the figures.

Exit status: 0 every chunk finished; 1 a task failed (the chunks finished before it are kept);
2 bad input, nothing written; 130 Ctrl-C (the finished chunks kept; --resume continues).
"""
import importlib.util
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from .. import paths, registry, scenario
from ..result import EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE

EXIT_FAILED = 1   # a task failed: the chunks finished before it are kept
HINT = "pip install 'auvpolar[campaign]'"


def _error(msg, code=EXIT_USAGE):
    print(f"auvpolar campaign: error: {msg}", file=sys.stderr)
    return code


def _absolute(path):
    """A path as given, made absolute here on the client (workers and --resume from another directory
    must see the same folder)."""
    return None if path is None else Path(os.path.abspath(path))


def main(args):
    missing = [m for m in ("dask", "distributed", "pyarrow") if importlib.util.find_spec(m) is None]
    if missing:
        return _error(f"campaign needs {', '.join(missing)}: {HINT}")
    from .. import logs
    try:
        log_formats = logs.parse(args.log) if args.log is not None else ()
        logs.need_mcap(log_formats)
        if log_formats and args.sweep:
            raise logs.LogOptionError("logs one campaign's trajectories: leave it out with --sweep")
    except logs.LogOptionError as exc:
        return _error(exc)
    from . import store
    if args.sweep:
        return _sweeps(args)
    held = None
    try:
        held, code = _checked(args)
        if held is None:
            return code
        return _run(args, held, log_formats)
    except KeyboardInterrupt:
        kept = held is not None and (held.out / store.RECORD).exists()
        return _error("interrupted; " + ("the finished chunks are kept (run again with --resume to continue)"
                                          if kept else "nothing written"), EXIT_INTERRUPTED)
    finally:
        if held is not None:
            held.lock.release()


@dataclass
class _Checked:
    lock: object
    cfg: object
    mode: str               # 'new' or 'resume' (store.check)
    out: Path
    scheduler: str          # tcp://HOST:PORT, or None: a LocalCluster
    workers: int
    worker_timeout: float


def _checked(args):
    """Every check, then the folder's lock: (_Checked, None), or (None, exit code)."""
    from .. import truth
    from . import config, engine, store
    try:
        try:
            registry.load()
        except (OSError, ValueError) as exc:
            raise config.CampaignError("--generated", str(exc)) from None
        try:
            truth.block()
        except ValueError as exc:          # the campaign runs the truth plant under every condition, ideal too
            raise config.CampaignError("--generated", f"{paths.generated_dir()}: {exc}") from None
        cfg = config.build(_absolute(args.scenario), args.overrides, laws=args.law, samples=args.samples,
                           vary=args.vary, mismatch=args.mismatch, seed=args.seed, conditions=args.conditions,
                           chunk=args.chunk)
        scheduler = engine.parse_scheduler(args.scheduler) if args.scheduler is not None else None
        if args.workers is not None and scheduler:
            raise config.CampaignError("--workers", "sizes the LocalCluster only; with --scheduler the cluster's own "
                                       "workers run (start more with `dask worker`)")
        if args.worker_timeout is not None and not scheduler:
            raise config.CampaignError("--worker-timeout", "is the wait for a --scheduler's first worker; a "
                                       "LocalCluster starts its own")
        workers = config._integer("--workers", args.workers, 1, 4096) if args.workers is not None else os.cpu_count()
        worker_timeout = (config.WORKER_TIMEOUT if args.worker_timeout is None
                          else config.parse_seconds("--worker-timeout", args.worker_timeout))
        if args.plots and importlib.util.find_spec("matplotlib") is None:
            raise config.CampaignError("--no-plots", "the figures need matplotlib (pip install 'auvpolar[plot]'), "
                                       "or pass --no-plots")
        from . import chunk
        chunk.check_conditions(cfg)
        out = _absolute(args.out)
        lock = store.lock(out)             # before any work: writable, and ours alone until the end
        try:
            mode = store.check(out, cfg, args.resume)
        except BaseException:
            lock.release()
            raise
    except (config.CampaignError, scenario.ScenarioError, store.FolderError, engine.EngineError) as exc:
        return None, _error(exc)
    if lock.stale_pid is not None:
        print(f"auvpolar campaign: {out} held a stale lock of PID {lock.stale_pid}, which no longer runs: "
              f"taken over", file=sys.stderr)
    return _Checked(lock, cfg, mode, out, scheduler, workers, worker_timeout), None


def _run(args, held, log_formats=()):
    from .. import clib
    from . import engine, store
    cfg, mode, out, scheduler = held.cfg, held.mode, held.out, held.scheduler
    try:
        clib.load()                          # built before any output exists; workers here reuse the cache
    except (RuntimeError, OSError) as exc:
        return _error(f"the generated C could not be built: {exc}", EXIT_FAILED)
    try:
        client = engine.connect(scheduler, held.workers, held.worker_timeout)
    except engine.EngineError as exc:
        return _error(exc)
    try:
        store.create(out, cfg)
        if mode == "resume":
            for name, why in store.verify(out):
                print(f"auvpolar campaign: chunk {name}: {why}; running it again", file=sys.stderr)
        before = store.finished(out)
        print(f"campaign {cfg.spec_hash[:12]}: {len(cfg.laws)} laws x {len(cfg.conditions)} conditions x "
              f"{cfg.samples} samples on {engine.threads(client)} workers"
              + (f", resuming ({len(before)} chunks done)" if mode == "resume" else ""), file=sys.stderr)
        try:
            n_chunks, n_rows = engine.run(client, cfg, out, paths.generated_dir(), progress=args.progress)
        except KeyboardInterrupt:
            return _error(f"interrupted; the finished chunks are in {out / store.CHUNKS} "
                          f"(run again with --resume to continue)", EXIT_INTERRUPTED)
        except Exception as exc:             # a task's error, raised on the client: the chunks so far stay
            if scheduler and engine.lost_scheduler(client, exc):
                return _error(f"--scheduler: lost the connection to the scheduler at {scheduler}; the finished "
                              f"chunks are kept (run again with --resume to continue)")
            return _error(f"a chunk failed: {type(exc).__name__}: {exc}; the finished chunks are kept",
                          EXIT_FAILED)
    finally:
        engine.close(client)
    from . import report, trajectories
    rows = report.table(out)                          # CAMPAIGN.md's rates, shown again in report.html
    written = report.write(out, plots=args.plots, formats=args.formats, style=args.figure_style, rows=rows)
    logged = trajectories.write(out, cfg, log_formats)
    from .. import html
    if html.planned("auvpolar campaign"):            # without the report extra: one warning, no page
        written.append(html.write_campaign(out, rows).name)
    print(f"wrote {n_rows} rows in {n_chunks} chunks to {out / store.CHUNKS}; "
          + ", ".join(str(out / w) for w in written)
          + (f"; {len(logged)} log files in {out / trajectories.FOLDER}" if logged else ""))
    return EXIT_OK


def _sweeps(args):
    """--sweep: one campaign per value of each sweep (robustness.py), then ROBUSTNESS.md and figures."""
    from .. import clib
    from . import config, engine, robustness, store
    try:
        if args.resume or args.scheduler is not None or args.conditions != ",".join(config.CONDITIONS):
            raise config.CampaignError("--sweep", "sets the condition of each value itself (current or mismatch), "
                                       "on a LocalCluster, resuming the finished values: leave out --conditions, "
                                       "--scheduler and --resume")
        sweeps = [robustness.parse(t) for t in args.sweep]
        if len({s.name for s in sweeps}) != len(sweeps):
            raise config.CampaignError("--sweep", "sweeps one disturbance twice")
        planned = [(s, robustness.configs(s, _absolute(args.scenario), args.overrides, laws=args.law,
                                          samples=args.samples, vary=args.vary, seed=args.seed, chunk=args.chunk))
                   for s in sweeps]
        from . import chunk
        for _, cfgs in planned:
            for _, cfg in cfgs:
                chunk.check_conditions(cfg)
        workers = config._integer("--workers", args.workers, 1, 4096) if args.workers is not None else os.cpu_count()
        out = _absolute(args.out)
        if out.exists() and not out.is_dir():
            raise config.CampaignError("--out", f"{out} exists and is not a folder")
    except (config.CampaignError, scenario.ScenarioError) as exc:
        return _error(exc)
    try:
        clib.load()
    except (RuntimeError, OSError) as exc:
        return _error(f"the generated C could not be built: {exc}", EXIT_FAILED)
    client = engine.connect(None, workers)
    try:
        done = []
        for sweep, cfgs in planned:
            done.append((sweep, robustness.run(client, sweep, cfgs, out, paths.generated_dir())))
    except KeyboardInterrupt:
        return _error(f"interrupted; the finished values are kept in {out} (the same command continues)",
                      EXIT_INTERRUPTED)
    except (store.FolderError, OSError) as exc:
        return _error(f"--out: {exc}")
    finally:
        engine.close(client)
    written = robustness.write(out, done, planned[0][1][0][1].samples, plots=args.plots, formats=args.formats,
                               style=args.figure_style)
    print("wrote " + ", ".join(str(out / w) for w in written))
    return EXIT_OK
