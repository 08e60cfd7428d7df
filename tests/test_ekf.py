"""The ekf estimator: its mathematics against independent sources, its consistency, and what it flies.

Independent sources: central finite differences of the filter's own propagation (for its Jacobian); filterpy's
KalmanFilter (an implementation we did not write) for one predict and one update given the same matrices; the
chi-square distribution for the consistency of its covariance (normalized estimation error squared, NEES, over 20
seeds); the recorded true states for its errors.
"""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from scipy.stats import chi2

from quadsim.controllers import registry
from quadsim.errors import UserError
from quadsim.estimators.ekf import N_ERROR, Ekf, ErrorStateEKF, Nominal, quat_exp
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.sim.status import Status
from quadsim.vehicle import state as S


def a_filter_and_a_state(seed: int = 1):
    rng = np.random.default_rng(seed)
    f = ErrorStateEKF(9.81, np.full(3, 1e-3), np.full(3, 1e-2), np.full(3, 1e-4), np.full(3, 1e-3),
                      np.full(3, 1 / 1000), np.full(3, 1 / 300))
    x = Nominal(rng.normal(size=3), rng.normal(size=3), quat_exp(rng.normal(size=3) * 0.5),
                rng.normal(size=3) * 0.01, rng.normal(size=3) * 0.1)
    return f, x, rng.normal(size=3), np.array([0.5, -0.3, 9.9]), rng


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_jacobian_is_the_propagations_own_derivative(seed):
    """Each column of F against central differences of propagate over one 2 ms IMU period (1e-6), at a tilted,
    turning, biased state."""
    f, x, gyro, accel, _ = a_filter_and_a_state(seed)
    dt, eps = 0.002, 1e-6
    F = f.jacobian(x, gyro, accel, dt)
    base = f.propagate(x, gyro, accel, dt)
    differences = np.empty((N_ERROR, N_ERROR))
    for i in range(N_ERROR):
        step = np.zeros(N_ERROR)
        step[i] = eps
        plus = f.propagate(x.boxplus(step), gyro, accel, dt).boxminus(base)
        minus = f.propagate(x.boxplus(-step), gyro, accel, dt).boxminus(base)
        differences[:, i] = (plus - minus) / (2 * eps)
    np.testing.assert_allclose(F, differences, rtol=0, atol=1e-6)
    assert np.abs(F - np.eye(N_ERROR)).max() > 1e-3  # a real transition, not the identity


def test_one_predict_and_one_update_are_filterpys():
    f, x, gyro, accel, rng = a_filter_and_a_state()
    dt = 0.002
    A = rng.normal(size=(N_ERROR, N_ERROR))
    P = A @ A.T * 1e-3 + np.eye(N_ERROR) * 1e-4
    F, Q = f.jacobian(x, gyro, accel, dt), f.noise(x, dt)
    H, noise = np.eye(3, N_ERROR), np.eye(3) * 0.01**2
    predicted = F @ P @ F.T + Q  # as Ekf._predict
    z = rng.normal(size=3) * 0.01
    corrected, P_after = ErrorStateEKF.correct(x, predicted, H, z, noise)
    kf = KalmanFilter(dim_x=N_ERROR, dim_z=3)
    kf.x, kf.P, kf.F, kf.Q, kf.H, kf.R = np.zeros(N_ERROR), P.copy(), F, Q, H, noise
    kf.predict()
    np.testing.assert_allclose(predicted, kf.P, rtol=0, atol=1e-12)
    kf.update(z)
    np.testing.assert_allclose(P_after, kf.P, rtol=0, atol=1e-12)
    np.testing.assert_allclose(corrected.boxminus(x), kf.x, rtol=0, atol=1e-12)


class Logged(Ekf):
    """The ekf, keeping its covariance at every estimate."""

    def reset(self, x0):
        super().reset(x0)
        self.covariances = []

    def estimate(self, j, t, pending):
        out = super().estimate(j, t, pending)
        self.covariances.append(self.covariance())
        return out


@pytest.mark.slow
def test_the_filter_is_consistent_over_20_seeds():
    """mocap_ekf's sensing (2 s of it, on the nonlinear plant): the NEES of position, velocity and attitude,
    averaged over 20 seeds and every update, lies inside its two-sided 95 % chi-square interval (9 degrees of
    freedom per sample; the updates of a run are correlated, so the interval is taken over the seeds alone)."""
    scenario = load_scenario("mocap_ekf").with_overrides(duration=2.0)
    index = np.concatenate([S.POSITION, S.VELOCITY, S.ATTITUDE])
    per_run = []
    for seed in range(20):
        flight = prepare_flight(scenario.with_overrides(seed=seed), "model3", "nonlinear",
                                estimator="tests.test_ekf:Logged")
        run = fly(flight)
        assert run.status is Status.COMPLETED
        rows = run.update_rows[1:]  # after the first fix
        errors = (run.x[rows] - run.y[rows])[:, index]
        errors[:, 8] = (errors[:, 8] + np.pi) % (2 * np.pi) - np.pi
        covariances = np.array(flight.estimator.covariances[1:len(rows) + 1])[:, index][:, :, index]
        nees = np.einsum("ki,kij,kj->k", errors, np.linalg.inv(covariances), errors)
        per_run.append(nees.mean())
    n, dof = len(per_run), 9
    low, high = chi2.ppf([0.025, 0.975], n * dof) / n
    assert low <= np.mean(per_run) <= high, (np.mean(per_run), low, high)


def test_what_it_needs_is_refused_before_take_off():
    hover = load_scenario("hover").with_overrides(duration=1.0)
    with pytest.raises(UserError, match=r"estimator ekf: predicts with the IMU: it needs \[sensors.imu\]$"):
        prepare_flight(hover, "model3", "linear", estimator="ekf")
    with pytest.raises(UserError, match=r"estimator ekf: corrects with position fixes: it needs the position channel"):
        prepare_flight(hover.with_overrides(sensors={"channels": ["velocity"], "imu": {}}), "mpc", "linear",
                       estimator="ekf")
    with pytest.raises(UserError, match=r"hover.toml: estimator.align: must be a valid boolean, got .yes.$"):
        prepare_flight(hover.with_overrides(sensors={"imu": {}}, estimator={"kind": "ekf", "align": "yes"}),
                       "model3", "linear")


@pytest.mark.slow
def test_on_mocap_ekf_model3_and_the_mpc_fly_within_1_5_times_their_true_state_error():
    """The issue's target, on MuJoCo: the designs on the EKF's estimate (IMU at 500 Hz, position fixes at 100 Hz,
    1 mm, 10 ms late) against the same designs on the true state of figure8_fast, over its first 8 s (the ramp and
    more than a loop at full speed); the estimate to a millimetre."""
    for design in ("model3", "mpc"):
        truth = fly(prepare_flight(load_scenario("figure8_fast").with_overrides(duration=8.0), design, "mujoco"))
        run = fly(prepare_flight(load_scenario("mocap_ekf").with_overrides(duration=8.0), design, "mujoco"))
        assert run.status is Status.COMPLETED
        assert run.metrics["rmse"]["position"] < 1.5 * truth.metrics["rmse"]["position"]
        rows = run.update_rows
        error = np.linalg.norm(run.y[rows][:, S.POSITION] - run.x[rows][:, S.POSITION], axis=1)
        assert np.sqrt(np.mean(error**2)) < 0.002


@pytest.mark.slow
def test_through_a_gnss_outage_the_position_holds_within_half_a_metre():
    """gnss_dropout (10 Hz fixes of 0.3 m, 100 ms late, none from 14 s to 16 s) on MuJoCo: the estimate's position
    error stays under 0.5 m through the outage and the half second after it (the first fix after it arrives
    100 ms late), for every design, and every design's flight completes."""
    for design in registry.names():
        run = fly(prepare_flight(load_scenario("gnss_dropout").with_overrides(duration=17.0), design, "mujoco"))
        assert run.status is Status.COMPLETED, (design, run.reason)
        rows = run.update_rows[(run.t[run.update_rows] >= 14.0) & (run.t[run.update_rows] < 16.5)]
        error = np.linalg.norm(run.y[rows][:, S.POSITION] - run.x[rows][:, S.POSITION], axis=1)
        assert error.max() < 0.5, design
        assert len(run.lost_readings["position"]) == 20


def test_a_still_vehicle_read_as_still_stays_where_it_is_and_a_fix_pulls_the_estimate_its_way():
    """The EKF of the mocap_ekf scenario driven by hand, without a flight: reset hovering 1 m up at a heading of
    0.4 rad, fed for 1 s what an ideal IMU at rest reads (no rotation; the specific force g along body z), it hands
    on the truth (position, velocity, attitude and rates) while its position variance grows; a position fix 0.1 m
    off in x then moves the estimate by the Kalman gain of its own covariance, P (P + R)^-1 (R: the channel's
    noise, 1 mm), and shrinks that variance to (P^-1 + R^-1)^-1 (the update itself is checked against filterpy
    above)."""
    flight = prepare_flight(load_scenario("mocap_ekf"), "model3", "mujoco")
    ekf = flight.estimator
    assert isinstance(ekf, Ekf)
    x0 = np.zeros(S.NX)
    x0[S.Z], x0[S.PSI] = 1.0, 0.4
    ekf.reset(x0)
    g = flight.params.gravity
    for k in range(501):  # 500 Hz
        ekf.imu(k / 500.0, np.zeros(3), np.array([0.0, 0.0, g]))
    np.testing.assert_allclose(ekf.estimate(0, 1.0, ()), x0, atol=1e-9)
    before = ekf.covariance()
    P = before[np.ix_(S.POSITION, S.POSITION)]
    assert np.all(np.isnan(before[S.RATE, S.RATE])) and P[0, 0] > 1e-6  # grown from the fix noise's 1e-6 m^2
    R = np.eye(3) * 0.001**2
    ekf.fix(1.0, "position", np.array([0.1, 0.0, 1.0]))
    moved = ekf.estimate(1, 1.0, ())[S.POSITION] - x0[S.POSITION]
    np.testing.assert_allclose(moved, P @ np.linalg.solve(P + R, [0.1, 0.0, 0.0]), rtol=1e-9, atol=1e-12)
    after = ekf.covariance()[np.ix_(S.POSITION, S.POSITION)]
    np.testing.assert_allclose(after, np.linalg.inv(np.linalg.inv(P) + np.linalg.inv(R)), rtol=1e-6)
