"""A controller's contract read once (``quadsim.controllers.contract``): what a flight uses of any controller object.

The independent source is the contract as ``quadsim.controllers.base`` states it: only ``update`` is required; the
other parts have the base class's defaults, and a flight reads what the object has.
"""

from __future__ import annotations

import numpy as np

from quadsim.controllers.base import Controller, LinearLaw
from quadsim.controllers.contract import Contract
from quadsim.vehicle import state as S


class OnlyUpdate:
    def update(self, j, t, y):
        return np.zeros(4)


class Full(Controller):
    command = "thrusts"
    preview = 3
    measures = ("position", "attitude")
    continuous = True

    def __init__(self):
        self.K = np.ones((4, 12))
        self.fallbacks = 0
        self.estimate = np.arange(12.0)

    def update(self, j, t, y):
        return np.ones(4)

    def stats(self):
        return {"mine": 2.0}

    def linear_law(self):
        return LinearLaw.static(-self.K)


def test_an_object_with_only_update_gets_the_bases_defaults():
    c = Contract.of(OnlyUpdate())
    assert c.reset is None and not c.as_thrusts and c.preview == 0 and c.measures == S.ALL_CHANNELS
    assert not c.counts_fallbacks and c.gain is None and c.stats() == {} and c.linear_law() is None
    assert c.estimate() is None
    assert np.array_equal(c.update(0, 0.0, np.zeros(12)), np.zeros(4))


def test_a_controllers_own_parts_are_read():
    controller = Full()
    c = Contract.of(controller)
    assert c.as_thrusts and c.preview == 3 and c.measures == ("position", "attitude")
    assert c.counts_fallbacks and c.gain is controller.K and c.stats() == {"mine": 2.0}
    assert c.reset is not None and c.controller is controller
    law = c.linear_law()
    assert law is not None and np.array_equal(law.D, -controller.K)
    controller.estimate = np.full(12, 7.0)  # read live, not when the contract was made
    assert np.array_equal(c.estimate(), np.full(12, 7.0))


def test_fallbacks_are_counted_only_when_the_controller_keeps_its_own():
    """The base class's 0 is not a count; one on the instance, or on a class of the controller's own, is."""
    class OwnClass(Controller):
        fallbacks = 0

        def update(self, j, t, y):
            return np.zeros(4)

    class Plain(Controller):
        def update(self, j, t, y):
            return np.zeros(4)

    assert Contract.of(OwnClass()).counts_fallbacks
    assert not Contract.of(Plain()).counts_fallbacks
    plain = Plain()
    plain.fallbacks = 1
    assert Contract.of(plain).counts_fallbacks


def test_a_gain_that_is_not_an_array_is_no_gain():
    class Named(OnlyUpdate):
        K = "not a matrix"

    assert Contract.of(Named()).gain is None


def test_a_controller_without_an_instance_dict_is_read_too():
    """An object with ``__slots__`` (no ``__dict__``) is as much a controller: it keeps no fallbacks count."""
    class Slotted:
        __slots__ = ("gain",)

        def __init__(self):
            self.gain = 1.0

        def update(self, j, t, y):
            return np.zeros(4)

    c = Contract.of(Slotted())
    assert not c.counts_fallbacks and c.reset is None and not c.as_thrusts
