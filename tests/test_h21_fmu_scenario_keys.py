"""export-fmu drops no scenario setting: for every key of the registry (scenario.keys()), set away from
its default, the export either refuses it by name (exit 2, nothing written) or builds it in, and then
fmpy's run of the real FMU agrees with the c backend's run of the same scenario. The thrust limits
(tau_u_max, ...) are built in: the closed loop saturates the applied force in every RK4 stage, the
controller FMU saturates its output, each against the c backend's truth plant."""
import math

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy", reason="the fmu extra: pip install 'auvpolar[fmu]'")
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

from auvpolar import cli, clib, registry, scenario, simulation  # noqa: E402

LAW = "cartesian"            # a law with an input (psi_d), so that the inputs' keys are tried too
BASE = {"t_final": 2.0}      # short runs; every trial below also changes t_final from its default
REL = 1e-9                   # the FMU against the c backend: the same RK4, rounding only


def trials(ks):
    """{name: overrides} with each key of the registry set to a valid value other than its default
    (several values where one is not enough: backend, method); written from the key tables alone."""
    out = {}
    d = ks.defaults
    for key in ks.table_of:
        if key in ks.cartesian:                      # a Cartesian start is all three keys at once
            out["cartesian-start"] = {"x0": -60.0, "y0": 70.0, "psi0": 0.4}
        elif key in (*ks.param_keys, *ks.gain_keys):
            out[key] = {key: d[key] * 1.25}
        elif key == "law":
            out[key] = {key: "paper,cartesian"}
        elif key == "backend":
            out["backend=c"] = {key: "c"}
            out["backend=casadi"] = {key: "casadi"}
        elif key == "method":
            for m in ks.methods():
                if m != d[key]:
                    out[f"method={m}"] = {key: m}
        elif key == "seed":
            out[key] = {key: 7}
        elif key == "delay":
            out[key] = {key: 1, "f_c": 10.0}
        elif key == "check_every":
            out[key] = {key: 1, "check_rtol": 1e-12}     # a check that fires: a stop at a step both must find
        elif key.endswith("_rate_max"):
            out[key] = {key: 50.0, "f_c": 10.0}
        elif key == "current_sigma":
            out[key] = {key: 0.05, "current_tau": 5.0}
        elif key == "f_c":
            out[key] = {key: 10.0}
        elif key == "e_stop":
            out[key] = {key: 99.0}                      # inside the run: e0 = 100 m
        elif key in ("t_final", "sample_dt", "dt"):
            out[key] = {key: {"t_final": 2.5, "sample_dt": 0.02, "dt": 5e-4}[key]}
        elif key == "atol":
            out[key] = {key: 1e-9}
        else:
            default = d.get(key)
            value = 0.3 if default in (0, 0.0, None) else (2.0 if default == math.inf else default * 1.5)
            out[key] = {key: value}
    return out


def values_of(trial):
    return [f"{k}={v}" for k, v in {**BASE, **trial}.items()]


def export(tmp_path, capsys, kind, trial):
    """`auvpolar export-fmu --set ...` of the trial (the command line's own main, in this process)."""
    out = tmp_path / f"{kind}.fmu"
    argv = ["export-fmu", "--law", LAW, "--kind", kind, "--out", str(out)]
    for text in values_of(trial):
        argv += ["--set", text]
    capsys.readouterr()
    rc = cli.main(argv)
    return rc, capsys.readouterr().err, out


def reference(trial, **extra):
    """The c backend's run of the trial's scenario (its own integrator; RK4 at dt is the FMU's)."""
    settings = {"backend": "c", "method": "rk4", **extra}
    settings = {k: v for k, v in settings.items() if k not in trial}
    scn = scenario.load(None, overrides=values_of(trial), law=LAW, **settings)
    return scn, simulation.run(scn, LAW)


def closed_loop_rows(path, tmp_path):
    """fmpy runs the closed-loop FMU over its own default experiment (stopTime, stepSize) at its own
    start values; the rows at every communication point, and whether a step failed."""
    md = fmpy.read_model_description(str(path))
    names = list(registry.load().state_names)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    f = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path), str(tmp_path / "x")),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="trial")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    h, stop = float(md.defaultExperiment.stepSize), float(md.defaultExperiment.stopTime)
    rows, failed = [f.getReal([vr[n] for n in names])], False
    try:
        for i in range(round(stop / h)):
            f.doStep(currentCommunicationPoint=i * h, communicationStepSize=h)
            rows.append(f.getReal([vr[n] for n in names]))
    except FMICallException:
        failed = True
    f.freeInstance()
    return np.array(rows), h, failed


def agrees(S, h, failed, res):
    """The FMU's rows against the c backend's: its rows on the sampling grid, then at its stop."""
    on_grid = 0
    while on_grid < len(res.t) and abs(res.t[on_grid] - on_grid * h) <= 1e-9:
        on_grid += 1
    assert len(S) >= on_grid
    assert np.max(np.abs(S[:on_grid] - res.s[:on_grid]) / (1 + np.abs(res.s[:on_grid]))) <= REL
    if res.status == "arrived":       # the FMU holds the state at which the c backend stopped
        assert not failed and np.max(np.abs(S[on_grid:] - res.s[-1]) / (1 + np.abs(res.s[-1]))) <= REL
    elif res.status == "stiff":       # the FMU's step-doubling check refuses the same step
        assert failed and len(S) == on_grid
    else:
        assert res.status == "horizon" and not failed and len(S) == len(res.t) == on_grid


def controller_run(path, tmp_path, scn, res):
    """fmpy asks the controller FMU (at its own start values) for tau at every stage of an RK4 of the
    library's plant at the reference's dt; the c backend's truth plant evaluates the law the same way."""
    reg = registry.load()
    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    f = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path), str(tmp_path / "c")),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="trial")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    states, forces = [vr[n] for n in reg.state_names], [vr[d.name] for d in reg.forces]
    lib = clib.load()
    s0 = np.array(f.getReal(states))           # the FMU's own start state, not the test's

    def rhs(s):
        f.setReal(states, list(s))
        rc, ds = lib.plant(s, f.getReal(forces), scn.p)
        assert rc == 0
        return ds

    s, h, rows = s0, scn.dt, [s0]
    per_row = round(scn.sample_dt / h)          # the c backend samples every sample_dt
    for i in range(round(scn.t_final / h)):
        k1 = rhs(s)
        k2 = rhs(s + h / 2 * k1)
        k3 = rhs(s + h / 2 * k2)
        k4 = rhs(s + h * k3)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        f.doStep(currentCommunicationPoint=i * h, communicationStepSize=h)
        if (i + 1) % per_row == 0:
            rows.append(s)
    f.freeInstance()
    assert (float(md.defaultExperiment.stopTime), float(md.defaultExperiment.stepSize)) == (scn.t_final,
                                                                                              scn.sample_dt)
    S = np.array(rows)
    assert np.max(np.abs(S - res.s) / (1 + np.abs(res.s))) <= REL


KS = scenario.keys()
TRIALS = trials(KS)


def refused(rc, err, out, trial, tmp_path):
    """True for a refusal that names a key of the trial, exit 2, with nothing written; else the export
    must have succeeded."""
    if rc == 2:
        assert err.startswith("auvpolar export-fmu: error: ") and any(f"\n  {k} = " in err for k in trial), err
        assert not out.exists() and list(tmp_path.iterdir()) == []
        return True
    assert rc == 0, err
    return False


def test_every_registry_key_has_a_trial():
    covered = {k for trial in TRIALS.values() for k in trial}
    assert covered >= set(KS.table_of)


@pytest.mark.parametrize("name", sorted(TRIALS))
def test_closed_loop_honours_or_refuses_every_key(tmp_path, capsys, name):
    trial = TRIALS[name]
    rc, err, out = export(tmp_path, capsys, "closed-loop", trial)
    if refused(rc, err, out, trial, tmp_path):
        return
    scn, res = reference(trial)
    agrees(*closed_loop_rows(out, tmp_path), res)


@pytest.mark.parametrize("name", sorted(TRIALS))
def test_controller_honours_or_refuses_every_key(tmp_path, capsys, name):
    trial = TRIALS[name]
    rc, err, out = export(tmp_path, capsys, "controller", trial)
    if refused(rc, err, out, trial, tmp_path):
        return
    # the master's RK4 at 1e-2 s, without its stiffness check, law in every stage: the c backend's same loop
    scn, res = reference(trial, dt=1e-2, check_every=0)
    assert res.status == "horizon"
    controller_run(out, tmp_path, scn, res)


def test_a_set_thrust_limit_is_what_the_fmu_applies(tmp_path, capsys):
    """The issue's case: 5 N set, and the FMU must not ask 355 N. The closed loop's tau_u output (the
    applied force) stays within 5 N while the unlimited law asks far more at the same start."""
    rc, err, out = export(tmp_path, capsys, "closed-loop", {"tau_u_max": 5.0})
    assert rc == 0, err
    res = fmpy.simulate_fmu(str(out), output=["tau_u"])
    assert np.max(np.abs(res["tau_u"])) == pytest.approx(5.0, rel=0, abs=1e-12)
    scn = scenario.section4(law=LAW, backend="c", method="rk4")
    rc, tau = clib.load().tau(LAW, scn.s0, scn.p, scn.k, scn.input_values)
    assert rc == 0 and abs(tau[0]) > 50.0


@pytest.mark.parametrize("kind", ["closed-loop", "controller"])
def test_a_bad_thrust_limit_is_refused_by_the_export_and_by_the_fmu(tmp_path, capsys, kind):
    rc, err, out = export(tmp_path, capsys, kind, {"tau_v_max": 0.0})
    assert rc == 2 and "tau_v_max: must be" in err and not out.exists()
    rc, err, out = export(tmp_path, capsys, kind, {})
    assert rc == 0, err
    md = fmpy.read_model_description(str(out))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    f = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(out), str(tmp_path / "x")),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="limits")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.setReal([vr["tau_v_max"]], [-1.0])           # tunable, but never <= 0 (INF: no limit)
    with pytest.raises(FMICallException):
        f.exitInitializationMode()
    assert "tau_v_max: must be > 0, or INF (no limit)" in capsys.readouterr().out
    f.freeInstance()
