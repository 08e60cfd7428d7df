"""Flights flown in lockstep batches (``quadsim.batch.lockstep``) are the flights flown alone.

The independent source is the single-flight loop (``quadsim.sim.loop``) with each flight's own plant object: every
flight of a batch is flown again alone and its Run compared, array by array, rows to 1e-12 relative (the batch
differs only in the order in which matrix products sum and in numpy's elementwise sine for the math module's).
MuJoCo's batch is MuJoCo's own: bit-identical to ``mj_step`` on each flight's compiled model at any thread count.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from quadsim.batch.lockstep.groups import fly_all
from quadsim.batch.lockstep.loop import batchable, flight_key, fly_batch
from quadsim.batch.sweep.plan import sample_points, sample_scenario
from quadsim.batch.sweep.spec import load_sweep
from quadsim.controllers.base import Controller
from quadsim.errors import ControllerError
from quadsim.resources import scenarios_dir
from quadsim.scenario import load_scenario
from quadsim.sim.build_cache import BuildCache
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import Hooks, fly
from quadsim.sim.run import Run
from quadsim.sim.status import Status

TIMING = {"wall_time_s", "solve_time_s", "files"}
"""Run fields that are times of this machine (a batched flight's are its share of the batch's), not results."""


def same_run(alone: Run, batched: Run, rel: float = 1e-12) -> None:
    """Every result of two Runs equal: names, status and reason exactly, arrays to ``rel`` of their size."""
    assert (batched.status, batched.reason, len(batched.t)) == (alone.status, alone.reason, len(alone.t))
    for field in dataclasses.fields(Run):
        if field.name in TIMING:
            continue
        a, b = getattr(alone, field.name), getattr(batched, field.name)
        if isinstance(a, np.ndarray) and a.dtype.kind == "f":
            assert b.shape == a.shape, field.name
            scale = max(1.0, float(np.max(np.abs(a)))) if a.size else 1.0
            assert np.allclose(a, b, rtol=0.0, atol=rel * scale, equal_nan=True), field.name
        elif isinstance(a, np.ndarray):
            assert np.array_equal(a, b), field.name
        elif field.name == "imu":
            assert a is None and b is None
        else:
            assert a == b, field.name


def sweep_flights(name: str, samples: int, controllers=None, plant: str | None = None, cache=None):
    """The first ``samples`` samples' flights of a shipped sweep, as ``quadsim sweep`` builds them."""
    sweep = load_sweep(scenarios_dir() / "sweeps" / f"{name}.toml")
    cache = cache or BuildCache()
    points = sample_points(sweep.spec)[:samples]
    return [prepare_flight(sample_scenario(sweep, p, i), controller=c, plant=plant, cache=cache)
            for c in controllers or sweep.spec.controllers for i, p in enumerate(points)]


def alone_and_batched(build, threads: int = 1):
    """``build()``'s flights flown alone and flown by ``fly_all`` (a second build: a flight is flown once)."""
    alone = [fly(f) for f in build()]
    return alone, fly_all(build(), threads=threads)


@pytest.mark.parametrize("threads", [pytest.param(1, marks=pytest.mark.extended), 2])
def test_a_shipped_sweeps_first_flights_are_the_flights_flown_alone(threads):
    """The mass sweep's first two samples, every controller (the thesis's laws batched as one product, model 5
    and the MPC asked flight by flight within the batch), on MuJoCo at one and two native threads."""
    cache = BuildCache()
    alone, batched = alone_and_batched(lambda: sweep_flights("mass", 2, cache=cache), threads)
    assert all(r.status is Status.COMPLETED for r in alone)
    for a, b in zip(alone, batched, strict=True):
        same_run(a, b)


@pytest.mark.extended
@pytest.mark.parametrize("name", ["mass", "wind"])
def test_every_flight_of_every_shipped_sweep_is_the_flight_flown_alone(name):
    """Every flight of the shipped sweeps (their wind changing the batch's forces per flight), as ``quadsim sweep``
    flies them, the batch on two threads (one thread: the first flights' test)."""
    cache = BuildCache()
    alone, batched = alone_and_batched(lambda: sweep_flights(name, 10**6, cache=cache), 2)
    for a, b in zip(alone, batched, strict=True):
        same_run(a, b)


@pytest.mark.parametrize("plant", [pytest.param("nonlinear", marks=pytest.mark.extended), "linear"])
def test_the_ode_plants_in_a_batch_are_the_plants_flown_alone(plant):
    """The ODE's Runge-Kutta step over arrays, and the linear model's stacked transitions, with wind."""
    cache = BuildCache()
    alone, batched = alone_and_batched(lambda: sweep_flights("wind", 3, ["model3", "model6"], plant, cache))
    for a, b in zip(alone, batched, strict=True):
        same_run(a, b)


def test_a_rotor_lag_on_the_ode_is_solved_as_alone(tmp_path):
    """The nonlinear plant's closed-form thrust lag (a flight of its own batch: the lag's key), mass mismatched."""
    base = load_scenario("payload").model_copy(update={"duration": 10.0})

    def build():
        return [prepare_flight(base.model_copy(update={"plant": base.plant.model_copy(update={
            "mass_scale": m, "motor_tau": 0.03})}), controller="model4", plant="nonlinear") for m in (0.9, 1.3)]

    alone, batched = alone_and_batched(build)
    assert len({flight_key(f) for f in build()}) == 1
    for a, b in zip(alone, batched, strict=True):
        same_run(a, b)


class Misbehaves(Controller):
    """Hover thrust, then at update ``at`` a NaN wrench, an exception, or a command that flips the vehicle."""

    def __init__(self, ctx, how: str, at: int):
        self.hover, self.how, self.at = ctx.params.hover_thrust, how, at

    def reset(self, x0, reference):
        if self.how == "reset":
            raise RuntimeError("no reference for me")

    def update(self, j, t, y):
        if j < self.at:
            return np.array([self.hover * (1.05 if self.how == "up" else 1.0), 0.0, 0.0, 0.0])
        if self.how == "nan":
            return np.array([np.nan, 0.0, 0.0, 0.0])
        if self.how == "raise":
            raise RuntimeError("out of cheese")
        if self.how == "shape":
            return np.zeros(3)
        return np.array([self.hover, 0.4, 0.0, 0.0])  # a roll torque held: the vehicle tips over


def test_flights_that_end_early_leave_the_batch_and_end_as_alone():
    """In one batch: a non-finite command (diverged), a controller that raises (its error is the flight's
    outcome), one that returns three numbers (refused naming it), one that tips over (crashed), one flown out of
    its envelope (lost), one whose reset raises, and one that completes; each ends as it does alone, the others
    flying on."""
    base = load_scenario("hover").model_copy(update={"duration": 6.0})
    tight = base.model_copy(update={"limits": base.limits.model_copy(update={"max_position_error": 0.3})})
    cases = [(base, ("nan", 150)), (base, ("raise", 200)), (base, ("shape", 220)), (base, ("tip", 100)),
             (tight, ("up", 10**6)), (base, ("reset", 0)), (base, ("tip", 10**6))]

    def build():
        return [prepare_flight(sc, controller=lambda ctx, how=how, at=at: Misbehaves(ctx, how, at))
                for sc, (how, at) in cases]

    assert len({flight_key(f) for f in build()}) == 1
    outcomes = fly_all(build())
    for flight, outcome in zip(build(), outcomes, strict=True):
        try:
            alone = fly(flight)
        except Exception as error:  # noqa: BLE001  (the outcome is whatever the flight raised alone)
            assert type(outcome) is type(error) and str(outcome) == str(error)
            continue
        same_run(alone, outcome)
    statuses = [getattr(o, "status", None) for o in outcomes]
    assert statuses == [Status.DIVERGED, None, None, Status.CRASHED, Status.LOST, None, Status.COMPLETED]
    assert "out of cheese" in str(outcomes[1]) and "shape (3,)" in str(outcomes[2])
    assert isinstance(outcomes[1], ControllerError) and isinstance(outcomes[2], ControllerError)
    assert isinstance(outcomes[5], RuntimeError) and "no reference" in str(outcomes[5])
    assert len(outcomes[6].t) == 600 and len(outcomes[0].t) == 150 and 100 < len(outcomes[3].t) < 600


def test_an_interrupt_ends_every_flight_in_the_air_at_the_same_sample_as_alone():
    """A KeyboardInterrupt from the progress callback ends every flight of the batch as interrupted, each with
    the rows it would have flown alone with the same callback."""
    def stop_at(rows):
        def progress(done, total):
            if done >= rows:
                raise KeyboardInterrupt
        return progress

    cache = BuildCache()
    alone = [fly(f, Hooks(progress=stop_at(900))) for f in sweep_flights("mass", 2, ["model3"], cache=cache)]
    batched = fly_batch(sweep_flights("mass", 2, ["model3"], cache=cache), progress=stop_at(900))
    for a, b in zip(alone, batched, strict=True):
        assert a.status is Status.INTERRUPTED and len(a.t) == 900
        same_run(a, b)


def test_what_the_batch_cannot_fly_flies_alone_and_says_why():
    """A noisy or estimated flight, one with rotor faults, or on an airframe of ours is not batched
    (``batchable`` says why); ``fly_all`` flies it alone, in its place among the others."""
    cache = BuildCache()
    noisy = prepare_flight(load_scenario("noisy"), controller="model3", cache=cache)
    assert "noisy" in batchable(noisy)
    aero = prepare_flight(load_scenario("windy"), controller="model3", cache=cache)
    assert batchable(aero) is not None
    plain = prepare_flight(load_scenario("hover"), controller="model3", cache=cache)
    assert batchable(plain) is None
    with pytest.raises(ValueError, match="noisy"):
        fly_batch([plain, noisy])
    outcomes = fly_all([prepare_flight(load_scenario(s), controller="model3", cache=cache)
                        for s in ("hover", "noisy", "hover")])
    assert [o.scenario for o in outcomes] == [load_scenario(s).title for s in ("hover", "noisy", "hover")]
    same_run(fly(prepare_flight(load_scenario("noisy"), controller="model3", cache=cache)), outcomes[1])


def test_an_unstable_mujoco_step_in_a_batch_ends_that_flight_as_diverged(tmp_path):
    """MuJoCo answers a non-finite velocity by resetting the simulation's data and stepping on (its warning
    counters are not exposed by the batch): the batch tells it by the simulation's clock and ends that flight with
    the plant's own reason, as ``MujocoPlant.advance`` does alone; the other flies on. The vehicle's body sits 1 m
    up in this file, so that the reset state touches nothing (no contact to trip the check by chance)."""
    from quadsim.batch.lockstep.plants import MujocoBatch
    from quadsim.resources import models_dir
    from quadsim.sim.plant import MujocoPlant

    text = (models_dir() / "hummingbird.xml").read_text()
    path = tmp_path / "raised.xml"
    path.write_text(text.replace('<body name="quad" childclass="quad">', '<body name="quad" childclass="quad" '
                                 'pos="0 0 1">'))
    plants = [MujocoPlant(path), MujocoPlant(path)]
    x0 = np.zeros(12)
    x0[4] = 3.0  # z, m
    hover = np.full(4, plants[0].params.hover_rotor_thrust)
    for p in plants:
        p.reset(x0, hover)
    batch = MujocoBatch(plants, threads=1)
    rows = np.arange(2)
    assert batch.advance(rows, np.stack([hover, hover]), 5) == {}
    batch._qvel[1, 0] = np.nan
    faults = batch.advance(rows, np.stack([hover, hover]), 5)
    assert list(faults) == [1] and faults[1].status is Status.DIVERGED and "MuJoCo reported" in faults[1].reason
    assert batch.advance(np.array([0]), hover[None, :], 5) == {}
