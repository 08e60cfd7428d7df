"""Optimal-control design tools shared by the controllers: weights, LQR, DLQR and their checks.

A design that cannot be computed (a non-positive-definite R, an unstabilizable pair, a Riccati solve that fails
or yields an unstable loop) raises ``DesignError`` with a message that says which and why, before any flight.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
import scipy.linalg
from pydantic import BaseModel, ConfigDict, Field

from quadsim.errors import DesignError
from quadsim.vehicle.params import VehicleParams

Positive = Annotated[float, Field(gt=0.0)]

HUMMINGBIRD_MASS = 0.68
"""kg: the mass of the vehicle the default input maxima were chosen for (models/hummingbird.xml)."""
HUMMINGBIRD_INERTIA = (0.007, 0.007, 0.012)
"""kg m^2: its principal moments of inertia."""
SCALED_INPUTS: dict[str, tuple[str, float, str | int]] = {
    "T": ("max_thrust", 2.0, "mass"), "tau_x": ("max_torque", 0.3, 0), "tau_y": ("max_torque", 0.3, 1),
    "tau_z": ("max_yaw_torque", 0.05, 2)}
"""Each input's option, its default on the Hummingbird (N, N m), and what scales it on another vehicle: the mass, or
the moment of inertia about axis 0, 1, 2."""
VEHICLE_SCALED_OPTIONS = frozenset({"max_thrust", "max_torque", "max_yaw_torque", "disturbance_force",
                                    "disturbance_torque"})
"""Options whose default (None) is the Hummingbird's value scaled to the vehicle (``vehicle_scale``)."""


def vehicle_scale(params: VehicleParams, what: str | int) -> float:
    """The vehicle's mass (``"mass"``) or moment of inertia about body axis ``what`` over the Hummingbird's (1.0,
    exactly, for the Hummingbird)."""
    if what == "mass":
        return params.mass / HUMMINGBIRD_MASS
    axis = int(what)
    return params.inertia[axis] / HUMMINGBIRD_INERTIA[axis]


class BrysonWeights(BaseModel):
    """Bryson's rule: each weight is 1 / (largest acceptable value)^2 of its state error or input deviation.

    The state maxima are the task's (a 0.1 m position error, 0.2 rad of tilt) and the same on every vehicle. The
    input maxima default to the Hummingbird's (2 N of thrust, 0.3 N m of roll and pitch torque, 0.05 N m of yaw
    torque, for m = 0.68 kg and J = diag(0.007, 0.007, 0.012) kg m^2) scaled by the vehicle's mass and moments of
    inertia. The hover model's inputs act through B = diag(1/m, 1/J) only, so with inputs so scaled every design's
    cost, gain in accelerations and closed loop are the Hummingbird's on any vehicle: the same poles, the same
    rate each design needs. What changes with the vehicle is the share of its thrust and torque ranges a
    manoeuvre takes. Set a maximum to fly absolute numbers instead.
    """

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True, allow_inf_nan=False,
                              use_attribute_docstrings=True)
    max_position: Positive = 0.1
    """m, x y z error"""
    max_velocity: Positive = 0.5
    """m/s"""
    max_angle: Positive = 0.2
    """rad, phi theta error (and attitude commands of the cascaded models)"""
    max_yaw: Positive = 0.2
    """rad, psi error"""
    max_rate: Positive = 1.0
    """rad/s, Euler-rate error"""
    max_thrust: Positive | None = None
    """N, deviation of collective thrust from hover (default 2 N x m / 0.68 kg: the Hummingbird's 2 N scaled by the
    vehicle's mass)"""
    max_torque: Positive | None = None
    """N m, roll and pitch torque (default 0.3 N m x Jx / 0.007 kg m^2 for roll, x Jy / 0.007 kg m^2 for pitch)"""
    max_yaw_torque: Positive | None = None
    """N m, yaw torque (default 0.05 N m x Jz / 0.012 kg m^2)"""
    weights: Literal["bryson", "thesis"] = "bryson"
    """'bryson' (these maxima) or 'thesis' (Q = C'C on the six position-like states, R = I, as in the thesis)"""
    q: Annotated[list[Positive], Field(min_length=1)] | None = None
    """explicit diagonal of Q for the design's states, overriding the rule"""
    r: Annotated[list[Positive], Field(min_length=1)] | None = None
    """explicit diagonal of R for the design's inputs"""

    def limit(self, name: str, params: VehicleParams) -> float:
        """Largest acceptable value of a state or input of the vehicle ``params``, by its name."""
        if name in SCALED_INPUTS:
            option, hummingbird, what = SCALED_INPUTS[name]
            given = getattr(self, option)
            return float(given) if given is not None else hummingbird * vehicle_scale(params, what)
        table = {
            "x": self.max_position, "y": self.max_position, "z": self.max_position,
            "xdot": self.max_velocity, "ydot": self.max_velocity, "zdot": self.max_velocity,
            "phi": self.max_angle, "theta": self.max_angle, "psi": self.max_yaw,
            "phidot": self.max_rate, "thetadot": self.max_rate, "psidot": self.max_rate,
        }
        return table[name]

    def matrices(self, states: tuple[str, ...], inputs: tuple[str, ...],
                 params: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
        """(Q, R) for a design model of the vehicle ``params`` with these state and input names."""
        if self.weights == "thesis":
            position_like = {"x", "y", "z", "phi", "theta", "psi"}
            Q = np.diag([1.0 if s in position_like else 0.0 for s in states])
            R = np.eye(len(inputs))
        else:
            Q = np.diag([1.0 / self.limit(s, params) ** 2 for s in states])
            R = np.diag([1.0 / self.limit(u, params) ** 2 for u in inputs])
        if self.q is not None:
            if len(self.q) != len(states):
                raise DesignError(f"q needs {len(states)} entries ({', '.join(states)}), got {len(self.q)}")
            Q = np.diag(self.q)
        if self.r is not None:
            if len(self.r) != len(inputs):
                raise DesignError(f"r needs {len(inputs)} entries ({', '.join(inputs)}), got {len(self.r)}")
            R = np.diag(self.r)
        return Q, R


class DesignOptions(BrysonWeights):
    """The options every design shares: its weights (``BrysonWeights``) and the frame its law works in.

    By default a law works in the heading-aligned frame (``quadsim.vehicle.heading``): horizontal errors, the
    reference window and a world-frame disturbance estimate are rotated by the vehicle's heading before the gains
    or the QP see them, so the design, made at psi = 0, holds at any heading. ``heading_frame = false`` flies the
    thesis's world-frame law, which holds only near psi = 0.
    """

    heading_frame: bool = True
    """work in the heading-aligned frame (false: the thesis's world-frame law)"""
    heading: Literal["measured", "reference"] = "measured"
    """whose yaw sets that frame: the measured (or estimated) one, exact at the current instant, or the
    reference's"""
    compensate_latency: bool = False
    """fly the law on the state predicted over the sensors' latency and the controller's delay with the hover
    model and the commands already sent: shorthand for [estimator] kind = "predicted" (quadsim.estimators.predicted)
    when anything is late; needs every channel, equally late"""


def _check_weights(Q: np.ndarray, R: np.ndarray) -> None:
    if not np.allclose(Q, Q.T) or np.linalg.eigvalsh(Q).min() < -1e-12:
        raise DesignError("Q must be symmetric positive semi-definite")
    if not np.allclose(R, R.T) or np.linalg.eigvalsh(R).min() <= 0.0:
        raise DesignError("R must be symmetric positive definite")


def _check_stabilizable(A: np.ndarray, B: np.ndarray, discrete: bool) -> None:
    """PBH test: every eigenvalue that is not strictly stable must be controllable."""
    n = A.shape[0]
    for lam in np.linalg.eigvals(A):
        unstable = abs(lam) >= 1.0 - 1e-9 if discrete else lam.real >= -1e-9
        if unstable and np.linalg.matrix_rank(np.hstack([A - lam * np.eye(n), B]), tol=1e-9) < n:
            raise DesignError(f"(A, B) is not stabilizable: mode {lam:.3g} cannot be moved by the inputs")


def lqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Continuous LQR (CARE): K = R^-1 B' P minimising int x'Qx + u'Ru dt, u = -K x. Returns (K, P)."""
    return _riccati_design(A, B, Q, R, discrete=False)


def dlqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Discrete LQR (DARE): K = (R + B'PB)^-1 B'PA minimising sum x'Qx + u'Ru, u = -K x. Returns (K, P)."""
    return _riccati_design(A, B, Q, R, discrete=True)


def _riccati_design(A, B, Q, R, discrete: bool) -> tuple[np.ndarray, np.ndarray]:
    _check_weights(Q, R)
    _check_stabilizable(A, B, discrete)
    solve = scipy.linalg.solve_discrete_are if discrete else scipy.linalg.solve_continuous_are
    try:
        P = solve(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"{'discrete' if discrete else 'continuous'} Riccati equation has no stabilizing solution "
                          f"({exc}); every unstable or marginal mode must be weighted in Q") from None
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A) if discrete else np.linalg.solve(R, B.T @ P)
    _check_closed_loop(np.linalg.eigvals(A - B @ K), discrete)
    return K, P


def _check_closed_loop(eigs: np.ndarray, discrete: bool) -> None:
    """Refuse a loop that is not asymptotically stable (a marginal mode left by an unweighted state included)."""
    worst = np.abs(eigs).max() if discrete else eigs.real.max()
    if (discrete and worst >= 1.0 - 1e-9) or (not discrete and worst >= -1e-9):
        raise DesignError(f"the design's closed loop is not asymptotically stable (worst eigenvalue {worst:.3g}); "
                          "every unstable or marginal mode must be weighted in Q")
