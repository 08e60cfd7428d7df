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
from collections.abc import Sequence
from typing import TYPE_CHECKING

from quadsim.vehicle.params import VehicleParams
from quadsim.vehicle.state import body_rates_to_euler_rates, euler_rates_to_body_rates

if TYPE_CHECKING:
    import numpy as np


class RigidBodyODE:
    """The right-hand side of the ODE for one vehicle, with its constants bound once, and its RK4 step.

    Args:
        params: the vehicle (mass, inertia, gravity).
    """

    def __init__(self, params: VehicleParams):
        self.params = params
        self._m, self._g = params.mass, params.gravity
        Jx, Jy, Jz = params.inertia
        self._inv_J = (1.0 / Jx, 1.0 / Jy, 1.0 / Jz)
        self._coupling = ((Jy - Jz) / Jx, (Jz - Jx) / Jy, (Jx - Jy) / Jz)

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
        form by the caller enters each stage exactly (pass the same wrench three times for a held command). The
        stages are written out component by component: this is the nonlinear plant's hot path.
        """
        f = self.derivative
        h2, h6 = 0.5 * h, h / 6.0
        s0, s1, s2, s3, s4, s5, s6, s7, s8, s9, s10, s11 = s
        a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11 = f(s, w0, force_W)
        b0, b1, b2, b3, b4, b5, b6, b7, b8, b9, b10, b11 = f(
            (s0 + h2 * a0, s1 + h2 * a1, s2 + h2 * a2, s3 + h2 * a3, s4 + h2 * a4, s5 + h2 * a5, s6 + h2 * a6,
             s7 + h2 * a7, s8 + h2 * a8, s9 + h2 * a9, s10 + h2 * a10, s11 + h2 * a11), wh, force_W)
        c0, c1, c2, c3, c4, c5, c6, c7, c8, c9, c10, c11 = f(
            (s0 + h2 * b0, s1 + h2 * b1, s2 + h2 * b2, s3 + h2 * b3, s4 + h2 * b4, s5 + h2 * b5, s6 + h2 * b6,
             s7 + h2 * b7, s8 + h2 * b8, s9 + h2 * b9, s10 + h2 * b10, s11 + h2 * b11), wh, force_W)
        d0, d1, d2, d3, d4, d5, d6, d7, d8, d9, d10, d11 = f(
            (s0 + h * c0, s1 + h * c1, s2 + h * c2, s3 + h * c3, s4 + h * c4, s5 + h * c5, s6 + h * c6,
             s7 + h * c7, s8 + h * c8, s9 + h * c9, s10 + h * c10, s11 + h * c11), w1, force_W)
        return (
            s0 + h6 * (a0 + 2 * (b0 + c0) + d0), s1 + h6 * (a1 + 2 * (b1 + c1) + d1),
            s2 + h6 * (a2 + 2 * (b2 + c2) + d2), s3 + h6 * (a3 + 2 * (b3 + c3) + d3),
            s4 + h6 * (a4 + 2 * (b4 + c4) + d4), s5 + h6 * (a5 + 2 * (b5 + c5) + d5),
            s6 + h6 * (a6 + 2 * (b6 + c6) + d6), s7 + h6 * (a7 + 2 * (b7 + c7) + d7),
            s8 + h6 * (a8 + 2 * (b8 + c8) + d8), s9 + h6 * (a9 + 2 * (b9 + c9) + d9),
            s10 + h6 * (a10 + 2 * (b10 + c10) + d10), s11 + h6 * (a11 + 2 * (b11 + c11) + d11),
        )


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
