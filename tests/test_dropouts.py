"""Readings that never arrive: a channel's ``dropouts`` (intervals) and ``dropout_probability``.

Independent sources: the recorded true states (what a delivered reading must be, and what the default estimator
must hold through an outage), the binomial distribution (how many of n readings a probability p loses), and the
same flight without losses (whose noise draws a loss must not disturb).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadsim.errors import UserError
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.sim.status import Status
from quadsim.vehicle import state as S


def drifting(**position):
    return load_scenario("hover").with_overrides(duration=3.0, initial={"velocity": [0.2, -0.1, 0.0]},
                                                 sensors={"position": position})


def test_an_outage_loses_every_reading_taken_in_it_and_the_last_one_before_is_held():
    """Position at 50 Hz, out from 1.0 s to 2.0 s: the 50 readings taken at 1.00, 1.02, ..., 1.98 s are lost
    (the Run, metrics.json and the recording count them); through the outage the controller holds the reading
    taken at 0.98 s, the true position then; after it, fresh readings again."""
    flight = prepare_flight(drifting(rate=50.0, dropouts=[[1.0, 2.0]]), "model3", "nonlinear",
                            estimator="tests.test_estimators:Recorder")
    run = fly(flight)
    assert run.status is Status.COMPLETED
    np.testing.assert_allclose(run.lost_readings["position"], np.arange(50) * 0.02 + 1.0, atol=1e-12)
    assert run.metrics["lost_readings"] == {"position": 50}
    fixes = [c[1] for c in flight.estimator.calls if c[0] == "fix" and c[2] == "position"]
    assert not any(1.0 - 1e-9 < t < 2.0 - 1e-9 for t in fixes) and any(abs(t - 2.0) < 1e-9 for t in fixes)
    t = run.t[run.update_rows]
    held = run.update_rows[(t > 1.0) & (t < 2.0)]
    k_last = round(0.98 / run.sample_dt)
    np.testing.assert_array_equal(run.y[held][:, S.POSITION], np.broadcast_to(run.x[k_last, S.POSITION],
                                                                              (len(held), 3)))
    assert np.abs(run.x[held[-1], S.POSITION] - run.x[k_last, S.POSITION]).max() > 1e-3  # it moved meanwhile
    after = run.update_rows[t >= 2.0]
    read = after - after % round(0.02 / run.sample_dt)  # the latest reading, taken every 20 ms
    assert np.array_equal(run.y[after][:, S.POSITION], run.x[read][:, S.POSITION])  # fresh again, noiseless


def test_a_channel_read_at_each_update_loses_the_updates_in_its_outage():
    run = fly(prepare_flight(drifting(dropouts=[[0.5, 0.8]]), "model3", "linear"))
    np.testing.assert_allclose(run.lost_readings["position"], np.arange(0.5, 0.8 - 1e-9, 0.01), atol=1e-12)
    rows = run.update_rows[(run.t[run.update_rows] >= 0.5) & (run.t[run.update_rows] < 0.8)]
    k_last = round(0.49 / run.sample_dt)
    assert (run.y[rows][:, S.X] == run.x[k_last, S.X]).all()
    assert np.array_equal(run.y[rows][:, S.VELOCITY], run.x[rows][:, S.VELOCITY])  # the other channels arrive


def test_a_probability_loses_its_share_from_a_stream_of_its_own():
    """Of 1000 readings (100 Hz for 10 s), p = 0.3 loses a count inside the binomial's 5-sigma band; the same
    seed loses the same ones, another seed others; the delivered readings carry the noise drawn for the flight
    without losses (the loss has a stream of its own), and the reading at t = 0 arrives."""
    base = load_scenario("noisy").with_overrides(duration=10.0)
    lossy = base.with_overrides(sensors={"position": {"dropout_probability": 0.3}})
    run = fly(prepare_flight(lossy, "model3", "linear"))
    lost = run.lost_readings["position"]
    n, p = len(run.update_rows) - 1, 0.3
    assert abs(lost.size - n * p) < 5 * math.sqrt(n * p * (1 - p))
    again = fly(prepare_flight(lossy, "model3", "linear")).lost_readings["position"]
    other = fly(prepare_flight(lossy.with_overrides(seed=7), "model3", "linear")).lost_readings["position"]
    assert np.array_equal(lost, again) and not np.array_equal(lost, other)
    assert 0.0 not in lost
    flight = prepare_flight(lossy, "model3", "linear")
    assert np.array_equal(flight.noise, prepare_flight(base, "model3", "linear").noise)
    updates = np.round(run.t[run.update_rows], 9)
    j = np.flatnonzero(~np.isin(updates, np.round(lost, 9)))  # the updates whose reading arrived
    k = run.update_rows[j]
    np.testing.assert_array_equal(run.y[k][:, S.POSITION], run.x[k][:, S.POSITION] + flight.noise[j][:, S.POSITION])


def test_a_bad_interval_is_refused_naming_the_key():
    with pytest.raises(UserError, match=r"hover.toml: sensors.position: dropouts: an interval is \[t0, t1\] with "
                                        r"t0 < t1, got \[2, 1\]"):
        prepare_flight(drifting(dropouts=[[2.0, 1.0]]), "model3", "linear")
    with pytest.raises(UserError, match=r"sensors.position.dropout_probability"):
        prepare_flight(drifting(dropout_probability=1.0), "model3", "linear")
