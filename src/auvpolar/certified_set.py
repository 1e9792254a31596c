"""What the certify check reads and decides, without writing anything: the certified record of
certificates.json, the campaigns over its set's box, each start's outcome and the count inside the
certified ellipse. certified.py (`python -m auvpolar.certified`) runs it and writes the figure and
report.html, whose campaign pages read it too (so neither imports the other's writer)."""
import sys
from pathlib import Path

CERTIFICATES, FIGURE = "certificates.json", "certified_set.png"
SAMPLES = 300      # starts of each campaign
# folder -> the box its starts cover, in certified semi-axes: pi/4 of the first one's starts are inside
# the certified set; the second reaches where the limits bind (out to 10 m and more, at Section 4's gains)
CAMPAIGNS = {"certified-campaign-near": 1.0, "certified-campaign-wide": 12.0}
# and, when roa-saturated certifies a larger set (where the thrusters saturate), a box of its semi-axes
SATURATED_CAMPAIGN = "certified-campaign-saturated"
SEED = 13
CONDITION = "saturation"
OUTCOMES = {"arrived, never saturated": ("tab:green", "o"), "arrived, saturated on the way": ("tab:orange", "s"),
            "did not arrive": ("tab:red", "x")}


def certified(doc):
    """The roa-saturation record with a certified set of starts, or None."""
    return next((o for o in doc["obligations"] if o["id"].startswith("roa-saturation-") and o.get("initial_set")),
                None)


def saturated(doc, ob):
    """The roa-saturated record of ob's law with its set of starts (converging, saturating on the way),
    or None."""
    return next((o for o in doc["obligations"] if o["id"] == f"roa-saturated-{ob['law']}" and o.get("initial_set")),
                None)


def campaigns(doc, ob):
    """{folder: span in ob's semi-axes}: CAMPAIGNS, and SATURATED_CAMPAIGN over the box of the
    saturated set's semi-axes when there is one."""
    sat = saturated(doc, ob)
    if sat is None:
        return dict(CAMPAIGNS)
    px = ob["initial_set"]["positions"][0]
    return {**CAMPAIGNS, SATURATED_CAMPAIGN: sat["initial_set"]["semi_axes"][px] / ob["initial_set"]["semi_axes"][px]}


def _inside(ob, r):
    axes, (px, py) = ob["initial_set"]["semi_axes"], ob["initial_set"]["positions"]
    return (r[f"{px}0"] / axes[px])**2 + (r[f"{py}0"] / axes[py])**2 <= 1


def campaign_argv(doc, ob, folder, span, samples=SAMPLES, generated=None):
    """`auvpolar campaign` over starts at rest, heading 0, in the box of span x the semi-axes (of the
    generated folder `generated`, else the default one)."""
    axes, (px, py) = ob["initial_set"]["semi_axes"], ob["initial_set"]["positions"]
    rest = [f"--set={k}=0" for k in ("psi0", "u0", "v0", "r0")]
    return [sys.executable, "-m", "auvpolar", "campaign", *(["--generated", str(generated)] if generated else []),
            "--scenario", doc["scenario"], "--law", ob["law"],
            "--conditions", CONDITION, f"--set={px}0={axes[px] / 2!r}", f"--set={py}0={axes[py] / 2!r}", *rest,
            "--samples", str(samples), "--vary", f"{px}0=uniform:{-span * axes[px]!r}:{span * axes[px]!r}",
            "--vary", f"{py}0=uniform:{-span * axes[py]!r}:{span * axes[py]!r}", "--seed", str(SEED),
            "--out", str(folder), "--resume", "--no-progress", "--no-plots"]


def outcomes(ob, rows, sat=None):
    """({outcome: [(x0, y0), ...]}, the rows that break a claim): inside ob's set a start must arrive
    without ever saturating; inside the saturated set `sat` (roa-saturated's record), it must arrive."""
    px, py = ob["initial_set"]["positions"]
    forces = ob["forces"]
    marks = {k: [] for k in OUTCOMES}
    broken = []
    for r in rows:
        saturated_run = any(r[f"sat_time_{f}"] > 0 for f in forces)
        key = ("arrived, saturated on the way" if saturated_run else "arrived, never saturated") if r["arrived"] \
            else "did not arrive"
        marks[key].append((r[f"{px}0"], r[f"{py}0"]))
        claim = ("roa-saturation" if _inside(ob, r) and key != "arrived, never saturated" else
                 "roa-saturated" if sat is not None and _inside(sat, r) and key == "did not arrive" else None)
        if claim:
            broken.append({"index": int(r["index"]), px + "0": r[f"{px}0"], py + "0": r[f"{py}0"], "outcome": key,
                           "claim": claim})
    return marks, broken


def inside_count(ob, rows):
    return sum(_inside(ob, r) for r in rows)


def read_rows(folder, ob):
    import pyarrow.parquet as pq

    from .campaign import layout
    axes_keys = [f"{p}0" for p in ob["initial_set"]["positions"]]
    cols = ["index", "arrived", *axes_keys, *(f"sat_time_{f}" for f in ob["forces"])]
    rows = []
    for path in sorted((Path(folder) / layout.CHUNKS).glob("*.parquet")):
        rows += pq.read_table(path, columns=cols).to_pylist()
    return rows
