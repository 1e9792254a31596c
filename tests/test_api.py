"""The Python API (auvpolar.simulate, Result, Summary, obligations) against the command line's own files."""
import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

import auvpolar
from auvpolar import scenario as S
from auvpolar import simulation as sim

T_SHORT = "4"     # s: a few seconds of Section 4 (the paper law arrives at about 11.5 s)


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "auvpolar", *args], capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory, root):
    out = tmp_path_factory.mktemp("cli") / "out"
    proc = _cli("simulate", "--law", "cartesian", "--t-final", T_SHORT, "--set", "k3=2.5", "--set", "psi_d=pi/6",
                "--no-plots", "--no-progress", "--out", str(out), cwd=root)
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture(scope="module")
def api_run():
    return auvpolar.simulate(law="cartesian", t_final=float(T_SHORT), k3=2.5, psi_d="pi/6")


def test_summary_to_dict_is_the_clis_summary_json(cli_run, api_run):
    written = json.loads((cli_run / "summary.json").read_text())
    mine = json.loads(json.dumps(auvpolar.summary.jsonable(api_run.summary), allow_nan=False))
    assert mine == written
    assert list(mine) == list(written)           # the same keys in the same order: the file does not change


def test_to_pandas_is_the_clis_csv(cli_run, api_run):
    csv = np.loadtxt(cli_run / "trajectory.csv", delimiter=",", skiprows=1)
    header = (cli_run / "trajectory.csv").read_text().splitlines()[0].split(",")
    df = api_run.to_pandas()
    assert df.index.name == "t" and list(df.columns) == header[1:]
    flat = df.reset_index()
    assert list(flat.columns) == header == list(sim.columns()) and len(header) == 15
    assert np.array_equal(flat.to_numpy(), csv)     # %.17g round-trips every double
    units = df.attrs["units"]
    assert list(units) == header
    assert (units["t"], units["x"], units["psi"], units["r"], units["e"], units["tau_r"]) == ("s", "m", "rad", "rad/s",
                                                                                          "m", "N m")


def test_to_xarray_has_units_on_every_variable(api_run):
    pytest.importorskip("xarray")
    ds = api_run.to_xarray()
    assert list(ds.dims) == ["t"] and ds.sizes["t"] == len(api_run.t)
    assert ds["u"].attrs["units"] == "m/s" and ds["t"].attrs["units"] == "s"
    assert np.array_equal(ds["phi"].values, api_run.columns["phi"])


def test_plot_returns_the_papers_figures_of_this_run(api_run, tmp_path):
    pytest.importorskip("matplotlib")
    figs = api_run.plot(out=tmp_path)
    # the cartesian law's target is a heading, not the line of sight: no fig4_phi (docs/figures.md)
    assert list(figs) == ["fig3_e", "fig5_velocities", "fig6_forces", "fig7_path"]
    e_line = figs["fig3_e"].axes[0].get_lines()[0]
    assert np.array_equal(e_line.get_xdata(), api_run.t) and np.array_equal(e_line.get_ydata(), api_run.columns["e"])
    assert all((tmp_path / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for name in figs)


def test_bad_override_is_the_clis_error(root, tmp_path):
    with pytest.raises(S.ScenarioError) as caught:
        auvpolar.simulate(law="paper", k3=-1.0)
    assert isinstance(caught.value, ValueError) and caught.value.key == "k3"
    proc = _cli("simulate", "--law", "paper", "--set", "k3=-1.0", "--no-plots", "--out", str(tmp_path / "o"), cwd=root)
    assert proc.returncode == 2 and str(caught.value) in proc.stderr and "> 0" in str(caught.value)
    with pytest.raises(S.ScenarioError, match="^nonesuch: unknown key"):
        auvpolar.simulate(nonesuch=1)
    with pytest.raises(S.ScenarioError, match="^law: simulate runs one law"):
        auvpolar.simulate(law="paper,corrected")
    with pytest.raises(S.ScenarioError, match="^t_final: "):
        auvpolar.simulate(t_final=-1)


def test_a_scenario_object_and_a_file_run_as_the_cli_does(root):
    scn = S.load(root / "scenarios" / "paper.toml", law="corrected")
    a = auvpolar.simulate(scn, t_final=1.0, k2=1.5)
    b = auvpolar.simulate(root / "scenarios" / "paper.toml", law="corrected", t_final=1.0, k2=1.5)
    assert a.law == b.law == "corrected" and a.scenario.gains["k2"] == 1.5 and a.scenario.t_final == 1.0
    assert np.array_equal(a.s, b.s)
    with pytest.raises(S.ScenarioError, match="^law: "):
        auvpolar.simulate(scn, law="nonesuch")


def test_summary_is_a_frozen_dataclass_with_units(api_run):
    summ = api_run.summary
    with pytest.raises(dataclasses.FrozenInstanceError):
        summ.t_end = 0.0
    units = auvpolar.Summary.units()
    assert units["t_end"] == "s" and units["tau_sq_integral"] == "N^2 s" and units["decay_rate"] == "1/s"
    assert summ.limits["e"].unit == "m" and summ.t_end == api_run.t[-1]
    assert summ.limits["phi"].note and "phi" in summ.limits      # the Cartesian law does not steer phi


def test_obligations_are_proofs_json(root):
    raw = json.loads((root / "generated" / "proofs.json").read_text())["obligations"]
    obs = auvpolar.obligations()
    assert [(o.id, o.verdict) for o in obs] == [(r["id"], r["verdict"]) for r in raw]
    fails = [o for o in obs if not o.holds]
    assert fails and all(o.residual for o in fails)
    assert all(o.law == "paper" for o in auvpolar.obligations(law="paper"))


def test_import_is_light_and_the_api_is_lazy(root):
    code = ("import sys, auvpolar; heavy = [m for m in ('matplotlib', 'pandas', 'control', 'pyarrow', 'xarray') "
            "if m in sys.modules]; assert not heavy, heavy; auvpolar.simulate; auvpolar.load_campaign; "
            "assert 'pandas' not in sys.modules; print(sorted(auvpolar.__all__))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root)
    assert proc.returncode == 0, proc.stderr
    assert "simulate" in proc.stdout and "control" in proc.stdout


def test_a_missing_extra_names_it(api_run, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)       # import pandas now raises ImportError
    with pytest.raises(ImportError, match=r"pip install 'auvpolar\[pandas\]'"):
        api_run.to_pandas()
    monkeypatch.setitem(sys.modules, "control", None)
    from auvpolar import control as ac
    with pytest.raises(ImportError, match=r"pip install 'auvpolar\[control\]'"):
        ac.plant()


SUMMARY_JSON_KEYS = [      # summary.json as the runtime wrote it before Summary existed, typed here
    "law", "backend", "status", "message", "settings", "solver", "n_samples", "t_end", "final_state", "final_polar",
    "final_tau", "arrival_time", "time_to_1pct_e0", "peak_abs_tau", "tau_sq_integral", "final_heading", "phi_end",
    "decay_rate", "lyapunov", "limits", "all_limits_met", "stiff_stop", "nonfinite"]


def test_summary_json_keeps_its_layout(cli_run):
    written = json.loads((cli_run / "summary.json").read_text())
    assert list(written) == SUMMARY_JSON_KEYS
    assert list(written["final_heading"]) == ["rad", "deg"]
    assert list(written["decay_rate"]) == ["e", "phi", "window", "unit", "fit"]
    assert list(written["lyapunov"]) == ["V0", "V_end", "V_dot_max", "V_dot_positive_somewhere"]
    assert list(written["limits"]) == ["e", "phi", "u", "v", "r", "tau"]
    assert list(written["limits"]["e"]) == ["value", "threshold", "unit", "met"]
    assert list(written["limits"]["phi"]) == ["value", "threshold", "unit", "met", "note"]
    assert list(written["peak_abs_tau"]) == ["tau_u", "tau_v", "tau_r", "norm"]
    assert written["settings"]["overrides"] == ["k3=2.5", "psi_d=pi/6"] and written["settings"]["t_final"] == 4.0


@pytest.mark.parametrize("first", ["module", "call"])
def test_simulate_is_the_function_whatever_was_imported_first(root, first):
    """`auvpolar.simulate` is the API's function, a plain function, whether or not the runtime module
    `auvpolar.simulation` (sim.run, sim.derived) was imported first."""
    module = "from auvpolar import simulation as sim; assert callable(sim.run) and callable(sim.derived)"
    call = ("import auvpolar, types; assert isinstance(auvpolar.simulate, types.FunctionType); "
            "r = auvpolar.simulate(law='paper', t_final=0.5); assert type(r) is auvpolar.Result")
    code = "; ".join([module, call] if first == "module" else [call, module]) + "; assert r.summary.t_end == 0.5"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root)
    assert proc.returncode == 0, proc.stderr
