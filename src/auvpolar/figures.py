"""The paper's Figures 3-7 from the derived columns, the laws overlaid in one axes (Agg-free: plain Figures).

    figs = figures.make_figures(runs, limits=figures.thrust_limits(scn))  # stem -> Figure, nothing written
    names = figures.run_figures(runs, out_dir, formats=("png", "pdf"), style="paper", limits=...)

runs: a list of (law, cols). The figures are matplotlib.figure.Figure objects outside pyplot's state:
nothing here selects a backend (a notebook keeps its own), and saving needs none.

fig3_e (e, linear and log), fig4_phi (phi, linear and |phi| log: only the laws whose target is the
line of sight, phi among their coordinates in spec.json), fig5_velocities (one axes per velocity),
fig6_forces (one axes per force, the scenario's thrust limits dashed and their crossings marked),
fig7_path (the path in the plane, target at the origin). One quantity per axes, its unit in the label.
`panels=True` draws one column of axes per law instead of overlaying them.

Styles (docs/figures.md): "screen" (the default, for a monitor) and "paper" (3.5 in wide, a column of a
two-column layout; 7.16 in for a figure with a column per law or condition; 8 pt text, no title: the
caption is the paper's). Every law keeps one colour of the Okabe-Ito palette and one line style in every
figure, so the curves stay apart in greyscale.
"""
import math
from dataclasses import dataclass, field

import numpy as np
from matplotlib import rc_context
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import LogLocator

from . import atomic, registry
from .figure_options import (
    DEFAULT_FORMATS,
    DEFAULT_STYLE,
    FORMATS,
    PRINT_STYLE,
    SCREEN_STYLE,
    STYLES,
    FigureOptionError,
    parse_formats,
)

__all__ = ["DEFAULT_FORMATS", "DEFAULT_STYLE", "FORMATS", "STYLES", "FigureOptionError", "parse_formats", "STEMS",
           "make_figures", "run_figures", "save", "thrust_limits", "line_of_sight_laws", "make_sweep", "sweep_plot"]

STEMS = ("fig3_e", "fig4_phi", "fig5_velocities", "fig6_forces", "fig7_path")
FIGURES = tuple(f"{s}.png" for s in STEMS)       # the files of the default --format png

# Okabe & Ito (2008), "Color Universal Design": told apart by the colour blind; yellow last (faint on white)
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442")
LINESTYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 1)), (0, (8, 2)), (0, (3, 1, 1, 1, 1, 1, 1, 1)))
HATCHES = ("///", "\\\\\\", "|||", "---", "xxx", "...", "+++", "ooo")
LIMIT_STYLE = {"color": "0.3", "ls": (0, (4, 2)), "lw": 0.8}
EMPTY_STYLE = {"facecolor": "0.88", "edgecolor": "0.6", "hatch": "xxx", "lw": 0}   # a bin without a start


@dataclass(frozen=True)
class Style:
    name: str
    width: float          # in, one column of axes
    wide: float           # in, a figure with a column of axes per law or condition (per column for screen)
    row: float            # in, height of one row of axes
    png_dpi: int
    titles: bool          # a suptitle on the figure (screen); a paper's caption does it (paper)
    rc: dict = field(default_factory=dict)


STYLE = {
    SCREEN_STYLE: Style(SCREEN_STYLE, 6.4, 4.2, 2.3, 110, True,
                        {"font.size": 10, "legend.fontsize": 8, "lines.linewidth": 1.3, "svg.hashsalt": "auvpolar"}),
    # 8 pt text (7 pt ticks and legend) reads at 100 % in a 3.5 in column; TrueType in the PDF (fonttype 42)
    PRINT_STYLE: Style(PRINT_STYLE, 3.5, 7.16, 1.35, 300, False,
                   {"font.size": 8.5, "axes.titlesize": 8, "axes.labelsize": 8, "xtick.labelsize": 7,
                    "ytick.labelsize": 7, "legend.fontsize": 7, "lines.linewidth": 1.0, "axes.linewidth": 0.6,
                    "xtick.major.width": 0.6, "ytick.major.width": 0.6, "lines.markersize": 4,
                    "legend.handlelength": 2.6, "hatch.linewidth": 0.5, "pdf.fonttype": 42,
                    "svg.hashsalt": "auvpolar"}),
}


def file_names(stems, formats=DEFAULT_FORMATS):
    return [f"{s}.{f}" for s in stems for f in parse_formats(formats)]


def color(i):
    return PALETTE[i % len(PALETTE)]


def linestyle(i):
    return LINESTYLES[i % len(LINESTYLES)]


def look(i):
    """Colour and line style of the i-th law (or condition): the same in every figure."""
    return {"color": color(i), "ls": linestyle(i)}


def log_ticks(ax, axis="y"):
    """At most about 5 labelled decades (LogLocator picks the stride); matplotlib's own minor ticks,
    which it labels when the axis spans less than a decade or two."""
    a = ax.yaxis if axis == "y" else ax.xaxis
    a.set_major_locator(LogLocator(base=10, numticks=5))


def positive(values):
    """|values| with zeros (and non-finite values) as NaN: a log axis draws nothing there, instead of
    stretching down to a floor."""
    a = np.abs(np.asarray(values, dtype=float))
    return np.where((a > 0) & np.isfinite(a), a, np.nan)


def new_figure(style, rows, cols, title=None, sharex=True, width=None):
    """A Figure of rows x cols axes for the style (constrained layout), its title when the style has titles."""
    st = STYLE[style]
    wide = st.wide if style == PRINT_STYLE else st.wide * cols
    w = width if width is not None else (st.width if cols == 1 else wide)
    fig = Figure(figsize=(w, st.row * rows + (0.45 if st.titles and title else 0.15)), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False, sharex=sharex)
    if st.titles and title:
        fig.suptitle(title)
    return fig, axes


def check_style(name):
    if name not in STYLE:
        raise FigureOptionError("--figure-style", f"unknown style {name!r} (allowed: {', '.join(STYLES)})")
    return name


def save(fig, stem_path, formats=DEFAULT_FORMATS, style=DEFAULT_STYLE):
    """Write the figure as stem_path.<format> for each format (atomically); the file names written."""
    names = []
    with rc_context(STYLE[style].rc):
        for fmt in parse_formats(formats):
            path = stem_path.with_name(f"{stem_path.name}.{fmt}")
            # no dates in the files: the same run writes the same bytes
            meta = {"CreationDate": None} if fmt == "pdf" else {"Date": None} if fmt == "svg" else {}
            with atomic.open_for_write(path, "wb") as fh:
                fig.savefig(fh, format=fmt, dpi=STYLE[style].png_dpi, metadata=meta)
            names.append(path.name)
    return names


def thrust_limits(scn, reg=None):
    """{force name: limit} of the scenario's finite thrust limits ([plant] tau_u_max, ...: spec.json's
    c.truth settings of the field tau_max, by force index); {} when there are none or no truth plant."""
    reg = reg or registry.load()
    block = (reg.c or {}).get("truth") or {}
    values = scn.values()
    out = {}
    for st in block.get("settings", ()):
        if st.get("field") == "tau_max" and st.get("index") is not None:
            v = float(values.get(st["key"], st["default"]))
            if math.isfinite(v):
                out[reg.forces[st["index"]].name] = v
    return out


def line_of_sight_laws(reg=None):
    """The laws whose target is the line of sight: phi (the polar chart's heading to the target) among
    the coordinates they drive to zero (spec.json laws[].coordinates)."""
    reg = reg or registry.load()
    return {law.id for law in reg.laws if "phi" in law.coordinates}


def legend(ax, extra=(), outside=True):
    """The axes' labelled lines and `extra` [(handle, label)]: above the axes, outside the data (outside),
    or inside the axes where they cover least."""
    handles, labels = ax.get_legend_handles_labels()
    for h, lab in extra:
        handles.append(h)
        labels.append(lab)
    if not handles:
        return
    if outside:
        ax.figure.legend(handles, labels, loc="outside upper center", ncols=_ncols(ax.figure, labels), frameon=False)
    else:
        ax.legend(handles, labels, loc="best", framealpha=0.85)


def _columns(runs, panels):
    """[(law index, law, cols, axes column)]: one column per law with panels, else all in column 0."""
    return [(i, law, c, i if panels else 0) for i, (law, c) in enumerate(runs)]


def _two_scale(runs, key, label, log_label, title, style, panels, index=None, extra=()):
    """A quantity on a linear axes and its magnitude on a log axes below it."""
    n = len(runs) if panels else 1
    fig, axes = new_figure(style, 2, n, title)
    for i, law, c, j in _columns(runs, panels):
        k = index[law] if index else i
        axes[0, j].plot(c["t"], c[key], label=law, **look(k))
        axes[1, j].plot(c["t"], positive(c[key]), label=law, **look(k))
        if panels:
            axes[0, j].set_title(law)
    for j in range(n):
        axes[0, j].axhline(0, color="0.6", lw=0.5, zorder=0)
        axes[0, j].set_ylabel(label)
        axes[1, j].set_yscale("log")
        log_ticks(axes[1, j])
        axes[1, j].set_ylabel(log_label)
        axes[1, j].set_xlabel("t (s)")
    _extras_legend(axes[0, 0], panels, extra)
    return fig


def _ncols(fig, labels):
    """Legend columns that fit the figure's width: about 0.55 em per character, 4 em of handle and gap."""
    from matplotlib import rcParams
    em = rcParams["legend.fontsize"] if isinstance(rcParams["legend.fontsize"], (int, float)) else 8
    per_row = fig.get_size_inches()[0] * 72 / (0.55 * em)
    return max(1, min(len(labels), 4, int(per_row // (max(map(len, labels)) + 7))))


def _extras_legend(ax, panels, extra):
    """Overlaid: the laws' lines and `extra` above the axes; panels (the laws in the titles): `extra` alone."""
    if panels:
        if extra:
            labels = [lab for _, lab in extra]
            ax.figure.legend([h for h, _ in extra], labels, loc="outside upper center",
                             ncols=_ncols(ax.figure, labels), frameon=False)
    else:
        legend(ax, extra)


def _stacked(runs, decls, title, style, panels, limits=None):
    """One axes per declared quantity (a velocity, a force), the laws overlaid or one column each;
    a force's limit as dashed lines at +-limit with the samples where |tau| reaches or leaves it marked."""
    n = len(runs) if panels else 1
    fig, axes = new_figure(style, len(decls), n, title)
    limits = limits or {}
    crossed = 0
    for i, law, c, j in _columns(runs, panels):
        for r, d in enumerate(decls):
            ax = axes[r, j]
            ax.plot(c["t"], c[d.name], label=law, **look(i))
            lim = limits.get(d.name)
            if lim is not None:
                at = np.abs(c[d.name]) >= lim * (1 - 1e-9)
                idx = np.flatnonzero(np.diff(at.astype(np.int8)) != 0) + 1
                crossed += idx.size
                ax.plot(c["t"][idx], c[d.name][idx], "o", mfc="none", mec=color(i), mew=0.8, ls="none")
            if panels and r == 0:
                ax.set_title(law)
    for j in range(n):
        for r, d in enumerate(decls):
            ax = axes[r, j]
            ax.axhline(0, color="0.6", lw=0.5, zorder=0)
            lim = limits.get(d.name)
            if lim is not None:
                for sign in (1, -1):
                    ax.axhline(sign * lim, **LIMIT_STYLE, zorder=1)
            ax.set_ylabel(f"{d.name} ({d.unit})")
        axes[-1, j].set_xlabel("t (s)")
    extra = []
    if limits:
        extra.append((Line2D([], [], **LIMIT_STYLE), "\u00b1 limit"))
        extra.append((Line2D([], [], marker="o", mfc="none", mec="0.2", ls="none"),
                      f"at/off the limit ({crossed})"))
    _extras_legend(axes[0, 0], panels, extra)
    return fig


def _path(runs, style, panels):
    n = len(runs) if panels else 1
    st = STYLE[style]
    fig, axes = new_figure(style, 1, n, "path in the plane", sharex=False,
                           width=st.width if n == 1 else None)
    if n == 1:
        fig.set_size_inches(st.width, st.width * 0.8)
    for i, law, c, j in _columns(runs, panels):
        ax = axes[0, j]
        ax.plot(c["x"], c["y"], label=law, **look(i))
        ax.plot(c["x"][0], c["y"][0], "o", mfc="none", mec=color(i), ls="none")
        # heading arrows evenly along the path's length, not its time (a law that creeps near the target
        # would stack them there)
        s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(c["x"]), np.diff(c["y"])))])
        at = np.unique(np.searchsorted(s, np.linspace(0, s[-1], 12), side="left").clip(0, len(s) - 1))
        ax.quiver(c["x"][at], c["y"][at], np.cos(c["psi"][at]), np.sin(c["psi"][at]),
                  angles="xy", width=0.004, color=color(i), alpha=0.7)
        if panels:
            ax.set_title(law)
    for j in range(n):
        ax = axes[0, j]
        ax.plot(0, 0, "x", color="k", ms=7, mew=1.2, ls="none")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    _extras_legend(axes[0, 0], panels, [(Line2D([], [], marker="o", mfc="none", mec="0.2", ls="none"), "start"),
                                        (Line2D([], [], marker="x", color="k", ls="none"), "target")])
    return fig


def make_figures(runs, limits=None, style=DEFAULT_STYLE, panels=False):
    """The paper's Figures 3-7 for the (law, cols) pairs: {stem: matplotlib Figure}, in STEMS order.
    fig4_phi only when some law's target is the line of sight; limits: {force name: thrust limit}."""
    check_style(style)
    reg = registry.load()
    vel = [d for d in reg.states if d.name in reg.velocities]
    sight = line_of_sight_laws(reg)
    index = {law: i for i, (law, _) in enumerate(runs)}
    polar = [(law, c) for law, c in runs if law in sight]
    with rc_context(STYLE[style].rc):
        made = {"fig3_e": _two_scale(runs, "e", "e (m)", "e (m)", "distance to the target e", style, panels)}
        if polar:
            left = [law for law, _ in runs if law not in sight]
            note = [(Line2D([], [], ls="none"), f"not drawn: {', '.join(left)}")] if left else []
            made["fig4_phi"] = _two_scale(polar, "phi", "phi (rad)", "|phi| (rad)", "heading to the line of sight phi",
                                          style, panels, index=index, extra=note)
        made["fig5_velocities"] = _stacked(runs, vel, "velocities", style, panels)
        made["fig6_forces"] = _stacked(runs, reg.forces, "forces and torque", style, panels, limits)
        made["fig7_path"] = _path(runs, style, panels)
    return made


def run_figures(runs, out_dir, formats=DEFAULT_FORMATS, style=DEFAULT_STYLE, limits=None, panels=False):
    """Write the figures for the (law, cols) pairs into out_dir, each in every format; the file names."""
    names = []
    for stem, fig in make_figures(runs, limits=limits, style=style, panels=panels).items():
        names += save(fig, out_dir / stem, formats, style)
    return names


def planned(formats=DEFAULT_FORMATS):
    """Every file run_figures may write (fig4_phi's included): what the manifest records before the run."""
    return file_names(STEMS, formats)


def _key_label(key):
    from . import scenario
    try:
        unit = scenario.keys().keys[key].unit
    except (KeyError, OSError, ValueError):
        unit = ""
    return f"{key} ({unit if unit and unit != '-' else '-'})"


def make_sweep(rows, key, law, reference=None, style=DEFAULT_STYLE):
    """The sweep's figure: at the end, |phi| (a law whose target is the line of sight) or e, and the tail
    decay rates, against the varied value."""
    check_style(style)
    x = np.array([r["value"] for r in rows])
    sight = law in line_of_sight_laws()
    rate = {n: np.array([np.nan if r[f"{n}_rate"] is None else r[f"{n}_rate"] for r in rows])
            for n in (("e", "phi") if sight else ("e",))}
    end, end_label = ((np.array([abs(r["phi_end"]) for r in rows]), "|phi| at the end (rad)") if sight else
                      (np.array([r["e_end"] for r in rows], dtype=float), "e at the end (m)"))
    with rc_context(STYLE[style].rc):
        st = STYLE[style]
        fig, axes = new_figure(style, 1, 2, f"law {law}: sweep of {key}", sharex=True,
                               width=st.wide if style == PRINT_STYLE else 10)
        axes = axes[0]
        axes[0].plot(x, positive(end), marker="o", ms=3, **look(0))
        axes[0].set_yscale("log")
        log_ticks(axes[0])
        axes[0].set_ylabel(end_label)
        for i, (n, v) in enumerate(rate.items()):
            axes[1].plot(x, v, marker="os"[i], ms=3, label=n, **look(i))
        axes[1].axhline(0, color="0.6", lw=0.5, zorder=0)
        if len(rate) > 1:
            axes[1].set_ylabel("tail decay rate (1/s)")
            legend(axes[1])
        else:
            axes[1].set_ylabel("tail decay rate of e (1/s)")
        for ax in axes:
            ax.set_xlabel(_key_label(key))
        if reference is not None:
            value, label = reference[:2]
            for ax in axes:
                ax.axvline(value, color="0.2", ls=(0, (1, 1.5)), lw=1)
            axes[0].text(value, 0.98, f" {label}", color="0.2", va="top", transform=axes[0].get_xaxis_transform())
    return fig


def sweep_plot(rows, key, law, path, reference=None, formats=DEFAULT_FORMATS, style=DEFAULT_STYLE):
    """Write the sweep's figure as path (its suffix dropped) in every format; the file names."""
    return save(make_sweep(rows, key, law, reference, style), path.with_suffix(""), formats, style)
