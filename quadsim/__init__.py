"""quadsim: linear quadrotor controllers designed on the textbook hover model, flown on rigid-body physics.

The public API (``quadsim.api`` and the README's "Your controller"): ``fly``, ``compare``, ``Simulator``,
``Controller`` and what they take and return. Everything is imported on first use, so ``import quadsim`` is fast
and pulls in neither MuJoCo nor rerun, matplotlib or Dask.
"""

from __future__ import annotations

import importlib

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
}
__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'quadsim' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
