"""Shared fixtures: the shipped vehicle, its compiled world and its parameters."""

from __future__ import annotations

import pytest

from quadsim.sim.world import build_world, resolve_model
from quadsim.vehicle.params import VehicleParams


@pytest.fixture(scope="session")
def vehicle_path():
    return resolve_model("quadrotor_plus")


@pytest.fixture(scope="session")
def world(vehicle_path):
    return build_world(vehicle_path)


@pytest.fixture(scope="session")
def params(world):
    return VehicleParams.from_model(world)
