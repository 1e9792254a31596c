"""make certify's ends: the level search stops when no level is proved, and --timeout / [certify] timeout
outside (0, 3600] s (the documented cap of the spec key) is exit 2 naming the field, nothing written."""
import signal
import subprocess
import sys
from pathlib import Path

import pytest

sp = pytest.importorskip("sympy")
pytest.importorskip("z3")
from derivations import certify, certify_roa  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
x = sp.Symbol("x", real=True)


@pytest.fixture
def deadline():
    """A search that never ends fails the test instead of hanging it."""
    def stop(*_):
        raise TimeoutError("largest_level did not end within 120 s")
    old = signal.signal(signal.SIGALRM, stop)
    signal.alarm(120)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def test_no_level_proved_ends_with_c_star_zero(deadline):
    # tau = x + 100 asks for about 100 N at every level of V = x^2 while the limit is 1 N: no level is certified
    res = certify_roa.largest_level(x**2, [x + 100], [sp.Integer(1)], frozenset(), timeout=5.0, keep_smtlib=False)
    assert res["verdict"] == "none" and res["c_star"] == "0"
    assert all(s["verdict"] == "sat" for s in res["steps"])
    assert len(res["steps"]) <= 1 + certify_roa.MAX_HALVINGS + 1
    assert "no level certified" in res["message"]


def test_a_timeout_too_short_to_decide_ends_and_says_so(deadline):
    res = certify_roa.largest_level(x**2, [x], [sp.Integer(1)], frozenset(), timeout=1e-300, keep_smtlib=False)
    assert res["verdict"] == "none" and res["not_certified_verdict"] == "unknown"
    assert "--timeout" in res["message"]


def test_a_level_still_found_when_one_is_provable(deadline):
    # |x| <= sqrt(c) and the limit 1 on tau = x: the largest level is c* = 1, found to LEVEL_REL_TOL
    res = certify_roa.largest_level(x**2, [x], [sp.Integer(1)], frozenset(), timeout=5.0, keep_smtlib=False)
    assert res["verdict"] == "certified" and "message" not in res
    assert 1 - float(certify_roa.LEVEL_REL_TOL) <= res["c_star_float"] <= 1


def run_certify(tmp_path, *extra, scenario=ROOT / "scenarios" / "campaign-section4.toml"):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "derivations.certify", "--spec", "specs/yang.py", "--scenario",
                           str(scenario), "--out", str(out), *extra], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    return proc, out


@pytest.mark.parametrize("value", ["inf", "4000", "nan", "0", "-1"])
def test_timeout_out_of_range_is_exit_2_naming_the_field(tmp_path, value):
    proc, out = run_certify(tmp_path, "--timeout", value)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "certify: error: --timeout must be a number of seconds in (0, 3600]" in proc.stderr
    assert not out.exists()


def test_scenario_timeout_above_the_cap_is_exit_2(tmp_path):
    scn = tmp_path / "scn.toml"
    text = (ROOT / "scenarios" / "campaign-section4.toml").read_text()
    assert "\ntimeout = 30\n" in text
    scn.write_text(text.replace("\ntimeout = 30\n", "\ntimeout = 4000\n"))
    proc, out = run_certify(tmp_path, scenario=scn)
    assert proc.returncode == 2 and "[certify] timeout must be a number of seconds in (0, 3600]" in proc.stderr
    assert not out.exists()


def test_the_timeout_check_reads_the_cap_of_the_spec_key():
    from derivations.pipeline import TIMEOUT_MAX
    assert certify.timeout_error(TIMEOUT_MAX) is None and certify.timeout_error(TIMEOUT_MAX * 1.01)
