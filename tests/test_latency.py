"""compensate_latency: the law flown on the state predicted over the latency and the delay.

Independent check of the prediction: the linear plant integrates the same hover model exactly (zero-order hold at
the physics step, ``quadsim.sim.plant.LinearPlant``), so on it the predicted state must be the recorded true state
at the instant the command will act, to rounding, whatever the bookkeeping of commands in flight. On MuJoCo, the
issue's target: the MPC with 30 ms of latency on figure8_fast within twice its RMSE without latency.
"""

from __future__ import annotations

import numpy as np
import pytest

from quadsim.errors import UserError
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.sim.status import Status


def late(latency: float, delay: float = 0.0, **overrides):
    return load_scenario("figure8_fast").with_overrides(sensors={"latency": latency}, controller={"delay": delay},
                                                        **overrides)


def test_on_the_linear_plant_the_prediction_is_the_state_when_the_command_acts():
    flight = prepare_flight(late(0.03, 0.01, duration=8.0), "model3", "linear", options={"compensate_latency": True})
    run = fly(flight)
    assert run.status is Status.COMPLETED and run.estimate is not None
    ahead = round(0.01 / run.sample_dt)  # the delay, in samples
    rows = run.update_rows[run.update_rows + ahead < run.samples]
    np.testing.assert_allclose(run.estimate[rows], run.x[rows + ahead], rtol=0, atol=1e-9)
    assert np.abs(run.y[rows] - run.x[rows + ahead]).max() > 1e-2  # what it was given was 40 ms out of date


def test_the_mpc_flies_30_ms_of_latency_on_mujoco_within_twice_its_error_without():
    on_time = fly(prepare_flight(late(0.0), "mpc", "mujoco"))
    blind = fly(prepare_flight(late(0.03), "mpc", "mujoco"))
    compensated = fly(prepare_flight(late(0.03), "mpc", "mujoco", options={"compensate_latency": True}))
    assert on_time.status is Status.COMPLETED and blind.status is Status.LOST
    assert compensated.status is Status.COMPLETED
    assert compensated.metrics["rmse"]["position"] < 2.0 * on_time.metrics["rmse"]["position"]


def test_without_latency_or_delay_the_option_changes_nothing():
    plain = fly(prepare_flight(late(0.0, duration=3.0), "model4", "nonlinear"))
    asked = fly(prepare_flight(late(0.0, duration=3.0), "model4", "nonlinear", options={"compensate_latency": True}))
    assert np.array_equal(plain.x, asked.x)


@pytest.mark.parametrize("overrides, why", [
    ({"sensors": {"latency": 0.02, "channels": ["position", "attitude", "rate"]}}, "needs all four sensor channels"),
    ({"sensors": {"latency": 0.02, "position": {"latency": 0.01}}}, "equally late"),
    ({"sensors": {"latency": 0.02, "attitude": {"rate": 50.0}}}, "no channel rate of its own"),
])
def test_what_the_prediction_cannot_do_is_refused_before_the_flight(overrides, why):
    scenario = load_scenario("hover").with_overrides(**overrides)
    with pytest.raises(UserError, match=f"controller mpc: compensate_latency .*{why}"):
        prepare_flight(scenario, "mpc", "linear", options={"compensate_latency": True})
