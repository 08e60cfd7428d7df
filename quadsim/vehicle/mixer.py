"""Plus-configuration mixer: body wrench [T, tau_x, tau_y, tau_z] <-> rotor thrusts [T1, T2, T3, T4].

Thesis Eq. 2.28-2.31, with rotor 1 on -x, 2 on +y, 3 on +x, 4 on -y::

    T     = T1 + T2 + T3 + T4
    tau_x = d (T2 - T4)
    tau_y = d (T1 - T3)
    tau_z = Cd (-T1 + T2 - T3 + T4)

In a plus layout the wrench splits into two independent rotor pairs: pair (1, 3) carries pitch, pair (2, 4)
carries roll, and yaw and collective thrust set how the total is shared between the pairs. ``allocate`` uses
that structure to saturate with priorities: roll and pitch torque are kept first (losing them loses the
vehicle), then collective thrust, and yaw torque is given up first.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quadsim.vehicle.params import VehicleParams

THRUSTS = struct.Struct("4d")
"""Four rotor thrusts as packed into a float64 buffer."""
SATURATION_TOLERANCE = 1e-9
"""N: a request beyond the limits by less than this (round-off) is met at the limit without counting as clipped."""


def byte_view(array: np.ndarray) -> memoryview:
    """The bytes of a C-contiguous float64 array, for ``struct`` to pack rows straight into (the loop's arrays)."""
    buffer: Any = array  # numpy's stubs declare the buffer protocol only from Python 3.12 on
    return memoryview(buffer).cast("B")


@dataclass(frozen=True)
class Mixer:
    """Wrench/thrust conversion for one vehicle.

    Attributes:
        arm: d, m.
        yaw_coeff: Cd, m.
        thrust_min, thrust_max: per-rotor limits, N.
    """

    arm: float
    yaw_coeff: float
    thrust_min: float
    thrust_max: float
    _inverse: np.ndarray = field(init=False, repr=False, compare=False)
    _per_pair: float = field(init=False, repr=False, compare=False)  # 1 / (2 d), 1/m
    _per_yaw: float = field(init=False, repr=False, compare=False)  # 1 / (4 Cd), 1/m

    @classmethod
    def from_params(cls, params: VehicleParams) -> Mixer:
        return cls(params.arm, params.yaw_coeff, params.thrust_min, params.thrust_max)

    @property
    def matrix(self) -> np.ndarray:
        """M (4x4) with wrench = M @ thrusts."""
        d, c = self.arm, self.yaw_coeff
        return np.array([
            [1.0, 1.0, 1.0, 1.0],
            [0.0, d, 0.0, -d],
            [d, 0.0, -d, 0.0],
            [-c, c, -c, c],
        ])

    def wrench(self, thrusts: np.ndarray) -> np.ndarray:
        """Body wrench [T, tau_x, tau_y, tau_z] (N, N m) produced by rotor thrusts (N), shape (..., 4)."""
        return np.asarray(thrusts) @ self.matrix.T

    def thrusts(self, wrench: np.ndarray) -> np.ndarray:
        """Rotor thrusts (N) that produce a wrench exactly, ignoring limits; shape (..., 4)."""
        return np.asarray(wrench) @ np.linalg.inv(self.matrix).T

    def __post_init__(self) -> None:
        object.__setattr__(self, "_inverse", np.linalg.inv(self.matrix))
        object.__setattr__(self, "_per_pair", 1.0 / (2.0 * self.arm))
        object.__setattr__(self, "_per_yaw", 1.0 / (4.0 * self.yaw_coeff))

    def allocate(self, wrench: np.ndarray, out: np.ndarray | None = None) -> tuple[np.ndarray, bool]:
        """Rotor thrusts within [thrust_min, thrust_max] for a wrench, and whether it had to clip.

        When the wrench is out of reach, roll and pitch torque are kept (each clipped only if a rotor pair cannot
        produce it at all), then as much of the collective thrust as those leave room for, then yaw torque.

        Args:
            wrench: [T, tau_x, tau_y, tau_z] in N and N m.
            out: optional array of 4 to write the thrusts into.
        Returns:
            (thrusts in N, saturated) where saturated is True when the delivered wrench differs from the request
            by more than round-off (``SATURATION_TOLERANCE``).
        Raises:
            ValueError: for a non-finite wrench (there is no meaningful allocation).
        """
        if out is None:
            out = np.empty(4)
        saturated = self.allocate_into(wrench, byte_view(out), 0)
        return out, saturated

    def allocate_into(self, wrench, buffer: memoryview, offset: int) -> bool:
        """``allocate`` packing the four thrusts (float64) at byte ``offset`` of ``buffer``; returns saturated.

        The loop's hot path: in a plus layout the exact thrusts are a quarter of the collective thrust, shared by the
        pairs as yaw asks and split within each pair by its torque (``T1 = T/4 - tau_z/(4 Cd) + tau_y/(2 d)``, ...),
        a few float operations where a 4x4 matrix product through numpy costs several times more.
        """
        if type(wrench) is np.ndarray:
            wrench = wrench.tolist()
        T, tau_x, tau_y, tau_z = wrench
        quarter, yaw = 0.25 * T, tau_z * self._per_yaw
        a, b = tau_y * self._per_pair, tau_x * self._per_pair
        t1, t2, t3, t4 = quarter - yaw + a, quarter + yaw + b, quarter - yaw - a, quarter + yaw - b
        lo, hi = self.thrust_min, self.thrust_max
        if lo <= t1 <= hi and lo <= t2 <= hi and lo <= t3 <= hi and lo <= t4 <= hi:  # NaN fails the test
            THRUSTS.pack_into(buffer, offset, t1, t2, t3, t4)
            return False
        thrusts, saturated = self._saturate(wrench)
        THRUSTS.pack_into(buffer, offset, *thrusts)
        return saturated

    def _saturate(self, wrench) -> tuple[tuple[float, float, float, float], bool]:
        """The prioritized allocation of a wrench that the rotors cannot deliver exactly (see ``allocate``)."""
        T, tau_x, tau_y, tau_z = map(float, wrench)
        if not math.isfinite(T + tau_x + tau_y + tau_z):
            raise ValueError(f"non-finite wrench {[T, tau_x, tau_y, tau_z]}")
        lo, hi = self.thrust_min, self.thrust_max
        half_span = 0.5 * (hi - lo)
        saturated = False
        tol = SATURATION_TOLERANCE

        # 1. roll and pitch: half-differences within each pair.
        a = tau_y / (2.0 * self.arm)  # pair (1, 3): T1 = h13 + a, T3 = h13 - a
        b = tau_x / (2.0 * self.arm)  # pair (2, 4): T2 = h24 + b, T4 = h24 - b
        if a > half_span or a < -half_span:
            saturated = saturated or abs(a) > half_span + tol
            a = half_span if a > 0 else -half_span
        if b > half_span or b < -half_span:
            saturated = saturated or abs(b) > half_span + tol
            b = half_span if b > 0 else -half_span
        abs_a, abs_b = abs(a), abs(b)
        lo13, hi13 = lo + abs_a, hi - abs_a  # range of the pair mean h13 that keeps both rotors in limits
        lo24, hi24 = lo + abs_b, hi - abs_b

        # 2. collective thrust: T = 2 (h13 + h24).
        T_lo, T_hi = 2.0 * (lo13 + lo24), 2.0 * (hi13 + hi24)
        if T < T_lo:
            T, saturated = T_lo, saturated or T < T_lo - tol
        elif T > T_hi:
            T, saturated = T_hi, saturated or T > T_hi + tol

        # 3. yaw: h13 = T/4 - delta, h24 = T/4 + delta, tau_z = 4 Cd delta.
        quarter = 0.25 * T
        delta = tau_z / (4.0 * self.yaw_coeff)
        delta_lo = max(quarter - hi13, lo24 - quarter)
        delta_hi = min(quarter - lo13, hi24 - quarter)
        if delta < delta_lo:
            delta, saturated = delta_lo, saturated or delta < delta_lo - tol
        elif delta > delta_hi:
            delta, saturated = delta_hi, saturated or delta > delta_hi + tol

        h13, h24 = quarter - delta, quarter + delta
        # the limits hold exactly (the sums above leave rounding of order 1e-16 N either side)
        thrusts = (min(max(h13 + a, lo), hi), min(max(h24 + b, lo), hi), min(max(h13 - a, lo), hi),
                   min(max(h24 - b, lo), hi))
        return thrusts, saturated


def wrench_of(f1: float, f2: float, f3: float, f4: float, arm: float,
              yaw_coeff: float) -> tuple[float, float, float, float]:
    """Scalar form of ``Mixer.wrench`` for hot loops: [T, tau_x, tau_y, tau_z] of rotor thrusts (N)."""
    return (f1 + f2 + f3 + f4, arm * (f2 - f4), arm * (f1 - f3), yaw_coeff * (-f1 + f2 - f3 + f4))
