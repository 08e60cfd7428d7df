"""Reference trajectories: what the vehicle is asked to do, as a full 12-state and a wrench over time.

A scenario names targets for some of the axes x, y, z (m), phi, theta, psi (rad) at waypoint times; the rest of
the state reference is derived so that it is consistent with the hover model (its differential flatness):

* an attitude that is not referenced follows the reference's acceleration at the reference's heading:
  ``theta = xddot_h / g``, ``phi = -yddot_h / g`` with ``[xddot_h, yddot_h] = Rz(-psi) [xddot, yddot]`` the
  acceleration in the heading frame (with rates and torques from the higher derivatives);
* a position that is not referenced is *free*: its position error is not regulated. Its velocity reference is
  zero, unless the matching attitude is referenced, in which case the velocity is the one that attitude implies
  (``ydot = -g * integral(phi)``, ``xdot = g * integral(theta)``, rotated by the heading when x and y are both
  free): a roll doublet with y free is then a sideways hop that the controller does not fight;
* z and psi that are not referenced are free with zero rate;
* the thrust reference is ``m (g + zddot)``, the torque references ``J`` times the angular accelerations.

Everything is sampled on a uniform grid once, before the flight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from quadsim.vehicle import state as S
from quadsim.vehicle.params import VehicleParams

if TYPE_CHECKING:
    from quadsim.scenario import ReferenceSpec


Signal = tuple[np.ndarray, np.ndarray, np.ndarray]
"""(value, first derivative, second derivative) of an axis at sample times."""


def cumulative_trapezoid(y: np.ndarray, dx: float) -> np.ndarray:
    """The running trapezoidal integral of samples y spaced dx apart, starting at 0 (as scipy's with initial=0,
    the same operations in the same order, without importing scipy.integrate)."""
    out = np.empty_like(y, dtype=float)
    out[0] = 0.0
    np.cumsum(dx * (y[1:] + y[:-1]) / 2.0, out=out[1:])
    return out


@dataclass(frozen=True)
class KeyframeAxis:
    """One axis's targets at keyframe times, interpolated between them.

    ``linear`` ramps between keyframes (the thesis's profiles), ``smooth`` moves rest-to-rest with a quintic
    (minimum-jerk) blend in each segment, ``step`` holds each value until the next keyframe, ``spline`` passes
    through every keyframe on one quintic spline (four continuous derivatives: acceleration for the attitude, jerk
    and snap for its rates and torques), starting and ending at rest, so that a dense path from a planner or a
    log is flown as the smooth curve it samples. Before the first and after the last keyframe the value is held.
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
        if self.interpolation == "spline":
            curve = self._spline()
            held = np.clip(t, times[0], times[-1])
            return curve(held), np.where(inside, curve(held, 1), 0.0), np.where(inside, curve(held, 2), 0.0)
        # smooth: s(u) = 10u^3 - 15u^4 + 6u^5, zero velocity and acceleration at both ends of every segment
        s = u**3 * (10 - 15 * u + 6 * u**2)
        ds = 30 * u**2 * (1 - u) ** 2
        dds = 60 * u * (1 - u) * (1 - 2 * u)
        return v0 + dv * s, np.where(inside, dv * ds / span, 0.0), np.where(inside, dv * dds / span**2, 0.0)


    def jerk(self, t: np.ndarray) -> np.ndarray:
        """The third derivative at times t (s): exact for every interpolation (zero where it ramps or steps)."""
        times, values = np.asarray(self.times), np.asarray(self.values)
        if len(times) == 1 or self.interpolation in ("step", "linear"):
            return np.zeros_like(t)
        inside = (t >= times[0]) & (t < times[-1])
        if self.interpolation == "spline":
            return np.where(inside, self._spline()(np.clip(t, times[0], times[-1]), 3), 0.0)
        seg = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
        span, dv = times[seg + 1] - times[seg], values[seg + 1] - values[seg]
        u = np.clip((t - times[seg]) / span, 0.0, 1.0)
        return np.where(inside, dv * 60 * (1 - 6 * u + 6 * u**2) / span**3, 0.0)

    def _spline(self):
        """The quintic interpolating spline, at rest (zero velocity and acceleration) at both ends."""
        from scipy.interpolate import make_interp_spline  # scipy.interpolate only for the paths that use it

        at_rest = [(1, 0.0), (2, 0.0)]
        return make_interp_spline(self.times, self.values, k=5, bc_type=(at_rest, at_rest))


@dataclass(frozen=True)
class FigureEight:
    """A horizontal figure-eight added to x and y: ``x = Lx/2 sin(s)``, ``y = Ly/2 sin(2 s)``, turned by ``rotation``.

    The phase s(t) speeds up smoothly over ``ramp`` seconds from ``start``, runs ``cycles`` loops of ``period``
    seconds, and slows down to rest over another ``ramp`` seconds, so the motion starts and ends at rest at the
    centre with continuous acceleration.

    Attributes:
        start: s; period: s per loop; cycles: number of loops; size: (Lx, Ly) full extents in m; ramp: s;
        rotation: rad, the figure turned about the vertical axis (counter-clockwise seen from above).
    """

    start: float
    period: float
    cycles: float
    size: tuple[float, float]
    ramp: float
    rotation: float = 0.0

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
        s[fall], ds[fall], dds[fall] = (total - w * tr * (v**3 - v**4 / 2), w * (3 * v**2 - 2 * v**3),
                                        -w * 6 * v * (1 - v) / tr)
        s[t >= self.end] = total
        return s, ds, dds

    def jerk(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) third derivatives (m/s^3) at times t, exact."""
        s, ds, dds = self._phase(t)
        w, tr = 2.0 * math.pi / self.period, self.ramp
        d3s = np.zeros_like(t)
        rise = (t >= self.start) & (t < self.start + tr)
        fall = (t >= self.end - tr) & (t < self.end)
        d3s[rise] = w * 6 * (1 - 2 * (t[rise] - self.start) / tr) / tr**2
        d3s[fall] = w * 6 * (1 - 2 * (self.end - t[fall]) / tr) / tr**2
        ax, ay = self.size[0] / 2.0, self.size[1] / 2.0
        jx = ax * (-np.cos(s) * ds**3 - 3 * np.sin(s) * ds * dds + np.cos(s) * d3s)
        jy = ay * (-8 * np.cos(2 * s) * ds**3 - 12 * np.sin(2 * s) * ds * dds + 2 * np.cos(2 * s) * d3s)
        c, r = math.cos(self.rotation), math.sin(self.rotation)
        return c * jx - r * jy, r * jx + c * jy

    def sample(self, t: np.ndarray) -> tuple[Signal, Signal]:
        """((x, xdot, xddot), (y, ydot, yddot)) offsets at times t."""
        s, ds, dds = self._phase(t)
        ax, ay = self.size[0] / 2.0, self.size[1] / 2.0
        x = (ax * np.sin(s), ax * np.cos(s) * ds, ax * (-np.sin(s) * ds**2 + np.cos(s) * dds))
        y = (ay * np.sin(2 * s), 2 * ay * np.cos(2 * s) * ds,
             ay * (-4 * np.sin(2 * s) * ds**2 + 2 * np.cos(2 * s) * dds))
        if self.rotation == 0.0:
            return x, y
        c, r = math.cos(self.rotation), math.sin(self.rotation)
        return ((c * x[0] - r * y[0], c * x[1] - r * y[1], c * x[2] - r * y[2]),
                (r * x[0] + c * y[0], r * x[1] + c * y[1], r * x[2] + c * y[2]))


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A reference sampled on a uniform grid.

    Attributes:
        t: (K,) times, s, ``t[k] = k * dt``.
        x: (K, 12) reference state (thesis order). Entries listed in ``free`` are not regulated.
        u: (K, 4) reference wrench [T, tau_x, tau_y, tau_z] (N, N m).
        referenced: the axes the scenario names (the ones metrics score).
        free: state indices whose error controllers ignore (positions of unreferenced x, y, z, psi).
        acceleration: (K, 3) the reference position's acceleration, m/s^2, world frame (the signals' own, exact).
        jerk: (K, 3) its derivative, m/s^3: exact for a referenced axis; a free axis's (one that follows the
            attitude references, or none) is its acceleration differentiated numerically.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    referenced: tuple[str, ...]
    free: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray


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

    def _axis(self, name: str, t: np.ndarray) -> Signal | None:
        signal = self.axes[name].sample(t) if name in self.axes else None
        if self.figure_eight is not None and name in ("x", "y"):
            extra = self.figure_eight.sample(t)[0 if name == "x" else 1]
            signal = extra if signal is None else (signal[0] + extra[0], signal[1] + extra[1], signal[2] + extra[2])
        return signal

    def _jerk(self, name: str, t: np.ndarray) -> np.ndarray | None:
        """A referenced axis's third derivative (its keyframes' and the figure-eight's), or None if not referenced."""
        jerk = self.axes[name].jerk(t) if name in self.axes else None
        if self.figure_eight is not None and name in ("x", "y"):
            extra = self.figure_eight.jerk(t)[0 if name == "x" else 1]
            jerk = extra if jerk is None else jerk + extra
        return jerk

    def sample(self, dt: float, n: int) -> Trajectory:
        """The reference at t = k dt for k = 0..n-1 (s).

        Raises ValueError for a reference whose derived entries are not defined (see ``_horizontal``).
        """
        t = np.arange(n) * dt
        g = self.params.gravity
        Jx, Jy, Jz = self.params.inertia
        x = np.zeros((n, S.NX))
        u = np.zeros((n, S.NU))
        signals = {a: self._axis(a, t) for a in S.AXES}

        def grad(v: np.ndarray) -> np.ndarray:
            return np.gradient(v, dt) if n > 1 else np.zeros_like(v)

        if signals["psi"] is not None:
            x[:, S.PSI], x[:, S.PSIDOT], psi_acc = signals["psi"]
            u[:, 3] = Jz * psi_acc
        psi = x[:, S.PSI]
        ax, ay = self._horizontal(signals, x, psi, dt)
        if signals["z"] is not None:
            x[:, S.Z], x[:, S.ZDOT], az = signals["z"]
        else:
            az = np.zeros(n)
        u[:, 0] = self.params.mass * (g + az)

        # the attitude the horizontal acceleration needs at the reference's heading: in the heading frame
        # xddot = g theta and yddot = -g phi (thesis Eq. 2.47)
        c, s = np.cos(psi), np.sin(psi)
        implied = {"theta": (c * ax + s * ay) / g, "phi": (s * ax - c * ay) / g}
        for angle, J, col in (("theta", Jy, 2), ("phi", Jx, 1)):
            i = S.AXIS_INDEX[angle]
            signal = signals[angle]
            if signal is not None:
                x[:, i], x[:, i + 1], angle_acc = signal
            else:
                x[:, i] = implied[angle]
                x[:, i + 1] = grad(x[:, i])
                angle_acc = grad(x[:, i + 1])
            u[:, col] = J * angle_acc
        acceleration = np.column_stack([ax, ay, az])
        columns = []
        for k, axis in enumerate(("x", "y", "z")):
            exact = self._jerk(axis, t) if signals[axis] is not None else None
            columns.append(exact if exact is not None else grad(acceleration[:, k]))  # a free axis's: differentiated
        jerk = np.column_stack(columns)
        return Trajectory(t=t, x=x, u=u, referenced=self.referenced, free=self.free, acceleration=acceleration,
                          jerk=jerk)

    def _horizontal(self, signals, x: np.ndarray, psi: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """World-frame horizontal accelerations (m/s^2), writing x, y and their velocities into ``x``.

        A referenced position is its own signal. A free position follows the attitude references: the acceleration
        a referenced roll or pitch implies at the reference's heading (``yddot = -g phi`` in the heading frame), or
        none. When only one of x and y is free its acceleration is defined by the attitude on its own axis alone,
        which holds only at heading 0: a turning heading with one free axis and its attitude referenced is refused.
        """
        g, n = self.params.gravity, len(psi)
        acc = {}
        for axis in ("x", "y"):
            sig = signals[axis]
            if sig is not None:
                i = S.AXIS_INDEX[axis]
                x[:, i], x[:, i + 1], acc[axis] = sig
        theta, phi = signals["theta"], signals["phi"]
        tilt_x = g * theta[0] if theta is not None else np.zeros(n)  # heading-frame accelerations they imply
        tilt_y = -g * phi[0] if phi is not None else np.zeros(n)
        free = [a for a in ("x", "y") if a not in acc]
        if len(free) == 2:
            c, s = np.cos(psi), np.sin(psi)
            acc["x"], acc["y"] = c * tilt_x - s * tilt_y, s * tilt_x + c * tilt_y
        elif len(free) == 1:
            axis = free[0]
            own = theta if axis == "x" else phi
            if own is not None and np.any(psi != 0.0):
                raise ValueError(f"{axis} is free and {'theta' if axis == 'x' else 'phi'} is referenced, which "
                                 f"defines {axis}'s motion only at heading 0, but psi is referenced and not 0; "
                                 "reference both x and y, or neither")
            acc[axis] = tilt_x if axis == "x" else tilt_y
        for axis in free:
            i = S.AXIS_INDEX[axis]
            x[:, i + 1] = cumulative_trapezoid(acc[axis], dt)
            x[:, i] = cumulative_trapezoid(x[:, i + 1], dt)
        return acc["x"], acc["y"]

    def initial_state(self) -> np.ndarray:
        """At rest at the reference's t = 0 position and attitude (thesis state)."""
        x0 = np.zeros(S.NX)
        t0 = np.zeros(1)
        for axis in S.AXES:
            sig = self._axis(axis, t0)
            if sig is not None:
                x0[S.AXIS_INDEX[axis]] = sig[0][0]
        return x0


def build_reference(spec: ReferenceSpec, params: VehicleParams) -> Reference:
    """The scenario's reference: each axis through the waypoints that name it, plus a figure-eight.

    An axis interpolates between the waypoints that name it, holds its first value before the first of them and
    its last value after the last; waypoints that do not name it do not affect it.
    """
    axes: dict[str, KeyframeAxis] = {}
    for axis in S.AXES:
        named = [(w.t, getattr(w, axis)) for w in spec.waypoints if getattr(w, axis) is not None]
        if named:
            times, values = zip(*named)
            axes[axis] = KeyframeAxis(tuple(times), tuple(values), spec.interpolation)
    eight = None
    if spec.figure_eight is not None:
        f = spec.figure_eight
        eight = FigureEight(f.start, f.period, f.cycles, (f.size[0], f.size[1]), f.ramp or f.period / 2, f.rotation)
    return Reference(axes=axes, figure_eight=eight, params=params)
