"""The thesis's state and input coordinates, and conversions into them.

State (thesis Eq. 2.42), world frame z up, Euler angles ZYX (yaw psi, then pitch theta, then roll phi)::

    [x, xdot, y, ydot, z, zdot, phi, phidot, theta, thetadot, psi, psidot]
     m  m/s   m  m/s   m  m/s   rad rad/s   rad   rad/s     rad  rad/s

Input: the body wrench ``[T, tau_x, tau_y, tau_z]`` (N, N m, N m, N m): collective thrust along body z and the
body-frame torques. Controllers compute this wrench; the mixer turns it into four rotor thrusts.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

STATE_NAMES: tuple[str, ...] = (
    "x", "xdot", "y", "ydot", "z", "zdot",
    "phi", "phidot", "theta", "thetadot", "psi", "psidot",
)
INPUT_NAMES: tuple[str, ...] = ("T", "tau_x", "tau_y", "tau_z")
AXES: tuple[str, ...] = ("x", "y", "z", "phi", "theta", "psi")
"""Referencable axes, in the order of the state's position-like entries."""
UNITS = {"x": "m", "y": "m", "z": "m", "phi": "rad", "theta": "rad", "psi": "rad", "position": "m"}
"""Unit of each axis (and of the 3-D ``position`` error) in tables and plots."""

NX = 12
NU = 4

X, XDOT, Y, YDOT, Z, ZDOT, PHI, PHIDOT, THETA, THETADOT, PSI, PSIDOT = range(12)
POSITION = np.array([X, Y, Z])
VELOCITY = np.array([XDOT, YDOT, ZDOT])
ATTITUDE = np.array([PHI, THETA, PSI])
RATE = np.array([PHIDOT, THETADOT, PSIDOT])
AXIS_INDEX = {"x": X, "y": Y, "z": Z, "phi": PHI, "theta": THETA, "psi": PSI}
"""State index of each axis's value; its rate is the next index."""

CHANNELS = {"position": POSITION, "velocity": VELOCITY, "attitude": ATTITUDE, "rate": RATE}
"""The sensor channels a scenario may provide (``[sensors] channels``), and the state entries each one measures."""
ALL_CHANNELS: tuple[str, ...] = tuple(CHANNELS)
CHANNEL_SLICES = {name: slice(int(i[0]), int(i[-1]) + 1, int(i[1] - i[0])) for name, i in CHANNELS.items()}
"""``CHANNELS`` as slices of the 12-state (each channel's entries are evenly spaced): a view where an index array
copies."""


def measured_states(channels) -> np.ndarray:
    """Sorted state indices that sensor ``channels`` (names of ``CHANNELS``) measure."""
    return np.sort(np.concatenate([CHANNELS[c] for c in dict.fromkeys(channels)]))


def quat_to_euler(qw: float, qx: float, qy: float, qz: float) -> tuple[float, float, float]:
    """ZYX Euler angles (phi, theta, psi) in rad of the body-to-world rotation given by a unit quaternion.

    The rotation is R = Rz(psi) Ry(theta) Rx(phi), thesis Eq. 2.4. theta is in [-pi/2, pi/2].
    """
    phi = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s = 2.0 * (qw * qy - qz * qx)
    theta = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    psi = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return phi, theta, psi


def euler_to_quat(phi, theta, psi):
    """Unit quaternion (w, x, y, z) of R = Rz(psi) Ry(theta) Rx(phi); floats or arrays of angles (rad)."""
    cr, sr = np.cos(np.multiply(phi, 0.5)), np.sin(np.multiply(phi, 0.5))
    cp, sp = np.cos(np.multiply(theta, 0.5)), np.sin(np.multiply(theta, 0.5))
    cy, sy = np.cos(np.multiply(psi, 0.5)), np.sin(np.multiply(psi, 0.5))
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def body_rates_to_euler_rates(phi: float, theta: float, p: float, q: float, r: float) -> tuple[float, float, float]:
    """Euler rates (phidot, thetadot, psidot) in rad/s from body rates (p, q, r) in rad/s.

    Thesis Eq. 2.9 with its typo fixed: the (2,3) entry is -sin(phi), not -sin(theta)::

        phidot   = p + sin(phi) tan(theta) q + cos(phi) tan(theta) r
        thetadot =         cos(phi) q        - sin(phi) r
        psidot   =     sin(phi)/cos(theta) q + cos(phi)/cos(theta) r

    Singular at theta = +/-pi/2 (gimbal lock); the simulation ends a flight as crashed before that.
    """
    sphi, cphi = math.sin(phi), math.cos(phi)
    ctheta = math.cos(theta)
    ttheta = math.sin(theta) / ctheta
    return (
        p + sphi * ttheta * q + cphi * ttheta * r,
        cphi * q - sphi * r,
        (sphi * q + cphi * r) / ctheta,
    )


def euler_rates_to_body_rates(
    phi: float, theta: float, phidot: float, thetadot: float, psidot: float
) -> tuple[float, float, float]:
    """Body rates (p, q, r) in rad/s from Euler rates, thesis Eq. 2.8 (the inverse of Eq. 2.9)."""
    sphi, cphi = math.sin(phi), math.cos(phi)
    stheta, ctheta = math.sin(theta), math.cos(theta)
    return (
        phidot - stheta * psidot,
        cphi * thetadot + sphi * ctheta * psidot,
        -sphi * thetadot + cphi * ctheta * psidot,
    )


class FlightStackState(NamedTuple):
    """A thesis state as flight stacks and geometric controllers read it (``flight_stack``).

    Attributes:
        position (3,) m and velocity (3,) m/s, world frame z up; quaternion (4,) the body-to-world rotation as
        (w, x, y, z); body_rates (3,) rad/s, (p, q, r) about the body's x (forward), y (left) and z (up) axes.
    """

    position: np.ndarray
    velocity: np.ndarray
    quaternion: np.ndarray
    body_rates: np.ndarray


def flight_stack(y: np.ndarray) -> FlightStackState:
    """The measured (or any) thesis state y (12,) as a flight stack sees it: position, velocity, attitude quaternion
    and body rates (``euler_to_quat``, ``euler_rates_to_body_rates``)."""
    phi, theta, psi = float(y[PHI]), float(y[THETA]), float(y[PSI])
    return FlightStackState(
        position=np.array([y[X], y[Y], y[Z]], dtype=float), velocity=np.array([y[XDOT], y[YDOT], y[ZDOT]], dtype=float),
        quaternion=np.array(euler_to_quat(phi, theta, psi), dtype=float),
        body_rates=np.array(euler_rates_to_body_rates(phi, theta, float(y[PHIDOT]), float(y[THETADOT]),
                                                      float(y[PSIDOT]))))


def rotation_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body-to-world rotation R = Rz(psi) Ry(theta) Rx(phi), thesis Eq. 2.4 (3x3)."""
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    sp, cp = math.sin(psi), math.cos(psi)
    return np.array([
        [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
        [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
        [-st, sf * ct, cf * ct],
    ])
