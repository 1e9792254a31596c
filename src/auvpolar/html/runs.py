"""report.html of a run folder (simulate, sweep, make certify), from the manifest's entries alone, like
REPORT.md: the verdicts, the runs' figures from their trajectory CSVs, the sweep from its CSV, the
certificates and their certified set over the campaigns' starts, the settings and versions."""
import json
from pathlib import Path

import numpy as np

from .. import certified_set as certified
from .. import registry, report, sweep
from . import NAME, verdicts
from .page import Page, axis, code, flatten, grid, number

MAX_POINTS = 4000          # per trace: a longer run is drawn at every k-th sample (its last one kept)
TINY = 1e-300              # the floor of a log axis under |x|
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")
HEIGHT_PER_ROW = 230


def read_trajectory(path):
    """{column: array} of a trajectory CSV (simulation.write_csv: a header line, then %.17g rows)."""
    with open(path, encoding="utf-8") as fh:
        names = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {n: data[:, j] for j, n in enumerate(names)}


def thin(n, limit=MAX_POINTS):
    """The sample indices drawn: all of them up to `limit`, else evenly spaced with the first and last."""
    return np.arange(n) if n <= limit else np.unique(np.linspace(0, n - 1, limit).round().astype(int))


def _runs(out, entry):
    """[(law, cols)] of the simulate entry: its trajectory CSVs are the .csv files it lists, in its laws' order."""
    csvs = [f for f in entry["files"] if f.endswith(".csv")]
    return [(law, read_trajectory(Path(out) / name)) for law, name in zip(entry["laws"], csvs, strict=False)]


def _rows_figure(runs, rows, title):
    """One subplot row per (column, label, unit, log) of `rows`, one trace per law in each (its color
    and legend entry shared: clicking a law in the legend hides it in every row), x shared."""
    layout, ref = grid(len(rows), 1, vgap=0.04)
    data = []
    for j, (law, c) in enumerate(runs):
        keep = thin(c["t"].size)
        for i, (col, label, unit, log) in enumerate(rows, 1):
            y = np.maximum(np.abs(c[col][keep]), TINY) if log else c[col][keep]
            name = f"|{label}|" if log else label
            xa, ya = ref(i, 1)
            data.append({"type": "scatter", "x": c["t"][keep], "y": y, "xaxis": xa, "yaxis": ya, "mode": "lines",
                         "name": law, "legendgroup": law, "showlegend": i == 1,
                         "line": {"color": COLORS[j % len(COLORS)], "width": 1.5},
                         "hovertemplate": f"{law}<br>t = %{{x:.5g}} s<br>{name} = %{{y:.6g}} {unit}<extra></extra>"})
    for i, (_, label, unit, log) in enumerate(rows, 1):
        xa, ya = ref(i, 1)
        name = f"|{label}|" if log else label
        axis(layout, ya, title={"text": f"{name} ({unit})" if unit else name}, type="log" if log else "linear")
        axis(layout, xa, **({"matches": "x"} if i > 1 else {}), showticklabels=i == len(rows),
             **({"title": {"text": "t (s)"}} if i == len(rows) else {}))
    layout.update(title={"text": title}, height=HEIGHT_PER_ROW * len(rows) + 120,
                  legend={"title": {"text": "law (click: hide/show)"}})
    return {"data": data, "layout": layout}


def _path_figure(runs):
    layout, _ = grid(1, 1)
    data = []
    for j, (law, c) in enumerate(runs):
        keep = thin(c["t"].size)
        color = COLORS[j % len(COLORS)]
        data.append({"type": "scatter", "x": c["x"][keep], "y": c["y"][keep], "mode": "lines", "name": law,
                     "legendgroup": law, "line": {"color": color, "width": 1.5}, "customdata": c["t"][keep],
                     "hovertemplate": f"{law}<br>t = %{{customdata:.5g}} s<br>x = %{{x:.6g}} m<br>"
                                      "y = %{y:.6g} m<extra></extra>"})
        data.append({"type": "scatter", "x": c["x"][:1], "y": c["y"][:1], "mode": "markers", "name": f"{law} start",
                     "legendgroup": law, "showlegend": False, "marker": {"color": color, "size": 9},
                     "hovertemplate": f"{law} start<br>x = %{{x:.6g}} m<br>y = %{{y:.6g}} m<extra></extra>"})
    data.append({"type": "scatter", "x": [0], "y": [0], "mode": "markers", "name": "target",
                 "marker": {"symbol": "x", "size": 12, "color": "black"}})
    axis(layout, "x", title={"text": "x (m)"})
    axis(layout, "y", title={"text": "y (m)"}, scaleanchor="x", scaleratio=1)
    layout.update(title={"text": "Figure 7: the path in the plane (target at the origin)"}, height=560)
    return {"data": data, "layout": layout}


def run_figures(runs):
    """[(div id, Figure)]: the paper's Figures 3-7 (and V, V-dot when the CSVs have them), laws side by side."""
    reg = registry.load()
    vel = [d for d in reg.states if d.name in reg.velocities]
    unit = {d.name: d.unit for d in [*reg.states, *reg.forces]}
    figs = [("fig-e", _rows_figure(runs, [("e", "e", "m", False), ("e", "e", "m", True)],
                                   "Figure 3: time evolution of e")),
            ("fig-phi", _rows_figure(runs, [("phi", "phi", "rad", False), ("phi", "phi", "rad", True)],
                                     "Figure 4: time evolution of phi")),
            ("fig-velocities", _rows_figure(runs, [(d.name, d.name, d.unit, False) for d in vel],
                                            f"Figure 5: velocities {', '.join(d.name for d in vel)}")),
            ("fig-forces", _rows_figure(runs, [(d.name, d.name, unit[d.name], False) for d in reg.forces],
                                        "Figure 6: forces and torque")),
            ("fig-path", _path_figure(runs))]
    if all("V" in c and "V_dot" in c for _, c in runs):
        figs.append(("fig-lyapunov", _rows_figure(runs, [("V", "V", "", False), ("V_dot", "V_dot", "", False)],
                                                  "The Lyapunov function V and V-dot along the run")))
    return figs


def simulate_section(pg, out, entry):
    summaries = [json.loads((Path(out) / name).read_text(encoding="utf-8")) for name in entry["summaries"]]
    pg.h2("The runs", anchor="runs")
    pg.p(report.integrator_line(summaries))
    pg.table(["law", "status", "backend", "arrival time (s)", "t at the end (s)", "e at the end (m)",
              "phi at the end (rad)", "max V_dot"],
             [[s["law"], s["status"], s["backend"], number(s["arrival_time"], ".6g"), number(s["t_end"], ".6g"),
               number(s["final_polar"]["e"], ".3g"), number(s["phi_end"], ".3g"),
               number(s["lyapunov"]["V_dot_max"], ".3g")] for s in summaries], numeric=(3, 4, 5, 6, 7))
    pg.h2("Figures (drawn from the trajectory CSVs: drag to zoom, double-click to reset, hover for values, "
          "click a law in the legend to hide or show it)", anchor="figures")
    for div_id, fig in run_figures(_runs(out, entry)):
        pg.figure(fig, div_id)


def _float(text):
    return np.nan if text == "" else float(text)


def sweep_figure(rows, key, law):
    layout, ref = grid(1, 2, hgap=0.1)
    x = [float(r["value"]) for r in rows]
    data = [{"type": "scatter", "x": x, "y": [max(abs(_float(r["phi_end"])), TINY) for r in rows],
             "mode": "lines+markers", "name": "|phi| at the end", "customdata": [r["status"] for r in rows],
             "hovertemplate": f"{key} = %{{x:.5g}}<br>|phi| at the end = %{{y:.4g}} rad<br>%{{customdata}}"
                              "<extra></extra>"}]
    xa, ya = ref(1, 2)
    for name in ("e", "phi"):
        data.append({"type": "scatter", "x": x, "y": [_float(r[f"{name}_rate"]) for r in rows], "xaxis": xa,
                     "yaxis": ya, "mode": "lines+markers", "name": f"tail decay rate of {name}",
                     "hovertemplate": f"{key} = %{{x:.5g}}<br>{name} rate = %{{y:.4g}} 1/s<extra></extra>"})
    axis(layout, "y", type="log", title={"text": "|phi| at the end (rad)"})
    axis(layout, ya, title={"text": "tail decay rate (1/s)"})
    for a in ("x", xa):
        axis(layout, a, title={"text": key})
    layout.update(title={"text": f"law {law}: sweep of {key}"}, height=450)
    return {"data": data, "layout": layout}


def sweep_section(pg, out, entry):
    rows = sweep.read_csv(Path(out) / entry["csv"])
    pg.h2(f"Sweep of {entry['key']} ({entry['law']} law)", anchor="sweep")
    pg.p(f"{entry['csv']}: {' '.join(entry['argv'])}")
    pg.figure(sweep_figure(rows, entry["key"], entry["law"]), "fig-sweep")


# matplotlib's markers of certified.OUTCOMES, in Plotly's names (the colors are CSS: "tab:" dropped)
SYMBOLS = {"o": "circle", "s": "square", "x": "x"}


def ellipse(ob, n=181):
    """The certified set's boundary in the plane of its positions: (xs, ys)."""
    axes, (px, py) = ob["initial_set"]["semi_axes"], ob["initial_set"]["positions"]
    a = np.linspace(0, 2 * np.pi, n)
    return axes[px] * np.cos(a), axes[py] * np.sin(a)


def certified_figure(ob, marks, sat=None):
    px, py = ob["initial_set"]["positions"]
    layout, _ = grid(1, 1)
    data = []
    for label, pts in marks.items():
        if pts:
            color, marker = certified.OUTCOMES[label]
            xs, ys = zip(*pts, strict=True)
            data.append({"type": "scatter", "x": xs, "y": ys, "mode": "markers", "name": f"{label} ({len(pts)})",
                         "marker": {"color": color.removeprefix("tab:"), "symbol": SYMBOLS[marker], "size": 6},
                         "hovertemplate": f"{px}0 = %{{x:.4g}} m<br>{py}0 = %{{y:.4g}} m<br>{label}<extra></extra>"})
    ex, ey = ellipse(ob)
    data.append({"type": "scatter", "x": ex, "y": ey, "mode": "lines", "name": f"certified: V <= c* = {ob['c_star']}",
                 "line": {"color": "black", "width": 2}, "hoverinfo": "skip"})
    if sat is not None:
        sx, sy = ellipse(sat)
        data.append({"type": "scatter", "x": sx, "y": sy, "mode": "lines", "hoverinfo": "skip",
                     "name": f"certified, saturating: V <= C = {sat['c_sat']}",
                     "line": {"color": "black", "width": 2, "dash": "dash"}})
    axis(layout, "x", title={"text": f"{px}0 (m)"})
    axis(layout, "y", title={"text": f"{py}0 (m)"}, scaleanchor="x", scaleratio=1)
    layout.update(title={"text": f"{ob['law']} law, starts at rest, heading 0: the campaigns' starts (truth plant, "
                                 "saturation on) and the certified set"}, height=600)
    return {"data": data, "layout": layout}


def certify_section(pg, out, entry):
    doc = json.loads((Path(out) / entry["certificates"]).read_text(encoding="utf-8"))
    pg.h2("Certificates (make certify: z3)", anchor="certificates")
    # the document's limits, else its records' (a certificates.json of one record states them there)
    limits = doc.get("limits") or next((o["limits"] for o in doc["obligations"] if o.get("limits")), None)
    pg.p(f"{doc['solver']} {doc['version']}, {doc['timeout_seconds']:g} s per decision"
         + (f"; thrust limits ({', '.join(limits)})" if limits else "")
         + ". A timeout is unknown, never counted as holds.")
    pg.table(["obligation", "verdict", "result", "time (s)"],
             [[code(ob["id"]), ob["verdict"], report._certificate_result(ob), f"{ob['seconds']:.1f}"]
              for ob in doc["obligations"]], numeric=(3,))
    ob, camp = certified.certified(doc), entry.get("campaign")
    if ob is None or not camp:
        return
    rows = []
    for folder in camp["folders"]:
        rows += certified.read_rows(Path(out) / folder, ob)
    sat = certified.saturated(doc, ob)
    marks, broken = certified.outcomes(ob, rows, sat)
    pg.p(f"{len(rows)} campaign starts, {certified.inside_count(ob, rows)} inside the certified set"
         + (f" (claim: arrive without ever saturating), {certified.inside_count(sat, rows)} inside the saturated "
            "set (claim: arrive)" if sat is not None else " (claim: arrive without ever saturating)")
         + f"; {len(broken)} against a claim.")
    pg.figure(certified_figure(ob, marks, sat), "fig-certified")


def settings_section(pg, out, entries):
    pg.h2("Scenario and versions", anchor="scenario")
    pg.table(["command", "as run"], [[cmd, code(" ".join(e["argv"]))] for cmd, e in entries.items()])
    settings = next((entries[c]["settings"] for c in ("simulate", "sweep") if c in entries), None)
    rows = [[k, code(json.dumps(v))] for k, v in flatten(settings).items()] if settings else []
    if "simulate" in entries and "sweep" in entries:
        diff = report.settings_differences(entries["sweep"]["settings"], entries["simulate"]["settings"])
        if diff:
            pg.p(f"The sweep ran with other settings than the runs, in: {', '.join(diff)}; the table is the runs'.")
    pg.scenario_and_versions(rows, out)


def write(out, entries):
    """report.html of the folder `out` from the manifest's entries (command -> entry); its path."""
    out = Path(out)
    pg = Page("auvpolar report")
    pg.p("Everything here is read from the files this folder's manifest.json lists (as REPORT.md is).")
    verdicts.section(pg)
    if "simulate" in entries:
        simulate_section(pg, out, entries["simulate"])
    if "sweep" in entries:
        sweep_section(pg, out, entries["sweep"])
    if "certify" in entries:
        certify_section(pg, out, entries["certify"])
    settings_section(pg, out, entries)
    return pg.write(out / NAME)
