"""A flight built with a ``BuildCache`` (what a sweep's and a comparison's flights share) is the flight built
without one, to the bit, for every built-in controller; each design is computed once per context, an edited
vehicle file is read again, and what is not a built-in design is never shared.

The independent reference is the flight built without the cache: the path every single ``quadsim run`` takes.
"""

from __future__ import annotations

import copy
import os
from types import SimpleNamespace

import numpy as np
import pytest
from helpers import fast_cases

from quadsim.controllers import registry
from quadsim.controllers.base import DesignContext
from quadsim.controllers.mpc import ConstrainedMPC, MPCOptions
from quadsim.scenario import load_scenario
from quadsim.sim.build_cache import BuildCache, VehicleFile
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.sim.world import resolve_model


def short(name: str, duration: float):
    sc = load_scenario(name)
    return sc.model_copy(update={"duration": duration})


def same_flight(a, b) -> None:
    for what in ("x", "u", "thrust", "y"):
        assert np.array_equal(getattr(a, what), getattr(b, what)), what
    assert (a.estimate is None) == (b.estimate is None)
    if a.estimate is not None:
        assert np.array_equal(a.estimate, b.estimate)
    assert a.status == b.status


@pytest.mark.parametrize("controller", fast_cases(registry.names(), "model3", "model5", "mpc"))
def test_every_built_in_flies_the_same_from_a_cached_design(controller):
    """figure8_fast makes the MPC's thrust and tilt rows bind and its solver run: a copied QP whose bound views
    came apart from the arrays DAQP reads would fly differently here."""
    sc = short("figure8_fast", 3.0)
    fresh = fly(prepare_flight(sc, controller=controller))
    cache = BuildCache()
    first = fly(prepare_flight(sc, controller=controller, cache=cache))
    second = fly(prepare_flight(sc, controller=controller, cache=cache, plant="mujoco"))
    third = fly(prepare_flight(sc, controller=controller, cache=cache))
    assert cache.designed == 1
    same_flight(fresh, first)
    same_flight(fresh, third)  # a copy of the design, after the original and another copy have flown
    assert second.samples == fresh.samples


@pytest.mark.parametrize("solver", fast_cases(["osqp", "qpsolvers:quadprog"], "qpsolvers:quadprog"))
def test_the_mpc_on_other_solvers_flies_the_same_from_a_copy(solver):
    sc = short("figure8_fast", 1.0)
    options = {"solver": solver, "explicit_unconstrained": False}
    fresh = fly(prepare_flight(sc, controller="mpc", options=options))
    cache = BuildCache()
    fly(prepare_flight(sc, controller="mpc", options=options, cache=cache))
    copied = fly(prepare_flight(sc, controller="mpc", options=options, cache=cache))
    assert cache.designed == 1
    same_flight(fresh, copied)


def test_a_copied_condensed_qp_writes_its_bounds_where_its_solver_reads_them(params):
    mpc = ConstrainedMPC(DesignContext(params=params, rate_hz=100.0, options=MPCOptions()))
    twin = copy.deepcopy(mpc)
    qp = twin.qp
    assert np.shares_memory(qp.upper, qp.bounds_upper) and np.shares_memory(qp.lb, qp.bounds_lower)
    assert not np.shares_memory(qp.upper, mpc.qp.bounds_upper)
    assert twin.backend._bu is qp.bounds_upper and twin.backend._bl is qp.bounds_lower
    qp.upper[0] = 7.5
    assert mpc.qp.upper[0] != 7.5


def test_each_flight_s_copy_is_its_own(params):
    """Two flights built from one cache share no state: the MPC's QP bounds, written at every update, are two
    buffers (a shallow copy would hand both flights the same QP)."""
    sc = short("figure8_fast", 0.2)
    cache = BuildCache()
    first, a, b = (prepare_flight(sc, controller="mpc", cache=cache).controller for _ in range(3))
    assert cache.designed == 1  # the first flight flies the design, the others copies of its prototype
    for one, other in ((a, b), (first, a)):
        assert one.qp is not other.qp and not np.shares_memory(one.qp.bounds_upper, other.qp.bounds_upper)
        assert one.kf is not other.kf


def test_a_design_is_made_once_per_context_and_options():
    sc = short("hover", 0.2)
    cache = BuildCache()
    a = prepare_flight(sc, controller="model3", cache=cache).controller
    b = prepare_flight(sc, controller="model3", cache=cache, plant="linear").controller
    assert cache.designed == 1 and a is not b
    assert np.array_equal(a.K, b.K)
    prepare_flight(sc, controller="model3", cache=cache, rate_hz=50.0)  # another rate: another design
    prepare_flight(sc, controller="model3", cache=cache, options={"max_position": 0.5})
    assert cache.designed == 3


def test_the_cache_keeps_its_most_recently_used_designs():
    cache = BuildCache(capacity=2)
    sc = short("hover", 0.2)
    for rate in (50.0, 100.0, 50.0, 125.0):  # 50 Hz used again after 100 Hz: 100 Hz is dropped for 125 Hz
        prepare_flight(sc, controller="model3", cache=cache, rate_hz=rate)
    assert cache.designed == 3
    prepare_flight(sc, controller="model3", cache=cache, rate_hz=50.0)
    assert cache.designed == 3
    prepare_flight(sc, controller="model3", cache=cache, rate_hz=100.0)
    assert cache.designed == 4


def test_only_built_in_designs_are_shared(params):
    """A plugin's or an import path's factory is called for every flight (it may count or open something)."""
    cache = BuildCache()
    ctx = DesignContext(params=params, rate_hz=100.0)
    made = []

    def build():
        made.append(object())
        return made[-1]

    for source in ("plugin somebody", "import path", "plugin somebody"):
        assert cache.design(SimpleNamespace(name="mine", source=source), ctx, build) is made[-1]
    assert len(made) == 3 and cache.designed == 0


def test_a_design_that_cannot_be_copied_is_made_each_time(params):
    class Uncopyable:
        def __deepcopy__(self, memo):
            raise TypeError("no")

    cache = BuildCache()
    ctx = DesignContext(params=params, rate_hz=100.0)
    entry = SimpleNamespace(name="model3", source="built-in")
    made = []

    def build():
        made.append(Uncopyable())
        return made[-1]

    first, second = cache.design(entry, ctx, build), cache.design(entry, ctx, build)
    assert first is made[0] and second is made[1] and cache.designed == 2


def test_an_edited_vehicle_file_is_read_again(tmp_path):
    path = tmp_path / "vehicle.xml"
    text = resolve_model("hummingbird").read_text()
    path.write_text(text)
    cache = BuildCache()
    reads = []

    def load(p):
        reads.append(p)
        return VehicleFile(params=None, floor_height=float(len(reads)))

    assert cache.vehicle(path, load).floor_height == 1.0
    assert cache.vehicle(path, load).floor_height == 1.0
    path.write_text(text + "\n")  # another size: another content
    assert cache.vehicle(path, load).floor_height == 2.0
    assert len(reads) == 2


def test_two_vehicle_files_alike_in_size_and_time_are_two_files(tmp_path):
    """The key is the file's path as well as its size and modification time."""
    first, second = tmp_path / "a.xml", tmp_path / "b.xml"
    first.write_text("<mujoco>1</mujoco>")
    second.write_text("<mujoco>2</mujoco>")
    os.utime(second, ns=(first.stat().st_atime_ns, first.stat().st_mtime_ns))
    cache = BuildCache()
    loaded = [cache.vehicle(p, lambda p: VehicleFile(params=None, floor_height=float(p.read_text()[8])))
              for p in (first, second)]
    assert [v.floor_height for v in loaded] == [1.0, 2.0]
