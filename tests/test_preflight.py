"""What is said before take-off (quadsim/sim/preflight.py), in the words a user reads: angles that read like
degrees, a vehicle too weak to hover or with little margin, options that do not act on the chosen plant, a
continuous design sampled too slowly; each on both sides of its limit.

Independent sources: the arithmetic of each case done by hand in the test (thrusts, margins, degrees and radians);
python-control's closed loop (``control.feedback``, code we did not write) for the fastest mode of a design, whose
sign convention (negative feedback, u = -K x) is the controllers'.
"""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest

from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.preflight import SAMPLES_PER_MODE, degree_like_angles, feasibility_warnings, rate_warnings
from quadsim.vehicle.linear import hover_model

LEVEL = {"t": 0.0, "x": 0.0, "y": 0.0, "z": 1.0}


def hover_with(**sections):
    return load_scenario("hover").with_overrides(**sections)


def test_an_angle_beyond_its_limit_and_whole_reads_like_degrees():
    """A tilt (phi, theta: a waypoint's or the initial offset's) is said beyond 2 rad, a heading or the figure
    eight's rotation beyond a turn (2 pi), and only when it is a whole number; at the limit, below it or with a
    fraction nothing is said. The message names the file and the key and gives both readings of the number."""
    said = hover_with(reference={"waypoints": [{**LEVEL, "phi": 3.0, "theta": -3.0, "psi": 7.0},
                                               {**LEVEL, "t": 1.0, "phi": 2.0, "theta": 2.0, "psi": 6.0},
                                               {**LEVEL, "t": 2.0, "phi": 2.5, "theta": -2.5, "psi": 90.5}],
                                 "figure_eight": {"rotation": 7.0}},
                      initial={"attitude_offset": [-3.0, 3.0, 7.0]})
    where = said.where
    assert degree_like_angles(said) == [
        f"{where}: reference.waypoints[0].phi = 3 reads like degrees; angles are in radians, so it flies 3 rad "
        "(172 degrees; 3 degrees would be 0.05236 rad)",
        f"{where}: reference.waypoints[0].theta = -3 reads like degrees; angles are in radians, so it flies -3 rad "
        "(-172 degrees; -3 degrees would be -0.05236 rad)",
        f"{where}: reference.waypoints[0].psi = 7 reads like degrees; angles are in radians, so it flies 7 rad "
        "(401 degrees; 7 degrees would be 0.1222 rad)",
        f"{where}: reference.figure_eight.rotation = 7 reads like degrees; angles are in radians, so it flies 7 rad "
        "(401 degrees; 7 degrees would be 0.1222 rad)",
        f"{where}: initial.attitude_offset (phi) = -3 reads like degrees; angles are in radians, so it flies -3 rad "
        "(-172 degrees; -3 degrees would be -0.05236 rad)",
        f"{where}: initial.attitude_offset (theta) = 3 reads like degrees; angles are in radians, so it flies 3 rad "
        "(172 degrees; 3 degrees would be 0.05236 rad)",
        f"{where}: initial.attitude_offset (psi) = 7 reads like degrees; angles are in radians, so it flies 7 rad "
        "(401 degrees; 7 degrees would be 0.1222 rad)"]
    quiet = hover_with(reference={"waypoints": [{**LEVEL, "phi": 2.0, "theta": -2.0, "psi": 6.0}],
                                  "figure_eight": {"rotation": 6.0}},
                       initial={"attitude_offset": [2.0, -2.0, -6.0]})
    assert degree_like_angles(quiet) == []


def weak(params, thrust_max: float):
    """The vehicle at 1 kg under g = 10 m/s^2 (hovering needs exactly 10 N) with rotors of ``thrust_max`` N each."""
    return dataclasses.replace(params, mass=1.0, gravity=10.0, thrust_max=thrust_max)


def test_too_little_thrust_and_too_little_margin_are_said(params):
    """Four rotors of 2.5 N cannot lift 10 N, not even exactly at it; 3 N each is 1.20x the hover thrust (under
    the 1.3x margin: saturation); 3.25 N each is exactly 1.3x and nothing is said; a plant's mass and thrust scales
    count (twice the mass needs 20 N; half the thrust of 6 N rotors is 12 N)."""
    hover = hover_with(plant={"kind": "nonlinear"})
    assert feasibility_warnings(hover, weak(params, 2.5), 100.0) == [
        "the rotors deliver at most 10 N but hovering needs 10 N (thrust_scale 1, mass_scale 1): the vehicle cannot "
        "fly"]
    assert feasibility_warnings(hover, weak(params, 3.0), 100.0) == [
        "thrust margin is only 1.20x the hover thrust: expect saturation"]
    assert feasibility_warnings(hover, weak(params, 3.25), 100.0) == []
    heavy = hover_with(plant={"kind": "nonlinear", "mass_scale": 2.0, "thrust_scale": 0.5})
    assert feasibility_warnings(heavy, weak(params, 6.0), 100.0) == [
        "the rotors deliver at most 12 N but hovering needs 20 N (thrust_scale 0.5, mass_scale 2): the vehicle "
        "cannot fly"]


@pytest.mark.parametrize(("kind", "how"), [("nonlinear", "integrates with RK4 at plant.physics_dt"),
                                           ("linear", "is stepped exactly (ZOH)")])
def test_mujocos_integrator_on_another_plant_is_said_with_what_that_plant_does(params, kind, how):
    for integrator in ("rk4", "implicitfast"):
        scenario = hover_with(plant={"kind": kind, "integrator": integrator})
        assert feasibility_warnings(scenario, params, 100.0) == [
            f"{scenario.where}: plant.integrator = {integrator!r} is MuJoCo's integrator and applies to the mujoco "
            f"plant only; the {kind} plant {how}"]
    on_mujoco = hover_with(plant={"kind": "mujoco", "integrator": "rk4"})
    assert feasibility_warnings(on_mujoco, params, 100.0) == []


def test_aerodynamics_the_plant_cannot_feel_are_said(params):
    """Aerodynamics on the linear plant are said (it has none); the ground effect on the nonlinear plant (no
    ground), not on MuJoCo's; aerodynamics without the ground effect on the nonlinear plant, nothing."""
    linear = hover_with(plant={"kind": "linear"}, aero={"preset": "hummingbird"})
    assert feasibility_warnings(linear, params, 100.0) == [
        f"{linear.where}: aero: the linear plant has no aerodynamics (and the air's velocity does not act on it); "
        "fly the mujoco or nonlinear plant to feel them"]
    ground = hover_with(plant={"kind": "nonlinear"}, aero={"ground_effect": True})
    assert feasibility_warnings(ground, params, 100.0) == [
        f"{ground.where}: aero.ground_effect: the nonlinear plant has no ground, so no ground effect"]
    assert feasibility_warnings(hover_with(plant={"kind": "mujoco"}, aero={"ground_effect": True}), params,
                                100.0) == []
    assert feasibility_warnings(hover_with(plant={"kind": "nonlinear"}, aero={"preset": "hummingbird"}), params, 100.0) == []


def closed_loop_fastest(params, K: np.ndarray) -> float:
    """rad/s: the largest closed-loop pole magnitude of the hover model under u = -K x, by python-control."""
    model = hover_model(params)
    plant = control.ss(model.A, model.B, np.eye(model.A.shape[0]), np.zeros(model.B.shape))
    return float(np.abs(control.poles(control.feedback(plant, K))).max())


def test_a_continuous_design_sampled_too_slowly_is_said_with_the_rate_it_needs(params):
    """model3's gain: its fastest closed-loop mode (python-control) wants SAMPLES_PER_MODE samples per period; at
    80 % of that rate the warning gives the mode and the rate; at twice it, nothing; a discrete design, a
    controller without a gain or with a gain of another shape, nothing whatever the rate."""
    K = prepare_flight(hover_with(duration=0.1), "model3", "linear").controller.K
    fastest = closed_loop_fastest(params, K)
    needed = SAMPLES_PER_MODE * fastest / (2 * math.pi)
    slow = 0.8 * needed
    assert rate_warnings("model3", True, K, params, slow) == [
        f"model3 is a continuous design whose fastest closed-loop mode is {fastest:.3g} rad/s; at {slow:g} Hz it "
        f"is sampled too slowly to behave as designed (use at least {needed:.3g} Hz, or a discrete design such "
        "as model4)"]
    assert rate_warnings("model3", True, K, params, 2 * needed) == []
    assert rate_warnings("model4", False, K, params, slow) == []
    assert rate_warnings("mine", True, None, params, slow) == []
    assert rate_warnings("mine", True, K[:, :6], params, slow) == []
