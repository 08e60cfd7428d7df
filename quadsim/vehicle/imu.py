"""An IMU's error model: white noise, a bias that wanders (a first-order Gauss-Markov process) and a turn-on bias,
on each axis of a gyroscope and an accelerometer, and the presets that have a public source.

The model is the one of Kalibr's "IMU Noise Model" (Nikolic et al.; the figures' definitions) as RotorS's
``gazebo_imu_plugin`` discretizes it: a reading taken every dt s is

    reading = truth + turn_on + b_k + sigma_w w_k,        sigma_w = noise_density / sqrt(dt)
    b_{k+1} = exp(-dt / tau) b_k + sigma_b v_k,            sigma_b = random_walk sqrt(tau / 2 (1 - exp(-2 dt / tau)))

with w, v independent standard normal draws, ``turn_on`` drawn once per flight (standard deviation
``turn_on_bias``) and b starting at 0; a correlation time of None is an unbounded one (a pure random walk,
sigma_b = random_walk sqrt(dt)). Units: gyroscope rad/s (noise density rad/s/sqrt(Hz), random walk
rad/s^2/sqrt(Hz)), accelerometer m/s^2 (m/s^2/sqrt(Hz), m/s^3/sqrt(Hz)); correlation times s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

Axes = tuple[float, float, float]


@dataclass(frozen=True)
class SensorFigures:
    """One three-axis sensor's error figures, per axis (body x, y, z)."""

    noise_density: Axes = (0.0, 0.0, 0.0)
    random_walk: Axes = (0.0, 0.0, 0.0)
    correlation_time: Axes | None = None
    turn_on_bias: Axes = (0.0, 0.0, 0.0)

    def errors(self, n: int, dt: float, rng: np.random.Generator) -> np.ndarray:
        """(n, 3) the errors of n readings taken dt s apart: turn-on bias, wandering bias and white noise."""
        density, walk = np.asarray(self.noise_density), np.asarray(self.random_walk)
        turn_on = rng.standard_normal(3) * np.asarray(self.turn_on_bias)
        white = rng.standard_normal((n, 3)) * (density / np.sqrt(dt))
        drive = rng.standard_normal((n, 3))
        if self.correlation_time is None:
            keep, step = np.ones(3), walk * np.sqrt(dt)
        else:
            tau = np.asarray(self.correlation_time)
            keep = np.exp(-dt / tau)
            step = walk * np.sqrt(tau / 2.0 * (1.0 - np.exp(-2.0 * dt / tau)))
        bias = np.zeros((n, 3))  # b_0 = 0, b_k = keep b_{k-1} + step v_{k-1}: a first-order recursive filter
        for axis in range(3):
            bias[1:, axis] = lfilter([1.0], [1.0, -keep[axis]], step[axis] * drive[:-1, axis])
        return turn_on + bias + white


@dataclass(frozen=True)
class ImuFigures:
    """A gyroscope's and an accelerometer's figures."""

    gyro: SensorFigures = SensorFigures()
    accel: SensorFigures = SensorFigures()


def _same(value: float) -> Axes:
    return (value, value, value)


PRESETS: dict[str, ImuFigures] = {
    # RotorS's gazebo_imu_plugin.h defaults "for the ADIS16448 IMU" (kDefaultAdis...): gyroscope noise density
    # 0.000339198, bias random walk 0.000038765, correlation time 1000 s, turn-on 0.0087; accelerometer 0.004,
    # 0.006, 300 s, 0.196
    "adis16448": ImuFigures(
        gyro=SensorFigures(_same(0.000339198), _same(0.000038765), _same(1000.0), _same(0.0087)),
        accel=SensorFigures(_same(0.004), _same(0.006), _same(300.0), _same(0.196)),
    ),
    # PX4's Gazebo Classic iris model (Tools/simulation/gazebo-classic/sitl_gazebo-classic/models/iris/iris.sdf),
    # its rotors_gazebo_imu_plugin block
    "px4-sitl": ImuFigures(
        gyro=SensorFigures(_same(0.00018665), _same(3.8785e-05), _same(1000.0), _same(0.0087)),
        accel=SensorFigures(_same(0.00186), _same(0.006), _same(300.0), _same(0.196)),
    ),
}
"""IMU presets by name, each from a public source (cited above each)."""
