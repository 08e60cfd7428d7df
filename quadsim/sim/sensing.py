"""What the sensors deliver, and when: each sensor channel read at its own rate, its reading delivered late, every
reading handed to the flight's estimator (``quadsim.estimators``) as it arrives. The one measurement path of a
flight: the loop calls ``Sensing.deliver`` at each sample at which a reading arrives.

A channel (``quadsim.vehicle.state.CHANNELS``: position, velocity, attitude, rate) without a rate of its own is read
once per control update: the reading delivered at update time t is of the vehicle at t - latency. One with a rate is
read every ``period`` samples (at t = 0, period, 2 period, ...) and each reading is delivered ``latency`` after it
was taken. At t = 0 every channel's first reading (the initial state, with its noise) is delivered at once, so that
an estimator starts from a measurement. Each reading carries its own noise: a reading of a channel without a rate
taken at sample r the noise of the control update at or before r (so a latency of whole updates hands the
controller exactly the measurement it would have had that many updates earlier), a channel with its own rate a
draw of its own. Latencies and periods are whole numbers of samples: the flight's sample grid is refined until
they are (``quadsim.sim.plan.timing``), so the delay line is exact to the physics step. A reading may be lost (a
channel's ``dropouts`` and ``dropout_probability``): it is never delivered, and the estimator goes on with what it
had; the reading at t = 0 always arrives.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from quadsim.vehicle import state as S

Fix = Callable[[float, str, np.ndarray], None]
"""An estimator's ``fix(t, channel, value)``."""
ImuCall = Callable[[float, np.ndarray, np.ndarray], None]
"""An estimator's ``imu(t, gyro, accel)``."""


@dataclass(frozen=True)
class ChannelClock:
    """When one channel is read: every ``period`` samples (None: once per control update), delivered ``latency``
    samples later."""

    name: str
    latency: int
    period: int | None = None


@dataclass(frozen=True, eq=False)
class ChannelSchedule:
    """A channel's clock and its readings' noise: a reading taken at sample r carries row ``r // noise_every`` of
    ``noise`` (same units as the channel's state entries, ``quadsim.vehicle.state.CHANNELS``). ``lost[i]`` says
    whether reading i is lost (empty: none is); a channel with a rate numbers its readings by when they are taken
    (r // period), one without by the control update that delivers them."""

    clock: ChannelClock
    noise: np.ndarray
    noise_every: int
    lost: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    def number(self, k: int, updates_every: int) -> int:
        """The number of the reading that arrives at sample k."""
        period = self.clock.period
        return k // updates_every if period is None else self.reading(k) // period

    def delivery(self, i: np.ndarray, updates_every: int) -> np.ndarray:
        """The samples at which readings ``i`` (numbers > 0) arrive (``number``'s inverse)."""
        period = self.clock.period
        return i * updates_every if period is None else i * period + self.clock.latency

    def taken(self, i: np.ndarray, updates_every: int) -> np.ndarray:
        """The samples at which readings ``i`` are taken."""
        period = self.clock.period
        return np.maximum(i * updates_every - self.clock.latency, 0) if period is None else i * period

    def reading(self, k: int) -> int:
        """The sample at which the latest reading delivered by sample k was taken (0 before the first is)."""
        taken = k - self.clock.latency
        if taken <= 0:
            return 0
        period = self.clock.period
        return taken if period is None else taken // period * period

    def next_delivery(self, k: int, updates_every: int) -> int:
        """The first sample after k at which a new reading of this channel arrives."""
        latency, period = self.clock.latency, self.clock.period
        if period is None:  # at the updates whose reading is taken after t = 0
            after = max(k, latency)
            return (after // updates_every + 1) * updates_every
        first = max(period, -(-(k + 1 - latency) // period) * period)  # the first reading taken after 0 that arrives
        return first + latency                                          # after k


class ImuReadings:
    """A flight's IMU readings: taken every ``clock.period`` samples from t = 0 (from the plant's state at that
    sample, ``Plant.imu``), each delivered ``clock.latency`` samples later.

    Args:
        clock: the IMU's period and latency, samples.
        errors: (readings, 6) each reading's error: gyroscope (rad/s) then accelerometer (m/s^2), body frame
            (``quadsim.vehicle.imu``).
    """

    def __init__(self, clock: ChannelClock, errors: np.ndarray):
        assert clock.period is not None  # an IMU is read at a rate of its own
        self.period, self.latency, self.errors = clock.period, clock.latency, errors
        self.values = np.empty_like(errors)
        """(readings, 6) the readings as taken: truth plus error, filled as the flight goes"""
        self.start()

    def start(self) -> None:
        """Before a flight's first sample: no reading taken yet."""
        self.values[:] = self.errors
        self.taken = self.delivered = 0

    def take(self, gyro: np.ndarray, accel: np.ndarray) -> None:
        """The next reading, of body rates (rad/s) and specific force (m/s^2) as they are."""
        row = self.values[self.taken]
        row[:3] += gyro
        row[3:] += accel
        self.taken += 1

    @property
    def next_take(self) -> int:
        """The sample at which the next reading is taken (beyond the last one: never)."""
        return self.taken * self.period if self.taken < len(self.values) else -1

    @property
    def next_delivery(self) -> int:
        """The sample at which the next reading arrives."""
        return self.delivered * self.period + self.latency if self.delivered < len(self.values) else -1


class Sensing:
    """A flight's sensors: the readings of each channel, taken from the recorded true states and delivered to the
    estimator when they arrive, and the IMU's.

    Args:
        schedules: one per channel the scenario provides (at least one; an estimator never hears of the others).
        updates_every: samples per control update; sample_dt: s per sample.
        noisy: whether readings carry their noise (False: a flight without noise or timing, whose readings are the
            state's entries exactly).
        imu: the IMU's readings, or None without an IMU.
    """

    def __init__(self, schedules: tuple[ChannelSchedule, ...], updates_every: int, sample_dt: float, noisy: bool,
                 imu: ImuReadings | None = None):
        self.schedules, self.updates_every, self.sample_dt, self.noisy = schedules, updates_every, sample_dt, noisy
        self.imu = imu
        self.exact = not noisy and all(s.clock == ChannelClock(s.clock.name, 0) and not s.lost.any()
                                       for s in schedules)
        """every channel provided is read at each update, on time, without noise and without a loss"""
        self.horizon = max(s.clock.latency for s in schedules)
        """samples: the largest latency"""
        self._channels = [(s, S.CHANNEL_SLICES[s.clock.name],
                           s.clock == ChannelClock(s.clock.name, 0) and not s.lost.size, s.clock.name)
                          for s in schedules]  # what deliver reads of each, worked out once
        self._lost: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # channel -> (taken at, arrives at), samples
        for s in schedules:
            if s.lost.size:
                numbers = np.flatnonzero(s.lost)
                taken = s.taken(numbers, updates_every)
                keep = taken > 0  # a channel read at each update re-delivers nothing while its latency runs
                self._lost[s.clock.name] = taken[keep], s.delivery(numbers[keep], updates_every)
        self.start()

    def start(self) -> None:
        """Before the first sample of a flight: every channel's first reading arrives at sample 0."""
        self._next = [0] * len(self.schedules)
        self.next = 0
        """the sample at which the next reading arrives"""
        if self.imu is not None:
            self.imu.start()

    def take_imu(self, gyro: np.ndarray, accel: np.ndarray) -> None:
        """The IMU's reading at this sample (``ImuReadings.next_take``), of the plant's body rates and specific
        force; its delivery is scheduled."""
        assert self.imu is not None
        self.imu.take(gyro, accel)
        self._imu_next()

    def _imu_next(self) -> None:
        """``next`` brought forward to the IMU's next reading, if one is taken and arrives earlier."""
        imu = self.imu
        assert imu is not None
        if imu.delivered < imu.taken and imu.next_delivery < self.next:
            self.next = imu.next_delivery

    def deliver(self, X: np.ndarray, k: int, fix: Fix, imu: ImuCall | None = None) -> None:
        """Hand ``fix`` every reading that arrives at sample k, read from the true states ``X`` (rows 0..k
        recorded), in channel order, after ``imu`` the IMU's readings that arrive then (an estimator without
        ``imu`` is handed none, and the IMU's readings go on arriving)."""
        readings = self.imu
        if readings is not None:
            while readings.delivered < readings.taken and readings.next_delivery == k:
                if imu is not None:
                    i = readings.delivered
                    row = readings.values[i]
                    imu(i * readings.period * self.sample_dt, row[:3], row[3:])
                readings.delivered += 1
        nexts, every, noisy = self._next, self.updates_every, self.noisy
        for i, (s, entries, plain, name) in enumerate(self._channels):
            if nexts[i] != k:
                continue
            if plain:  # read at each update, on time, never lost: the reading of now, and the next update's
                nexts[i], r = k + every, k
            else:
                nexts[i] = s.next_delivery(k, every)
                if s.lost.size and s.lost[s.number(k, every)]:
                    continue
                r = s.reading(k)
            value = X[r, entries]  # a view of the recorded state (the entries are a slice)
            if noisy:
                value = value + s.noise[r // s.noise_every]
            fix(r * self.sample_dt, name, value)
        self.next = min(nexts)
        if readings is not None:
            self._imu_next()

    def imu_readings(self, rows: int) -> tuple[np.ndarray, np.ndarray] | None:
        """(times taken in s, (n, 6) readings: gyroscope rad/s, accelerometer m/s^2) of the IMU's readings taken
        within the first ``rows`` samples; None without an IMU."""
        if self.imu is None:
            return None
        n = min(self.imu.taken, -(-rows // self.imu.period))  # those taken at 0, period, ... before sample rows
        return np.arange(n) * (self.imu.period * self.sample_dt), self.imu.values[:n]

    def lost_readings(self, rows: int) -> dict[str, np.ndarray]:
        """s: when each lost reading that would have arrived within the first ``rows`` samples was taken, per
        channel that loses any."""
        return {name: taken[arrives < rows] * self.sample_dt for name, (taken, arrives) in self._lost.items()}


Drops = Mapping[str, tuple[list[list[float]], float]]
"""Per channel that loses readings: (its dropout intervals [t0, t1] in s, its dropout probability)."""


def schedules(clocks: tuple[ChannelClock, ...], updates_every: int, n_samples: int, update_noise: np.ndarray,
              std: np.ndarray, seed: int, sample_dt: float,
              drops: Drops | None = None) -> tuple[ChannelSchedule, ...]:
    """The schedule of each channel: one without a rate of its own carries the update noise's columns, one with
    its own rate draws one per reading from a stream of its own (``default_rng([seed, 1, channel number])``); a
    channel in ``drops`` loses the readings taken in its intervals and each other one with its probability (a
    stream of its own, ``default_rng([seed, 2, channel number])``).

    Args:
        clocks: the channels provided, in ``S.CHANNELS`` order; updates_every: samples per control update;
        n_samples: samples of the flight; update_noise: (updates, 12) the noise drawn per update; std: (12,) the
            noise's standard deviation per state entry; seed: the scenario's seed; sample_dt: s per sample (to place
        the intervals); drops: what each channel loses.
    """
    out = []
    for clock in clocks:
        states = S.CHANNELS[clock.name]
        number = list(S.CHANNELS).index(clock.name)
        if clock.period is None:
            schedule = ChannelSchedule(clock, np.ascontiguousarray(update_noise[:, states]), updates_every)
            readings = update_noise.shape[0]
        else:
            readings = (n_samples - 1) // clock.period + 1
            noise = np.random.default_rng([seed, 1, number]).standard_normal((readings, len(states))) * std[states]
            schedule = ChannelSchedule(clock, noise, clock.period)
        if drops and clock.name in drops:
            intervals, probability = drops[clock.name]
            taken = schedule.taken(np.arange(readings), updates_every) * sample_dt
            lost = np.less(np.random.default_rng([seed, 2, number]).random(readings), probability)
            for t0, t1 in intervals:
                lost |= (taken >= t0) & (taken < t1)
            lost[0] = False  # the reading at t = 0 always arrives
            schedule = ChannelSchedule(clock, schedule.noise, schedule.noise_every, lost)
        out.append(schedule)
    return tuple(out)
