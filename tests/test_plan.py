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


def test_an_open_loop_plan_takes_the_requests_plant_seed_rate_and_estimator_each_named_by_its_source(tmp_path):
    """quadsim.Simulator's plan: no controller (its name ""); the request's plant and seed in the scenario; the rate
    from the request (its refusal named by the request's source), else the scenario's controller.rate (named by
    its key), else 100 Hz; the request's estimator, its refusals named by the request's source; a request that
    names a controller is the caller's mistake."""
    scenario = load_scenario("hover")
    plan = plan_open_loop(FlightRequest(scenario, plant="linear", seed=11, rate_hz=50.0, estimator="predicted",
                                        sources=COMMAND_LINE))
    assert (plan.controller_name, plan.entry, plan.built, plan.options) == ("", None, None, None)
    assert (plan.scenario.plant.kind, plan.scenario.seed, plan.rate_hz) == ("linear", 11, 50.0)
    assert plan.rate_from == "--rate" and plan.timing.updates_every * plan.timing.sample_dt == pytest.approx(0.02)
    assert plan.estimator.name == "predicted" and plan.estimator_where == "--estimator: estimator predicted"
    assert plan_open_loop(FlightRequest(scenario)).scenario is scenario  # nothing overridden: the same scenario
    with pytest.raises(UserError, match=r"^--rate: controller rate 7 Hz is not a whole number of physics steps"):
        plan_open_loop(FlightRequest(scenario, rate_hz=7.0, sources=COMMAND_LINE))
    with pytest.raises(UserError, match=r"^--plant: unknown plant 'ode'"):
        plan_open_loop(FlightRequest(scenario, plant="ode", sources=COMMAND_LINE))
    with pytest.raises(UserError, match=r"^--estimator: unknown estimator 'kalman'"):
        plan_open_loop(FlightRequest(scenario, estimator="kalman", sources=COMMAND_LINE))
    rated = scenario_file(tmp_path, SCENARIO.format(model="hummingbird") + "[controller]\nrate = 7.0\n")
    with pytest.raises(UserError, match=rf"^{rated}: controller.rate: controller rate 7 Hz is not a whole number"):
        plan_open_loop(FlightRequest(load_scenario(rated)))
    fifty = load_scenario(rated).with_overrides(controller={"rate": 50.0})
    assert (plan_open_loop(FlightRequest(fifty)).rate_hz, plan_open_loop(FlightRequest(fifty)).rate_from) == \
        (50.0, f"{rated}: controller.rate")
    with pytest.raises(ValueError, match=r"^an open loop flies no controller: its request names none$"):
        plan_open_loop(FlightRequest(scenario, "model3"))


def test_an_estimator_named_in_the_request_takes_the_files_options_only_when_the_file_names_it_too():
    """The file's [estimator] options belong to the estimator its kind names: a request naming that same one
    (by any name the registry knows it by) flies them; a request naming another flies that one's defaults,
    also when the file's kind names no estimator at all."""
    sensed = load_scenario("mocap_ekf")
    unaligned = sensed.with_overrides(estimator={"kind": "ekf", "align": False})
    assert plan_flight(FlightRequest(unaligned, "model3", estimator="ekf")).estimator_options.align is False
    assert plan_flight(FlightRequest(unaligned, "model3")).estimator_options.align is False
    other = plan_flight(FlightRequest(unaligned, "mpc", estimator="measured"))  # mpc estimates the rest
    assert other.estimator.name == "measured" and other.estimator_options is None
    unknown = sensed.with_overrides(estimator={"kind": "kalman", "align": False})  # its options, not the ekf's
    assert plan_flight(FlightRequest(unknown, "model3", estimator="ekf")).estimator_options.align is True
    with pytest.raises(UserError, match=rf"^{sensed.where}: estimator.kind: unknown estimator 'kalman'"):
        plan_flight(FlightRequest(unknown, "model3"))
