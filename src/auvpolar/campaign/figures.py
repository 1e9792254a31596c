"""The campaign's figures, from the Parquet chunks (plain matplotlib Figures: no pyplot, no backend).

success_map: station keeping over the grid of the first two drawn start keys (a log axis for a
log-uniform key; the start's x0, y0 when fewer than two are drawn), one panel per law and condition.
The bins follow the sample count N (grid.py: about PER_BIN starts per bin); a bin no start fell in
is hatched grey ("no start").
arrival_times: the arrival times, per law, one curve per condition (sqrt(N) bins, 5 to 40).
envelopes: median and 5-95 % of e(t), |phi|(t) (the laws whose target is the line of sight) and each
|tau_i|(t) over the first ENVELOPE_RUNS trajectories of each law and condition (random draws), re-run
through truth's single run for their samples; a run that ended (arrived) holds its last value to
t_final. A diverged run (it ended otherwise than at the target or the horizon, or a state turned
non-finite, or e grew beyond DIVERGED_FACTOR times its start's) is counted in the legend and left out.

    figs = figures.make(out, style="paper")     # {stem: Figure}
    names = figures.write(out, formats=("png", "pdf"), style="paper")
"""
import math
import warnings

import numpy as np
from matplotlib import rc_context
from matplotlib.colors import Normalize
from matplotlib.patches import Patch, Rectangle

from .. import figures as base
from .. import registry, scenario
from ..result import RunStatus
from . import chunk, grid, store

SUCCESS_MAP, ARRIVALS, ENVELOPES = "success_map", "arrival_times", "envelopes"
STEMS = (SUCCESS_MAP, ARRIVALS, ENVELOPES)
ENVELOPE_RUNS = 20
ENVELOPE_POINTS = 300
DIVERGED_FACTOR = 1e3      # e beyond 1000 e0: a blow-up the run status did not stop (a drift of 100 e0 is drawn)


def arrival_bins(n):
    return int(min(40, max(5, round(math.sqrt(n)))))


def _unit(key):
    """A start key's unit (scenario keys, or the state's for start_<state>)."""
    if key.startswith("start_"):
        units = {d.name: d.unit for d in registry.load().states}
        return units.get(key.removeprefix("start_"), "-")
    try:
        return scenario.keys().keys[key].unit or "-"
    except KeyError:
        return "-"


def _label(key):
    name = key.replace("start_", "start ") if key.startswith("start_") else key
    return f"{name} ({_unit(key)})"


def make_success_map(out, style=base.DEFAULT_STYLE):
    cfg = store.load_config(out)
    (kx, logx, _), (ky, logy, _) = grid.map_axes(cfg)
    chunks = store.groups(out)
    bins = grid.bins_per_axis(cfg.samples)
    st = base.STYLE[style]
    with rc_context(st.rc):
        fig, axes = base.new_figure(style, len(cfg.conditions), len(cfg.laws),
                                    f"station kept over the drawn starts ({bins} x {bins} bins, "
                                    f"{cfg.samples} starts per panel)", sharex=False)
        fig.set_size_inches(fig.get_size_inches()[0], (st.row + 0.35) * len(cfg.conditions) + 0.8)
        norm = Normalize(0, 100)
        mesh = None
        for j, law in enumerate(cfg.laws):
            for i, cond in enumerate(cfg.conditions):
                ax = axes[i, j]
                if (law, cond) not in chunks:
                    ax.set_axis_off()
                    continue
                ex, ey, n, s = grid.map_counts(out, cfg, chunks[(law, cond)])
                ax.set_title(f"{law}, {cond}: {int(s.sum())} of {int(n.sum())} kept", fontsize="small")
                with np.errstate(invalid="ignore", divide="ignore"):
                    rate = np.ma.masked_invalid(np.where(n > 0, 100 * s / n, np.nan))
                # the hatched grey under the mesh shows through the bins without a start (masked)
                ax.add_patch(Rectangle((0, 0), 1, 1, transform=ax.transAxes, zorder=0, **base.EMPTY_STYLE))
                mesh = ax.pcolormesh(ex, ey, rate.T, norm=norm, cmap="viridis", zorder=1)
                filled = rate.compressed()
                if filled.size and np.all(filled == filled[0]):    # one colour everywhere: say which
                    ax.text(0.5, 0.5, f"{filled[0]:.0f} % in every bin", transform=ax.transAxes, ha="center",
                            va="center", fontsize="small", zorder=3,
                            bbox={"facecolor": "white", "alpha": 0.85, "lw": 0, "pad": 1.5})
                if logx:
                    ax.set_xscale("log")
                if logy:
                    ax.set_yscale("log")
                ax.set_xlim(ex[0], ex[-1])
                ax.set_ylim(ey[0], ey[-1])
                ax.set_xlabel(_label(kx))
                ax.set_ylabel(_label(ky))
        if mesh is not None:
            fig.colorbar(mesh, ax=axes, shrink=0.6, label="station kept (% of the bin's starts)")
        fig.legend(handles=[Patch(**base.EMPTY_STYLE, label="no start")], loc="outside lower center")
    return fig


def _width(style, i):
    """The first condition drawn widest (and below the others): an identical curve on top leaves it visible."""
    return base.STYLE[style].rc.get("lines.linewidth", 1.2) * (2.0 if i == 0 else 1.0)


def make_arrival_times(out, style=base.DEFAULT_STYLE):
    cfg = store.load_config(out)
    chunks = store.groups(out)
    t_final = cfg.scn().t_final
    edges = np.linspace(0, t_final, arrival_bins(cfg.samples) + 1)
    width = edges[1] - edges[0]
    with rc_context(base.STYLE[style].rc):
        fig, axes = base.new_figure(style, 1, len(cfg.laws), "arrival times", sharex=False)
        for j, law in enumerate(cfg.laws):
            ax = axes[0, j]
            for ci, cond in enumerate(cfg.conditions):
                if (law, cond) not in chunks:
                    continue
                h, runs = store.histogram(out, chunks[(law, cond)], "t_arrival", edges, where="arrived")
                ax.stairs(100 * h / max(1, runs), edges, label=f"{cond} ({int(h.sum())} arrived)",
                          lw=_width(style, ci), zorder=2 + ci, **base.look(ci))
            ax.set_title(law)
            ax.set_xlabel("arrival time (s)")
            ax.set_ylabel(f"arrivals per {width:.3g} s bin (% of starts)")
            ax.legend()
    return fig


def _wrap(a):
    return np.pi - np.mod(np.pi - a, 2 * np.pi)


def traces(cfg, law, condition, runs, grid):
    """({name: (runs, len(grid)) array}, diverged (runs,) bool) of the first `runs` trajectories, held
    after their end: e, |phi| and |tau_i| per force (the applied force)."""
    reg = registry.load()
    scn = cfg.scn().with_law(law)
    forces = [f"|{d.name}|" for d in reg.forces]
    out = {name: np.empty((runs, grid.size)) for name in ("e", "|phi|", *forces)}
    diverged = np.zeros(runs, dtype=bool)
    for i in range(runs):
        samples, controls, _, metrics = chunk.simulate(cfg, scn, law, condition, i)
        t, x, y, psi = samples[:, 0], samples[:, 1], samples[:, 2], samples[:, 3]
        e = np.hypot(x, y)
        status = RunStatus.from_c(int(metrics["status"]), reg.c, bool(metrics["arrived"]))
        diverged[i] = (not status.ok or not np.all(np.isfinite(samples)) or not np.all(np.isfinite(controls))
                       or np.max(e) > DIVERGED_FACTOR * e[0])
        out["e"][i] = np.interp(grid, t, e)
        out["|phi|"][i] = np.interp(grid, t, np.abs(_wrap(psi - np.arctan2(-y, -x))))
        for k, name in enumerate(forces):
            out[name][i] = np.interp(grid, controls[:, 0], np.abs(controls[:, 1 + k]))
    return out, diverged


def _limits(cfg, cond):
    """{|force|: its limit} under the condition (the scenario's [plant] limits when it saturates)."""
    lim = chunk.conditions(cfg.scn(), cond).tau_max
    return {f"|{d.name}|": v for d, v in zip(registry.load().forces, lim, strict=True) if math.isfinite(v)}


def make_envelopes(out, runs=ENVELOPE_RUNS, style=base.DEFAULT_STYLE):
    cfg = store.load_config(out)
    reg = registry.load()
    runs = min(runs, cfg.samples)
    grid = np.linspace(0, cfg.scn().t_final, ENVELOPE_POINTS)
    sight = base.line_of_sight_laws(reg)
    rows = [("e", "e (m)")] + ([("|phi|", "|phi| (rad)")] if sight & set(cfg.laws) else [])
    rows += [(f"|{d.name}|", f"|{d.name}| ({d.unit})") for d in reg.forces]
    diverged_all = 0
    with rc_context(base.STYLE[style].rc):
        fig, axes = base.new_figure(style, len(rows), len(cfg.laws), None)
        for j, law in enumerate(cfg.laws):
            limits = {}
            for ci, cond in enumerate(cfg.conditions):
                tr, div = traces(cfg, law, cond, runs, grid)
                diverged_all += int(div.sum())
                label = cond + (f" ({int(div.sum())} diverged, not drawn)" if div.any() else "")
                for name, lim in _limits(cfg, cond).items():
                    limits[name] = lim
                for i, (name, _) in enumerate(rows):
                    if name == "|phi|" and law not in sight:
                        continue
                    kept = base.positive(tr[name][~div])
                    if not kept.shape[0]:
                        continue
                    with warnings.catch_warnings():   # an all-NaN column (|phi| = 0 there): NaN, not drawn
                        warnings.simplefilter("ignore", RuntimeWarning)
                        lo, med, hi = np.nanpercentile(kept, [5, 50, 95], axis=0)
                    ax = axes[i, j]
                    ax.plot(grid, med, label=label if i == 0 else None, zorder=3, lw=_width(style, ci), **base.look(ci))
                    # hatched, not filled: overlapping bands stay apart (and in greyscale)
                    ax.fill_between(grid, lo, hi, facecolor="none", edgecolor=base.color(ci),
                                    hatch=base.HATCHES[ci % len(base.HATCHES)], lw=0, alpha=0.45, zorder=2)
            for i, (name, label) in enumerate(rows):
                ax = axes[i, j]
                if name == "|phi|" and law not in sight:
                    ax.set_axis_off()
                    ax.text(0.5, 0.5, "phi not drawn:\nthe target of this law\nis not the line of sight",
                            transform=ax.transAxes, ha="center", va="center", fontsize="small", color="0.3")
                    continue
                ax.set_yscale("log")
                base.log_ticks(ax)
                ax.set_ylabel(label)
                if name in limits:
                    ax.axhline(limits[name], **base.LIMIT_STYLE, zorder=1,
                               label="thrust limit (saturating conditions)")
                    ax.legend(loc="lower left")
            axes[0, j].set_title(law)
            axes[-1, j].set_xlabel("t (s)")
            if axes[0, j].get_legend_handles_labels()[0]:
                axes[0, j].legend(loc="best")
        if base.STYLE[style].titles:
            fig.suptitle(f"median and 5-95 % of {runs} trajectories per law and condition"
                         + (f"; {diverged_all} diverged, not drawn" if diverged_all else ""))
    return fig


def make(out, style=base.DEFAULT_STYLE):
    """{stem: Figure} of the campaign folder `out`, in STEMS order."""
    base.check_style(style)
    return {SUCCESS_MAP: make_success_map(out, style), ARRIVALS: make_arrival_times(out, style),
            ENVELOPES: make_envelopes(out, style=style)}


def write(out, formats=base.DEFAULT_FORMATS, style=base.DEFAULT_STYLE):
    """Every figure into the folder `out`, in every format; returns their file names."""
    names = []
    for stem, fig in make(out, style).items():
        names += base.save(fig, out / stem, formats, style)
    return names

