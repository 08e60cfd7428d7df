"""The closed loop of many flights at once: ``quadsim.sim.loop.flight_loop``'s sample, over a batch.

Flights that share a plant layout, sample and physics steps, mixer and length (``flight_key``; each keeps its own
control rate) fly in lockstep: every sample reads all their states in one operation, checks them as the single
loop does (``quadsim.sim.endings``), updates the affine laws of models 1-4 and 6 as one product
(``quadsim.controllers.affine.AffineBatch``; any other controller, the MPC's and a user's, is called once per
flight per update), allocates the wrenches through the mixer as one operation (a request out of the rotors'
reach is saturated flight by flight), and steps all the plants together (``quadsim.batch.lockstep.plants``). A
flight that ends leaves the batch; the others fly on. Each flight's Run is what it would be flown alone, to the
order in which matrix products sum (tested: rows to 1e-12), except its wall and solve times, which are its share
of the batch's.

Which flights (``batchable``): exact, complete sensing handed on as read (the default ``measured`` estimator), no
IMU, no rotor faults or battery, no controller latency, and a plant the batch steps (any of the three without an
airframe of ours: no rotor speeds, no aerodynamics). Any other flight flies alone
(``quadsim.batch.lockstep.groups``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any, cast

import numpy as np

from quadsim.batch.lockstep.plants import batch_key, make_batch_plant
from quadsim.controllers.affine import AffineBatch, AffineLaw
from quadsim.controllers.contract import Contract
from quadsim.errors import ControllerError
from quadsim.estimators.measured import Measured
from quadsim.sim.endings import (
    COMPLETED,
    RUNAWAY,
    RUNAWAY_CHECK_EVERY,
    Ending,
    diverged,
    interrupted,
    non_finite_command,
    plant_fault,
    tipped_over,
)
from quadsim.sim.flight import Flight
from quadsim.sim.loop import _asker, _Buffers, _changes, _checked
from quadsim.sim.run import Run
from quadsim.sim.status import Status
from quadsim.vehicle import state as S
from quadsim.vehicle.mixer import byte_view

Outcome = Run | BaseException
"""A flight's result in a batch: its Run, or the exception it raised flown alone (a user controller's
``ControllerError``, say)."""


def batchable(flight: Flight) -> str | None:
    """None if the batched loop flies this flight, else why it flies alone (a phrase)."""
    sensing = flight.sensing
    if flight.controller is None:
        return "it has no controller"
    if batch_key(flight.plant) is None:
        return f"its {flight.plant.kind} plant steps its own rotors (rotor speeds or aerodynamics)"
    if not (sensing.exact and type(flight.estimator) is Measured and len(sensing.schedules) == len(S.CHANNELS)):
        return "its sensors are noisy, late, slow or partial, or it has an estimator"
    if sensing.imu is not None:
        return "it has an IMU"
    if flight.supply is not None:
        return "it has rotor faults or a battery"
    if flight.delay:
        return "its controller has a latency"
    return None


def flight_key(flight: Flight) -> tuple:
    """What the flights of one batch share (their plants' ``batch_key``, sample and physics steps, mixer and
    length); their controllers and control rates may differ."""
    return (batch_key(flight.plant), flight.physics_steps, flight.sample_dt, flight.mixer,
            flight.n_samples)


def fly_batch(flights: Sequence[Flight], threads: int = 1,
              progress: Callable[[int, int], None] | None = None) -> list[Outcome]:
    """Fly prepared flights that share a ``flight_key`` (each ``batchable``) in lockstep; their outcomes in order.

    Args:
        threads: native threads stepping the physics (MuJoCo's batch; 1: this thread only). The linear algebra
            runs on one BLAS thread, as a single flight's does.
        progress: called as ``progress(samples_done, samples_total)`` about every 1% of the flights' length;
            a KeyboardInterrupt from it (or anywhere) ends every flight still flying as interrupted.
    """
    from threadpoolctl import threadpool_limits

    keys = {flight_key(f) for f in flights}
    why = [batchable(f) for f in flights]
    if len(keys) != 1 or any(why):
        raise ValueError("fly_batch flies flights of one flight_key, each batchable: "
                         + next((w for w in why if w), "they differ in plant, sample or physics step, mixer or length"))
    with threadpool_limits(limits=1, user_api="blas"):
        return _Lockstep(list(flights), threads).fly(progress)


class _Lockstep:
    """One batch's loop state: the batch arrays (sample, flight, ...) and who is still flying."""

    def __init__(self, flights: list[Flight], threads: int):
        f0 = flights[0]
        self.flights, B = flights, len(flights)
        self.contracts = [cast(Contract, f.contract) for f in flights]  # every batchable flight has a controller
        self.n, self.steps, self.dt = f0.n_samples, f0.physics_steps, f0.sample_dt
        self.every = [f.updates_every for f in flights]  # samples per control update, each flight's own
        self.mixer = f0.mixer
        n, n_updates = self.n, -(-f0.n_samples // min(self.every))
        hover = [np.full(4, f.params.hover_rotor_thrust) for f in flights]
        self.buffers = [_Buffers(f, measurement_is_state=True) for f in flights]
        self.estimates: list[np.ndarray | None] = []
        self.endings: list[Ending | None] = [None] * B
        self.errors: list[BaseException | None] = [None] * B
        self.flying = np.ones(B, dtype=bool)
        for i, (f, h, b) in enumerate(zip(flights, hover, self.buffers)):
            f.plant.reset(f.x0, h)
            f.sensing.start()
            f.estimator.reset(f.x0.copy())
            reset = self.contracts[i].reset
            try:
                if reset is not None:
                    reset(f.x0.copy(), f.reference_samples())
            except Exception as error:  # flown alone, the flight would have raised it before its first sample
                self._end(i, None, error)
            self.estimates.append(b.record_estimates(self.contracts[i]))
        self.plant = make_batch_plant([f.plant for f in flights], threads)
        self.X = np.empty((n, B, S.NX))
        self.U = np.empty((n, B, S.NU))
        self.TH = np.empty((n, B, 4))
        self.saturated = np.zeros((n_updates, B), dtype=bool)
        self.solve = np.zeros((n_updates, B))
        self.fallbacks = np.zeros((n_updates, B), dtype=np.int64)
        self.thrusts = np.stack(hover)  # held since the last update, (B, 4)
        self.u = np.stack([[f.params.hover_thrust, 0.0, 0.0, 0.0] for f in flights])
        kinds: dict[tuple, list[int]] = {}  # the flights of each batched law, by what its laws share and rate
        for i, f in enumerate(flights):
            shared = AffineBatch.shared(f.controller) if self.flying[i] else None
            if shared is not None:
                kinds.setdefault((shared, f.updates_every), []).append(i)
        self.laws = [AffineBatch([cast(AffineLaw, flights[i].controller) for i in members])
                     for members in kinds.values()]
        self.law_every = [every for _, every in kinds]
        self.law_of = np.full(B, -1)  # each flight's batched law, or -1 if it is asked alone
        self.in_law = np.zeros(B, dtype=np.int64)  # and its row in that law
        for g, members in enumerate(kinds.values()):
            self.law_of[members], self.in_law[members] = g, np.arange(len(members))
        self.askers = [_asker(c, f.controller_name or "the caller", f.controller_source == "built-in")
                       for c, f in zip(self.contracts, flights)]
        self.wind_changes = [_changes(f.wind) for f in flights]
        self.rows = np.zeros(B, dtype=np.int64)
        self._regroup()

    def _regroup(self) -> None:
        """The index arrays of the flights still flying: all, those of each batched law (their rows in it and
        their flights), those asked alone."""
        self.active = active = np.flatnonzero(self.flying)
        law_of = self.law_of[active]
        self.batched = [(self.in_law[active[law_of == g]], active[law_of == g]) for g in range(len(self.laws))]
        self.alone = active[law_of < 0].tolist()
        self.estimating = [(i, E) for i in active.tolist() if (E := self.estimates[i]) is not None]  # recorded

    def _end(self, i: int, ending: Ending | None, error: BaseException | None = None) -> None:
        self.endings[i], self.errors[i] = ending, error
        self.flying[i] = False

    def fly(self, progress: Callable[[int, int], None] | None) -> list[Outcome]:
        n, dt, steps = self.n, self.dt, self.steps
        X, U, TH, plant = self.X, self.U, self.TH, self.plant
        wind = np.stack([f.wind for f in self.flights], axis=1)  # (n, B, 3): every flight has a sample at least
        changes = set().union(*self.wind_changes)
        plant.set_wind(np.arange(len(self.flights)), wind[0])
        limit2 = RUNAWAY**2
        progress_every = max(1, n // 100)
        start = time.perf_counter()
        k = 0
        try:
            for k in range(n):
                if not len(self.active):
                    break
                x = X[k]
                up = plant.read(x)
                active = self.active
                with np.errstate(invalid="ignore"):
                    trip = ~(up[active] > 0.0)
                    if k % RUNAWAY_CHECK_EVERY == 0:
                        xa = x[active]
                        trip |= ~(np.einsum("bi,bi->b", xa, xa) < limit2)
                        trip |= np.array([self.flights[i].envelope.left(k, x[i]) for i in active.tolist()])
                if trip.any():
                    for i in active[trip].tolist():
                        self._gate(i, k, float(up[i]))
                    self._regroup()
                    if not len(self.active):
                        break
                if k in changes:
                    rows = np.array([i for i in self.active.tolist() if k in self.wind_changes[i]])
                    if len(rows):
                        plant.set_wind(rows, wind[k, rows])
                self._update(k)
                U[k] = self.u
                TH[k] = self.thrusts
                active = self.active
                for i, E in self.estimating:
                    E[k] = self.contracts[i].controller.estimate
                self.rows[active] = k + 1
                faults = plant.advance(active, self.thrusts[active], steps)
                if faults:
                    for i, fault in faults.items():
                        self._end(i, plant_fault(fault, (k + 1) * dt))
                    self._regroup()
                if progress is not None and (k + 1) % progress_every == 0:
                    progress(k + 1, n)
        except KeyboardInterrupt:
            for i in self.active.tolist():
                self._end(i, interrupted(int(self.rows[i]) * dt))
            self._regroup()
        if progress is not None:
            try:
                progress(min(k + 1, n), n)
            except KeyboardInterrupt:  # the flights are over either way
                pass
        return self._outcomes(time.perf_counter() - start)

    def _gate(self, i: int, k: int, up: float) -> None:
        """Flight i's state tripped the gate at sample k: it ends, keeping this sample as it was held unless the
        state is no longer finite (``quadsim.sim.loop.flight_loop``)."""
        f, x, t = self.flights[i], self.X[k, i], k * self.dt
        ending = diverged(up, x, t) or tipped_over(up, t) or f.envelope.lost(k, x, t)
        assert ending is not None  # the gate trips for one of the three
        if ending.status is not Status.DIVERGED:
            self.U[k, i], self.TH[k, i] = self.u[i], self.thrusts[i]
            E = self.estimates[i]
            if E is not None:
                E[k] = self.contracts[i].controller.estimate
            self.rows[i] = k + 1
        self._end(i, ending)

    def _update(self, k: int) -> None:
        """Sample k's control updates: the command of every flight whose update it is (flight i's update
        k // every_i when k is a multiple of every_i), mixed into the thrusts held until its next."""
        x, t = self.X[k], k * self.dt
        clock = time.perf_counter_ns
        for law, every, (rows, flights) in zip(self.laws, self.law_every, self.batched):
            if k % every or not len(rows):
                continue
            j = k // every
            asked = clock()
            W = law.update(j, rows, x[flights])
            if j == 0:
                W, flights = self._first_commands(W, flights)
            self._mix(W, flights, j, k)
            self.solve[j, flights] = (clock() - asked) * 1e-9 / len(rows)
        if self.alone:
            self._ask_alone(k, x, t)
        if len(self.active) != int(self.flying.sum()):
            self._regroup()

    def _first_commands(self, W: np.ndarray, flights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A batched law's first wrenches W (len(flights), 4) checked as alone (``_checked``): a flight whose first
        command is refused ends with that ControllerError as its outcome, the others fly on; the wrenches and
        flights kept."""
        for w, i in enumerate(flights.tolist()):
            try:
                _checked(W[w], 0, self.flights[i].controller_name, False)
            except ControllerError as error:  # alone, the flight raises it: its outcome (groups.fly_all)
                self._end(i, None, error)
        keep = self.flying[flights]
        return W[keep], flights[keep]

    def _ask_alone(self, k: int, x: np.ndarray, t: float) -> None:
        """Sample k's updates of the flights whose controllers are asked one by one (states x, time t s)."""
        clock = time.perf_counter_ns
        seen = x.view()
        seen.flags.writeable = False
        asked_alone: dict[int, tuple[list[int], list[Any]]] = {}  # by update index: the flights asked alone whose
        for i in self.alone:  # command is a wrench, and their commands
            every = self.every[i]
            if k % every:
                continue
            j = k // every
            f, contract = self.flights[i], self.contracts[i]
            asked = clock()
            try:
                command = self.askers[i](j, t, seen[i])
                self.solve[j, i] = (clock() - asked) * 1e-9
                as_thrusts = contract.as_thrusts
                if j == 0:
                    command = _checked(command, j, f.controller_name, as_thrusts)
                if contract.counts_fallbacks:
                    self.fallbacks[j, i] = contract.controller.fallbacks
                if as_thrusts:
                    self._clip(_checked(command, j, f.controller_name, True), i, j, k)
                else:
                    flights_j, commands = asked_alone.setdefault(j, ([], []))
                    flights_j.append(i)
                    commands.append(command)
            except Exception as error:  # flown alone, it would have raised this (a sweep's "error" row)
                self._end(i, None, error)
        for j, (flights_j, commands) in asked_alone.items():
            try:
                W = np.array(commands, dtype=float)
                mixed_together = W.shape == (len(commands), 4)
            except (TypeError, ValueError):
                mixed_together = False
            if mixed_together:
                self._mix(W, np.array(flights_j), j, k)
                continue
            for i, command in zip(flights_j, commands):  # a command that is not 4 numbers: checked alone, so
                try:  # that its refusal names its controller
                    wrench = _checked(command, j, self.flights[i].controller_name, False)
                except ControllerError as error:
                    self._end(i, None, error)
                    continue
                self._mix(wrench[None, :], np.array([i]), j, k)

    def _mix(self, W: np.ndarray, flights: np.ndarray, j: int, k: int) -> None:
        """Allocate the wrenches W (len(flights), 4) of update j at sample k into the flights' held thrusts; a
        flight whose wrench is not finite ends."""
        T = np.empty(W.shape)
        out_of_reach = self.mixer.allocate_rows(W, T)
        saturated = np.zeros(len(flights), dtype=bool)
        if len(out_of_reach):
            T_bytes = byte_view(T)
            for w in out_of_reach.tolist():
                i = int(flights[w])
                try:
                    saturated[w] = self.mixer.allocate_into(W[w], T_bytes, w * 32)
                except ValueError:  # a non-finite wrench
                    self._end(i, non_finite_command(k * self.dt))
        keep = self.flying[flights]
        kept = flights[keep]
        self.thrusts[kept] = T[keep]
        self.u[kept] = W[keep]
        self.saturated[j, kept] = saturated[keep]

    def _clip(self, command: np.ndarray, i: int, j: int, k: int) -> None:
        """Rotor thrusts from flight i's controller, clipped to the rotors' limits (``_Actuators._mix``); a
        command that is not finite ends the flight."""
        if not np.isfinite(command.sum()):
            self._end(i, non_finite_command(k * self.dt))
            return
        row = np.clip(command, self.mixer.thrust_min, self.mixer.thrust_max)
        self.saturated[j, i] = bool(np.any(row != command))
        self.thrusts[i], self.u[i] = row, self.mixer.wrench(command)

    def _outcomes(self, wall: float) -> list[Outcome]:
        """Each flight's Run from the batch arrays (or its error)."""
        share = wall / len(self.flights)
        out: list[Outcome] = []
        for i, (f, b) in enumerate(zip(self.flights, self.buffers)):
            error = self.errors[i]
            if error is not None:
                out.append(error)
                continue
            rows = int(self.rows[i])
            updates = -(-rows // self.every[i])
            b.x[:rows], b.u[:rows], b.thrust[:rows] = self.X[:rows, i], self.U[:rows, i], self.TH[:rows, i]
            b.saturated[:updates] = self.saturated[:updates, i]
            b.solve[:updates] = self.solve[:updates, i]
            b.fallbacks[:updates] = self.fallbacks[:updates, i]
            ending = self.endings[i] or COMPLETED
            out.append(b.run(f, rows, ending.status, ending.reason, share))
        return out
