"""report.html: a folder's report as one self-contained page, for a browser offline.

    name = html.planned("auvpolar simulate")  # NAME, or None (one warning on stderr) without the report extra
    html.write_run(out, entries)              # out/report.html from the manifest's entries (simulate, sweep, certify)
    html.write_campaign(out)                  # DIR/report.html of a campaign folder

The page holds the verdicts of proofs.json with their LaTeX as MathML (latex2mathml; the browser draws
MathML itself), the figures as Plotly plots (zoom, a readout on hover, a law switched on and off in the
legend) drawn from the data files, never from the PNG figures, plotly.js inlined once, and for a
campaign the success map, whose cells list their runs when clicked. Nothing on the page loads anything
from the network.

page.py     the page: its head, plotly.js, MathML, tables, the scenario and versions
verdicts.py the proof obligations' table
runs.py     the sections of a run folder: the runs' figures, the sweep, the certificates
campaign.py the page of a campaign folder
"""
import importlib.util
import sys

NAME = "report.html"
EXTRA = "report"
MODULES = ("plotly", "latex2mathml")


def missing():
    """The modules of the report extra that are not installed."""
    return [m for m in MODULES if importlib.util.find_spec(m) is None]


def planned(prog):
    """NAME when the page can be written, else None after one line on stderr (prog: warning: ...) naming the extra."""
    gone = missing()
    if gone:
        print(f"{prog}: warning: no {' and '.join(gone)}, so no {NAME} (pip install 'auvpolar[{EXTRA}]')",
              file=sys.stderr)
        return None
    return NAME


def write_run(out, entries):
    """Write out/report.html from the manifest's complete entries (and the one being finished); its path."""
    from . import runs
    return runs.write(out, entries)


def write_campaign(out, rows=None):
    """Write the campaign folder's report.html from its record and Parquet chunks; its path. rows: the
    rates of CAMPAIGN.md (campaign.report.table(out)), if the caller has them already."""
    from . import campaign
    return campaign.write(out, rows)
