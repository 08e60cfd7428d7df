"""Shared fixtures (the shipped vehicle, its compiled world and its parameters), and which tests are slow.

The session fails if it leaves a process running (``tests/leftovers.py``).

``pytest -m "not slow"`` is the fast subset (under a minute on two cores): the tests that start quadsim as a
command (a subprocess), start a pool, install packages, fly sweeps or many long flights, compile exports, put RotorPy
in the loop, or draw hundreds of random cases (the hypothesis fuzzers, the turbulence's statistics) are marked
``slow``, by module (``SLOW_MODULES``) or one by one (``@pytest.mark.slow``). Those left out of the fast subset for
their time alone, in this process, are marked ``extended`` instead (which makes them ``slow`` too; a matrix's cases
beyond its representatives, ``helpers.fast_cases``): the mutation runs keep them (``tools/mutation.py``).
"""

from __future__ import annotations

import leftovers
import pytest

from quadsim.sim.world import build_world, resolve_model
from quadsim.vehicle.params import VehicleParams

SLOW_MODULES = {"test_cli_run.py", "test_hostile.py", "test_packaging.py", "test_parallel.py", "test_plugins.py",
                "test_reliability.py", "test_sweep.py", "test_cli_linearize.py", "test_record.py"}
"""Test modules whose every test runs quadsim as a command or flies many flights."""
SLOW_FOLDERS = {"export"}
"""Test folders whose every test does (tests/export: each compiles C)."""


def pytest_configure(config):
    leftovers.start(config)


@pytest.hookimpl(wrapper=True)
def pytest_sessionfinish(session, exitstatus):
    """After every other plugin's end of session (under xdist: after its workers have been shut down)."""
    result = yield
    leftovers.finish(session)
    return result


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.name in SLOW_MODULES or item.path.parent.name in SLOW_FOLDERS or item.get_closest_marker("extended"):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def vehicle_path():
    return resolve_model("hummingbird")


@pytest.fixture(scope="session")
def world(vehicle_path):
    return build_world(vehicle_path)


@pytest.fixture(scope="session")
def params(world):
    return VehicleParams.from_model(world)
