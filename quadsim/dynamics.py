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

Drag (the k terms of Eq. 2.32-2.34) and rotor gyroscopic moments are neglected, as in the thesis.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from quadsim.params import VehicleParams
from quadsim.state import body_rates_to_euler_rates, euler_rates_to_body_rates


def derivative(
    s: Sequence[float], wrench: Sequence[float], params: VehicleParams, force_W: Sequence[float] = (0.0, 0.0, 0.0)
) -> list[float]:
    """Time derivative of the rigid-body state ``s`` under a body wrench and a world-frame force.

    Args:
        s: [x, y, z, vx, vy, vz, phi, theta, psi, p, q, r] (m, m/s, rad, rad/s).
        wrench: [T, tau_x, tau_y, tau_z] (N, N m), body frame.
        params: the vehicle (mass, inertia, gravity).
        force_W: external force on the centre of mass in the world frame, N (wind).
    """
    _, _, _, vx, vy, vz, phi, theta, psi, p, q, r = s
    T, tau_x, tau_y, tau_z = wrench
    m, g = params.mass, params.gravity
    Jx, Jy, Jz = params.inertia
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    sp, cp = math.sin(psi), math.cos(psi)
    Tm = T / m
    ax = Tm * (cf * st * cp + sf * sp) + force_W[0] / m
    ay = Tm * (cf * st * sp - sf * cp) + force_W[1] / m
    az = Tm * (cf * ct) - g + force_W[2] / m
    phidot, thetadot, psidot = body_rates_to_euler_rates(phi, theta, p, q, r)
    return [
        vx, vy, vz, ax, ay, az, phidot, thetadot, psidot,
        (tau_x + (Jy - Jz) * q * r) / Jx,
        (tau_y + (Jz - Jx) * r * p) / Jy,
        (tau_z + (Jx - Jy) * p * q) / Jz,
    ]


def rk4_step(s, w0, wh, w1, params: VehicleParams, force_W, h: float) -> list[float]:
    """One classical Runge-Kutta step of length h (s) from rigid state s.

    w0, wh, w1 are the wrenches at the start, middle and end of the step, so that a rotor lag solved in closed
    form by the caller enters each stage exactly (pass the same wrench three times for a held command).
    """
    k1 = derivative(s, w0, params, force_W)
    k2 = derivative([a + 0.5 * h * b for a, b in zip(s, k1)], wh, params, force_W)
    k3 = derivative([a + 0.5 * h * b for a, b in zip(s, k2)], wh, params, force_W)
    k4 = derivative([a + h * b for a, b in zip(s, k3)], w1, params, force_W)
    return [a + (h / 6.0) * (b1 + 2.0 * b2 + 2.0 * b3 + b4) for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4)]


def thesis_state(s: Sequence[float], out: np.ndarray | None = None) -> np.ndarray:
    """Thesis 12-state [x, xdot, y, ydot, z, zdot, phi, phidot, theta, thetadot, psi, psidot] of a rigid state."""
    x, y, z, vx, vy, vz, phi, theta, psi, p, q, r = s
    phidot, thetadot, psidot = body_rates_to_euler_rates(phi, theta, p, q, r)
    if out is None:
        out = np.empty(12)
    out[:] = (x, vx, y, vy, z, vz, phi, phidot, theta, thetadot, psi, psidot)
    return out


def rigid_state(x: Sequence[float]) -> list[float]:
    """Rigid-body state of a thesis 12-state (inverse of ``thesis_state``)."""
    px, vx, py, vy, pz, vz, phi, phidot, theta, thetadot, psi, psidot = (float(v) for v in x)
    p, q, r = euler_rates_to_body_rates(phi, theta, phidot, thetadot, psidot)
    return [px, py, pz, vx, vy, vz, phi, theta, psi, p, q, r]
