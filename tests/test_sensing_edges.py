"""The edges of the sensors' schedule (``quadsim.sim.sensing``): which lost readings a Run counts at a flight's
start and end, a latency of one sample, a channel read at every sample, where the random losses come from, and the
gyroscope's errors.

Independent sources: the recorded true states and the update times of the Run (what a reading must be and when it
is taken), the scenario's documented timing (a reading taken at t arrives at t + latency; a lost one never does),
numpy's generator on the stream ``sensing.schedules`` documents (``default_rng([seed, 2, channel number])``), and
the same flight flown with a noiseless IMU (whose readings are the truth the noisy one adds its errors to).
"""

from __future__ import annotations

import numpy as np
import pytest

from quadsim import Simulator
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.vehicle import state as S

EVERYTHING = [[0.0, 100.0]]
"""A dropout interval that loses every reading of the flight but the one at t = 0 (which always arrives)."""


def hover(**sensors):
    return load_scenario("hover").with_overrides(duration=1.0, sensors=sensors)


def test_readings_taken_before_the_flight_began_are_not_counted_lost():
    """Position read at each update, 24 ms late on a 2 ms grid: the updates at 10 and 20 ms re-deliver the initial
    reading (their readings would be taken before t = 0), so the first reading lost is the one taken at 6 ms (the
    update at 30 ms's), then one per update to the end; and at 8 ms late, the first is the one taken at 2 ms."""
    run = fly(prepare_flight(hover(position={"latency": 0.024, "dropouts": EVERYTHING}), "model3", "linear"))
    assert run.sample_dt == pytest.approx(0.002)
    updates = run.t[run.update_rows]
    np.testing.assert_allclose(run.lost_readings["position"], updates[3:] - 0.024, rtol=0, atol=1e-12)
    run = fly(prepare_flight(hover(position={"latency": 0.008, "dropouts": EVERYTHING}), "model3", "linear"))
    np.testing.assert_allclose(run.lost_readings["position"], updates[1:] - 0.008, rtol=0, atol=1e-12)


def test_a_reading_that_would_arrive_after_the_flight_is_not_counted_lost():
    """Position at 50 Hz, 30 ms late, for 1 s: the reading taken at 0.98 s would arrive at 1.01 s, after the
    flight's last sample (0.99 s), so the lost ones are those taken at 0.02 ... 0.96 s."""
    run = fly(prepare_flight(hover(position={"rate": 50.0, "latency": 0.030, "dropouts": EVERYTHING}), "model3",
                             "linear"))
    assert run.t[-1] == pytest.approx(0.99)
    np.testing.assert_allclose(run.lost_readings["position"], np.arange(1, 49) * 0.02, rtol=0, atol=1e-12)


def test_a_stopped_flight_counts_and_records_only_what_reached_its_last_sample():
    """Stopped at its tenth update (t = 0.1 s, 50 samples at 2 ms): the readings lost are those the updates at
    0.01 ... 0.09 s would have delivered (the one due at 0.1 s had not arrived), and the Run holds the IMU's
    readings of the 50 samples it recorded (500 Hz: one per sample), not the one taken at the update it stopped
    at; stopped at once, it holds none."""
    scenario = hover(position={"dropouts": EVERYTHING}, imu={"rate": 500.0})
    sim = Simulator(scenario, plant="linear")
    sim.reset()
    for _ in range(10):
        sim.step(wrench=[sim.params.mass * sim.params.gravity, 0.0, 0.0, 0.0])
    run = sim.stop()
    assert run.samples == 50 and run.sample_dt == pytest.approx(0.002)
    np.testing.assert_allclose(run.lost_readings["position"], np.arange(1, 10) * 0.01, rtol=0, atol=1e-12)
    t, readings = run.imu
    np.testing.assert_allclose(t, run.t, rtol=0, atol=1e-12)
    assert readings.shape == (50, 6)
    sim.reset()
    run = sim.stop()
    assert run.samples == 0 and run.imu[0].shape == (0,) and run.imu[1].shape == (0, 6)


def test_a_latency_of_one_sample_is_felt():
    """2 ms late on a 2 ms grid: each update sees the state one sample earlier (the first, the initial state)."""
    run = fly(prepare_flight(hover(latency=0.002), "model3", "linear"))
    assert run.sample_dt == pytest.approx(0.002)
    k = run.update_rows
    np.testing.assert_array_equal(run.y[k], run.x[np.maximum(k - 1, 0)])
    assert np.abs(run.y[k[1:]] - run.x[k[1:]]).max() > 0  # not the state of now


def test_a_channel_read_at_every_sample_delivers_every_reading():
    """Position at 500 Hz (every 2 ms sample), 4 ms late: the estimator is handed the reading taken at each sample
    that arrives within the flight, in order, each the true position then, to the last sample (after the IMU's
    last reading, at 250 Hz)."""
    flight = prepare_flight(hover(position={"rate": 500.0, "latency": 0.004}, imu={"rate": 250.0}), "model3", "linear",
                            estimator="tests.test_estimators:Recorder")
    run = fly(flight)
    fixes = [(c[1], c[3]) for c in flight.estimator.calls if c[0] == "fix" and c[2] == "position"]
    times = np.array([t for t, _ in fixes])
    np.testing.assert_allclose(times, run.t[: run.samples - 2], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(np.array([v for _, v in fixes]), run.x[: run.samples - 2, S.POSITION])


def test_the_random_losses_are_the_documented_stream_and_add_to_the_outages():
    """Position read at each update, lost with probability 0.3 and throughout 1.0 ... 1.5 s: the readings lost are
    exactly those numpy's ``default_rng([seed, 2, 0])`` (position is channel 0) draws below 0.3, and every one
    taken in the outage, never the one at t = 0."""
    scenario = load_scenario("hover").with_overrides(
        duration=3.0, seed=11, sensors={"position": {"dropout_probability": 0.3, "dropouts": [[1.0, 1.5]]}})
    run = fly(prepare_flight(scenario, "model3", "linear"))
    taken = run.t[run.update_rows]
    lost = np.random.default_rng([11, 2, 0]).random(len(taken)) < 0.3
    lost |= (taken >= 1.0 - 1e-9) & (taken < 1.5 - 1e-9)
    lost[0] = False
    np.testing.assert_allclose(run.lost_readings["position"], taken[lost], rtol=0, atol=1e-12)
    assert 0.2 * len(taken) < lost.sum() - 50 < 0.4 * len(taken)  # the 50 of the outage and some 30 % of the rest


def test_a_noiseless_flight_that_loses_readings_on_every_channel_holds_them():
    """No noise and no timing, every channel out from 0.5 to 0.8 s: the controller holds the readings of 0.49 s
    through the outage (a flight that loses nothing is handed the state itself)."""
    out = {"dropouts": [[0.5, 0.8]]}
    run = fly(prepare_flight(load_scenario("hover").with_overrides(
        duration=1.0, initial={"velocity": [0.2, -0.1, 0.0]},
        sensors={"position": out, "velocity": out, "attitude": out, "rate": out}), "model3", "linear"))
    t = run.t[run.update_rows]
    held = run.update_rows[(t > 0.5 - 1e-9) & (t < 0.8 - 1e-9)]
    last = round(0.49 / run.sample_dt)
    np.testing.assert_array_equal(run.y[held], np.broadcast_to(run.x[last], (len(held), S.NX)))
    assert np.abs(run.x[held[-1], S.POSITION] - run.x[last, S.POSITION]).max() > 1e-3  # it moved meanwhile


def test_the_gyroscope_and_the_accelerometer_read_the_truth_plus_their_errors():
    """The same flight (the default estimator does not use the IMU, so it flies the same to the bit) with a
    noiseless IMU and with the px4-sitl one: the difference of their readings is each reading's drawn error, on
    the gyroscope as on the accelerometer, and it is not zero on either."""
    def flown(imu):
        flight = prepare_flight(load_scenario("hover").with_overrides(duration=0.5, sensors={"imu": imu}),
                                "model3", "nonlinear")
        return flight, fly(flight)

    _, clean = flown({"rate": 250.0})
    noisy_flight, noisy = flown({"rate": 250.0, "preset": "px4-sitl"})
    np.testing.assert_array_equal(noisy.x, clean.x)
    error = noisy.imu[1] - clean.imu[1]
    drawn = noisy_flight.sensing.imu.errors[: len(error)]
    np.testing.assert_allclose(error, drawn, rtol=0, atol=1e-12)
    assert np.all(error != 0)  # every axis of both, at every reading


def test_a_flight_read_exactly_hands_on_the_state_itself_and_can_fly_in_a_batch():
    """Every channel read at each update, on time, without noise or loss: the measurement is the state's own
    array (nothing recorded apart) and the flight may join a lockstep batch; read 2 ms late, or losing a reading,
    it is recorded apart and flies alone, and the lockstep loop says why."""
    from quadsim.batch.lockstep.loop import batchable

    exact = prepare_flight(hover(), "model3", "linear")
    run = fly(exact)
    assert np.shares_memory(run.y, run.x) and batchable(exact) is None
    for sensors in ({"latency": 0.002}, {"rate": {"dropouts": [[0.5, 0.6]]}}):
        flight = prepare_flight(hover(**sensors), "model3", "linear")
        run = fly(flight)
        assert not np.shares_memory(run.y, run.x), sensors
        assert batchable(flight) == "its sensors are noisy, late, slow or partial, or it has an estimator", sensors


class FixesOnly:
    """An estimator of a user's without ``imu`` (it is optional): it logs its fixes and hands on the initial
    state."""

    def __init__(self, ctx):
        self.fixes = []

    def reset(self, x0):
        self.x0 = x0.copy()

    def fix(self, t, channel, value):
        self.fixes.append((t, channel))

    def estimate(self, j, t, pending):
        return self.x0


def test_an_estimator_without_imu_gets_every_fix_with_an_imu_aboard():
    """An IMU at 250 Hz, and an estimator that does not take its readings: every channel's reading still arrives
    at each update (before, the first IMU reading not handed on held back every later fix), and the Run still
    records the IMU's readings."""
    flight = prepare_flight(hover(imu={"rate": 250.0}), "model3", "linear",
                            estimator="tests.test_sensing_edges:FixesOnly")
    run = fly(flight)
    updates = run.t[run.update_rows]
    for channel in S.CHANNELS:
        seen = [t for t, c in flight.estimator.fixes if c == channel]
        np.testing.assert_allclose(seen, updates, rtol=0, atol=1e-12, err_msg=channel)
    assert len(run.imu[0]) == run.samples // 2
