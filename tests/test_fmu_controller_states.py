"""FMUs of a law with controller states x_c (examples/pid.py: xi_x, xi_y, xi_psi), FMI 2.0 and 3.0,
run by fmpy:
- the model description lists x_c as outputs (units, start = initial value) and their initial values
  as fixed parameters <state>0; the closed loop has no saturation limits; reset restores x_c;
- the closed-loop FMU's x = (s, x_c) against the c backend's run (`simulate --backend c --method rk4`
  at the same dt);
- the controller FMU co-simulated with a plant integrated here (solve_ivp between communication
  points, tau held) against the same co-simulation of CasADi's tau_pid and xc_dot_pid, x_c advanced
  by one RK4 step per communication step with s and the inputs held (docs/fmu.md);
- a law without controller states: export-fmu's fmu_core.c has no FMU_NXC block left."""
import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

fmpy = pytest.importorskip("fmpy", reason="the fmu extra: pip install 'auvpolar[fmu]'")
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from auvpolar import fmu as auvpolar_fmu  # noqa: E402
from auvpolar import paths, registry, scenario, simulation  # noqa: E402
from auvpolar.fmu.export import CORE, HERE, VERSIONS, without_controller_states  # noqa: E402
from auvpolar.fmu.variables import KINDS  # noqa: E402

XC = ("xi_x", "xi_y", "xi_psi")


@pytest.fixture(scope="module")
def pid(derived_example, tmp_path_factory):
    """(generated folder, {(kind, fmi): FMU path}) of examples/pid.py, built once."""
    gen = derived_example("pid")
    folder = tmp_path_factory.mktemp("pid_fmus")
    out = {}
    with paths.using(gen):
        scn = scenario.section4(law="pid", backend="c", method="rk4")
        for kind in KINDS:
            for fmi in VERSIONS:
                out[kind, fmi] = folder / f"pid-{kind}-fmi{fmi}.fmu"
                auvpolar_fmu.build("pid", kind, out[kind, fmi], scn, fmi=fmi)
    return gen, out


@pytest.fixture(params=VERSIONS, ids=[f"fmi{v}" for v in VERSIONS])
def fmi(request):
    return request.param


class Slave:
    """One instance through fmpy's FMU2Slave or FMU3Slave."""

    def __init__(self, path, tmp_path):
        self.md = md = fmpy.read_model_description(str(path))
        self.v3 = md.fmiVersion.startswith("3")
        unzipdir = fmpy.extract(str(path), str(tmp_path / md.coSimulation.modelIdentifier))
        self.fmu = (FMU3Slave if self.v3 else FMU2Slave)(guid=md.guid, unzipDirectory=unzipdir,
                                                         modelIdentifier=md.coSimulation.modelIdentifier,
                                                         instanceName="under-test")
        self.fmu.instantiate()
        self.vr = {v.name: v.valueReference for v in md.modelVariables}

    def init(self, **fixed):
        if not self.v3:
            self.fmu.setupExperiment(startTime=0.0)
        self.set(list(fixed), list(fixed.values()))
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def set(self, names, values):
        (self.fmu.setFloat64 if self.v3 else self.fmu.setReal)([self.vr[n] for n in names], [float(v) for v in values])

    def get(self, names):
        return np.array((self.fmu.getFloat64 if self.v3 else self.fmu.getReal)([self.vr[n] for n in names]))

    def step(self, t, h):
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)


def test_model_description_lists_the_controller_states(pid, fmi, tmp_path):
    gen, fmus = pid
    with paths.using(gen):
        law = registry.load().law("pid")
    for kind in KINDS:
        path = fmus[kind, fmi]
        assert validate_fmu(str(path)) == []
        md = fmpy.read_model_description(str(path))
        var = {v.name: v for v in md.modelVariables}
        for d, x0 in zip(law.controller_states, law.xc0, strict=True):
            out, init = var[d.name], var[f"{d.name}0"]
            assert (out.causality, out.variability, out.initial, out.unit) == ("output", "continuous", "calculated",
                                                                              d.unit)
            assert (init.causality, init.variability, init.unit, float(init.start)) == ("parameter", "fixed", d.unit,
                                                                                        x0)
        assert d.unit in {u.name for u in md.unitDefinitions}
        # x_c right after s (value references): r[] holds x = (s, x_c) for the library
        reals = [v.name for v in md.modelVariables if v.type in ("Real", "Float64") and v.causality != "independent"]
        assert reals[6:9] == list(XC)
        # no saturation limits in the closed loop: the c backend's truth plant does not run the law
        assert ("tau_u_max" in var) == (kind == "controller")
        # reset: x_c back to the start values, the initial values set again before initialization
        s = Slave(path, tmp_path / kind)
        s.init(xi_x0=0.25, xi_psi0=-0.5)
        assert s.get(XC).tolist() == [0.25, 0.0, -0.5]
        s.step(0.0, 0.1)
        assert s.get(XC).tolist() != [0.25, 0.0, -0.5]
        s.fmu.reset()
        assert s.get(XC).tolist() == [0.0, 0.0, 0.0]
        s.init(xi_y0=1.5)
        assert s.get(XC).tolist() == [0.0, 1.5, 0.0]
        s.fmu.terminate()
        s.fmu.freeInstance()


def test_closed_loop_fmu_agrees_with_the_c_backend(pid, fmi):
    """x = (s, x_c) from fmpy's run of the closed-loop FMU against the c backend's RK4 at the same dt, on
    the sampling grid, until the c backend stops at e < e_stop (the FMU then holds the state)."""
    gen, fmus = pid
    with paths.using(gen):
        reg = registry.load()
        scn = scenario.section4(law="pid", backend="c", method="rk4")
        res = simulation.run(scn)
    assert res.status == "arrived" and res.s.shape[1] == 9
    names = [*reg.state_names, *XC]
    out = fmpy.simulate_fmu(str(fmus["closed-loop", fmi]), step_size=scn.sample_dt, output_interval=scn.sample_dt,
                            stop_time=scn.t_final, output=[*names, "arrived"])
    X = np.column_stack([out[x] for x in names])
    n = len(res.t) - 1              # the c backend's rows: the sampling grid, then one at the stop
    assert np.array_equal(out["time"][:n], res.t[:n])
    err = np.max(np.abs(X[:n] - res.s[:n]) / (1 + np.abs(res.s[:n])))
    print(f"closed-loop FMU against the c backend: {err:.3g}")
    assert err <= 1e-10, err
    assert np.max(np.abs(X[:n, 6:])) > 1e-2          # the integrators moved
    assert not out["arrived"][n - 1] and out["arrived"][n:].all()
    assert np.max(np.abs(X[n:] - res.s[-1]) / (1 + np.abs(res.s[-1]))) <= 1e-10


def cosimulate(tau_of, advance, s0, xc0, p, h, n):
    """A master's loop: at each communication point tau = tau_of(s, x_c), the plant (CasADi's) over h by
    DOP853 with tau held, x_c = advance(s, x_c, h); returns the rows (s, x_c, tau) at the points."""
    plant = ca.Function.load(str(paths.generated_dir() / "casadi" / "plant.casadi"))
    s, xc, rows = np.array(s0, float), np.array(xc0, float), []
    for _ in range(n):
        tau = tau_of(s, xc)
        rows.append(np.concatenate([s, xc, tau]))
        sol = solve_ivp(lambda _t, y, tau=tau: np.asarray(plant(y, tau, p)).ravel(), (0.0, h), s, method="DOP853",
                        rtol=1e-12, atol=1e-12)
        xc = advance(s, xc, h)
        s = sol.y[:, -1]
    return np.array(rows)


def test_controller_fmu_cosimulated_with_a_plant_agrees_with_casadi(pid, fmi, tmp_path):
    gen, fmus = pid
    with paths.using(gen):
        reg = registry.load()
        law = reg.law("pid")
        scn = scenario.section4(law="pid", backend="c", method="rk4")
        p = [scn.params[d.name] for d in reg.params]
        k = [scn.gains[d.name] for d in law.gains]
        psi_d, xc0, h, n = 0.3, [0.2, -0.1, 0.05], 0.1, 60       # 6 s; the input away from its start
        forces = [d.name for d in reg.forces]

        sl = Slave(fmus["controller", fmi], tmp_path)
        sl.init(**dict(zip([f"{x}0" for x in XC], xc0, strict=True)))
        sl.set(["psi_d"], [psi_d])
        t = [0.0]

        def fmu_tau(s, xc):
            sl.set(reg.state_names, s)
            assert np.array_equal(sl.get(XC), xc)      # the FMU's x_c is the master's copy of it
            return sl.get(forces)

        def fmu_advance(s, xc, h):
            sl.step(t[0], h)
            t[0] += h
            return sl.get(XC)

        got = cosimulate(fmu_tau, fmu_advance, scn.s0, xc0, p, h, n)
        sl.fmu.terminate()
        sl.fmu.freeInstance()

        casadi = paths.generated_dir() / "casadi"
        tau_pid = ca.Function.load(str(casadi / "tau_pid.casadi"))
        xc_dot = ca.Function.load(str(casadi / "xc_dot_pid.casadi"))

        def ref_tau(s, xc):
            return np.asarray(tau_pid(s, xc, p, k, psi_d)).ravel()

        def ref_advance(s, xc, h):          # one RK4 step of x_c' = xc_dot(s, x_c), s and psi_d held
            def f(x):
                return np.asarray(xc_dot(s, x, p, k, psi_d)).ravel()
            k1 = f(xc)
            k2 = f(xc + h / 2 * k1)
            k3 = f(xc + h / 2 * k2)
            k4 = f(xc + h * k3)
            return xc + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

        ref = cosimulate(ref_tau, ref_advance, scn.s0, xc0, p, h, n)
    err = np.max(np.abs(got - ref) / (1 + np.abs(ref)))
    print(f"controller FMU against CasADi: {err:.3g}")
    assert err <= 1e-9, err
    assert np.ptp(ref[:, 6:9], axis=0).min() > 1e-2      # every integrator moved


def test_a_law_without_controller_states_keeps_its_core_source():
    """export-fmu strips fmu_core.c's FMU_NXC blocks for a law without controller states, so that
    its FMU's sources (and so its guid and binary) are those of before the blocks were written."""
    text = (HERE / CORE[0]).read_text()
    stripped = without_controller_states(text)
    assert "FMU_NXC" in text and "FMU_NXC" not in stripped and "advance_xc" not in stripped
    assert stripped.count("#if") == stripped.count("#endif")
    kept = ("#if FMU_NXC\nnew\n#else\nold\n#endif\n"
            "#if FMU_NXC\n#if !FMU_CLOSED_LOOP\nx\n#endif\n#endif\n#if A\ny\n#endif\n")
    assert without_controller_states(kept) == "old\n#if A\ny\n#endif\n"
