"""What the controller sees, and when: each sensor channel read at its own rate, its reading delivered late.

A channel (``quadsim.vehicle.state.CHANNELS``: position, velocity, attitude, rate) without a rate of its own is a
sensor read continuously: the measurement delivered at time t is its reading of the vehicle at t - latency. One
with a rate is read every ``period`` samples (at t = 0, period, 2 period, ...) and the controller sees the latest
reading delivered by then (``latency`` after it was taken). Before the first reading is delivered, the controller
sees the one taken at t = 0: the initial state. Each reading carries its own noise: a continuous channel's reading
taken at sample r the noise of the control update at or before r (so a latency of whole updates hands the
controller exactly the measurement it would have had that many updates earlier), a channel with its own rate a
draw of its own. Latencies and periods are whole numbers of samples: the flight's sample grid is refined until
they are (``quadsim.sim.plan.timing``), so the delay line is exact to the physics step.

With every channel continuous and delivered at once (the default) there is nothing to schedule, and the loop adds
each update's noise to the state it has just read, as it always has.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadsim.vehicle import state as S


@dataclass(frozen=True)
class ChannelClock:
    """When one channel is read: every ``period`` samples (None: continuously), delivered ``latency`` samples
    later."""

    name: str
    latency: int
    period: int | None = None


@dataclass(frozen=True, eq=False)
class ChannelSchedule:
    """A channel's clock, its state indices and its readings' noise: a reading taken at sample r carries row
    ``r // noise_every`` of ``noise`` (same units as the state entries)."""

    clock: ChannelClock
    states: np.ndarray
    noise: np.ndarray
    noise_every: int

    def reading(self, k: int) -> int:
        """The sample at which the latest reading delivered by sample k was taken (0 before the first is)."""
        taken = k - self.clock.latency
        if taken <= 0:
            return 0
        period = self.clock.period
        return taken if period is None else taken // period * period


class Sensing:
    """The measurement the controller is handed at each update, from the recorded true states.

    Args:
        schedules: one per channel the scenario provides; the state entries of the others read NaN.
    """

    def __init__(self, schedules: tuple[ChannelSchedule, ...]):
        self.schedules = schedules

    def measure(self, X: np.ndarray, k: int, out: np.ndarray) -> None:
        """Write into ``out`` (12,) the measurement delivered by sample k, from the true states ``X`` (rows 0..k
        recorded)."""
        for s in self.schedules:
            r = s.reading(k)
            out[s.states] = X[r, s.states] + s.noise[r // s.noise_every]


def schedules(clocks: tuple[ChannelClock, ...], updates_every: int, n_samples: int, update_noise: np.ndarray,
              std: np.ndarray, seed: int) -> tuple[ChannelSchedule, ...]:
    """The schedule of each channel: a continuous channel's noise is the update noise's columns, a channel with
    its own rate draws one per reading from a stream of its own (``default_rng([seed, 1, channel number])``).

    Args:
        clocks: the channels provided, in ``S.CHANNELS`` order; updates_every: samples per control update;
        n_samples: samples of the flight; update_noise: (updates, 12) the noise drawn per update; std: (12,) the
            noise's standard deviation per state entry; seed: the scenario's seed.
    """
    out = []
    for clock in clocks:
        states = S.CHANNELS[clock.name]
        if clock.period is None:
            out.append(ChannelSchedule(clock, states, np.ascontiguousarray(update_noise[:, states]), updates_every))
            continue
        readings = (n_samples - 1) // clock.period + 1
        number = list(S.CHANNELS).index(clock.name)
        noise = np.random.default_rng([seed, 1, number]).standard_normal((readings, len(states))) * std[states]
        out.append(ChannelSchedule(clock, states, noise, clock.period))
    return tuple(out)
