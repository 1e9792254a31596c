"""auvpolar.control: python-control's params= is checked by the scenario's own rules, at
construction and wherever python-control hands parameters to a system at simulation time.
Real python-control systems, real input_output_response."""
import numpy as np
import pytest

ct = pytest.importorskip("control", reason="needs the control extra: pip install 'auvpolar[control]'")

from auvpolar import control as ac  # noqa: E402
from auvpolar import scenario as S  # noqa: E402

T = np.linspace(0.0, 0.5, 6)


def scenario_message(key, value):
    """What a scenario file or --set says of the same value: the one source of the range."""
    with pytest.raises(S.ScenarioError) as exc:
        S.section4(law="paper", **{key: value})
    return str(exc.value)


def respond(loop, **params):
    return ct.input_output_response(loop, T, inputs=0.0, initial_state=ac.initial_state(), params=params)


@pytest.mark.parametrize("key, value", [("m_u", -1.0), ("m_u", 0.0), ("d_r", -0.5), ("k3", -3.0), ("k1", 0.0)])
def test_a_bad_value_in_input_output_response_params_is_refused_naming_it(key, value):
    """Before: a negative mass or gain ran silently, m_u = 0 ended in "algebraic loop detected"."""
    with pytest.raises(ValueError) as exc:
        respond(ac.closed_loop("paper"), **{key: value})
    assert str(exc.value) == scenario_message(key, value)
    assert str(exc.value).startswith(f"{key}: must be a finite ") and "> 0" in str(exc.value)


def test_the_plant_and_the_controller_alone_are_checked_too():
    with pytest.raises(ValueError, match=r"^m_v: must be a finite parameter > 0 \(kg\), got -2"):
        ct.input_output_response(ac.plant(), T, inputs=np.zeros((3, len(T))), initial_state=ac.initial_state(),
                                 params={"m_v": -2.0})
    ctrl = ac.controller("cartesian")
    with pytest.raises(ValueError, match=r"^k5: "):
        ctrl(np.r_[ac.initial_state(), 0.0], params={"k5": np.float64(-1.0)})     # numpy scalars alike


def test_construction_interconnect_params_and_an_edited_params_dict_are_checked():
    with pytest.raises(ValueError, match=r"^k2: must be a finite gain > 0"):
        ac.controller("paper", params={"k2": -1.0})
    with pytest.raises(ValueError, match=r"^m_r: "):
        ac.closed_loop("paper", params={"m_r": 0.0})
    parts = [ac.plant(name="plant"), ac.controller("paper", name="controller")]
    loop = ct.interconnect(parts, outlist=list(parts[0].output_labels), params={"m_u": -1.0})
    with pytest.raises(ValueError, match=r"^m_u: "):
        ct.input_output_response(loop, T, initial_state=ac.initial_state())
    edited = ac.plant()
    edited.params["d_u"] = -0.1
    with pytest.raises(ValueError, match=r"^d_u: "):
        ct.input_output_response(edited, T, inputs=np.zeros((3, len(T))), initial_state=ac.initial_state())


def test_good_values_still_run_and_reach_the_system():
    """The check passes good values through: a heavier vehicle moves less in the same time."""
    base = respond(ac.closed_loop("paper")).outputs
    heavy = respond(ac.closed_loop("paper"), m_u=10.0, m_v=10.0).outputs
    assert np.all(np.isfinite(heavy)) and np.max(np.abs(heavy - base)) > 1e-3
    built = ct.input_output_response(ac.closed_loop("paper", params={"m_u": 10.0, "m_v": 10.0}), T, inputs=0.0,
                                     initial_state=ac.initial_state()).outputs
    assert np.array_equal(built, heavy)
