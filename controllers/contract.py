"""A controller as a flight calls it: any object with ``update(j, t, y)``, its optional parts read once.

The contract (``quadsim.controllers.base``) lets a controller be any object with ``update``; a ``Controller``
subclass has every other part by default. ``Contract`` reads those parts when the flight is built, so that the
loop, the batch, the pre-flight checks and the exported folder call one typed interface and no one else asks an
object what it has. What changes while the controller flies (its ``estimate``, its ``fallbacks``) is read live
from the controller itself.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadsim.controllers.base import Controller, LinearLaw, ReferenceSamples
from quadsim.vehicle import state as S


@dataclass(frozen=True, eq=False)
class Contract:
    """What a flight uses of its controller.

    Attributes:
        controller: the controller object itself.
        update: its ``update(j, t, y)``.
        reset: its ``reset(x0, reference)``, or None if it has none.
        as_thrusts: whether its commands are the four rotor thrusts (``command = "thrusts"``) rather than a wrench.
        preview: the reference rows beyond the current one it reads, as it says (checked when the flight is built).
        measures: the sensor channels it reads.
        counts_fallbacks: whether it keeps a ``fallbacks`` count of its own (on the instance or on a class of its
            own, not only the base class's 0): only then is it read after every update.
        gain: its (4, 12) gain ``K`` if it has one (the rate warning reads its closed loop), else None.
    """

    controller: Any
    update: Callable[[int, float, np.ndarray], Any]
    reset: Callable[[np.ndarray, ReferenceSamples], None] | None
    as_thrusts: bool
    preview: Any
    measures: tuple[str, ...]
    counts_fallbacks: bool
    gain: np.ndarray | None
    _stats: Callable[[], Mapping[str, float]] | None
    _linear_law: Callable[[], LinearLaw | None] | None

    @classmethod
    def of(cls, controller: Any) -> Contract:
        """The contract of a controller object (a ``Controller``, or any object with ``update``)."""
        K = getattr(controller, "K", None)
        return cls(controller=controller, update=controller.update, reset=getattr(controller, "reset", None),
                   as_thrusts=getattr(controller, "command", "wrench") == "thrusts",
                   preview=getattr(controller, "preview", 0), measures=tuple(getattr(controller, "measures",
                                                                                     S.ALL_CHANNELS)),
                   counts_fallbacks=_counts_fallbacks(controller),
                   gain=K if isinstance(K, np.ndarray) else None, _stats=getattr(controller, "stats", None),
                   _linear_law=getattr(controller, "linear_law", None))

    def estimate(self) -> Any:
        """The controller's latest state estimate (its ``estimate``), or None if it keeps none."""
        return getattr(self.controller, "estimate", None)

    def stats(self) -> dict[str, float]:
        """Its counters for metrics.json (its ``stats()``; none if it has no such method)."""
        return dict(self._stats()) if self._stats is not None else {}

    def linear_law(self) -> LinearLaw | None:
        """Its small-signal law about hover (``Controller.linear_law``), or None when it does not say."""
        return self._linear_law() if self._linear_law is not None else None


def _counts_fallbacks(controller: object) -> bool:
    if "fallbacks" in getattr(controller, "__dict__", {}):
        return True
    return any("fallbacks" in vars(k) for k in type(controller).__mro__ if k not in (Controller, object))
