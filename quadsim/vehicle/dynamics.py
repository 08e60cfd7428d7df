"""The thesis's nonlinear 6-DOF quadrotor model (Eq. 2.32-2.43, typos fixed) as an ODE, and an RK4 step.

The ODE's state is the rigid-body state ``s = [x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]``: world-frame
position (m) and velocity (m/s), ZYX Euler angles (rad) and body angular rates (rad/s). ``thesis_state`` maps it
to the thesis state order, with Euler rates from body rates by Eq. 2.9.

Equations (z up, thrust along body z, R = Rz(psi) Ry(theta) Rx(phi)):

    m [xddot, yddot, zddot] = T R e3 - m g e3 + F_wind
    [phidot, thetadot, psidot] = W(phi, theta) [p, q, r]               (Eq. 2.9, (2,3) entry -sin(phi))
    Jx pdot = tau_x + (Jy - Jz) q r
    Jy qdot = tau_y + (Jz - Jx) r p                                     (Eq. 2.40 prints (Jx - Jz))
    Jz rdot = tau_z + (Jx - Jy) p q

Drag (the k terms of Eq. 2.32-2.34) and rotor gyroscopic moments are neglected, as in the thesis; the plants add
RotorPy's rotor and frame aerodynamics when a scenario asks for them (``derivative_body`` takes any body force and
moment; ``quadsim.vehicle.aero``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from quadsim.vehicle.params import VehicleParams
from quadsim.vehicle.state import body_rates_to_euler_rates, euler_rates_to_body_rates


class RigidBodyODE:
    """The right-hand side of the ODE for one vehicle, with its constants bound once, and its RK4 step.

    Args:
        params: the vehicle (mass, inertia, gravity).
    """

    def __init__(self, params: VehicleParams):
        # floats here, arrays over the vehicles in a batch (``RigidBodyBatch``)
        self._m: Any = params.mass
        self._g: Any = params.gravity
        Jx, Jy, Jz = params.inertia
        self._inv_J: tuple[Any, Any, Any] = (1.0 / Jx, 1.0 / Jy, 1.0 / Jz)
        self._coupling: tuple[Any, Any, Any] = ((Jy - Jz) / Jx, (Jz - Jx) / Jy, (Jx - Jy) / Jz)
        self._sin: Callable[[Any], Any] = math.sin
        self._cos: Callable[[Any], Any] = math.cos

    def derivative(self, s: Sequence[float], wrench: Sequence[float],
                   force_W: Sequence[float] = (0.0, 0.0, 0.0)) -> tuple[float, ...]:
        """Time derivative of the rigid-body state ``s`` under a body wrench and a world-frame force.

        Args:
            s: [x, y, z, vx, vy, vz, phi, theta, psi, p, q, r] (m, m/s, rad, rad/s).
            wrench: [T, tau_x, tau_y, tau_z] (N, N m), body frame.
            force_W: external force on the centre of mass in the world frame, N (wind).
        """
        _, _, _, vx, vy, vz, phi, theta, psi, p, q, r = s
        T, tau_x, tau_y, tau_z = wrench
        m = self._m
        sf, cf = math.sin(phi), math.cos(phi)
        st, ct = math.sin(theta), math.cos(theta)
        sp, cp = math.sin(psi), math.cos(psi)
        Tm = T / m
        # Eq. 2.9 (corrected), sharing the trigonometry with the translation
        qr = sf * q + cf * r
        ix, iy, iz = self._inv_J
        cx, cy, cz = self._coupling
        return (
            vx, vy, vz,
            Tm * (cf * st * cp + sf * sp) + force_W[0] / m,
            Tm * (cf * st * sp - sf * cp) + force_W[1] / m,
            Tm * (cf * ct) - self._g + force_W[2] / m,
            p + qr * st / ct, cf * q - sf * r, qr / ct,
            tau_x * ix + cx * q * r,
            tau_y * iy + cy * r * p,
            tau_z * iz + cz * p * q,
        )

    def derivative_body(self, s: Sequence[float], force_B: Sequence[float], moment_B: Sequence[float],
                        force_W: Sequence[float] = (0.0, 0.0, 0.0)) -> tuple[float, ...]:
        """Time derivative of the rigid-body state ``s`` under any body-frame force and moment (N, N m) and a
        world-frame force (N): the general form of ``derivative``, whose body force is the thrust along z alone."""
        _, _, _, vx, vy, vz, phi, theta, psi, p, q, r = s
        bx, by, bz = force_B
        m = self._m
        sf, cf = math.sin(phi), math.cos(phi)
        st, ct = math.sin(theta), math.cos(theta)
        sp, cp = math.sin(psi), math.cos(psi)
        # R = Rz(psi) Ry(theta) Rx(phi), columns R e1, R e2, R e3
        ax = ct * cp * bx + (sf * st * cp - cf * sp) * by + (cf * st * cp + sf * sp) * bz
        ay = ct * sp * bx + (sf * st * sp + cf * cp) * by + (cf * st * sp - sf * cp) * bz
        az = -st * bx + sf * ct * by + cf * ct * bz
        qr = sf * q + cf * r
        ix, iy, iz = self._inv_J
        cx, cy, cz = self._coupling
        mx, my, mz = moment_B
        return (
            vx, vy, vz,
            (ax + force_W[0]) / m, (ay + force_W[1]) / m, (az + force_W[2]) / m - self._g,
            p + qr * st / ct, cf * q - sf * r, qr / ct,
            mx * ix + cx * q * r,
            my * iy + cy * r * p,
            mz * iz + cz * p * q,
        )

    def rk4_step_body(self, s, wrench_at, h: float) -> tuple[float, ...]:
        """One classical Runge-Kutta step of length h (s) under a body force and moment that depend on the state:
        ``wrench_at(stage, s)`` returns ``(force_B, moment_B, force_W)`` at stage 0 (the start of the step), 1 and 2
        (its middle) or 3 (its end), so that forces of the airspeed and rotor lags solved in closed form enter each
        stage exactly."""
        f = self.derivative_body
        h2, h6 = 0.5 * h, h / 6.0
        k1 = f(s, *wrench_at(0, s))
        s2 = tuple(a + h2 * b for a, b in zip(s, k1))
        k2 = f(s2, *wrench_at(1, s2))
        s3 = tuple(a + h2 * b for a, b in zip(s, k2))
        k3 = f(s3, *wrench_at(2, s3))
        s4 = tuple(a + h * b for a, b in zip(s, k3))
        k4 = f(s4, *wrench_at(3, s4))
        return tuple(a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4))

    def rk4_step(self, s, w0, wh, w1, force_W, h: float) -> tuple[float, ...]:
        """One classical Runge-Kutta step of length h (s) from rigid state s.

        w0, wh, w1 are the wrenches at the start, middle and end of the step, so that a rotor lag solved in closed
        form by the caller enters each stage exactly (pass the same wrench three times for a held command).

        This is the nonlinear plant's hot path, so ``derivative`` is written out inside it, stage by stage, with
        every operation of ``derivative`` in the same order (the result is the same to the last bit as four calls
        of it, ``tests/test_model.py``); what does not change within the step (the wrench over the inertia, the
        wind over the mass) is computed once, and the stages' positions, which no derivative reads, are not formed.
        """
        m, g = self._m, self._g
        ix, iy, iz = self._inv_J
        cx, cy, cz = self._coupling
        sin, cos = self._sin, self._cos
        h2, h6 = 0.5 * h, h / 6.0
        fx, fy, fz = force_W[0] / m, force_W[1] / m, force_W[2] / m
        s0, s1, s2, vx, vy, vz, phi, theta, psi, p, q, r = s

        # stage 1, at s, under w0
        T, tx, ty, tz = w0
        Tm, ax, ay, az = T / m, tx * ix, ty * iy, tz * iz
        sf, cf, st, ct, sp, cp = sin(phi), cos(phi), sin(theta), cos(theta), sin(psi), cos(psi)
        qr = sf * q + cf * r
        a3 = Tm * (cf * st * cp + sf * sp) + fx
        a4 = Tm * (cf * st * sp - sf * cp) + fy
        a5 = Tm * (cf * ct) - g + fz
        a6, a7, a8 = p + qr * st / ct, cf * q - sf * r, qr / ct
        a9, a10, a11 = ax + cx * q * r, ay + cy * r * p, az + cz * p * q

        # stage 2, at s + h/2 k1, under wh
        T, tx, ty, tz = wh
        Tm, ax, ay, az = T / m, tx * ix, ty * iy, tz * iz
        b0, b1, b2 = vx + h2 * a3, vy + h2 * a4, vz + h2 * a5
        e6, e7, e8 = phi + h2 * a6, theta + h2 * a7, psi + h2 * a8
        ep, eq, er = p + h2 * a9, q + h2 * a10, r + h2 * a11
        sf, cf, st, ct, sp, cp = sin(e6), cos(e6), sin(e7), cos(e7), sin(e8), cos(e8)
        qr = sf * eq + cf * er
        b3 = Tm * (cf * st * cp + sf * sp) + fx
        b4 = Tm * (cf * st * sp - sf * cp) + fy
        b5 = Tm * (cf * ct) - g + fz
        b6, b7, b8 = ep + qr * st / ct, cf * eq - sf * er, qr / ct
        b9, b10, b11 = ax + cx * eq * er, ay + cy * er * ep, az + cz * ep * eq

        # stage 3, at s + h/2 k2, under wh
        c0, c1, c2 = vx + h2 * b3, vy + h2 * b4, vz + h2 * b5
        e6, e7, e8 = phi + h2 * b6, theta + h2 * b7, psi + h2 * b8
        ep, eq, er = p + h2 * b9, q + h2 * b10, r + h2 * b11
        sf, cf, st, ct, sp, cp = sin(e6), cos(e6), sin(e7), cos(e7), sin(e8), cos(e8)
        qr = sf * eq + cf * er
        c3 = Tm * (cf * st * cp + sf * sp) + fx
        c4 = Tm * (cf * st * sp - sf * cp) + fy
        c5 = Tm * (cf * ct) - g + fz
        c6, c7, c8 = ep + qr * st / ct, cf * eq - sf * er, qr / ct
        c9, c10, c11 = ax + cx * eq * er, ay + cy * er * ep, az + cz * ep * eq

        # stage 4, at s + h k3, under w1
        T, tx, ty, tz = w1
        Tm, ax, ay, az = T / m, tx * ix, ty * iy, tz * iz
        d0, d1, d2 = vx + h * c3, vy + h * c4, vz + h * c5
        e6, e7, e8 = phi + h * c6, theta + h * c7, psi + h * c8
        ep, eq, er = p + h * c9, q + h * c10, r + h * c11
        sf, cf, st, ct, sp, cp = sin(e6), cos(e6), sin(e7), cos(e7), sin(e8), cos(e8)
        qr = sf * eq + cf * er
        d3 = Tm * (cf * st * cp + sf * sp) + fx
        d4 = Tm * (cf * st * sp - sf * cp) + fy
        d5 = Tm * (cf * ct) - g + fz
        d6, d7, d8 = ep + qr * st / ct, cf * eq - sf * er, qr / ct
        d9, d10, d11 = ax + cx * eq * er, ay + cy * er * ep, az + cz * ep * eq

        return (
            s0 + h6 * (vx + 2 * (b0 + c0) + d0), s1 + h6 * (vy + 2 * (b1 + c1) + d1),
            s2 + h6 * (vz + 2 * (b2 + c2) + d2), vx + h6 * (a3 + 2 * (b3 + c3) + d3),
            vy + h6 * (a4 + 2 * (b4 + c4) + d4), vz + h6 * (a5 + 2 * (b5 + c5) + d5),
            phi + h6 * (a6 + 2 * (b6 + c6) + d6), theta + h6 * (a7 + 2 * (b7 + c7) + d7),
            psi + h6 * (a8 + 2 * (b8 + c8) + d8), p + h6 * (a9 + 2 * (b9 + c9) + d9),
            q + h6 * (a10 + 2 * (b10 + c10) + d10), r + h6 * (a11 + 2 * (b11 + c11) + d11),
        )


class RigidBodyBatch(RigidBodyODE):
    """``RigidBodyODE.rk4_step`` for many vehicles at once: every entry of the state, the wrenches and the force is
    an array (B,) over the vehicles, and the step is the same operations elementwise (numpy's sine and cosine for
    the math module's).

    Args:
        params: each vehicle's parameters, in the batch's order.
    """

    def __init__(self, params: Sequence[VehicleParams]):
        inertia = np.array([p.inertia for p in params], dtype=float).T  # (3, B)
        Jx, Jy, Jz = inertia
        self._m = np.array([p.mass for p in params], dtype=float)
        self._g = np.array([p.gravity for p in params], dtype=float)
        self._inv_J = (1.0 / Jx, 1.0 / Jy, 1.0 / Jz)
        self._coupling = ((Jy - Jz) / Jx, (Jz - Jx) / Jy, (Jx - Jy) / Jz)
        self._sin, self._cos = np.sin, np.cos


def thesis_state(s: Sequence[float]) -> tuple[float, ...]:
    """Thesis 12-state [x, xdot, y, ydot, z, zdot, phi, phidot, theta, thetadot, psi, psidot] of a rigid state."""
    x, y, z, vx, vy, vz, phi, theta, psi, p, q, r = s
    phidot, thetadot, psidot = body_rates_to_euler_rates(phi, theta, p, q, r)
    return x, vx, y, vy, z, vz, phi, phidot, theta, thetadot, psi, psidot


def rigid_state(x: Sequence[float] | np.ndarray) -> list[float]:
    """Rigid-body state of a thesis 12-state (inverse of ``thesis_state``)."""
    px, vx, py, vy, pz, vz, phi, phidot, theta, thetadot, psi, psidot = (float(v) for v in x)
    p, q, r = euler_rates_to_body_rates(phi, theta, phidot, thetadot, psidot)
    return [px, py, pz, vx, vy, vz, phi, theta, psi, p, q, r]
