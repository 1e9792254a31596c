"""Scenario files and their validation (src/auvpolar/scenario/)."""
import math
from pathlib import Path

import pytest

from auvpolar import scenario as S

ROOT = Path(__file__).resolve().parents[1]

# Section 4 of the paper, typed here from the paper's text.
PAPER = {"m_u": 1.1274, "m_v": 1.8902, "m_r": 0.1278, "d_u": 0.0385, "d_v": 0.1183, "d_r": 0.0308,
         "k1": 1, "k2": 1, "k3": 3, "k4": 2, "k5": 1}


def test_paper_toml_is_section4_exactly():
    scn = S.load(ROOT / "scenarios" / "paper.toml")
    assert scn.params == {k: PAPER[k] for k in S.keys().param_keys}
    assert scn.gains == {k: PAPER[k] for k in S.keys().gain_keys}
    assert scn.frame == "polar"
    assert scn.initial == {"e0": 100, "phi0": -math.pi / 4, "theta0": math.pi / 3, "u0": 3, "v0": 1, "r0": 2}
    # m_uv is derived: the printed -0.7628 is m_u - m_v
    assert scn.params["m_u"] - scn.params["m_v"] == pytest.approx(-0.7628, abs=1e-12)
    # x = -e cos(theta), y = -e sin(theta), psi = theta + phi
    x, y, psi, u, v, r = scn.s0
    assert (x, y) == pytest.approx((-100 * 0.5, -100 * math.sqrt(3) / 2), rel=1e-15)
    assert psi == pytest.approx(math.pi / 3 - math.pi / 4, rel=1e-15)
    assert (u, v, r) == (3, 1, 2)
    assert scn.laws == ("paper",) and scn.backend == S.default_backend()     # the file leaves it to the default


def test_no_file_is_section4():
    a, b = S.section4(), S.load(ROOT / "scenarios" / "paper.toml")
    assert (a.p, a.k, a.s0) == (b.p, b.k, b.s0)


def test_every_committed_scenario_loads(generated_for):
    """Each with the registry of its own spec (scenarios/bluerov2-heavy.toml: generated/bluerov2)."""
    from auvpolar import paths
    files = sorted((ROOT / "scenarios").glob("*.toml"))
    assert len(files) >= 2
    try:
        for f in files:
            paths.use(generated_for(f))
            S.load(f)
    finally:
        paths.use(None)


@pytest.mark.parametrize("text, value", [("pi/3", math.pi / 3), ("-pi/4", -math.pi / 4), ("2*pi/3", 2 * math.pi / 3),
                                         ("pi", math.pi), ("-1.5pi", -1.5 * math.pi), ("0.25", 0.25), (3, 3.0)])
def test_angles_as_multiples_of_pi(text, value):
    assert S.parse_number("phi0", text) == pytest.approx(value, rel=1e-15)


def test_cartesian_start():
    scn = S.load(None, overrides=["x0=3", "y0=-4", "psi0=pi/2"])
    assert scn.frame == "cartesian" and scn.e0 == 5
    assert scn.s0[:3] == [3, -4, math.pi / 2]


def test_set_overrides_one_value_and_law_list():
    scn = S.load(None, overrides=["k3=2.5", "law=paper,cartesian"])
    assert scn.gains["k3"] == 2.5 and scn.gains["k4"] == 2
    assert scn.laws == ("paper", "cartesian")


BAD = [
    ("m_u", "0", "> 0"), ("m_v", "-1", "> 0"), ("m_r", "nan", "> 0"), ("m_u", "inf", "> 0"),
    ("d_u", "nan", "finite"), ("d_r", "-inf", "finite"),
    ("k1", "0", "> 0"), ("k2", "-2", "> 0"), ("k3", "inf", "> 0"), ("k4", "nan", "> 0"), ("k5", "0", "> 0"),
    ("e0", "0", "> 0"), ("e0", "-3", "> 0"), ("phi0", "inf", "finite"), ("theta0", "nan", "finite"),
    ("u0", "nan", "finite"), ("v0", "inf", "finite"), ("r0", "-inf", "finite"),
    ("t_final", "0", "> 0"), ("t_final", "inf", "> 0"), ("dt", "0", "> 0"), ("dt", "-1e-3", "> 0"),
    ("sample_dt", "0", "> 0"), ("e_stop", "0", ">= 1e-12"), ("e_stop", "200", "e_stop"),
    ("rtol", "1", "(0, 1)"), ("rtol", "0", "(0, 1)"), ("atol", "0", "e_stop / 1000"), ("atol", "1e-3", "e_stop / 1000"),
    ("psi_d", "nan", "finite"), ("law", "polar", ", ".join(S.keys().laws)), ("law", "paper,paper", "twice"),
    ("backend", "fortran", "casadi, c"), ("check_every", "-1", ">= 0"), ("check_every", "1.5", "integer"),
    ("check_rtol", "0", "> 0"), ("limit_phi", "0", "> 0"), ("k3", "three", "number"),
]


@pytest.mark.parametrize("key, value, fragment", BAD)
def test_bad_value_names_key_and_range(key, value, fragment):
    with pytest.raises(S.ScenarioError) as info:
        S.load(None, overrides=[f"{key}={value}"])
    # e0 < e_stop is reported on e0 when it is e_stop that is too large
    assert info.value.key == (key if fragment != "e_stop" else "e0")
    assert fragment in str(info.value)


def test_c_backend_limits():
    with pytest.raises(S.ScenarioError, match="at least dt") as info:
        S.load(None, overrides=["backend=c", "method=rk4", "sample_dt=1e-4"])
    assert info.value.key == "sample_dt"
    with pytest.raises(S.ScenarioError, match="steps") as info:
        S.load(None, overrides=["backend=c", "method=rk4", "t_final=1e4", "dt=1e-6", "sample_dt=1"])
    assert info.value.key == "dt"
    # the adaptive methods (the c backend's default, auto) have no fixed step: dt binds nothing
    assert S.load(None, overrides=["backend=c", "sample_dt=1e-4"]).method == "auto"
    assert S.load(None, overrides=["backend=c", "t_final=1e4", "dt=1e-6", "sample_dt=1"]).method == "auto"
    with pytest.raises(S.ScenarioError, match="one of rk4, dopri5, dop853, rodas4, auto") as info:
        S.load(None, overrides=["method=rk5"])
    assert info.value.key == "method"
    S.load(None, overrides=["sample_dt=1e-4"])          # CVODES samples anywhere


def test_unknown_keys_and_derived_m_uv():
    for text, key in [("k6=1", "k6"), ("m_uv=-0.76", "m_uv"), ("k1", "set"), ("k1=", "k1")]:
        with pytest.raises(S.ScenarioError) as info:
            S.load(None, overrides=[text])
        assert info.value.key == key


def test_polar_and_cartesian_together_is_an_error(tmp_path):
    f = tmp_path / "both.toml"
    f.write_text("[initial]\ne0 = 5\nx0 = 1\ny0 = 2\npsi0 = 0\n")
    with pytest.raises(S.ScenarioError, match="not both") as info:
        S.load(f)
    assert info.value.key == "x0"
    f.write_text("[initial]\nx0 = 1\ny0 = 2\n")
    with pytest.raises(S.ScenarioError, match="needs all") as info:
        S.load(f)
    assert info.value.key == "psi0"


@pytest.mark.parametrize("body, key", [
    ("[gains]\nk3 = true\n", "k3"),                 # a boolean is not a number
    ("[gains]\nm_u = 1.0\n", "m_u"),                # the right key in the wrong table
    ("[params]\nm_uv = -0.7628\n", "m_uv"),
    ("[physics]\ng = 9.81\n", "physics"),
    ("[gains\nk1 = 1\n", "scenario"),               # not TOML
    ("[initial]\ne0 = 0.0005\n", "e0"),             # starts inside the capture radius
])
def test_bad_files(tmp_path, body, key):
    f = tmp_path / "bad.toml"
    f.write_text(body)
    with pytest.raises(S.ScenarioError) as info:
        S.load(f)
    assert info.value.key == key


def test_missing_file():
    with pytest.raises(S.ScenarioError, match="no such file") as info:
        S.load("/nonexistent/scenario.toml")
    assert info.value.key == "scenario"
