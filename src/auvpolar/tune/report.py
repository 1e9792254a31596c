"""A tune's outputs, from its Optuna study: TUNE.md (the best gains, train beside test, the trials),
trials.csv (every trial) and tuned.toml (the scenario with the tuned gains, saying where they came
from). Written atomically; a tune interrupted before its test campaign writes them without the test.
"""
import csv
import io
import math

from .. import atomic, scenario

NAME = "TUNE.md"
TRIALS = "trials.csv"
TUNED = "tuned.toml"


def _fmt(x, spec=".4g"):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "inf" if v == math.inf else "-inf" if v == -math.inf else repr(v)
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'


def scenario_toml(scn, gains, header):
    """A scenario file of `scn`'s every value with `gains` in [gains], `header` as its comment lines;
    read back by scenario.load it gives the same values (tests/test_tune.py)."""
    ks = scenario.keys()
    values = {**scn.values(), **gains}
    tables = {}
    for key, value in values.items():
        tables.setdefault(ks.table_of[key], {})[key] = value
    lines = [f"# {h}" for h in header] + [f'name = "tuned-{scn.laws[0]}"', ""]
    for table, kv in tables.items():
        lines.append(f"[{table}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in kv.items()]
        lines.append("")
    return "\n".join(lines)


def _stats_rows(stats):
    return [[c, f"{100 * s['success']:.1f} %", f"{100 * s['first_passage']:.1f} %", _fmt(s["median_arrival"], ".3g"),
             _fmt(s["median_energy"], ".3g")] for c, s in stats.items()]


def _table(head, rows):
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head), *("| " + " | ".join(r) + " |" for r in rows)]


def write(out, study, setup, rng, law, identity, scn, test):
    """TUNE.md, trials.csv and (once a trial completed) tuned.toml into `out`; the names written."""
    import optuna
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    pruned = [t for t in study.trials if t.state == optuna.trial.TrialState.PRUNED]
    head = ["number", "state", "loss", *(r.name for r in rng), "worst success", "violated"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)
    for t in study.trials:
        stats = t.user_attrs.get("stats", {})
        worst = min((s["success"] for s in stats.values()), default=math.nan)
        w.writerow([t.number, t.state.name, "" if t.value is None else repr(t.value),
                    *(repr(t.params.get(r.name, math.nan)) for r in rng), repr(worst),
                    "; ".join(t.user_attrs.get("violated", ()))])
    atomic.write_text(out / TRIALS, buf.getvalue())
    written = [TRIALS]
    lines = [f"# Tune of the {law.id} law", "",
             f"{len(complete)} trials completed, {len(pruned)} refused by the law's conditions, of "
             f"{len(study.trials)} started. Each trial: a campaign of {setup.samples} starts per condition "
             f"({setup.conditions}), drawn {', '.join(setup.vary) or 'nothing'}, mismatch {setup.mismatch:g}, "
             f"scenario {setup.scenario or 'Section 4'}"
             + (f" with {' '.join(setup.overrides)}" if setup.overrides else "")
             + f"; trained on seed {identity['seed']}, reported on seed {identity['test_seed']} (other draws, "
             f"noise and current); Optuna TPE, sampler seed {identity['sampler_seed']}. Score (lower is "
             f"better): 1 - the worst condition's success (station kept), then the median arrival, then the "
             f"median energy (src/auvpolar/tune/objective.py).", ""]
    if not complete:
        atomic.write_text(out / NAME, "\n".join(lines + ["No trial completed."]) + "\n")
        return [NAME, *written]
    best = study.best_trial
    start = study.trials[0]
    lines += ["## Best gains", "", f"Trial {best.number}, score {best.value:.6g} (trial 0, the scenario's "
              f"gains: {_fmt(start.value, '.6g')}).", ""]
    lines += _table(["gain", "tuned", "scenario's", "searched"],
                    [[r.name, f"{best.params[r.name]:.6g}", f"{scn.gains[r.name]:.6g}",
                      f"{r.lo:.4g} to {r.hi:.4g} (log)"] for r in rng])
    lines += ["", f"## Train (seed {identity['seed']}) and test (seed {identity['test_seed']})", ""]
    cols = ["condition", "success (station kept)", "first passage", "median arrival (s, t_final if not kept)",
            "median energy (N^2 s)"]
    lines += ["Train:", "", *_table(cols, _stats_rows(best.user_attrs["stats"])), ""]
    if test is not None:
        lines += ["Test:", "", *_table(cols, _stats_rows({c: s.__dict__ for c, s in test.items()})), ""]
    else:
        lines += ["Test: not run (the tune was interrupted; run the same command again).", ""]
    top = sorted(complete, key=lambda t: t.value)[:10]
    lines += ["## The ten best trials", "",
              *_table(["trial", "score", *(r.name for r in rng)],
                      [[str(t.number), f"{t.value:.6g}", *(f"{t.params[r.name]:.4g}" for r in rng)] for t in top])]
    atomic.write_text(out / NAME, "\n".join(lines) + "\n")
    written.insert(0, NAME)
    header = [f"The {law.id} law's gains tuned by `auvpolar tune` (trial {best.number} of {len(study.trials)}, "
              f"train seed {identity['seed']}, test seed {identity['test_seed']}, sampler seed "
              f"{identity['sampler_seed']}): {out / NAME} has the train and test tables.",
              "Written by auvpolar tune; every other value is the tuned scenario's own."]
    atomic.write_text(out / TUNED, scenario_toml(scn, {r.name: best.params[r.name] for r in rng}, header) + "\n")
    written.append(TUNED)
    return written
