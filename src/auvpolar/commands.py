"""The `simulate` and `sweep` subcommands (registered by cli.commands).

Exit status: 0 when every run ended as asked (at the target or at the horizon); 1 when a run was
stopped (a stiff stop of the C backend, a non-finite state, CVODES giving up), with the files written
and a message on stderr; 2 for a bad argument or scenario value, with nothing written.
"""
import json
import sys
from pathlib import Path

from . import scenario

EXIT_OK, EXIT_STOPPED, EXIT_USAGE = 0, 1, 2


def _common(p, multi_law=True):
    p.add_argument("--scenario", metavar="FILE", help="TOML scenario (default: the paper's Section 4)")
    if multi_law:
        p.add_argument("--law", help="paper, corrected, cartesian, or several comma-separated")
    else:
        p.add_argument("--law", required=True, help="paper, corrected or cartesian")
    p.add_argument("--backend", help="casadi (CVODES, default) or c (fixed-step RK4 in the generated C)")
    p.add_argument("--t-final", dest="t_final", metavar="T", help="horizon, s")
    p.add_argument("--dt", metavar="DT", help="RK4 step of the c backend, s (default 1e-3)")
    p.add_argument("--e-stop", dest="e_stop", metavar="E", help="capture radius, m (default 1e-3)")
    p.add_argument("--sample-dt", dest="sample_dt", metavar="DT", help="sampling interval of the output, s (default 0.01)")
    p.add_argument("--rtol", help="CVODES relative tolerance (default 1e-10)")
    p.add_argument("--atol", help="CVODES absolute tolerance (default 1e-9 e_stop)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override one scenario value (repeatable), e.g. --set k3=2.5")
    p.add_argument("--out", default="out", metavar="DIR", help="output folder (default out/)")
    p.add_argument("--no-plots", dest="plots", action="store_false", help="skip the PNG figures")


def _scenario(args):
    settings = {k: getattr(args, k) for k in ("law", "backend", "t_final", "dt", "e_stop", "sample_dt", "rtol", "atol")}
    return scenario.load(args.scenario, overrides=args.overrides, **settings)


def _have(module):
    import importlib.util
    return importlib.util.find_spec(module) is not None


def _usage_error(cmd, exc):
    print(f"auvpolar {cmd}: error: {exc}", file=sys.stderr)
    return EXIT_USAGE


def _check_out(out):
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise scenario.ScenarioError("out", f"{out} exists and is not a folder")
    return out


def _prepare_backend(scn, cmd):
    """Build the C library before any output exists, so a build failure leaves nothing behind."""
    if scn.backend != "c":
        return None
    from . import clib
    try:
        clib.load()
    except (RuntimeError, OSError) as exc:
        print(f"auvpolar {cmd}: error: the c backend could not be built: {exc}", file=sys.stderr)
        return EXIT_STOPPED
    return None


def cmd_simulate(args):
    try:
        scn = _scenario(args)
        out = _check_out(args.out)
    except scenario.ScenarioError as exc:
        return _usage_error("simulate", exc)
    if args.plots and not _have("matplotlib"):
        return _usage_error("simulate", "plots: the figures need matplotlib (pip install 'auvpolar[plot]'), "
                                        "or pass --no-plots")
    rc = _prepare_backend(scn, "simulate")
    if rc is not None:
        return rc
    from . import report, simulate, summary
    out.mkdir(parents=True, exist_ok=True)
    several = len(scn.laws) > 1
    summaries, runs, status = [], [], EXIT_OK
    for law in scn.laws:
        one = scn.with_law(law)
        res = simulate.run(one, law)
        cols = simulate.derived(res, one)
        summ = summary.summarize(res, cols, one)
        csv_name = f"trajectory_{law}.csv" if several else "trajectory.csv"
        simulate.write_csv(out / csv_name, cols)
        if several:
            (out / f"summary_{law}.json").write_text(json.dumps(summ, indent=2) + "\n")
        summaries.append(summ)
        runs.append((law, cols))
        print(f"{law} ({res.backend}): {res.status}, t = {summ['t_end']:.6g} s, e = {summ['final_polar']['e']:.3g} m, "
              f"phi = {summ['phi_end']:.3g} rad; wrote {out / csv_name}")
        if not res.ok:
            print(f"auvpolar simulate: {law}: {res.message}", file=sys.stderr)
            status = EXIT_STOPPED
    index = summaries[0] if not several else {"laws": list(scn.laws), "runs": summaries}
    (out / "summary.json").write_text(json.dumps(index, indent=2) + "\n")
    figures = []
    if args.plots:
        from . import figures as figs
        figures = figs.paper_figures(runs, out)
    report.write(out, summaries, figures)
    print(f"wrote {out / 'summary.json'}, {out / 'REPORT.md'}" + (f" and {len(figures)} figures" if figures else ""))
    return status


def cmd_sweep(args):
    from . import sweep
    try:
        scn = _scenario(args)
        if len(scn.laws) != 1:
            raise scenario.ScenarioError("law", f"sweep takes one law, got {','.join(scn.laws)}")
        law = scn.laws[0]
        key, values = sweep.parse_vary(args.vary)
        scns = sweep.scenarios(scn, law, key, values)   # validates every value before anything is written
        out = _check_out(args.out)
    except scenario.ScenarioError as exc:
        return _usage_error("sweep", exc)
    if args.plots and not _have("matplotlib"):
        return _usage_error("sweep", "plots: the plot needs matplotlib (pip install 'auvpolar[plot]'), "
                                     "or pass --no-plots")
    rc = _prepare_backend(scn, "sweep")
    if rc is not None:
        return rc
    rows = sweep.run(scn, law, key, values, progress=args.progress, scns=scns)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"sweep_{key}_{law}"
    sweep.write_csv(rows, out / f"{stem}.csv")
    written = [out / f"{stem}.csv"]
    if args.plots:
        from . import figures
        figures.sweep_plot(rows, key, law, out / f"{stem}.png", reference=sweep.reference(scn, key)
                           if law in ("paper", "corrected") else None)
        written.append(out / f"{stem}.png")
    print(f"{'value':>10} {'status':>13} {'e_end':>10} {'phi_end':>10} {'e_rate':>8} {'phi_rate':>8}")
    for r in rows:
        fmt = (lambda x: "none" if x is None else f"{x:.3g}")
        print(f"{r['value']:>10.4g} {r['status']:>13} {fmt(r['e_end']):>10} {fmt(r['phi_end']):>10} "
              f"{fmt(r['e_rate']):>8} {fmt(r['phi_rate']):>8}")
    ref = sweep.reference(scn, key)
    if ref and law in ("paper", "corrected"):
        print(f"reference: {ref[1]} = {ref[0]:.4g} (z decays faster than e above it)")
    print("wrote " + ", ".join(str(p) for p in written))
    bad = [r for r in rows if r["status"] not in ("arrived", "horizon")]
    for r in bad:
        print(f"auvpolar sweep: {key} = {r['value']:.4g}: stopped ({r['status']})", file=sys.stderr)
    return EXIT_STOPPED if bad else EXIT_OK


def add_simulate(sub):
    p = sub.add_parser("simulate", help="integrate the closed loop, write trajectories, summaries, figures, REPORT.md",
                       description="Integrate the closed loop (Section 4 unless --scenario) and write "
                                   "trajectory.csv, summary.json, the paper's Figures 3-7 and REPORT.md (with several laws: "
                                   "trajectory_LAW.csv and summary_LAW.json each, summary.json holding them all). "
                                   "Exit 0: done; 1: a run was stopped (stiff, non-finite); 2: bad input, nothing written.")
    _common(p)
    p.set_defaults(func=cmd_simulate)


def add_sweep(sub):
    p = sub.add_parser("sweep", help="one simulation per value of one key: a CSV and a plot",
                       description="One simulation per value of KEY: writes sweep_KEY_LAW.csv and .png. "
                                   "Exit 0: done; 1: some run was stopped; 2: bad input, nothing written.")
    _common(p, multi_law=False)
    p.add_argument("--vary", required=True, metavar="KEY=START:STOP:COUNT", help="e.g. k2=0.5:3.0:26")
    p.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    p.set_defaults(func=cmd_sweep)


REGISTER = [add_simulate, add_sweep]
