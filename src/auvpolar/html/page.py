"""One self-contained HTML page: its head (style, plotly.js inlined once, before the first figure),
sections, tables, MathML and the Plotly figures, written atomically.

    pg = page.Page("auvpolar report")
    pg.h2("Proof obligations"); pg.table(["id", "claim"], [[code("eq5"), math(r"\\dot e = ...")]])
    pg.figure(fig, "fig-e")           # a plotly Figure: its div and the script that draws it
    pg.write(out / "report.html")

A cell or paragraph is text (escaped here) unless it is Markup (already HTML: math(), code(), link()).
"""
import html
import json
import os
from pathlib import Path

from .. import atomic, paths, report
from .. import versions as package_versions

STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1200px; padding: 0 1em; color: #222; }
h1 { font-size: 1.6em; } h2 { margin-top: 1.6em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; vertical-align: top; text-align: left; }
th { background: #f3f3f3; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.verdict-holds { color: #176117; } .verdict-refuted, .verdict-does-not-hold { color: #a11; font-weight: bold; }
.verdict-undecided { color: #a60; font-weight: bold; }
math { font-size: 1.05em; }
.plot { margin: 0.8em 0; }
.runs { max-height: 24em; overflow-y: auto; display: inline-block; }
code { background: #f5f5f5; padding: 0 0.2em; }
"""
# no button that would leave the page: plotly.js 3 shows "Share chart" (an upload to Plotly Cloud) by default
CONFIG = {"displaylogo": False, "responsive": True, "showSendToCloud": False}
# the versions a page names: the runtime's and the page's own two (the report extra)
VERSIONED = ("auvpolar", "casadi", "numpy", "plotly", "latex2mathml")


class Markup(str):
    """Text that is already HTML: put on the page as it is."""


def esc(text):
    return text if isinstance(text, Markup) else Markup(html.escape(str(text)))


def code(text):
    return Markup(f"<code>{html.escape(str(text))}</code>")


def link(href, text):
    return Markup(f'<a href="{html.escape(href, quote=True)}">{html.escape(text)}</a>')


def math(latex, display=False):
    """LaTeX as a MathML element (latex2mathml); one it cannot read stays LaTeX, as code."""
    from latex2mathml.converter import convert
    try:
        return Markup(convert(latex, display="block" if display else "inline"))
    except Exception:            # latex2mathml raises its own and plain errors for what it cannot parse
        return code(latex)


def number(x, fmt=".4g"):
    if x is None or (isinstance(x, float) and x != x):
        return "-"
    return format(x, fmt) if isinstance(x, float | int) and not isinstance(x, bool) else str(x)


def versions():
    """{package: version} of the runtime writing the page, and python's."""
    return package_versions.of(VERSIONED)


def glossary_href(out):
    """docs/glossary.md relative to the folder `out` (in a checkout), else None (an installed wheel has no docs)."""
    path = paths.ROOT / "docs" / "glossary.md"
    if not path.is_file():
        return None
    return Path(os.path.relpath(path, Path(out).resolve())).as_posix()


flatten = report.flatten


LAYOUT = {"paper_bgcolor": "white", "plot_bgcolor": "white", "hovermode": "closest", "font": {"size": 12},
          "margin": {"t": 60, "r": 30}}
AXIS = {"gridcolor": "#e5e5e5", "zeroline": False, "linecolor": "#888", "showline": True, "exponentformat": "power"}


def grid(rows, cols, titles=None, hgap=0.07, vgap=0.08):
    """make_subplots' layout as a plain dict: axes for a rows x cols grid (row 1 at the top); (layout, ref)
    with ref(i, j) -> ("x3", "y3"), the axis names a trace of subplot (i, j), both from 1, takes."""
    layout, notes = dict(LAYOUT), []
    w, h = (1 - hgap * (cols - 1)) / cols, (1 - vgap * (rows - 1)) / rows
    for i in range(rows):
        for j in range(cols):
            k = i * cols + j + 1
            suffix = "" if k == 1 else str(k)
            x0, y1 = j * (w + hgap), 1 - i * (h + vgap)
            layout[f"xaxis{suffix}"] = {**AXIS, "domain": [x0, x0 + w], "anchor": f"y{suffix}"}
            layout[f"yaxis{suffix}"] = {**AXIS, "domain": [y1 - h, y1], "anchor": f"x{suffix}"}
            if titles:
                notes.append({"text": titles[k - 1], "x": x0 + w / 2, "y": y1, "xref": "paper", "yref": "paper",
                              "xanchor": "center", "yanchor": "bottom", "showarrow": False, "font": {"size": 13}})
    layout["annotations"] = notes

    def ref(i, j):
        k = (i - 1) * cols + j
        return ("x", "y") if k == 1 else (f"x{k}", f"y{k}")
    return layout, ref


def axis(layout, name, **kw):
    """Set keys of the layout's axis `name` ("x2", "y", ...)."""
    layout[f"{name[0]}axis{name[1:]}"].update(kw)


class Page:
    def __init__(self, title):
        self.title = title
        self.parts = [f"<h1>{html.escape(title)}</h1>"]
        self.figures = 0

    def h2(self, text, anchor=None):
        ident = f' id="{html.escape(anchor, quote=True)}"' if anchor else ""
        self.parts.append(f"<h2{ident}>{esc(text)}</h2>")

    def h3(self, text):
        self.parts.append(f"<h3>{esc(text)}</h3>")

    def p(self, text):
        self.parts.append(f"<p>{esc(text)}</p>")

    def raw(self, markup):
        self.parts.append(markup)

    def table(self, head, rows, numeric=(), ident=None):
        """A table; the columns whose index is in `numeric` are right-aligned."""
        attr = f' id="{html.escape(ident, quote=True)}"' if ident else ""
        lines = [f"<table{attr}><thead><tr>" + "".join(f"<th>{esc(h)}</th>" for h in head) + "</tr></thead><tbody>"]
        for row in rows:
            lines.append("<tr>" + "".join(f'<td{" class=num" if i in numeric else ""}>{esc(c)}</td>'
                                          for i, c in enumerate(row)) + "</tr>")
        self.parts.append("\n".join(lines) + "</tbody></table>")

    def figure(self, fig, div_id):
        """A figure ({"data": [...], "layout": {...}}, plotly.js's own form: plotly.py's validation of
        graph objects would take seconds a run) as its div and script; plotly.js itself is in the head."""
        import plotly.io as pio
        self.figures += 1
        self.parts.append('<div class="plot">' + pio.to_html(
            fig, validate=False, full_html=False, include_plotlyjs=False, div_id=div_id, config=CONFIG,
            default_height=fig["layout"].get("height", 450)) + "</div>")

    def script(self, js, data=None):
        """An inline script; `data` (JSON) is given to it as the constant DATA."""
        head = f"const DATA = {json.dumps(data, allow_nan=False, separators=(',', ':'))};\n" if data is not None else ""
        self.parts.append("<script>(function () {\n" + head.replace("</", "<\\/") + js + "\n})();</script>")

    def scenario_and_versions(self, rows, out):
        """The settings table (rows of (key, value)), the versions, the glossary's link."""
        self.table(["setting", "value"], rows)
        self.p("Versions (the runtime that wrote this page): "
               + ", ".join(f"{k} {v}" for k, v in versions().items()) + ".")
        href = glossary_href(out)
        self.raw("<p>Symbols, units and terms: " + (link(href, "docs/glossary.md") if href else
                                                     "docs/glossary.md of the auvpolar repository") + ".</p>")

    def render(self):
        js = ""
        if self.figures:
            from plotly.offline import get_plotlyjs
            js = "<script>" + get_plotlyjs().replace("</script", "<\\/script") + "</script>"
        return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                f"<title>{html.escape(self.title)}</title><style>{STYLE}</style>{js}</head><body>\n"
                + "\n".join(self.parts) + "\n</body></html>\n")

    def write(self, path):
        atomic.write_text(path, self.render())
        return Path(path)
