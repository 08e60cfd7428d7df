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
from quadsim.estimators.predicted import Compensated
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.sim.status import Status


def late(latency: float, delay: float = 0.0, **overrides):
    return load_scenario("figure8_fast").with_overrides(sensors={"latency": latency}, controller={"delay": delay},
                                                        **overrides)


@pytest.mark.parametrize("latency, delay, heading", [(0.03, 0.01, 0.7), (0.0, 0.03, 0.0), (0.02, 0.0, -2.0)])
def test_on_the_linear_plant_the_prediction_is_the_state_when_the_command_acts(latency, delay, heading):
    """From t = 0 on (the vehicle starts moving), at any heading (the hover model linearized there). The start is
    gentle enough that no rotor saturates: a clipped wrench turns the vehicle's yaw, which the predictor follows
    (as a real vehicle's dynamics do) and the linear plant, linearized once at the initial heading, does not."""
    scenario = late(latency, delay, duration=4.0, initial={"velocity": [0.1, -0.1, 0.05]}).rotated(heading)
    flight = prepare_flight(scenario, "model3", "linear", options={"compensate_latency": True})
    run = fly(flight)
    assert run.status is Status.COMPLETED and run.estimate is not None and not run.saturated.any()
    ahead = round(delay / run.sample_dt)  # the delay, in samples
    rows = run.update_rows[run.update_rows + ahead < run.samples]
    np.testing.assert_allclose(run.estimate[rows], run.x[rows + ahead], rtol=0, atol=1e-9)
    assert np.abs(run.y[rows] - run.x[rows + ahead]).max() > 1e-3  # what it was given was out of date


def test_the_mpc_flies_30_ms_of_latency_on_mujoco_within_twice_its_error_without():
    on_time = fly(prepare_flight(late(0.0), "mpc", "mujoco"))
    blind = fly(prepare_flight(late(0.03), "mpc", "mujoco"))
    compensated = fly(prepare_flight(late(0.03), "mpc", "mujoco", options={"compensate_latency": True}))
    assert on_time.status is Status.COMPLETED and blind.status is Status.LOST
    assert compensated.status is Status.COMPLETED
    assert compensated.metrics["rmse"]["position"] < 2.0 * on_time.metrics["rmse"]["position"]
    assert set(compensated.controller_stats) == set(on_time.controller_stats) != set()  # the MPC's own counters


def test_without_latency_or_delay_the_option_changes_nothing():
    plain = prepare_flight(late(0.0, duration=3.0).rotated(1.0), "model4", "nonlinear")
    asked = prepare_flight(late(0.0, duration=3.0).rotated(1.0), "model4", "nonlinear",
                           options={"compensate_latency": True})
    assert not isinstance(asked.controller, Compensated)  # the design itself flies
    assert np.array_equal(fly(plain).x, fly(asked).x)
    partial = load_scenario("hover").with_overrides(sensors={"channels": ["position", "attitude", "rate"]})
    assert not isinstance(prepare_flight(partial, "mpc", "linear", options={"compensate_latency": True}).controller,
                          Compensated)  # nothing to predict: no channel is needed for it


def test_the_compensated_design_keeps_what_the_loop_reads_before_take_off():
    """A continuous design at a slow rate is still said to be sampled too slowly (its gain K is the design's)."""
    flight = prepare_flight(late(0.02, duration=1.0), "model3", "linear", rate_hz=10.0,
                            options={"compensate_latency": True})
    assert isinstance(flight.controller, Compensated)
    assert any("model3 is a continuous design" in w for w in flight.warnings)


@pytest.mark.parametrize("overrides, why", [
    ({"sensors": {"latency": 0.02, "channels": ["position", "attitude", "rate"]}}, "needs all four sensor channels"),
    ({"sensors": {"latency": 0.02, "position": {"latency": 0.01}}}, "equally late"),
    ({"sensors": {"latency": 0.02, "attitude": {"rate": 50.0}}},
     r"needs every sensor channel continuous and equally late \(one \[sensors\] latency, no channel rate of its "
     r"own\)$"),
])
def test_what_the_prediction_cannot_do_is_refused_before_the_flight(overrides, why):
    scenario = load_scenario("hover").with_overrides(**overrides)
    with pytest.raises(UserError, match=f"controller mpc: compensate_latency .*{why}"):
        prepare_flight(scenario, "mpc", "linear", options={"compensate_latency": True})


def test_a_design_that_commands_rotor_thrusts_is_refused():
    from quadsim.controllers.base import Controller, DesignContext
    from quadsim.errors import DesignError

    class Thrusts(Controller):
        command = "thrusts"

    ctx = DesignContext(params=prepare_flight(load_scenario("hover"), "model3", "linear").params, rate_hz=100.0,
                        latency=0.02)
    with pytest.raises(DesignError, match="^compensate_latency predicts with the wrench a design commands; this one "
                                          "commands rotor thrusts$"):
        Compensated(Thrusts(), ctx)
