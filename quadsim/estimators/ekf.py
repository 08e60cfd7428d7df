"""The ``ekf`` estimator: an error-state extended Kalman filter on the IMU, corrected by position (and velocity)
fixes fused at the time they were taken.

Nominal state: position p and velocity v (world frame, z up, m and m/s), the attitude as a unit quaternion q
(body to world, w x y z), the gyroscope's bias b_g (rad/s) and the accelerometer's b_a (m/s^2). Its error is the
15-vector [dp, dv, dtheta, db_g, db_a], dtheta the small rotation in the body frame (R_true = R exp([dtheta]x)),
as in Sola, "Quaternion kinematics for the error-state Kalman filter" (2017), section 5 (local angular error).

Prediction, with every IMU reading (gyro w_m, specific force f_m, the reading at the end of the interval dt):

    w = w_m - b_g,   f = f_m - b_a,   a = R f - g e3
    p += v dt + a dt^2 / 2,   v += a dt,   q = q (x) exp(w dt),   b decays as its Gauss-Markov process
    F: how that carries a small error (``ErrorStateEKF.jacobian``: dv = -R [f]x dtheta - R db_a per second,
       dtheta turned by exp(-[w dt]x) less db_g dt, the biases decayed)
    Q = dt diag(0, R diag(N_a^2) R^T, diag(N_g^2), diag(K_g^2), diag(K_a^2))     (the IMU's figures)

A fix taken at t (position, velocity: H picks dp or dv; its noise the channel's) is fused at t: the filter keeps
its states and readings since the oldest fix that may still arrive (and the fixes fused there), goes back to the
state at t, corrects it, and replays the readings since with the fixes taken after t, in the order taken (PX4's
EKF2 fuses on a delayed horizon for the same reason). Attitude and rate readings
are not fused (the gyroscope measures the rates better). What it hands on: position, velocity, the Euler angles of
q, and the Euler rates of the bias-corrected gyroscope.

Alignment (``align``, on by default): the vehicle is taken to be unaccelerated at its believed initial state when
the first IMU reading is taken, as a flight controller aligns on the ground before take-off, so the biases start
at that reading's difference from what such a vehicle reads (specific force R^T g e3, its body rates), known to
the reading's white noise.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from quadsim.errors import DesignError
from quadsim.estimators.base import Estimator, EstimatorContext, Pending
from quadsim.vehicle import state as S

N_ERROR = 15
P_, V_, TH_, BG_, BA_ = (slice(3 * i, 3 * i + 3) for i in range(5))
"""The error state's blocks: position, velocity, attitude, gyroscope bias, accelerometer bias."""
FUSED = ("position", "velocity")
"""The channels the filter corrects with."""
HISTORY_S = 0.5
"""s of states and readings kept beyond the largest fix latency (a fix older than that is fused at the oldest)."""
INITIAL_ATTITUDE_STD = 1e-3
"""rad: how well the filter believes it knows the attitude it starts from (the flight's believed initial state)."""


def skew(v: np.ndarray) -> np.ndarray:
    """[v]x, the matrix of the cross product v x ."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The Hamilton product a (x) b of quaternions (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def quat_exp(rotation: np.ndarray) -> np.ndarray:
    """The unit quaternion of a rotation vector (rad)."""
    angle = float(np.linalg.norm(rotation))
    if angle < 1e-12:
        return np.array([1.0, *(0.5 * rotation)])
    axis = rotation / angle
    return np.array([math.cos(0.5 * angle), *(math.sin(0.5 * angle) * axis)])


def quat_matrix(q: np.ndarray) -> np.ndarray:
    """The rotation matrix (body to world) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


class Nominal:
    """The filter's nominal state: p, v (3,), q (4,), b_g, b_a (3,)."""

    def __init__(self, p: np.ndarray, v: np.ndarray, q: np.ndarray, bg: np.ndarray, ba: np.ndarray):
        self.p, self.v, self.q, self.bg, self.ba = p, v, q, bg, ba

    def boxplus(self, dx: np.ndarray) -> Nominal:
        """The state moved by an error dx (15,): the correction injected."""
        q = quat_multiply(self.q, quat_exp(dx[TH_]))
        return Nominal(self.p + dx[P_], self.v + dx[V_], q / np.linalg.norm(q), self.bg + dx[BG_], self.ba + dx[BA_])

    def boxminus(self, other: Nominal) -> np.ndarray:
        """The error dx (15,) that moves ``other`` to this state (``boxplus``'s inverse)."""
        dq = quat_multiply(np.array([other.q[0], *(-other.q[1:])]), self.q)
        if dq[0] < 0:
            dq = -dq  # the same rotation, the short way
        sine = float(np.linalg.norm(dq[1:]))
        dtheta = dq[1:] * (2.0 * math.atan2(sine, dq[0]) / sine if sine > 1e-12 else 2.0)
        return np.concatenate([self.p - other.p, self.v - other.v, dtheta, self.bg - other.bg, self.ba - other.ba])


class ErrorStateEKF:
    """The filter's mathematics: propagation, its Jacobian and noise, and a correction (see the module's
    docstring). ``decay_g``, ``decay_a`` are 1 / tau (1/s, 0 for an unbounded correlation time) per axis; the
    noise figures per axis, as ``quadsim.vehicle.imu.SensorFigures`` holds them."""

    def __init__(self, gravity: float, gyro_density: np.ndarray, accel_density: np.ndarray, gyro_walk: np.ndarray,
                 accel_walk: np.ndarray, decay_g: np.ndarray, decay_a: np.ndarray):
        self.g = gravity
        self.Ng2, self.Na2 = gyro_density**2, accel_density**2
        self.Kg2, self.Ka2 = gyro_walk**2, accel_walk**2
        self.decay_g, self.decay_a = decay_g, decay_a
        self._q_cache: dict[float, np.ndarray] = {}

    def propagate(self, x: Nominal, gyro: np.ndarray, accel: np.ndarray, dt: float) -> Nominal:
        """The nominal state dt s later, under a held reading (rad/s, m/s^2)."""
        return self.step(x, gyro, accel, dt)[0]

    def jacobian(self, x: Nominal, gyro: np.ndarray, accel: np.ndarray, dt: float) -> np.ndarray:
        """F (15, 15): how ``propagate`` carries a small error over dt (exact to first order in the error; the
        rotation's right Jacobian to second order in w dt)."""
        return self.step(x, gyro, accel, dt)[1]

    def noise(self, x: Nominal, dt: float) -> np.ndarray:
        """Q (15, 15): the error's process noise over dt."""
        return self._noise(quat_matrix(x.q), dt)

    def step(self, x: Nominal, gyro: np.ndarray, accel: np.ndarray,
             dt: float) -> tuple[Nominal, np.ndarray, np.ndarray]:
        """The propagated state, F and Q of one IMU interval, sharing what they have in common."""
        w, f = gyro - x.bg, accel - x.ba
        R = quat_matrix(x.q)
        a = R @ f
        a[2] -= self.g
        turn_q = quat_exp(w * dt)
        q = quat_multiply(x.q, turn_q)
        decay_g, decay_a = np.exp(-self.decay_g * dt), np.exp(-self.decay_a * dt)
        moved = Nominal(x.p + x.v * dt + 0.5 * a * dt * dt, x.v + a * dt, q / np.linalg.norm(q), x.bg * decay_g,
                        x.ba * decay_a)
        dv_dtheta = -R @ skew(f)
        F = np.eye(N_ERROR)
        F[P_, V_] = np.eye(3) * dt
        F[P_, TH_], F[P_, BA_] = 0.5 * dt * dt * dv_dtheta, -0.5 * dt * dt * R
        F[V_, TH_], F[V_, BA_] = dt * dv_dtheta, -dt * R
        F[TH_, TH_] = quat_matrix(turn_q).T  # exp(-[w dt]x)
        F[TH_, BG_] = -dt * (np.eye(3) - 0.5 * dt * skew(w))
        F[BG_, BG_] = np.diag(decay_g)
        F[BA_, BA_] = np.diag(decay_a)
        return moved, F, self._noise(R, dt)

    def _noise(self, R: np.ndarray, dt: float) -> np.ndarray:
        isotropic = self.Na2[0] == self.Na2[1] == self.Na2[2]
        if isotropic and dt in self._q_cache:  # R diag(N_a^2) R^T = N_a^2 I: the same for every attitude
            return self._q_cache[dt]
        Q = np.zeros((N_ERROR, N_ERROR))
        Q[V_, V_] = R @ np.diag(self.Na2) @ R.T * dt
        Q[TH_, TH_] = np.diag(self.Ng2) * dt
        Q[BG_, BG_] = np.diag(self.Kg2) * dt
        Q[BA_, BA_] = np.diag(self.Ka2) * dt
        if isotropic:
            Q[V_, V_] = np.diag(self.Na2) * dt
            self._q_cache = {dt: Q}
        return Q

    @staticmethod
    def correct(x: Nominal, P: np.ndarray, H: np.ndarray, residual: np.ndarray,
                noise: np.ndarray) -> tuple[Nominal, np.ndarray]:
        """The state and covariance corrected by a measurement (residual = measured - predicted, its noise
        covariance ``noise``), Joseph form."""
        S_ = H @ P @ H.T + noise
        K = np.linalg.solve(S_, H @ P).T
        A = np.eye(N_ERROR) - K @ H
        return x.boxplus(K @ residual), A @ P @ A.T + K @ noise @ K.T


@dataclass(frozen=True)
class EkfOptions:
    """The ``ekf`` estimator's options (``[estimator]``, beside ``kind``)."""

    align: bool = True
    """start the biases from the first IMU reading, the vehicle taken to be unaccelerated at its initial state"""


class Ekf(Estimator):
    """The error-state EKF, as an estimator (``quadsim.estimators``' contract).

    Args:
        ctx: the estimator context: the IMU's figures and rate, the channels' latencies and noise.
    Raises:
        DesignError: no IMU, or no position channel.
    """

    summary = "error-state EKF on the IMU, fusing position and velocity fixes at the time they were taken"
    provides = S.ALL_CHANNELS
    options = EkfOptions

    def __init__(self, ctx: EstimatorContext):
        if ctx.imu is None:
            raise DesignError("predicts with the IMU: it needs [sensors.imu]")
        channels = {c.name: c for c in ctx.channels}
        if "position" not in channels:
            raise DesignError("corrects with position fixes: it needs the position channel")
        g, a = ctx.imu.gyro, ctx.imu.accel

        def decay(tau):
            return np.zeros(3) if tau is None else 1.0 / np.asarray(tau)

        self.filter = ErrorStateEKF(ctx.params.gravity, np.asarray(g.noise_density), np.asarray(a.noise_density),
                                    np.asarray(g.random_walk), np.asarray(a.random_walk), decay(g.correlation_time),
                                    decay(a.correlation_time))

        def bias_var(sensor) -> np.ndarray:  # the turn-on bias and the wandering bias's stationary spread
            tau = np.full(3, 0.0) if sensor.correlation_time is None else np.asarray(sensor.correlation_time)
            return np.asarray(sensor.turn_on_bias) ** 2 + np.asarray(sensor.random_walk) ** 2 * tau / 2

        self._bias_var = bias_var(g), bias_var(a)
        self._align = ctx.options.align if isinstance(ctx.options, EkfOptions) else True
        rate = ctx.imu_rate_hz
        self._white_var = np.asarray(g.noise_density) ** 2 * rate, np.asarray(a.noise_density) ** 2 * rate
        self._fix_var = {name: max(channels[name].noise_std, 1e-6) ** 2 for name in FUSED if name in channels}
        self._H = {name: np.eye(3, N_ERROR, k=0 if name == "position" else 3) for name in FUSED}
        latest = max([c.latency for c in ctx.channels] + [0.0])
        self._keep = int(math.ceil((latest + HISTORY_S) * ctx.imu_rate_hz)) + 2
        self.reset(np.zeros(S.NX))

    def reset(self, x0: np.ndarray) -> None:
        phi, theta, psi = (float(v) for v in x0[S.ATTITUDE])
        self.x = Nominal(x0[S.POSITION].astype(float), x0[S.VELOCITY].astype(float),
                         np.array(S.euler_to_quat(phi, theta, psi)), np.zeros(3), np.zeros(3))
        spread = np.concatenate([np.full(3, self._fix_var["position"]),
                                 np.full(3, max(self._fix_var.get("velocity", 0.0), 1e-4)),
                                 np.full(3, INITIAL_ATTITUDE_STD**2), self._bias_var[0], self._bias_var[1]])
        self.P = np.diag(spread)
        # (t, reading, the state predicted to t before the fixes taken then, its covariance) of each kept reading
        self._history: deque[tuple[float, np.ndarray, Nominal, np.ndarray]] = deque(maxlen=self._keep)
        # (t, channel, value) of each fix fused at a kept reading, in the order taken
        self._fixes: list[tuple[float, str, np.ndarray]] = []
        self._gyro = np.array(S.euler_rates_to_body_rates(phi, theta, *(float(v) for v in x0[S.RATE])))
        self._t: float | None = None

    def _aligned(self, reading: np.ndarray) -> None:
        """The biases of the first reading of an unaccelerated vehicle at the believed state, and their spread."""
        R = quat_matrix(self.x.q)
        at_rest = R.T @ np.array([0.0, 0.0, self.filter.g])
        self.x.bg, self.x.ba = reading[:3] - self._gyro, reading[3:] - at_rest
        self.P[BG_, BG_] = np.diag(self._white_var[0])
        self.P[BA_, BA_] = np.diag(self._white_var[1])

    def imu(self, t: float, gyro: np.ndarray, accel: np.ndarray) -> None:
        reading = np.concatenate([gyro, accel])
        if self._t is None and self._align:
            self._aligned(reading)
        if self._t is not None:
            self.x, self.P = self._predicted(self.x, self.P, t - self._t, reading)
        self._t = t
        self._gyro = reading[:3]
        evicting = len(self._history) == self._keep
        self._history.append((t, reading, self.x, self.P))
        if evicting:  # the fixes fused at the reading let go are in every state kept, for good
            oldest = self._history[0][0] - 1e-12
            while self._fixes and self._fixes[0][0] < oldest:
                self._fixes.pop(0)

    def _predicted(self, x: Nominal, P: np.ndarray, dt: float, reading: np.ndarray) -> tuple[Nominal, np.ndarray]:
        moved, F, Q = self.filter.step(x, reading[:3], reading[3:], dt)
        return moved, F @ P @ F.T + Q

    def fix(self, t: float, channel: str, value: np.ndarray) -> None:
        if channel not in self._fix_var:
            return
        measured = (t, channel, np.asarray(value, dtype=float))
        if not self._history:  # before the first reading: the belief it starts from, corrected
            self.x, self.P = self._fused(self.x, self.P, measured)
            return
        times = [entry[0] for entry in self._history]
        self._fixes.insert(bisect.bisect_right(self._fixes, t, key=lambda f: f[0]), measured)
        self._replay(max(bisect.bisect_right(times, t + 1e-12) - 1, 0), times)

    def _fused(self, x: Nominal, P: np.ndarray, measured: tuple[float, str, np.ndarray]) -> tuple[Nominal, np.ndarray]:
        _, channel, value = measured
        current = x.p if channel == "position" else x.v
        return ErrorStateEKF.correct(x, P, self._H[channel], value - current, np.eye(3) * self._fix_var[channel])

    def _replay(self, at: int, times: list[float]) -> None:
        """From the kept state at reading ``at`` (as predicted, before that reading's fixes) to now: each reading's
        prediction again, and after it every kept fix taken between it and the next reading, in the order taken
        (a fix older than every kept reading at the oldest)."""
        entries = list(self._history)
        fixes = self._fixes
        first = 0 if at == 0 else bisect.bisect_left(fixes, times[at] - 1e-12, key=lambda f: f[0])
        self._history = deque(entries[:at], maxlen=self._keep)
        _, _, x, P = entries[at]
        for k in range(at, len(entries)):
            t_k, reading = entries[k][0], entries[k][1]
            if k > at:
                x, P = self._predicted(x, P, t_k - entries[k - 1][0], reading)
            self._history.append((t_k, reading, x, P))
            until = times[k + 1] - 1e-12 if k + 1 < len(entries) else math.inf
            while first < len(fixes) and fixes[first][0] < until:
                x, P = self._fused(x, P, fixes[first])
                first += 1
        self.x, self.P = x, P

    def estimate(self, j: int, t: float, pending: Pending) -> np.ndarray:
        x = self.x
        phi, theta, psi = S.quat_to_euler(*(float(v) for v in x.q))
        p, q, r = (float(v) for v in self._gyro - x.bg)
        out = np.empty(S.NX)
        out[S.POSITION], out[S.VELOCITY] = x.p, x.v
        out[S.ATTITUDE] = phi, theta, psi
        out[S.RATE] = S.body_rates_to_euler_rates(phi, theta, p, q, r)
        return out

    def covariance(self) -> np.ndarray:
        """(12, 12): the handed-on state's error covariance, position, velocity and attitude (the body-frame angle
        error turned into Euler angle errors, to first order); the rates' entries NaN (not a filter state)."""
        out = np.full((S.NX, S.NX), np.nan)
        phi, theta, _ = S.quat_to_euler(*(float(v) for v in self.x.q))
        W = euler_rate_matrix(phi, theta)
        T = np.zeros((9, N_ERROR))
        T[0:3, P_], T[3:6, V_], T[6:9, TH_] = np.eye(3), np.eye(3), W
        C = T @ self.P @ T.T
        index = np.concatenate([S.POSITION, S.VELOCITY, S.ATTITUDE])
        out[np.ix_(index, index)] = C
        return out


def euler_rate_matrix(phi: float, theta: float) -> np.ndarray:
    """W: the Euler angles' rates of body rates (thesis Eq. 2.9), also their small changes of a small body-frame
    rotation."""
    sf, cf, tt, ct = math.sin(phi), math.cos(phi), math.tan(theta), math.cos(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])
