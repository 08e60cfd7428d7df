"""Checks made before take-off on what was built: a controller that reads a sensor the scenario does not provide is
refused; settings that are legal but physically doubtful (too little thrust, a continuous design sampled too
slowly, an option that does not act on the chosen plant) are said, and the flight still flies."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from quadsim.controllers import registry
from quadsim.errors import UserError
from quadsim.scenario import Scenario
from quadsim.vehicle import state as S
from quadsim.vehicle.params import VehicleParams

SAMPLES_PER_MODE = 5.0
"""A continuous design sampled at fewer than this many times its fastest closed-loop mode gets a warning."""


def check_sensors(scenario: Scenario, name: str, reads: Sequence[str],
                  provided: Sequence[str] | None = None) -> None:
    """Refuse (UserError, naming the scenario's ``sensors.channels``) a controller that reads a sensor channel the
    scenario does not provide; ``provided``: the channels the flight's estimator fills whatever the sensors (an
    EKF: all four), None for those the sensors provide."""
    missing = [c for c in reads if c not in (provided or scenario.sensors.channels)]
    if missing:
        where = scenario.where
        estimators = " and ".join(e.name for e in registry.BUILT_IN if e.measures is None)
        raise UserError(f"{where}: sensors.channels: {name} reads {', '.join(missing)}, which the sensors do not "
                        f"provide (they provide {', '.join(scenario.sensors.channels)}); {estimators} estimate "
                        f"what is not measured")


def rate_warnings(name: str, continuous: bool, K: np.ndarray | None, params: VehicleParams,
                  rate_hz: float) -> list[str]:
    """A continuous design run too slowly for its own closed loop (its gain K, (4, 12), if it has one) is said before
    the flight (it still flies)."""
    if not continuous or K is None or K.shape != (S.NU, S.NX):
        return []
    from quadsim.vehicle.linear import hover_model

    model = hover_model(params)
    fastest = float(np.abs(np.linalg.eigvals(model.A - model.B @ K)).max())  # rad/s
    needed = SAMPLES_PER_MODE * fastest / (2.0 * math.pi)
    if rate_hz >= needed:
        return []
    return [f"{name} is a continuous design whose fastest closed-loop mode is {fastest:.3g} rad/s; at "
            f"{rate_hz:g} Hz it is sampled too slowly to behave as designed (use at least {needed:.3g} Hz, or a "
            f"discrete design such as model4)"]


def degree_like_angles(scenario: Scenario) -> list[str]:
    """Angles that read like degrees: a whole number beyond a turn for a heading or a rotation (``psi = 90``), beyond
    2 rad for a tilt (``phi = 10``). quadsim's angles are radians; the flight flies the number as given."""
    found: list[tuple[str, float, float]] = []  # (key, value, the limit it passes)
    for i, w in enumerate(scenario.reference.waypoints):
        for axis, limit in (("phi", 2.0), ("theta", 2.0), ("psi", 2.0 * math.pi)):
            value = getattr(w, axis)
            if value is not None:
                found.append((f"reference.waypoints[{i}].{axis}", value, limit))
    eight = scenario.reference.figure_eight
    if eight is not None:
        found.append(("reference.figure_eight.rotation", eight.rotation, 2.0 * math.pi))
    for axis, value in zip(("phi", "theta", "psi"), scenario.initial.attitude_offset):
        found.append((f"initial.attitude_offset ({axis})", value, 2.0 if axis != "psi" else 2.0 * math.pi))
    return [f"{scenario.where}: {key} = {value:g} reads like degrees; angles are in radians, so it flies {value:g} "
            f"rad ({math.degrees(value):.0f} degrees; {value:g} degrees would be {math.radians(value):.4g} rad)"
            for key, value, limit in found if abs(value) > limit and float(value).is_integer()]


def feasibility_warnings(scenario: Scenario, params: VehicleParams, rate_hz: float) -> list[str]:
    """Legal but physically doubtful settings, said before the flight (the flight still runs)."""
    p = scenario.plant
    out = degree_like_angles(scenario)
    available = 4 * params.thrust_max * p.thrust_scale
    needed = params.hover_thrust * p.mass_scale
    if available <= needed:
        out.append(f"the rotors deliver at most {available:.3g} N but hovering needs {needed:.3g} N "
                   f"(thrust_scale {p.thrust_scale:g}, mass_scale {p.mass_scale:g}): the vehicle cannot fly")
    elif available < 1.3 * needed:
        out.append(f"thrust margin is only {available / needed:.2f}x the hover thrust: expect saturation")
    if p.integrator != "euler" and p.kind != "mujoco":
        where = scenario.where
        how = "integrates with RK4 at plant.physics_dt" if p.kind == "nonlinear" else "is stepped exactly (ZOH)"
        out.append(f"{where}: plant.integrator = {p.integrator!r} is MuJoCo's integrator and applies to the mujoco "
                   f"plant only; the {p.kind} plant {how}")
    up, down = p.motor_taus
    if up != down and p.kind == "linear":
        out.append(f"{scenario.where}: plant.motor_tau_up, motor_tau_down: the linear plant's rotors lag with one "
                   f"time constant, their mean ({0.5 * (up + down):g} s); fly the mujoco or nonlinear plant for "
                   f"the two")
    if scenario.aero is not None and p.kind == "linear":
        where = scenario.where
        out.append(f"{where}: aero: the linear plant has no aerodynamics (and the air's velocity does not act on "
                   f"it); fly the mujoco or nonlinear plant to feel them")
    elif scenario.aero is not None and scenario.aero.ground_effect and p.kind != "mujoco":
        where = scenario.where
        out.append(f"{where}: aero.ground_effect: the {p.kind} plant has no ground, so no ground effect")
    return out
