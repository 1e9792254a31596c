"""The certified set of initial positions of `make certify` over a campaign's success map.

    python -m auvpolar.certified --out out      (after python -m derivations.certify ... --out out)

derivations/certify.py decides the certificates and writes out/certificates.json; this module, on the
runtime's side of the line (no SymPy), reads it and, for the law with a certified level c*, runs two
campaigns (`auvpolar campaign`, issue 11: the truth plant with the same thrust limits, on Dask) of
starts at rest, heading 0, drawn uniformly over a box of the certified ellipse's semi-axes times the
factor of CAMPAIGNS: 1 (most starts inside the certified set, for the check) and 12 (where the limits
bind), and, when roa-saturated certifies a larger set where the thrusters saturate, a third over its
box. It draws each start by its outcome next to the ellipses (out/certified_set.png) and checks both
claims: every start inside the certified set must arrive without ever saturating, and every start
inside the saturated set must arrive. A violation is reported and the command exits 1 (a
certificate that a simulation contradicts is a finding, never hidden).
"""
import argparse
import json
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

from .certified_set import (  # the check's names, read by tests and the page
    CAMPAIGNS,  # noqa: F401 (the fixed campaigns' folders, read by the tests)
    CERTIFICATES,
    CONDITION,
    FIGURE,
    OUTCOMES,
    SAMPLES,
    SATURATED_CAMPAIGN,  # noqa: F401 (the saturated set's campaign folder, read by the tests)
    SEED,
    campaign_argv,
    campaigns,
    certified,
    inside_count,
    outcomes,
    read_rows,
    saturated,
)


def figure(doc, ob, marks, path):
    """Write the figure to `path` (atomically)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse

    from .atomic import open_for_write

    fig, ax = plt.subplots(figsize=(6, 5))
    if ob is None:
        ax.text(0.5, 0.5, "no law has a certified level", ha="center")
    else:
        axes, (px, py) = ob["initial_set"]["semi_axes"], ob["initial_set"]["positions"]
        for label, pts in marks.items():
            if pts:
                color, marker = OUTCOMES[label]
                ax.scatter(*zip(*pts, strict=True), s=14, c=color, marker=marker, label=f"{label} ({len(pts)})")
        ax.add_patch(Ellipse((0, 0), 2 * axes[px], 2 * axes[py], fill=False, lw=2, color="k",
                             label=f"certified: V <= c* = {ob['c_star']}"))
        sat = saturated(doc, ob)
        if sat is not None:
            sa = sat["initial_set"]["semi_axes"]
            ax.add_patch(Ellipse((0, 0), 2 * sa[px], 2 * sa[py], fill=False, lw=2, color="k", ls="--",
                                 label=f"certified, saturating: V <= C = {sat['c_sat']}"))
        lim_txt = ", ".join(f"|{f}| <= {float(Fraction(x)):.4g} {u}"
                            for f, x, u in zip(ob["forces"], ob["limits"], ob["units"], strict=True))
        ax.set_title(f"{ob['law']} law, starts at rest, heading 0: campaign (truth plant, saturation on)\n"
                     f"{lim_txt}", fontsize=8)
        ax.set_xlabel(f"{px}0 (m)")
        ax.set_ylabel(f"{py}0 (m)")
        ax.set_aspect("equal")
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    with open_for_write(Path(path), "wb") as fh:
        fig.savefig(fh, dpi=120, format="png")
    plt.close(fig)


def main(argv=None):
    from . import html, manifest, report
    ap = argparse.ArgumentParser(prog="python -m auvpolar.certified", description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help=f"the folder of make certify's {CERTIFICATES}; "
                                                  f"{FIGURE} and the campaigns' folders are written there")
    ap.add_argument("--samples", type=int, default=SAMPLES, help=f"starts per campaign (default {SAMPLES})")
    ap.add_argument("--generated", metavar="DIR", default=None,
                    help="the generated folder of the spec that make certify decided (default: generated/)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    try:
        doc = json.loads((out / CERTIFICATES).read_text())
        doc["obligations"], doc["scenario"]
    except (OSError, ValueError, KeyError) as exc:
        print(f"certified: --out {out}: no {CERTIFICATES} of make certify there ({type(exc).__name__}: {exc})",
              file=sys.stderr)
        return 2
    if args.samples < 1:
        print(f"certified: --samples must be an integer >= 1, got {args.samples}", file=sys.stderr)
        return 2
    try:
        manifest.prepare(out)
    except manifest.OutputError as exc:
        print(f"certified: {exc}", file=sys.stderr)
        return 2
    ob = certified(doc)
    sat = saturated(doc, ob) if ob is not None else None
    folders = campaigns(doc, ob) if ob is not None else {}
    marks, broken, inside, inside_sat = {k: [] for k in OUTCOMES}, [], 0, 0
    page = html.planned("certified")           # None without the report extra (one warning)
    manifest.begin(out, "certify", [FIGURE, *([page] if page else [])])
    if ob is not None:
        rows = []
        for folder, span in folders.items():
            run = subprocess.run(campaign_argv(doc, ob, out / folder, span, args.samples, args.generated),
                                 capture_output=True, text=True)
            if run.returncode != 0:
                print(f"certified: the campaign {folder} failed (exit {run.returncode}):\n{run.stderr}",
                      file=sys.stderr)
                return 1
            rows += read_rows(out / folder, ob)
        marks, broken = outcomes(ob, rows, sat)
        inside = inside_count(ob, rows)
        inside_sat = inside_count(sat, rows) if sat is not None else 0
    figure(doc, ob, marks, out / FIGURE)
    entry = {"argv": ["python", "-m", "auvpolar.certified", *(argv if argv is not None else sys.argv[1:])],
             "certificates": CERTIFICATES, "figure": FIGURE, "files": [FIGURE, *([page] if page else [])],
             "campaign": {"folders": folders, "condition": CONDITION, "samples": args.samples, "seed": SEED,
                          "inside": inside, "inside_saturated": inside_sat if sat is not None else None,
                          "broken": broken} if ob is not None else None}
    entries = {**manifest.complete(out), "certify": entry}     # what both reports are drawn from
    if page:
        html.write_run(out, entries)
    manifest.finish(out, "certify", entry)
    if "simulate" in entries:      # REPORT.md is built from the manifest: keep it in step with it
        report.write(out, entries)
    print(f"certified: wrote {out / FIGURE}" + (f", {out / page}" if page else "")
          + (f" and {out / report.NAME}" if "simulate" in entries else ""))
    if ob is not None:
        print(f"certified: {inside} campaign starts inside the certified set"
              + (f", {inside_sat} inside the saturated set (roa-saturated)" if sat is not None else "")
              + f", {len(broken)} broke a claim")
    if broken:
        print(f"certified: the certificate is contradicted at {broken[:3]}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
