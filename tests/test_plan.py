"""A flight planned once, then built: the plan checks the input and builds nothing; the build finds what only
building can (a vehicle file that does not load) and makes the flight the plan describes."""

from __future__ import annotations

import pytest
from helpers import scenario_file

from quadsim.cli import RUN_FLAGS
from quadsim.errors import UserError
from quadsim.scenario import load_scenario
from quadsim.sim.flight import build_flight, prepare_flight
from quadsim.sim.plan import FlightRequest, Sources, plan_flight, plan_open_loop

COMMAND_LINE = Sources(**RUN_FLAGS)

SCENARIO = """
duration = 2.0
[vehicle]
model = "{model}"
[reference]
waypoints = [ {{ t = 0.0, x = 0.0, y = 0.0, z = 1.0, psi = 0.0 }} ]
"""


def test_a_plan_checks_the_input_and_the_build_finds_a_vehicle_file_that_does_not_load(tmp_path):
    (tmp_path / "broken.xml").write_text("<mujoco><worldbody><body></mujoco>")  # exists, is not MJCF
    path = scenario_file(tmp_path, SCENARIO.format(model="broken.xml"))
    plan = plan_flight(FlightRequest(load_scenario(path), "model3", "linear"))  # nothing is loaded: the plan stands
    assert plan.vehicle_path == tmp_path / "broken.xml" and plan.controller_name == "model3"
    with pytest.raises(UserError, match=rf"^{path}: vehicle\.model: "):
        build_flight(plan)
    missing = scenario_file(tmp_path, SCENARIO.format(model="absent.xml"), "missing.toml")
    with pytest.raises(UserError, match=rf"^{missing}: vehicle\.model: "):  # a file that is not there: planning
        plan_flight(FlightRequest(load_scenario(missing), "model3", "linear"))


def test_the_flight_is_built_as_planned():
    plan = plan_flight(FlightRequest(load_scenario("hover"), "model4", "nonlinear", seed=7,
                                     options={"max_position": 0.05}))
    assert plan.rate_hz == 10.0 and plan.rate_from == "controller model4 (its default rate)"  # thesis Ts = 0.1 s
    assert plan.options.max_position == 0.05 and plan.scenario.seed == 7
    flight = build_flight(plan)
    assert (flight.sample_dt, flight.updates_every, flight.physics_steps, flight.n_samples) == (
        plan.timing.sample_dt, plan.timing.updates_every, plan.timing.physics_steps, plan.timing.n_samples)
    assert flight.rate_hz == plan.rate_hz and flight.plant.kind == "nonlinear" and flight.scenario.seed == 7
    assert flight.updates_every * flight.sample_dt == pytest.approx(1.0 / plan.rate_hz)
    assert flight.n_samples * flight.sample_dt == pytest.approx(flight.scenario.duration)
    same = prepare_flight(load_scenario("hover"), "model4", "nonlinear", seed=7, options={"max_position": 0.05})
    assert (same.noise == flight.noise).all() and (same.x0 == flight.x0).all()


def test_a_plan_names_the_source_of_each_refusal():
    scenario = load_scenario("hover")
    with pytest.raises(UserError, match="^--rate: controller rate 7 Hz"):
        plan_flight(FlightRequest(scenario, "model3", rate_hz=7.0, sources=COMMAND_LINE))
    with pytest.raises(UserError, match="^--plant: unknown plant 'mujuco'.*did you mean 'mujoco'"):
        plan_flight(FlightRequest(scenario, "model3", plant="mujuco", sources=COMMAND_LINE))
    with pytest.raises(UserError, match="^seed: a seed is a whole number >= 0, got -1"):
        plan_flight(FlightRequest(scenario, "model3", seed=-1))
    assert plan_open_loop(FlightRequest(scenario)).rate_from == "the default rate of a Simulator"
