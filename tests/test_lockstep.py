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
        if isinstance(a, np.ndarray):
            assert b.dtype == a.dtype, field.name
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
    """Hover, then at update ``at`` a NaN command, an exception, three numbers, a write into its measurement, no
    thrust, or a command that flips the vehicle (``"spin"``: a yaw torque out of reach until ``at``, then hover);
    ``command = "thrusts"`` (``thrusts=True``) asks for the rotors' thrusts (``"up"``: 5 % more, ``"over"``: more
    than a rotor can give, ``"under"``: less than none) instead of a wrench."""

    def __init__(self, ctx, how: str, at: int, thrusts: bool = False):
        self.hover, self.how, self.at = ctx.params.hover_thrust, how, at
        self.command = "thrusts" if thrusts else "wrench"
        self.limit = ctx.params.thrust_max

    def reset(self, x0, reference):
        if self.how == "reset":
            raise RuntimeError("no reference for me")

    def update(self, j, t, y):
        thrusts = self.command == "thrusts"
        if j < self.at:
            lift = self.hover * (1.05 if self.how == "up" else 1.0)
            if self.how == "spin":
                return np.array([lift, 0.0, 0.0, 5.0])  # a yaw torque out of the rotors' reach: saturated

            if thrusts:
                return np.full(4, {"over": 1.5 * self.limit, "under": -0.1 * self.limit}.get(self.how, lift / 4))
            return np.array([lift, 0.0, 0.0, 0.0])
        if self.how == "nan":
            return np.full(4, np.nan)
        if self.how == "raise":
            raise RuntimeError("out of cheese")
        if self.how == "shape":
            return np.zeros(3)
        if self.how == "write":
            y[0] = 1.0  # the measurement is the loop's, read-only
        if self.how == "spin":
            return np.array([self.hover, 0.0, 0.0, 0.0])
        if self.how == "drop":
            return np.zeros(4)  # the rotors stopped: it falls
        if thrusts:
            return np.array([1.2, 1.0, 0.8, 1.0]) * self.hover / 4  # one rotor harder than its opposite: it tips
        return np.array([self.hover, 0.4, 0.3, 0.0])  # a roll and pitch torque held: the vehicle tips over


def outcomes_alone_and_batched(build):
    """``build()``'s flights (all of one batch) flown by ``fly_all`` and each alone again, compared: a Run with
    ``same_run``, an error by its type and text; returns the batch's outcomes."""
    assert len({flight_key(f) for f in build()}) == 1
    outcomes = fly_all(build())
    for flight, outcome in zip(build(), outcomes, strict=True):
        try:
            alone = fly(flight)
        except Exception as error:  # noqa: BLE001  (the outcome is whatever the flight raised alone)
            assert type(outcome) is type(error) and str(outcome) == str(error)
            continue
        same_run(alone, outcome)
    return outcomes


@pytest.mark.parametrize("plant", ["mujoco", "linear", pytest.param("nonlinear", marks=pytest.mark.extended)])
def test_flights_that_end_early_leave_the_batch_and_end_as_alone(plant):
    """In one batch: a non-finite command (diverged), a controller that raises (its error is the flight's
    outcome), one that returns three numbers (refused naming it), one that tips over (crashed), one flown out of
    its envelope (lost), one whose reset raises, a non-finite first command (refused), one that writes into its
    measurement (the error it meets alone), one that completes, one whose rotors stop (on MuJoCo it touches down too
    fast), and at the update at which the bad one is refused (the others' commands then mixed one by one) one that
    starts to tip over, one that turns non-finite and one that stops asking for a yaw out of reach; each ends as it does alone, the others flying on, on each plant (the ODE plants have no ground: tipping
    over is told by the tilt)."""
    base = load_scenario("hover").model_copy(update={"duration": 6.0})
    tight = base.model_copy(update={"limits": base.limits.model_copy(update={"max_position_error": 0.3})})
    high = base.with_overrides(initial={"position_offset": [0.0, 0.0, 3.0]},
                               limits={"max_position_error": 10.0})  # 3 m up: a fall at 7.7 m/s
    cases = [(base, ("nan", 150)), (base, ("raise", 200)), (base, ("shape", 220)), (base, ("tip", 100)),
             (tight, ("up", 10**6)), (base, ("reset", 0)), (base, ("tip", 10**6)), (base, ("nan", 0)),
             (base, ("write", 30)), (base, ("tip", 220)), (high, ("drop", 50)), (base, ("nan", 220)),
             (base, ("spin", 220))]

    def build():
        return [prepare_flight(sc, controller=lambda ctx, how=how, at=at: Misbehaves(ctx, how, at), plant=plant)
                for sc, (how, at) in cases]

    outcomes = outcomes_alone_and_batched(build)
    statuses = [getattr(o, "status", None) for o in outcomes]
    assert statuses[:10] == [Status.DIVERGED, None, None, Status.CRASHED, Status.LOST, None, Status.COMPLETED, None,
                             None, Status.CRASHED]
    if plant == "mujoco":
        assert statuses[10] is Status.CRASHED and "touched down at" in outcomes[10].reason
    assert "out of cheese" in str(outcomes[1]) and "shape (3,)" in str(outcomes[2])
    assert isinstance(outcomes[1], ControllerError) and isinstance(outcomes[2], ControllerError)
    assert isinstance(outcomes[5], RuntimeError) and "no reference" in str(outcomes[5])
    assert isinstance(outcomes[7], ControllerError) and "non-finite first command" in str(outcomes[7])
    assert "read-only" in str(outcomes[8])
    assert len(outcomes[6].t) == 600 and len(outcomes[0].t) == 150 and 100 < len(outcomes[3].t) < 600
    if plant != "mujoco":
        assert "tilted past 90 degrees" in outcomes[3].reason


def test_rotor_thrust_commands_in_a_batch_are_flown_as_alone():
    """A controller that commands the four rotor thrusts (``command = "thrusts"``), asked flight by flight in the
    batch: hovering, climbing, asking more than a rotor gives (clipped, saturated: it climbs out of its envelope),
    asking the rotors to pull down (clipped at none, saturated), tipping over, a non-finite
    command (diverged) and a first one (refused), three numbers (refused naming it); each as alone. Each flight's
    solve times are its controller's, within the batch's wall time."""
    base = load_scenario("hover").model_copy(update={"duration": 3.0})
    cases = [("up", 10**6), ("over", 10**6), ("tip", 60), ("nan", 90), ("nan", 0), ("shape", 40), ("hover", 10**6),
             ("under", 10**6)]

    def build():
        return [prepare_flight(base, controller=lambda ctx, how=how, at=at: Misbehaves(ctx, how, at, thrusts=True))
                for how, at in cases]

    outcomes = outcomes_alone_and_batched(build)
    statuses = [getattr(o, "status", None) for o in outcomes]
    assert statuses[:7] == [Status.COMPLETED, Status.LOST, Status.CRASHED, Status.DIVERGED, None, None,
                            Status.COMPLETED]
    assert outcomes[1].saturated[:-1].all() and not outcomes[0].saturated.any()  # the last row: the sample it was lost at
    assert outcomes[7].saturated.all() and np.all(outcomes[7].thrust == 0.0)  # clipped at none: it sits or falls
    assert "non-finite first command" in str(outcomes[4]) and "shape (3,)" in str(outcomes[5])
    wall = sum(o.wall_time_s for o in outcomes if isinstance(o, Run))  # the batch's, shared out
    for run in (o for o in outcomes if isinstance(o, Run)):
        assert np.all(np.isfinite(run.solve_time_s)) and np.all(run.solve_time_s >= 0.0)
        assert 0.0 < run.solve_time_s.sum() < wall


def test_a_state_run_away_in_a_batch_ends_diverged_and_a_lost_flight_keeps_its_estimate():
    """A flight started at 9999 m/s along x and y (the state's norm past quadsim's runaway bound) ends as
    diverged, not lost, as alone; a model 5 flight started outside its envelope ends lost with its filter's
    estimate of its last sample recorded, as alone."""
    hover = load_scenario("hover").model_copy(update={"duration": 2.0})
    runaway = hover.with_overrides(initial={"velocity": [9999.0, 9999.0, 0.0]})
    off = hover.with_overrides(initial={"position_offset": [0.5, 0.0, 0.0]}, limits={"max_position_error": 0.3})

    def build():
        return [prepare_flight(sc, controller="model5", plant="linear") for sc in (runaway, off, hover)]

    outcomes = outcomes_alone_and_batched(build)
    assert [o.status for o in outcomes] == [Status.DIVERGED, Status.LOST, Status.COMPLETED]
    assert np.isfinite(outcomes[1].estimate[-1]).all()


def test_the_batchs_mujoco_states_are_the_thesis_states_at_any_attitude():
    """MuJoCo's free-joint positions and velocities turned into the thesis's 12-state over a batch, at attitudes
    far from hover (random rotations, up to upside down): the angles are scipy's ZYX Euler angles of the quaternion
    (code we did not write), the Euler rates the thesis's Eq. 2.9 of the body rates (``quadsim.vehicle.state``,
    elementwise), cos(tilt) the rotation's z-z entry; at +-90 degrees of pitch a quaternion whose sine rounds past 1
    still gives +-pi/2; a row that is no longer finite gives a state that is not, without a warning."""
    import warnings

    from scipy.spatial.transform import Rotation

    from quadsim.batch.lockstep.plants import thesis_states
    from quadsim.vehicle import state as S

    rng = np.random.default_rng(3)
    rotations = Rotation.random(64, rng=rng)
    qpos = np.concatenate([rng.normal(size=(64, 3)), rotations.as_quat(scalar_first=True)], axis=1)
    qvel = rng.normal(size=(64, 6))
    out = np.empty((64, 12))
    up = thesis_states(qpos, qvel, out)
    euler = rotations.as_euler("ZYX")[:, ::-1]  # phi, theta, psi
    np.testing.assert_allclose(out[:, S.ATTITUDE], euler, atol=1e-9)
    np.testing.assert_allclose(up, rotations.as_matrix()[:, 2, 2], atol=1e-12)
    np.testing.assert_array_equal(out[:, S.POSITION], qpos[:, :3])
    np.testing.assert_array_equal(out[:, S.VELOCITY], qvel[:, :3])
    for b in range(64):
        np.testing.assert_allclose(out[b, S.RATE], S.body_rates_to_euler_rates(*euler[b, :2], *qvel[b, 3:]),
                                   rtol=1e-9, atol=1e-9)
    nose_up = np.array([0.7071067811863582, -1.4586030740225874e-10, 0.707106781186737, 1.1582286187856618e-10])
    qpos[:2, 3:] = nose_up, nose_up * [1.0, -1.0, -1.0, -1.0]  # pitched +-90 degrees: 2 (qw qy - qz qx) = +-(1 + eps)
    thesis_states(qpos, qvel, out)
    np.testing.assert_array_equal(out[:2, S.THETA], [np.pi / 2, -np.pi / 2])  # clipped to the arcsine's domain
    qpos[0, 3:] = np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        thesis_states(qpos, qvel, out)
    assert not np.isfinite(out[0]).all() and np.isfinite(out[1:]).all()


def test_a_flight_flown_alone_among_a_batch_reports_its_progress():
    """A flight the batch cannot take (noisy) is flown alone in its place, with the same progress callback: it is
    told how far that flight has come, to its last sample."""
    calls = []
    flight = prepare_flight(load_scenario("noisy").model_copy(update={"duration": 2.0}), controller="model3")
    fly_all([flight], progress=lambda done, total: calls.append((done, total)))
    assert calls and calls[-1][0] == calls[-1][1] == 200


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


def test_a_batch_of_one_is_the_flight_flown_alone_and_memory_bounds_the_batch():
    """``fly_batch`` of a single flight is that flight alone, on each plant; ``batch_limit`` is the batch size
    while the flights' arrays fit ``BATCH_MEMORY_BYTES`` (1 GiB at 1500 bytes a sample), fewer, as a whole number,
    for longer flights, and 1 for a flight too long for it alone."""
    from quadsim.batch.lockstep.groups import BATCH, batch_limit

    def flight(plant):
        return prepare_flight(load_scenario("hover").model_copy(update={"duration": 2.0}), "model3", plant)

    for plant in ("mujoco", "nonlinear", "linear"):
        (batched,) = fly_batch([flight(plant)])
        same_run(fly(flight(plant)), batched)
    assert batch_limit(1000) == BATCH and batch_limit(0) == BATCH
    assert batch_limit(60_000) == (1 << 30) // (1500 * 60_000) == 11
    assert batch_limit(10**7) == 1 and batch_limit(60_000, batch=4) == 4
    assert batch_limit(1, batch=10**6) == (1 << 30) // 1500  # a one-sample flight's arrays, once


def test_which_flights_fly_alone_and_why():
    """``batchable``'s phrase for each thing the batched loop does not fly, and ``fly_batch``'s refusal of such a
    flight or of flights of two keys, naming it."""
    from quadsim.sim.flight import build_flight
    from quadsim.sim.plan import FlightRequest, plan_open_loop

    hover = load_scenario("hover").model_copy(update={"duration": 1.0})
    cases = [
        (build_flight(plan_open_loop(FlightRequest(hover))), "it has no controller"),
        (prepare_flight(hover.with_overrides(plant={"motor_model": "speed"}), "model3", "nonlinear"),
         "its nonlinear plant steps its own rotors (rotor speeds or aerodynamics)"),
        (prepare_flight(load_scenario("noisy"), "model3"),
         "its sensors are noisy, late, slow or partial, or it has an estimator"),
        (prepare_flight(hover.with_overrides(sensors={"imu": {}}), "model3"), "it has an IMU"),
        (prepare_flight(hover.with_overrides(battery={"capacity": 2.0, "cells": 3, "resistance": 0.01}), "model3"), "it has rotor faults or a battery"),
        (prepare_flight(hover.with_overrides(controller={"delay": 0.01}), "model3"), "its controller has a latency"),
    ]
    for flight, why in cases:
        assert batchable(flight) == why
    plain = prepare_flight(hover, "model3")
    with pytest.raises(ValueError, match=r"^fly_batch flies flights of one flight_key, each batchable: it has an IMU$"):
        fly_batch([plain, cases[3][0]])
    with pytest.raises(ValueError, match=r"^fly_batch flies flights of one flight_key, each batchable: they differ in "
                                         r"plant, sample or physics step, mixer or length$"):
        fly_batch([plain, prepare_flight(hover, "model3", "linear")])


def test_fly_all_batches_each_key_apart_in_parts_of_the_batch_size_and_flies_the_rest_alone(monkeypatch):
    """The flights of each flight_key flown together in parts of at most ``batch`` (a part of one flown alone), the
    rest alone, every outcome in its flight's place, the progress callback handed to each batch and each flight
    alone; ``batch=1`` flies every flight alone."""
    import quadsim.batch.lockstep.groups as G

    batches, alone = [], []
    real_batch, real_alone = G.fly_batch, G._alone

    def spy_batch(flights, threads, progress):
        batches.append(([f.scenario.name for f in flights], progress))
        return real_batch(flights, threads, progress)

    def spy_alone(flight, progress):
        alone.append((flight.scenario.name, progress))
        return real_alone(flight, progress)

    monkeypatch.setattr(G, "fly_batch", spy_batch)
    monkeypatch.setattr(G, "_alone", spy_alone)
    cache = BuildCache()

    def flight(name, plant="mujoco"):
        return prepare_flight(load_scenario(name).model_copy(update={"duration": 1.0, "name": f"{name}-{plant}"}),
                              "model3", plant, cache=cache)

    def progress(done, total):
        return None

    names = [("hover", "mujoco"), ("hover", "linear"), ("step", "mujoco"), ("noisy", "mujoco"), ("hover", "mujoco"),
             ("step", "mujoco"), ("hover", "linear"), ("hover", "mujoco")]
    outcomes = G.fly_all([flight(*n) for n in names], progress=progress, batch=2)
    assert [o.scenario for o in outcomes] == [flight(*n).scenario.title for n in names]
    assert [b[0] for b in batches] == [["hover-mujoco", "step-mujoco"], ["hover-mujoco", "step-mujoco"],
                                       ["hover-linear", "hover-linear"]]  # MuJoCo's five in parts of 2, 2 and 1
    assert [a[0] for a in alone] == ["noisy-mujoco", "hover-mujoco"]
    assert all(p is progress for _, p in batches) and all(p is progress for _, p in alone)
    batches.clear(), alone.clear()
    G.fly_all([flight(*n) for n in names[:3]], batch=1)
    assert batches == [] and [a[0] for a in alone] == ["hover-mujoco", "hover-linear", "step-mujoco"]  # in order
    alone.clear()
    (outcome,) = G.fly_all([flight("hover", "linear")], batch=2)  # the only flight of its key
    assert batches == [] and [a[0] for a in alone] == ["hover-linear"] and outcome.status is Status.COMPLETED


def test_the_affine_laws_of_a_batch_are_asked_together_and_the_others_alone(monkeypatch):
    """The flights of one affine design are updated as one batched law (``AffineBatch``, one product for all of
    them at each update), never one by one; a user's controller among them is asked alone, at each of its
    updates."""
    from quadsim.controllers.affine import AffineBatch, AffineLaw

    rows, one_by_one, theirs = [], [], []
    batched_update, law_update = AffineBatch.update, AffineLaw.update

    def spy_batched(self, j, r, y):
        rows.append(len(r))
        return batched_update(self, j, r, y)

    def spy_law(self, j, t, y):
        one_by_one.append(j)
        return law_update(self, j, t, y)

    class Theirs(Controller):
        def __init__(self, ctx):
            self.hover = ctx.params.hover_thrust

        def update(self, j, t, y):
            theirs.append(j)
            return np.array([self.hover, 0.0, 0.0, 0.0])

    monkeypatch.setattr(AffineBatch, "update", spy_batched)
    monkeypatch.setattr(AffineLaw, "update", spy_law)  # still the base's update: the batch takes it
    hover = load_scenario("hover").model_copy(update={"duration": 1.0})
    flights = [prepare_flight(hover, c, "linear") for c in ("model3", Theirs, "model3", "model3")]
    assert all(o.status is Status.COMPLETED for o in fly_batch(flights))
    assert rows == [3] * 100 and one_by_one == [] and theirs == list(range(100))


def test_a_built_in_controllers_exception_in_a_batch_keeps_its_type_as_alone(monkeypatch):
    """A built-in design that raises is a bug of ours: its exception is the flight's outcome as it is, type and
    traceback, where a user's is reported as a ControllerError naming it (``quadsim.sim.loop._asker``)."""
    from quadsim.controllers.mpc import ConstrainedMPC

    update = ConstrainedMPC.update

    def breaks(self, j, t, y):
        if j == 3:
            raise ZeroDivisionError("a bug of ours")
        return update(self, j, t, y)

    monkeypatch.setattr(ConstrainedMPC, "update", breaks)
    hover = load_scenario("hover").model_copy(update={"duration": 0.5})
    outcomes = fly_all([prepare_flight(hover, c, "linear") for c in ("mpc", "model3")])
    assert type(outcomes[0]) is ZeroDivisionError and str(outcomes[0]) == "a bug of ours"
    assert outcomes[1].status is Status.COMPLETED


def test_a_batch_runs_blas_on_one_thread_beside_its_own():
    """While a batch flies, BLAS is held to one thread (the batch's threads are MuJoCo's: on two cores, BLAS's own
    would contend with them), as a controller asked in it sees; after it, BLAS has its threads back. BLAS is given
    two threads first (an in-process sweep earlier in this process leaves it at one for good); a BLAS library
    built single-threaded keeps one."""
    from threadpoolctl import threadpool_info, threadpool_limits

    def blas_threads():
        return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]

    seen = []

    class Looks(Controller):
        def __init__(self, ctx):
            self.hover = ctx.params.hover_thrust

        def update(self, j, t, y):
            if j == 0:
                seen.append(blas_threads())
            return np.array([self.hover, 0.0, 0.0, 0.0])

    hover = load_scenario("hover").model_copy(update={"duration": 0.2})
    with threadpool_limits(limits=2, user_api="blas"):
        before = blas_threads()
        fly_batch([prepare_flight(hover, Looks, "linear") for _ in range(2)])
        after = blas_threads()
    assert max(before) == 2 and after == before  # a BLAS built single-threaded stays at one
    assert seen and all(threads == [1] * len(before) for threads in seen)


@pytest.mark.parametrize("motor_tau", [0.0, 0.03], ids=["no lag", "rotor lag"])
def test_ended_ode_flights_gone_non_finite_are_stepped_on_without_a_warning(motor_tau):
    """Every flight of an ODE batch is stepped, those ended too (``NonlinearBatch``): one whose body rates have
    grown past a square's range (1e300 rad/s, at 90 degrees of pitch) and one whose attitude is infinite raise no
    floating-point warning as they are stepped and read, and the flight still flying steps as its plant alone."""
    import warnings

    from quadsim.batch.lockstep.plants import NonlinearBatch
    from quadsim.vehicle import state as S

    hover = load_scenario("hover").with_overrides(plant={"motor_tau": motor_tau})
    plants = [prepare_flight(hover, "model3", "nonlinear").plant for _ in range(4)]
    thrust = np.full(4, plants[0].params.hover_rotor_thrust)
    x0 = np.zeros(12)
    x0[S.XDOT], x0[S.PHIDOT] = 0.5, 0.2
    for p in plants:
        p.reset(x0, thrust)
    batch = NonlinearBatch(plants[:3])
    batch.s[9:, 1], batch.s[7, 1] = 1e300, np.pi / 2  # body rates p, q, r; pitch
    batch.s[6:9, 2] = np.inf  # roll, pitch, yaw
    command = (thrust * [1.1, 1.0, 0.9, 1.0])[None, :]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert batch.advance(np.array([0]), command, 5) == {}
        out = np.empty((3, 12))
        batch.read(out)
    plants[3].advance(command[0], 5)
    alone = np.empty(12)
    plants[3].read_into(memoryview(alone).cast("B"), 0)
    np.testing.assert_allclose(out[0], alone, rtol=0.0, atol=1e-12)
    assert not np.isfinite(out[1:]).all(axis=1).any()  # the ended ones are no longer finite, as set


@pytest.mark.parametrize("plant", ["mujoco", "linear"])
def test_each_flights_gusts_are_felt_in_a_batch_as_alone(plant):
    """A gust from the second sample on, one that comes and goes mid-flight, and no gust, in one batch: each flight
    feels its own wind from its first sample, as alone."""
    base = load_scenario("hover").model_copy(update={"duration": 1.5})
    gusts = [[{"t": 0.01, "duration": 0.5, "force": [0.3, 0.0, 0.0]}],
             [{"t": 0.5, "duration": 0.2, "force": [0.0, -0.4, 0.1]}], []]

    def build():
        return [prepare_flight(base.with_overrides(wind={"gusts": g}), "model3", plant) for g in gusts]

    outcomes = outcomes_alone_and_batched(build)
    assert all(o.status is Status.COMPLETED for o in outcomes)
    assert outcomes[0].x[60, 0] > outcomes[2].x[60, 0] + 1e-4 and outcomes[1].x[90, 2] < -1e-4  # pushed


def test_a_batch_whose_flights_all_end_early_ends_there_each_as_alone():
    """Every flight of a batch tipped over at the same sample, or every controller raising at the same update:
    the batch ends with its last flight, each ending as alone. And the state's own gate at the first sample: a
    flight started upside down crashes at once, one whose reference is 10 km from the origin ends diverged (its
    state's norm at ``RUNAWAY`` or past it, inside its envelope: 1e4 m along x is exactly the bound), one 170 m away
    flies."""
    base = load_scenario("hover").model_copy(update={"duration": 2.0})
    upside_down = base.with_overrides(initial={"attitude_offset": [2.5, 0.0, 0.0]})

    def far(x, y, z):
        return base.with_overrides(reference={"waypoints": [{"t": 0.0, "x": x, "y": y, "z": z, "psi": 0.0}]})

    for cases in ([(base, "tip", 60)] * 2, [(base, "raise", 40)] * 2,
                  [(upside_down, "hover", 10**6), (far(6000.0, 6000.0, 6000.0), "hover", 10**6),
                   (far(100.0, 100.0, 100.0), "hover", 10**6), (far(1.0e4, 0.0, 0.0), "hover", 10**6),
                   (base, "hover", 10**6)]):
        outcomes = outcomes_alone_and_batched(lambda cases=cases: [
            prepare_flight(sc, controller=lambda ctx, how=how, at=at: Misbehaves(ctx, how, at), plant="linear")
            for sc, how, at in cases])
        if cases[0][1] == "tip":
            assert all(o.status is Status.CRASHED for o in outcomes)
        elif cases[0][1] == "raise":
            assert all(isinstance(o, ControllerError) for o in outcomes)
        else:
            assert [o.status for o in outcomes] == [Status.CRASHED, Status.DIVERGED, Status.COMPLETED,
                                                    Status.DIVERGED, Status.COMPLETED]
            assert len(outcomes[0].t) == 1 and len(outcomes[1].t) == len(outcomes[3].t) == 0


@pytest.mark.parametrize("duration", [0.5, 1.5])
def test_a_batch_reports_its_progress_as_a_flight_alone(duration):
    """The progress callback of a batch is called at the samples at which one of its flights alone would call it
    (every sample of a flight under 100 samples, every 1 % of a longer one, and at the end)."""
    def recorded(flights, how):
        calls = []
        how(flights, lambda done, total: calls.append((done, total)))
        return calls

    hover = load_scenario("hover").model_copy(update={"duration": duration})
    alone = recorded(prepare_flight(hover, "model3", "linear"), lambda f, p: fly(f, Hooks(progress=p)))
    batched = recorded([prepare_flight(hover, "model3", "linear") for _ in range(2)],
                       lambda fs, p: fly_batch(fs, progress=p))
    n = round(duration * 100)
    assert batched == alone and alone[-1] == (n, n) and len(alone) >= min(n, 100)

    def tips():
        return prepare_flight(hover, lambda ctx: Misbehaves(ctx, "tip", 20), "linear")

    alone = recorded(tips(), lambda f, p: fly(f, Hooks(progress=p)))  # ends early: the last call says where
    assert recorded([tips(), tips()], lambda fs, p: fly_batch(fs, progress=p)) == alone and alone[-1][0] < n


def test_a_batchs_flights_share_out_its_wall_time_and_their_laws_time():
    """Each flight of a batch reports its share of the batch's wall time, together no more than the call took;
    a batched law's update time is shared among its flights, each update's share finite and non-negative, all of
    them together within the batch's wall time."""
    import time

    hover = load_scenario("hover").model_copy(update={"duration": 1.0})
    flights = [prepare_flight(hover, "model3", "linear") for _ in range(16)]
    start = time.perf_counter()
    outcomes = fly_batch(flights)
    took = time.perf_counter() - start
    shares = [o.wall_time_s for o in outcomes]
    assert 0.0 < sum(shares) <= took and len(set(shares)) == 1
    solve = np.array([o.solve_time_s for o in outcomes])  # (flight, update), s
    assert np.all(np.isfinite(solve)) and np.all(solve >= 0.0) and 0.0 < solve.sum() < sum(shares)


def test_a_batched_law_gone_non_finite_mid_flight_ends_its_flights_diverged_as_alone(monkeypatch):
    """A batched affine law whose wrenches turn non-finite at update 5 (its updates spoiled here, batched and alone
    alike) ends its flights as diverged at that time, as alone."""
    from quadsim.controllers.affine import AffineBatch, AffineLaw

    batched_update, law_update = AffineBatch.update, AffineLaw.update
    monkeypatch.setattr(AffineBatch, "update", lambda self, j, rows, y: batched_update(self, j, rows, y) * (
        np.nan if j == 5 else 1.0))
    monkeypatch.setattr(AffineLaw, "update", lambda self, j, t, y: law_update(self, j, t, y) * (
        np.nan if j == 5 else 1.0))
    hover = load_scenario("hover").model_copy(update={"duration": 1.0})
    outcomes = outcomes_alone_and_batched(lambda: [prepare_flight(hover, "model3", "linear") for _ in range(2)])
    assert all(o.status is Status.DIVERGED and len(o.t) == 5 for o in outcomes)


def test_a_batched_laws_refused_first_command_ends_that_flight_alone():
    """A batched affine design whose first command is not finite (here model 3's gain spoiled after its build:
    a user's ``AffineLaw`` with a failed design is the same law to the batch) ends its own flight with the
    refusal it raises alone; the batch flies on (the refusal once escaped ``fly_all`` and ended the whole
    batch)."""
    hover = load_scenario("hover").model_copy(update={"duration": 1.0})

    def build():
        flights = [prepare_flight(hover, "model3", "linear") for _ in range(3)]
        flights[1].controller.K_tracking[0, 0] = np.nan
        return flights

    outcomes = outcomes_alone_and_batched(build)
    assert isinstance(outcomes[1], ControllerError) and "non-finite first command" in str(outcomes[1])
    assert outcomes[0].status is outcomes[2].status is Status.COMPLETED


def test_laws_of_two_rates_in_a_batch_are_each_asked_at_their_own_updates():
    """Model 4 (the thesis's DLQR, 10 Hz) and model 3 (100 Hz) in one batch, each batched law with its flights:
    at a sample where one is not due the other is still asked, as alone."""
    off = load_scenario("hover").model_copy(update={"duration": 1.0}).with_overrides(
        initial={"position_offset": [0.3, -0.2, 0.1]})  # every command differs from the last
    outcomes = outcomes_alone_and_batched(lambda: [prepare_flight(off, c, "linear")
                                                   for c in ("model4", "model3", "model4", "model3")])
    assert all(o.status is Status.COMPLETED for o in outcomes)
    assert not np.array_equal(outcomes[1].u[1], outcomes[1].u[2])  # model 3 asked at every sample


def test_ode_flights_with_and_without_a_rotor_lag_fly_in_batches_of_their_own():
    """On the ODE, a rotor lag and none are two batch keys: ``fly_all`` flies each kind in its own batch, every
    flight as alone (one batch would step them all with the first flight's rotors)."""
    off = load_scenario("hover").model_copy(update={"duration": 1.0}).with_overrides(
        initial={"position_offset": [0.3, 0.0, -0.2]})

    def build():
        return [prepare_flight(off.with_overrides(plant={"motor_tau": tau}), "model3", "nonlinear")
                for tau in (0.0, 0.03, 0.0, 0.03)]

    assert len({flight_key(f) for f in build()}) == 2
    for flight, outcome in zip(build(), fly_all(build()), strict=True):
        same_run(fly(flight), outcome)
