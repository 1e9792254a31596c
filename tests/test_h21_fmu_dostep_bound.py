"""One doStep of the closed-loop FMU takes at most MAX_STEPS_PER_DO_STEP RK4 steps: a longer one (a
tiny dt under a large communication step) returns Discard with a logged message and the state
untouched, and the instance goes on with a shorter step. Real FMUs, built here, driven by fmpy."""
import re

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy", reason="the fmu extra: pip install 'auvpolar[fmu]'")
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402

from auvpolar import clib, registry, scenario  # noqa: E402
from auvpolar import fmu as auvpolar_fmu  # noqa: E402
from auvpolar.fmu.export import VERSIONS  # noqa: E402
from auvpolar.fmu.headers import MAX_STEPS_PER_DO_STEP  # noqa: E402

DISCARD = 2            # fmi2Discard and fmi3Discard
TINY_DT = 1e-7         # s: a step far below the default


@pytest.mark.parametrize("fmi", VERSIONS)
def test_a_doStep_of_more_steps_than_the_bound_is_discarded_and_changes_nothing(fmi, tmp_path, capfd):
    scn = scenario.section4(law="paper", backend="c", method="rk4")
    path = tmp_path / f"paper-{fmi}.fmu"
    auvpolar_fmu.build("paper", "closed-loop", path, scn, fmi=fmi)
    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    cls = FMU3Slave if fmi == "3" else FMU2Slave
    f = cls(guid=md.guid, unzipDirectory=fmpy.extract(str(path), str(tmp_path / "x")),
            modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bound")
    f.instantiate()
    get, put = (f.getFloat64, f.setFloat64) if fmi == "3" else (f.getReal, f.setReal)
    if fmi == "2":
        f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    put([vr["dt"]], [TINY_DT])
    f.exitInitializationMode()
    states = [vr[n] for n in registry.load().state_names]
    start = list(get(states))

    # (MAX + 1) steps of dt: one more than a doStep may take; before the bound it ran them all
    h_over = (MAX_STEPS_PER_DO_STEP + 1) * TINY_DT
    with pytest.raises(FMICallException) as exc:
        f.doStep(currentCommunicationPoint=0.0, communicationStepSize=h_over)
    assert exc.value.status == DISCARD
    log = capfd.readouterr().out
    assert re.search(rf"more than the {MAX_STEPS_PER_DO_STEP} one doStep may take", log), log
    assert list(get(states)) == start                  # nothing was integrated

    # the instance is still stepping: a shorter step works and is the library's RK4
    f.doStep(currentCommunicationPoint=0.0, communicationStepSize=20 * TINY_DT)
    s = np.array(scn.s0)
    for _ in range(20):
        rc, s = clib.load().rk4_step("paper", s, scn.p, scn.k, [], dt=TINY_DT)
        assert rc == 0
    assert np.max(np.abs(np.array(get(states)) - s)) <= 1e-12 * (1 + np.max(np.abs(s)))
    f.terminate()
    f.freeInstance()


def test_docs_state_the_bound():
    from auvpolar.paths import ROOT
    text = (ROOT / "docs" / "fmu.md").read_text()
    assert f"{MAX_STEPS_PER_DO_STEP:,}".replace(",", " ") in text or f"{MAX_STEPS_PER_DO_STEP:,}" in text
