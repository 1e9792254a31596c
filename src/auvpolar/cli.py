"""The `auvpolar` command line: one module, the parser and the command behind each subcommand (the
work itself is in the modules they call). COMMANDS lists the subcommands; `auvpolar --help` lists them
from it, each with its one-line help.

--generated DIR reads spec.json, proofs.json, casadi/ and c/ from DIR (default: AUVPOLAR_GENERATED,
else the repository's generated/); every law, key and C name comes from DIR's spec.json.

Exit status: 0 when every run ended as asked (at the target or at the horizon); 1 when a run was
stopped (a stiff stop of the C backend, a non-finite state, CVODES giving up), with the files written
and a message on stderr; 2 for a bad argument, scenario value, output folder or a missing generated
folder, with nothing written; 130 when Ctrl-C stopped a run, with the samples so far written.
`verify` has its own: see its --help.

Every error is one line on stderr, `auvpolar CMD: error: ...`, after the usage of CMD (argparse's
own errors too: _Parser). No option is matched by a prefix (`--la` is not `--law`); an unknown
subcommand or option gets the nearest known ones ("did you mean").

Every check comes before any work: the scenario, matplotlib (without it: no figures, one warning),
the generated folder, the output folder
(created and probe-written), then the C build. Files are written atomically and recorded in the
folder's manifest (manifest.py), which is all REPORT.md is built from.
"""
import argparse
import difflib
import importlib.metadata
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

from . import atomic, figure_options, logs, manifest, paths, proofs, registry, scenario
from .result import EXIT_INTERRUPTED, EXIT_OK, EXIT_STOPPED, EXIT_USAGE, RunStatus

DERIVE_HINT = "pip install 'auvpolar[derive]'"


def _generated_option(p):
    p.add_argument("--generated", metavar="DIR", help="the derived folder to read (default: generated/)")


def cmd_derive(args):
    """derivations.derive in a child process: the runtime itself never imports SymPy."""
    missing = [m for m in ("sympy", "mpmath") if importlib.util.find_spec(m) is None]
    if missing:
        print(f"auvpolar derive: error: derive needs {' and '.join(missing)}: {DERIVE_HINT}", file=sys.stderr)
        return EXIT_USAGE
    if not (paths.ROOT / "derivations" / "derive.py").is_file():
        print(f"auvpolar derive: error: no derivations/ beside this runtime ({paths.ROOT}): derive runs from a "
              f"checkout of the repository", file=sys.stderr)
        return EXIT_USAGE
    env = dict(os.environ, PYTHONHASHSEED="0",
               PYTHONPATH=os.pathsep.join([str(paths.ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    forward = (["--timeout", args.timeout] if args.timeout is not None else []) + (["--no-progress"] if args.no_progress
                                                                                  else [])
    proc = subprocess.run([sys.executable, "-m", "derivations.derive", "--spec", args.spec, "--out", args.out, *forward,
                           "--prog", "auvpolar derive"], env=env)
    return proc.returncode


def add_derive(sub):
    p = sub.add_parser("derive", help="derive a spec: proofs, CasADi functions, C and spec.json into --out",
                       description="Derive every law of a spec file (SPEC = derivations.spec.Spec(...)), check every "
                                   "obligation and write proofs.json, PROOFS.md, spec.json, casadi/ and c/ into DIR "
                                   "(replaced as a whole; an existing DIR derive did not write is refused). The spec "
                                   "file is executed as Python: derive only specs you trust. "
                                   f"Needs the derive extra: {DERIVE_HINT}. "
                                   "Exit 2 for a spec that cannot be used, nothing written.")
    p.add_argument("--spec", required=True, metavar="FILE", help="the spec file, e.g. examples/aicardi.py")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="the folder to write, e.g. build/aicardi: a new or empty one, or one derive wrote before")
    # checked by derivations.derive itself (a finite number > 0), the one place that reads it
    p.add_argument("--timeout", metavar="SECONDS",
                   help="end derive (exit 2, nothing written, the step it was in named) after SECONDS")
    p.add_argument("--no-progress", action="store_true", help="do not report each stage and obligation on stderr")
    p.set_defaults(func=cmd_derive)


EXIT_TOOL_ERROR, EXIT_VERDICT_CHANGED = 1, 3      # verify's own (VERIFY_EXITS)
VERIFY_EXITS = (f"Exit {EXIT_OK}: every verdict as derived and as committed, whatever it says (a claim refuted "
                f"is a finding, not a failure); {EXIT_TOOL_ERROR}: the tool failed (a numeric check that disagrees "
                f"with its verdict, an undecided verdict, a required obligation missing); {EXIT_USAGE}: no readable "
                f"proofs.json or spec.json; {EXIT_VERDICT_CHANGED}: a verdict differs from the committed "
                "proofs.json (git HEAD).")


def cmd_verify(args):
    try:
        obligations = proofs.load()
        errors = proofs.problems(obligations)
        changed = proofs.changes(obligations, proofs.committed_verdicts())
    except (FileNotFoundError, ValueError, KeyError) as exc:
        return _usage_error("verify", exc)
    status = EXIT_TOOL_ERROR if errors else EXIT_VERDICT_CHANGED if changed else EXIT_OK
    if args.json:
        print(json.dumps({"obligations": obligations,
                          "facts": [[ob["id"] for ob in g] for g in proofs.facts(obligations)],
                          "counts": proofs.counts(obligations), "problems": errors + changed, "exit_status": status},
                         indent=2))
    else:
        print(proofs.text(obligations) + ("; as derived and as committed" if status == EXIT_OK else ""))
    for p in errors + changed:
        print(f"auvpolar verify: error: {p}", file=sys.stderr)
    return status


def add_verify(sub):
    p = sub.add_parser("verify", help="the proof obligations of generated/proofs.json: what holds, what is refuted",
                       description="Print the proof obligations of DIR/proofs.json: those that do not hold first, "
                                   "grouped by fact (obligations with one residual), each with its reason, then "
                                   "those that hold. A verdict is holds; refuted (a claim of the spec, the "
                                   "paper's for specs/yang.py, that the derivation disproves); does not hold (a "
                                   "property asked of every law, that this law lacks); undecided (the solver gave "
                                   "up). " + VERIFY_EXITS)
    _generated_option(p)
    p.add_argument("--json", action="store_true",
                   help='print {"obligations": [...], "facts": [[id, ...], ...], "counts", "problems", "exit_status"}')
    p.set_defaults(func=cmd_verify)


def _law_list():
    """The registry's laws for the help texts (the help still prints without a generated folder)."""
    try:
        return ", ".join(registry.load().law_ids)
    except (OSError, ValueError):
        return "the laws of the generated folder's spec.json"


def _method_list():
    """The C library's integrators (spec.json "c"."methods", the list the scenario key method is checked against)."""
    try:
        return ", ".join(scenario.keys().methods())
    except (OSError, ValueError):
        return "the methods of the generated folder's spec.json"


def _scenario_options(p, example):
    """--scenario FILE and --set KEY=VALUE, as every command that reads a scenario takes them."""
    p.add_argument("--scenario", metavar="FILE", help="TOML scenario (default: the paper's Section 4)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help=f"override one scenario value (repeatable), e.g. --set {example}")


def _common(p, multi_law=True):
    _generated_option(p)
    _scenario_options(p, "k3=2.5")
    if multi_law:
        p.add_argument("--law", help=f"{_law_list()}, or several comma-separated (default: the spec's first)")
    else:
        p.add_argument("--law", required=True, help=f"one of {_law_list()}")
    p.add_argument("--backend", help=scenario.BACKEND_WHY)
    p.add_argument("--method", metavar="METHOD", help=f"the c backend's integrator: {_method_list()} (default "
                                                      f"{scenario.RUN_DEFAULTS['method']}; the casadi backend runs "
                                                      f"CVODES)")
    p.add_argument("--t-final", dest="t_final", metavar="T", help="horizon, s")
    p.add_argument("--dt", metavar="DT", help="the fixed step of --method rk4 (and of the truth plant), s (default "
                                              "1e-3); refused where the method chooses its own steps")
    p.add_argument("--e-stop", dest="e_stop", metavar="E", help="capture radius, m (default 1e-3)")
    p.add_argument("--sample-dt", dest="sample_dt", metavar="DT",
                   help="sampling interval of the output, s (default 0.01)")
    p.add_argument("--rtol", help="relative tolerance of CVODES and the c backend's adaptive methods (default 1e-10)")
    p.add_argument("--atol", help="their absolute tolerance, the floor under rtol times each state's scale "
                                   "(e for a position) (default 1e-9 e_stop)")
    p.add_argument("--out", default="out", metavar="DIR", help="output folder (default out/)")
    p.add_argument("--no-plots", dest="plots", action="store_false", help="skip the figures")
    figure_options.add_options(p)
    if multi_law:         # simulate: several laws' figures
        p.add_argument("--panels", action="store_true",
                       help="draw the figures with one column of axes per law (default: the laws overlaid)")
    p.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")


def _scenario(args):
    settings = {k: getattr(args, k) for k in scenario.OPTION_KEYS}
    return scenario.load(args.scenario, overrides=args.overrides, **settings)


def _have(module):
    return importlib.util.find_spec(module) is not None


def _usage_error(cmd, exc):
    print(f"auvpolar {cmd}: error: {exc}", file=sys.stderr)
    return EXIT_USAGE


class _Refused(ValueError):
    """A check before any work failed: the message starts with the thing checked."""


def _checks(args, scn, what):
    """Everything that can be refused before work: matplotlib, generated/, the output folder.
    Returns (out, created): whether this call created the folder."""
    if args.plots and not _have("matplotlib"):      # a plain `pip install .` has no plot extra: run without
        print(f"auvpolar {args.command}: warning: no matplotlib, so no {what} (pip install 'auvpolar[plot]'; "
              f"--no-plots silences this)", file=sys.stderr)
        args.plots = False
    try:
        gen = paths.generated_dir()
    except FileNotFoundError as exc:
        raise _Refused(f"generated: {exc}") from None
    if not (gen / "casadi").is_dir() or (scn.backend == "c" and not (gen / "c").is_dir()):
        raise _Refused(f"generated: {gen} is incomplete (no casadi/ or c/): run `make derive`")
    created = not Path(args.out).exists()
    return manifest.prepare(args.out), created


def _prepare_backend(scn, cmd):
    """Build the C library before any output exists, so a build failure leaves nothing behind."""
    if scn.backend != "c":
        return None
    from . import clib
    try:
        clib.load()
    except (RuntimeError, OSError, ValueError) as exc:
        print(f"auvpolar {cmd}: error: the c backend could not be built: {exc}", file=sys.stderr)
        return EXIT_STOPPED
    return None


def _argv(args):
    return ["auvpolar", *args.argv]


def _write_json(path, obj):
    atomic.write_text(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


def _start(args, cmd, what):
    """Validate and check everything; (scn, out) or an exit status."""
    try:
        try:
            registry.load()
        except (OSError, ValueError) as exc:
            raise _Refused(f"generated: {exc}") from None
        scn = _scenario(args)
        if cmd == "sweep" and len(scn.laws) != 1:
            raise scenario.ScenarioError("law", f"sweep takes one law, got {','.join(scn.laws)}")
        extra = _sweep_plan(args, scn) if cmd == "sweep" else None
        for one in (extra[2] if extra else [scn]):     # a dt or method the runs would ignore
            for law in one.laws:
                scenario.check_run(one.with_law(law))
        out, created = _checks(args, scn, what)
    except (scenario.ScenarioError, manifest.OutputError, _Refused) as exc:
        return _usage_error(cmd, exc)
    rc = _prepare_backend(scn, cmd)
    if rc is not None:
        if created:
            manifest.discard_if_empty(out)
        return rc
    return scn, out, extra


def _sweep_plan(args, scn):
    from . import sweep
    key, values = sweep.parse_vary(args.vary)
    return key, values, sweep.scenarios(scn, scn.laws[0], key, values)  # every value validated before any work


def cmd_simulate(args):
    try:                    # before _start: a bad --log writes nothing
        log_formats = logs.parse(args.log, always=("csv",))     # the CSV is simulate's own output
        logs.need_mcap(log_formats)
    except logs.LogOptionError as exc:
        return _usage_error("simulate", exc)
    started = _start(args, "simulate", "figures")
    if isinstance(started, int):
        return started
    scn, out, _ = started
    from . import html, report, simulation, summary
    several = len(scn.laws) > 1
    csv_of = {law: f"trajectory_{law}.csv" if several else "trajectory.csv" for law in scn.laws}
    json_of = {law: f"summary_{law}.json" if several else "summary.json" for law in scn.laws}
    page = html.planned("auvpolar simulate")       # None without the report extra (one warning)
    planned = [*csv_of.values(), *(json_of.values() if several else []), "summary.json", report.NAME,
               *(f for c in csv_of.values() for f in logs.planned(c, log_formats)), *([page] if page else [])]
    if args.plots:
        from . import figures as figs
        planned += figs.planned(args.formats)
    manifest.begin(out, "simulate", planned)
    summaries, runs, written, status = [], [], [], EXIT_OK
    for law in scn.laws:
        one = scn.with_law(law)
        res = simulation.run(one, law, progress=args.progress)
        cols = simulation.derived(res, one)
        summ = summary.summarize(res, cols, one)
        simulation.write_csv(out / csv_of[law], cols)
        written.append(csv_of[law])
        written += logs.write_run(out, csv_of[law], cols, res, log_formats)
        if several:
            _write_json(out / json_of[law], summary.jsonable(summ))
        summaries.append(summ)
        runs.append((law, cols))
        print(f"{law} ({res.backend}): {res.status}, t = {summ.t_end:.6g} s, e = {summ.final_polar['e']:.3g} m, "
              f"phi = {summ.phi_end:.3g} rad; wrote {out / csv_of[law]}")
        if res.status is RunStatus.INTERRUPTED:
            print(f"auvpolar simulate: {law}: interrupted at t = {summ.t_end:.6g} s; the samples so far are in "
                  f"{out / csv_of[law]}", file=sys.stderr)
            status = res.status.exit_code
            break
        if not res.ok:
            print(f"auvpolar simulate: {law}: {res.message}", file=sys.stderr)
            status = res.status.exit_code
    laws_run = [s.law for s in summaries]
    index = summary.jsonable(summaries[0]) if not several else {
        "laws": laws_run, "runs": [summary.jsonable(s) for s in summaries]}
    _write_json(out / "summary.json", index)
    figures = []
    if args.plots and status != EXIT_INTERRUPTED:
        figures = figs.run_figures(runs, out, formats=args.formats, style=args.figure_style,
                                   limits=figs.thrust_limits(scn), panels=args.panels)
    summary_files = [json_of[law] for law in laws_run]
    entry = {"argv": _argv(args), "laws": laws_run, "settings": scn.settings(), "summaries": summary_files,
             "figures": figures, "files": [*written, *(summary_files if several else []), "summary.json", *figures,
                                           report.NAME, *([page] if page else [])]}
    entries = {**manifest.complete(out), "simulate": entry}    # what both reports are drawn from
    report.write(out, entries)
    if page:
        html.write_run(out, entries)
    manifest.finish(out, "simulate", entry)
    print(f"wrote {out / 'summary.json'}, {out / report.NAME}" + (f" and {len(figures)} figures" if figures else ""))
    return status


def cmd_sweep(args):
    started = _start(args, "sweep", "plot")
    if isinstance(started, int):
        return started
    scn, out, (key, values, scns) = started
    from . import html, report, sweep
    law = scn.laws[0]
    stem = f"sweep_{key}_{law}"
    csv_name = f"{stem}.csv"
    plot_names = [f"{stem}.{f}" for f in args.formats] if args.plots else []
    page = html.planned("auvpolar sweep")
    manifest.begin(out, "sweep", [csv_name, *plot_names] + ([page] if page else []))
    rows = sweep.run(scn, law, key, values, progress=args.progress, scns=scns)
    interrupted = any(r["status"] is RunStatus.INTERRUPTED for r in rows)
    sweep.write_csv(rows, out / csv_name)
    written = [csv_name]
    if plot_names and not interrupted:
        from . import figures
        written += figures.sweep_plot(rows, key, law, out / stem, reference=sweep.reference(scn, law, key),
                                      formats=args.formats, style=args.figure_style)
    plots = [p for p in plot_names if p in written]
    entry = {"argv": _argv(args), "law": law, "key": key, "values": values[:len(rows)], "settings": scn.settings(),
             "csv": csv_name, "plot": plots[0] if plots else None, "plots": plots, "files": written}
    entries = manifest.complete(out)
    if page:                         # as REPORT.md below: a run entry's files may be gone, the sweep is not
        try:
            html.write_run(out, {**entries, "sweep": entry})
            written.append(page)
        except (OSError, ValueError, KeyError) as exc:
            print(f"auvpolar sweep: warning: {out / page} not written: {exc}", file=sys.stderr)
    manifest.finish(out, "sweep", entry)
    if "simulate" in entries:        # the report is built from the manifest: keep it in step with it
        try:
            report.write(out, {**entries, "sweep": {**entry, "complete": True}})
        except (OSError, ValueError, KeyError) as exc:
            print(f"auvpolar sweep: warning: {out / report.NAME} not updated: {exc}", file=sys.stderr)
    print(f"{'value':>10} {'status':>13} {'e_end':>10} {'phi_end':>10} {'e_rate':>8} {'phi_rate':>8}")
    for r in rows:
        fmt = (lambda x: "none" if x is None else f"{x:.3g}")
        print(f"{r['value']:>10.4g} {r['status']:>13} {fmt(r['e_end']):>10} {fmt(r['phi_end']):>10} "
              f"{fmt(r['e_rate']):>8} {fmt(r['phi_rate']):>8}")
    ref = sweep.reference(scn, law, key)
    if ref:
        print(f"reference: {ref[1]} = {ref[0]:.4g} ({ref[2]})")
    print("wrote " + ", ".join(str(out / p) for p in written))
    if interrupted:
        print(f"auvpolar sweep: interrupted at {key} = {rows[-1]['value']:.4g}; the rows so far are in "
              f"{out / csv_name}", file=sys.stderr)
        return RunStatus.INTERRUPTED.exit_code
    bad = [r for r in rows if not r["status"].ok]
    for r in bad:
        print(f"auvpolar sweep: {key} = {r['value']:.4g}: stopped ({r['status']})", file=sys.stderr)
    return max([EXIT_OK, *(r["status"].exit_code for r in bad)])


def keys_text():
    """The table of scenario keys (scenario.keys()): key, table, unit, allowed values, default."""
    rows = [("key", "table", "unit", "allowed", "default")] + scenario.key_rows()
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    return "\n".join("  ".join([*(c.ljust(w) for c, w in zip(r[:4], widths, strict=True)), r[4]]).rstrip()
                     for r in rows)


def _keys_epilog():
    try:
        return KEYS_EPILOG + keys_text()
    except (OSError, ValueError) as exc:        # no generated folder yet: the help still prints
        return f"scenario keys: not available ({exc})"


def cmd_keys(args):
    try:
        print(keys_text())
    except (OSError, ValueError) as exc:
        return _usage_error("keys", f"generated: {exc}")
    return EXIT_OK


KEYS_EPILOG = ("scenario keys (--set KEY=VALUE, or TABLE.KEY=VALUE; in a TOML file under [TABLE]):\n\n")


def add_simulate(sub):
    p = sub.add_parser("simulate", help="integrate the closed loop, write trajectories, summaries, figures, REPORT.md",
                       description="Integrate the closed loop (Section 4 unless --scenario) and write "
                                   "trajectory.csv, summary.json, the paper's Figures 3-7 and REPORT.md "
                                   "(with several laws: "
                                   "trajectory_LAW.csv and summary_LAW.json each, summary.json holding them all), "
                                   "recorded in manifest.json. "
                                   f"Exit {EXIT_OK}: done; {EXIT_STOPPED}: a run was stopped (stiff, non-finite); "
                                   f"{EXIT_USAGE}: bad input, nothing written; "
                                   f"{EXIT_INTERRUPTED}: interrupted, the samples so far written.",
                       epilog=_keys_epilog(), formatter_class=argparse.RawDescriptionHelpFormatter)
    _common(p)
    p.add_argument("--log", default="csv", metavar="FORMATS", help=LOG_HELP)
    p.set_defaults(func=cmd_simulate)


LOG_HELP = ("comma-separated, of csv, mcap (default csv): csv is trajectory*.csv and its units, "
            "trajectory*.units.json (always written); mcap adds trajectory*.mcap for Foxglove Studio and "
            f"PlotJuggler (the {logs.EXTRA} extra; docs/logs.md)")


def add_sweep(sub):
    p = sub.add_parser("sweep", help="one simulation per value of one key: a CSV and a plot",
                       description="One simulation per value of KEY: writes sweep_KEY_LAW.csv and .png, recorded in "
                                   "manifest.json (a sweep replaces the folder's previous sweep). "
                                   f"Exit {EXIT_OK}: done; {EXIT_STOPPED}: some run was stopped; "
                                   f"{EXIT_USAGE}: bad input, nothing written; "
                                   f"{EXIT_INTERRUPTED}: interrupted, the rows so far written.",
                       epilog=_keys_epilog(), formatter_class=argparse.RawDescriptionHelpFormatter)
    _common(p, multi_law=False)
    from .campaign.config import SWEEP_VARY, VARY_FORM  # both --vary spellings, written once
    p.add_argument("--vary", required=True, metavar=SWEEP_VARY,
                   help=f"COUNT evenly spaced values from START to STOP, e.g. k2=0.5:3.0:26 (campaign's --vary, "
                        f"{VARY_FORM}, draws at random instead)")
    p.set_defaults(func=cmd_sweep)


def add_keys(sub):
    p = sub.add_parser("keys", help="list the scenario keys with their units, allowed values and defaults")
    _generated_option(p)
    p.set_defaults(func=cmd_keys)


def cmd_export_fmu(args):
    """An FMI co-simulation FMU of one law (auvpolar.fmu); start values from the scenario."""
    from . import fmu
    try:
        try:
            reg = registry.load()
        except (OSError, ValueError) as exc:
            raise fmu.FmuError(f"generated: {exc}") from None
        if args.law not in reg.law_ids:
            raise fmu.FmuError(f"law: unknown {args.law!r} (known: {', '.join(reg.law_ids)})")
        # the FMU is the generated C, the closed loop its RK4: those are the defaults here, and a
        # scenario that asks for another backend or method is refused by name (fmu.build)
        given = scenario.apply_overrides(scenario.read_toml(args.scenario) if args.scenario else {}, args.overrides)
        settings = {"law": args.law, "backend": None if "backend" in given else "c",
                    "method": None if "method" in given or args.kind != "closed-loop" else "rk4"}
        scn = scenario.load(args.scenario, overrides=args.overrides, **settings)
        model_id = fmu.build(args.law, args.kind, args.out, scn, fmi=args.fmi)
    except (fmu.FmuError, scenario.ScenarioError) as exc:
        return _usage_error("export-fmu", exc)
    except fmu.BuildError as exc:
        print(f"auvpolar export-fmu: error: {exc}", file=sys.stderr)
        return EXIT_STOPPED
    print(f"wrote {args.out} ({model_id}, FMI {args.fmi}.0 co-simulation, {args.kind})")
    return EXIT_OK


def add_export_fmu(sub):
    from .fmu.export import VERSIONS
    from .fmu.variables import KINDS
    p = sub.add_parser("export-fmu", help="an FMI co-simulation FMU (2.0 or 3.0) of one law, from the generated C",
                       description="Build an FMI co-simulation FMU of one law (docs/fmu.md): kind controller "
                                   "(state and law inputs in, tau out) or closed-loop (the plant under the law, "
                                   "RK4 with the fixed step dt inside). Parameters, gains, start values, the "
                                   "default experiment and the thrust limits (tau_u_max, ...) come from the scenario "
                                   "(default: Section 4); a setting the FMU cannot build in (a current, noise, "
                                   "sampled control, tolerances, ...) is refused by name. Needs a C "
                                   "compiler (gcc, or $CC). Exit 2 for bad input (nothing written), 1 when the "
                                   "compiler fails.")
    _generated_option(p)
    p.add_argument("--law", required=True, help=f"one of {_law_list()}")
    p.add_argument("--kind", choices=KINDS, default="closed-loop", help="what the FMU holds (default closed-loop)")
    p.add_argument("--fmi", choices=VERSIONS, default=VERSIONS[0], help="FMI version (default 2: 2.0)")
    _scenario_options(p, "dt=1e-2")
    p.add_argument("--out", required=True, metavar="FILE", help="the .fmu to write, e.g. paper.fmu")
    p.set_defaults(func=cmd_export_fmu)


def _draw_options(p):
    """--vary, --mismatch and --conditions: what a campaign draws and under which conditions (campaign, tune)."""
    from .campaign.config import CONDITIONS, DISTRIBUTIONS, SWEEP_VARY, VARY_FORM
    p.add_argument("--vary", action="append", default=[], metavar=VARY_FORM,
                   help="a start key drawn at random per trajectory (repeatable); DIST "
                        + ", ".join(DISTRIBUTIONS.values()) + f" (sweep's --vary, {SWEEP_VARY}, steps evenly instead)")
    p.add_argument("--mismatch", default="0.2", metavar="M",
                   help="|M| < 1: each parameter's truth = nominal (1 + delta), delta drawn in [-|M|, |M|] "
                        "(default 0.2)")
    p.add_argument("--conditions", default=",".join(CONDITIONS),
                   help=f"comma-separated, of {', '.join(CONDITIONS)} (default: all of them)")


def cmd_campaign(args):
    from .campaign import command
    return command.main(args)


def add_campaign(sub):
    """`auvpolar campaign` (src/auvpolar/campaign/): many trajectories on Dask, Parquet rows per chunk."""
    from .campaign.config import MAX_WAIT, WORKER_TIMEOUT
    p = sub.add_parser("campaign", help="many trajectories x laws x plant conditions on Dask, to Parquet",
                       description="Run SAMPLES trajectories per law and condition, their starts drawn by --vary from "
                                   "(--seed, trajectory index), one Dask task per chunk, each chunk written to "
                                   "DIR/chunks/*.parquet as it finishes; DIR/campaign.json holds the configuration; "
                                   "then DIR/CAMPAIGN.md and the figures. Exit 0: done; 1: a chunk failed (the "
                                   "finished ones kept); 2: bad input, nothing written; 130: interrupted (the "
                                   "finished chunks kept; --resume continues).")
    _generated_option(p)
    _scenario_options(p, "t_final=10")
    p.add_argument("--law", help=f"{_law_list()}, comma-separated (default: the spec's first)")
    p.add_argument("--samples", required=True, metavar="N", help="trajectories per law and condition")
    _draw_options(p)
    p.add_argument("--seed", help="integer >= 0: the draws, the noise and the current (default: the scenario's "
                                   "seed, else 0)")
    p.add_argument("--chunk", default="250", metavar="N", help="trajectories per task (default 250)")
    p.add_argument("--out", required=True, metavar="DIR", help="the campaign's folder")
    p.add_argument("--scheduler", metavar="ADDRESS", help="tcp://HOST:PORT of a running `dask scheduler` "
                                                           "(default: a LocalCluster here)")
    p.add_argument("--workers", metavar="K", help="LocalCluster worker processes (default: the cores)")
    p.add_argument("--worker-timeout", dest="worker_timeout", metavar="SECONDS",
                   help=f"with --scheduler: how long to wait for its first worker, in (0, {MAX_WAIT:g}] "
                        f"(default {WORKER_TIMEOUT:g})")
    p.add_argument("--resume", action="store_true", help="continue the campaign DIR holds (same arguments)")
    p.add_argument("--log", metavar="FORMATS", help=CAMPAIGN_LOG_HELP)
    p.add_argument("--sweep", action="append", default=[], metavar="NAME=START:STOP:COUNT",
                   help="instead of the conditions: one campaign per value of the current's speed (current, m/s "
                        "along x) or of the mismatch (mismatch, |delta|), every law on the same draws, then "
                        "DIR/ROBUSTNESS.md and robustness_NAME.png (repeatable)")
    p.add_argument("--no-plots", dest="plots", action="store_false", help="skip the figures")
    figure_options.add_options(p)
    p.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    p.set_defaults(func=cmd_campaign)


CAMPAIGN_LOG_HELP = ("comma-separated, of csv, mcap: after the campaign, re-run its first trajectories of every law "
                     "and condition one by one and write each to DIR/logs/ as CSV (with its units) or MCAP (the "
                     f"{logs.EXTRA} extra; docs/logs.md) (default: none)")


def cmd_tune(args):
    from .tune import command
    return command.main(args)


def add_tune(sub):
    """`auvpolar tune` (src/auvpolar/tune/): a law's gains searched against a campaign objective."""
    p = sub.add_parser("tune", help="search a law's gains against a campaign objective (Optuna, campaigns on Dask)",
                       description="Search the gains of --law, each log-uniform in its range, with Optuna's TPE "
                                   "sampler: every trial a campaign (success = station kept) on the draws of "
                                   "--seed; the best gains then run on the draws of --test-seed. Score: the worst "
                                   "condition's success, then the median arrival, then the median energy. Writes "
                                   "DIR/TUNE.md, DIR/trials.csv and DIR/tuned.toml. Exit 0: done; 1: no trial "
                                   "completed or a campaign failed; 2: bad input, nothing written; 130: "
                                   "interrupted (the trials kept: the same command continues).")
    _generated_option(p)
    _scenario_options(p, "t_final=30")
    p.add_argument("--law", required=True, help=f"the law to tune, one of {_law_list()}")
    p.add_argument("--gains", help="comma-separated gains to tune (default: all of the law's gains)")
    p.add_argument("--range", action="append", default=[], metavar="NAME=LO:HI",
                   help="a tuned gain's range, 0 < LO < HI, searched on a log scale (repeatable; default: the "
                        "scenario's value / 10 to its value x 10)")
    p.add_argument("--samples", required=True, metavar="N", help="starts per condition in each trial's campaign")
    _draw_options(p)
    p.add_argument("--trials", required=True, metavar="K", help="trials in all (a re-run continues to K)")
    p.add_argument("--seed", default="1", help="integer >= 0: the training draws and the sampler's seed (default 1)")
    p.add_argument("--test-seed", dest="test_seed", help="integer >= 0, not --seed: the report's draws (default "
                                                         "--seed + 1)")
    p.add_argument("--chunk", default="250", metavar="N", help="trajectories per Dask task (default 250)")
    p.add_argument("--workers", metavar="K", help="LocalCluster worker processes (default: the cores)")
    p.add_argument("--out", required=True, metavar="DIR", help="the tune's folder")
    p.set_defaults(func=cmd_tune)


COMMANDS = [add_derive, add_verify, add_simulate, add_sweep, add_keys, add_export_fmu, add_campaign, add_tune]


DESCRIPTION = ("Bring a model and its control laws in one spec file: derive proofs, CasADi and C code from it, "
               "verify the proof obligations, simulate, sweep a key, export an FMU and run campaigns.")
EPILOG = "`auvpolar COMMAND --help` gives each command's options and exit status."


class _Parser(argparse.ArgumentParser):
    """argparse under the command line's rules, for the top level and (as argparse builds subparsers with
    their parent's class) every subcommand: no prefix matching of options, the nearest known name for a
    mistyped command, choice or option, and errors as `auvpolar CMD: error: ...` after CMD's usage, exit 2."""

    def __init__(self, *args, allow_abbrev=False, **kwargs):
        super().__init__(*args, allow_abbrev=allow_abbrev, **kwargs)

    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")

    def _check_value(self, action, value):
        if action.choices is not None and value not in action.choices:
            known = [str(c) for c in action.choices]
            raise argparse.ArgumentError(action, f"invalid choice: {value!r}{_did_you_mean(str(value), known)} "
                                                 f"(choose from {', '.join(known)})")

    def parse_known_args(self, args=None, namespace=None):
        # a subcommand names an unknown option before it reports a missing one (--lw, not "--law is required")
        if args is not None and self._subparsers is None:
            tokens = list(args)[:list(args).index("--")] if "--" in args else list(args)
            unknown = [t for t in tokens
                       if t.startswith("--") and t.split("=", 1)[0] not in self._option_string_actions]
            if unknown:
                self.unrecognized(unknown)
        return super().parse_known_args(args, namespace)

    def unrecognized(self, extras):
        """The error for arguments no option of this parser takes."""
        known = [s for s in self._option_string_actions if s.startswith("--")]
        hints = [f"{a.split('=', 1)[0]}{_did_you_mean(a.split('=', 1)[0], known)}"
                 for a in extras if a.startswith("-") and _did_you_mean(a.split("=", 1)[0], known)]
        self.error(f"unrecognized arguments: {' '.join(extras)}" + (f" ({'; '.join(hints)})" if hints else ""))


def _did_you_mean(name, known):
    """': did you mean X?' naming the known names `name` is a prefix of (which argparse no longer takes
    as abbreviations), else the closest one (difflib); '' when none is near."""
    close = [k for k in known if k.startswith(name) and k != name][:3] or difflib.get_close_matches(name, known, n=1)
    return f": did you mean {' or '.join(close)}?" if close else ""


def parser():
    """The whole command line: the top level and one subparser per entry of COMMANDS."""
    from . import __version__
    ap = _Parser(prog="auvpolar", description=DESCRIPTION, epilog=EPILOG)
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND", title="commands")
    for add in COMMANDS:
        add(sub)
    return ap, sub


def _chosen_generated(argv):
    """--generated DIR, read before the parser is built: the help texts list DIR's laws and keys."""
    pre = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    pre.add_argument("--generated")
    known, _ = pre.parse_known_args(argv)
    return known.generated


def main(argv=None):
    argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
    paths.use(_chosen_generated(argv))
    try:
        ap, sub = parser()
        args, extras = ap.parse_known_args(argv)
        if extras:           # the subcommand's own usage and options, not the top level's
            sub.choices[args.command].unrecognized(extras)
        args.argv = argv
        try:
            return args.func(args)
        except KeyboardInterrupt:        # Ctrl-C outside a run's own handling: every file written is complete
            print(f"auvpolar {args.command}: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
    finally:
        paths.use(None)
