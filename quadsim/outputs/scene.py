"""What a recording of a scenario draws before any flight: the vehicle, the floor and the reference."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadsim.errors import UserError, VehicleModelError
from quadsim.scenario import Scenario
from quadsim.sim.plan import SAMPLE_DT_TARGET
from quadsim.sim.reference import build_reference
from quadsim.sim.world import build_world, ground_height, resolve_model
from quadsim.vehicle.params import VehicleParams


@dataclass(frozen=True, eq=False)
class Scene:
    """What a recording of a scenario draws before any flight: the vehicle, the floor and the reference.

    Attributes:
        params: the nominal vehicle; floor_height: m; t: (K,) s; x_ref: (K, 12); referenced: the named axes.
    """

    params: VehicleParams
    floor_height: float
    t: np.ndarray
    x_ref: np.ndarray
    referenced: tuple[str, ...]


def scene(scenario: Scenario) -> Scene:
    """The scene of a scenario, its reference sampled every ``SAMPLE_DT_TARGET`` s over the flight."""
    where = scenario.where
    try:
        world = build_world(resolve_model(scenario.vehicle.model, scenario.base_dir))
        params = VehicleParams.from_model(world)
    except (FileNotFoundError, VehicleModelError, ValueError) as exc:
        raise UserError(f"{where}: vehicle.model: {exc}") from None
    n = max(1, math.ceil(scenario.duration / SAMPLE_DT_TARGET - 1e-9))
    try:
        trajectory = build_reference(scenario.reference, params).sample(SAMPLE_DT_TARGET, n)
    except ValueError as exc:
        raise UserError(f"{where}: reference: {exc}") from None
    return Scene(params, ground_height(world), trajectory.t, trajectory.x, trajectory.referenced)
