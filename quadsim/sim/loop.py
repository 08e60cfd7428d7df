"""The closed loop: one fixed-step loop for every controller and plant.

Time is an integer sample counter (``t = k * sample_dt``, never accumulated). At every sample the true state is
read and checked; every sensor reading that arrives is handed to the flight's estimator (``quadsim.sim.sensing``);
at every ``updates_every``-th sample the controller (which was given the whole reference at its own period before
take-off) is handed the estimator's estimate (by default the readings as delivered), its wrench goes through the
mixer, and the rotor thrusts are held (zero-order hold) while the plant advances ``physics_steps`` physics steps
with the sample's wind. Everything is written into arrays allocated before take-off; the reference, the noise and
the wind were computed before take-off too.

A flight that fails is a result: a crash, a divergence or a Ctrl-C ends the loop early and the Run holds every
complete sample up to then. Consumers that stream (the recording) get the Run so far every ``block_samples``.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from quadsim.controllers.contract import Contract
from quadsim.errors import ControllerError, EstimatorError, PlantFault
from quadsim.estimators.base import Pending
from quadsim.estimators.measured import Measured
from quadsim.interrupts import held
from quadsim.sim.endings import (
    COMPLETED,
    RUNAWAY,
    RUNAWAY_CHECK_EVERY,
    Ending,
    battery_empty,
    diverged,
    interrupted,
    non_finite_command,
    plant_fault,
    tipped_over,
)
from quadsim.sim.flight import Flight
from quadsim.sim.plant import Plant
from quadsim.sim.run import Run
from quadsim.sim.sensing import Fix, ImuCall
from quadsim.sim.status import Status
from quadsim.sim.supply import Supply
from quadsim.sim.world import vehicle_name
from quadsim.vehicle import state as S
from quadsim.vehicle.battery import BatteryEmpty
from quadsim.vehicle.mixer import byte_view

Progress = Callable[[int, int], None]
BlockSink = Callable[[Run, int], None]
"""Called as ``sink(run_so_far, first_new_row)``: rows from ``first_new_row`` on are new since the last call."""


class _Buffers:
    """The arrays a flight writes into, allocated before take-off."""

    def __init__(self, flight: Flight, measurement_is_state: bool):
        n, n_updates = flight.n_samples, flight.noise.shape[0]
        self.x = np.empty((n, S.NX))
        # every channel on time, without noise, handed on as delivered: what the controller sees is the state
        self.y = self.x if measurement_is_state else np.full((n, S.NX), np.nan)
        self.u = np.empty((n, S.NU))
        self.thrust = np.empty((n, 4))
        self.estimate: np.ndarray | None = None  # allocated by ``record_estimates`` once the controller is reset
        self.saturated = np.zeros(n_updates, dtype=bool)
        self.solve = np.zeros(n_updates)
        self.fallbacks = np.zeros(n_updates, dtype=np.int64)
        observes = flight.plant.observe_air() is not None  # the plant steps its rotors (quadsim.sim.airframe)
        self.rotor_speed = np.zeros((n, 4)) if observes else None
        aero = observes and flight.air is not None
        self.airspeed = np.zeros((n, 3)) if aero else None
        self.rotor_aero = np.zeros((n, 4, 3)) if aero else None
        self.delivered: np.ndarray | None = None  # with faults or a battery: what the plant was given
        self.battery: tuple[np.ndarray, ...] | None = None  # with a battery: state of charge, voltage, power

    def supplied(self, supply: Supply | None) -> None:
        """Record what the supply gives the plant (its own arrays, filled as it goes)."""
        if supply is not None:
            self.delivered = supply.delivered
            self.battery = supply.record

    def record_estimates(self, contract: Contract | None) -> np.ndarray | None:
        """The estimate's rows, if the controller has one: an array as its ``estimate`` once it is reset (the
        contract, ``quadsim.controllers.base``)."""
        if contract is not None and isinstance(contract.estimate(), np.ndarray):
            self.estimate = np.empty((len(self.x), S.NX))
        return self.estimate

    def observe(self, k: int, plant: Plant) -> None:
        """Row k of what the plant's airframe saw over the sample just flown."""
        airspeed, speeds, forces = plant.observe_air()
        assert self.rotor_speed is not None  # observed only by a plant that steps its rotors
        self.rotor_speed[k] = speeds
        if self.airspeed is not None and self.rotor_aero is not None:  # the two come together
            self.airspeed[k] = airspeed
            self.rotor_aero[k] = forces

    def run(self, flight: Flight, rows: int, status: Status, reason: str, wall: float) -> Run:
        """The Run of the first ``rows`` samples (views, not copies)."""
        every = flight.updates_every
        updates = (rows + every - 1) // every
        traj = flight.trajectory
        return Run(
            scenario=flight.scenario.title, controller=flight.controller_name, plant=flight.plant.kind,
            seed=flight.scenario.seed, duration_s=flight.scenario.duration, physics_dt=flight.plant.physics_dt,
            control_rate_hz=flight.rate_hz, sample_dt=flight.sample_dt,
            t=traj.t[:rows], x=self.x[:rows], x_ref=traj.x[:rows], referenced=traj.referenced, free=traj.free,
            y=self.y[:rows], estimate=None if self.estimate is None else self.estimate[:rows], u=self.u[:rows],
            thrust=self.thrust[:rows], wind=flight.wind[:rows], update_rows=np.arange(updates) * every,
            saturated=self.saturated[:updates], solve_time_s=self.solve[:updates],
            fallbacks=self.fallbacks[:updates], vehicle=flight.params, vehicle_name=vehicle_name(flight.scenario),
            floor_height=flight.floor_height,
            status=status, reason=reason, wall_time_s=wall,
            controller_stats=flight.contract.stats() if flight.contract is not None else {},
            air=None if flight.air is None else flight.air[:rows],
            airspeed=None if self.airspeed is None else self.airspeed[:rows],
            rotor_speed=None if self.rotor_speed is None else self.rotor_speed[:rows],
            rotor_aero=None if self.rotor_aero is None else self.rotor_aero[:rows],
            delivered=None if self.delivered is None else self.delivered[:rows],
            battery=None if self.battery is None else np.column_stack([a[:rows] for a in self.battery]),
            warnings=tuple(flight.warnings), lost_readings=flight.sensing.lost_readings(rows),
            imu=flight.sensing.imu_readings(rows),
        )


class Reading(NamedTuple):
    """A sensor reading as the estimator is handed it: t (s) when it was taken, its channel (one of
    ``quadsim.state.CHANNELS``, or ``"imu"``) and its value (the channel's three entries of the 12-state; for the
    IMU, six: body rates in rad/s then specific force in m/s^2, body frame)."""

    t: float
    channel: str
    value: np.ndarray


@dataclass(frozen=True)
class Hooks:
    """What a flight tells its caller as it flies; each is optional, and a flight with none runs the fast path.

    Attributes:
        progress: called as ``progress(samples_done, samples_total)`` every ``progress_every`` samples and once at
            the end.
        progress_every: samples between progress calls (0: about 1% of the flight).
        on_block: called as ``on_block(run_so_far, first_new_row)`` every ``block_samples`` samples and once at
            the end (``BlockSink``: a recording streamed as the flight goes).
        block_samples: samples between blocks.
        on_sample: called with the sample index after every sample (a live viewer).
        on_reading: called with every sensor reading as it is delivered to the estimator (``Reading``).
    """

    progress: Progress | None = None
    progress_every: int = 0
    on_block: BlockSink | None = None
    block_samples: int = 1000
    on_sample: Callable[[int], None] | None = None
    on_reading: Callable[[Reading], None] | None = None


NO_HOOKS = Hooks()


def fly(flight: Flight, hooks: Hooks = NO_HOOKS) -> Run:
    """Fly a prepared flight (as ``fly_unlimited``) with linear algebra on one thread.

    The loop's matrices are small: threads cost more than they save, and the order in which several threads sum
    a product changes its last digits, so that a flight would depend on how many cores its process was given.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return fly_unlimited(flight, hooks)


def fly_unlimited(flight: Flight, hooks: Hooks = NO_HOOKS) -> Run:
    """Fly a prepared flight with its controller to its end (or until it fails) and return the Run.

    Args:
        flight: from ``quadsim.sim.flight.build_flight``.
        hooks: what to tell the caller as it flies (``Hooks``).
    Raises:
        ControllerError: the controller raised, or its first command is not 4 finite numbers.
    """
    if flight.controller is None:
        raise ValueError("this flight has no controller (plan_open_loop): step it with quadsim.Simulator")
    loop = flight_loop(flight, hooks)
    try:
        next(loop)  # with a controller of its own the loop never yields: it runs to the end
    except StopIteration as done:
        return done.value
    raise RuntimeError("the flight loop asked for a command although the flight has a controller")


Request = tuple[int, float, np.ndarray]
"""What the loop asks for at a control update: (update index j, time t in s, measured 12-state y)."""
Command = tuple[np.ndarray, bool, float | None]
"""What it is given back: (command, whether it is rotor thrusts rather than a wrench, controller time in s or None
to time it as the wall time between asking and being answered)."""


def flight_loop(flight: Flight, hooks: Hooks = NO_HOOKS) -> Generator[Request, Command, Run]:
    """The closed loop of a prepared flight, as a generator: the one loop of quadsim.

    It returns the Run (as ``StopIteration.value``) when the flight ends, however it ends. A flight with a
    controller (``fly``) asks it for every command itself and never yields. A flight without one
    (``quadsim.Simulator``) yields a ``Request`` at every control update and is sent a ``Command``; a
    KeyboardInterrupt or ``StopFlight`` thrown in ends the flight as interrupted. ``hooks``: what it tells its
    caller as it flies (``Hooks``).

    Each sample, in order: read the state (and check it, ``quadsim.sim.endings``); hand the estimator the readings
    that arrive (``quadsim.sim.sensing``); tell the plant of a change of wind or air; at a control update, ask the
    estimator for the state to hand on, ask for a command and actuate it (``_Actuators``), else hold the thrusts;
    record; advance the physics; report (``_Events``). A sample at which a check ends the flight is recorded as
    held (its state, the thrusts in effect) and not flown on, unless the state itself is lost (``diverged``).
    """
    n, every, steps = flight.n_samples, flight.updates_every, flight.physics_steps
    plant, controller = flight.plant, flight.controller
    read_into, advance = plant.read_into, plant.advance
    sensing, estimator = flight.sensing, flight.estimator
    # the handed-on state is recorded apart from the true one, unless it is the true one by construction
    apart = not (sensing.exact and type(estimator) is Measured and len(sensing.schedules) == len(S.CHANNELS))
    # ... and then, with nobody listening to the readings, the default estimator would hand on the state it is
    # given, entry for entry: the loop hands on the state itself (the same flight to the bit, without the calls)
    through = not apart and hooks.on_reading is None
    b = _Buffers(flight, measurement_is_state=not apart)
    X, Y, U = b.x, b.y, b.u
    seen = Y.view()  # what the controller is handed: the recorded measurement, read-only (the state, if noiseless)
    seen.flags.writeable = False
    X_bytes = byte_view(X)  # the plant packs each sample's state straight into X
    row_bytes = X.itemsize * S.NX
    wind, dt = flight.wind, flight.sample_dt
    air = flight.air if flight.air is not None else np.empty((0, 3))  # no rows: no air to tell the plant of
    wind_changes = _changes(wind)  # rows at which the wind (and the air) change: the plant is told only then
    air_changes = _changes(air)

    hover = np.full(4, flight.params.hover_rotor_thrust)
    plant.reset(flight.x0, hover)
    sensing.start()
    fix, estimate, imu_call = _estimator_calls(flight)
    if hooks.on_reading is not None:
        fix, imu_call = _tapped(fix, imu_call, hooks.on_reading)
    imu = sensing.imu
    take_at = imu.next_take if imu is not None else -1  # the sample of the IMU's next reading
    estimate_checked = False
    deliver = sensing.deliver
    pending: deque[tuple[float, np.ndarray]] = deque(maxlen=-(-(sensing.horizon + flight.delay) // every) + 2)
    contract = flight.contract
    if contract is not None and contract.reset is not None:  # optional for an object that is not a Controller
        contract.reset(flight.x0.copy(), flight.reference_samples())
    E = b.record_estimates(contract)
    reader: Any = controller  # what the loop reads back: ``estimate`` (when E is not None) and ``fallbacks``
    if n:
        plant.set_wind(wind[0])
        if len(air):
            plant.set_air(air[0])
    observe = b.observe if b.rotor_speed is not None else None
    supply = flight.supply.start() if flight.supply is not None else None
    supplied = supply.deliver if supply is not None else None
    b.supplied(supply)
    act = _Actuators(flight, b, hover) if not flight.delay else _DelayedActuators(flight, b, hover, flight.delay)
    events = _Events(flight, b, hooks)
    on_sample = hooks.on_sample
    name = flight.controller_name or "the caller"
    ask = _asker(contract, name, flight.controller_source == "built-in")
    counts_fallbacks = contract is not None and contract.counts_fallbacks
    as_thrusts = contract is not None and contract.as_thrusts
    y = flight.x0.copy()
    limit2 = RUNAWAY**2
    envelope = flight.envelope
    left = envelope.left
    ending, rows = COMPLETED, 0
    clock = time.perf_counter_ns
    events.start = time.perf_counter()
    try:
        for k in range(n):
            up = read_into(X_bytes, k * row_bytes)
            x = X[k]
            last = False  # whether a check ends the flight at this sample
            if not up > 0.0 or (k % RUNAWAY_CHECK_EVERY == 0 and (not x.dot(x) < limit2 or left(k, x))):  # the gate
                ended = diverged(up, x, k * dt) or tipped_over(up, k * dt) or envelope.lost(k, x, k * dt)
                assert ended is not None  # the gate trips for one of the three
                ending = ended
                if ending.status is Status.DIVERGED:  # no state to keep: the Run ends at the sample before
                    break
                last = True  # a state to keep: this last sample, recorded as held
            else:
                if k == take_at:
                    sensing.take_imu(*plant.imu())
                    take_at = imu.next_take if imu is not None else -1  # (take_at >= 0 only with an IMU)
                if k == sensing.next and not through:
                    deliver(X, k, fix, imu_call)
                if k in wind_changes:
                    plant.set_wind(wind[k])
                if k in air_changes:
                    plant.set_air(air[k])
            if k % every == 0 and not last:  # a control update: measure, ask, actuate
                j = k // every
                if not through:
                    handed = estimate(j, k * dt, pending)
                    if not estimate_checked:
                        _check_estimate(handed, flight, j, k * dt)
                        estimate_checked = True
                    if apart:
                        Y[k] = handed
                y = seen[k]
                asked = clock()
                if ask is not None:
                    command = ask(j, k * dt, y)
                    b.solve[j] = (clock() - asked) * 1e-9
                else:  # the caller's command; its time is the wait between asking and the answer
                    command, as_thrusts, solve = yield j, k * dt, y
                    b.solve[j] = (clock() - asked) * 1e-9 if solve is None else solve
                if j == 0:
                    command = _checked(command, j, name, as_thrusts)
                if counts_fallbacks:
                    b.fallbacks[j] = reader.fallbacks
                if not act.apply(command, as_thrusts, k, j, name):
                    ending = non_finite_command(k * dt)
                    break
                pending.append((k * dt, act.commanded))
            else:
                act.hold(k)
                if apart:
                    Y[k] = y
            U[k] = act.u
            if E is not None:
                E[k] = reader.estimate
            rows = k + 1
            if last:
                break
            advance(act.thrusts if supplied is None else supplied(k, act.thrusts), steps)
            if observe is not None:
                observe(k, plant)
            if on_sample is not None:
                on_sample(k)
            if rows == events.next:
                events.report(rows)
    except PlantFault as fault:
        ending = plant_fault(fault, rows * dt)
    except BatteryEmpty as empty:
        ending = battery_empty(str(empty), (rows - 1) * dt)
    except KeyboardInterrupt:
        ending = interrupted(rows * dt)
    except StopFlight as stop:
        ending = interrupted(rows * dt, str(stop))
    return events.finish(rows, ending)


def _asker(contract: Contract | None, name: str,
           builtin: bool) -> Callable[[int, float, np.ndarray], object] | None:
    """The controller's ``update`` (None without a controller); a user's controller that raises is reported as a
    ``ControllerError`` naming it, the update and the time (a built-in one's exception is a bug of ours and keeps
    its traceback)."""
    if contract is None:
        return None
    update = contract.update
    if builtin:
        return update

    def ask(j: int, t: float, y: np.ndarray) -> object:
        try:
            return update(j, t, y)
        except KeyboardInterrupt:
            raise
        except Exception as exc:
            raise ControllerError(f"controller {name} raised {type(exc).__name__} at update {j} "
                                  f"(t = {t:.3f} s): {exc}") from exc

    return ask


def _estimator_calls(flight: Flight) -> tuple[Fix, Callable[[int, float, Pending], np.ndarray], ImuCall | None]:
    """The estimator reset at the flight's start, and its ``fix``, ``estimate`` and ``imu`` (None if it has
    none); a user's estimator that raises is reported as an ``EstimatorError`` naming it and the time (a built-in
    one's exception keeps its traceback)."""
    estimator, name = flight.estimator, flight.estimator_name
    builtin = flight.estimator_source == "built-in"
    imu_ = getattr(estimator, "imu", None)
    if builtin:
        estimator.reset(flight.x0.copy())
        return estimator.fix, estimator.estimate, imu_

    def guarded(call: Callable[..., Any], what: str, t: float, *args: Any) -> Any:
        try:
            return call(*args)
        except KeyboardInterrupt:
            raise
        except Exception as exc:
            raise EstimatorError(f"estimator {name} raised {type(exc).__name__} in {what} (t = {t:.3f} s): "
                                 f"{exc}") from exc

    reset = getattr(estimator, "reset", None)
    if reset is not None:
        guarded(reset, "reset", 0.0, flight.x0.copy())
    fix_, estimate_ = estimator.fix, estimator.estimate

    def fix(t: float, channel: str, value: np.ndarray) -> None:
        value.flags.writeable = False
        guarded(fix_, f"fix of {channel}", t, t, channel, value)

    def estimate(j: int, t: float, pending: Pending) -> np.ndarray:
        return guarded(estimate_, f"estimate at update {j}", t, j, t, pending)

    def imu(t: float, gyro: np.ndarray, accel: np.ndarray) -> None:
        gyro, accel = gyro.view(), accel.view()
        gyro.flags.writeable = accel.flags.writeable = False
        assert imu_ is not None  # called only when the estimator has it
        guarded(imu_, "imu", t, t, gyro, accel)

    return fix, estimate, (imu if imu_ is not None else None)


def _tapped(fix: Fix, imu: ImuCall | None,
            tap: Callable[[Reading], None]) -> tuple[Fix, ImuCall]:
    """``fix`` and ``imu`` that also hand each reading to ``tap`` (a copy), first."""

    def tapped_fix(t: float, channel: str, value: np.ndarray) -> None:
        tap(Reading(t, channel, np.array(value)))
        fix(t, channel, value)

    def tapped_imu(t: float, gyro: np.ndarray, accel: np.ndarray) -> None:
        tap(Reading(t, "imu", np.concatenate([gyro, accel])))
        if imu is not None:
            imu(t, gyro, accel)

    return tapped_fix, tapped_imu


def _check_estimate(value: object, flight: Flight, j: int, t: float) -> None:
    """The first estimate handed on: 12 numbers, or an ``EstimatorError`` naming the estimator."""
    shape = np.shape(value) if isinstance(value, np.ndarray) else None
    if shape != (S.NX,):
        got = f"an array of shape {shape}" if shape is not None else repr(value)
        raise EstimatorError(f"estimator {flight.estimator_name} returned {got} at update {j} (t = {t:.3f} s); "
                             "expected the 12-state, a float array of shape (12,)")


class _Actuators:
    """The mixer and the rotors: a command becomes the thrusts held until the next update.

    ``u`` is the wrench in force [T, tau_x, tau_y, tau_z] (N, N m) and ``thrusts`` the rotor thrusts (N), a row of
    the recorded thrusts; both start at hover. ``commanded`` is the last command's thrusts, as clipped.
    """

    def __init__(self, flight: Flight, b: _Buffers, hover: np.ndarray):
        mixer = flight.mixer
        self.mixer, self.allocate, self.lo, self.hi = mixer, mixer.allocate_into, mixer.thrust_min, mixer.thrust_max
        self.TH, self.saturated = b.thrust, b.saturated
        self.TH_bytes = byte_view(b.thrust)  # the mixer writes each update's thrusts straight into TH
        self.thrust_bytes = b.thrust.itemsize * 4
        self.thrusts = hover.copy()
        self.commanded = self.thrusts  # the thrusts of the last command (clipped), whenever it takes effect
        self.u: Any = np.array([flight.params.hover_thrust, 0.0, 0.0, 0.0])  # or the controller's own 4 numbers

    def apply(self, command: object, as_thrusts: bool, k: int, j: int, name: str) -> bool:
        """Actuate update j's command at sample k: rotor thrusts clipped to their limits, or a wrench through the
        mixer; records whether it saturated. False if the command is not finite (the flight ends)."""
        if not self._mix(command, as_thrusts, j, name, self.TH[k], self.TH_bytes, k * self.thrust_bytes):
            return False
        self.thrusts = self.TH[k]
        return True

    def _mix(self, command: object, as_thrusts: bool, j: int, name: str, row: np.ndarray, buffer: memoryview,
             offset: int) -> bool:
        """The thrusts of a command into ``row`` (the same memory as ``buffer`` at byte ``offset``), the wrench
        asked for into ``u``; False if the command is not finite."""
        if as_thrusts:
            command = _checked(command, j, name, True)
            if not math.isfinite(command.sum()):
                return False
            np.clip(command, self.lo, self.hi, out=row)
            self.saturated[j] = bool(np.any(row != command))
            self.u = self.mixer.wrench(command)
            self.commanded = row
            return True
        try:
            self.saturated[j] = self.allocate(command, buffer, offset)
        except (ValueError, TypeError):  # a non-finite wrench, or not a wrench at all
            _checked(command, j, name, False)  # raises ControllerError for the wrong shape
            return False
        self.u = command
        self.commanded = row
        return True

    def hold(self, k: int) -> None:
        """Between updates, sample k records the thrusts held since the last one."""
        self.TH[k] = self.thrusts


class _DelayedActuators(_Actuators):
    """Actuators whose commands take effect ``delay`` samples after the update that computed them
    (``controller.delay``): until the first arrives, the rotors hold the hover thrusts they started with. The
    recorded thrusts are those in effect; the recorded wrench is the one asked for, from its update on."""

    def __init__(self, flight: Flight, b: _Buffers, hover: np.ndarray, delay: int):
        super().__init__(flight, b, hover)
        self.delay = delay
        self.pending: deque[tuple[int, np.ndarray]] = deque()  # (sample it takes effect at, thrusts), in order

    def apply(self, command: object, as_thrusts: bool, k: int, j: int, name: str) -> bool:
        row = np.empty(4)
        if not self._mix(command, as_thrusts, j, name, row, byte_view(row), 0):
            return False
        self.pending.append((k + self.delay, row))
        self.hold(k)
        return True

    def hold(self, k: int) -> None:
        if self.pending and self.pending[0][0] == k:
            self.thrusts = self.pending.popleft()[1]
        self.TH[k] = self.thrusts


class _Events:
    """Progress calls and the streamed blocks of the Run so far, each at its own interval, and the end of it all.

    ``next`` is the row count at which the loop calls ``report`` next (beyond the flight if neither is asked for).
    """

    def __init__(self, flight: Flight, b: _Buffers, hooks: Hooks):
        self.flight, self.b, self.n = flight, b, flight.n_samples
        self.progress, self.on_block = hooks.progress, hooks.on_block
        self.progress_every = hooks.progress_every or max(1, self.n // 100)
        self.block_samples = hooks.block_samples
        self.block_start = 0
        self.start = time.perf_counter()
        self.next = self._next(0)

    def _next(self, rows: int) -> int:
        beyond = self.n + 1
        return min(rows + self.progress_every - rows % self.progress_every if self.progress is not None else beyond,
                   self.block_start + self.block_samples if self.on_block is not None else beyond)

    def report(self, rows: int) -> None:
        if self.progress is not None and rows % self.progress_every == 0:
            self.progress(rows, self.n)
        if self.on_block is not None and rows - self.block_start >= self.block_samples:
            with held():  # a block streamed whole and counted as sent, or not at all (a cut one was sent twice)
                self.on_block(self.b.run(self.flight, rows, Status.COMPLETED, "", time.perf_counter() - self.start),
                              self.block_start)
                self.block_start = rows  # inside: a deferred Ctrl-C is raised as the section ends
        self.next = self._next(rows)

    def finish(self, rows: int, ending: Ending) -> Run:
        """The Run of the flight as it ended: the last progress call, the last block, the Run itself."""
        wall = time.perf_counter() - self.start
        if self.progress is not None:
            try:
                self.progress(rows, self.n)
            except KeyboardInterrupt:  # the flight is over either way; its result is what matters now
                pass
        run = self.b.run(self.flight, rows, ending.status, ending.reason, wall)
        if self.on_block is not None:
            self.on_block(run, self.block_start)
        return run


def _changes(samples: np.ndarray) -> set[int]:
    """The rows (after the first) at which a (n, 3) series changes."""
    if len(samples) < 2:
        return set()
    return set((np.flatnonzero(np.any(np.diff(samples, axis=0) != 0.0, axis=1)) + 1).tolist())


class StopFlight(Exception):
    """Thrown into ``flight_loop`` to end a flight early as interrupted; its message is the reason."""


def _checked(command: object, j: int, name: str, as_thrusts: bool) -> np.ndarray:
    """A command as a float array of 4, or a ``ControllerError`` naming the controller (checked at the first update,
    at every update of rotor thrusts, and whenever a wrench cannot be allocated)."""
    what = "rotor thrusts [T1, T2, T3, T4] in N" if as_thrusts else "a wrench [T, tau_x, tau_y, tau_z] in N and N m"
    try:
        value = np.asarray(command, dtype=float)
    except (TypeError, ValueError):
        raise ControllerError(f"controller {name} returned {command!r} at update {j}; expected {what}") from None
    if value.shape != (4,):
        raise ControllerError(f"controller {name} returned an array of shape {value.shape} at update {j}; expected "
                              f"{what}, shape (4,)")
    if j == 0 and not np.all(np.isfinite(value)):
        raise ControllerError(f"controller {name} returned a non-finite first command {value.tolist()}; "
                              f"expected {what}")
    return value
