"""The predicted estimator (and its shorthand, compensate_latency): the law flown on the state predicted over the
latency and the delay.

Independent check of the prediction: the linear plant integrates the same hover model exactly (zero-order hold at
the physics step, ``quadsim.sim.plant.LinearPlant``), so on it the predicted state must be the recorded true state
at the instant the command will act, to rounding, whatever the bookkeeping of commands in flight. On MuJoCo, the
issue's target: the MPC with 30 ms of latency on figure8_fast within twice its RMSE without latency.
"""

from __future__ import annotations

import numpy as np
import pytest

from quadsim.errors import UserError
from quadsim.estimators.predicted import Predicted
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
    assert isinstance(flight.estimator, Predicted) and flight.estimator_name == "predicted"
    run = fly(flight)
    assert run.status is Status.COMPLETED and not run.saturated.any()
    ahead, behind = round(delay / run.sample_dt), round(latency / run.sample_dt)  # in samples
    rows = run.update_rows[run.update_rows + ahead < run.samples]
    np.testing.assert_allclose(run.y[rows], run.x[rows + ahead], rtol=0, atol=1e-9)  # what the law was handed
    delivered = run.x[np.maximum(rows - behind, 0)]  # what the sensors delivered
    assert np.abs(delivered - run.x[rows + ahead]).max() > 1e-3  # was out of date


@pytest.mark.extended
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
    assert asked.estimator_name == "measured"  # the design flies on the readings as they are
    assert np.array_equal(fly(plain).x, fly(asked).x)
    partial = load_scenario("hover").with_overrides(sensors={"channels": ["position", "attitude", "rate"]})
    assert prepare_flight(partial, "mpc", "linear", options={"compensate_latency": True}).estimator_name == \
        "measured"  # nothing to predict: no channel is needed for it


def test_the_shorthand_and_the_estimator_kind_fly_the_same_flight():
    """``compensate_latency = true`` is ``[estimator] kind = "predicted"``: the same arrays to the bit; asking for
    both the shorthand and another estimator is refused, naming both."""
    scenario = late(0.02, 0.01, duration=2.0)
    shorthand = fly(prepare_flight(scenario, "model4", "nonlinear", options={"compensate_latency": True}))
    kind = fly(prepare_flight(scenario.with_overrides(estimator={"kind": "predicted"}), "model4", "nonlinear"))
    assert np.array_equal(shorthand.x, kind.x) and np.array_equal(shorthand.y, kind.y)
    mine = "quadsim.estimators.measured:Measured"
    with pytest.raises(UserError, match=rf"^options: compensate_latency flies the predicted estimator, and "
                                        rf"estimator asks for {mine}: give one of the two$"):
        prepare_flight(scenario, "model4", "nonlinear", options={"compensate_latency": True}, estimator=mine)


def test_a_design_that_commands_rotor_thrusts_flies_on_the_prediction_too():
    """The prediction integrates the thrusts the mixer delivered, whatever the controller commanded: the same
    linear-plant check as above, for a controller that returns rotor thrusts (model 3's law, mixed by itself)."""
    import dataclasses

    from quadsim.controllers import lqr
    from quadsim.controllers.design import DesignOptions
    from quadsim.vehicle.mixer import Mixer

    class Thrusts:
        command = "thrusts"

        def __init__(self, ctx):
            self.law = lqr.make_model3(dataclasses.replace(ctx, options=DesignOptions()))
            self.mixer = Mixer.from_params(ctx.params)

        def reset(self, x0, reference):
            self.law.reset(x0, reference)

        def update(self, j, t, y):
            return self.mixer.allocate(self.law.update(j, t, y))[0]

    scenario = late(0.03, 0.01, duration=3.0, initial={"velocity": [0.1, -0.1, 0.05]},
                    estimator={"kind": "predicted"})
    run = fly(prepare_flight(scenario, Thrusts, "linear"))
    assert run.status is Status.COMPLETED and not run.saturated.any()
    ahead = round(0.01 / run.sample_dt)
    rows = run.update_rows[run.update_rows + ahead < run.samples]
    np.testing.assert_allclose(run.y[rows], run.x[rows + ahead], rtol=0, atol=1e-9)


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
