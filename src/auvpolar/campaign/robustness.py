"""Success against the size of one disturbance: one campaign per value of the current's speed or of
the mismatch, every law on the same draws, and a figure of station keeping and first passage
against it.

    robustness.run(client, plan, out, generated)     # out/<sweep>/<value>/ campaigns, then the figure

A sweep is `current=START:STOP:COUNT` (the mean water velocity along x, m/s: the scenario's
current_x, condition `current`; 0 is the `ideal` condition) or `mismatch=START:STOP:COUNT` (|delta|,
condition `mismatch`; 0 is `ideal`). Each value's campaign is a campaign folder of its own (resumed
when it is finished), so load_campaign reads every one of them.
"""
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import atomic
from . import config, engine, report

SWEEPS = {"current": ("current_x", "current", "m/s", "mean water speed along x"),
          "mismatch": (None, "mismatch", "-", "mismatch |delta| of every parameter")}
MAX_VALUES = 50
NAME = "ROBUSTNESS.md"


@dataclass(frozen=True)
class Sweep:
    name: str          # a key of SWEEPS
    values: tuple

    def folder(self, value):
        return f"{self.name}/{value:g}"


def parse(text):
    """'current=0:0.5:6' -> Sweep (CampaignError naming --sweep)."""
    form = f"NAME=START:STOP:COUNT with NAME one of {', '.join(SWEEPS)} and 2 <= COUNT <= {MAX_VALUES}"
    name, sep, spec = str(text).partition("=")
    parts = spec.split(":")
    if not sep or name.strip() not in SWEEPS or len(parts) != 3:
        raise config.CampaignError("--sweep", f"expected {form}, got {text!r}")
    try:
        lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise config.CampaignError("--sweep", f"expected {form}, got {text!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi and 2 <= n <= MAX_VALUES):
        raise config.CampaignError("--sweep", f"needs finite 0 <= START < STOP and 2 <= COUNT <= {MAX_VALUES}, "
                                   f"got {text!r}")
    if name.strip() == "mismatch" and not hi < 1:
        raise config.CampaignError("--sweep", f"a mismatch must stay below 1 (truth = nominal (1 + delta) > 0), "
                                   f"got {text!r}")
    return Sweep(name.strip(), tuple(float(v) for v in np.linspace(lo, hi, n)))


def configs(sweep, scenario_path, overrides, *, laws, samples, vary, seed, chunk):
    """(value, Config) of each value of the sweep: the same draws (seed) for every value and law."""
    key, condition, _, _ = SWEEPS[sweep.name]
    out = []
    for value in sweep.values:
        extra = [f"{key}={value!r}"] if key else []
        cond = condition if value else "ideal"
        mismatch = value if sweep.name == "mismatch" else 0.0
        out.append((value, config.build(scenario_path, [*overrides, *extra], laws=laws, samples=samples,
                                        vary=vary, mismatch=mismatch, seed=seed, conditions=cond, chunk=chunk)))
    return out


def run(client, sweep, cfgs, out, generated):
    """Every value's campaign into out/<sweep>/<value>/ (a finished one is read back), then the table;
    {law: [(value, station kept, first passage, median excursion of the kept)]}."""
    rows = {}
    for value, cfg in cfgs:
        folder = Path(out) / sweep.folder(value)
        engine.run_in(client, cfg, folder, generated)
        for (law, _), r in report.table(folder).items():     # CAMPAIGN.md's own rates and medians
            rows.setdefault(law, []).append((value, r["success"], r["first_passage"], r[report.MEDIAN_EXCURSION]))
    return rows


def markdown(sweep, rows, samples):
    _, _, unit, what = SWEEPS[sweep.name]
    lines = [f"## Success against the {what} ({unit})", "",
             f"{samples} starts per value and law, the same draws at every value; success = station kept, "
             f"first passage beside it.", "",
             "| law | " + " | ".join(f"{v:g}" for v in sweep.values) + " |",
             "|---|" + "---|" * len(sweep.values)]
    for law, pts in rows.items():
        lines.append(f"| {law} | " + " | ".join(f"{100 * k:.0f} % ({100 * f:.0f} %)" for _, k, f, _ in pts) + " |")
    return lines + ["", "Each cell: station kept (first passage)."]


def figure(sweep, rows, path, formats=("png",), style="screen"):
    """robustness_<sweep> in each format (path's suffix dropped); the names written."""
    from matplotlib import rc_context

    from .. import figures as base
    _, _, unit, what = SWEEPS[sweep.name]
    with rc_context(base.STYLE[style].rc):
        fig, axes = base.new_figure(style, 1, 1, f"success against the {what}", sharex=False)
        w, h = fig.get_size_inches()
        fig.set_size_inches(w, 2 * h)    # one axes and the legend above it
        ax = axes[0, 0]
        for i, (law, pts) in enumerate(rows.items()):
            v = [p[0] for p in pts]
            ax.plot(v, [100 * p[1] for p in pts], marker="o", label=f"{law}: station kept", **base.look(i))
            ax.plot(v, [100 * p[2] for p in pts], ls=":", marker=".", color=base.color(i),
                    label=f"{law}: first passage")
        ax.set_xlabel(f"{what} ({unit})")
        ax.set_ylabel("success (%)")
        ax.set_ylim(-3, 103)
        base.legend(ax)
    return base.save(fig, Path(path).with_suffix(""), formats, style)


def write(out, sweeps, samples, plots=True, formats=("png",), style="screen"):
    """ROBUSTNESS.md (and robustness_<sweep> in each format) of `sweeps` [(Sweep, rows)]; the names written."""
    lines = ["# Robustness", ""]
    written = [NAME]
    for sweep, rows in sweeps:
        lines += markdown(sweep, rows, samples) + [""]
        if plots:
            written += figure(sweep, rows, Path(out) / f"robustness_{sweep.name}.png", formats, style)
    atomic.write_text(Path(out) / NAME, "\n".join(lines))
    return written
