"""out/REPORT.md: the proof verdicts of proofs.json, the laws' figures side by side, and the spec's
claims beside what the simulation shows. Everything in it is read from proofs.json, the registry
(spec.json: the claims and the laws' conditions, e.g. the paper's claims with their figure and
equation numbers and its cascade condition) and the files the folder's manifest lists (manifest.py):
the runs' summaries, their figures and the folder's sweep. Nothing about a particular law or paper
is written here.
"""
import json
import math
from pathlib import Path

from . import atomic, conditions, paths, proofs, registry, sweep
from .result import RunStatus

NAME = "REPORT.md"

# Without claims in the spec: the limits the summary judges, in its words.
GENERIC_CLAIMS = ({"text": "e -> 0", "limit": "e"}, {"text": "phi -> 0", "limit": "phi"},
                  {"text": "u -> 0", "limit": "u"}, {"text": "v -> 0", "limit": "v"}, {"text": "r -> 0", "limit": "r"},
                  {"text": "tau -> 0", "limit": "tau"}, {"text": "V_dot < 0 along the motion", "limit": "V_dot"},
                  {"text": "reaches the target", "limit": "arrival"})
# figure stem: (title, the paper's figure it redraws); the number is the caption's, never the figure's title
FIG_TITLES = {"fig3_e": ("distance to the target e(t)", "Figure 3"),
              "fig4_phi": ("heading to the line of sight phi(t)", "Figure 4"),
              "fig5_velocities": ("velocities", "Figure 5"), "fig6_forces": ("forces and torque", "Figure 6"),
              "fig7_path": ("path in the plane", "Figure 7")}
SHOWN = (".png", ".svg")      # what a Markdown viewer shows inline; a PDF is linked


def _g(x, fmt=".3g"):
    if x is None:
        return "none"
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return format(x, fmt)


def _cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def proof_section(obligations):
    """The verdicts in the words of `auvpolar verify` (proofs.finding), those that do not hold grouped by fact."""
    lines = [f"## Proof obligations ({paths.generated_dir().name}/proofs.json)", "",
             "| id | source | law | claim | verdict |", "|---|---|---|---|---|"]
    for ob in obligations:
        lines.append(f"| `{ob['id']}` | {_cell(ob['source'])} | {ob['law']} | {_cell(ob['claim']['text'])} | "
                     f"**{proofs.finding(ob)}** |")
    lines += ["", proofs.summary_line(obligations) + " (refuted: a claim of the spec that the derivation "
              "disproves; does not hold: a property asked of every law that this law lacks).", "",
              "### What the derivations found", ""]
    for group in proofs.facts(obligations):
        for k, ob in enumerate(group):
            lines.append(f"{'-' if k == 0 else '  -'} `{ob['id']}` ({_cell(ob['source'])}), **{proofs.finding(ob)}**: "
                         f"{_cell(ob['claim']['text'])}.")
            if k == 0 and ob.get("residual"):
                others = ", ".join("`" + o["id"] + "`" for o in group[1:])
                label = ("Residual" if (ob.get("claimed") or {}).get("sympy") is not None
                         else "The value that decides it")
                lines.append(f"  {label}: `{ob['residual']['sympy']}`"
                             + (f", the same for {others} (one fact)." if others else "."))
            if ob.get("counterexample") and k == 0:
                lines.append(f"  Counterexample: `{ob['counterexample']}`.")
            lines.append(f"{'  ' if k == 0 else '    '}Why: {_cell(proofs.reason(ob))}")
    for ob in obligations:            # a note on a verdict that holds says what it rests on
        if ob["verdict"] == "holds" and ob.get("note"):
            lines.append(f"- `{ob['id']}` ({_cell(ob['source'])}), **holds**: {_cell(ob['claim']['text'])}.")
            lines.append(f"  {_cell(ob['note'])}")
    return lines


def run_section(summaries):
    laws = [s["law"] for s in summaries]
    vel = registry.load().velocities
    head = "| | " + " | ".join(laws) + " |"
    sep = "|---|" + "---|" * len(laws)
    rows = [
        ("status", [s["status"] for s in summaries]),
        ("backend", [s["backend"] for s in summaries]),
        ("arrival time (s)", [_g(s["arrival_time"], ".6g") for s in summaries]),
        ("time to 1% of e0 (s)", [_g(s["time_to_1pct_e0"], ".4g") for s in summaries]),
        ("t at the end (s)", [_g(s["t_end"], ".6g") for s in summaries]),
        ("e at the end (m)", [_g(s["final_polar"]["e"]) for s in summaries]),
        ("phi at the end (rad)", [_g(s["phi_end"]) for s in summaries]),
        ("final heading (deg)", [_g(s["final_heading"]["deg"], ".4g") for s in summaries]),
        (f"{', '.join(vel)} at the end", [", ".join(_g(s["final_state"][c]) for c in vel) for s in summaries]),
        ("peak abs(tau) (norm)", [_g(s["peak_abs_tau"]["norm"]) for s in summaries]),
        ("integral of abs(tau)^2 dt", [_g(s["tau_sq_integral"]) for s in summaries]),
        ("tail decay rate of e (1/s)", [_g(s["decay_rate"]["e"]) for s in summaries]),
        ("tail decay rate of phi (1/s)", [_g(s["decay_rate"]["phi"]) for s in summaries]),
        ("max V_dot along the run", [_g(s["lyapunov"]["V_dot_max"]) for s in summaries]),
    ]
    lines = ["## The runs", "", head, sep]
    lines += [f"| {name} | " + " | ".join(_cell(v) for v in vals) + " |" for name, vals in rows]
    for s in summaries:
        if not RunStatus(s["status"]).ok:
            lines += ["", f"**{s['law']}**: {_cell(s['message'])}"]
    return lines


def claims_section(summaries):
    laws = [s["law"] for s in summaries]
    reg = registry.load()
    claims = reg.claims or GENERIC_CLAIMS
    whose = "The paper's claims" if reg.claims else "The limits"
    lines = [f"## {whose} beside the simulation", "",
             "A limit counts as met when its absolute value at the end of the run is at most the threshold "
             "(scenario keys `limit_*`).", "",
             f"| {'the paper claims' if reg.claims else 'the limit'} | threshold | " + " | ".join(laws) + " |",
             "|---|---|" + "---|" * len(laws)]
    for claim in claims:
        text, key = claim["text"], claim["limit"]
        if key == "V_dot":
            cells = []
            for s in summaries:
                ly = s["lyapunov"]
                cells.append(f"max {_g(ly['V_dot_max'])}: "
                             + ("**positive somewhere**" if ly["V_dot_positive_somewhere"] else "never positive"))
            lines.append(f"| {text} | 0 | " + " | ".join(cells) + " |")
        elif key == "arrival":
            cells = [("arrived at t = " + _g(s["arrival_time"], ".4g") + " s") if s["arrival_time"] is not None
                     else f"**did not arrive** ({s['status']})" for s in summaries]
            lines.append(f"| {text} | e_stop = {_g(summaries[0]['settings']['e_stop'])} m | "
                         + " | ".join(cells) + " |")
        else:
            thr = summaries[0]["limits"][key]
            cells = []
            for s in summaries:
                lim = s["limits"][key]
                verdict = "met" if lim["met"] else "**not met**"
                if "note" in lim:
                    verdict += " (not a goal of this law)"
                cells.append(f"{_g(lim['value'])}: {verdict}")
            lines.append(f"| {text} | {_g(thr['threshold'])} {thr['unit']} | " + " | ".join(cells) + " |")
    return lines


def _rate_parts(named):
    """'z_u: k3/m_u' -> ('z_u', 'k3/m_u')."""
    name, _, expr = named.partition(":")
    return name.strip(), expr.strip()


def condition_section(summaries):
    """Each law condition the spec asks the report to explain (e.g. the paper's law needs z to decay
    faster than e, thm2-e-cascade): its value for this run's gains, the tail rate of phi it
    predicts (min(rates) - than while it holds), and the measured one."""
    reg = registry.load()
    lines = []
    for s in summaries:
        law = reg.law(s["law"])
        for cond in conditions.of(law):
            if not cond.get("report"):
                continue
            ev = conditions.evaluate(cond, law, s["settings"]["params"], s["settings"]["gains"])
            rates = [_rate_parts(r) for r in cond["rates"]]
            than_name, than_expr = _rate_parts(cond["than"])
            decays = " and ".join(f"{name} {'decays ' if i == 0 else ''}at {expr} = {v:.4g}/s"
                                  for i, ((name, expr), v) in enumerate(zip(rates, ev["rates"], strict=True)))
            slow = ev["slow"]
            lines += [f"## The {law.id} law: {cond['title']}", "",
                      f"Under {cond['source']} {decays}; {than_name} decays at {than_expr} = {ev['than']:.4g}/s only "
                      f"while z is the faster (see `{cond['id']}`). "
                      f"Here min({', '.join(e for _, e in rates)}) = {slow:.4g} "
                      + (f"> {than_expr}: phi should decay at about {slow - ev['than']:.3g}/s on the tail; measured "
                         f"{_g(s['decay_rate']['phi'])}/s, phi = {_g(s['phi_end'])} rad at the end."
                         if ev["holds"] else
                         f"<= {than_expr}: {than_name} follows z at about {slow:.3g}/s "
                         f"(measured {_g(s['decay_rate']['e'])}/s) "
                         f"and phi stalls (measured tail rate {_g(s['decay_rate']['phi'])}/s, phi = {_g(s['phi_end'])} "
                         f"rad at the end)."), ""]
    return lines


def figure_lines(names):
    """One figure written in several formats: the first PNG or SVG inline, every other file a link."""
    shown = next((n for n in names if n.endswith(SHOWN)), None)
    lines = [f"![{shown}]({shown})", ""] if shown else []
    others = [n for n in names if n != shown]
    if others:
        lines += [("Also as " if shown else "As ") + ", ".join(f"[{n}]({n})" for n in others) + ".", ""]
    return lines


def figure_section(figures):
    """The figures of the manifest's list, grouped by stem (one figure, its formats), in its order."""
    lines = ["## Figures (the paper's Figures 3-7, the laws overlaid)", ""]
    stems = {}
    for name in figures:
        stems.setdefault(Path(name).stem, []).append(name)
    for stem, names in stems.items():
        title, paper = FIG_TITLES.get(stem, (stem, None))
        lines += [f"### {title}", ""] + figure_lines(names)
        if paper:
            lines += [f"The paper's {paper}.", ""]
    return lines


def flatten(d, prefix=""):
    """{"a": {"b": 1}} -> {"a.b": 1}"""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


def settings_differences(a, b):
    """The settings (dotted keys) in which two runs differ; how they were given (source, overrides) aside."""
    fa, fb = flatten(a), flatten(b)
    skip = ("source", "overrides")
    return [k for k in sorted(set(fa) | set(fb)) if k not in skip and fa.get(k) != fb.get(k)]


def sweep_section(out_dir, entry, run_settings):
    """The sweep the manifest lists (never any other sweep_*.csv in the folder), with its own settings."""
    rows = sweep.read_csv(Path(out_dir) / entry["csv"])
    st = entry["settings"]
    lines = [f"## Sweep of {entry['key']} ({entry['law']} law)", "",
             f"`{entry['csv']}`: `{' '.join(entry['argv'])}`; scenario {_cell(st['source'])}"
             + (f", overrides {_cell(', '.join(st['overrides']))}" if st["overrides"] else "")
             + f"; backend {st['backend']}; horizon {st['t_final']:g} s; e_stop = {st['e_stop']:g} m.", ""]
    diff = settings_differences(st, run_settings) if run_settings is not None else []
    if diff:
        lines += [f"**This sweep ran with other settings than the runs above**, in: {_cell(', '.join(diff))}.", ""]
    lines += ["| value | status | e at the end | phi at the end | e rate | phi rate | all limits met |",
              "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {float(r['value']):.4g} | {r['status']} | {_fmt_csv(r['e_end'])} | {_fmt_csv(r['phi_end'])} | "
                     f"{_fmt_csv(r['e_rate'])} | {_fmt_csv(r['phi_rate'])} | {r['all_limits_met']} |")
    plots = entry.get("plots") or ([entry["plot"]] if entry.get("plot") else [])
    if plots:
        lines += [""] + figure_lines(plots)
    return lines + [""]


def _certificate_result(ob):
    if ob["id"].startswith("v2dot-"):
        w = ob["at_scenario"].get("witness")
        return f"V-dot = {ob['at_scenario']['values']['0']} > 0 at {w}" if w else f"z3: {ob['at_scenario']['verdict']}"
    if ob["id"].startswith("roa-saturated-"):
        if "c_sat" not in ob:
            return ob.get("message", "")
        i = ob.get("initial_set") or {}
        return (f"largest level C = {ob['c_sat']} with V-dot < 0 under the clipped forces above c* = {ob['c_star']}"
                + (f"; starts at rest: {i['set']}" if i else ""))
    if "c_star" in ob:
        i = ob.get("initial_set") or {}
        return f"largest certified level c* = {ob['c_star']}" + (f"; starts at rest: {i['set']}" if i else "")
    if "family" in ob:
        return (f"no level can be certified: tau grows like 1/{ob['family']['distance']}, e*tau -> "
                f"({', '.join(ob['family']['coefficient_of_1_over_e'])})")
    return ob.get("probe_verdict", "")


def certificate_section(out_dir, entry):
    """make certify's verdicts (certificates.json) and its figure."""
    doc = json.loads((Path(out_dir) / entry["certificates"]).read_text(encoding="utf-8"))
    limits = ", ".join(doc["limits"])
    lines = ["## Certificates (make certify: z3)", "",
             f"{doc['solver']} {doc['version']}, {doc['timeout_seconds']:g} s per decision; thrust limits ({limits}). "
             "A timeout is `unknown`, never counted as holds. Details: CERTIFICATES.md.", "",
             "| obligation | verdict | result | time |", "|---|---|---|---|"]
    lines += [f"| `{ob['id']}` | **{ob['verdict']}** | {_cell(_certificate_result(ob))} | {ob['seconds']:.1f} s |"
              for ob in doc["obligations"]]
    camp = entry.get("campaign")
    if camp:
        sat = camp.get("inside_saturated")
        verdict = (("all of them arrived without saturating" + ("" if sat is None else
                    f", and the {sat} inside the saturated set (roa-saturated) arrived") + ", as certified")
                   if not camp["broken"] else
                   f"**{len(camp['broken'])} of them contradict a certificate**: {camp['broken'][:3]}")
        boxes = ", ".join(f"{f}/ over {span:.3g} times the certified semi-axes" for f, span in camp["folders"].items())
        lines += ["", f"The campaigns ({camp['samples']} starts at rest, heading 0, each: {boxes}; condition "
                  f"{camp['condition']}, seed {camp['seed']}) have {camp['inside']} starts inside the certified set: "
                  f"{verdict}."]
    return lines + ["", f"![{entry['figure']}]({entry['figure']})", ""]


def _fmt_csv(text):
    return "none" if text == "" else f"{float(text):.3g}"


def _summaries(out_dir, entry):
    return [json.loads((Path(out_dir) / name).read_text(encoding="utf-8")) for name in entry["summaries"]]


def integrator_line(summaries):
    """How the runs were integrated: backend, method (and what auto picked), rtol/atol or the step dt,
    from each summary's solver block (RunResult.stats)."""
    def one(s):
        st, cfg = s.get("solver", {}), s["settings"]
        method = st.get("method") or st.get("integrator")    # a truth run's: "truth plant, <method>"
        if s["backend"] == "casadi":
            return (f"CVODES (BDF, Newton on the exact Jacobian), rtol = {_g(st.get('rtol', cfg['rtol']))}, "
                    f"atol = {_g(st.get('atol', cfg['atol']))} (the floor under rtol times each state's scale)")
        if "rtol" not in st:       # a fixed step: rk4, or the truth plant's RK4 at dt
            return (f"{method or 'truth plant, RK4'} at the fixed step dt = {_g(st.get('dt', cfg['dt']))} s "
                    f"(step-doubling check "
                    f"every {st.get('check_every', cfg['check_every'])} steps, check_rtol = "
                    f"{_g(st.get('check_rtol', cfg['check_rtol']))})")
        used = st.get("method_used")
        picked = (f" (it ran {used}" + (f", switched at t = {_g(st['t_switch'])} s" if st.get("t_switch") else "")
                  + ")") if used and used != method else ""
        return f"{method}{picked}, rtol = {_g(st['rtol'])}, atol = {_g(st['atol'])}"
    parts = [one(s) for s in summaries]
    backend = summaries[0]["backend"]
    if len(set(parts)) == 1:
        return f"Integrator: the {backend} backend's {parts[0]}."
    return (f"Integrator: the {backend} backend's "
            + "; ".join(f"{s['law']}: {p}" for s, p in zip(summaries, parts, strict=True)) + ".")


def render(out_dir, entries):
    """REPORT.md's text from the manifest's entries: the simulate entry's summaries and figures, and the
    sweep entry's CSV. A file in the folder that no entry lists is not read."""
    out_dir = Path(out_dir)
    summaries = _summaries(out_dir, entries["simulate"])
    s0 = summaries[0]["settings"]
    lines = ["# auvpolar report", "",
             f"Scenario: {s0['source']}" + (f", overrides {', '.join(s0['overrides'])}" if s0["overrides"] else "")
             + f". Laws: {', '.join(s['law'] for s in summaries)}; backend {summaries[0]['backend']}; horizon "
             f"{s0['t_final']:g} s; the run stops at e < e_stop = {s0['e_stop']:g} m.", "",
             integrator_line(summaries), "",
             f"Command: `{' '.join(entries['simulate']['argv'])}`", ""]
    lines += proof_section(proofs.load()) + [""] + claims_section(summaries) + [""] + run_section(summaries) + [""]
    lines += condition_section(summaries)
    lines += figure_section(entries["simulate"]["figures"])
    if "sweep" in entries:
        lines += sweep_section(out_dir, entries["sweep"], s0)
    if "certify" in entries:
        lines += certificate_section(out_dir, entries["certify"])
    return "\n".join(lines).rstrip() + "\n"


def write(out_dir, entries):
    """Write out_dir/REPORT.md (atomically) from the manifest's entries; returns its path."""
    path = Path(out_dir) / NAME
    atomic.write_text(path, render(out_dir, entries))
    return path
