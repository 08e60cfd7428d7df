"""The IMU ([sensors.imu]): what it reads on each plant, its errors, and how its readings reach the estimator.

Independent sources: on MuJoCo, the recorded flight itself (the free joint's velocity steps by h qacc under the
Euler integrator, so (v[k+1] - v[k]) / h is MuJoCo's acceleration, and its angular velocity is the body rates the
recorded Euler rates give); on the nonlinear plant, the ODE's own derivative (RigidBodyODE.derivative, R^T (a - g));
for the errors, allantools' overlapping Allan deviation (an implementation we did not write) and the sample
autocorrelation of the bias.
"""

from __future__ import annotations

import allantools
import numpy as np
import pytest

from quadsim.errors import UserError
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.vehicle import state as S
from quadsim.vehicle.dynamics import RigidBodyODE, rigid_state
from quadsim.vehicle.imu import PRESETS, SensorFigures
from quadsim.vehicle.mixer import Mixer


def flying(plant: str, **imu):
    scenario = load_scenario("figure8_fast").with_overrides(duration=1.5, sensors={"imu": imu},
                                                            wind={"force": [0.3, -0.2, 0.1]})
    flight = prepare_flight(scenario, "model3", plant)
    return flight, fly(flight)


def test_on_mujoco_a_noiseless_imu_reads_the_flights_own_acceleration_and_body_rates():
    flight, run = flying("mujoco")
    t, readings = run.imu
    h = run.physics_dt
    assert run.sample_dt == h and len(t) == run.samples  # 500 Hz on a 2 ms step: one reading per sample
    update = np.zeros(run.samples, dtype=bool)
    update[run.update_rows] = True
    k = np.flatnonzero(~update[:-1])  # between updates: the same commands before and after the reading
    v = run.x[:, S.VELOCITY]
    a = (v[k + 1] - v[k]) / h
    a[:, 2] += flight.params.gravity
    for i, row in enumerate(k):
        R = S.rotation_matrix(*run.x[row, S.ATTITUDE])
        np.testing.assert_allclose(readings[row, 3:], R.T @ a[i], rtol=0, atol=1e-9)
    x = run.x[k]
    rates = np.array([S.euler_rates_to_body_rates(*r) for r in x[:, [S.PHI, S.THETA, S.PHIDOT, S.THETADOT,
                                                                     S.PSIDOT]]])
    np.testing.assert_allclose(readings[k, :3], rates, rtol=0, atol=1e-9)
    assert np.abs(readings[k, 3]).max() > 0.3  # the figure-eight's accelerations, not a resting vehicle


def test_on_the_nonlinear_plant_it_reads_the_odes_own_derivative():
    flight, run = flying("nonlinear")
    t, readings = run.imu
    ode = RigidBodyODE(flight.plant.params)
    wrench_of = Mixer.from_params(flight.plant.params).wrench_of
    for k in range(1, run.samples, 7):
        s = rigid_state(run.x[k])
        wrench = wrench_of(*run.thrust[k - 1])  # in effect over the sample just flown
        a = np.array(ode.derivative(s, wrench, run.wind[k - 1])[3:6])
        a[2] += flight.params.gravity
        R = S.rotation_matrix(*run.x[k, S.ATTITUDE])
        np.testing.assert_allclose(readings[k, 3:], R.T @ a, rtol=0, atol=1e-9)
        np.testing.assert_allclose(readings[k, :3], s[9:12], rtol=0, atol=1e-12)


def test_at_rest_it_reads_g_up_and_no_rotation_on_every_plant():
    for plant in ("mujoco", "nonlinear", "linear"):
        scenario = load_scenario("hover").with_overrides(duration=0.1, sensors={"imu": {"rate": 100.0}})
        run = fly(prepare_flight(scenario, "model3", plant))
        np.testing.assert_allclose(run.imu[1][0], [0, 0, 0, 0, 0, 9.81], atol=1e-9, err_msg=plant)


def test_the_errors_are_the_figures_and_the_presets_are_their_sources():
    """A resting IMU's error: allantools' Allan deviation recovers the noise density at tau = 1 s and the bias
    random walk from its +1/2 slope (K sqrt(tau / 3)), each within 10 %; pooled over the three axes, which are
    independent draws."""
    N, K = 3.39e-4, 3.88e-5  # the adis16448 gyroscope's figures, with an unbounded correlation time
    figures = SensorFigures((N,) * 3, (K,) * 3, None)
    rate = 10.0
    errors = figures.errors(1_000_000, 1.0 / rate, np.random.default_rng(5))  # 100000 s
    white, walk = [], []
    for axis in range(3):
        taus, adev, _, _ = allantools.oadev(errors[:, axis], rate=rate, data_type="freq",
                                            taus=np.array([1.0, 300.0, 1000.0, 3000.0]))
        white.append(adev[0] * np.sqrt(taus[0]))
        walk.append(np.mean(np.sqrt(np.maximum(adev[1:] ** 2 - N**2 / taus[1:], 0) * 3 / taus[1:])))
    assert np.mean(white) == pytest.approx(N, rel=0.10)
    assert np.mean(walk) == pytest.approx(K, rel=0.10)
    assert PRESETS["adis16448"].gyro.noise_density[0] == pytest.approx(3.39e-4, rel=1e-3)
    assert PRESETS["px4-sitl"].accel == SensorFigures((0.00186,) * 3, (0.006,) * 3, (300.0,) * 3, (0.196,) * 3)
    spec = load_scenario("hover").with_overrides(sensors={"imu": {"preset": "px4-sitl", "gyro_noise_density": [1e-3,
                                                                  2e-3, 3e-3], "accel_bias_correlation_time": 5.0}})
    figures = spec.sensors.imu.figures()  # a key given replaces the preset's figure, the others stay
    assert figures.gyro.noise_density == (1e-3, 2e-3, 3e-3) and figures.gyro.random_walk == (3.8785e-05,) * 3
    assert figures.accel.correlation_time == (5.0,) * 3 and figures.accel.turn_on_bias == (0.196,) * 3


@pytest.mark.extended
def test_the_bias_forgets_over_its_correlation_time():
    """A first-order Gauss-Markov bias: its sample autocorrelation falls to 1/e at the correlation time (10 %),
    and its variance is random_walk^2 tau / 2."""
    tau, K, dt = 2.0, 0.01, 0.01
    bias = SensorFigures((0.0,) * 3, (K,) * 3, (tau,) * 3).errors(2_000_000, dt, np.random.default_rng(2))
    lags = np.arange(0, int(3 * tau / dt))
    for axis in range(3):
        b = bias[:, axis] - bias[:, axis].mean()
        spectrum = np.fft.rfft(b, n=2 * len(b))
        auto = np.fft.irfft(spectrum * np.conj(spectrum))[: len(lags)]
        auto /= auto[0]
        assert lags[np.argmax(auto < np.exp(-1.0))] * dt == pytest.approx(tau, rel=0.10)
        assert b.var() == pytest.approx(K**2 * tau / 2, rel=0.10)


def test_the_readings_reach_the_estimator_late_with_the_time_they_were_taken():
    """At 250 Hz and 6 ms late: every reading, in order, each delivered 6 ms after its time, with the values the
    Run records; the turn-on bias differs from seed to seed and stays within a flight."""
    scenario = load_scenario("hover").with_overrides(
        duration=0.5, sensors={"imu": {"preset": "px4-sitl", "rate": 250.0, "latency": 0.006}})
    flight = prepare_flight(scenario, "model3", "nonlinear", estimator="tests.test_imu:ImuLog")
    run = fly(flight)
    t, readings = run.imu
    log = flight.estimator.log
    assert [entry[0] for entry in log] == pytest.approx(list(t[: len(log)]), abs=1e-12)
    assert len(log) == len(t) - 1  # the last one is still on its way when the flight ends
    np.testing.assert_array_equal(np.array([entry[1] for entry in log]), readings[: len(log)])
    seen = [(entry[2], entry[0]) for entry in log if entry[2] is not None]
    assert len(seen) > 100 and all(u >= ti + 0.006 - 1e-9 for u, ti in seen)  # never before it arrives
    other = fly(prepare_flight(scenario.with_overrides(seed=1), "model3", "nonlinear")).imu[1]
    assert np.abs(readings[:, 5].mean() - other[:, 5].mean()) > 1e-3  # its own turn-on bias


class ImuLog:
    """An estimator that keeps every IMU reading with the time of the next estimate after it."""

    def __init__(self, ctx):
        self.log, self.y, self.now = [], np.full(12, np.nan), 0.0

    def imu(self, t, gyro, accel):
        self.log.append([t, np.concatenate([gyro, accel]), None])

    def fix(self, t, channel, value):
        self.y[S.CHANNELS[channel]] = value

    def estimate(self, j, t, pending):
        for entry in self.log:
            if entry[2] is None:
                entry[2] = t
        return self.y


def test_what_an_imu_cannot_read_is_refused_in_one_line(tmp_path):
    scenario = load_scenario("hover").with_overrides(duration=0.1, sensors={"imu": {}})
    with pytest.raises(UserError, match=r"sensors.imu: the nonlinear plant's IMU reads the thrust and the wind "
                                        r"alone"):
        prepare_flight(scenario.with_overrides(aero="hummingbird"), "model3", "nonlinear")
    vehicle = tmp_path / "bare.xml"
    from quadsim.sim.world import resolve_model

    vehicle.write_text(resolve_model("hummingbird").read_text().replace('<site name="imu" pos="0 0 0"/>', ""))
    with pytest.raises(UserError, match=r'vehicle.model: bare.xml has no <site name="imu"/> for \[sensors.imu\]'):
        prepare_flight(scenario.with_overrides(vehicle={"model": str(vehicle)}), "model3", "mujoco")
    with pytest.raises(UserError, match=r"sensors.imu.rate: 300 Hz .* is not a whole number of physics steps"):
        prepare_flight(scenario.with_overrides(sensors={"imu": {"rate": 300.0}}), "model3", "linear")


def test_the_readings_are_in_the_run_and_the_recording(tmp_path):
    """Every reading, streamed in blocks while the vehicle flies (2.5 s at 2 ms: more than one block of 1000),
    read back from the file."""
    from rrd import read_recording, series

    import quadsim

    scenario = load_scenario("hover").with_overrides(duration=2.5, sensors={"imu": {"preset": "adis16448"}})
    run = quadsim.fly(scenario, "model3", "mujoco", out=tmp_path)
    rec = read_recording(tmp_path / "recording.rrd")
    t, readings = run.imu
    for name, columns in (("gyro", slice(0, 3)), ("accel", slice(3, 6))):
        times, values = series(rec, f"/sensors/imu/{name}")
        np.testing.assert_allclose(times, t, atol=1e-9)
        np.testing.assert_array_equal(values, readings[:, columns])


def test_a_simulator_hands_out_each_steps_raw_readings():
    """For a loop of the caller's own: at 100 Hz with the IMU at 500 Hz, each step brings the five IMU readings
    taken since (the Run's own, in order) and every channel's fix of the new update (the true state, noiseless)."""
    import quadsim

    scenario = load_scenario("hover").with_overrides(duration=0.2, sensors={"imu": {"preset": "adis16448"}})
    sim = quadsim.Simulator(scenario, plant="nonlinear")
    sim.reset()
    first = sim.readings
    assert [r.channel for r in first] == ["imu", *S.ALL_CHANNELS] and all(r.t == 0.0 for r in first)
    heard = list(first)
    while not sim.done:
        sim.step(wrench=[sim.params.hover_thrust, 0.0, 0.0, 0.0])
        if not sim.done:
            assert [r.channel for r in sim.readings] == ["imu"] * 5 + list(S.ALL_CHANNELS)
        heard += sim.readings
    run = sim.result()
    t, readings = run.imu
    imu = [r for r in heard if r.channel == "imu"]
    np.testing.assert_array_equal(np.array([r.value for r in imu]), readings[: len(imu)])
    np.testing.assert_allclose([r.t for r in imu], t[: len(imu)], atol=1e-12)
    for r in heard:
        if r.channel != "imu":
            k = round(r.t / run.sample_dt)
            np.testing.assert_array_equal(r.value, run.x[k, S.CHANNELS[r.channel]])


def test_a_sweep_varies_the_imus_figures_and_the_loss_of_fixes(tmp_path):
    """``vary."sensors.imu.gyro_noise_density"`` and ``vary."sensors.position.dropout_probability"``: each sample's
    scenario keeps the rest of its tables (the preset, the rate, the latency); a scenario without an IMU is refused
    naming the key."""
    from quadsim.batch.sweep.plan import sample_points, sample_scenario
    from quadsim.batch.sweep.spec import load_sweep, with_values

    path = tmp_path / "imu.toml"
    path.write_text('scenario = "mocap_ekf"\ncontrollers = ["model3"]\nsamples = 3\n'
                    '[vary."sensors.imu.gyro_noise_density"]\ndistribution = "uniform"\nlow = 1e-4\nhigh = 1e-3\n'
                    '[vary."sensors.position.dropout_probability"]\ndistribution = "grid"\nvalues = [0.0, 0.1, 0.3]\n')
    sweep = load_sweep(path)
    points = sample_points(sweep.spec)
    assert len(points) == 9
    for i, point in enumerate(points):
        scenario = sample_scenario(sweep, point, i)
        figures = scenario.sensors.imu.figures()
        assert figures.gyro.noise_density == (float(point["sensors.imu.gyro_noise_density"][0]),) * 3
        assert figures.gyro.random_walk == (0.000038765,) * 3  # the preset's, kept
        assert scenario.sensors.position.rate == 100.0 and scenario.sensors.position.latency == 0.01
        assert scenario.sensors.position.dropout_probability == float(point["sensors.position.dropout_probability"][0])
    with pytest.raises(UserError, match=r"^sensors.imu.accel_turn_on_bias: the scenario has no \[sensors.imu\]"):
        with_values(load_scenario("hover"), {"sensors.imu.accel_turn_on_bias": 0.1})


def test_each_axis_draws_its_own_turn_on_bias():
    """Over 400 flights' seeds, a sensor's three turn-on biases have the figure's spread each and are uncorrelated
    (a bias drawn once and shared by the axes would make them equal)."""
    from quadsim.vehicle.imu import SensorFigures

    figures = SensorFigures(turn_on_bias=(0.01, 0.02, 0.03))
    first = np.array([figures.errors(1, 0.002, np.random.default_rng(seed))[0] for seed in range(400)])
    assert np.allclose(first.std(axis=0), [0.01, 0.02, 0.03], rtol=0.15)
    correlation = np.corrcoef(first.T)
    assert np.abs(correlation[np.triu_indices(3, 1)]).max() < 0.2
