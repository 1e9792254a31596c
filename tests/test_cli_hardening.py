"""Issue 8, the command line: each defect a hostile review found, pinned (items 5-10 and 13)."""
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from auvpolar import cli
from auvpolar import scenario as S
from auvpolar import simulation as sim

MANIFEST = "manifest.json"


def run(*argv):
    return cli.main([str(a) for a in argv])


def strict_json(path):
    """json.loads refusing Infinity, -Infinity and NaN, as strict parsers do."""
    def refuse(name):
        raise ValueError(f"{path.name}: non-standard JSON constant {name}")
    return json.loads(Path(path).read_text(), parse_constant=refuse)


# --- item 5: check_every beyond int -------------------------------------------------------------

@pytest.mark.parametrize("value", ["2147483648", "4294967296", "-1", "1e3", str(int(S.keys().max_steps()) + 1)])
def test_check_every_out_of_range_is_refused(tmp_path, capsys, value):
    out = tmp_path / "o"
    assert run("simulate", "--backend", "c", "--law", "corrected", "--t-final", "0.1", "--no-plots",
               "--set", f"check_every={value}", "--out", out) == 2
    err = capsys.readouterr().err
    assert "error: check_every:" in err and f"<= {int(S.keys().max_steps())}" in err
    assert not out.exists()


def test_check_every_bounds_are_inclusive():
    assert int(S.keys().max_steps()) <= 2**31 - 1                     # it reaches the C as an int
    assert S.load(None, overrides=[f"check_every={int(S.keys().max_steps())}"]).check_every == int(S.keys().max_steps())
    assert S.load(None, overrides=["check_every=0"]).check_every == 0


# --- item 6: a bad --out is refused before any work ----------------------------------------------

def _bad_outs(tmp_path):
    plain = tmp_path / "plain-file"
    plain.write_text("x")
    return [plain / "sub", plain, Path("/proc/auvpolar-no-such-dir"), Path("/proc"), Path("/sys/auvpolar-x/y")]


@pytest.mark.parametrize("command", [
    ["simulate", "--t-final", "0.1", "--no-plots"],
    ["sweep", "--law", "paper", "--vary", "k4=1.5:2.5:3", "--t-final", "0.1", "--no-plots", "--no-progress"],
])
def test_bad_out_exits_2_before_any_simulation(tmp_path, capsys, monkeypatch, command):
    def no_run(*a, **k):
        raise AssertionError("a simulation ran before the output folder was checked")
    monkeypatch.setattr(sim, "run", no_run)
    for out in _bad_outs(tmp_path):
        assert run(*command, "--out", out) == 2, out
        err = capsys.readouterr().err
        assert "error: out:" in err and str(out) in err and "Traceback" not in err
    assert (tmp_path / "plain-file").read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain-file"]


def test_bad_out_in_a_real_process(tmp_path):
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, "-m", "auvpolar", "sweep", "--law", "paper", "--vary", "k4=1:2:2",
                           "--no-progress", "--out", "/proc/auvpolar-x"], capture_output=True, text=True)
    assert proc.returncode == 2 and "out:" in proc.stderr and "/proc/auvpolar-x" in proc.stderr
    assert "Traceback" not in proc.stderr


# --- item 7: a TOML integer too big for a float --------------------------------------------------

@pytest.mark.parametrize("table, key", [("initial", "e0"), ("gains", "k3"), ("run", "t_final"), ("run", "check_every")])
def test_huge_toml_integer_is_a_scenario_error(tmp_path, capsys, table, key):
    f = tmp_path / "huge.toml"
    f.write_text(f"[{table}]\n{key} = 1{'0' * 400}\n")
    with pytest.raises(S.ScenarioError) as info:
        S.load(f)
    assert info.value.key == key and S.allowed(key) in str(info.value)
    out = tmp_path / "o"
    assert run("simulate", "--scenario", f, "--out", out) == 2
    assert f"error: {key}:" in capsys.readouterr().err and not out.exists()


# --- item 8: strict JSON after a failed run ------------------------------------------------------

def test_summary_is_strict_json_after_a_blow_up(tmp_path):
    out = tmp_path / "o"
    # k1 = 1e200 overflows the forces at once: the C run stops as non-finite
    assert run("simulate", "--law", "cartesian", "--backend", "c", "--set", "k1=1e200", "--t-final", "1",
               "--no-plots", "--out", out) == 1
    summ = strict_json(out / "summary.json")
    assert summ["status"] == "nonfinite"
    assert summ["nonfinite"] and all(isinstance(p, str) for p in summ["nonfinite"])
    node = summ
    for part in summ["nonfinite"][0].split("."):    # the listed path holds null
        node = node[part]
    assert node is None
    strict_json(out / MANIFEST)


def test_summary_jsonable_marks_every_nonfinite_value():
    from auvpolar import summary
    got = summary.jsonable({"status": "nonfinite", "a": {"b": math.inf, "c": 1.5}, "d": [0.0, math.nan], "e": None})
    assert got == {"status": "nonfinite", "a": {"b": None, "c": 1.5}, "d": [0.0, None], "e": None,
                   "nonfinite": ["a.b", "d[1]"]}


# --- item 9: the manifest, the report and stale files --------------------------------------------

SWEEP = ["sweep", "--law", "paper", "--t-final", "2", "--backend", "c", "--no-progress", "--no-plots"]


def test_a_new_run_removes_the_files_of_the_previous_run_of_that_command(tmp_path):
    out = tmp_path / "o"
    assert run("simulate", "--law", "paper,corrected", "--t-final", "0.5", "--out", out) == 0
    assert (out / "trajectory_corrected.csv").is_file() and (out / "fig7_path.png").is_file()
    (out / "notes.txt").write_text("mine")                       # not ours: never touched
    assert run("simulate", "--law", "paper", "--t-final", "0.5", "--no-plots", "--out", out) == 0
    assert sorted(p.name for p in out.iterdir()) == ["REPORT.md", MANIFEST, "notes.txt", "report.html",
                                                      "summary.json", "trajectory.csv", "trajectory.units.json"]
    entries = strict_json(out / MANIFEST)["entries"]
    assert set(entries) == {"simulate"} and entries["simulate"]["complete"] is True
    assert sorted(entries["simulate"]["files"]) == ["REPORT.md", "report.html", "summary.json", "trajectory.csv",
                                                    "trajectory.units.json"]
    assert entries["simulate"]["settings"]["t_final"] == 0.5


def test_report_holds_only_the_sweep_of_the_manifest(tmp_path):
    out = tmp_path / "o"
    assert run(*SWEEP, "--vary", "k2=0.5:1.5:2", "--out", out) == 0
    assert run(*SWEEP, "--vary", "k4=1.5:2.5:2", "--out", out) == 0
    assert not (out / "sweep_k2_paper.csv").exists()              # the previous sweep's files are gone
    (out / "sweep_k9_paper.csv").write_text((out / "sweep_k4_paper.csv").read_text())   # a stray file
    assert run("simulate", "--law", "paper", "--t-final", "2", "--backend", "c", "--no-plots", "--out", out) == 0
    report = (out / "REPORT.md").read_text()
    assert "sweep_k4_paper.csv" in report and "sweep_k9" not in report and "sweep_k2" not in report
    assert "other settings" not in report                        # the sweep ran the simulate's scenario
    entries = strict_json(out / MANIFEST)["entries"]
    assert entries["sweep"]["key"] == "k4" and entries["sweep"]["values"] == [1.5, 2.5]
    assert entries["sweep"]["settings"]["backend"] == "c"
    assert entries["sweep"]["files"] == ["sweep_k4_paper.csv", "report.html"]
    assert (out / "sweep_k9_paper.csv").is_file()                 # never removed: no manifest lists it


def test_report_names_a_sweep_run_with_other_settings(tmp_path):
    out = tmp_path / "o"
    assert run("simulate", "--law", "paper", "--t-final", "2", "--backend", "c", "--no-plots", "--out", out) == 0
    assert "## Sweep" not in (out / "REPORT.md").read_text()
    assert run(*SWEEP[:4], "3", *SWEEP[5:], "--vary", "k4=1.5:2.5:2", "--out", out) == 0   # t_final 3, not 2
    report = (out / "REPORT.md").read_text()                      # the sweep brings the report up to date
    assert "## Sweep of k4 (paper law)" in report
    assert "**This sweep ran with other settings than the runs above**, in: t_final." in report


def test_a_run_killed_half_way_is_cleaned_up_by_the_next(tmp_path):
    from auvpolar import manifest
    out = tmp_path / "o"
    assert run("simulate", "--law", "paper,cartesian", "--t-final", "0.5", "--no-plots", "--out", out) == 0
    # a run killed after begin(): its entry lists old and new files, not complete
    manifest.begin(out, "simulate", ["trajectory.csv", "summary.json", "REPORT.md"])
    (out / ".trajectory.csv.abcd1234.auvpolar-tmp").write_text("t,x\n1,")      # its torn temporary file
    entries = strict_json(out / MANIFEST)["entries"]
    assert entries["simulate"]["complete"] is False and "trajectory_cartesian.csv" in entries["simulate"]["files"]
    assert run("simulate", "--law", "paper", "--t-final", "0.5", "--no-plots", "--out", out) == 0
    assert sorted(p.name for p in out.iterdir()) == ["REPORT.md", MANIFEST, "report.html", "summary.json",
                                                      "trajectory.csv", "trajectory.units.json"]


@pytest.mark.parametrize("text", ["{", '{"format": "other"}', json.dumps(
    {"format": "auvpolar-manifest", "version": 1, "entries": {"simulate": {"files": ["../../etc/passwd"]}}})])
def test_a_foreign_manifest_is_refused(tmp_path, capsys, text):
    out = tmp_path / "o"
    out.mkdir()
    (out / MANIFEST).write_text(text)
    assert run("simulate", "--t-final", "0.1", "--no-plots", "--out", out) == 2
    assert "error: out:" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST]


# --- item 10, the CLI side of H1's contract: run(..., progress=) and status "interrupted" --------

def _fake_run(calls, interrupt_law=None):
    real = sim.run

    def fake(scn, law=None, backend=None, progress=False):
        calls.append((law, progress))
        res = real(scn, law, backend)
        if law == interrupt_law:        # as H1's run returns it on Ctrl-C: the samples so far
            n = len(res.t) // 2
            res = dataclasses.replace(res, t=res.t[:n], s=res.s[:n], status="interrupted",
                                      message=f"interrupted at t = {res.t[n - 1]:g} s", t_arrival=None)
        return res
    return fake


def test_progress_flag_reaches_simulate_run(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(sim, "run", _fake_run(calls))
    assert run("simulate", "--law", "paper,cartesian", "--t-final", "0.2", "--no-plots", "--out", tmp_path / "a") == 0
    assert run("simulate", "--t-final", "0.2", "--no-plots", "--no-progress", "--out", tmp_path / "b") == 0
    assert calls == [("paper", True), ("cartesian", True), ("paper", False)]


def test_interrupted_run_exits_130_with_the_samples_so_far(tmp_path, monkeypatch, capsys):
    calls = []
    monkeypatch.setattr(sim, "run", _fake_run(calls, interrupt_law="corrected"))
    out = tmp_path / "o"
    assert run("simulate", "--law", "paper,corrected,cartesian", "--t-final", "1", "--out", out) == 130
    assert [law for law, _ in calls] == ["paper", "corrected"]          # no law after the interrupted one
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("auvpolar")]
    assert len(lines) == 1 and "corrected: interrupted at t = " in lines[0] and "Traceback" not in err
    data = np.loadtxt(out / "trajectory_corrected.csv", delimiter=",", skiprows=1, ndmin=2)
    assert len(data) == 50 and data[-1, 0] == pytest.approx(0.49, abs=1e-12)   # half of the 101 samples
    index = strict_json(out / "summary.json")
    assert index["laws"] == ["paper", "corrected"] and index["runs"][1]["status"] == "interrupted"
    entry = strict_json(out / MANIFEST)["entries"]["simulate"]
    assert entry["complete"] and entry["figures"] == [] and "trajectory_cartesian.csv" not in entry["files"]
    assert "**corrected**: interrupted at t = " in (out / "REPORT.md").read_text()


def test_interrupted_sweep_exits_130_with_the_rows_so_far(tmp_path, monkeypatch, capsys):
    real = sim.run
    calls = []

    def third_interrupted(scn, law=None, backend=None, progress=False):
        calls.append(scn.gains["k4"])
        res = real(scn, law, backend)
        if len(calls) == 2:
            res = dataclasses.replace(res, status="interrupted", message="interrupted", t_arrival=None)
        return res
    monkeypatch.setattr(sim, "run", third_interrupted)
    out = tmp_path / "o"
    assert run(*SWEEP, "--vary", "k4=1.5:2.5:3", "--out", out) == 130
    assert calls == [1.5, 2.0]                                       # no run after the interrupted one
    assert "interrupted at k4 = 2" in capsys.readouterr().err
    rows = (out / "sweep_k4_paper.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[2].split(",")[:2] == ["2.0", "interrupted"]
    entry = strict_json(out / MANIFEST)["entries"]["sweep"]
    assert entry["values"] == [1.5, 2.0] and entry["complete"]


def test_keyboard_interrupt_outside_a_run_exits_130_cleanly(tmp_path, monkeypatch, capsys):
    """A Ctrl-C that reaches the CLI as KeyboardInterrupt: one line, 130, the files so far complete."""
    real = sim.run

    def second_law_interrupted(scn, law=None, backend=None, progress=False):
        if law == "cartesian":
            raise KeyboardInterrupt
        return real(scn, law, backend)
    monkeypatch.setattr(sim, "run", second_law_interrupted)
    out = tmp_path / "o"
    assert run("simulate", "--law", "paper,cartesian", "--t-final", "0.3", "--no-plots", "--out", out) == 130
    err = capsys.readouterr().err
    assert err.strip() == "auvpolar simulate: interrupted"
    assert np.loadtxt(out / "trajectory_paper.csv", delimiter=",", skiprows=1, ndmin=2)[-1, 0] == 0.3
    strict_json(out / MANIFEST)


def _h1_interrupts():
    import inspect
    return "interrupted" in inspect.getsource(sim)


@pytest.mark.skipif(not _h1_interrupts(), reason="simulation.run returning a Result with status 'interrupted' and the "
                    "samples so far on Ctrl-C is H1's contract, not in this branch yet")
def test_ctrl_c_in_a_real_process_exits_130_with_the_samples_so_far(tmp_path):
    """SIGINT to a real, long `auvpolar simulate` (CVODES over 20000 s, about a minute)."""
    import signal
    import subprocess
    import sys
    import time
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "auvpolar", "simulate", "--backend", "casadi", "--set", "k1=0.0005",
                             "--t-final", "20000", "--no-plots", "--no-progress", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (out / MANIFEST).exists() and time.monotonic() < deadline:   # the run has started
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    summ = strict_json(out / "summary.json")
    assert summ["status"] == "interrupted" and 0 < summ["t_end"] < 20000
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1, ndmin=2)
    assert data[-1, 0] == summ["t_end"]


# --- item 13: the smaller ones -------------------------------------------------------------------

def test_horizon_error_names_t_final(tmp_path, capsys):
    assert run("simulate", "--t-final", "1e6", "--out", tmp_path / "o") == 2
    err = capsys.readouterr().err
    assert "error: t_final:" in err and str(S.MAX_SAMPLES) in err
    assert run("simulate", "--sample-dt", "1e-6", "--out", tmp_path / "o") == 2
    assert "error: sample_dt:" in capsys.readouterr().err
    with pytest.raises(S.ScenarioError) as info:
        S.load(None, overrides=["backend=c", "method=rk4", "t_final=2e6", "sample_dt=1"])
    assert info.value.key == "t_final" and "steps" in str(info.value)


def test_dt_against_t_final_only_for_the_c_backend():
    assert S.load(None, t_final=0.0005).t_final == 0.0005        # CVODES has no fixed step
    with pytest.raises(S.ScenarioError, match="t_final") as info:
        S.load(None, t_final=0.0005, backend="c", method="rk4")
    assert S.load(None, t_final=0.0005, backend="c").method == "auto"   # no fixed step either
    assert info.value.key == "dt"


@pytest.mark.parametrize("text, ok", [("params.m_u=2", True), ("gains.m_u=2", False), ("run.k1=2", False),
                                      ("bogus.k1=2", False), ("gains.k1=2", True), ("initial.e0=5", True),
                                      ("params.gains.k1=2", False), ("limits.limit_e=0.1", True)])
def test_a_table_prefix_must_be_the_keys_table(tmp_path, capsys, text, ok):
    if ok:
        key, value = text.split("=")
        assert S.load(None, overrides=[text]).values()[key.split(".")[1]] == float(value)
        return
    assert run("simulate", "--set", text, "--out", tmp_path / "o") == 2
    assert f"error: {text.split('=')[0]}:" in capsys.readouterr().err and not (tmp_path / "o").exists()


@pytest.mark.parametrize("key", ["psi_d", "phi0", "theta0"])
def test_angles_are_bounded(key):
    for bad in ("1e300", str(2 * S.ANGLE_MAX), "-1e7"):
        with pytest.raises(S.ScenarioError, match="1e\\+06") as info:
            S.load(None, overrides=[f"{key}={bad}"])
        assert info.value.key == key
    assert S.load(None, overrides=[f"{key}={-S.ANGLE_MAX}"]).values()[key] == -S.ANGLE_MAX


@pytest.mark.parametrize("change, key", [
    ({"t_final": -1.0}, "t_final"), ({"sample_dt": 0.0}, "sample_dt"), ({"e_stop": 0.0}, "e_stop"),
    ({"params": {"m_u": -1.0, "m_v": 1.8902, "m_r": 0.1278, "d_u": 0.0385, "d_v": 0.1183, "d_r": 0.0308}}, "m_u"),
    ({"params": {"m_u": 1.0}}, "params"), ({"check_every": 2**32}, "check_every"),
    ({"inputs": {"psi_d": 1e300}}, "psi_d"),
    ({"laws": ("polar",)}, "law"), ({"frame": "cartesian"}, "initial"), ({"backend": "fortran"}, "backend"),
])
def test_simulate_run_validates_what_the_cli_validates(change, key, monkeypatch):
    """A Scenario made with dataclasses.replace is checked by run() before any work."""
    def no_work(*a, **k):
        raise AssertionError("integrated an invalid scenario")
    monkeypatch.setattr(sim, "_run_casadi", no_work)
    monkeypatch.setattr(sim, "_run_c", no_work)
    bad = dataclasses.replace(S.section4(), **change)
    with pytest.raises(S.ScenarioError) as info:
        sim.run(bad)
    assert info.value.key == key


def test_simulate_run_checks_the_backend_it_is_given():
    # fine for CVODES, finer than the c backend's RK4 step
    scn = S.section4(sample_dt=1e-4, backend="casadi", method="rk4")
    with pytest.raises(S.ScenarioError) as info:
        sim.run(scn, "paper", "c")
    assert info.value.key == "sample_dt"


def test_missing_generated_folder_exits_2_naming_it(tmp_path, monkeypatch, capsys):
    empty = tmp_path / "nothing-here"
    empty.mkdir()
    monkeypatch.setenv("AUVPOLAR_GENERATED", str(empty))
    for argv in (["simulate", "--t-final", "0.1"], ["sweep", "--law", "paper", "--vary", "k4=1:2:2", "--no-progress"]):
        assert run(*argv, "--out", tmp_path / "o") == 2
        err = capsys.readouterr().err
        assert "error: generated:" in err and str(empty) in err and "make derive" in err
        assert not (tmp_path / "o").exists()


def test_help_and_keys_list_every_key_with_unit_and_range(capsys):
    with pytest.raises(SystemExit) as info:
        run("simulate", "--help")
    assert info.value.code == 0
    helptext = capsys.readouterr().out
    assert run("keys") == 0
    keys = capsys.readouterr().out
    for text in (helptext, keys):
        lines = text.splitlines()
        for key in S.keys().table_of:
            row = next(ln for ln in lines if ln.split()[:1] == [key])
            assert S.keys().table_of[key] in row and S.allowed(key) in row and S.keys().keys[key].unit in row
    # the documented range is the enforced one, e.g. at the edges of psi_d
    assert "with |x| <= 1e+06" in next(ln for ln in keys.splitlines() if ln.startswith("psi_d"))
