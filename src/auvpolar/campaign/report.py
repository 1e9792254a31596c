"""CAMPAIGN.md and the figures of a campaign folder, read back from its Parquet chunks.

    report.table(out)       # {(law, condition): {"n", "success", "kept_first", "first_passage", MEDIAN_ARRIVAL, ...}}
    report.write(out)       # CAMPAIGN.md (+ the figures of figures.py)

Only the columns a figure needs are read, chunk by chunk, so the report never holds whole rows.
figures.py imports nothing of this module (write() imports it, when plots are asked for).
"""
import math
from collections import Counter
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
# the worst excursion after the arrival (e_hold_max), its median over the runs that kept station
MEDIAN_EXCURSION = "median_excursion_of_kept"
MEDIAN_EXCURSION_HEADING = "median worst excursion of the kept (m)"


def _peak_columns(schema):
    return [n for n in schema.names if n.startswith("peak_tau")]


def _median(a):
    return float(np.median(a)) if a.size else math.nan


def table(out):
    """{(law, condition): its row}: the counts summed chunk by chunk, then each median from its one
    column of that group, so the memory held is 8 bytes per row of one column of one group."""
    schema = store.dataset(out).schema
    peaks = _peak_columns(schema)
    # the status column holds the C status's name, lower case, without ERR_ (campaign/chunk.py)
    runaway, stiff = (m.c_name.removeprefix("ERR_").lower() for m in (RunStatus.RUNAWAY, RunStatus.STIFF))
    counted = ("arrived", "station_kept", "kept_from_first_arrival", "n_held", "status")
    rows = {}
    for key, names in store.groups(out).items():
        n = Counter()
        for c in store.group_chunks(out, names, counted):
            first = c[counted[0]].astype(bool)
            n.update({"runs": first.size, "first_passage": int(first.sum()),
                      "kept": int(c["station_kept"].astype(bool).sum()),
                      "kept_first": int(c["kept_from_first_arrival"].astype(bool).sum()),
                      "held": int((c["n_held"] > 0).sum()), "stiff_stops": int((c["status"] == stiff).sum()),
                      "ran_away": int((c["status"] == runaway).sum())})
        rows[key] = {"n": n["runs"], "success": n["kept"] / n["runs"], "kept_first": n["kept_first"] / n["runs"],
                     "first_passage": n["first_passage"] / n["runs"],
                     MEDIAN_ARRIVAL: _median(store.values(out, names, "t_arrival", where=counted[0])),
                     MEDIAN_EXCURSION: _median(store.values(out, names, "e_hold_max", where="station_kept")),
                     "stiff": n["stiff_stops"] / n["runs"], "held": n["held"] / n["runs"],
                     "ran_away": n["ran_away"] / n["runs"],
                     "peak_tau": {p.removeprefix("peak_"): _median(store.values(out, names, p)) for p in peaks}}
    return rows


def _fmt(x, spec=".3g"):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def markdown(out, rows):
    cfg = store.load_config(out)
    scn = cfg.scn()
    rec = store.read_record(out)
    peak_names = list(next(iter(rows.values()))["peak_tau"]) if rows else []     # the schema's order
    head = ["law", "condition", "n", "success (station kept)", "kept from the first arrival", "first passage",
            MEDIAN_ARRIVAL_HEADING,
            MEDIAN_EXCURSION_HEADING, *[f"median peak \\|{p}\\|" for p in peak_names], "stiff stop", "ran away",
            "tau held"]
    lines = [f"# Campaign {rec['spec_hash'][:12]}", "",
             f"{cfg.samples} trajectories per law and condition, seed {cfg.seed}, scenario {cfg.source}; "
             f"drawn: {', '.join(v.text() for v in cfg.vary) or 'nothing'}; mismatch |delta| <= {cfg.mismatch:g}. "
             f"Success (station keeping): the final hold, from the last time the true e fell below e_stop = "
             f"{scn.e_stop:g} m, stayed within the hold radius {scn.hold_radius_value:g} m to t_final = "
             f"{scn.t_final:g} s, for at least hold_time = {scn.hold_time:g} s (a run that flew through the target "
             f"and came back holds from its return). Kept from the first arrival: the same hold counted from the "
             f"first arrival, never lost. First passage: the true e fell below e_stop at some time, whatever "
             f"came after. Median arrival: over the runs that arrived only. Worst excursion: the largest true "
             f"e after the arrival. Median peak |tau|: over the whole run, the hold included, the median over "
             f"the trajectories of each one's peak applied force. Stiff stop: RK4's step-doubling watch stopped "
             f"the run (an adaptive run that turns stiff goes on; its stiff_fired column says so). Ran away: an "
             f"adaptive run used up its step budget: a diverging loop, or one that stiffens without bound as e "
             f"shrinks (a 1/e term near the target). Tau held: the measured e fell below "
             f"E_MIN at some update, so the controller held its last tau (truth plant). Versions: "
             + ", ".join(f"{k} {v}" for k, v in rec["versions"].items()), "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for law in cfg.laws:
        for cond in cfg.conditions:
            r = rows.get((law, cond))
            if r is None:
                continue
            lines.append("| " + " | ".join([law, cond, str(r["n"]), f"{100 * r['success']:.1f} %",
                                            f"{100 * r['kept_first']:.1f} %", f"{100 * r['first_passage']:.1f} %",
                                            _fmt(r[MEDIAN_ARRIVAL]), _fmt(r[MEDIAN_EXCURSION]),
                                            *[_fmt(r["peak_tau"].get(p)) for p in peak_names],
                                            f"{100 * r['stiff']:.1f} %", f"{100 * r['ran_away']:.1f} %",
                                            f"{100 * r['held']:.1f} %"]) + " |")
    return "\n".join(lines) + "\n"


def write(out, plots=True, formats=("png",), style="screen", rows=None):
    """CAMPAIGN.md, then (plots) the figures in each of `formats`, in `style` (docs/figures.md); the names.
    rows: table(out), if the caller has it already (report.html shows the same rows)."""
    out = Path(out)
    rows = table(out) if rows is None else rows
    atomic.write_text(out / NAME, markdown(out, rows))
    written = [NAME]
    if plots:
        from . import figures
        written += figures.write(out, formats=formats, style=style)
    return written
