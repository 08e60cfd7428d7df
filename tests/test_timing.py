"""What the controller sees, and when: sensor latency, a channel's own rate, and the command delay.

The independent source is a delay line built here from the public controller contract alone: a wrapper controller
that holds a built-in design and hands it each measurement some updates late (the first measurement until then,
which is the initial state), refreshes a channel only every few updates, or returns its command some updates late
(the hover wrench until then). It knows nothing of ``quadsim.sim.sensing`` or the loop's actuators; the flight of
the scenario key must be the wrapper's flight, on every plant.
"""

from __future__ import annotations

import dataclasses
from collections import deque

import numpy as np
import pytest

from quadsim.controllers import registry
from quadsim.errors import UserError
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.sim.sensing import ChannelClock, ChannelSchedule
from quadsim.vehicle import state as S

LATE = 2  # updates: 20 ms at model 3's 100 Hz


def figure8(noise: float = 0.0, **overrides):
    """figure8_fast, shortened, with position noise: a flight that turns and tilts."""
    return load_scenario("figure8_fast").with_overrides(duration=5.0, noise={"position": noise}, **overrides)


class _Wrapped:
    """model 3, built as the registry builds it, inside a wrapper."""

    def __init__(self, ctx):
        entry = registry.lookup("model3")
        defaults = registry.parse_options(entry, {}, "model3", "")  # model 3's own defaults, as a flight gives them
        self.inner = registry.build(entry, dataclasses.replace(ctx, options=defaults))
        self.m_g = ctx.params.hover_thrust

    def reset(self, x0, reference):
        self.inner.reset(x0, reference)


class LateMeasurement(_Wrapped):
    def reset(self, x0, reference):
        super().reset(x0, reference)
        self.seen = deque()

    def update(self, j, t, y):
        self.seen.append(y.copy())
        late = self.seen[0] if j < LATE else self.seen[j - LATE]  # the first measurement until one is LATE old
        return self.inner.update(j, t, late)


class SlowPosition(_Wrapped):
    """The position entries refreshed every 4th update only (25 Hz at 100 Hz), held in between."""

    def update(self, j, t, y):
        if j % 4 == 0:
            self.position = y[S.POSITION].copy()
        held = y.copy()
        held[S.POSITION] = self.position
        return self.inner.update(j, t, held)


class LateCommand(_Wrapped):
    def reset(self, x0, reference):
        super().reset(x0, reference)
        self.sent = deque()

    def update(self, j, t, y):
        self.sent.append(np.asarray(self.inner.update(j, t, y), dtype=float))
        return self.sent[j - LATE] if j >= LATE else np.array([self.m_g, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("plant", ["linear", "nonlinear", "mujoco"])
def test_sensor_latency_is_the_measurement_handed_late(plant):
    keyed = fly(prepare_flight(figure8(0.002, sensors={"latency": 0.02}), "model3", plant))
    wrapped = fly(prepare_flight(figure8(0.002), LateMeasurement, plant))
    assert keyed.samples == wrapped.samples == 500
    np.testing.assert_allclose(keyed.x, wrapped.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(keyed.thrust, wrapped.thrust, rtol=0, atol=1e-9)
    on_time = fly(prepare_flight(figure8(0.002), "model3", plant))
    assert np.abs(on_time.x - keyed.x).max() > 1e-3  # 20 ms is a different flight, not a rounding
    # what the controller saw is recorded: the state two updates back plus that reading's noise
    seen, truth = keyed.y[100:, S.POSITION], keyed.x[100 - LATE:-LATE, S.POSITION]
    assert 0.0015 < np.std(seen - truth) < 0.0025


@pytest.mark.parametrize("plant", ["linear", "mujoco"])
def test_a_channel_read_at_its_own_rate_is_held_between_its_readings(plant):
    keyed = fly(prepare_flight(figure8(sensors={"position": {"rate": 25.0}}), "model3", plant))
    wrapped = fly(prepare_flight(figure8(), SlowPosition, plant))
    np.testing.assert_allclose(keyed.x, wrapped.x, rtol=0, atol=1e-9)
    rows = np.arange(keyed.samples)
    np.testing.assert_array_equal(keyed.y[:, S.X], keyed.x[rows // 4 * 4, S.X])  # the reading held 4 samples


@pytest.mark.parametrize("plant", ["linear", "nonlinear", "mujoco"])
def test_the_command_delay_is_the_command_returned_late(plant):
    keyed = fly(prepare_flight(figure8(controller={"delay": 0.02}), "model3", plant))
    wrapped = fly(prepare_flight(figure8(), LateCommand, plant))
    np.testing.assert_allclose(keyed.x, wrapped.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(keyed.thrust, wrapped.thrust, rtol=0, atol=1e-9)  # the thrusts in effect
    hover = keyed.vehicle.hover_thrust / 4
    np.testing.assert_allclose(keyed.thrust[:LATE], hover, rtol=1e-12)  # held at hover until the first arrives
    on_time = fly(prepare_flight(figure8(), "model3", plant))
    assert np.abs(on_time.x - keyed.x).max() > 1e-4  # 20 ms is a different flight, not a rounding


def test_a_reading_is_the_latest_delivered():
    """A reading taken at sample r arrives latency samples later: a continuous channel's at k is the one taken at
    k - latency, one read every 5 samples the latest of those taken at multiples of 5; before the first delivery
    the reading at t = 0 stands in."""
    timed = ChannelSchedule(ChannelClock("position", latency=7, period=5), np.zeros((10, 3)), 5)
    assert [timed.reading(k) for k in (0, 6, 7, 11, 12, 16, 17)] == [0, 0, 0, 0, 5, 5, 10]
    continuous = ChannelSchedule(ChannelClock("position", latency=7), np.zeros((10, 3)), 5)
    assert [continuous.reading(k) for k in (0, 7, 8, 20)] == [0, 0, 1, 13]


def test_timings_the_physics_step_cannot_keep_are_refused_naming_the_key():
    for overrides, key in [({"sensors": {"latency": 0.015}}, "sensors.latency: 0.015 s"),
                           ({"sensors": {"rate": {"latency": 0.001}}}, "sensors.rate.latency: 0.001 s"),
                           ({"sensors": {"attitude": {"rate": 300.0}}}, "sensors.attitude.rate: 300 Hz"),
                           ({"controller": {"delay": 0.0031}}, "controller.delay: 0.0031 s")]:
        with pytest.raises(UserError, match=f": {key}.* is not a whole number of physics steps of 0.002 s"):
            prepare_flight(load_scenario("hover").with_overrides(**overrides), "model3", "linear")


def test_a_latency_between_updates_refines_the_sample_grid():
    flight = prepare_flight(load_scenario("hover").with_overrides(sensors={"latency": 0.014}), "model3", "linear")
    assert flight.sample_dt == pytest.approx(0.002) and flight.updates_every == 5
    run = fly(flight)
    k = np.arange(0, run.samples, 5)  # the updates: each sees the state 7 samples (14 ms) earlier, or the first
    np.testing.assert_array_equal(run.y[k], run.x[np.maximum(k - 7, 0)])


def test_a_channel_with_its_own_rate_draws_its_readings_noise_from_its_own_stream():
    """Reproducible from the seed (sensing.schedules: default_rng([seed, 1, channel number])), one draw per reading,
    to the flight's last sample (5.01 s at 10 ms: the last update reads the reading taken at it)."""
    sc = load_scenario("hover").with_overrides(duration=5.01, seed=4, noise={"position": 0.01},
                                               sensors={"position": {"rate": 25.0}})
    run = fly(prepare_flight(sc, "model3", "linear"))
    assert run.samples == 501
    taken = np.arange(0, run.samples, 4)  # the readings: every 4 samples, each seen at once
    draws = np.random.default_rng([4, 1, 0]).standard_normal((len(taken), 3)) * 0.01  # position is channel 0
    np.testing.assert_allclose(run.y[taken][:, S.POSITION] - run.x[taken][:, S.POSITION], draws, rtol=0, atol=1e-12)
    again = fly(prepare_flight(sc, "model3", "linear"))
    assert np.array_equal(run.y, again.y)
