"""The campaign's figures (Agg backend), from the Parquet chunks.

success_map.png: the success rate over the grid of the first two drawn start keys (a log axis for a
log-uniform key; the start's x0, y0 when fewer than two are drawn), one panel per law and condition.
arrival_times.png: the distribution of arrival times, per law, one curve per condition.
envelopes.png: median and 5-95 % of e(t), |phi|(t) and |tau|(t) over the first ENVELOPE_RUNS
trajectories of each law and condition (their starts are random draws), re-run through truth's single
run for their samples; a run that ended (arrived, stopped) holds its last value to t_final.
"""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..figures import _save
from . import chunk, store

SUCCESS_MAP, ARRIVALS, ENVELOPES = "success_map.png", "arrival_times.png", "envelopes.png"
BINS = 12
ENVELOPE_RUNS = 20
ENVELOPE_POINTS = 300


def _axes(cfg):
    """The two start columns of the map and whether each is log-scaled."""
    if len(cfg.vary) >= 2:
        return [(v.key, v.dist == "log", (v.lo, v.hi)) for v in cfg.vary[:2]]
    return [("start_x", False, None), ("start_y", False, None)]


def _edges(log, lim, values):
    lo, hi = lim if lim else (float(np.min(values)), float(np.max(values)) + 1e-12)
    return np.geomspace(lo, hi, BINS + 1) if log else np.linspace(lo, hi, BINS + 1)


def success_map(out, path):
    cfg = store.load_config(out)
    (kx, logx, limx), (ky, logy, limy) = _axes(cfg)
    cols = store.columns_by_group(out, [kx, ky, "station_kept"])
    fig, axes = plt.subplots(len(cfg.conditions), len(cfg.laws), squeeze=False, constrained_layout=True,
                             figsize=(3.6 * len(cfg.laws), 2.9 * len(cfg.conditions) + 0.5))
    fig.suptitle("success rate (station kept) over the drawn starts")
    mesh = None
    for j, law in enumerate(cfg.laws):
        for i, cond in enumerate(cfg.conditions):
            ax = axes[i, j]
            c = cols.get((law, cond))
            ax.set_title(f"{law}, {cond}", fontsize=9)
            if c is None:
                ax.set_axis_off()
                continue
            ex, ey = _edges(logx, limx, c[kx]), _edges(logy, limy, c[ky])
            n, _, _ = np.histogram2d(c[kx], c[ky], bins=[ex, ey])
            s, _, _ = np.histogram2d(c[kx], c[ky], bins=[ex, ey], weights=c["station_kept"].astype(float))
            with np.errstate(invalid="ignore", divide="ignore"):
                rate = np.where(n > 0, s / n, np.nan)
            mesh = ax.pcolormesh(ex, ey, rate.T, vmin=0, vmax=1, cmap="viridis")
            if logx:
                ax.set_xscale("log")
            if logy:
                ax.set_yscale("log")
            ax.set_xlabel(kx)
            ax.set_ylabel(ky)
    if mesh is not None:
        fig.colorbar(mesh, ax=axes, shrink=0.6, label="success rate")
    _save(fig, path)


def arrival_times(out, path):
    cfg = store.load_config(out)
    cols = store.columns_by_group(out, ["arrived", "t_arrival"])
    t_final = cfg.scn().t_final
    edges = np.linspace(0, t_final, 41)
    fig, axes = plt.subplots(1, len(cfg.laws), squeeze=False, constrained_layout=True,
                             figsize=(4.2 * len(cfg.laws), 3.2))
    fig.suptitle("arrival times (the fraction of all starts per bin)")
    for j, law in enumerate(cfg.laws):
        ax = axes[0, j]
        for cond in cfg.conditions:
            c = cols.get((law, cond))
            if c is None:
                continue
            t = c["t_arrival"][c["arrived"].astype(bool)]
            h, _ = np.histogram(t, bins=edges)
            ax.step(edges[:-1], h / max(1, c["arrived"].size), where="post", label=cond)
        ax.set_title(law)
        ax.set_xlabel("t arrival (s)")
        ax.legend(fontsize=7)
    _save(fig, path)


def _wrap(a):
    return np.pi - np.mod(np.pi - a, 2 * np.pi)


def traces(cfg, law, condition, runs, grid):
    """(runs, len(grid)) arrays of e, |phi| and |tau| of the first `runs` trajectories, held after their end."""
    scn = cfg.scn().with_law(law)
    e, phi, tau = (np.empty((runs, grid.size)) for _ in range(3))
    for i in range(runs):
        samples, controls, _, _ = chunk.simulate(cfg, scn, law, condition, i)
        t, x, y, psi = samples[:, 0], samples[:, 1], samples[:, 2], samples[:, 3]
        e[i] = np.interp(grid, t, np.hypot(x, y))
        phi[i] = np.interp(grid, t, np.abs(_wrap(psi - np.arctan2(-y, -x))))
        n_tau = controls.shape[1] - 1 - (samples.shape[1] - 1)
        tau[i] = np.interp(grid, controls[:, 0], np.linalg.norm(controls[:, 1:1 + n_tau], axis=1))
    return {"e": e, "|phi|": phi, "|tau|": tau}


def envelopes(out, path, runs=ENVELOPE_RUNS):
    cfg = store.load_config(out)
    runs = min(runs, cfg.samples)
    grid = np.linspace(0, cfg.scn().t_final, ENVELOPE_POINTS)
    names = ("e", "|phi|", "|tau|")
    fig, axes = plt.subplots(len(names), len(cfg.laws), squeeze=False, constrained_layout=True, sharex=True,
                             figsize=(4.2 * len(cfg.laws), 2.6 * len(names) + 0.6))
    fig.suptitle(f"median and 5-95 % of {runs} trajectories per law and condition")
    for j, law in enumerate(cfg.laws):
        for cond in cfg.conditions:
            tr = traces(cfg, law, cond, runs, grid)
            for i, name in enumerate(names):
                lo, med, hi = np.percentile(tr[name], [5, 50, 95], axis=0)
                line, = axes[i, j].plot(grid, med, lw=1.1, label=cond)
                axes[i, j].fill_between(grid, lo, hi, color=line.get_color(), alpha=0.15, lw=0)
        for i, name in enumerate(names):
            axes[i, j].set_yscale("log")
            axes[i, j].set_ylabel(name)
        axes[0, j].set_title(law)
        axes[-1, j].set_xlabel("t (s)")
        axes[0, j].legend(fontsize=7)
    _save(fig, path)


def write(out):
    """Every figure into the folder `out`; returns their file names."""
    success_map(out, out / SUCCESS_MAP)
    arrival_times(out, out / ARRIVALS)
    envelopes(out, out / ENVELOPES)
    return [SUCCESS_MAP, ARRIVALS, ENVELOPES]
