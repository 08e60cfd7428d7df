"""The estimator's base class and what it is built from (the contract itself: ``quadsim.estimators``)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadsim.vehicle import state as S
from quadsim.vehicle.imu import ImuFigures
from quadsim.vehicle.params import VehicleParams

Pending = Sequence[tuple[float, np.ndarray]]
"""The recent commands, oldest first: (t issued in s, the four rotor thrusts in N as the mixer clipped them)."""


@dataclass(frozen=True)
class ChannelFigures:
    """One sensor channel as the scenario provides it.

    Attributes:
        name: one of ``quadsim.state.CHANNELS``.
        latency: s from a reading being taken to its delivery.
        rate_hz: readings per second, or None for one per control update.
        noise_std: the standard deviation of each of its three entries' white noise, in the channel's units.
    """

    name: str
    latency: float
    rate_hz: float | None
    noise_std: float


@dataclass(frozen=True)
class EstimatorContext:
    """Everything an estimator may be built from.

    Attributes:
        params: the nominal vehicle (what the flight stack believes it flies).
        rate_hz: the control rate, Hz (``estimate`` is asked for at each update).
        channels: the channels the scenario's sensors provide, in ``quadsim.state.CHANNELS`` order.
        delay: s from an update to its command taking effect (``controller.delay``).
        options: the estimator's own options (validated by its options model), or None.
        imu: the IMU's figures (``quadsim.vehicle.imu.ImuFigures``), or None without an IMU; imu_rate_hz: its
            readings per second; imu_latency: s from a reading to its delivery.
    """

    params: VehicleParams
    rate_hz: float
    channels: tuple[ChannelFigures, ...]
    delay: float = 0.0
    options: Any = None
    imu: ImuFigures | None = None
    imu_rate_hz: float = 0.0
    imu_latency: float = 0.0

    @property
    def latency(self) -> float | None:
        """s: the one latency of every channel provided, when each is read once per update and all are equally
        late; else None."""
        timings = {(c.latency, c.rate_hz) for c in self.channels}
        if len(timings) != 1:
            return None
        ((latency, rate),) = timings
        return latency if rate is None else None


class Estimator:
    """Base class of an estimator: ``fix`` and ``estimate`` must be written (``quadsim.estimators`` states when
    each method is called)."""

    def reset(self, x0: np.ndarray) -> None:
        """Start of a flight at the believed initial state x0 (12,)."""

    def imu(self, t: float, gyro: np.ndarray, accel: np.ndarray) -> None:
        """An IMU reading taken at t (s): body rates (rad/s) and specific force (m/s^2), body frame; ignored by
        default."""

    def fix(self, t: float, channel: str, value: np.ndarray) -> None:
        """A reading of ``channel`` taken at t (s): its three entries of the 12-state."""
        raise NotImplementedError(f"{type(self).__name__} must implement fix(t, channel, value)")

    def estimate(self, j: int, t: float, pending: Pending) -> np.ndarray:
        """The 12-state handed to the controller at update j, time t (s)."""
        raise NotImplementedError(f"{type(self).__name__} must implement estimate(j, t, pending)")


def nan_state() -> np.ndarray:
    """A 12-state of NaN: what an estimator knows of a channel before (and without) its readings."""
    return np.full(S.NX, np.nan)
