"""quadsim: linear quadrotor controllers designed on the textbook hover model, flown on rigid-body physics.

The public API (``quadsim.api`` and the README's "Your controller"): ``fly``, ``compare``, ``Simulator``,
``Controller`` and what they take and return. Everything is imported on first use, so ``import quadsim`` is fast
and pulls in neither MuJoCo nor rerun, matplotlib or Dask.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.2.0"

_EXPORTS = {
    "fly": "quadsim.api",
    "compare": "quadsim.api",
    "Comparison": "quadsim.api",
    "Simulator": "quadsim.sim.simulator",
    "Scenario": "quadsim.scenario",
    "load_scenario": "quadsim.scenario",
    "Run": "quadsim.sim.run",
    "Status": "quadsim.sim.status",
    "Controller": "quadsim.controllers.base",
    "DesignContext": "quadsim.controllers.base",
    "ReferenceSamples": "quadsim.controllers.base",
    "UserError": "quadsim.errors",
    "ControllerError": "quadsim.errors",
    "FlightWarning": "quadsim.errors",
}
_MODULES = {"state": "quadsim.vehicle.state"}
"""Public modules under a short name: ``quadsim.state`` holds the state's indices (``quadsim.state.Z``, ...)."""

__all__ = [
    "Comparison", "Controller", "ControllerError", "DesignContext", "FlightWarning", "ReferenceSamples", "Run",
    "Scenario", "Simulator", "Status", "UserError", "__version__", "compare", "fly", "load_scenario", "state",
]

if TYPE_CHECKING:  # what the lazy attributes below hand out, for type checkers and IDEs
    from quadsim.api import Comparison, compare, fly
    from quadsim.controllers.base import Controller, DesignContext, ReferenceSamples
    from quadsim.errors import ControllerError, FlightWarning, UserError
    from quadsim.scenario import Scenario, load_scenario
    from quadsim.sim.run import Run
    from quadsim.sim.simulator import Simulator
    from quadsim.sim.status import Status
    from quadsim.vehicle import state


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
    elif name in _MODULES:
        value = importlib.import_module(_MODULES[name])
    else:
        raise AttributeError(f"module 'quadsim' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS) | set(_MODULES))
