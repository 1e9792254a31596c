"""`make certify`: certificates beyond identities, for every law of a spec (docs/certificates.md).

    python -m derivations.certify --spec specs/yang.py --scenario scenarios/campaign-section4.toml --out out \
        [--timeout 30]

Writes out/certificates.json and out/CERTIFICATES.md (not generated/: the times vary); the
figure of the certified set is the runtime's (python -m auvpolar.certified, which `make certify`
runs next: it simulates, and derivations/ knows nothing of the runtime). Each law gets
`v2dot-nonpositive-<law>` (derivations.certify_vdot), `roa-saturation-<law>` (derivations.certify_roa) and,
beyond its level, `roa-saturated-<law>` (derivations.certify_saturated: where the forces are clipped);
every decision records the solver, its version, its time and the SMT-LIB text it decided.
"""
import argparse
import json
import sys
import time
from pathlib import Path

import sympy as sp

from . import certify_interval, certify_roa, certify_saturated, certify_vdot
from .certify_smt import RELAXATION_FACTS, SOLVER, TIMEOUT, z3_version
from .pipeline import TIMEOUT_MAX


def scenario_limits(path, spec):
    """(limits, timeout or None) of a scenario TOML: [plant] <force>_max for each of the model's forces
    (the truth plant's saturation keys) and [certify] timeout. Checked here, as derivations/ reads no
    runtime code; tests/test_certify.py checks the runtime's scenario loader accepts the same file."""
    import tomllib

    import sympy as sp

    from .spec import SpecError
    try:
        doc = tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise SpecError(f"--scenario {path}: {exc}") from None
    plant = doc.get("plant", {})
    limits = []
    for f in spec.model.forces:
        key = f"{f.name}_max"
        val = plant.get(key)
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not 0 < val < float("inf"):
            raise SpecError(f"--scenario {path}: [plant] {key} must be a finite number > 0 ({f.unit}), got {val!r}")
        limits.append(sp.nsimplify(repr(val), rational=True))
    timeout = doc.get("certify", {}).get("timeout")
    if timeout is not None and timeout_error(timeout):
        raise SpecError(f"--scenario {path}: [certify] timeout {timeout_error(timeout)}")
    return tuple(limits), timeout


def timeout_error(value):
    """What is wrong with a timeout (seconds per z3 decision), or None: the range is the spec key's,
    (0, pipeline.TIMEOUT_MAX]."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= TIMEOUT_MAX:
        return f"must be a number of seconds in (0, {TIMEOUT_MAX:g}], got {value!r}"
    return None


def certificates(spec, limits, timeout=None):
    """(ctx, the certificates document); `timeout` defaults to the spec's [certify] timeout."""
    from .pipeline import context
    ctx = context(spec)
    timeout = ctx.certify_timeout if timeout is None else timeout
    out = {"solver": SOLVER, "version": z3_version(), "timeout_seconds": timeout,
           "relaxation": list(RELAXATION_FACTS), "limits": [str(x) for x in limits],
           "scenario_values": {s.name: str(v) for s, v in certify_vdot.scenario_values(ctx).items()},
           "obligations": []}
    for law in spec.laws:
        derived = ctx.laws[law.name]
        out["obligations"].append(certify_vdot.certify(ctx, derived, timeout))
        roa = certify_roa.certify(ctx, derived, limits, timeout)
        out["obligations"].append(roa)
        out["obligations"].append(certify_saturated.certify(ctx, derived, limits, roa))
    return ctx, out


def _fmt_s(x):
    return f"{x:.3f} s"


def markdown(doc):
    lines = ["# Certificates (z3)", "",
             f"Solver: {doc['solver']} {doc['version']}; timeout per decision {doc['timeout_seconds']} s. "
             "`unsat` is a proof over a relaxation that contains every true state; a `sat` counts only "
             "after the 50-digit check with the true sin and cos. Where V and tau are quadratic, the levels of "
             "roa-saturation are decided by the S-lemma (exact rational certificates), with z3 beside it. "
             "Details: docs/certificates.md.", "",
             "Relaxation of an angle a with S = sin a, C = cos a:", ""]
    lines += [f"- {f}" for f in doc["relaxation"]]
    lines += ["", "| obligation | verdict | result | time |", "| --- | --- | --- | --- |"]
    for ob in doc["obligations"]:
        lines.append(f"| {ob['id']} | {ob['verdict']} | {_summary(ob)} | {_fmt_s(ob['seconds'])} |")
    for ob in doc["obligations"]:
        lines += ["", f"## {ob['id']}", "", f"Claim: {ob['claim']}. Verdict: **{ob['verdict']}**.", ""]
        lines += _details(ob)
    return "\n".join(lines) + "\n"


def _summary(ob):
    if ob["id"].startswith("roa-saturated"):
        if "c_sat" not in ob:
            return ob.get("message", "")
        return (f"C = {ob['c_sat']} = {_approx(ob['c_sat'])} ({_approx_ratio(ob['c_sat'], ob['c_star'])} c*; "
                f"not certified at {ob.get('not_certified_at')}: {ob.get('not_certified_verdict')})")
    if ob["id"].startswith("v2dot"):
        w = ob["at_scenario"]["witness"]
        sym = ob["symbolic"]["verdict"]
        if w:
            reg = ob.get("region", {}).get("overall", {})
            extra = f"; V-dot > 0 possible only for e < {reg['hi']}" if reg.get("verdict") == "bounded" else ""
            return f"V-dot = {ob['at_scenario']['values']['0']} > 0 at {_point(w)}{extra} (symbolic gains: {sym})"
        return f"at the scenario: {ob['at_scenario']['verdict']}, symbolic gains: {sym}"
    if "c_star" in ob:
        text = ob.get("message") or (f"c* = {ob['c_star']} (not certified at {ob.get('not_certified_at')}: "
                                     f"{ob.get('not_certified_verdict')}"
                                     + (f"; a witness at {ob['refuted_at']}" if ob.get("refuted_at") else "") + ")")
        if "z3" in ob and "not_certified_at" not in ob["z3"]:      # z3 asked at the levels beside c* only
            text = (f"{ob['method']}: {text}; z3 there: "
                    + ", ".join(f"{st['verdict']} at {st['level']}" for st in ob["z3"]["steps"]))
        elif "z3" in ob:
            z = ob["z3"]
            text = (f"{ob['method']}: {text}; z3: c* = {z['c_star']} (not certified at "
                    f"{z.get('not_certified_at')}: {z.get('not_certified_verdict')})")
        return text
    if "family" in ob:
        return f"tau unbounded as e -> 0: e*tau -> ({', '.join(ob['family']['coefficient_of_1_over_e'])})"
    return ob.get("probe_verdict", "")


def _point(w):
    return "(" + ", ".join(f"{k} = {v}" for k, v in w.items()) + ")"


def _witness_at(steps, level):
    """The first decision with a witness among the bisection steps at `level`, or None."""
    return next((d for s in steps if s["level"] == level for d in s["decisions"] if d.get("witness")), None)


def _approx_ratio(a, b):
    return f"{float(sp.Rational(a) / sp.Rational(b)):.3g} x"


def _saturated_details(ob):
    """The shell's levels, the witness above C, and the starts at rest it certifies."""
    if "c_sat" not in ob:
        return [ob.get("message", "")]
    out = [f"Limits: {', '.join(ob['limits'])}; beyond roa-saturation's c* = {ob['c_star']}.", ""]
    out += [f"V-dot under the clipped forces: `{ob['v_dot_unsaturated']}` (the law's {ob['rate']}, "
            f"vdot-target) + sum_i g_i (clip(tau_i) - tau_i), g = M^-1 grad_nu V = ({', '.join(ob['g'])}).", "",
            f"Levels decided by {ob['method']} (derivations/certify_saturated.py), at most "
            f"{certify_saturated.MAX_BOXES:,} boxes per level, then a local search, else unknown; bisection to a "
            f"relative {certify_saturated.REL_TOL}.", "",
            "| level C | verdict | boxes | proved | in V <= c* | time |", "| --- | --- | --- | --- | --- | --- |"]
    for s in ob["steps"]:
        d = s["decisions"][0]
        out.append(f"| {s['level']} | {s['verdict']} | {d['boxes']:,} | {d['proved_boxes']:,} | "
                   f"{d['covered_boxes']:,} | {_fmt_s(s['seconds'])} |")
    d = _witness_at(ob["steps"], ob.get("not_certified_at"))
    if d:
        out += ["", f"At C = {ob['not_certified_at']}: V = {d['values']['V']}, V-dot under the clipped forces = "
                f"{d['values']['V_dot_sat']} >= 0 at {_point({k: _approx(x) for k, x in d['witness'].items()})} "
                "(checked at 50 digits; certificates.json has the exact rationals)."]
    if ob.get("initial_set"):
        i = ob["initial_set"]
        out += ["", f"Starts at rest, heading 0, that converge with the thrusters saturating on the way: {i['set']}, "
                f"semi-axes {i['semi_axes']} (m)."]
    return out


def _details(ob):
    out = []
    if ob["id"].startswith("roa-saturated"):
        return _saturated_details(ob)
    if ob["id"].startswith("v2dot"):
        out.append(f"V-dot = `{ob['v_dot']}`")
        for key in ("at_scenario", "symbolic"):
            d = ob[key]
            out += ["", f"- {key}: {d['verdict']} in {_fmt_s(d['seconds'])}"
                    + (f", witness {_point(d['witness'])}" if d["witness"] else "")
                    + (f", {len(d['spurious_candidates'])} spurious candidates rejected"
                       if d["spurious_candidates"] else "")]
        reg = ob.get("region")
        if reg:
            o = reg["overall"]
            out += ["", f"- largest {reg['distance']} with V-dot > 0: in [{o.get('lo')}, {o.get('hi')}] "
                    f"(lower end a validated state, upper end proved; {len(o['steps'])} decisions, "
                    f"{_fmt_s(sum(s['seconds'] for s in o['steps']))})"]
        out += ["", "The formula decided at the scenario (SMT-LIB):", "", "```", ob["at_scenario"]["smtlib"].strip(),
                "```"]
        return out
    out.append("Limits: " + ", ".join(f"|{f}| <= {x} {u}"
                                       for f, x, u in zip(ob["forces"], ob["limits"], ob["units"], strict=True)))
    out += ["", f"V in the errors: `{ob['lyapunov_in_errors']}`", ""]
    if "steps" in ob and ob.get("method") == certify_interval.METHOD:
        out += _interval_details(ob)
    elif "steps" in ob:
        out += ["| level c | verdict | time |", "| --- | --- | --- |"]
        out += [f"| {s['level']} | {s['verdict']} | {_fmt_s(s['seconds'])} |" for s in ob["steps"]]
        out += _initial_set_lines(ob)
        if ob.get("method", "z3") == "z3":
            last = ob["steps"][-1]["decisions"][-1]
            out += ["", "The last formula decided (SMT-LIB):", "", "```", last["smtlib"].strip(), "```"]
        else:
            out += _slemma_details(ob)
    if "family" in ob:
        f = ob["family"]
        out += [f"At the probe level c = {ob['probe_level']} z3 finds a validated state asking for more than the "
                "limits.",
                "", f"Coefficient of 1/{f['distance']} in tau (in the errors): `{f['coefficient_of_1_over_e']}`; "
                f"V on the family is {f['v_on_family']} whatever {f['distance']} is, at {f['fixed']}.", "",
                "| e | tau | e * tau |", "| --- | --- | --- |"]
        out += [f"| {r['e']} | {', '.join(r['tau'])} | {', '.join(r['e_times_tau'])} |" for r in f["family"]]
    return out


def _approx(rational):
    from fractions import Fraction
    return f"{float(Fraction(rational)):.12g}"


def _initial_set_lines(ob):
    if not ob.get("initial_set"):
        return []
    i = ob["initial_set"]
    return ["", f"Certified starts at rest, heading 0: {i['set']}, semi-axes {i['semi_axes']} (m)."]


def _interval_details(ob):
    """Each level's boxes, the witness at the level above c*, and z3 at the two levels beside it."""
    out = [f"Levels decided by {ob['method']} (derivations/certify_interval.py), bisection to a relative "
           f"{ob['rel_tol']}, {_fmt_s(ob['method_seconds'])}; at most {certify_interval.MAX_BOXES:,} boxes "
           "per level, then unknown.", "",
           "| level c | verdict | boxes | proved | outside V <= c | time |", "| --- | --- | --- | --- | --- | --- |"]
    for s in ob["steps"]:
        d = s["decisions"][0]
        out.append(f"| {s['level']} | {s['verdict']} | {d['boxes']:,} | {d['proved_boxes']:,} | "
                   f"{d['dropped_boxes']:,} | {_fmt_s(s['seconds'])} |")
    out += _initial_set_lines(ob)
    if ob.get("refuted_at"):
        out += ["", f"The smallest level with a validated witness, by bisection above the last level not refuted "
                f"({certify_interval.WITNESS_BOXES:,} boxes, then the local search): c = {ob['refuted_at']} = "
                f"{_approx(ob['refuted_at'])}, so the largest level that holds lies in "
                f"[c*, {_approx(ob['refuted_at'])}) and c* is "
                f"{float(sp.Rational(ob['c_star']) / sp.Rational(ob['refuted_at'])):.3f} of its upper end.", "",
                "| level c | verdict | time |", "| --- | --- | --- |"]
        out += [f"| {s['level']} | {s['verdict']} | {_fmt_s(s['seconds'])} |" for s in ob["witness_steps"]]
    top = ob.get("refuted_at") or ob.get("not_certified_at")
    d = _witness_at([*ob["steps"], *ob.get("witness_steps", [])], top)
    if d:
        out += ["", f"At c = {top}: V = {d['values']['0']}, {ob['forces'][d['component']]} = "
                f"{d['values']['1']} at {_point({k: _approx(x) for k, x in d['witness'].items()})} (checked at "
                "50 digits; certificates.json has the exact rationals)."]
    if "z3" in ob:
        out += ["", "z3 at the levels beside c*:", "", "| level c | verdict | time |", "| --- | --- | --- |"]
        out += [f"| {s['level']} | {s['verdict']} | {_fmt_s(s['seconds'])} |" for s in ob["z3"]["steps"]]
    return out


def _slemma_details(ob):
    """The S-lemma's certificate at c*, the witness at the level above, and z3's bisection beside it."""
    out = ["", f"Levels decided by the {ob['method']} (derivations/certify_slemma.py), bisection to a relative "
           f"{ob['rel_tol']}, {_fmt_s(ob['method_seconds'])}."]
    proved = [s for s in ob["steps"] if s["verdict"] == "unsat" and s["level"] == ob["c_star"]]
    if proved:
        out += ["", f"Certificate at c* = {ob['c_star']}: for each component and sign a multiplier lambda with "
                "L_i - s tau_i - lambda (c* - V) a positive definite quadratic form (exact LDL^T):", "",
                "| component | sign | lambda | smallest pivot |", "| --- | --- | --- | --- |"]
        out += [f"| {ob['forces'][d['component']]} | {d['sign']:+d} | {d['lambda']} | {_approx(d['smallest_pivot'])} |"
                for d in proved[-1]["decisions"]]
    above = [s for s in ob["steps"] if s["level"] == ob.get("not_certified_at")]
    wit = [d for s in above for d in s["decisions"] if d.get("witness")]
    if wit:
        d = wit[0]
        out += ["", f"At c = {ob['not_certified_at']}: V = {d['values']['0']}, {ob['forces'][d['component']]} = "
                f"{d['values']['1']} at "
                f"{_point({k: _approx(x) for k, x in d['witness'].items()})} (to 12 digits; certificates.json "
                "has the exact rationals, checked exactly)."]
    if "z3" in ob:
        z = ob["z3"]
        out += ["", f"z3, the same question by its own bisection (relative step {certify_roa.LEVEL_REL_TOL}): "
                f"c* = {z['c_star']} ({_fmt_s(z['seconds'])}).", "",
                "| level c | verdict | time |", "| --- | --- | --- |"]
        out += [f"| {s['level']} | {s['verdict']} | {_fmt_s(s['seconds'])} |" for s in z["steps"]]
        last = z["steps"][-1]["decisions"][-1]
        out += ["", "The last formula z3 decided (SMT-LIB):", "", "```", last["smtlib"].strip(), "```"]
    return out


def _write(path, text):
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)      # atomic: a reader never sees half a file


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m derivations.certify", description=__doc__.splitlines()[0])
    ap.add_argument("--spec", required=True)
    ap.add_argument("--scenario", required=True, help="a scenario TOML with the thrust limits, [plant] <force>_max")
    ap.add_argument("--out", required=True)
    ap.add_argument("--timeout", type=float, default=None,
                    help=f"seconds per z3 decision (in (0, {TIMEOUT_MAX:g}]; default: the spec's [certify] timeout, "
                         f"else {TIMEOUT:g})")
    args = ap.parse_args(argv)
    if args.timeout is not None and timeout_error(args.timeout):
        print(f"certify: error: --timeout {timeout_error(args.timeout)}", file=sys.stderr)
        return 2
    from .pipeline import context
    from .spec import SpecError, load_spec
    try:
        spec = load_spec(args.spec)
        context(spec)          # validates the spec and its [certify] timeout before any decision
        limits, scn_timeout = scenario_limits(args.scenario, spec)
    except (SpecError, OSError) as exc:
        print(f"certify: error: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    ctx, doc = certificates(spec, limits, args.timeout if args.timeout is not None else scn_timeout)
    doc["scenario"] = Path(args.scenario).as_posix()
    doc["seconds"] = round(time.perf_counter() - t0, 3)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    text = json.dumps(doc, indent=1, sort_keys=True) + "\n"
    _write(out / "certificates.json", text)
    _write(out / "CERTIFICATES.md", markdown(json.loads(text)))   # the markdown reads what the JSON holds
    for ob in doc["obligations"]:
        if ob.get("message"):
            print(f"certify: {ob['id']}: {ob['message']}", file=sys.stderr)
    print(f"certify: {len(doc['obligations'])} obligations in {doc['seconds']:.1f} s -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
