"""report.html of a campaign folder, from its record (campaign.json) and Parquet chunks: the verdicts,
the table of CAMPAIGN.md's rates (report.table), the success map, whose cells list their runs when
clicked (start values, status, arrival time), with the certified set drawn over it when the folder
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


def bin_of(values, e):
    """Each value's bin in `e` as numpy.histogram counts it (the last bin holds its right edge), -1 outside."""
    i = np.searchsorted(e, values, side="right") - 1
    i[values == e[-1]] = len(e) - 2
    i[(values < e[0]) | (values > e[-1])] = -1
    return i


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


def panels(out, cfg):
    """Per (law, condition) of the campaign: its map cells (rate, n) and its rows, columnar, each with its cell."""
    (kx, logx, limx), (ky, logy, limy) = map_grid.map_axes(cfg)
    bins = map_grid.bins_per_axis(cfg.samples)      # success_map.png's grid
    cols = store.columns_by_group(out, ["index", kx, ky, "station_kept", "arrived", "t_arrival", "status"])
    found = []
    for law in cfg.laws:
        for cond in cfg.conditions:
            c = cols.get((law, cond))
            if c is None:
                continue
            ex, ey = map_grid.edges(logx, limx, c[kx], bins), map_grid.edges(logy, limy, c[ky], bins)
            ix, iy = bin_of(c[kx], ex), bin_of(c[ky], ey)
            cell = np.where((ix >= 0) & (iy >= 0), ix * bins + iy, -1)
            n = np.zeros((bins, bins))
            kept = np.zeros((bins, bins))
            inside = cell >= 0
            np.add.at(n, (ix[inside], iy[inside]), 1)
            np.add.at(kept, (ix[inside], iy[inside]), c["station_kept"][inside].astype(float))
            with np.errstate(invalid="ignore", divide="ignore"):
                rate = np.where(n > 0, kept / n, np.nan)
            order = np.argsort(c["index"], kind="stable")
            t = np.where(c["arrived"].astype(bool), c["t_arrival"], np.nan)
            found.append({"law": law, "condition": cond, "ex": ex, "ey": ey, "n": n, "rate": rate,
                          "rows": {"cell": cell[order].tolist(), "index": c["index"][order].astype(int).tolist(),
                                   "x": _finite(c[kx][order]), "y": _finite(c[ky][order]),
                                   "status": [str(s) for s in np.asarray(c["status"])[order]],
                                   "t": _finite(t[order]), "kept": c["station_kept"][order].astype(bool).tolist()}})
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
    cols = store.columns_by_group(out, ["arrived", "t_arrival"])
    t_final = cfg.scn().t_final
    layout, ref = grid(1, len(cfg.laws), titles=list(cfg.laws))
    data = []
    for j, law in enumerate(cfg.laws, 1):
        xa, ya = ref(1, j)
        for k, cond in enumerate(cfg.conditions):
            c = cols.get((law, cond))
            if c is None:
                continue
            t = c["t_arrival"][c["arrived"].astype(bool)]
            if not t.size:               # no run arrived: no bars (plotly.js draws an empty histogram as NaN paths)
                continue
            data.append({"type": "histogram", "x": t, "xaxis": xa, "yaxis": ya, "name": cond, "legendgroup": cond,
                         "xbins": {"start": 0, "end": t_final, "size": t_final / 40}, "showlegend": j == 1,
                         "opacity": 0.6, "marker": {"color": f"hsl({(k * 67) % 360}, 60%, 45%)"},
                         "hovertemplate": f"{law}, {cond}<br>t in %{{x}} s<br>%{{y}} runs<extra></extra>"})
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
  box.innerHTML = "<p id='" + DATA.list + "-caption'>" + panel.law + ", " + panel.condition + ": " +
                  DATA.keys[0] + " in [" + pt.customdata[1].toPrecision(4) + ", " + pt.customdata[2].toPrecision(4) +
                  "], " + DATA.keys[1] + " in [" + pt.customdata[3].toPrecision(4) + ", " +
                  pt.customdata[4].toPrecision(4) + "]: " + lines.length + " runs</p>" +
                  "<div class=runs><table><thead>" + head + "</thead><tbody>" + lines.join("") +
                  "</tbody></table></div>";
});
"""


def rates_table(pg, cfg, out):
    rows = report.table(out)
    pct = lambda x: f"{100 * x:.1f} %"
    pg.table(["law", "condition", "n", "success (station kept)", "kept from the first arrival", "first passage",
              report.MEDIAN_ARRIVAL_HEADING, report.MEDIAN_EXCURSION_HEADING, "stiff stop", "ran away", "tau held"],
             [[law, cond, r["n"], pct(r["success"]), pct(r["kept_first"]), pct(r["first_passage"]),
               number(r[report.MEDIAN_ARRIVAL], ".3g"), number(r[report.MEDIAN_EXCURSION], ".3g"), pct(r["stiff"]),
               pct(r["ran_away"]), pct(r["held"])]
              for law in cfg.laws for cond in cfg.conditions if (r := rows.get((law, cond))) is not None],
             numeric=(2, 3, 4, 5, 6, 7, 8, 9, 10))


def write(out):
    """DIR/report.html of the campaign folder `out`; its path."""
    out = Path(out)
    cfg, rec = store.load_config(out), store.read_record(out)
    pg = Page(f"Campaign {rec['spec_hash'][:12]}")
    pg.p(f"{cfg.samples} trajectories per law and condition, seed {cfg.seed}, scenario {cfg.source}; drawn: "
         f"{', '.join(v.text() for v in cfg.vary) or 'nothing'}; mismatch |delta| <= {cfg.mismatch:g}. Success: "
         "station keeping, as CAMPAIGN.md defines it.")
    pg.h2("Success and arrival", anchor="rates")
    rates_table(pg, cfg, out)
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
