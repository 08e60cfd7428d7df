"""The thesis's model 5: discrete LQR on a steady-state Kalman filter's estimate (thesis section 2.3.2).

Design model: the hover model discretized (ZOH) at the controller's period, ``x+ = Ad x + Bd (u - u_op) + w``,
measured ``y = C x + v``, where C picks the measured entries of the state (the channels the scenario's sensors
provide, by default: ``[sensors] channels``; the ``measure`` option chooses fewer). Measurement covariance R from
the scenario's noise levels (with a floor, so an ideal sensor does not make the filter singular); process noise W
from white acceleration disturbances on the translational and rotational channels, discretized exactly (Van Loan's
method).

The filter runs on the controller's own commands, each period::

    x_post  = x_prior + L (y - C x_prior)          (innovation with the yaw difference wrapped)
    u       = u_ref - K (x_post - x_ref)           (model 4's law, quadsim.controllers.lqr.StateFeedback)
    x_prior = Ad x_post + Bd (u - u_op)

with L the steady-state gain of the Riccati equation of the filter (thesis Eq. 2.60-2.62), computed once.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
import scipy.linalg
from pydantic import Field

from quadsim.controllers.base import Controller, DesignContext, LinearLaw, ReferenceSamples
from quadsim.controllers.design import DesignOptions, Positive, dlqr
from quadsim.controllers.lqr import StateFeedback
from quadsim.errors import DesignError
from quadsim.vehicle import state as S
from quadsim.vehicle.heading import WORLD_PAIRS, coefficients, conjugation_terms, heading_maps, yaw_difference
from quadsim.vehicle.linear import discretize, hover_model

Channel = Literal["position", "velocity", "attitude", "rate"]


class KalmanOptions(DesignOptions):
    """Model 5's options: the LQR weights plus the filter's noise model."""

    measure: Annotated[list[Channel], Field(min_length=1)] | None = None
    """which sensor channels the filter uses (of position, velocity, attitude, rate); default: every channel the
    scenario's sensors provide (``[sensors] channels``)"""
    min_noise_std: Positive = 1e-3
    """floor on each measurement's standard deviation (SI units), so R stays positive definite"""
    process_accel: Positive = 0.1
    """m/s^2, standard deviation (per sqrt(s)) of the white acceleration disturbance the filter expects"""
    process_angular_accel: Positive = 0.5
    """rad/s^2, the same on the angular channels"""


def process_noise(A: np.ndarray, dt: float, accel: float, angular_accel: float) -> np.ndarray:
    """Discrete process-noise covariance over dt (s) of white accelerations on the rate states (Van Loan's method).

    Args:
        A: continuous state matrix (12x12, thesis order).
        accel: m/s^2 per sqrt(s) on xdot, ydot, zdot; angular_accel: rad/s^2 per sqrt(s) on the Euler rates.
    """
    n = A.shape[0]
    Wc = np.zeros((n, n))
    Wc[S.VELOCITY, S.VELOCITY] = accel**2
    Wc[S.RATE, S.RATE] = angular_accel**2
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = Wc
    M[n:, n:] = A.T
    E = scipy.linalg.expm(M * dt)
    Ad = E[n:, n:].T
    Qd = Ad @ E[:n, n:]
    return 0.5 * (Qd + Qd.T)


def steady_state_kalman(Ad: np.ndarray, C: np.ndarray, W: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(L, P): filter gain ``x_post = x_prior + L (y - C x_prior)`` and the prior covariance P."""
    try:
        P = scipy.linalg.solve_discrete_are(Ad.T, C.T, W, V)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"the Kalman filter's Riccati equation has no solution ({exc}); "
                          "the measured channels must make every mode observable") from None
    L = P @ C.T @ np.linalg.inv(C @ P @ C.T + V)
    return L, P


class KalmanFilter:
    """A steady-state Kalman filter on a discrete model, run on the controller's own commands.

    ``correct(y)`` forms the posterior from a measurement (the yaw innovation wrapped into [-pi, pi)) and
    ``predict(u)`` propagates it with the wrench that was applied: ``prior = A post + B (u - u_op)``. The state may
    extend the 12-state (disturbance states appended); measurements index its first 12 entries.

    With a heading frame (the default), the filter's state keeps world-frame positions, velocities and any
    world-frame disturbance (``world_pairs``), as the measurement has them, but its model and gain are the
    heading-aligned ones (``quadsim.vehicle.heading``): an innovation is rotated into the frame of the vehicle's
    believed heading before the gain sees it and the correction is rotated back out, and a prediction is made in
    that frame. Since the model and the noise are the same in every horizontal direction, this is exactly the
    filter of the hover model linearized at that heading.

    Attributes:
        A, B, u_op: the model; measured: measured state indices; L: (n, m) gain; P: prior covariance.
        estimate: (n,) the latest posterior.
    """

    def __init__(self, A: np.ndarray, B: np.ndarray, u_op: np.ndarray, measured: np.ndarray,
                 W: np.ndarray, V: np.ndarray, heading_frame: bool = True,
                 world_pairs: tuple[tuple[int, int], ...] = WORLD_PAIRS):
        self.A, self.B, self.u_op = A, B, u_op
        self.measured = np.asarray(measured)
        n, m = A.shape[0], len(self.measured)
        C = np.zeros((m, n))
        C[np.arange(m), self.measured] = 1.0
        self.C, self.W, self.V = C, W, V
        self.L, self.P = steady_state_kalman(A, C, W, V)
        psi = np.flatnonzero(self.measured == S.PSI)
        self._psi_row = int(psi[0]) if psi.size else None
        self._all_measured = np.array_equal(self.measured, np.arange(S.NX))
        self._c = -B @ u_op
        self._prior = np.zeros(n)
        self.estimate = np.zeros(n)
        self.heading_frame = bool(heading_frame)
        if self.heading_frame:
            # the heading-frame gain and model applied to world-form vectors at any heading: five terms each
            # (quadsim.vehicle.heading.conjugation_terms), one product per correction and per prediction
            rows = {int(s): r for r, s in enumerate(self.measured)}  # measured state -> innovation row
            innovation_pairs = tuple((rows[a], rows[b]) for a, b in world_pairs if a in rows and b in rows)
            state_maps = heading_maps(world_pairs, n)
            fixed = (np.eye(1), np.zeros((1, 1)), np.zeros((1, 1)))
            inputs = tuple(np.kron(P, np.eye(B.shape[1])) for P in fixed)
            self._L_terms = np.ascontiguousarray(
                conjugation_terms(self.L, state_maps, heading_maps(innovation_pairs, m)).reshape(5 * n, m))
            model = np.concatenate([conjugation_terms(A, state_maps, state_maps),
                                    conjugation_terms(B, state_maps, inputs),
                                    conjugation_terms(self._c[:, None], state_maps, fixed)], axis=2)
            self._model_terms = np.ascontiguousarray(model.reshape(5 * n, n + B.shape[1] + 1))
            self._k = np.ones(5)
            self._xu = np.zeros(n + B.shape[1] + 1)
            self._xu[-1] = 1.0
            self._n = n

    def reset(self, x0: np.ndarray) -> None:
        self._prior = np.zeros(self.A.shape[0])
        self._prior[: len(x0)] = x0
        self.estimate = self._prior.copy()

    def correct(self, y: np.ndarray) -> np.ndarray:
        prior = self._prior
        if self._all_measured:
            innovation = y - prior[:S.NX]
        else:
            innovation = y[self.measured] - prior[self.measured]
        if self._psi_row is not None:
            r = self._psi_row
            e = innovation.item(r)
            if not -math.pi <= e < math.pi:
                innovation[r] = yaw_difference(e, 0.0)
        if not self.heading_frame:
            self.estimate = prior + self.L.dot(innovation)
            return self.estimate
        k = coefficients(prior.item(S.PSI), self._k)  # the frame of the vehicle's believed heading
        self.estimate = prior + k.dot(self._L_terms.dot(innovation).reshape(5, self._n))
        return self.estimate

    def predict(self, u: np.ndarray) -> None:
        if not self.heading_frame:
            prior = self.A.dot(self.estimate)
            prior += self.B.dot(u)
            prior += self._c
            self._prior = prior
            return
        xu, n = self._xu, self._n
        xu[:n] = self.estimate
        xu[n:-1] = u
        k = coefficients(self.estimate.item(S.PSI), self._k)
        self._prior = k.dot(self._model_terms.dot(xu).reshape(5, n))


def measurement_model(ctx: DesignContext, channels, min_std: float) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """(channels, measured state indices, measurement covariance V) of a filter: the sensor ``channels`` its
    ``measure`` option names, else (None) those the scenario provides, and the scenario's noise levels.

    Raises DesignError when the option names a channel the scenario's sensors do not provide.
    """
    channels = tuple(dict.fromkeys(ctx.sensors if channels is None else channels))
    missing = [c for c in channels if c not in ctx.sensors]
    if missing:
        raise DesignError(f"measure names {', '.join(missing)}, which the scenario's sensors do not provide "
                          f"(sensors.channels = {list(ctx.sensors)})")
    measured = S.measured_states(channels)
    std = np.maximum(ctx.noise.per_state()[measured], min_std)
    return channels, measured, np.diag(std**2)


class KalmanLQR(Controller):
    """DLQR on the posterior estimate of a steady-state Kalman filter (thesis model 5).

    Attributes:
        K: (4, 12) DLQR gain; kf: the filter.
    """

    def __init__(self, ctx: DesignContext):
        opts: KalmanOptions = ctx.options
        continuous = hover_model(ctx.params)
        model = discretize(continuous, ctx.dt)
        Q, R = opts.matrices(model.states, model.inputs, ctx.params)
        self.K = dlqr(model.A, model.B, Q, R)[0]
        self.law = StateFeedback(self.K, ctx)  # model 4's law, on the estimate
        self.measures, measured, V = measurement_model(ctx, opts.measure, opts.min_noise_std)
        W = process_noise(continuous.A, ctx.dt, opts.process_accel, opts.process_angular_accel)
        self.kf = KalmanFilter(model.A, model.B, model.u_op, measured, W, V, opts.heading_frame)
        self.rate_hz = ctx.rate_hz

    def reset(self, x0: np.ndarray, reference: ReferenceSamples) -> None:
        self.kf.reset(x0)
        self.estimate = self.kf.estimate  # the filter's latest posterior (the base's attribute)
        self.law.reset(x0, reference)

    def update(self, j: int, t: float, y: np.ndarray) -> np.ndarray:
        self.estimate = post = self.kf.correct(y)
        u = self.law.update(j, t, post[:S.NX])
        self.kf.predict(u)
        return u

    def linear_law(self) -> LinearLaw:
        """Model 4's gain on the filter's posterior; the law's state is the filter's prior."""
        kf = self.kf
        return LinearLaw.on_a_filter(kf.A, kf.B, kf.L, kf.C, -self.law.K_tracking)


def make_model5(ctx: DesignContext) -> KalmanLQR:
    return KalmanLQR(ctx)
