"""Certificates with z3 (issue 13): decisions checked against hand derivations typed in here."""
import math

import mpmath
import pytest
import sympy as sp

z3 = pytest.importorskip("z3")

from derivations import certify, certify_roa, certify_vdot
from derivations.certify_smt import Atom, Question, decide
from derivations.pipeline import context
from specs.yang import SPEC, make_spec

x = sp.Symbol("x", real=True)
a = sp.Symbol("a", real=True)
TIMEOUT = 10
# the thrust limits `make certify` uses, from the scenario file (one source)
LIMITS = certify.scenario_limits("scenarios/campaign-section4.toml", SPEC)[0]


@pytest.fixture(scope="module")
def ctx():
    return context(SPEC)


def test_known_unsat_and_sat():
    # (x - 1)^2 < 0 has no real solution
    assert decide(Question([Atom(x**2 - 2 * x + 1, "<", 0)]), TIMEOUT).verdict == "unsat"
    # 1 < x < sqrt(2): the witness is checked here against the two bounds
    d = decide(Question([Atom(x**2, "<", 2), Atom(x, ">", 1)]), TIMEOUT)
    assert d.verdict == "sat"
    w = mpmath.mpf(d.witness["x"])
    assert 1 < w < mpmath.sqrt(2)


def test_an_abs_whose_argument_divides_by_a_gain_is_decided():
    """|x / k^2 + 1| (k a positive gain; a sum, so sympy keeps k inside) polynomializes to A >= 0,
    A^2 = (x / k^2 + 1)^2: the fact's denominator is cleared (its numerator = 0, k^4 != 0), where z3
    was once handed k**-4 and derive stopped."""
    k = sp.Symbol("k_gain", positive=True)
    w = x / k**2 + 1
    # |w| < w never holds
    assert decide(Question([Atom(sp.Abs(w), "<", w)]), TIMEOUT).verdict == "unsat"
    # |w| > 2 with x < 0: x < -3 k^2, a state the witness check confirms with the true |.|
    d = decide(Question([Atom(sp.Abs(w), ">", 2), Atom(x, "<", 0)]), TIMEOUT)
    assert d.verdict == "sat"
    wx, wk = mpmath.mpf(d.witness["x"]), mpmath.mpf(d.witness["k_gain"])
    assert wk > 0 and abs(wx / wk**2 + 1) > 2 and wx < 0


def test_timeout_is_checked():
    with pytest.raises(ValueError, match="timeout"):
        decide(Question([Atom(x, ">", 0)]), 0)


def test_spurious_candidates_rejected_then_proof():
    # sin(a) < 1/2 on [2.59, 2.6]: never true (sin 2.6 = 0.5155), but the relaxation with
    # S, C on the circle and Taylor bounds admits S < 1/2 near a = 2.6
    q = Question([Atom(sp.sin(a), "<", sp.Rational(1, 2)), Atom(a, ">=", sp.Rational("2.59")),
                  Atom(a, "<=", sp.Rational("2.6"))], frozenset([a]))
    d = decide(q, TIMEOUT)
    assert d.verdict == "unsat"
    assert d.spurious, "the relaxation was expected to offer candidates that the 50-digit check rejects"
    for cand in d.spurious:
        assert mpmath.sin(mpmath.mpf(cand["a"])) >= 0.5


def test_spurious_rejected_then_genuine_found():
    # on [2.59, 2.7] sin(a) < 1/2 exactly for a > 5 pi / 6
    q = Question([Atom(sp.sin(a), "<", sp.Rational(1, 2)), Atom(a, ">=", sp.Rational("2.59")),
                  Atom(a, "<=", sp.Rational("2.7"))], frozenset([a]))
    d = decide(q, TIMEOUT)
    assert d.verdict == "sat"
    assert mpmath.mpf(d.witness["a"]) > 5 * mpmath.pi / 6
    for cand in d.spurious:
        assert mpmath.sin(mpmath.mpf(cand["a"])) >= 0.5


def test_a_relaxed_point_that_is_not_a_true_angle_is_rejected():
    from derivations.certify_smt import Encoding
    q = Question([Atom(sp.cos(a) + a, "<", sp.Rational(-29, 10))], frozenset([a]))
    enc = Encoding(q)
    # a = -2, S = 0, C = -1 is on the circle; cos(-2) - 2 = -2.416 is not < -2.9
    ok, _ = enc.validate({a: mpmath.mpf(-2)})
    assert not ok
    ok, _ = enc.validate({a: mpmath.mpf(-3)})   # cos(-3) - 3 = -3.99
    assert ok


def _paper_vdot_hand(e, phi, zu, zv, zr, k):
    # V2-dot = target + phi (z_u sin phi + z_v cos phi) / e (the residual of thm2-v2dot-paper)
    k1, k2, k3, k4, k5 = k
    return (-k2 * phi**2 - k3 * zu**2 - k4 * zv**2 - k5 * zr**2
            + phi * (zu * mpmath.sin(phi) + zv * mpmath.cos(phi)) / e)


def test_v2dot_verdicts(ctx):
    gains = [mpmath.mpf(ctx.defaults_gains[f"k{i}"]) for i in range(1, 6)]
    paper = certify_vdot.certify(ctx, ctx.laws["paper"], TIMEOUT, with_region=False)
    assert paper["verdict"] == "fails" and paper["symbolic"]["verdict"] == "sat"
    w = {k_: mpmath.mpf(v) for k_, v in paper["at_scenario"]["witness"].items()}
    assert w["e"] > 0 and -mpmath.pi < w["phi"] <= mpmath.pi
    with mpmath.workdps(60):
        assert _paper_vdot_hand(w["e"], w["phi"], w["z_u"], w["z_v"], w["z_r"], gains) > 0
    for law in ("corrected", "cartesian"):
        rec = certify_vdot.certify(ctx, ctx.laws[law], TIMEOUT)
        assert rec["verdict"] == "holds" and rec["symbolic"]["verdict"] == "unsat", law


def test_paper_region_matches_hand_bound(ctx):
    # positive iff e < phi (z_u S + z_v C) / (k2 phi^2 + k3 z_u^2 + k4 z_v^2 + k5 z_r^2); with
    # |z_u S + z_v C| <= |z| and AM-GM, that is < 1 / (2 sqrt(k2 min(k3, k4))), approached as
    # phi -> 0 with z_u = 0, z_v = phi sqrt(k2/k4)
    k = {n: float(ctx.defaults_gains[n]) for n in ("k2", "k3", "k4")}
    bound = 1 / (2 * math.sqrt(k["k2"] * min(k["k3"], k["k4"])))
    values = certify_vdot.scenario_values(ctx)
    reg = certify_vdot.region(ctx, ctx.laws["paper"], values, TIMEOUT)["overall"]
    assert reg["verdict"] == "bounded"
    assert reg["lo_float"] <= bound <= reg["hi_float"]
    assert reg["hi_float"] - reg["lo_float"] <= 1e-3 * reg["hi_float"]


def test_perturbed_model_changes_verdicts():
    ctx_p = context(make_spec(sway_sign=-1))
    verdicts = {name: certify_vdot.certify(ctx_p, d, TIMEOUT, with_region=False)["verdict"]
                for name, d in ctx_p.laws.items()}
    # with Eq. (1)'s sway sign flipped the corrected and Cartesian laws' V-dot is no longer <= 0
    assert verdicts["corrected"] == "fails" and verdicts["cartesian"] == "fails"


def _cartesian_form(ctx):
    v, tau = certify_roa.in_errors(ctx, ctx.laws["cartesian"], certify_vdot.scenario_values(ctx))
    return v, tau, certify_vdot.wrapped_angles(ctx.laws["cartesian"].spec)


def test_level_decisions_against_hand_bounds(ctx):
    # at rest at the target's heading with z = 0, the Cartesian tau_u is -(k1 k3 + 1) x_b + ...;
    # at a tiny level every |tau_i| is below 1 N by the box: |w| <= sqrt(2c/a_min) and the terms
    v, tau, wrapped = _cartesian_form(ctx)
    verdict, _ = certify_roa.decide_level(v, tau, sp.Rational(1, 10**4), (1, 1, 1), wrapped, TIMEOUT)
    assert verdict == "unsat"
    # with limits of 1e-3 N, the start x_b = 0.1 at rest asks for (k1 k3 + 1) * 0.1 = 0.4 N: sat
    verdict, decisions = certify_roa.decide_level(v, tau, sp.Rational(1, 10), (sp.Rational(1, 1000),) * 3,
                                                 wrapped, TIMEOUT)
    assert verdict == "sat"


@pytest.mark.slow
def test_c_star_monotone_in_limits(ctx):
    v, tau, wrapped = _cartesian_form(ctx)
    triples = [(sp.Rational(1, 2),) * 3, (1, 1, 1), (2, 2, 2)]
    stars = [sp.Rational(certify_roa.largest_level(v, tau, [sp.sympify(x) for x in t], wrapped, 2,
                                                   keep_smtlib=False)["c_star"]) for t in triples]
    assert stars[0] > 0
    assert stars[0] <= stars[1] <= stars[2], stars


def test_polar_laws_have_no_level(ctx):
    for law in ("paper", "corrected"):
        rec = certify_roa.certify(ctx, ctx.laws[law], LIMITS, timeout=TIMEOUT)
        assert rec["verdict"] == "fails", law
        fam = rec["family"]
        assert not fam["v_depends_on_distance"]
        rows = fam["family"]
        # e * tau_i approaches the coefficient of 1/e as e -> 0 (it is exact in the limit)
        last = rows[-1]
        for et, c in zip(last["e_times_tau"], last["coefficient"], strict=True):
            assert abs(mpmath.mpf(et) - mpmath.mpf(c)) <= 1e-6 * (1 + abs(mpmath.mpf(c)))
        assert any(abs(mpmath.mpf(c)) > 0 for c in last["coefficient"])


def test_paper_tau_r_coefficient_by_hand(ctx):
    # Eq. (9)'s tau_r has -k2 m_r (u sin(phi) + v cos(phi)) / e; with u, v = z + alpha the alpha
    # part cancels: u sin + v cos = z_u sin(phi) + z_v cos(phi) (alpha = (k1 e cos, -k1 e sin))
    fam = certify_roa.unbounded_family(ctx, ctx.laws["paper"], certify_vdot.scenario_values(ctx),
                                       {"phi": "0.5", "z_u": "0", "z_v": "0.01", "z_r": "0"})
    m_r, k2 = mpmath.mpf(ctx.defaults_params["m_r"]), mpmath.mpf(ctx.defaults_gains["k2"])
    hand = -k2 * m_r * mpmath.mpf("0.01") * mpmath.cos(mpmath.mpf("0.5"))
    assert abs(mpmath.mpf(fam["family"][0]["coefficient"][2]) - hand) < 1e-12
    assert mpmath.mpf(fam["family"][0]["coefficient"][0]) == 0


@pytest.mark.slow
def test_starts_inside_certified_set_converge_within_limits(ctx, tmp_path):
    """c* decided here by z3, then a real campaign (truth plant, saturation on, Dask) from starts at
    rest around the certified ellipse: every start inside it arrives and never saturates."""
    from auvpolar import certified
    v, tau, wrapped = _cartesian_form(ctx)
    res = certify_roa.largest_level(v, tau, LIMITS, wrapped, 2, keep_smtlib=False)
    c_star = float(sp.Rational(res["c_star"]))
    assert c_star > 0
    doc = {**_doc_with(ctx, c_star), "scenario": "scenarios/campaign-section4.toml", "solver": "z3",
           "version": "test", "timeout_seconds": 2.0}
    doc["obligations"][0].update({"verdict": "holds", "seconds": 0.0})
    (tmp_path / "certificates.json").write_text(__import__("json").dumps(doc))
    assert certified.main(["--out", str(tmp_path), "--samples", "150"]) == 0
    camp = __import__("json").loads((tmp_path / "manifest.json").read_text())["entries"]["certify"]["campaign"]
    assert camp["inside"] >= 80 and camp["broken"] == []     # pi/4 of the near campaign is inside


# --------------------------------------------------------------------------- the obligation of make derive
def _proofs():
    from auvpolar import proofs
    return {ob["id"]: ob for ob in proofs.load()}


def _section4_gains():
    import tomllib
    from pathlib import Path
    return {k: mpmath.mpf(repr(v)) for k, v in
            tomllib.loads(Path("scenarios/paper.toml").read_text())["gains"].items()}


def test_derived_v2dot_obligation_of_the_paper_fails_at_a_state_checked_by_hand():
    ob = _proofs()["v2dot-nonpositive-paper"]
    assert ob["verdict"] == "fails"
    g = _section4_gains()
    with mpmath.workdps(60):
        p = {k: mpmath.mpf(v) for k, v in ob["counterexample"]["point"].items()}
        # V2-dot of the proof of Theorem 2 with the dropped term kept, typed here (docs/certificates.md)
        hand = (-(g["k2"] * p["phi"]**2 + g["k3"] * p["z_u"]**2 + g["k4"] * p["z_v"]**2 + g["k5"] * p["z_r"]**2)
                + p["phi"] * (p["z_u"] * mpmath.sin(p["phi"]) + p["z_v"] * mpmath.cos(p["phi"])) / p["e"])
        assert hand > 0
        assert abs(hand - mpmath.mpf(ob["counterexample"]["V_dot"])) < mpmath.mpf(10) ** -15
        # the region: V2-dot > 0 only for e < 1/(2 sqrt(k2 min(k3, k4))), approached, never reached
        region = ob["certificate"]["region"]["overall"]
        bound = 1 / (2 * mpmath.sqrt(g["k2"] * min(g["k3"], g["k4"])))
        assert mpmath.mpf(sp.Rational(region["lo"])) <= bound <= mpmath.mpf(sp.Rational(region["hi"]))
    assert ob["certificate"]["solver"] == "z3" and "(assert" in ob["certificate"]["at_scenario"]["smtlib"]
    assert "'seconds'" not in repr(ob["certificate"])   # generated files hold no times


@pytest.mark.parametrize("law", ["corrected", "cartesian"])
def test_derived_v2dot_obligation_holds_where_v_dot_is_the_target(law):
    ob = _proofs()[f"v2dot-nonpositive-{law}"]
    assert ob["verdict"] == "holds" and ob["certificate"]["at_scenario"]["verdict"] == "unsat"
    assert ob["numeric_check"]["positive_points"] == 0


def _spec_with_defaults(tmp_path, extra):
    """specs/yang.py with its defaults TOML (scenarios/paper.toml) plus `extra`."""
    import dataclasses
    from pathlib import Path
    toml = tmp_path / "defaults.toml"
    toml.write_text(Path(SPEC.defaults).read_text() + extra)
    return dataclasses.replace(SPEC, defaults=str(toml))


@pytest.mark.parametrize("bad", ["-1", "0", "1e9", '"30"', "true"])
def test_certify_timeout_key_is_checked(tmp_path, bad):
    from derivations.pipeline import certify_timeout
    from derivations.spec import SpecError
    spec = _spec_with_defaults(tmp_path, f"\n[certify]\ntimeout = {bad}\n")
    with pytest.raises(SpecError, match=r"\[certify\] timeout must be a number of seconds in \(0, 3600\]"):
        certify_timeout(spec)


def test_certify_timeout_key_is_read(tmp_path):
    from derivations.pipeline import certify_timeout
    assert certify_timeout(_spec_with_defaults(tmp_path, "\n[certify]\ntimeout = 7.5\n")) == 7.5
    assert certify_timeout(_spec_with_defaults(tmp_path, "")) == certify_vdot.TIMEOUT


def test_the_runtime_scenario_knows_the_certify_timeout_with_the_same_default_and_bound(tmp_path):
    from auvpolar import scenario
    from derivations.pipeline import TIMEOUT_MAX
    assert scenario.CERTIFY_DEFAULTS["timeout"] == certify_vdot.TIMEOUT
    assert scenario.CERTIFY_TIMEOUT_MAX == TIMEOUT_MAX
    path = tmp_path / "s.toml"
    path.write_text('[certify]\ntimeout = 12\n')
    assert scenario.load(path).certify["timeout"] == 12
    path.write_text('[certify]\ntimeout = 0\n')
    with pytest.raises(scenario.ScenarioError, match="timeout"):
        scenario.load(path)


def test_v2dot_verdicts_agree_with_the_identities_for_every_law():
    """An independent consistency check over the registry: where V-dot equals the target form and
    the target is a sum of -c w^2 (two exact identity verdicts), z3 must prove V-dot <= 0; where it
    fails, the residual left in V-dot is what the sign obligation reports."""
    obs = _proofs()
    from auvpolar import registry
    for law in registry.load().law_ids:
        identity = (obs[f"vdot-target-{law}"]["verdict"] == "holds"
                    and obs[f"target-negative-{law}"]["verdict"] == "holds")
        sign = obs[f"v2dot-nonpositive-{law}"]
        if identity:
            assert sign["verdict"] == "holds", law
        if sign["verdict"] == "fails":
            assert sp.simplify(sp.sympify(sign["residual"]["sympy"])
                               - sp.sympify(obs[f"vdot-target-{law}"]["residual"]["sympy"])) == 0, law


# --------------------------------------------------------------------------- the runtime's figure
def _doc_with(ctx, c_star, limits=("20", "20", "5")):
    """A certificates.json document with one roa record, as derivations/certify.py writes it; the
    semi-axes of starts at rest, heading 0: V = x^2 (1 + m_u k1^2)/2 + y^2 (1 + m_v k1^2)/2."""
    m_u, m_v = float(ctx.defaults_params["m_u"]), float(ctx.defaults_params["m_v"])
    k1 = float(ctx.defaults_gains["k1"])
    axes = {"x": math.sqrt(2 * c_star / (1 + m_u * k1**2)), "y": math.sqrt(2 * c_star / (1 + m_v * k1**2))}
    return {"scenario_values": {s.name: str(v) for s, v in certify_vdot.scenario_values(ctx).items()},
            "obligations": [{"id": "roa-saturation-cartesian", "law": "cartesian", "c_star": str(c_star),
                             "limits": list(limits), "forces": ["tau_u", "tau_v", "tau_r"], "units": ["N", "N", "N m"],
                             "initial_set": {"semi_axes": axes, "positions": ["x", "y"],
                                             "set": f"x^2 (1 + m_u k1^2)/2 + y^2 (1 + m_v k1^2)/2 <= {c_star}"}}]}


def test_outcomes_sort_rows_and_find_the_ones_that_break_the_claim(ctx):
    from auvpolar import certified
    ob = certified.certified(_doc_with(ctx, 61 / 128))
    ax = ob["initial_set"]["semi_axes"]
    row = lambda x, y, arrived, sat: {"index": 0, "x0": x, "y0": y, "arrived": arrived,
                                      "sat_time_tau_u": sat, "sat_time_tau_v": 0.0, "sat_time_tau_r": 0.0}
    rows = [row(0.5 * ax["x"], 0, True, 0.0), row(2 * ax["x"], 0, True, 0.3), row(0, 3 * ax["y"], False, 0.0),
            row(0, 0.9 * ax["y"], True, 0.1)]          # the last one is inside and saturated: a contradiction
    marks, broken = certified.outcomes(ob, rows)
    assert [len(marks[k]) for k in certified.OUTCOMES] == [1, 2, 1]
    assert [b["y0"] for b in broken] == [0.9 * ax["y"]] and certified.inside_count(ob, rows) == 2


def test_the_saturated_set_asks_arrival_only_and_its_campaign_covers_its_box(ctx):
    """Inside roa-saturated's larger set a start may saturate but must arrive; inside c*'s it must
    also never saturate. The third campaign's span is the ratio of the two sets' semi-axes."""
    from auvpolar import certified
    doc = _doc_with(ctx, 61 / 128)
    ob = certified.certified(doc)
    ax = ob["initial_set"]["semi_axes"]
    wide = {k: 3 * a for k, a in ax.items()}               # V <= 9 c* at rest: semi-axes times 3
    doc["obligations"].append({"id": "roa-saturated-cartesian", "law": "cartesian", "c_sat": str(9 * 61 / 128),
                               "initial_set": {**ob["initial_set"], "semi_axes": wide}})
    sat = certified.saturated(doc, ob)
    assert sat is doc["obligations"][-1] and certified.certified(doc) is ob
    assert certified.campaigns(doc, ob) == {**certified.CAMPAIGNS, certified.SATURATED_CAMPAIGN: pytest.approx(3.0)}
    row = lambda x, y, arrived, s: {"index": 0, "x0": x, "y0": y, "arrived": arrived,
                                    "sat_time_tau_u": s, "sat_time_tau_v": 0.0, "sat_time_tau_r": 0.0}
    rows = [row(2 * ax["x"], 0, True, 0.3),                # in the saturated set, saturated, arrived: fine
            row(0, 2.5 * ax["y"], False, 0.4),             # in the saturated set, did not arrive: broken
            row(0, 4 * ax["y"], False, 0.4),               # outside both: no claim
            row(0.5 * ax["x"], 0, True, 0.2)]              # in c*'s set and saturated: broken
    marks, broken = certified.outcomes(ob, rows, sat)
    assert [(b["y0"], b["claim"]) for b in broken] == [(2.5 * ax["y"], "roa-saturated"), (0, "roa-saturation")]
    assert certified.inside_count(sat, rows) == 3 and certified.inside_count(ob, rows) == 1
    assert certified.outcomes(ob, rows)[1] == [broken[1]]  # without the record, only c*'s claim is asked
    assert certified.saturated(_doc_with(ctx, 61 / 128), ob) is None


def test_figure_cli_refuses_a_folder_without_certificates(tmp_path):
    import subprocess
    import sys
    (tmp_path / "certificates.json").write_text('{"obligations": []}')
    r = subprocess.run([sys.executable, "-m", "auvpolar.certified", "--out", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "scenario" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["certificates.json"]    # nothing written


def test_report_gains_the_certificates_after_make_certify(ctx, tmp_path):
    import json
    import subprocess
    import sys

    from auvpolar import certified
    r = subprocess.run([sys.executable, "-m", "auvpolar", "simulate", "--out", str(tmp_path), "--no-plots",
                        "--law", "cartesian"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    doc = {**_doc_with(ctx, 61 / 128), "solver": "z3", "version": "4.15.4", "timeout_seconds": 30.0,
           "limits": ["20", "20", "5"], "scenario": "scenarios/campaign-section4.toml"}
    doc["obligations"][0].update({"verdict": "holds", "seconds": 1.0})
    (tmp_path / "certificates.json").write_text(json.dumps(doc))
    assert certified.main(["--out", str(tmp_path), "--samples", "40"]) == 0
    report = (tmp_path / "REPORT.md").read_text()
    assert "## Certificates (make certify: z3)" in report
    assert "| `roa-saturation-cartesian` | **holds** | largest certified level c* = " in report
    assert "![certified_set.png](certified_set.png)" in report
    entries = json.loads((tmp_path / "manifest.json").read_text())["entries"]
    assert entries["certify"]["files"] == ["certified_set.png", "report.html"] and entries["certify"]["complete"]
    assert "starts inside the certified set" in report and (tmp_path / "certified_set.png").stat().st_size > 0


def test_scenario_limits_are_read_and_checked(tmp_path):
    from derivations.spec import SpecError
    assert [int(x) for x in LIMITS] == [20, 20, 5]
    bad = tmp_path / "bad.toml"
    for text, key in [("[plant]\ntau_u_max = 20\ntau_v_max = 20\n", "tau_r_max"),
                      ("[plant]\ntau_u_max = 0\ntau_v_max = 20\ntau_r_max = 5\n", "tau_u_max"),
                      ("[plant]\ntau_u_max = 1\ntau_v_max = 2\ntau_r_max = 5\n[certify]\ntimeout = -3\n", "timeout")]:
        bad.write_text(text)
        with pytest.raises(SpecError, match=key):
            certify.scenario_limits(bad, SPEC)


def test_the_runtime_reads_the_same_limits_from_the_certify_scenario():
    """One file, two readers: derivations (certify.scenario_limits) and the runtime's truth plant."""
    from auvpolar import scenario
    scn = scenario.load("scenarios/campaign-section4.toml")
    assert [scn.truth[f"{f}_max"] for f in ("tau_u", "tau_v", "tau_r")] == [float(x) for x in LIMITS]
    assert scn.certify["timeout"] == certify.scenario_limits("scenarios/campaign-section4.toml", SPEC)[1]


def test_the_check_campaign_runs_on_the_generated_folder_it_is_given(ctx, tmp_path):
    """auvpolar.certified --generated DIR: the campaigns of the check read that folder (make certify's
    BlueROV2 run), and without it the default one."""
    from auvpolar import certified
    doc = {**_doc_with(ctx, 61 / 128), "scenario": "scenarios/bluerov2-heavy.toml"}
    ob = certified.certified(doc)
    argv = certified.campaign_argv(doc, ob, tmp_path, 1.0, 4, "generated/bluerov2")
    assert argv[argv.index("--generated") + 1] == "generated/bluerov2" and argv[argv.index("--law") + 1] == "cartesian"
    assert "--generated" not in certified.campaign_argv(doc, ob, tmp_path, 1.0, 4)
