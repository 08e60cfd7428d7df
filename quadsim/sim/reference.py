"""Reference trajectories: what the vehicle is asked to do, as a full 12-state and a wrench over time.

A scenario names targets for some of the axes x, y, z (m), phi, theta, psi (rad) at waypoint times; the rest of
the state reference is derived so that it is consistent with the hover model (its differential flatness):

* an attitude that is not referenced follows the reference's acceleration: ``theta = xddot / g``,
  ``phi = -yddot / g`` (with rates and torques from the higher derivatives);
* a position that is not referenced is *free*: its position error is not regulated. Its velocity reference is
  zero, unless the matching attitude is referenced, in which case the velocity is the one that attitude implies
  (``ydot = -g * integral(phi)``, ``xdot = g * integral(theta)``): a roll doublet with y free is then a sideways hop
  that the controller does not fight;
* z and psi that are not referenced are free with zero rate;
* the thrust reference is ``m (g + zddot)``, the torque references ``J`` times the angular accelerations.

Everything is sampled on a uniform grid once, before the flight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid

from quadsim.vehicle import state as S
from quadsim.vehicle.params import VehicleParams

INTERPOLATIONS = ("linear", "smooth", "step")


@dataclass(frozen=True)
class KeyframeAxis:
    """One axis's targets at keyframe times, interpolated between them.

    ``linear`` ramps between keyframes (the thesis's profiles), ``smooth`` moves rest-to-rest with a quintic
    (minimum-jerk) blend in each segment, ``step`` holds each value until the next keyframe. Before the first and
    after the last keyframe the value is held.
    """

    times: tuple[float, ...]
    values: tuple[float, ...]
    interpolation: str = "linear"

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(value, first derivative, second derivative) at times t (s)."""
        times, values = np.asarray(self.times), np.asarray(self.values)
        zero = np.zeros_like(t)
        if len(times) == 1:
            return np.full_like(t, values[0]), zero, zero.copy()
        seg = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
        t0, t1 = times[seg], times[seg + 1]
        v0, dv = values[seg], values[seg + 1] - values[seg]
        span = t1 - t0
        inside = (t >= times[0]) & (t < times[-1])
        u = np.clip((t - t0) / span, 0.0, 1.0)
        if self.interpolation == "step":
            held = np.where(t >= times[-1], values[-1], np.where(t < times[0], values[0], v0))
            return held, zero, zero.copy()
        if self.interpolation == "linear":
            return v0 + dv * u, np.where(inside, dv / span, 0.0), zero
        # smooth: s(u) = 10u^3 - 15u^4 + 6u^5, zero velocity and acceleration at both ends of every segment
        s = u**3 * (10 - 15 * u + 6 * u**2)
        ds = 30 * u**2 * (1 - u) ** 2
        dds = 60 * u * (1 - u) * (1 - 2 * u)
        return v0 + dv * s, np.where(inside, dv * ds / span, 0.0), np.where(inside, dv * dds / span**2, 0.0)


@dataclass(frozen=True)
class FigureEight:
    """A horizontal figure-eight added to x and y: ``x = Lx/2 sin(s)``, ``y = Ly/2 sin(2 s)``.

    The phase s(t) speeds up smoothly over ``ramp`` seconds from ``start``, runs ``cycles`` loops of ``period``
    seconds, and slows down to rest over another ``ramp`` seconds, so the motion starts and ends at rest at the
    centre with continuous acceleration.

    Attributes:
        start: s; period: s per loop; cycles: number of loops; size: (Lx, Ly) full extents in m; ramp: s.
    """

    start: float
    period: float
    cycles: float
    size: tuple[float, float]
    ramp: float

    @property
    def end(self) -> float:
        return self.start + self.cycles * self.period + self.ramp

    def _phase(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w, tr = 2.0 * math.pi / self.period, self.ramp
        total = 2.0 * math.pi * self.cycles
        s, ds, dds = np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)
        rise = (t >= self.start) & (t < self.start + tr)
        cruise = (t >= self.start + tr) & (t < self.end - tr)
        fall = (t >= self.end - tr) & (t < self.end)
        u = (t[rise] - self.start) / tr
        s[rise], ds[rise], dds[rise] = w * tr * (u**3 - u**4 / 2), w * (3 * u**2 - 2 * u**3), w * 6 * u * (1 - u) / tr
        s[cruise], ds[cruise] = w * (tr / 2 + t[cruise] - self.start - tr), w
        v = (self.end - t[fall]) / tr
        s[fall], ds[fall], dds[fall] = total - w * tr * (v**3 - v**4 / 2), w * (3 * v**2 - 2 * v**3), -w * 6 * v * (1 - v) / tr
        s[t >= self.end] = total
        return s, ds, dds

    def sample(self, t: np.ndarray) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
        """((x, xdot, xddot), (y, ydot, yddot)) offsets at times t."""
        s, ds, dds = self._phase(t)
        ax, ay = self.size[0] / 2.0, self.size[1] / 2.0
        x = (ax * np.sin(s), ax * np.cos(s) * ds, ax * (-np.sin(s) * ds**2 + np.cos(s) * dds))
        y = (ay * np.sin(2 * s), 2 * ay * np.cos(2 * s) * ds, ay * (-4 * np.sin(2 * s) * ds**2 + 2 * np.cos(2 * s) * dds))
        return x, y


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A reference sampled on a uniform grid.

    Attributes:
        t: (K,) times, s, ``t[k] = k * dt``.
        x: (K, 12) reference state (thesis order). Entries listed in ``free`` are not regulated.
        u: (K, 4) reference wrench [T, tau_x, tau_y, tau_z] (N, N m).
        referenced: the axes the scenario names (the ones metrics score).
        free: state indices whose error controllers ignore (positions of unreferenced x, y, z, psi).
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    referenced: tuple[str, ...]
    free: np.ndarray


@dataclass(frozen=True)
class Reference:
    """The axes a scenario references and how, and the vehicle whose model the derived entries follow."""

    axes: dict[str, KeyframeAxis]
    figure_eight: FigureEight | None
    params: VehicleParams

    @property
    def referenced(self) -> tuple[str, ...]:
        named = set(self.axes) | ({"x", "y"} if self.figure_eight else set())
        return tuple(a for a in S.AXES if a in named)

    @property
    def free(self) -> np.ndarray:
        ref = self.referenced
        return np.array([S.AXIS_INDEX[a] for a in ("x", "y", "z", "psi") if a not in ref], dtype=int)

    def _axis(self, name: str, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        signal = self.axes[name].sample(t) if name in self.axes else None
        if self.figure_eight is not None and name in ("x", "y"):
            extra = self.figure_eight.sample(t)[0 if name == "x" else 1]
            signal = extra if signal is None else tuple(a + b for a, b in zip(signal, extra))
        return signal

    def sample(self, dt: float, n: int) -> Trajectory:
        """The reference at t = k dt for k = 0..n-1 (s)."""
        t = np.arange(n) * dt
        g = self.params.gravity
        Jx, Jy, Jz = self.params.inertia
        x = np.zeros((n, S.NX))
        u = np.zeros((n, S.NU))
        signals = {a: self._axis(a, t) for a in S.AXES}

        def grad(v: np.ndarray) -> np.ndarray:
            return np.gradient(v, dt) if n > 1 else np.zeros_like(v)

        # translation, and the attitude each horizontal acceleration implies
        tilt = {"x": ("theta", 1.0), "y": ("phi", -1.0)}  # xddot = g theta, yddot = -g phi
        acc = {}
        for axis in ("x", "y", "z"):
            i = S.AXIS_INDEX[axis]
            sig = signals[axis]
            if sig is not None:
                x[:, i], x[:, i + 1], acc[axis] = sig
            elif axis in tilt and signals[tilt[axis][0]] is not None:
                angle = signals[tilt[axis][0]][0]
                acc[axis] = tilt[axis][1] * g * angle
                x[:, i + 1] = cumulative_trapezoid(acc[axis], dx=dt, initial=0.0)
                x[:, i] = x[0, i] + cumulative_trapezoid(x[:, i + 1], dx=dt, initial=0.0)
            else:
                acc[axis] = np.zeros(n)
        u[:, 0] = self.params.mass * (g + acc["z"])

        for axis, (angle, sign), J, col in (("x", tilt["x"], Jy, 2), ("y", tilt["y"], Jx, 1)):
            i = S.AXIS_INDEX[angle]
            sig = signals[angle]
            if sig is not None:
                x[:, i], x[:, i + 1], angle_acc = sig
            else:
                x[:, i] = sign * acc[axis] / g
                x[:, i + 1] = grad(x[:, i])
                angle_acc = grad(x[:, i + 1])
            u[:, col] = J * angle_acc
        if signals["psi"] is not None:
            x[:, S.PSI], x[:, S.PSIDOT], psi_acc = signals["psi"]
            u[:, 3] = Jz * psi_acc
        return Trajectory(t=t, x=x, u=u, referenced=self.referenced, free=self.free)

    def initial_state(self) -> np.ndarray:
        """At rest at the reference's t = 0 position and attitude (thesis state)."""
        x0 = np.zeros(S.NX)
        t0 = np.zeros(1)
        for axis in S.AXES:
            sig = self._axis(axis, t0)
            if sig is not None:
                x0[S.AXIS_INDEX[axis]] = sig[0][0]
        return x0
