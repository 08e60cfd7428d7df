"""The thesis's six models flown on all three plants: its chapter 4, checked on physics."""

from __future__ import annotations

import pytest
from helpers import fast_cases, flown

from quadsim.outputs import metrics as M
from quadsim.scenario import load_scenario
from quadsim.sim.status import Status
from quadsim.vehicle import state as S

MODELS = ["model1", "model2", "model3", "model4", "model5", "model6"]
# RMSE bounds on the thesis flight (m, m, rad): tight on the design model, looser on rigid-body physics.
# Measured (mujoco): x 0.5-2.3 mm, z 0.6-1.0 mm, phi 0.6-2.2 mrad; a sign error anywhere is metres or a crash.
BOUNDS = {"linear": (0.004, 0.002, 0.004), "nonlinear": (0.005, 0.003, 0.005), "mujoco": (0.006, 0.004, 0.006)}


@pytest.fixture(scope="module")
def thesis():
    return load_scenario("thesis")


@pytest.mark.parametrize("plant", fast_cases(["linear", "nonlinear", "mujoco"], "mujoco"))
@pytest.mark.parametrize("model", MODELS)
def test_every_model_flies_the_thesis_flight_on_every_plant(thesis, model, plant):
    run = flown(thesis, controller=model, plant=plant)
    assert run.status is Status.COMPLETED, run.reason
    assert run.flown_s == pytest.approx(100.0)
    rmse = M.rmse(run)
    bx, bz, bphi = BOUNDS[plant]
    assert rmse["x"] < bx and rmse["z"] < bz and rmse["phi"] < bphi, rmse
    assert abs(run.x[-1, S.X] - 5.0) < 0.01 and abs(run.x[-1, S.Z]) < 0.01  # landed at the end of the track
    # the roll doublets move y (free) by about 0.6 m and back, as yddot = -g phi says
    y = run.x[:, S.Y]
    assert y[(run.t > 38) & (run.t < 49)].mean() == pytest.approx(-0.62, abs=0.1)
    assert abs(y[-1]) < 0.1


@pytest.mark.parametrize("model, plant", [("model1", "mujoco"), ("model3", "mujoco"), ("model4", "mujoco"),
                                          ("model6", "mujoco"), ("model5", "mujoco"), ("model5", "nonlinear"),
                                          ("model5", "linear")])
def test_mass_mismatch_leaves_the_steady_state_error_no_integral_action_implies(model, plant):
    """20% heavier (payload.toml): the missing weight must come from the height error, dT = K_zz * dz (model 5,
    whose Kalman filter has no disturbance state, sags as model 4 does, on every plant)."""
    from quadsim.sim.flight import prepare_flight
    from quadsim.sim.loop import fly

    flight = prepare_flight(load_scenario("payload"), controller=model, plant=plant)
    run = fly(flight)
    K = getattr(flight.controller, "K0", None)
    K = flight.controller.K if K is None else K
    missing_weight = 0.2 * flight.params.hover_thrust  # N
    expected_sag = missing_weight / K[0, S.Z]  # m
    sag = run.x_ref[-1, S.Z] - run.x[-1, S.Z]
    assert expected_sag > 0.05
    assert sag == pytest.approx(expected_sag, rel=0.05)
