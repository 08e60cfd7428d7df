"""What flights built one after another in one process share, built once: a vehicle file's parameters and floor,
and a built-in controller's design.

A sweep's samples and a comparison's plants mostly fly the same vehicle file and controllers designed from the
same nominal vehicle, rate, noise and options; designing them again for every flight (Riccati equations, the
MPC's condensed QP) cost more than the rest of the flight's preparation together. A ``BuildCache`` handed to
``quadsim.sim.flight.build_flight`` keeps each result under a key made of everything it was computed from, and
hands out a deep copy of a design made before the copy's first update, so that each flight starts from the
state a fresh design has: a flight built with a cache is the flight built without one, to the bit
(``tests/test_build_cache.py``).

Only the built-in controllers' designs are shared: a plugin's or an import path's factory may do what a copy
would not repeat (count its instances, open a file), so it is called for every flight as before. A design whose
context or result cannot be copied (pickled, deep-copied) is made anew each time. The cache keeps the
``capacity`` most recently used designs, so a sweep over a controller's options holds a bounded number of them.
"""

from __future__ import annotations

import copy
import os
import pickle
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from quadsim.controllers.base import Controller, DesignContext
from quadsim.controllers.registry import ControllerEntry
from quadsim.vehicle.params import VehicleParams


@dataclass(frozen=True)
class VehicleFile:
    """What a flight takes from a vehicle file: its parameters and the world z of its floor (m)."""

    params: VehicleParams
    floor_height: float


class BuildCache:
    """Vehicle files and built-in designs, each built once per key (see the module's docstring)."""

    def __init__(self, capacity: int = 32):
        self.capacity = capacity
        self._vehicles: dict[tuple, VehicleFile] = {}
        self._designs: OrderedDict[bytes, Controller] = OrderedDict()
        self.designed = 0
        """How many designs were computed (the rest of the requests were copies)."""

    def vehicle(self, path: Path, load: Callable[[Path], VehicleFile]) -> VehicleFile:
        """``load(path)``, once per file and content: the key is the path, its size and its modification time, so
        a file edited between two flights is read again."""
        stat = os.stat(path)
        key = (str(Path(path).resolve()), stat.st_size, stat.st_mtime_ns)
        if key not in self._vehicles:
            self._vehicles[key] = load(path)
        return self._vehicles[key]

    def design(self, entry: ControllerEntry, ctx: DesignContext, build: Callable[[], Controller]) -> Controller:
        """A controller as ``build()`` makes it for ``entry`` on ``ctx``: for a built-in entry, a deep copy of the
        one design made for that context; else ``build()`` itself."""
        if entry.source != "built-in":
            return build()
        try:
            key = pickle.dumps((entry.name, ctx))
        except Exception:  # an option that cannot be pickled: no key, no sharing
            return build()
        prototype = self._designs.get(key)
        if prototype is None:
            controller = build()
            self.designed += 1
            try:
                prototype = copy.deepcopy(controller)
            except Exception:  # a design holding what cannot be copied: made anew each time
                return controller
            self._designs[key] = prototype
            while len(self._designs) > self.capacity:
                self._designs.popitem(last=False)
            return controller
        self._designs.move_to_end(key)
        return copy.deepcopy(prototype)
