"""The controllers quadsim can fly, by name: the only place a string picks a controller class.

Each entry names its factory, its options model (validated from the scenario's ``[controller]`` table and the
command line), its default update rate and a one-line summary for ``quadsim controllers``.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ValidationError

from quadsim.controllers import cascade, kalman, lqr, mpc, rhc
from quadsim.controllers.base import Controller, DesignContext
from quadsim.controllers.design import DesignOptions
from quadsim.errors import DesignError, UserError
from quadsim.validation import describe_error


@dataclass(frozen=True)
class ControllerEntry:
    """A registered controller.

    Attributes:
        name: the name used on the command line and in scenarios.
        factory: builds the controller from a DesignContext whose ``options`` is an instance of ``options``.
        options: pydantic model of the controller's options (unknown keys are refused).
        default_rate_hz: update rate when neither the scenario nor the command line sets one.
        summary: one line for listings.
        aliases: other accepted names.
        continuous: designed in continuous time (its rate must be fast against its closed-loop modes).
    """

    name: str
    factory: Callable[[DesignContext], Controller]
    options: type[BaseModel]
    default_rate_hz: float
    summary: str
    aliases: tuple[str, ...] = ()
    continuous: bool = False


THESIS_TS_HZ = 10.0
"""The thesis's sample period for its discrete models, Ts = 0.1 s."""

REGISTRY: tuple[ControllerEntry, ...] = (
    ControllerEntry("model1", cascade.make_model1, DesignOptions, 100.0,
                    "thesis model 1: continuous LQR on x-y, z and attitude, cascaded", ("cascade-3",), True),
    ControllerEntry("model2", cascade.make_model2, DesignOptions, 100.0,
                    "thesis model 2: continuous LQR on translation and rotation, cascaded", ("cascade-2",), True),
    ControllerEntry("model3", lqr.make_model3, DesignOptions, 100.0,
                    "thesis model 3: continuous LQR on all twelve states", ("lqr", "full-lqr"), True),
    ControllerEntry("model4", lqr.make_model4, DesignOptions, THESIS_TS_HZ,
                    "thesis model 4: discrete LQR on the ZOH model at the control period", ("dlqr",)),
    ControllerEntry("model5", kalman.make_model5, kalman.KalmanOptions, THESIS_TS_HZ,
                    "thesis model 5: discrete LQR on a steady-state Kalman filter's estimate", ("lqg", "dlqr-kalman")),
    ControllerEntry("model6", rhc.make_model6, rhc.RHCOptions, THESIS_TS_HZ,
                    "thesis model 6: receding-horizon Riccati recursion with reference preview", ("rhc",)),
    ControllerEntry("mpc", mpc.make_mpc, mpc.MPCOptions, 100.0,
                    "constrained, offset-free MPC on the rotor thrusts (DAQP by default)", ("constrained-mpc",)),
)


def names() -> list[str]:
    return [e.name for e in REGISTRY]


def lookup(name: str) -> ControllerEntry:
    """The entry for a name or alias; ``UserError`` with a suggestion for an unknown one."""
    for entry in REGISTRY:
        if name == entry.name or name in entry.aliases:
            return entry
    known = names() + [a for e in REGISTRY for a in e.aliases]
    hint = difflib.get_close_matches(name, known, n=1)
    suggestion = f" (did you mean {hint[0]!r}?)" if hint else ""
    raise UserError(f"unknown controller {name!r}{suggestion}; available: {', '.join(names())}")


def parse_options(entry: ControllerEntry, options: Mapping[str, Any], where: str, prefix: str) -> BaseModel:
    """Validate a controller's options; errors name ``where`` (the file, or --option) and ``prefix`` + the key."""
    try:
        return entry.options.model_validate(dict(options))
    except ValidationError as exc:
        raise UserError(f"{where}: {prefix}{describe_error(exc, entry.options)}") from None


def build(name: str, ctx: DesignContext, where: str = "controller") -> Controller:
    """Design a controller; a design that cannot be computed is a ``UserError`` saying why."""
    entry = lookup(name)
    try:
        return entry.factory(ctx)
    except DesignError as exc:
        raise UserError(f"{where}: controller {entry.name}: design failed: {exc}") from None
