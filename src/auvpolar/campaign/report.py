"""CAMPAIGN.md and the figures of a campaign folder, read back from its Parquet chunks.

    report.table(out)       # {(law, condition): {"n", "success", MEDIAN_ARRIVAL, "peak_tau", ...}}
    report.write(out)       # CAMPAIGN.md (+ the figures of figures.py)

Only the columns a figure needs are read, chunk by chunk, so the report never holds whole rows.
figures.py imports nothing of this module (write() imports it, when plots are asked for).
"""
import math
from pathlib import Path

import numpy as np

from .. import atomic
from ..result import RunStatus
from . import store

NAME = "CAMPAIGN.md"
# the median of t_arrival over the runs that arrived only (the others have none): the key of table()'s
# rows and CAMPAIGN.md's column heading, both saying so
MEDIAN_ARRIVAL = "median_arrival_of_arrived"
MEDIAN_ARRIVAL_HEADING = "median arrival of the arrived (s)"


def _peak_columns(schema):
    return [n for n in schema.names if n.startswith("peak_tau")]


def table(out):
    schema = store.dataset(out).schema
    peaks = _peak_columns(schema)
    cols = store.columns_by_group(out, ["arrived", "t_arrival", "n_held", "status", *peaks])
    # the status column holds the C status's name, lower case, without ERR_ (campaign/chunk.py)
    runaway, stiff = (m.c_name.removeprefix("ERR_").lower() for m in (RunStatus.RUNAWAY, RunStatus.STIFF))
    rows = {}
    for key, c in cols.items():
        arrived = c["arrived"].astype(bool)
        t = c["t_arrival"][arrived]
        rows[key] = {"n": int(arrived.size), "success": float(arrived.mean()),
                     MEDIAN_ARRIVAL: float(np.median(t)) if t.size else math.nan,
                     "stiff": float((np.asarray(c["status"]) == stiff).mean()),
                     "held": float((c["n_held"] > 0).mean()),
                     "ran_away": float((np.asarray(c["status"]) == runaway).mean()),
                     "peak_tau": {p.removeprefix("peak_"): float(np.median(c[p])) for p in peaks}}
    return rows


def _fmt(x, spec=".3g"):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def markdown(out, rows):
    cfg = store.load_config(out)
    rec = store.read_record(out)
    peak_names = list(next(iter(rows.values()))["peak_tau"]) if rows else []     # the schema's order
    head = ["law", "condition", "n", "success", MEDIAN_ARRIVAL_HEADING, *[f"median peak \\|{p}\\|" for p in peak_names],
            "stiff stop", "ran away", "tau held"]
    lines = [f"# Campaign {rec['spec_hash'][:12]}", "",
             f"{cfg.samples} trajectories per law and condition, seed {cfg.seed}, scenario {cfg.source}; "
             f"drawn: {', '.join(v.text() for v in cfg.vary) or 'nothing'}; mismatch |delta| <= {cfg.mismatch:g}. "
             f"Success: the true e fell below e_stop = {cfg.scn().e_stop:g} m within t_final = "
             f"{cfg.scn().t_final:g} s. Median arrival: over the runs that arrived only. Median peak |tau|: the "
             f"median over the trajectories of each one's peak "
             f"applied force. Stiff stop: RK4's step-doubling watch stopped the run (an adaptive run that turns "
             f"stiff goes on; its stiff_fired column says so). Ran away: an adaptive run used up its step budget "
             f"(a diverging loop). Tau held: the measured e fell "
             f"below E_MIN at some update, so the controller held its last tau (truth plant). Versions: "
             + ", ".join(f"{k} {v}" for k, v in rec["versions"].items()), "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for law in cfg.laws:
        for cond in cfg.conditions:
            r = rows.get((law, cond))
            if r is None:
                continue
            lines.append("| " + " | ".join([law, cond, str(r["n"]), f"{100 * r['success']:.1f} %",
                                            _fmt(r[MEDIAN_ARRIVAL]),
                                            *[_fmt(r["peak_tau"].get(p)) for p in peak_names],
                                            f"{100 * r['stiff']:.1f} %", f"{100 * r['ran_away']:.1f} %",
                                            f"{100 * r['held']:.1f} %"]) + " |")
    return "\n".join(lines) + "\n"


def write(out, plots=True):
    out = Path(out)
    rows = table(out)
    atomic.write_text(out / NAME, markdown(out, rows))
    written = [NAME]
    if plots:
        from . import figures
        written += figures.write(out)
    return written
