"""Campaign throughput (issue 11): `auvpolar campaign` on a LocalCluster and on a `dask scheduler` with
`dask worker`s against the bare C batch on the same cores, the bare batch per truth-plant method with
each method's error, and the client's peak RSS per N (docs/campaigns.md, "Throughput"). --first-passage
adds the bare batch with each run ended at its arrival, as campaigns judged before station keeping.

    .venv/bin/python -m bench.campaign                       # 10^5 x 30 s, condition all
    .venv/bin/python -m bench.campaign --samples 2000 --rss 500,1000,2000    # a quick look
    .venv/bin/python -m bench.campaign --samples 400 --rss '' --methods auto,rk4 --cluster local

Per method (--methods; rk4-fine is rk4 at dt = 1e-4): the bare batch with --set method=M, and the
error of the first --accuracy-samples trajectories, each run to t_final (e_stop 1e-6, atol 5e-11: the
campaign's default atol at its e_stop 0.05), as the max over them of |(x, y)| at t_final against the
truth plant's own DOP853 at rtol 1e-13, atol 1e-15 (tight) on the same draws, seed and index.
--to-end runs every trajectory of the bare batches and the campaigns to t_final the same way.
--repeat K runs the bare batch and the campaigns K times, interleaved (bare, LocalCluster, scheduler,
then again), and reports each campaign's median ratio over the K rounds: on a shared machine a single
run's ratio moves by as much as the overhead itself.
"""
import argparse
import dataclasses
import json
import multiprocessing as mp
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

VARY = ["e0=log:0.1:100", "theta0=uniform:-pi:pi"]
# to t_final: no arrival stop; atol = 1e-9 * 0.05, the default at the campaign's e_stop (<= e_stop / 1000)
TO_END = ["e_stop=1e-6", "atol=5e-11"]
# the truth plant's reference for the errors (tight; rtol 1e-13 is above the C's RTOL_MIN), after TO_END;
# its own spread: against the same at rtol 1e-12
REF = ["method=dop853", "rtol=1e-13", "atol=1e-15"]
REF_LOOSER = ["method=dop853", "rtol=1e-12", "atol=1e-15"]
# a --methods name -> its --set; rk4-fine is the RK4 at comparable accuracy
METHODS = {"rk4": ["method=rk4"], "rk4-fine": ["method=rk4", "dt=1e-4"], "dopri5": ["method=dopri5"],
           "dop853": ["method=dop853"], "auto": ["method=auto"]}


def _cfg(args, samples):
    from auvpolar.campaign import config
    return config.build(args.scenario, args.set, laws=args.law, samples=samples, vary=VARY, mismatch=0.2,
                        seed=1, conditions=args.condition, chunk=args.chunk)


def _steal():
    """The machine's stolen CPU time so far, s (/proc/stat: time the hypervisor gave this VM's cores to
    others), or None where there is no /proc/stat. A measured run that lost much of it ran slow for
    reasons of the host's, not of the code's."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def _stolen_since(before):
    after = _steal()
    return None if before is None or after is None else after - before


def _bare_share(job):
    """One core's share [lo, hi): inputs drawn first, then only the C batch on the clock. first_passage:
    with the C's hold radius 0, so each run ends at its arrival (what a campaign judged before station
    keeping; a scenario refuses a radius below e_stop, so only this benchmark sets it)."""
    args, samples, lo, hi, first_passage = job
    from auvpolar.campaign import chunk, draws
    cfg = _cfg(args, samples)
    scn = cfg.scn().with_law(args.law)
    if first_passage:
        scn = dataclasses.replace(scn, hold_radius=0.0)
    calls = []
    for a in range(lo, hi, args.chunk):
        index = np.arange(a, min(a + args.chunk, hi), dtype=np.uint64)
        drawn = draws.draw(cfg, index)
        calls.append((index, drawn, draws.starts(scn, drawn, cfg.vary)))
    chunk.compute(cfg, scn, args.law, args.condition, calls[0][2][:1], {k: v[:1] for k, v in calls[0][1].items()},
                  calls[0][0][:1])                       # the library loaded before the clock starts
    t0 = time.perf_counter()
    for index, drawn, s0 in calls:
        chunk.compute(cfg, scn, args.law, args.condition, s0, drawn, index)
    return time.perf_counter() - t0


def bare(args, samples, cores, count=None, first_passage=False):
    """The bare C batch over trajectories [0, count) of the campaign of `samples` (count None: all)."""
    bounds = np.linspace(0, samples if count is None else count, cores + 1).astype(int)
    load, steal = os.getloadavg()[0], _steal()
    t0 = time.perf_counter()
    with mp.get_context("spawn").Pool(cores) as pool:
        inner = pool.map(_bare_share, [(args, samples, lo, hi, first_passage)
                                       for lo, hi in zip(bounds[:-1], bounds[1:], strict=True)])
    return {"wall_s": time.perf_counter() - t0, "compute_s": max(inner), "load_1min": [load, os.getloadavg()[0]],
            "steal_s": _stolen_since(steal)}


def _with_set(args, extra):
    return argparse.Namespace(**{**vars(args), "set": [*args.set, *extra]})


def _final_xy(args, extra, index):
    """(x, y) at t_final of trajectories `index` (NaN where a run stopped before it), each a single
    truth run to t_final (TO_END, then extra: the method and dt, or the reference): chunk.simulate, the
    campaign's own re-run of a row."""
    from auvpolar.campaign import chunk
    cfg = _cfg(_with_set(args, [*TO_END, *extra]), max(int(index.max()) + 1, 1))
    scn = cfg.scn().with_law(args.law)
    out = np.full((len(index), 2), np.nan)
    for i, ix in enumerate(index):
        samples, *_ = chunk.simulate(cfg, scn, args.law, args.condition, int(ix))
        if abs(samples[-1, 0] - scn.t_final) <= 1e-9 * scn.t_final:     # a run stopped early has no error here
            out[i] = samples[-1, 1:3]
    return out, scn.dt


def _errors(xy, ref):
    err = np.hypot(*(xy - ref).T)
    ok = np.isfinite(err)
    if not ok.any():
        return {"max_error_m": None, "median_error_m": None, "worst_index": None, "reached_t_final": 0}
    return {"max_error_m": float(err[ok].max()), "median_error_m": float(np.median(err[ok])),
            "worst_index": int(np.flatnonzero(ok)[np.argmax(err[ok])]), "reached_t_final": int(ok.sum())}


def accuracy(args, extra, k, refs):
    """|(x, y)| at t_final against the reference (REF at the same dt, computed once per dt into refs)
    over trajectories 0..k-1: its max, median, the worst's index, and how many of the k reached t_final."""
    index = np.arange(k, dtype=np.uint64)
    xy, dt = _final_xy(args, extra, index)
    if dt not in refs:
        refs[dt] = _final_xy(args, [*(s for s in extra if s.startswith("dt=")), *REF], index)[0]
    return _errors(xy, refs[dt])


def reference_spread(args, k):
    """The reference against itself at rtol 1e-12 (dt of the scenario): how far its errors are resolved."""
    index = np.arange(k, dtype=np.uint64)
    return _errors(_final_xy(args, REF_LOOSER, index)[0], _final_xy(args, REF, index)[0])


def methods(args, cores, base):
    """Per --methods name: the bare batch (all --samples, or the first --fine-max for rk4-fine; `base`,
    the bare batch of args.set, where that is the same scenario) and its error."""
    res, refs = {}, {}
    same = _cfg(args, 1).scn().values()
    for name in [m for m in args.methods.split(",") if m]:
        extra = METHODS[name]
        count = args.samples if name != "rk4-fine" else min(args.samples, args.fine_max)
        row = {"set": extra, "measured_on": count}
        if count == args.samples and _cfg(_with_set(args, extra), 1).scn().values() == same:
            row.update(base, same_run_as="bare")
        elif count:
            row.update(bare(_with_set(args, extra), args.samples, cores, count))
        if count:
            row["trajectories_per_s"] = count / row["wall_s"]
            row["trajectories_per_c_s"] = count / row["compute_s"] if row["compute_s"] else None
            row["wall_s_scaled"] = row["wall_s"] * args.samples / count
        else:
            row["skipped"] = "--fine-max 0"
        row.update(accuracy(args, extra, args.accuracy_samples, refs))
        res[name] = row
    return res, (reference_spread(args, args.accuracy_samples) if res else None)


def _hwm(pid):
    """The peak RSS of process pid in bytes (VmHWM), 0 once it has gone."""
    try:
        return next(int(line.split()[1]) * 1024 for line in Path(f"/proc/{pid}/status").read_text().splitlines()
                    if line.startswith("VmHWM:"))
    except (OSError, StopIteration):
        return 0


def campaign(args, samples, cores, out, scheduler=None):
    """The command line into out (deleted after a success), on a LocalCluster of `cores` workers or on
    the running `scheduler`: its wall time and its client's peak RSS."""
    shutil.rmtree(out, ignore_errors=True)
    cluster = ["--scheduler", scheduler] if scheduler else ["--workers", str(cores)]
    cmd = [sys.executable, "-m", "auvpolar", "campaign", "--law", args.law, "--samples", str(samples),
           *sum((["--vary", v] for v in VARY), []), "--mismatch", "0.2", "--seed", "1", "--conditions",
           args.condition, "--chunk", str(args.chunk), *cluster, "--no-plots", "--no-progress",
           "--out", str(out), *sum((["--set", s] for s in args.set), [])]
    if args.scenario:
        cmd += ["--scenario", args.scenario]
    load, steal = os.getloadavg()[0], _steal()
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    peak = 0
    while proc.poll() is None:
        peak = max(peak, _hwm(proc.pid))
        time.sleep(0.2)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"campaign failed ({proc.returncode}): {proc.stderr.read()}")
    shutil.rmtree(out, ignore_errors=True)
    return {"wall_s": wall, "client_peak_rss_bytes": peak, "load_1min": [load, os.getloadavg()[0]],
            "steal_s": _stolen_since(steal)}


def _free_port():
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _stop(proc):
    """SIGTERM to the process group of proc (started in its own session), SIGKILL after 20 s."""
    if proc.poll() is not None:
        return
    for sig, wait in ((signal.SIGTERM, 20), (signal.SIGKILL, 5)):
        try:
            os.killpg(proc.pid, sig)
            proc.wait(wait)
            return
        except subprocess.TimeoutExpired:
            continue
        except ProcessLookupError:
            return


def on_scheduler(args, samples, cores, out):
    """The campaign on a `dask scheduler` at 127.0.0.1 with `cores` `dask worker`s of one process and one
    thread each (this environment, so this worktree's auvpolar), all stopped afterwards."""
    dask = str(Path(sys.executable).with_name("dask"))
    addr = f"tcp://127.0.0.1:{_free_port()}"
    logs = out / "dask-logs"
    logs.mkdir(parents=True, exist_ok=True)
    procs = []

    def start(name, cmd):
        log = open(logs / f"{name}.log", "w")           # closed with its process, below
        procs.append((subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True), log))

    t0 = time.perf_counter()
    try:
        start("scheduler", [dask, "scheduler", "--host", "127.0.0.1", "--port", addr.rsplit(":", 1)[1],
                            "--no-dashboard"])
        deadline = time.monotonic() + 60
        while True:
            if procs[0][0].poll() is not None:
                raise SystemExit(f"dask scheduler exited ({procs[0][0].returncode}): see {logs / 'scheduler.log'}")
            try:
                socket.create_connection(("127.0.0.1", int(addr.rsplit(":", 1)[1])), timeout=1).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise SystemExit(f"dask scheduler not listening at {addr} after 60 s") from None
                time.sleep(0.2)
        for w in range(cores):
            start(f"worker-{w}", [dask, "worker", addr, "--nworkers", "1", "--nthreads", "1", "--memory-limit", "0",
                                  "--no-dashboard", "--local-directory", str(out / "dask-workers")])
        from dask.distributed import Client
        with Client(addr, timeout=30) as client:         # every worker in before the clock starts
            client.wait_for_workers(cores, timeout=120)
        startup = time.perf_counter() - t0
        return {**campaign(args, samples, cores, out / "run-scheduler", scheduler=addr), "workers": cores,
                "startup_s": startup}
    finally:
        for proc, log in reversed(procs):
            _stop(proc)
            log.close()
        shutil.rmtree(out / "dask-workers", ignore_errors=True)


def _clusters(args, out, base):
    """The campaign on each cluster of --cluster (LocalCluster, then scheduler), each with its ratio
    to the bare batch `base` of the same round."""
    found = {}
    if args.cluster in ("local", "both"):
        found["local"] = campaign(args, args.samples, args.cores, out / "run")
    if args.cluster in ("scheduler", "both"):
        found["scheduler"] = on_scheduler(args, args.samples, args.cores, out)
    for c in found.values():
        c["ratio_over_bare"] = c["wall_s"] / base["wall_s"]
    return found


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--law", default="paper")
    ap.add_argument("--condition", default="all")
    ap.add_argument("--scenario", default="scenarios/campaign-section4.toml")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--chunk", type=int, default=1000)
    ap.add_argument("--cores", type=int, default=os.cpu_count())
    ap.add_argument("--rss", default="1000,10000", help="further N for the client's peak RSS (besides --samples)")
    ap.add_argument("--out", default="out/bench-campaign")
    ap.add_argument("--methods", default="rk4,rk4-fine,dopri5,dop853,auto",
                    help=f"bare batch and error per method, of {', '.join(METHODS)} (rk4-fine: rk4 at dt = 1e-4); "
                         "'' for none")
    ap.add_argument("--accuracy-samples", type=int, default=20, help="trajectories 0..K-1 for each method's error")
    ap.add_argument("--fine-max", type=int, default=4000,
                    help="rk4-fine's bare batch runs on the first min(N, this) trajectories (0: skipped)")
    ap.add_argument("--to-end", action="store_true",
                    help="every trajectory to t_final: --set " + " --set ".join(TO_END))
    ap.add_argument("--cluster", choices=("local", "scheduler", "both"), default="both")
    ap.add_argument("--repeat", type=int, default=1,
                    help="rounds of (bare, campaigns), interleaved; the median ratio over them (default 1)")
    ap.add_argument("--first-passage", action="store_true",
                    help="also the bare batch with each run ended at its arrival (hold radius 0)")
    args = ap.parse_args(argv)
    unknown = [m for m in args.methods.split(",") if m and m not in METHODS]
    if unknown:
        ap.error(f"--methods: unknown {', '.join(unknown)} (known: {', '.join(METHODS)})")
    if args.repeat < 1:
        ap.error(f"--repeat: must be at least 1, got {args.repeat}")
    if args.to_end:
        args.set = [*args.set, *TO_END]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    res = {"samples": args.samples, "law": args.law, "condition": args.condition, "scenario": args.scenario,
           "chunk": args.chunk, "cores": args.cores, "set": args.set, "to_end": args.to_end,
           "first_passage": args.first_passage,
           "accuracy": {"samples": args.accuracy_samples, "reference": REF, "runs": TO_END,
                        "error": "max over the samples of |(x, y)| at t_final against the reference"}}
    res["bare"] = bare(args, args.samples, args.cores)
    rounds = [{"bare": res["bare"]}]
    if args.first_passage:
        res["bare_first_passage"] = bare(args, args.samples, args.cores, first_passage=True)
    res["methods"], res["accuracy"]["reference_spread"] = methods(args, args.cores, res["bare"])
    res["clusters"] = _clusters(args, out, res["bare"])
    if "local" in res["clusters"]:
        res["campaign"] = res["clusters"]["local"]
        res["ratio_campaign_over_bare"] = res["campaign"]["ratio_over_bare"]
    rounds[0].update(res["clusters"])
    for k in range(1, args.repeat):                 # the same three again, in the same order
        print(f"round {k + 1} of {args.repeat}", file=sys.stderr, flush=True)
        more = {"bare": bare(args, args.samples, args.cores)}
        rounds.append({**more, **_clusters(args, out, more["bare"])})
    res["rounds"] = rounds
    res["median_ratio_over_bare"] = {name: float(np.median([r[name]["ratio_over_bare"] for r in rounds]))
                                     for name in res["clusters"]}
    res["rss"] = {}
    if "campaign" in res:
        for n in sorted({int(x) for x in args.rss.split(",") if x} - {args.samples}):
            res["rss"][n] = campaign(args, n, args.cores, out / f"rss-{n}")["client_peak_rss_bytes"]
        res["rss"][args.samples] = res["campaign"]["client_peak_rss_bytes"]
    (out / "results.json").write_text(json.dumps(res, indent=2) + "\n")
    report(res)
    print(f"wrote {out / 'results.json'}")


def _stolen(run):
    return f" [{run['steal_s']:.1f} s stolen]" if run.get("steal_s") is not None else ""


def report(res):
    n = res["samples"]
    print(f"{n} trajectories x {res['law']} x {res['condition']} on {res['cores']} cores"
          f"{' (to t_final)' if res['to_end'] else ''}:")
    print(f"  bare C batch      {res['bare']['wall_s']:8.1f} s wall ({res['bare']['compute_s']:.1f} s in C per core)")
    if "bare_first_passage" in res:
        fp = res["bare_first_passage"]
        print(f"  bare, first passage {fp['wall_s']:6.1f} s wall ({fp['compute_s']:.1f} s in C per core; each run "
              "ended at its arrival)")
    if res["methods"]:
        acc = res["accuracy"]
        print(f"  per method (bare batch; error: max |(x, y)| at t_final over trajectories 0..{acc['samples'] - 1} "
              f"run to t_final, against {' '.join(acc['reference'])}):")
        print(f"    {'method':<10} {'wall s':>9} {'on N':>7} {'traj/s':>9} {'C traj/s':>9} {'max error m':>12} "
              f"{'median m':>9} {'at t_final':>10}  load")
        for name, m in res["methods"].items():
            wall = (f"{m['wall_s_scaled']:9.2f}" if "wall_s" in m else f"{'skipped':>9}")
            rate = f"{m['trajectories_per_s']:9.0f}" if "wall_s" in m else f"{'':>9}"
            c_rate = f"{m['trajectories_per_c_s']:9.0f}" if m.get("trajectories_per_c_s") else f"{'':>9}"
            err = (f"{m['max_error_m']:12.2e} {m['median_error_m']:9.1e}" if m["max_error_m"] is not None
                   else f"{'-':>12} {'-':>9}")
            load = "{:.1f} -> {:.1f}".format(*m["load_1min"]) if "load_1min" in m else ""
            print(f"    {name:<10} {wall} {m['measured_on']:>7} {rate} {c_rate} {err} "
                  f"{m['reached_t_final']:>4}/{acc['samples']}  {load}")
        sp = acc["reference_spread"]
        if sp["max_error_m"] is not None:
            print(f"    (wall s scaled to N by count; C traj/s = N / the slowest core's time in C; the reference "
                  f"against itself at rtol 1e-12: max {sp['max_error_m']:.2e} m, median {sp['median_error_m']:.1e} m)")
    for name, c in res["clusters"].items():
        print(f"  campaign, Dask {name:<9} {c['wall_s']:8.1f} s wall, ratio to bare {c['ratio_over_bare']:.3f}"
              + (f" (scheduler and workers started in {c['startup_s']:.1f} s, off the clock)" if "startup_s" in c
                 else " (the LocalCluster's start on the clock)")
              + (", load {:.1f} -> {:.1f}".format(*c["load_1min"]) if "load_1min" in c else ""))
    if len(res["rounds"]) > 1:
        print(f"  {len(res['rounds'])} rounds, interleaved (wall s; ratio to that round's bare):")
        for k, r in enumerate(res["rounds"], 1):
            print(f"    {k}: bare {r['bare']['wall_s']:6.1f}{_stolen(r['bare'])}" + "".join(
                f", {name} {r[name]['wall_s']:6.1f} ({r[name]['ratio_over_bare']:.3f}){_stolen(r[name])}"
                for name in res["clusters"]))
        print("  median ratio to bare: " + ", ".join(f"{name} {v:.3f}"
                                                     for name, v in res["median_ratio_over_bare"].items()))
    for k, b in sorted(res["rss"].items()):
        print(f"  client peak RSS at N = {k:>7}: {b / 2**20:7.1f} MiB")


if __name__ == "__main__":
    main()
