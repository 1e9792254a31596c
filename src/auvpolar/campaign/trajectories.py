"""`campaign --log`: a few of the campaign's trajectories as logs (docs/logs.md).

    trajectories.write(out, cfg, ("csv", "mcap"))    # DIR/logs/LAW__CONDITION__INDEX.csv, .units.json, .mcap

The Parquet rows hold metrics, not samples. For every law and condition, the trajectories of index
0 .. LOG_RUNS-1 (random draws, the same starts in every law and condition) are run again one by one
through truth's single run (chunk.simulate: the inputs, seed and index of their rows) and written as
`simulate` writes a run (simulation.derived's columns, logs.write_run). A truth run records the
applied tau only, so these files have no commanded wrench.
"""
from .. import logs, registry, simulation, truth
from ..result import RunResult, RunStatus
from . import chunk

LOG_RUNS = 3
FOLDER = "logs"


def stem(law, condition, index):
    return f"{law}__{condition}__{index}"


def run_result(law, condition, index, samples, controls, res):
    """The RunResult of one re-run trajectory (the true state at the samples, the applied tau beside it)."""
    n_tau = len(registry.load().forces)
    status = RunStatus.from_c(res.status, truth.lib().lib.c, res.arrived)
    return RunResult(law, "c", samples[:, 0].copy(), samples[:, 1:].copy(), status,
                     f"campaign trajectory {index} of {law} under {condition}: {status} at t = {res.t_end:.6g} s",
                     None, tau_applied=controls[:, 1:1 + n_tau].copy())


def write(out, cfg, formats):
    """The logs of the first LOG_RUNS trajectories of every law and condition into out/FOLDER; returns
    their paths relative to `out`."""
    if not formats:
        return []
    folder = out / FOLDER
    folder.mkdir(exist_ok=True)
    written = []
    for law in cfg.laws:
        scn = cfg.scn().with_law(law)
        for cond in cfg.conditions:
            for i in range(min(LOG_RUNS, cfg.samples)):
                samples, controls, res, _ = chunk.simulate(cfg, scn, law, cond, i)
                run = run_result(law, cond, i, samples, controls, res)
                cols = simulation.derived(run, scn)
                csv_name = stem(law, cond, i) + ".csv"
                if "csv" in formats:
                    simulation.write_csv(folder / csv_name, cols)
                    written.append(csv_name)
                written += logs.write_run(folder, csv_name, cols, run, formats, condition=cond, index=i,
                                          seed=cfg.seed, campaign=cfg.spec_hash)
    return [f"{FOLDER}/{name}" for name in written]
