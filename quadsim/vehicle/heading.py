"""Yaw: wrapped differences, and the heading-aligned frame in which the hover model holds at any heading.

**Wrapping.** Yaw references may pass +/-pi and keep going (several turns), while the yaw read from a quaternion is
wrapped into [-pi, pi). Every difference of two yaws (controller errors, Kalman innovations, metrics, plots) is
``yaw_difference(a, b)``, wrapped into [-pi, pi).

**Symmetry.** Gravity is along world z and a rigid body is the same whichever way it faces, so the hover
linearization about heading psi0 is the psi0 = 0 model (``quadsim.vehicle.linear.hover_model``) once the
horizontal world-frame vectors are rotated by Rz(-psi0). The ZYX Euler angles phi and theta are already taken
about the heading-aligned axes, so in the thesis state the horizontal *world* vectors are::

    (x, y), (xdot, ydot)                     position (m) and velocity (m/s)

and the horizontal vectors of the *vehicle's own* heading frame are::

    (theta, -phi), (thetadot, -phidot)       tilt (rad) and tilt rate (rad/s): the direction thrust leans to,
                                             since xddot = g theta and yddot = -g phi in that frame
    (tau_y / Jy, -tau_x / Jx)                the angular acceleration a roll/pitch torque gives that tilt

A state or wrench in **heading form** at heading psi_h has every horizontal vector expressed in the frame rotated
by psi_h about z: that is what a design made at psi = 0 may be given. A reference is stored in **world form** (its
tilt vectors rotated into the world by its own yaw), so that its heading form at any psi_h is one rotation,
``h(psi_h) v = P0 v + cos(psi_h) P1 v + sin(psi_h) P2 v`` with the fixed maps of ``Projection``: a law that is
linear in the reference can therefore fold the reference into three vectors per update before take-off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quadsim.vehicle import state as S

TWO_PI = 2.0 * math.pi

STATE_PAIRS = ((S.X, S.Y), (S.XDOT, S.YDOT), (S.THETA, S.PHI), (S.THETADOT, S.PHIDOT))
"""State index pairs (a, b) whose horizontal vector is (x[a], x[b]) for positions and velocities and
(x[a], -x[b]) for the tilt and tilt rate."""
WORLD_PAIRS = STATE_PAIRS[:2]
"""The pairs that are world-frame vectors in the thesis state itself (positions and velocities)."""
TILT_PAIRS = STATE_PAIRS[2:]
"""The pairs that are vectors of the vehicle's own heading frame (tilt and tilt rate)."""


def wrap_angle(a):
    """Angle (rad) wrapped into [-pi, pi); a float or an array."""
    return (a + math.pi) % TWO_PI - math.pi


def yaw_difference(a, b):
    """``a - b`` wrapped into [-pi, pi) (rad): the one way two yaws are compared. Floats or arrays."""
    return (a - b + math.pi) % TWO_PI - math.pi


def follow(psi, psi_ref):
    """A wrapped yaw shown next to an unwrapped reference: ``psi_ref + yaw_difference(psi, psi_ref)`` (rad)."""
    return psi_ref + yaw_difference(psi, psi_ref)


def heading_maps(pairs: tuple[tuple[int, int], ...] = STATE_PAIRS,
                 n: int = S.NX) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P0, P1, P2), each (n, n): the heading form at psi_h of a vector x is ``(P0 + c P1 + s P2) @ x`` with
    c = cos(psi_h), s = sin(psi_h), the horizontal vectors of ``pairs`` rotated by Rz(-psi_h); its world form
    back is ``P0 + c P1 - s P2``.

    P0 keeps what no rotation touches, P1 keeps the vectors and P2 turns them by -90 degrees. A pair (a, b) is the
    vector (x[a], x[b]), or (x[a], -x[b]) for the tilt pairs of the thesis state. ``n`` may exceed 12 for a state
    with appended entries (a disturbance force pair, say).
    """
    P0, P1, P2 = np.eye(n), np.zeros((n, n)), np.zeros((n, n))
    for a, b in pairs:
        sign = -1.0 if (a, b) in TILT_PAIRS else 1.0
        P0[a, a] = P0[b, b] = 0.0
        P1[a, a] = P1[b, b] = 1.0
        P2[a, b], P2[b, a] = sign, -sign
    return P0, P1, P2


@dataclass(frozen=True)
class WrenchPair:
    """How a wrench's roll and pitch torques form a horizontal vector: (tau_y / Jy, -tau_x / Jx), rad/s^2.

    Attributes:
        Jx, Jy: the vehicle's roll and pitch moments of inertia, kg m^2.
    """

    Jx: float
    Jy: float

    def maps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(W0, W1, W2), each (4, 4): as ``heading_maps`` for a wrench [T, tau_x, tau_y, tau_z]."""
        W0, W1, W2 = np.diag([1.0, 0.0, 0.0, 1.0]), np.diag([0.0, 1.0, 1.0, 0.0]), np.zeros((4, 4))
        W2[2, 1], W2[1, 2] = -self.Jy / self.Jx, self.Jx / self.Jy
        return W0, W1, W2

    def rotate(self, u: np.ndarray, angle) -> np.ndarray:
        """Wrenches u (..., 4) with that vector rotated by Rz(angle) (a float or an array over u's rows)."""
        return _rotated(np.asarray(u, dtype=float), angle, self.maps())


def _rotated(x: np.ndarray, angle, maps) -> np.ndarray:
    P0, P1, P2 = maps
    c, s = np.cos(angle), np.sin(angle)
    c, s = (c[..., None], s[..., None]) if np.ndim(angle) else (c, s)
    return x @ P0.T + c * (x @ P1.T) - s * (x @ P2.T)  # Rz(angle) is the heading form at psi_h = -angle


def rotate_state(x: np.ndarray, angle, pairs=STATE_PAIRS) -> np.ndarray:
    """Thesis states x (..., 12) with the horizontal vectors of ``pairs`` rotated by Rz(angle).

    ``angle`` is a float or an array over x's rows (rad, about world z).
    """
    return _rotated(np.asarray(x, dtype=float), angle, heading_maps(pairs))


def reference_world_form(x_ref: np.ndarray, u_ref: np.ndarray, pair: WrenchPair) -> tuple[np.ndarray, np.ndarray]:
    """(X_w, U_w): reference states (M, 12) and wrenches (M, 4) with their tilt-frame vectors rotated into the
    world by each sample's own yaw (positions and velocities are world vectors already)."""
    psi = x_ref[:, S.PSI]
    return rotate_state(x_ref, psi, TILT_PAIRS), pair.rotate(u_ref, psi)


@dataclass(frozen=True, eq=False)
class Projection:
    """One of the fixed maps that make up the heading form of a world-form reference (``projections``).

    Attributes:
        kind: ``fixed`` (P0), ``cos`` (P1), ``sin`` (P2), ``identity`` or ``zero``.
        state_map: (12, 12); wrench_map: (4, 4).
    """

    kind: str
    state_map: np.ndarray
    wrench_map: np.ndarray

    def state(self, x: np.ndarray) -> np.ndarray:
        """The map applied to states (..., 12)."""
        return x @ self.state_map.T

    def wrench(self, u: np.ndarray) -> np.ndarray:
        """The map applied to wrenches (..., 4)."""
        return u @ self.wrench_map.T


def projections(pair: WrenchPair) -> dict[str, Projection]:
    """The maps of a world-form reference by kind: for every heading psi_h, heading form =
    ``fixed + cos(psi_h) cos + sin(psi_h) sin`` (all four horizontal vectors rotated by Rz(-psi_h))."""
    P, W = heading_maps(STATE_PAIRS), pair.maps()
    out = {kind: Projection(kind, P[i], W[i]) for i, kind in enumerate(("fixed", "cos", "sin"))}
    out["identity"] = Projection("identity", np.eye(S.NX), np.eye(S.NU))
    out["zero"] = Projection("zero", np.zeros((S.NX, S.NX)), np.zeros((S.NU, S.NU)))
    return out


def conjugation_terms(M: np.ndarray, out_maps, in_maps) -> np.ndarray:
    """(5, m, n): the terms T of ``world(psi) M heading(psi) = T0 + c T1 + s T2 + c^2 T3 + c s T4``.

    For a matrix M that acts in the heading frame (a gain, a model), this is its action on world-form vectors
    at heading psi (c = cos psi, s = sin psi): heading form in (``in_maps``, (P0, P1, P2) of its columns' space),
    M, world form out (``out_maps``, of its rows' space). Five fixed matrices let a hot path apply it at any heading
    with one product (``COEFFICIENTS``); s^2 = 1 - c^2 keeps the count at five.
    """
    O0, O1, O2 = out_maps
    I0, I1, I2 = in_maps
    return np.array([
        O0 @ M @ I0 - O2 @ M @ I2,
        O1 @ M @ I0 + O0 @ M @ I1,
        O0 @ M @ I2 - O2 @ M @ I0,
        O1 @ M @ I1 + O2 @ M @ I2,
        O1 @ M @ I2 - O2 @ M @ I1,
    ])


def coefficients(psi: float, out: np.ndarray) -> np.ndarray:
    """In place: the five coefficients (1, c, s, c^2, c s) of ``conjugation_terms`` at heading psi (rad)."""
    c, s = math.cos(psi), math.sin(psi)
    out[1], out[2], out[3], out[4] = c, s, c * c, c * s
    return out


def rotate_horizontal(x: np.ndarray, indices: tuple[int, int], c: float, s: float) -> None:
    """In place: the world vector (x[i], x[j]) of ``indices`` rotated into a heading frame, c = cos(psi_h),
    s = sin(psi_h) (that is, by Rz(-psi_h)). Scalar code, for the controllers' hot paths."""
    i, j = indices
    p, q = x.item(i), x.item(j)
    x[i] = c * p + s * q
    x[j] = c * q - s * p

