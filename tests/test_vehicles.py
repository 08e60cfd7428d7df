"""Every design flies every vehicle: the shipped Hummingbird (plus) and Crazyflie (X), a Crazyflie-sized plus file
scaled by hand from the Hummingbird's (as a user would, with gym-pybullet-drones' cf2p numbers), and the Hummingbird
with its rotors on the diagonals; all with default options, on MuJoCo.

With the default input maxima scaled by mass and inertia (controllers/design.py) every design has the same closed
loop on every vehicle, so each vehicle tracks the figure-eights as the Hummingbird does: a crash, a sign error in an
X mixer or a 12,500 rad/s mode shows as a lost flight or a tracking error far from the Hummingbird's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import fast_cases
from vehicles import hand_scaled_crazyflie, x_layout_hummingbird

from quadsim.controllers import registry
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.sim.world import build_world, resolve_model
from quadsim.vehicle.params import VehicleParams


@pytest.fixture(scope="module")
def vehicles(tmp_path_factory):
    folder = tmp_path_factory.mktemp("vehicles")
    return {"hummingbird": "hummingbird", "crazyflie": "crazyflie", "cf2p_scaled": str(hand_scaled_crazyflie(folder)),
            "hummingbird_x": str(x_layout_hummingbird(folder))}


def _rms_error(scenario: str, model: str, controller: str) -> float:
    sc = load_scenario(scenario)
    sc = sc.model_copy(update={"vehicle": sc.vehicle.model_copy(update={"model": model})})
    run = fly(prepare_flight(sc, controller=controller, plant="mujoco"))
    assert run.status.value == "completed", (scenario, model, controller, run.status)
    assert run.vehicle_name == Path(model).stem  # what metrics.json and the summary call it
    error = np.linalg.norm(run.x[:, [0, 2, 4]] - run.x_ref[:, [0, 2, 4]], axis=1)
    return float(np.sqrt(np.mean(error**2)))


def test_the_test_vehicles_are_what_they_say(vehicles):
    layouts = {name: VehicleParams.from_model(build_world(resolve_model(path))) for name, path in vehicles.items()}
    assert {name: p.layout for name, p in layouts.items()} == {"hummingbird": "plus", "crazyflie": "x",
                                                                 "cf2p_scaled": "plus", "hummingbird_x": "x"}
    cf2p = layouts["cf2p_scaled"]
    assert cf2p.mass == pytest.approx(0.027) and cf2p.arm == pytest.approx(0.0397)
    assert cf2p.thrust_max * 4 / (cf2p.mass * cf2p.gravity) == pytest.approx(2.25)


@pytest.mark.parametrize("scenario", fast_cases(["figure8", "figure8_fast"], "figure8_fast"))
@pytest.mark.parametrize("controller", fast_cases(registry.names(), "model3", "mpc"))
def test_every_design_flies_every_vehicle_with_default_options(vehicles, scenario, controller):
    reference = _rms_error(scenario, "hummingbird", controller)
    assert reference < 0.06  # figure8_fast's worst design tracks to about 48 mm rms
    for name in ("crazyflie", "cf2p_scaled", "hummingbird_x"):
        assert _rms_error(scenario, vehicles[name], controller) == pytest.approx(reference, rel=0.05, abs=1e-4), name


@pytest.mark.slow
def test_every_design_flies_every_shipped_scenario_on_the_crazyflie():
    """Every shipped scenario flown on the readings as delivered (the ones with an onboard estimator, mocap_ekf and
    gnss_dropout, are tests/test_ekf.py's)."""
    from quadsim.scenario import available_scenarios

    for name in available_scenarios():
        if load_scenario(name).estimator.kind != "measured":
            continue
        scenario = load_scenario(name).with_overrides(vehicle={"model": "crazyflie"})
        for controller in registry.names():
            run = fly(prepare_flight(scenario, controller=controller, plant="mujoco"))
            assert run.status.value == "completed", (name, controller, run.status, run.reason)


def test_wind_sized_for_a_vehicle_gives_another_the_same_acceleration():
    """gust.toml's 1.5 N gust is sized for the Hummingbird: on it, 1.5 N exactly; on the Crazyflie, 1.5 N x 0.03 /
    0.68; without ``sized_for``, 1.5 N on either (a force is a force)."""
    gust = load_scenario("gust")
    assert gust.wind.sized_for == "hummingbird"
    on_hummingbird = prepare_flight(gust, controller="model3").wind
    assert np.abs(on_hummingbird).max() == 1.5
    cf = gust.with_overrides(vehicle={"model": "crazyflie"})
    assert np.abs(prepare_flight(cf, controller="model3").wind).max() == pytest.approx(1.5 * 0.03 / 0.68, rel=1e-15)
    absolute = cf.with_overrides(wind={"sized_for": None})
    assert np.abs(prepare_flight(absolute, controller="model3").wind).max() == 1.5


def test_aero_vehicle_takes_the_flown_vehicles_coefficients(vehicles):
    from quadsim.errors import UserError
    from quadsim.vehicle.aero import CRAZYFLIE, HUMMINGBIRD, AeroCoefficients

    windy = load_scenario("windy")
    assert windy.aero is not None and windy.aero.preset == "vehicle"
    assert prepare_flight(windy, controller="model3").plant.mismatch.aero == AeroCoefficients(**HUMMINGBIRD)
    cf = windy.with_overrides(vehicle={"model": "crazyflie"})
    assert prepare_flight(cf, controller="model3").plant.mismatch.aero == AeroCoefficients(**CRAZYFLIE)
    mine = windy.with_overrides(vehicle={"model": vehicles["cf2p_scaled"]})
    with pytest.raises(UserError, match=r"aero: preset \"vehicle\" takes the coefficients of a shipped vehicle, and "
                                        r"'cf2p_scaled' is not one"):
        prepare_flight(mine, controller="model3")
