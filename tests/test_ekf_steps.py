"""The ekf estimator's own steps, driven by hand without a flight: its quaternion helpers, one propagation, its
process noise, what it is built from a context, its alignment, fixes (in order and late) and what it hands on.

Independent sources: scipy's ``Rotation`` (quaternion products, rotation vectors, matrices and ZYX Euler angles,
code we did not write) for the attitude arithmetic and for the Euler angles' sensitivity to a small body-frame
rotation; the motion under a held reading written out from its physics (a held specific force and rate); the
stationary variance of a first-order Gauss-Markov bias, K^2 tau / 2, and the variance of white noise sampled at
rate r, N^2 r (both standard results of inertial sensor modelling); filterpy's KalmanFilter for a reading's
covariance prediction; a filter fed the same readings and fixes in the order they were taken, for the late fixes.
The update's arithmetic itself is checked against filterpy in tests/test_ekf.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from scipy.spatial.transform import Rotation

from quadsim.errors import DesignError
from quadsim.estimators.base import ChannelFigures, EstimatorContext
from quadsim.estimators.ekf import (
    BA_,
    BG_,
    N_ERROR,
    TH_,
    V_,
    Ekf,
    EkfOptions,
    ErrorStateEKF,
    Nominal,
    euler_rate_matrix,
    quat_exp,
    quat_matrix,
    quat_multiply,
    skew,
)
from quadsim.vehicle import state as S
from quadsim.vehicle.imu import ImuFigures, SensorFigures

RNG_SEED = 7


def rotation(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(q, scalar_first=True)


def test_the_quaternion_helpers_are_scipys_rotations():
    """Hamilton product, rotation vector to quaternion (the short way, w >= 0), quaternion to body-to-world matrix
    and the cross-product matrix, each against scipy on random rotations, and a rotation vector below the helper's
    1e-12 rad threshold to its first-order quaternion."""
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(20):
        a, b = Rotation.random(rng=rng), Rotation.random(rng=rng)
        qa, qb = a.as_quat(scalar_first=True), b.as_quat(scalar_first=True)
        np.testing.assert_allclose(quat_matrix(qa), a.as_matrix(), atol=1e-12)
        np.testing.assert_allclose(quat_matrix(quat_multiply(qa, qb)), (a * b).as_matrix(), atol=1e-12)
        v = rng.normal(size=3)
        v *= rng.uniform(0.1, 3.0) / np.linalg.norm(v)
        q = quat_exp(v)
        assert q[0] > 0 and np.isclose(np.linalg.norm(q), 1.0, atol=1e-14)
        np.testing.assert_allclose(q, Rotation.from_rotvec(v).as_quat(scalar_first=True, canonical=True), atol=1e-12)
        u = rng.normal(size=3)
        np.testing.assert_allclose(skew(v) @ u, np.cross(v, u), atol=1e-14)
    tiny = np.array([3e-13, -2e-13, 1e-13])
    np.testing.assert_array_equal(quat_exp(tiny), [1.0, *(0.5 * tiny)])


def a_state(rng: np.random.Generator) -> Nominal:
    return Nominal(rng.normal(size=3), rng.normal(size=3), Rotation.random(rng=rng).as_quat(scalar_first=True),
                   rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.3)


def test_boxminus_undoes_boxplus_the_short_way():
    """An error moved in and read back is itself (each block, the rotation under pi); a rotation past pi reads back
    as the same rotation the short way, the rotation vector of length 2 pi - |dtheta| about the opposite axis; a
    rotation far under 1e-12 rad reads back to its own first order."""
    rng = np.random.default_rng(RNG_SEED)
    x = a_state(rng)
    for _ in range(10):
        dx = rng.normal(size=N_ERROR)
        dx[TH_] *= rng.uniform(0.1, 3.0) / np.linalg.norm(dx[TH_])
        moved = x.boxplus(dx)
        np.testing.assert_allclose(moved.boxminus(x), dx, atol=1e-10)
        np.testing.assert_allclose(rotation(moved.q).as_matrix(),
                                   (rotation(x.q) * Rotation.from_rotvec(dx[TH_])).as_matrix(), atol=1e-12)
    long_way = np.zeros(N_ERROR)
    long_way[TH_] = [0.0, 4.0, 0.0]
    np.testing.assert_allclose(x.boxplus(long_way).boxminus(x)[TH_], [0.0, 4.0 - 2 * math.pi, 0.0], atol=1e-10)
    level = Nominal(np.zeros(3), np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), np.zeros(3))
    np.testing.assert_array_equal(level.boxminus(level), np.zeros(N_ERROR))  # no rotation at all: no 0 / 0
    tiny = np.zeros(N_ERROR)
    tiny[TH_] = [4e-13, -2e-13, 1e-13]
    np.testing.assert_allclose(level.boxplus(tiny).boxminus(level)[TH_], tiny[TH_], rtol=1e-9, atol=0)


def anisotropic_filter(gravity: float = 9.81) -> ErrorStateEKF:
    """Figures of distinct sizes per axis and sensor, none of them 1 (so a square cannot pass for another power)."""
    return ErrorStateEKF(gravity, np.array([0.3, 0.4, 0.5]), np.array([0.2, 0.6, 0.7]), np.array([0.05, 0.06, 0.08]),
                         np.array([0.02, 0.03, 0.09]), np.array([0.2, 0.5, 0.0]), np.array([0.1, 0.0, 0.4]))


def test_one_propagation_is_the_motion_under_the_held_bias_corrected_reading():
    """Over 20 ms of a held reading (gyro w_m, specific force f_m) from a tilted, moving, biased state: the attitude
    turned by (w_m - b_g) dt in the body frame, the velocity by a = R (f_m - b_a) - g e3 times dt, the position by
    v dt + a dt^2 / 2 (the acceleration held over the interval), each bias decayed by exp(-dt / tau) on its own
    axis (kept where tau is unbounded)."""
    rng = np.random.default_rng(RNG_SEED)
    f, x, dt = anisotropic_filter(), a_state(rng), 0.02
    gyro, accel = np.array([0.4, -1.1, 2.0]), np.array([0.7, -0.4, 10.3])
    moved = f.propagate(x, gyro, accel, dt)
    R = rotation(x.q)
    a = R.apply(accel - x.ba) - [0.0, 0.0, 9.81]
    np.testing.assert_allclose(moved.v, x.v + a * dt, rtol=0, atol=1e-12)
    np.testing.assert_allclose(moved.p, x.p + x.v * dt + 0.5 * a * dt**2, rtol=0, atol=1e-12)
    turned = R * Rotation.from_rotvec((gyro - x.bg) * dt)
    np.testing.assert_allclose(quat_matrix(moved.q), turned.as_matrix(), atol=1e-12)
    assert np.isclose(np.linalg.norm(moved.q), 1.0, atol=1e-15)
    np.testing.assert_allclose(moved.bg, x.bg * np.exp(-np.array([0.2, 0.5, 0.0]) * dt), rtol=1e-14)
    np.testing.assert_allclose(moved.ba, x.ba * np.exp(-np.array([0.1, 0.0, 0.4]) * dt), rtol=1e-14)
    assert not np.allclose(moved.bg, x.bg, rtol=1e-4, atol=0)  # the decay is visible at this dt
    np.testing.assert_array_equal(x.p, a_state(np.random.default_rng(RNG_SEED)).p)  # the state itself untouched


def test_the_process_noise_is_the_imus_figures_over_the_interval():
    """Q over dt: the accelerometer's white noise turned into the world frame, R diag(N_a^2) R^T dt, on the
    velocity; the gyroscope's, N_g^2 dt, on the attitude; the biases' drives, K^2 dt; nothing on the position and
    no cross terms. With isotropic accelerometer noise the velocity block is N_a^2 dt I at every attitude, and each
    interval gets its own."""
    rng = np.random.default_rng(RNG_SEED)
    f, x, dt = anisotropic_filter(), a_state(rng), 0.004
    Q = f.noise(x, dt)
    R = quat_matrix(x.q)
    expected = np.zeros((N_ERROR, N_ERROR))
    expected[V_, V_] = R @ np.diag([0.04, 0.36, 0.49]) @ R.T * dt
    expected[TH_, TH_] = np.diag([0.09, 0.16, 0.25]) * dt
    expected[BG_, BG_] = np.diag([0.0025, 0.0036, 0.0064]) * dt
    expected[BA_, BA_] = np.diag([0.0004, 0.0009, 0.0081]) * dt
    np.testing.assert_allclose(Q, expected, rtol=1e-12, atol=1e-18)
    for densities in ([0.2, 0.6, 0.6], [0.6, 0.2, 0.6], [0.6, 0.6, 0.2]):  # two axes alike are not isotropic
        two_alike = ErrorStateEKF(9.81, np.full(3, 0.3), np.array(densities), np.zeros(3), np.zeros(3), np.zeros(3),
                                  np.zeros(3))
        np.testing.assert_allclose(two_alike.noise(x, dt)[V_, V_], R @ np.diag(np.square(densities)) @ R.T * dt,
                                   rtol=1e-12, atol=1e-18)
    np.testing.assert_array_equal(f.step(x, np.zeros(3), np.zeros(3), dt)[2], Q)
    assert np.abs(Q[V_, V_] - np.diag(np.diag(Q[V_, V_]))).max() > 1e-4  # turned: not diagonal at this attitude
    isotropic = ErrorStateEKF(9.81, np.full(3, 0.3), np.full(3, 0.2), np.full(3, 0.05), np.full(3, 0.02), np.zeros(3),
                              np.zeros(3))
    for interval in (0.004, 0.002, 0.004):
        for _ in range(2):
            Q = isotropic.noise(a_state(rng), interval)
            np.testing.assert_allclose(Q[V_, V_], np.eye(3) * 0.04 * interval, rtol=1e-12, atol=0)
            np.testing.assert_allclose(Q[TH_, TH_], np.eye(3) * 0.09 * interval, rtol=1e-12, atol=0)


GYRO = SensorFigures(noise_density=(0.001, 0.002, 0.003), random_walk=(1e-4, 2e-4, 3e-4),
                     correlation_time=(100.0, 200.0, 400.0), turn_on_bias=(0.01, 0.02, 0.03))
ACCEL = SensorFigures(noise_density=(0.01, 0.02, 0.04), random_walk=(1e-3, 2e-3, 4e-3), correlation_time=None,
                      turn_on_bias=(0.1, 0.2, 0.3))
IMU_RATE = 200.0


def context(params, channels=(("position", 0.013, 0.004), ("velocity", 0.0, 0.02)), options=None,
            imu=ImuFigures(GYRO, ACCEL)) -> EstimatorContext:
    """A context by hand: channels as (name, latency s, noise std), fixes at 50 Hz, the IMU at 200 Hz."""
    figures = tuple(ChannelFigures(name, latency, 50.0, noise) for name, latency, noise in channels)
    return EstimatorContext(params=params, rate_hz=100.0, channels=figures, options=options, imu=imu,
                            imu_rate_hz=IMU_RATE)


def a_start() -> np.ndarray:
    """A believed initial state: 1.5 m up, moving, tilted, at a heading, turning."""
    x0 = np.zeros(S.NX)
    x0[S.POSITION], x0[S.VELOCITY] = (0.3, -0.2, 1.5), (0.5, 0.1, -0.2)
    x0[S.ATTITUDE], x0[S.RATE] = (0.1, -0.2, 0.7), (0.3, -0.1, 0.2)
    return x0


def test_what_it_is_built_from_and_refuses(params):
    """The filter's figures are the IMU's (squared densities and walks, 1 / tau, 0 for an unbounded correlation
    time) and gravity the vehicle's; without an IMU or a position channel the estimator refuses, naming what it
    needs."""
    ekf = Ekf(context(params))
    f = ekf.filter
    assert f.g == params.gravity
    np.testing.assert_allclose(f.Ng2, np.square(GYRO.noise_density), rtol=1e-15)
    np.testing.assert_allclose(f.Na2, np.square(ACCEL.noise_density), rtol=1e-15)
    np.testing.assert_allclose(f.Kg2, np.square(GYRO.random_walk), rtol=1e-15)
    np.testing.assert_allclose(f.Ka2, np.square(ACCEL.random_walk), rtol=1e-15)
    np.testing.assert_allclose(f.decay_g, 1.0 / np.array([100.0, 200.0, 400.0]), rtol=1e-15)
    np.testing.assert_array_equal(f.decay_a, np.zeros(3))
    swapped = Ekf(context(params, imu=ImuFigures(ACCEL, GYRO))).filter  # the other sensor with the finite tau
    np.testing.assert_array_equal(swapped.decay_g, np.zeros(3))
    np.testing.assert_allclose(swapped.decay_a, 1.0 / np.array([100.0, 200.0, 400.0]), rtol=1e-15)
    with pytest.raises(DesignError, match=r"^predicts with the IMU: it needs \[sensors.imu\]$"):
        Ekf(context(params, imu=None))
    with pytest.raises(DesignError, match=r"^corrects with position fixes: it needs the position channel$"):
        Ekf(context(params, channels=(("velocity", 0.0, 0.02),)))


def test_its_starting_belief_is_the_fixes_noise_and_the_biases_spread(params):
    """After reset at a believed state: that state, no biases, and a diagonal covariance of the position fix's
    variance, the velocity fix's (at least 1e-4 (m/s)^2, also without a velocity channel), 1e-6 rad^2 of attitude,
    and each bias's turn-on variance plus its Gauss-Markov wander's stationary variance K^2 tau / 2 (none for an
    unbounded correlation time, the accelerometer's here); a position fix of no noise is taken as 1 um."""
    x0 = a_start()
    ekf = Ekf(context(params))
    ekf.reset(x0)
    np.testing.assert_array_equal(ekf.x.p, x0[S.POSITION])
    np.testing.assert_array_equal(ekf.x.v, x0[S.VELOCITY])
    np.testing.assert_allclose(rotation(ekf.x.q).as_euler("ZYX")[::-1], x0[S.ATTITUDE], atol=1e-12)
    np.testing.assert_array_equal(np.concatenate([ekf.x.bg, ekf.x.ba]), np.zeros(6))
    gyro_spread = np.square(GYRO.turn_on_bias) + np.square(GYRO.random_walk) * np.array([100.0, 200.0, 400.0]) / 2
    accel_spread = np.square(ACCEL.turn_on_bias)
    expected = np.concatenate([np.full(3, 0.004**2), np.full(3, 0.02**2), np.full(3, 1e-6), gyro_spread,
                               accel_spread])
    np.testing.assert_allclose(ekf.P, np.diag(expected), rtol=1e-12, atol=0)
    for channels in ((("position", 0.0, 0.0), ("velocity", 0.0, 0.005)), (("position", 0.0, 0.0),)):
        quiet = Ekf(context(params, channels=channels))
        quiet.reset(x0)
        np.testing.assert_allclose(np.diag(quiet.P)[:6], [1e-12] * 3 + [1e-4] * 3, rtol=1e-12)


def test_it_hands_on_its_belief_and_aligns_on_the_first_reading(params):
    """Before any reading the estimate is the believed state itself (its Euler rates carried through body rates and
    back). On the first reading (alignment on, the default, also with no options) the biases are that reading's
    difference from what the vehicle at the believed state reads unaccelerated (its body rates; the specific force
    R^T g e3), known to the white noise's variance at the IMU's rate, N^2 r; so the estimate stays the belief.
    Without alignment the biases stay 0 and the handed-on rates are the reading's."""
    x0 = a_start()
    phi, theta, psi = x0[S.ATTITUDE]
    body_rates = np.array(S.euler_rates_to_body_rates(phi, theta, *x0[S.RATE]))
    at_rest = Rotation.from_euler("ZYX", [psi, theta, phi]).inv().apply([0.0, 0.0, params.gravity])
    gyro, accel = body_rates + [0.01, -0.02, 0.005], at_rest + [0.2, 0.1, -0.3]
    for options in (None, EkfOptions(), EkfOptions(align=True)):
        ekf = Ekf(context(params, options=options))
        ekf.reset(x0)
        np.testing.assert_allclose(ekf.estimate(0, 0.0, ()), x0, atol=1e-12)
        ekf.imu(0.0, gyro, accel)
        np.testing.assert_allclose(ekf.x.bg, [0.01, -0.02, 0.005], atol=1e-12)
        np.testing.assert_allclose(ekf.x.ba, [0.2, 0.1, -0.3], atol=1e-12)
        np.testing.assert_allclose(ekf.P[BG_, BG_], np.diag(np.square(GYRO.noise_density) * IMU_RATE), rtol=1e-12)
        np.testing.assert_allclose(ekf.P[BA_, BA_], np.diag(np.square(ACCEL.noise_density) * IMU_RATE), rtol=1e-12)
        np.testing.assert_allclose(ekf.estimate(0, 0.0, ()), x0, atol=1e-12)
    raw = Ekf(context(params, options=EkfOptions(align=False)))
    raw.reset(x0)
    spread = np.diag(raw.P).copy()
    raw.imu(0.0, gyro, accel)
    np.testing.assert_array_equal(np.concatenate([raw.x.bg, raw.x.ba]), np.zeros(6))
    np.testing.assert_array_equal(np.diag(raw.P), spread)
    out = raw.estimate(0, 0.0, ())
    np.testing.assert_allclose(out[S.RATE], S.body_rates_to_euler_rates(phi, theta, *gyro), atol=1e-12)
    np.testing.assert_allclose(out[S.POSITION], x0[S.POSITION], atol=0)


def test_each_reading_carries_the_covariance_as_a_kalman_prediction(params):
    """The covariance after a reading is filterpy's prediction (P -> F P F^T + Q) with the interval's own F and Q
    (the filter's Jacobian and noise, each checked above)."""
    ekf = Ekf(context(params))
    ekf.reset(a_start())
    gyro, accel = np.array([0.2, -0.1, 0.3]), np.array([0.3, -0.2, 9.6])
    ekf.imu(0.0, gyro, accel)
    before, P = ekf.x, ekf.P.copy()  # a reading makes a new state: this one stays as it was
    ekf.imu(0.005, gyro, accel)
    _, F, Q = ekf.filter.step(before, gyro, accel, 0.005)
    kf = KalmanFilter(dim_x=N_ERROR, dim_z=3)
    kf.P, kf.F, kf.Q = P, F, Q
    kf.predict()
    np.testing.assert_allclose(ekf.P, kf.P, rtol=1e-12, atol=1e-18)
    assert np.trace(ekf.P) > np.trace(P)  # the noise adds: a prediction alone never makes it surer


def a_flight_of_readings(n: int) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """n IMU readings at 200 Hz of a vehicle turning and accelerating (each (t, gyro, accel)), varying in time."""
    t = np.arange(n) / IMU_RATE
    gyro = np.stack([0.3 * np.sin(2 * t), -0.2 * np.cos(3 * t), 0.1 + 0.05 * t], axis=1)
    accel = np.stack([0.5 * np.cos(t), 0.4 * np.sin(2 * t), 9.9 + 0.3 * np.sin(5 * t)], axis=1)
    return list(zip(t, gyro, accel, strict=True))


def fly_readings(ekf: Ekf, readings, fixes) -> None:
    """Each reading in turn; each fix (arrives_after index, t, channel, value) handed on after that reading."""
    for k, (t, gyro, accel) in enumerate(readings):
        ekf.imu(float(t), gyro, accel)
        for arrives, t_fix, channel, value in fixes:
            if arrives == k:
                ekf.fix(t_fix, channel, value)


def assert_same_belief(a: Ekf, b: Ekf) -> None:
    np.testing.assert_allclose(a.estimate(0, 0.0, ()), b.estimate(0, 0.0, ()), rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.P, b.P, rtol=1e-9, atol=1e-18)


def test_a_late_fix_is_fused_at_the_time_it_was_taken(params):
    """Two position fixes and a velocity fix, each handed on tens of readings after it was taken (one between two
    readings, one exactly at a reading), leave the filter where the same fixes handed on as they were taken
    leave it: the state at the fix's time corrected and the readings since replayed, its covariance too; and the
    late fixes did move it (against a filter given none)."""
    x0, readings = a_start(), a_flight_of_readings(120)
    fixes = [(30, readings[10][0] + 0.002, "position", np.array([0.35, -0.18, 1.47])),
             (60, readings[40][0], "velocity", np.array([0.6, 0.0, -0.1])),
             (100, readings[70][0], "position", np.array([0.6, -0.1, 1.3]))]
    in_order = [(taken, *fix[1:]) for taken, fix in zip((10, 40, 70), fixes, strict=True)]
    filters = []
    for schedule in (fixes, in_order, []):
        ekf = Ekf(context(params))
        ekf.reset(x0)
        fly_readings(ekf, readings, schedule)
        filters.append(ekf)
    late, timely, blind = filters
    assert_same_belief(late, timely)
    assert np.linalg.norm(late.x.p - blind.x.p) > 0.01


def test_fixes_arriving_out_of_the_order_they_were_taken_are_all_kept(params):
    """A late position fix (13 ms) taken before a prompt velocity fix that arrived first, and a second late fix
    taken inside the span the first one replayed: the filter ends where the same fixes handed on in the order they
    were taken leave it (none of them lost to the other's replay)."""
    x0, readings = a_start(), a_flight_of_readings(80)
    position = np.array([0.4, -0.15, 1.45])
    arrived = [(20, readings[20][0], "velocity", np.array([0.55, 0.05, -0.25])),
               (22, readings[18][0], "position", position),
               (40, readings[30][0], "position", position + 0.05),
               (45, readings[25][0], "position", position - 0.05)]
    taken = [(18, *arrived[1][1:]), (20, *arrived[0][1:]), (25, *arrived[3][1:]), (30, *arrived[2][1:])]
    late, timely = Ekf(context(params)), Ekf(context(params))
    for ekf, schedule in ((late, arrived), (timely, taken)):
        ekf.reset(x0)
        fly_readings(ekf, readings, schedule)
    assert_same_belief(late, timely)
    before, early = Ekf(context(params)), Ekf(context(params))  # a fix taken before the first reading, kept too
    for ekf, schedule in ((before, [(5, -0.01, "position", position), (9, 0.0, "position", position + 0.05)]),
                          (early, [(0, -0.01, "position", position), (0, 0.0, "position", position + 0.05)])):
        ekf.reset(x0)
        fly_readings(ekf, readings[:30], schedule)
    assert_same_belief(before, early)


def test_a_fix_older_than_the_kept_history_is_fused_at_the_oldest_state_kept(params):
    """The filter keeps 0.5 s of readings beyond its latest channel's latency (13 ms here): a fix taken that long
    ago is fused at its own time; one taken 1.4 s before is fused at the oldest state kept, no older than that
    horizon and at most two readings beyond it (the same as a fix taken then, in order); a fix on a channel the
    filter does not fuse changes nothing."""
    x0, readings = a_start(), a_flight_of_readings(300)
    value = np.array([0.9, -0.4, 1.1])
    horizon = math.ceil((0.013 + 0.5) * IMU_RATE)

    def flown(schedule) -> Ekf:
        ekf = Ekf(context(params))
        ekf.reset(x0)
        fly_readings(ekf, readings, schedule)
        return ekf

    within = flown([(299, readings[299 - horizon][0], "position", value)])
    assert_same_belief(within, flown([(299 - horizon, readings[299 - horizon][0], "position", value)]))
    oldest = flown([(299, 0.0, "position", value)])
    matches = [k for k in range(299 - horizon - 2, 299 - horizon + 1)
               if np.allclose(oldest.x.p, flown([(k, readings[k][0], "position", value)]).x.p, rtol=0, atol=1e-12)]
    assert len(matches) == 1 and matches[0] < 299 - horizon, matches
    ignored = flown([(299, readings[290][0], "attitude", np.array([0.5, 0.5, 0.5]))])
    assert_same_belief(ignored, flown([]))


@pytest.mark.parametrize("offset", [0.0, 0.002])
def test_with_a_fix_at_every_reading_one_older_than_the_history_still_lands_on_the_oldest_state(params, offset):
    """Position fixes at every reading (taken at it, or 2 ms after), and after 1.5 s one taken at the start: it is
    fused at the oldest state kept (the same as that fix handed on, in order, at one reading near the horizon),
    on top of every fix since, none of the fixes let go with older readings fused twice or lost."""
    x0, readings = a_start(), a_flight_of_readings(300)
    horizon = math.ceil((0.013 + 0.5) * IMU_RATE)
    old = np.array([0.9, -0.4, 1.1])

    def regular(k):
        return (k, readings[k][0] + offset, "position", np.array([0.3 + 0.001 * k, -0.2, 1.5]))

    def flown(schedule) -> Ekf:
        ekf = Ekf(context(params))
        ekf.reset(x0)
        fly_readings(ekf, readings, schedule)
        return ekf

    late = flown([regular(k) for k in range(300)] + [(299, 0.0, "position", old)])
    candidates = range(299 - horizon - 2, 299 - horizon + 1)
    matches = [k for k in candidates
               if np.allclose(late.x.p, flown([regular(j) for j in range(k)] + [(k, readings[k][0], "position", old)]
                                              + [regular(j) for j in range(k, 300)]).x.p, rtol=0, atol=1e-12)]
    assert len(matches) == 1, matches
    assert np.linalg.norm(late.x.p - flown([regular(k) for k in range(300)]).x.p) > 1e-6  # and it did count


def test_a_fix_is_fused_at_the_reading_it_was_taken_at_and_a_prompt_one_is_the_update_of_now(params):
    """A fix taken exactly at a reading is fused at that reading (as one taken 1 ms after it, before the next);
    a fix taken at the latest reading and handed on at once is the Kalman update of the current belief; two fixes
    handed on together, one of now and one late, each land at its own reading."""
    x0, readings = a_start(), a_flight_of_readings(60)
    value = np.array([0.45, -0.1, 1.4])

    def flown(schedule) -> Ekf:
        ekf = Ekf(context(params))
        ekf.reset(x0)
        fly_readings(ekf, readings, schedule)
        return ekf

    t40 = float(readings[40][0])
    assert_same_belief(flown([(50, t40, "position", value)]), flown([(50, t40 + 0.001, "position", value)]))
    assert not np.allclose(flown([(50, t40, "position", value)]).x.p,
                           flown([(50, t40 - 0.001, "position", value)]).x.p, rtol=0, atol=1e-9)
    ekf = flown([])
    x, P = ekf.x, ekf.P
    ekf.fix(float(readings[59][0]), "position", value)
    H = np.eye(3, N_ERROR)
    expected, P_expected = ErrorStateEKF.correct(x, P, H, value - x.p, np.eye(3) * 0.004**2)
    np.testing.assert_allclose(ekf.x.p, expected.p, rtol=0, atol=1e-15)
    np.testing.assert_allclose(ekf.P, P_expected, rtol=1e-12, atol=1e-20)
    velocity = np.array([0.6, 0.0, -0.1])
    together = flown([(59, float(readings[59][0]), "velocity", velocity), (59, t40, "position", value)])
    in_order = flown([(40, t40, "position", value), (59, float(readings[59][0]), "velocity", velocity)])
    assert_same_belief(together, in_order)


def test_a_fix_before_any_reading_corrects_the_belief_itself(params):
    """A position fix before the first IMU reading moves the believed position by the gain of the starting
    covariance (P_p / (P_p + R), R the channel's noise variance, both diagonal) and leaves the velocity; a velocity
    fix then moves the velocity alone the same way."""
    x0 = a_start()
    ekf = Ekf(context(params))
    ekf.reset(x0)
    ekf.fix(0.0, "position", x0[S.POSITION] + [0.01, 0.0, -0.02])
    gain = 0.004**2 / (0.004**2 + 0.004**2)
    np.testing.assert_allclose(ekf.x.p - x0[S.POSITION], [0.01 * gain, 0.0, -0.02 * gain], atol=1e-15)
    np.testing.assert_array_equal(ekf.x.v, x0[S.VELOCITY])
    ekf.fix(0.0, "velocity", x0[S.VELOCITY] + [0.0, 0.1, 0.0])
    gain = 0.02**2 / (0.02**2 + 0.02**2)
    np.testing.assert_allclose(ekf.x.v - x0[S.VELOCITY], [0.0, 0.1 * gain, 0.0], atol=1e-15)
    np.testing.assert_allclose(ekf.x.p - x0[S.POSITION], [0.01 * 0.5, 0.0, -0.02 * 0.5], atol=1e-15)


def test_its_covariance_is_the_filters_turned_into_euler_angles(params):
    """The handed-on covariance: position and velocity blocks (and their cross terms) as the filter holds them; the
    attitude's the body-frame angle error's, J P J^T, J the Euler angles' derivative in a small body-frame
    rotation (central differences of scipy's ZYX angles); the rates' rows and columns NaN (not a filter state)."""
    rng = np.random.default_rng(RNG_SEED)
    ekf = Ekf(context(params))
    ekf.reset(a_start())
    A = rng.normal(size=(N_ERROR, N_ERROR))
    ekf.P = A @ A.T
    out = ekf.covariance()
    base = rotation(ekf.x.q)
    J = np.empty((3, 3))
    for i in range(3):
        step = np.zeros(3)
        step[i] = 1e-6
        plus = (base * Rotation.from_rotvec(step)).as_euler("ZYX")[::-1]
        minus = (base * Rotation.from_rotvec(-step)).as_euler("ZYX")[::-1]
        J[:, i] = (plus - minus) / 2e-6
    np.testing.assert_allclose(J, euler_rate_matrix(*a_start()[S.ATTITUDE][:2]), atol=1e-8)
    kept = np.concatenate([S.POSITION, S.VELOCITY])
    np.testing.assert_allclose(out[np.ix_(kept, kept)], ekf.P[:6, :6], rtol=1e-12)
    np.testing.assert_allclose(out[np.ix_(S.ATTITUDE, S.ATTITUDE)], J @ ekf.P[TH_, TH_] @ J.T, rtol=1e-6)
    np.testing.assert_allclose(out[np.ix_(S.POSITION, S.ATTITUDE)], ekf.P[0:3, TH_] @ J.T, rtol=1e-6)
    assert np.all(np.isnan(out[S.RATE, :])) and np.all(np.isnan(out[:, S.RATE]))
    assert not np.any(np.isnan(out[np.ix_(kept, kept)]))
