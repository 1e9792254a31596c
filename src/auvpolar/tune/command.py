"""`auvpolar tune`: search a law's gains against a campaign objective (objective.py) with Optuna's
TPE sampler, the campaigns on Dask as the inner loop; train on one seed's draws, report on another's.

    DIR/tune.json          the configuration (its identity: a re-run with the same one continues)
    DIR/study.journal      Optuna's journal: every trial, appended as it ends (resumable)
    DIR/trials/NNNN/       trial NNNN's campaign (the train seed's draws)
    DIR/test/NNNN/         the best trial NNNN's gains on the test seed's draws
    DIR/TUNE.md, DIR/trials.csv, DIR/tuned.toml   the report, every trial, the tuned scenario

Exit status: 0 done; 1 every trial failed or a campaign failed; 2 bad input, nothing written;
130 Ctrl-C (the finished trials kept: the same command continues to --trials in all).
"""
import importlib.util
import json
import os
import sys
from pathlib import Path

from .. import atomic, paths, registry, scenario
from ..result import EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE
from . import objective, report, space

EXIT_FAILED = 1
NEEDS = ("optuna", "dask", "distributed", "pyarrow")
HINT = "pip install 'auvpolar[tune]'"
CONFIG = "tune.json"
JOURNAL = "study.journal"
STUDY = "tune"
MAX_TRIALS = 100000


def _error(msg, code=EXIT_USAGE):
    print(f"auvpolar tune: error: {msg}", file=sys.stderr)
    return code


def _int(flag, value, lo, hi):
    try:
        n = int(str(value).strip())
    except ValueError:
        raise space.TuneError(flag, f"must be an integer in [{lo}, {hi}], got {value!r}") from None
    if not lo <= n <= hi:
        raise space.TuneError(flag, f"must be an integer in [{lo}, {hi}], got {n}")
    return n


def _settings(args):
    """Every check of the arguments (nothing written): (Setup, tune.json's dict, GainRanges, law, trials, scenario)."""
    from ..campaign import chunk, config
    try:
        reg = registry.load()
    except (OSError, ValueError) as exc:
        raise space.TuneError("--generated", str(exc)) from None
    if not args.law or "," in args.law:
        raise space.TuneError("--law", f"one law to tune, one of {', '.join(reg.law_ids)}")
    if args.law not in reg.law_ids:
        raise space.TuneError("--law", f"{args.law!r} is not a law of {paths.generated_dir()} "
                              f"({', '.join(reg.law_ids)})")
    law = reg.law(args.law)
    trials = _int("--trials", args.trials, 1, MAX_TRIALS)
    seed = _int("--seed", args.seed, 0, config.SEED_MAX)
    test_seed = seed + 1 if args.test_seed is None else _int("--test-seed", args.test_seed, 0, config.SEED_MAX)
    if test_seed == seed:
        raise space.TuneError("--test-seed", f"must differ from --seed {seed}: the report's draws are not the "
                              f"tuning's")
    scenario_path = None if args.scenario is None else os.path.abspath(args.scenario)
    cfg = config.build(scenario_path, args.overrides, laws=args.law, samples=args.samples, vary=args.vary,
                       mismatch=args.mismatch, seed=seed, conditions=args.conditions, chunk=args.chunk)
    chunk.check_conditions(cfg)
    scn = cfg.scn().with_law(args.law)
    names = [n.strip() for n in args.gains.split(",")] if args.gains else None
    rng = space.ranges(law, scn, args.range, names)
    setup = objective.Setup(scenario=scenario_path, overrides=tuple(args.overrides), law=args.law,
                            conditions=",".join(cfg.conditions), samples=cfg.samples,
                            vary=tuple(v.text() for v in cfg.vary), mismatch=cfg.mismatch, chunk=cfg.chunk,
                            t_final=scn.t_final)
    identity = {"setup": setup.__dict__ | {"overrides": list(setup.overrides), "vary": list(setup.vary)},
                "ranges": [r.text() for r in rng], "seed": seed, "test_seed": test_seed,
                "sampler_seed": seed, "spec": config.spec_digest(paths.generated_dir())}
    return setup, identity, rng, law, trials, scn


def main(args):
    missing = [m for m in NEEDS if importlib.util.find_spec(m) is None]
    if missing:
        return _error(f"tune needs {', '.join(missing)}: {HINT}")
    from ..campaign import config, engine, store
    try:
        setup, identity, rng, law, trials, scn = _settings(args)
        out = Path(os.path.abspath(args.out))
        if out.exists() and not out.is_dir():
            raise space.TuneError("--out", f"{out} is a file, not a folder")
        if (out / CONFIG).exists():
            old = json.loads((out / CONFIG).read_text())
            if old != identity:
                diff = sorted(k for k in set(old) | set(identity) if old.get(k) != identity.get(k))
                raise space.TuneError("--out", f"{out} holds another tune (differs in {', '.join(diff)}): give "
                                      f"another folder")
        elif out.exists() and any(out.iterdir()):
            raise space.TuneError("--out", f"{out} is not empty and holds no {CONFIG}: give a new folder")
        workers = _int("--workers", args.workers, 1, 4096) if args.workers is not None else os.cpu_count()
    except (space.TuneError, config.CampaignError, scenario.ScenarioError) as exc:
        return _error(exc)
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend
    out.mkdir(parents=True, exist_ok=True)
    atomic.write_text(out / CONFIG, json.dumps(identity, indent=2, sort_keys=True) + "\n")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = JournalStorage(JournalFileBackend(str(out / JOURNAL)))
    study = optuna.create_study(study_name=STUDY, storage=storage, direction="minimize", load_if_exists=True,
                                sampler=optuna.samplers.TPESampler(seed=identity["sampler_seed"]))
    done = [t for t in study.trials if t.state in (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)]
    generated = paths.generated_dir()
    client = engine.connect(None, workers)
    try:
        if not done and scn.gains:      # trial 0: the scenario's own gains, the point every tune starts from
            study.enqueue_trial({r.name: scn.gains[r.name] for r in rng}, skip_if_exists=True)

        def run_trial(trial):
            gains = {r.name: trial.suggest_float(r.name, r.lo, r.hi, log=True) for r in rng}
            broken = space.violated(law, scn.params, {**scn.gains, **gains})
            if broken:
                trial.set_user_attr("violated", broken)
                raise optuna.TrialPruned("; ".join(broken))
            stats = objective.evaluate(client, setup, gains, out / "trials" / f"{trial.number:04d}", identity["seed"],
                                       generated)
            trial.set_user_attr("stats", {c: s.__dict__ for c, s in stats.items()})
            return objective.loss(stats, setup)

        left = trials - len(done)
        print(f"tune {setup.law}: {len(rng)} gains, {len(done)} of {trials} trials done, campaigns of "
              f"{setup.samples} x {len(setup.conditions.split(','))} conditions on {engine.threads(client)} workers",
              file=sys.stderr)
        try:
            if left > 0:
                study.optimize(run_trial, n_trials=left, catch=())
        except KeyboardInterrupt:
            report.write(out, study, setup, rng, law, identity, scn, test=None)
            return _error(f"interrupted; the finished trials are kept in {out / JOURNAL} (run the same command "
                          f"again to continue)", EXIT_INTERRUPTED)
        complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
        if not complete:
            return _error("no trial completed (every point broke the law's conditions?)", EXIT_FAILED)
        best = study.best_trial
        test = objective.evaluate(client, setup, dict(best.params), out / "test" / f"{best.number:04d}",
                                  identity["test_seed"], generated)
    except KeyboardInterrupt:
        return _error("interrupted; the finished trials are kept (run the same command again to continue)",
                      EXIT_INTERRUPTED)
    except (store.FolderError, OSError) as exc:
        return _error(f"a trial's campaign folder: {exc}", EXIT_FAILED)
    except Exception as exc:             # a campaign's task failed: the finished trials stay in the journal
        return _error(f"a trial's campaign failed: {type(exc).__name__}: {exc}; the finished trials are kept",
                      EXIT_FAILED)
    finally:
        engine.close(client)
    written = report.write(out, study, setup, rng, law, identity, scn, test=test)
    print("wrote " + ", ".join(str(out / w) for w in written))
    return EXIT_OK
