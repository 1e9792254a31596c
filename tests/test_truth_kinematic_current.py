"""The truth plant of a model whose kinematics carry a current the controller does not know
(examples/unknown_current: eta_dot = R(psi) nu + (V_cx, V_cy, 0), V_cx, V_cy Param(known=False)),
on tests/kinematic_current_spec.py (the without_integral law alone, so its C and truth plant are
generated): which models it applies to, the obligation's verdict, one truth run against a hand-written
SciPy reference, the steady offset against the ideal casadi run, the refused mismatch and the ignored
[params] values of the current, and a small campaign on real Dask writing its Parquet."""
import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from auvpolar import paths, scenario, simulation, truth
from derivations import truth as dtruth

HERE = Path(__file__).resolve().parent
SPEC = HERE / "kinematic_current_spec.py"
sys.path.insert(0, str(HERE.parent / "examples"))
from unknown_current import MODEL, PAPER_MODEL  # noqa: E402

CURRENT = (0.2, -0.1)


@pytest.fixture(scope="module")
def out(derived_spec):
    return derived_spec(SPEC)       # derived once per session (conftest)


def _scenario(tmp_path, extra="", overrides=(), load=True):
    path = tmp_path / "scn.toml"
    path.write_text(f"""name = "kinematic-current"
description = "1 m off the target, at rest, in a current the controller does not know"

[initial]
x0 = 1.0
y0 = 0.0
psi0 = 0.3
u0 = 0.0
v0 = 0.0
r0 = 0.0

[run]
law = "without_integral"
t_final = 20.0
e_stop = 1e-12
{extra}""")
    return scenario.load(path, overrides=list(overrides)) if load else path


# ---- which models: decided exactly

def test_applies_to_a_kinematic_current_of_two_distinct_unknowns_only():
    assert dtruth.current_parameters(MODEL) == tuple(sp.symbols("V_cx V_cy", real=True))
    assert dtruth.applies(MODEL) is None
    assert dtruth.applies(PAPER_MODEL) is None and dtruth.current_parameters(PAPER_MODEL) is None
    # the same kinematics with the current's parameters known (examples/current.py): refused
    params = PAPER_MODEL.parameters + tuple(replace(d, known=True) for d in MODEL.parameters[-2:])
    known = MODEL.__class__(**{**_fields(MODEL), "parameters": params})
    assert all(d.known for d in known.parameters)
    assert "R(psi) nu + (a, b, 0)" in dtruth.applies(known)
    # one unknown twice, a third component, a scaled current: refused
    a, b = MODEL.unknowns
    R = dtruth.rotation(MODEL.pose[2].symbol)
    for extra in ([a, a, 0], [a, b, a], [2 * a, b, 0], [b, a * b, 0]):
        bad = MODEL.__class__(**{**_fields(MODEL), "kinematics": R * sp.Matrix(MODEL.nu) + sp.Matrix(extra)})
        assert dtruth.current_parameters(bad) is None and dtruth.applies(bad) is not None, extra
    # swapped (a, b) = (V_cy, V_cx) is still a kinematic current, in that order
    swapped = MODEL.__class__(**{**_fields(MODEL), "kinematics": R * sp.Matrix(MODEL.nu) + sp.Matrix([b, a, 0])})
    assert dtruth.current_parameters(swapped) == (b, a)
    f = dtruth.plant(swapped)
    assert sp.simplify(f[0] - MODEL.kinematics[0]) == 0 and sp.simplify(f[1] - MODEL.kinematics[1]) == 0


def _fields(model):
    from dataclasses import fields
    return {f.name: getattr(model, f.name) for f in fields(model) if f.init}


def test_the_obligation_holds_and_the_registry_names_the_current(out):
    obs = {o["id"]: o for o in json.loads((out / "proofs.json").read_text())["obligations"]}
    ob = obs["truth-reduces-to-model"]
    assert ob["verdict"] == "holds"
    assert "at a constant current" in ob["claim"]["text"] and "velocity through the water" in ob["note"]
    tb = json.loads((out / "spec.json").read_text())["c"]["truth"]
    assert tb["current_parameters"] == ["V_cx", "V_cy"]
    fixed = {st["key"]: st["constraint"] for st in tb["settings"] if st["field"] == "p_truth"}
    assert fixed["delta_V_cx"] == fixed["delta_V_cy"] == "0" and fixed["delta_m_u"] == "> -1"


def test_the_truth_kernel_is_the_model_with_the_truth_current(out):
    """The generated truth_plant at random arguments: the model's right-hand side with V_c in the
    kinematics, whatever p says of V_cx, V_cy, and no effect of V_c_dot."""
    f = ca.Function.load(str(out / "casadi" / "truth_plant.casadi"))
    rng = np.random.default_rng(3)
    for _ in range(20):
        s, tau = rng.normal(size=6), rng.normal(size=3) * 5
        p = np.concatenate([rng.uniform(0.5, 2, 6), rng.normal(size=2)])
        vc, vcd = rng.normal(size=2), rng.normal(size=2)
        got = np.array(f(s, tau, p, vc, vcd)).ravel()
        assert np.allclose(got, _rhs(s, tau, p[:6], vc), rtol=1e-14, atol=1e-14)


def _rhs(s, tau, p, vc):
    """The model by hand: eta_dot = R(psi) nu + V_c, Eq. (2) in the velocity through the water."""
    _, _, psi, u, v, r = s
    m_u, m_v, m_r, d_u, d_v, d_r = p
    c, sn = np.cos(psi), np.sin(psi)
    return np.array([u * c - v * sn + vc[0], u * sn + v * c + vc[1], r,
                     (tau[0] + m_v * v * r - d_u * u) / m_u,
                     (tau[1] - m_u * u * r - d_v * v) / m_v,
                     (tau[2] + (m_u - m_v) * u * v - d_r * r) / m_r])


# ---- runs

def test_a_truth_run_with_the_current_alone_is_the_hand_written_model(out, tmp_path):
    """Continuous control, the current's mean (0.2, -0.1) and nothing else, [params] V_cx, V_cy at
    values that must play no part: the C's RK4 at dt against DOP853 (rtol 1e-12) of the model written
    here, the controller the generated law's tau at the measured (= true) state."""
    with paths.using(out):
        scn = _scenario(tmp_path, "[current]\ncurrent_x = 0.2\ncurrent_y = -0.1\n",
                        overrides=["V_cx=0.7", "V_cy=0.4", "sample_dt=0.1"])
        assert not scn.truth_ideal
        samples, metrics = truth.run(scn)
        p, k, psi_d = np.array(scn.p), np.array(scn.k), scn.input_values[0]
    law = ca.Function.load(str(out / "casadi" / "truth_tau_without_integral.casadi"))

    def f(_, s):
        return _rhs(s, np.array(law(s, p, k, psi_d)).ravel(), p[:6], CURRENT)

    ref = solve_ivp(f, (0, scn.t_final), scn.s0, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=samples[:, 0])
    assert ref.success
    err = np.abs(ref.y.T - samples[:, 1:]).max()
    assert err < 1e-8, err
    assert metrics["status"] == 0 and abs(metrics["e_end"] - np.hypot(*ref.y[:2, -1])) < 1e-8


def test_the_params_of_the_current_play_no_part_and_its_mismatch_is_refused(out, tmp_path):
    with paths.using(out):
        cur = "[current]\ncurrent_x = 0.2\ncurrent_y = -0.1\n"
        a, _ = truth.run(_scenario(tmp_path, cur, overrides=["t_final=3"]))
        b, _ = truth.run(_scenario(tmp_path, cur, overrides=["t_final=3", "V_cx=-1.5", "V_cy=2"]))
        assert np.array_equal(a, b)
        assert _scenario(tmp_path, cur, overrides=["delta_V_cx=0"]).truth["delta_V_cx"] == 0
        for key in ("delta_V_cx", "delta_V_cy"):
            with pytest.raises(scenario.ScenarioError, match=r"of 0 \(the parameter is the model's current"):
                _scenario(tmp_path, cur, overrides=[f"{key}=0.1"])
        assert _scenario(tmp_path, cur, overrides=["delta_m_u=0.1"]).truth["delta_m_u"] == 0.1


def test_the_steady_offset_is_the_ideal_plants_at_the_same_current(out, tmp_path):
    """without_integral stalls at a position offset in the current: on the truth plant with the
    current's mean (0.2, -0.1) (and [params] V_cx = V_cy = 0, which play no part) the same as on the
    ideal plant (casadi backend) with V_cx, V_cy = (0.2, -0.1)."""
    with paths.using(out):
        ideal = simulation.run(_scenario(tmp_path, overrides=["backend=casadi", "V_cx=0.2", "V_cy=-0.1",
                                                              "t_final=40"]))
        samples, metrics = truth.run(_scenario(tmp_path, "[current]\ncurrent_x = 0.2\ncurrent_y = -0.1\n",
                                               overrides=["V_cx=0", "V_cy=0", "t_final=40"]))
    offset_ideal, offset_truth = np.hypot(*ideal.s[-1, :2]), np.hypot(*samples[-1, 1:3])
    assert abs(offset_ideal - 0.3369676) < 1e-6, offset_ideal
    assert abs(offset_truth - offset_ideal) < 1e-8 and abs(metrics["e_end"] - offset_ideal) < 1e-8
    assert np.abs(samples[-1, 1:3] - ideal.s[-1, :2]).max() < 1e-8


def test_a_small_campaign_runs_and_writes_its_parquet(out, tmp_path, root):
    pytest.importorskip("distributed")
    pq = pytest.importorskip("pyarrow.parquet")
    scn = _scenario(tmp_path, "[current]\ncurrent_x = 0.2\ncurrent_y = -0.1\n", load=False)
    campaign = tmp_path / "campaign"
    argv = [sys.executable, "-m", "auvpolar", "campaign", "--generated", str(out), "--scenario", str(scn),
            "--law", "without_integral", "--samples", "8", "--vary", "x0=uniform:0.5:2", "--mismatch", "0.2",
            "--seed", "1", "--conditions", "ideal,current,mismatch", "--workers", "1", "--out", str(campaign),
            "--no-plots", "--no-progress"]
    proc = subprocess.run(argv, capture_output=True, text=True, cwd=root, timeout=300, check=False)
    assert proc.returncode == 0, (proc.stdout, proc.stderr)
    files = sorted((campaign / "chunks").glob("*.parquet"))
    assert len(files) == 3
    rows = {f.name.split("__")[1]: pq.read_table(f).to_pandas() for f in files}
    assert all(len(t) == 8 and (t["status"] == "ok").all() for t in rows.values())
    # the current: the same steady offset from every start; the mismatch never touches the current's parameters
    assert np.allclose(rows["current"]["e_end"], 0.3369676, atol=1e-6)
    assert (rows["mismatch"][["delta_V_cx", "delta_V_cy"]] == 0).all().all()
    assert (rows["mismatch"]["delta_m_u"] != 0).all()
    assert (rows["ideal"]["e_end"] < 1e-6).all()
