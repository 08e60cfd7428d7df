"""Sensors: a scenario says which channels it measures (``[sensors] channels``), every design uses what it provides,
and a design that needs a channel it does not provide is refused before the flight."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import flown, scenario_file

from quadsim.errors import UserError
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.vehicle import state as S

NO_VELOCITY = """
duration = 12.0
seed = 2
[reference]
interpolation = "smooth"
waypoints = [
  { t = 0.0, x = 0.0, y = 0.0, z = 0.0, psi = 0.0 },
  { t = 3.0, z = 1.0 },
  { t = 8.0, x = 1.0 },
]
[noise]
position = 0.02
attitude = 0.01
rate = 0.02
[sensors]
channels = ["position", "attitude", "rate"]
"""


def test_on_the_noisy_flight_model5_with_the_scenarios_sensors_estimates_well_and_commands_smoothly():
    """Model 5 uses every channel the scenario measures (here all four, as model 4 does), so the comparison is like
    with like: its estimate has under 60 % of the raw measurement's error and its rotor commands vary at least
    twice less than model 4's on the raw measurement.

    Its tracking stays within 15 % of model 4's. It does not come within 10 %: with model 4's gain K and these noise
    levels, the steady-state position RMS of the closed loops (from discrete Lyapunov equations on the hover model,
    scipy; ``benchmarks/kalman_tradeoff.py``) is 13.7 % larger for the filter's loop than for the raw
    measurement's, and the flight gives 13.6 %. Other process-noise settings trade it: 4 % at 3 m/s^2, where the
    commands are only 1.5 times smoother. The estimate's error is slow and the loop follows it, while the raw
    noise is white and the loop averages it out.
    """
    raw, lqg = flown("noisy", controller="model4"), flown("noisy", controller="model5")
    fewer = flown("noisy", controller="model5", options={"measure": ["position", "attitude", "rate"]})
    assert lqg.status.value == raw.status.value == "completed"
    m4, m5, m5_fewer = raw.metrics, lqg.metrics, fewer.metrics
    assert m5["estimate_rmse"]["position"] < 0.6 * m5["measurement_rmse"]["position"]
    assert m5["estimate_rmse"]["attitude"] < 0.6 * m5["measurement_rmse"]["attitude"]
    assert m4["thrust_variation_N"] > 2.0 * m5["thrust_variation_N"]
    assert m5["rmse"]["position"] < 1.15 * m4["rmse"]["position"]
    # the velocity channel is worth having: without it the same filter tracks and estimates worse
    assert m5_fewer["rmse"]["position"] > 1.1 * m5["rmse"]["position"]
    assert m5_fewer["estimate_rmse"]["position"] > 1.1 * m5["estimate_rmse"]["position"]


def test_a_full_state_law_is_refused_when_a_channel_is_missing(tmp_path):
    scenario = load_scenario(scenario_file(tmp_path, NO_VELOCITY))
    for name in ("model1", "model2", "model3", "model4", "model6"):
        with pytest.raises(UserError, match=rf"sensors.channels: {name} reads velocity, which the sensors do not "
                                            r"provide \(they provide position, attitude, rate\); model5 and mpc"):
            prepare_flight(scenario, controller=name)


def test_the_estimators_fly_without_the_channel_and_never_see_it(tmp_path):
    scenario = load_scenario(scenario_file(tmp_path, NO_VELOCITY))
    for name in ("model5", "mpc"):
        run = flown(scenario, controller=name)
        assert run.status.value == "completed", (name, run.reason)
        updates = run.update_rows
        assert np.isnan(run.y[updates][:, S.VELOCITY]).all()  # what the controller was given
        assert np.isfinite(run.y[updates][:, S.POSITION]).all()
        # the velocity it estimates from position and the model is close to the true one (cm/s, not the 0.02 m
        # per 0.1 s = 0.2 m/s a difference of two noisy fixes would give)
        v_err = run.estimate[updates][:, S.VELOCITY] - run.x[updates][:, S.VELOCITY]
        assert np.sqrt(np.mean(v_err[20:] ** 2)) < 0.05, name
        assert run.metrics["rmse"]["position"] < 0.05, name


def test_a_filter_asked_for_a_channel_the_scenario_lacks_is_refused(tmp_path):
    scenario = load_scenario(scenario_file(tmp_path, NO_VELOCITY))
    with pytest.raises(UserError, match=r"measure names velocity, which the scenario's sensors do not provide"):
        prepare_flight(scenario, controller="model5", options={"measure": ["position", "velocity"]})


def test_a_plugin_controller_is_held_to_the_channels_it_says_it_reads(tmp_path):
    from quadsim.controllers.base import Controller

    class PositionOnly(Controller):
        measures = ("position", "attitude", "rate")

        def __init__(self, ctx):
            self.hover = ctx.params.hover_thrust

        def update(self, j, t, y):
            assert np.isnan(y[S.VELOCITY]).all()
            return np.array([self.hover, 0.0, 0.0, 0.0])

    class Everything(PositionOnly):
        measures = S.ALL_CHANNELS

    scenario = load_scenario(scenario_file(tmp_path, NO_VELOCITY.replace("duration = 12.0", "duration = 0.5")))
    assert flown(scenario, controller=PositionOnly).samples > 0
    with pytest.raises(UserError, match="sensors.channels: Everything reads velocity"):
        prepare_flight(scenario, controller=Everything)


@pytest.mark.parametrize("channels, message", [
    ("[]", "sensors.channels: must have at least 1 item"),
    ('["position", "position"]', "each channel once"),
    ('["gps"]', "sensors.channels[0]: expected 'position', 'velocity', 'attitude' or 'rate'"),
])
def test_bad_channel_lists_are_refused_naming_the_key(tmp_path, channels, message):
    path = scenario_file(tmp_path, NO_VELOCITY.replace('["position", "attitude", "rate"]', channels))
    with pytest.raises(UserError, match=message.replace("[", r"\[").replace("(", r"\(")):
        load_scenario(path)
