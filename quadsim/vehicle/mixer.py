"""The mixer: body wrench [T, tau_x, tau_y, tau_z] <-> rotor thrusts [T1, T2, T3, T4], built from the rotor sites.

A rotor at body (x, y) whose thrust T points along body z adds (y T, -x T) to (tau_x, tau_y), and its reaction
torque s Cd T about z (s = +1 or -1 by its spin, the sign of its actuator's yaw gear). quadsim's vehicles have
their rotors in two opposite pairs, rotors 1 and 3 and rotors 2 and 4 (``quadsim.vehicle.params``), each pair
spinning one way. A pair's roll and pitch torque then depend only on the difference of its two thrusts::

    T              = T1 + T2 + T3 + T4
    (tau_x, tau_y) = v13 (T1 - T3) + v24 (T2 - T4)     v13 = (y1, -x1), v24 = (y2, -x2)   (m)
    tau_z          = Cd (s1 T1 + s2 T2 + s3 T3 + s4 T4)

In the thesis's plus layout (rotor 1 on -x, 2 on +y, 3 on +x, 4 on -y, s = -, +, -, +) v13 = (0, d) and
v24 = (d, 0), which is Eq. 2.28-2.31 term for term (and to the bit: the zero terms add exact zeros)::

    tau_x = d (T2 - T4)    tau_y = d (T1 - T3)    tau_z = Cd (-T1 + T2 - T3 + T4)

In the X layout of most quadrotors the pairs are the diagonals and each pair's difference gives roll and pitch
together. Either way the wrench splits into two independent rotor-pair differences, and yaw and collective thrust
set how the total is shared between the pairs. ``allocate`` uses that structure to saturate with priorities:
each pair's difference is kept first (roll and pitch: losing them loses the vehicle), then collective thrust,
and yaw torque is given up first.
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

Pair = tuple[float, float]


def byte_view(array: np.ndarray) -> memoryview:
    """The bytes of a C-contiguous float64 array, for ``struct`` to pack rows straight into (the loop's arrays)."""
    buffer: Any = array  # numpy's stubs declare the buffer protocol only from Python 3.12 on
    return memoryview(buffer).cast("B")


def _unsigned_zero(value: float) -> float:
    """``value`` with a negative zero made positive (so that the plus layout's zero terms are the +0.0 the thesis's
    formulas have, and results stay bit-identical to them)."""
    return value + 0.0


@dataclass(frozen=True)
class Mixer:
    """Wrench/thrust conversion for one vehicle with its rotors in two opposite pairs (1, 3) and (2, 4).

    Attributes:
        pair13, pair24: (tau_x, tau_y) per newton of thrust difference T1 - T3, and of T2 - T4 (v13, v24), m.
        yaw_coeff: Cd, reaction torque about body z per newton of rotor thrust, m.
        yaw_signs: s1..s4, the sign of each rotor's reaction torque about body z (+1 or -1; s1 = s3 = -s2 = -s4).
        thrust_min, thrust_max: per-rotor limits, N.
    """

    pair13: Pair
    pair24: Pair
    yaw_coeff: float
    yaw_signs: tuple[float, float, float, float]
    thrust_min: float
    thrust_max: float
    _solve13: Pair = field(init=False, repr=False, compare=False)  # unit normal to v24, 1
    _solve24: Pair = field(init=False, repr=False, compare=False)  # unit normal to v13, 1
    _twice13: float = field(init=False, repr=False, compare=False)  # 2 v13 . n13, m
    _twice24: float = field(init=False, repr=False, compare=False)  # 2 v24 . n24, m
    _per13: Pair = field(init=False, repr=False, compare=False)  # n13 / (2 v13 . n13), 1/m
    _per24: Pair = field(init=False, repr=False, compare=False)
    _per_yaw: float = field(init=False, repr=False, compare=False)  # s2 / (4 Cd), 1/m

    @classmethod
    def from_params(cls, params: VehicleParams) -> Mixer:
        """The mixer of a vehicle: its pairs' torque arms from the rotor sites, its spins from the yaw gears."""
        p = params.rotor_positions
        return cls(pair_arm(p[0], p[2]), pair_arm(p[1], p[3]), params.yaw_coeff, params.yaw_signs,
                   params.thrust_min, params.thrust_max)

    @property
    def matrix(self) -> np.ndarray:
        """M (4x4) with wrench = M @ thrusts."""
        (ax, ay), (bx, by), c = self.pair13, self.pair24, self.yaw_coeff
        s1, s2, s3, s4 = self.yaw_signs
        return np.array([
            [1.0, 1.0, 1.0, 1.0],
            [ax, bx, 0.0 - ax, 0.0 - bx],
            [ay, by, 0.0 - ay, 0.0 - by],
            [s1 * c, s2 * c, s3 * c, s4 * c],
        ])

    def wrench(self, thrusts: np.ndarray) -> np.ndarray:
        """Body wrench [T, tau_x, tau_y, tau_z] (N, N m) produced by rotor thrusts (N), shape (..., 4)."""
        return np.asarray(thrusts) @ self.matrix.T

    def thrusts(self, wrench: np.ndarray) -> np.ndarray:
        """Rotor thrusts (N) that produce a wrench exactly, ignoring limits; shape (..., 4)."""
        return np.asarray(wrench) @ np.linalg.inv(self.matrix).T

    def __post_init__(self) -> None:
        (ax, ay), (bx, by) = self.pair13, self.pair24
        if abs(ax * by - ay * bx) <= 1e-9 * (math.hypot(ax, ay) * math.hypot(bx, by)):
            raise ValueError("the rotor pairs (1, 3) and (2, 4) lie on one line: they cannot give both roll and "
                             "pitch torque")
        # unit normals: n13 is normal to v24 (so n13 . tau sees only pair (1, 3)), n24 normal to v13
        n13 = _normal(self.pair24, self.pair13)
        n24 = _normal(self.pair13, self.pair24)
        twice13, twice24 = 2.0 * (ax * n13[0] + ay * n13[1]), 2.0 * (bx * n24[0] + by * n24[1])
        object.__setattr__(self, "_solve13", n13)
        object.__setattr__(self, "_solve24", n24)
        object.__setattr__(self, "_twice13", twice13)
        object.__setattr__(self, "_twice24", twice24)
        object.__setattr__(self, "_per13", (n13[0] * (1.0 / twice13), n13[1] * (1.0 / twice13)))
        object.__setattr__(self, "_per24", (n24[0] * (1.0 / twice24), n24[1] * (1.0 / twice24)))
        object.__setattr__(self, "_per_yaw", self.yaw_signs[1] * (1.0 / (4.0 * self.yaw_coeff)))

    def allocate(self, wrench: np.ndarray, out: np.ndarray | None = None) -> tuple[np.ndarray, bool]:
        """Rotor thrusts within [thrust_min, thrust_max] for a wrench, and whether it had to clip.

        When the wrench is out of reach, roll and pitch torque are kept (each pair's thrust difference clipped only if
        the pair cannot produce it at all), then as much of the collective thrust as those leave room for, then yaw
        torque.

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

        The loop's hot path: the exact thrusts are a quarter of the collective thrust, shared by the pairs as yaw
        asks and split within each pair by its torque (``T1 = T/4 - y + a``, ``T3 = T/4 - y - a``,
        ``T2 = T/4 + y + b``, ``T4 = T/4 + y - b``), a few float operations where a 4x4 matrix product through
        numpy costs several times more.
        """
        if type(wrench) is np.ndarray:
            wrench = wrench.tolist()
        t1, t2, t3, t4 = self._exact(*wrench)
        lo, hi = self.thrust_min, self.thrust_max
        if lo <= t1 <= hi and lo <= t2 <= hi and lo <= t3 <= hi and lo <= t4 <= hi:  # NaN fails the test
            THRUSTS.pack_into(buffer, offset, t1, t2, t3, t4)
            return False
        thrusts, saturated = self._saturate(wrench)
        THRUSTS.pack_into(buffer, offset, *thrusts)
        return saturated

    def _exact(self, T, tau_x, tau_y, tau_z):
        """The four thrusts that give a wrench exactly, limits aside (floats, or arrays of wrenches' entries)."""
        quarter, yaw = 0.25 * T, tau_z * self._per_yaw
        (p13x, p13y), (p24x, p24y) = self._per13, self._per24
        a, b = tau_x * p13x + tau_y * p13y, tau_x * p24x + tau_y * p24y
        return quarter - yaw + a, quarter + yaw + b, quarter - yaw - a, quarter + yaw - b

    def allocate_rows(self, wrenches: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``allocate_into`` of many wrenches (B, 4) into ``out`` (B, 4), the exact thrusts by the same float
        operations (``_exact``); returns the indices of the rows whose exact thrusts leave the limits (or are
        not finite), which are left for ``allocate_into`` to saturate one by one."""
        out[:, 0], out[:, 1], out[:, 2], out[:, 3] = self._exact(*wrenches.T)
        inside = ((out >= self.thrust_min) & (out <= self.thrust_max)).all(axis=1)  # NaN fails the test
        return np.flatnonzero(~inside)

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
        (n13x, n13y), (n24x, n24y) = self._solve13, self._solve24
        a = (tau_x * n13x + tau_y * n13y) / self._twice13  # pair (1, 3): T1 = h13 + a, T3 = h13 - a
        b = (tau_x * n24x + tau_y * n24y) / self._twice24  # pair (2, 4): T2 = h24 + b, T4 = h24 - b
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

        # 3. yaw: h13 = T/4 - delta, h24 = T/4 + delta, tau_z = 4 s2 Cd delta.
        quarter = 0.25 * T
        delta = tau_z / (4.0 * self.yaw_coeff) * self.yaw_signs[1]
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


    def wrench_of(self, f1: float, f2: float, f3: float, f4: float) -> tuple[float, float, float, float]:
        """Scalar form of ``wrench`` for hot loops: [T, tau_x, tau_y, tau_z] of rotor thrusts (N)."""
        (ax, ay), (bx, by), c = self.pair13, self.pair24, self.yaw_coeff
        s1, s2, s3, s4 = self.yaw_signs
        d13, d24 = f1 - f3, f2 - f4
        return (f1 + f2 + f3 + f4, ax * d13 + bx * d24, ay * d13 + by * d24,
                c * (s1 * f1 + s2 * f2 + s3 * f3 + s4 * f4))


def pair_arm(first, second) -> Pair:
    """v = (y, -x) of a rotor pair, from its two rotors' body positions (x, y, ...) (m): half their difference,
    so that the pair's (tau_x, tau_y) is v (T_first - T_second)."""
    hx, hy = 0.5 * (first[0] - second[0]), 0.5 * (first[1] - second[1])
    return _unsigned_zero(hy), _unsigned_zero(0.0 - hx)


def _normal(other: Pair, along: Pair) -> Pair:
    """The unit vector normal to ``other`` with a positive component along ``along``."""
    length = math.hypot(*other)
    nx, ny = -other[1] / length, other[0] / length
    if nx * along[0] + ny * along[1] < 0.0:
        nx, ny = -nx, -ny
    return _unsigned_zero(nx), _unsigned_zero(ny)
