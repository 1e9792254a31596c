"""report.html of a campaign folder, from its record (campaign.json) and Parquet chunks: the verdicts,
the table of CAMPAIGN.md's rates (report.table), the success map, whose cells list their runs when
clicked (start values, status, arrival time; LIST_MAX per cell), with the certified set drawn over it when the folder
or the folder above it holds make certify's certificates.json for the map's two start keys, the
arrival times, the configuration and versions."""
import json
import math
from pathlib import Path

import numpy as np

from .. import certified_set as certified
from ..campaign import grid as map_grid
from ..campaign import report, store
from . import NAME, verdicts
from .page import Page, axis, code, flatten, grid, number
from .runs import ellipse

MAP_ID, LIST_ID = "fig-success-map", "cell-runs"
PANEL_PX, GAP_PX = 250, 100        # a map panel's height and the gap between two rows of panels
LIST_MAX = 100                     # runs listed per cell of the map (the lowest indices)
ARRIVAL_BINS = 40                  # bins of the arrival-time histogram over [0, t_final]


def certificate_over(out, keys):
    """The certified record (certified.certified) of out/ or its parent's certificates.json whose two
    position keys are the map's (in either order), with the order: (record, swapped) or None."""
    for folder in (Path(out), Path(out).parent):
        path = folder / certified.CERTIFICATES
        if not path.is_file():
            continue
        ob = certified.certified(json.loads(path.read_text(encoding="utf-8")))
        if ob is None:
            continue
        pos = [f"{p}0" for p in ob["initial_set"]["positions"]]
        if pos == list(keys) or pos == list(keys)[::-1]:
            return ob, pos != list(keys), path
    return None


def _finite(a, digits=6):
    return [None if not math.isfinite(x) else float(f"{x:.{digits}g}") for x in np.asarray(a, float)]


def listed_rows(cell, index):
    """The rows a cell's listing holds, in index order: each cell's LIST_MAX lowest indices, so the
    page stays the same size however many runs a campaign has (every run is in the Parquet chunks)."""
    order = np.lexsort((index, cell))                  # by cell, then index
    sorted_cell = cell[order]
    first = np.searchsorted(sorted_cell, sorted_cell, side="left")
    keep = order[(np.arange(order.size) - first < LIST_MAX) & (sorted_cell >= 0)]
    return keep[np.argsort(index[keep], kind="stable")]


def merge_listed(listing, rows):
    """The listing (columns, each with "cell" and "index", in listed_rows' order) with a chunk's rows
    added, by listed_rows' rule. When the chunk's indices all come after the listing's (chunks read in
    index order), a cell takes the chunk's first rows up to its LIST_MAX and nothing is sorted again:
    at 10^6 runs the full merge would sort the whole listing once per chunk."""
    rows = {k: v[listed_rows(rows["cell"], rows["index"])] for k, v in rows.items()}
    if not listing:
        return rows
    if rows["index"].size and rows["index"].min() > listing["index"].max():
        cells = int(max(listing["cell"].max(), rows["cell"].max(initial=-1))) + 1
        room = LIST_MAX - np.bincount(listing["cell"], minlength=cells)
        order = np.argsort(rows["cell"], kind="stable")       # by cell, each in index order
        sorted_cell = rows["cell"][order]
        rank = np.empty(order.size, dtype=np.int64)
        rank[order] = np.arange(order.size) - np.searchsorted(sorted_cell, sorted_cell, side="left")
        take = rank < room[rows["cell"]]
        return {k: np.concatenate([listing[k], v[take]]) for k, v in rows.items()}
    both = {k: np.concatenate([listing[k], v]) for k, v in rows.items()}
    chosen = listed_rows(both["cell"], both["index"])
    return {k: v[chosen] for k, v in both.items()}


def panels(out, cfg):
    """Per (law, condition) of the campaign: its map cells (rate, n) and its listed rows (listed_rows),
    columnar, each with its cell; counted and listed chunk by chunk (map_grid.map_counts)."""
    (kx, logx, _), (ky, logy, _) = map_grid.map_axes(cfg)
    chunks = store.groups(out)
    found = []
    for law in cfg.laws:
        for cond in cfg.conditions:
            if (law, cond) not in chunks:
                continue
            listing = {}

            def keep(c, cell, listing=listing):
                rows = {"cell": cell, "index": c["index"].astype(np.int64), "x": c[kx], "y": c[ky],
                        "status": c["status"], "t": np.where(c["arrived"].astype(bool), c["t_arrival"], np.nan),
                        "kept": c["station_kept"].astype(bool)}
                listing.update(merge_listed(listing, rows))

            ex, ey, n, kept = map_grid.map_counts(out, cfg, chunks[(law, cond)],
                                                  ["index", "arrived", "t_arrival", "status"], keep)
            with np.errstate(invalid="ignore", divide="ignore"):
                rate = np.where(n > 0, kept / n, np.nan)
            found.append({"law": law, "condition": cond, "ex": ex, "ey": ey, "n": n, "rate": rate,
                          "rows": {"cell": listing["cell"].tolist(), "index": listing["index"].tolist(),
                                   "x": _finite(listing["x"]), "y": _finite(listing["y"]),
                                   "status": [str(v) for v in listing["status"]], "t": _finite(listing["t"]),
                                   "kept": listing["kept"].tolist()}})
    return (kx, logx), (ky, logy), found


def map_figure(cfg, axx, axy, found, cert):
    (kx, logx), (ky, logy) = axx, axy
    laws, conds = cfg.laws, cfg.conditions
    # the gaps in pixels (an axis title and the next panel's title), whatever the number of conditions
    area = PANEL_PX * len(conds) + GAP_PX * (len(conds) - 1)
    layout, ref = grid(len(conds), len(laws), titles=[f"{law}, {c}" for c in conds for law in laws], hgap=0.06,
                       vgap=GAP_PX / area)
    data = []
    for k, p in enumerate(found):
        xa, ya = ref(conds.index(p["condition"]) + 1, laws.index(p["law"]) + 1)
        ex, ey, n = p["ex"], p["ey"], p["n"]
        # customdata[iy][ix] = [runs, x lo, x hi, y lo, y hi]: the cell's hover readout
        custom = [[[int(n[i, j]), ex[i], ex[i + 1], ey[j], ey[j + 1]] for i in range(len(ex) - 1)]
                  for j in range(len(ey) - 1)]
        z = [[None if math.isnan(v) else float(v) for v in r] for r in p["rate"].T]
        data.append({"type": "heatmap", "x": ex, "y": ey, "z": z, "zmin": 0, "zmax": 1, "colorscale": "Viridis",
                     "xaxis": xa, "yaxis": ya, "meta": k, "customdata": custom, "showscale": k == 0,
                     "colorbar": {"title": {"text": "success"}, "len": min(1.0, 400 / area), "y": 1, "yanchor": "top"},
                     "hovertemplate": f"{p['law']}, {p['condition']}<br>{kx} in [%{{customdata[1]:.4g}}, "
                                      f"%{{customdata[2]:.4g}}]<br>{ky} in [%{{customdata[3]:.4g}}, "
                                      "%{customdata[4]:.4g}]<br>runs: %{customdata[0]}<br>success: "
                                      "%{z:.1%}<extra>click: list the runs</extra>"})
        if cert is not None:
            ob, swapped, _ = cert
            xs, ys = ellipse(ob)
            if swapped:
                xs, ys = ys, xs
            data.append({"type": "scatter", "x": xs, "y": ys, "xaxis": xa, "yaxis": ya, "mode": "lines",
                         "line": {"color": "#d62728", "width": 2.5}, "hoverinfo": "skip",
                         "name": f"certified set: V <= c* = {ob['c_star']}", "legendgroup": "cert",
                         "showlegend": k == 0})
        axis(layout, xa, title={"text": kx}, type="log" if logx else "linear")
        axis(layout, ya, title={"text": ky}, type="log" if logy else "linear")
    layout.update(title={"text": "success rate (station kept) over the drawn starts: click a cell to list its runs"},
                  height=area + 190, margin={"t": 80, "b": 110, "r": 30},
                  legend={"orientation": "h", "y": -70 / area, "yanchor": "top"})
    return {"data": data, "layout": layout}


def arrival_figure(cfg, out):
    chunks = store.groups(out)
    t_final = cfg.scn().t_final
    # counted here, ARRIVAL_BINS bins over [0, t_final]: the page holds the counts, not the runs
    edges = np.linspace(0, t_final, ARRIVAL_BINS + 1)
    layout, ref = grid(1, len(cfg.laws), titles=list(cfg.laws))
    data = []
    for j, law in enumerate(cfg.laws, 1):
        xa, ya = ref(1, j)
        for k, cond in enumerate(cfg.conditions):
            if (law, cond) not in chunks:
                continue
            counts, _ = store.histogram(out, chunks[(law, cond)], "t_arrival", edges, where="arrived")
            if not counts.any():         # no run arrived: no bars (plotly.js draws an empty histogram as NaN paths)
                continue
            data.append({"type": "bar", "x": ((edges[:-1] + edges[1:]) / 2).tolist(), "y": counts.tolist(),
                         "width": t_final / ARRIVAL_BINS,
                         "customdata": np.column_stack([edges[:-1], edges[1:]]).tolist(),
                         "xaxis": xa, "yaxis": ya, "name": cond, "legendgroup": cond, "showlegend": j == 1,
                         "opacity": 0.6, "marker": {"color": f"hsl({(k * 67) % 360}, 60%, 45%)"},
                         "hovertemplate": f"{law}, {cond}<br>t from %{{customdata[0]:.3g}} to %{{customdata[1]:.3g}} s"
                                          "<br>%{y} runs<extra></extra>"})
        axis(layout, xa, title={"text": "t arrival (s)"}, range=[0, t_final])
        if j > 1:
            axis(layout, ya, matches="y")
    axis(layout, "y", title={"text": "runs that arrived, per bin"})
    layout.update(title={"text": "arrival times (the runs that arrived)"}, barmode="overlay", height=400,
                  legend={"title": {"text": "condition (click: hide/show)"}})
    return {"data": data, "layout": layout}


# The cell listing: a click on a heatmap cell writes that cell's runs into the table below the map.
LIST_JS = """
const gd = document.getElementById(DATA.map);
const box = document.getElementById(DATA.list);
const fmt = (v) => v === null ? "-" : String(v);
gd.on("plotly_click", function (ev) {
  const pt = ev.points.find((p) => p.data.type === "heatmap");
  if (!pt) return;
  const panel = DATA.panels[pt.data.meta];
  const iy = pt.pointNumber[0], ix = pt.pointNumber[1];
  const cell = ix * DATA.bins + iy;
  const r = panel.rows;
  const lines = [];
  for (let i = 0; i < r.cell.length; i++) {
    if (r.cell[i] !== cell) continue;
    lines.push("<tr><td class=num>" + r.index[i] + "</td><td class=num>" + fmt(r.x[i]) + "</td><td class=num>" +
               fmt(r.y[i]) + "</td><td>" + r.status[i] + "</td><td class=num>" + fmt(r.t[i]) + "</td><td>" +
               (r.kept[i] ? "yes" : "no") + "</td></tr>");
  }
  const head = "<tr><th>index</th><th>" + DATA.keys[0] + "</th><th>" + DATA.keys[1] +
               "</th><th>status</th><th>arrival time (s)</th><th>station kept</th></tr>";
  const runs = pt.customdata[0];
  const shown = lines.length < runs ? ", the " + lines.length + " of lowest index listed (every run is in " +
                                      "the folder's chunks/*.parquet)" : "";
  box.innerHTML = "<p id='" + DATA.list + "-caption'>" + panel.law + ", " + panel.condition + ": " +
                  DATA.keys[0] + " in [" + pt.customdata[1].toPrecision(4) + ", " + pt.customdata[2].toPrecision(4) +
                  "], " + DATA.keys[1] + " in [" + pt.customdata[3].toPrecision(4) + ", " +
                  pt.customdata[4].toPrecision(4) + "]: " + runs + " runs" + shown + "</p>" +
                  "<div class=runs><table><thead>" + head + "</thead><tbody>" + lines.join("") +
                  "</tbody></table></div>";
});
"""


def rates_table(pg, cfg, rows):
    pct = lambda x: f"{100 * x:.1f} %"
    pg.table(["law", "condition", "n", "success (station kept)", "kept from the first arrival", "first passage",
              report.MEDIAN_ARRIVAL_HEADING, report.MEDIAN_EXCURSION_HEADING, "stiff stop", "ran away", "tau held"],
             [[law, cond, r["n"], pct(r["success"]), pct(r["kept_first"]), pct(r["first_passage"]),
               number(r[report.MEDIAN_ARRIVAL], ".3g"), number(r[report.MEDIAN_EXCURSION], ".3g"), pct(r["stiff"]),
               pct(r["ran_away"]), pct(r["held"])]
              for law in cfg.laws for cond in cfg.conditions if (r := rows.get((law, cond))) is not None],
             numeric=(2, 3, 4, 5, 6, 7, 8, 9, 10))


def write(out, rows=None):
    """DIR/report.html of the campaign folder `out`; its path. rows: report.table(out), if the caller has it
    already (CAMPAIGN.md's)."""
    out = Path(out)
    cfg, rec = store.load_config(out), store.read_record(out)
    pg = Page(f"Campaign {rec['spec_hash'][:12]}")
    pg.p(f"{cfg.samples} trajectories per law and condition, seed {cfg.seed}, scenario {cfg.source}; drawn: "
         f"{', '.join(v.text() for v in cfg.vary) or 'nothing'}; mismatch |delta| <= {cfg.mismatch:g}. Success: "
         "station keeping, as CAMPAIGN.md defines it.")
    pg.h2("Success and arrival", anchor="rates")
    rates_table(pg, cfg, report.table(out) if rows is None else rows)
    axx, axy, found = panels(out, cfg)
    cert = certificate_over(out, (axx[0], axy[0]))
    pg.h2("Success map", anchor="success-map")
    if cert is not None:
        pg.p(f"The red line is the certified set of {cert[2]} ({cert[0]['law']} law, V <= c* = {cert[0]['c_star']}, "
             "starts at rest, heading 0).")
    pg.figure(map_figure(cfg, axx, axy, found, cert), MAP_ID)
    pg.raw(f'<div id="{LIST_ID}"><p>Click a cell of the map to list its runs.</p></div>')
    pg.script(LIST_JS, {"map": MAP_ID, "list": LIST_ID, "bins": map_grid.bins_per_axis(cfg.samples),
                        "keys": [axx[0], axy[0]],
                        "panels": [{"law": p["law"], "condition": p["condition"], "rows": p["rows"]} for p in found]})
    pg.figure(arrival_figure(cfg, out), "fig-arrivals")
    verdicts.section(pg)
    pg.h2("Configuration and versions", anchor="scenario")
    pg.p("The campaign ran with " + ", ".join(f"{k} {v}" for k, v in rec["versions"].items()) + ".")
    pg.scenario_and_versions([[k, code(json.dumps(v))] for k, v in flatten(rec["campaign"]).items()], out)
    return pg.write(out / NAME)
