"""Station keeping on the truth plant: with a hold radius a run goes on after its arrival, and t_left
(the first time the true e rose above the radius), e_hold_max (the worst excursion) and t_settled (the
start of the final hold: the last entry below e_stop after which e never left the radius) measure the
hold. Checked against the run's own sample rows computed here by hand (RK4, a row at every step), and
the adaptive dense-output location against RK4 at a step 100 times finer."""
import math

import numpy as np
import pytest

from auvpolar import truth
from auvpolar.scenario import ScenarioError, files

P = [1.1274, 1.8902, 0.1278, 0.0385, 0.1183, 0.0308]       # Section 4, as printed
K = [1, 1, 3, 2, 1]
E_STOP, RADIUS = 0.05, 0.1
# the corrected law from 0.5 m with Section 4's initial velocities: it passes the target at 3 m/s, arrives
# at 0.268 s, leaves the hold radius at 0.381 s and swings out to 0.337 m before it comes back
S0 = [-0.5, 0.0, -math.pi / 4, 3.0, 1.0, 2.0]


def run(method, dt=1e-3, hold_radius=RADIUS, t_final=3.0, sample_dt=None, law="corrected"):
    return truth.lib().simulate(law, S0, p_nominal=P, k=K, inputs=None, conditions=truth.Conditions.ideal(),
                                p_truth=P, seed=1, index=0, t_final=t_final, dt=dt, e_stop=E_STOP,
                                sample_dt=sample_dt or dt, method=method, hold_radius=hold_radius)


def test_rk4_hold_is_the_rows_maximum_and_their_linear_crossing():
    samples, _, res, m = run("rk4")
    assert res.status == 0 and m["t_end"] == 3.0 and m["arrived"]
    t, e = samples[:, 0], np.hypot(samples[:, 1], samples[:, 2])
    assert len(t) == 3001                                           # a row at every step
    # the arrival: linear between the two rows around the first e < e_stop
    j = int(np.argmax(e < E_STOP))
    assert m["t_arrival"] == pytest.approx(t[j - 1] + (t[j] - t[j - 1]) * (e[j - 1] - E_STOP) / (e[j - 1] - e[j]),
                                           abs=1e-15)
    after = t > m["t_arrival"]
    assert m["e_hold_max"] == max(E_STOP, float(e[after].max()))
    i = j + int(np.argmax(e[j:] > RADIUS))                          # the first row outside the radius
    assert e[i - 1] <= RADIUS < e[i]
    assert m["t_left"] == pytest.approx(t[i - 1] + (t[i] - t[i - 1]) * (RADIUS - e[i - 1]) / (e[i] - e[i - 1]),
                                        abs=1e-15)
    assert math.isnan(m["t_settled"]) and e[-1] > E_STOP    # by 3 s it is back within 0.1 m, not yet at 5 cm


def test_the_final_hold_starts_at_the_return():
    """Run to 8 s, the vehicle comes back: RK4's t_settled is the linear crossing of e_stop between the
    rows around the first entry after the last row outside the radius; DOP853's on its dense output
    matches RK4 at a step 100 times finer."""
    samples, _, res, m = run("rk4", t_final=8.0)
    t, e = samples[:, 0], np.hypot(samples[:, 1], samples[:, 2])
    last_out = int(np.nonzero(e > RADIUS)[0][-1])
    k = last_out + int(np.argmax(e[last_out:] < E_STOP))
    assert e[k - 1] >= E_STOP > e[k] and np.all(e[k:] <= RADIUS)
    assert m["t_settled"] == pytest.approx(t[k - 1] + (t[k] - t[k - 1]) * (e[k - 1] - E_STOP) / (e[k - 1] - e[k]),
                                           abs=1e-15)
    assert m["t_left"] < 0.39 < 3.3 < m["t_settled"] < 3.4
    _, _, _, fine = run("rk4", dt=1e-5, t_final=8.0, sample_dt=8.0)
    _, _, _, adaptive = run("dop853", t_final=8.0, sample_dt=8.0)
    assert adaptive["t_settled"] == pytest.approx(fine["t_settled"], abs=1e-8)


@pytest.mark.parametrize("method", ["dop853", "dopri5"])
def test_adaptive_hold_on_the_dense_output_matches_fine_rk4(method):
    _, _, _, fine = run("rk4", dt=1e-5, sample_dt=3.0)
    _, _, res, m = run(method, sample_dt=3.0)
    assert res.status == 0 and m["t_end"] == 3.0
    # RK4 at 1e-5: its linear crossing is off by O(dt^2), its step-end maximum by less
    assert m["t_left"] == pytest.approx(fine["t_left"], abs=1e-8)
    assert m["e_hold_max"] == pytest.approx(fine["e_hold_max"], abs=1e-8)
    assert 0.38 < m["t_left"] < 0.39 and 0.33 < m["e_hold_max"] < 0.34 and math.isnan(m["t_settled"])


@pytest.mark.parametrize("method", ["rk4", "dop853"])
def test_first_passage_stops_at_the_arrival_and_keeps_its_numbers(method):
    _, _, _, held = run(method)
    _, _, _, first = run(method, hold_radius=0.0)
    assert first["t_end"] == first["t_arrival"] or method == "rk4"   # rk4 ends on the step's grid
    assert first["t_end"] < 0.3 and held["t_end"] == 3.0
    assert first["t_arrival"] == held["t_arrival"]
    assert math.isnan(first["t_left"]) and math.isnan(first["e_hold_max"]) and math.isnan(first["t_settled"])


@pytest.mark.parametrize("method", ["rk4", "dop853"])
def test_a_hold_never_lost_starts_at_the_arrival_and_one_that_ends_outside_has_none(method):
    """A radius the swing never reaches (0.5 m > 0.337 m): t_settled is the arrival. A run cut at
    0.45 s, outside the radius since 0.381 s: no final hold."""
    _, _, _, wide = run(method, hold_radius=0.5)
    assert math.isnan(wide["t_left"]) and wide["t_settled"] == wide["t_arrival"]
    _, _, _, cut = run(method, t_final=0.45)
    assert cut["arrived"] and cut["t_left"] < 0.45 and math.isnan(cut["t_settled"])


def test_a_run_that_never_arrives_has_no_hold():
    _, _, _, m = run("dop853", t_final=0.1)
    assert not m["arrived"] and math.isnan(m["t_left"]) and math.isnan(m["e_hold_max"]) and math.isnan(m["t_settled"])


@pytest.mark.parametrize("radius", [0.01, -1.0, math.nan, math.inf])
def test_a_bad_hold_radius_is_refused_naming_it(radius):
    with pytest.raises(ValueError, match=r"hold_radius: must be 0 .* or finite and >= e_stop"):
        run("dop853", hold_radius=radius)


def test_the_scenario_keys_are_checked_and_default_to_twice_e_stop():
    scn = files.load("scenarios/campaign-section4.toml")
    assert scn.hold_radius is None and scn.hold_radius_value == 2 * scn.e_stop and scn.hold_time == 5.0
    assert files.load("scenarios/campaign-section4.toml", overrides=["hold_radius=0.3"]).hold_radius_value == 0.3
    with pytest.raises(ScenarioError, match="hold_radius") as err:
        files.load("scenarios/campaign-section4.toml", overrides=["hold_radius=0.01"])
    assert "at least e_stop" in str(err.value)
    with pytest.raises(ScenarioError, match="hold_time"):
        files.load("scenarios/campaign-section4.toml", overrides=["hold_time=30"])
