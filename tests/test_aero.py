"""Rotor aerodynamics, rotor-speed motors, ground effect and moving air (``[aero]``, ``plant.motor_model``,
``wind.velocity``, ``wind.turbulence``).

Independent sources: RotorPy (PyPI ``rotorpy``, Folk et al. 2023) for the aerodynamic model and the rotor-speed
motors, open loop and closed loop (``tests/rotorpy_twin.py`` configures it with quadsim's vehicle); the closed-form
first-order lag for MuJoCo's actuator dynamics; Cheeseman and Bennett's formula for ground effect; MIL-F-8785C's
autocorrelations for the Dryden turbulence; the model's force formulas evaluated by hand for the sign of drag.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import rotorpy_twin as twin
import scipy.linalg

from quadsim.errors import UserError
from quadsim.scenario import load_scenario
from quadsim.sim.airframe import euler_rotation
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.sim.plant import make_plant
from quadsim.sim.wind import air_samples, dryden, shaping_filter
from quadsim.sim.world import Mismatch, build_world, resolve_model
from quadsim.vehicle import state as S
from quadsim.vehicle.aero import HUMMINGBIRD, AeroCoefficients, ground_effect_gain
from quadsim.vehicle.mixer import Mixer
from quadsim.vehicle.params import VehicleParams

MODEL = resolve_model("hummingbird")
PARAMS = VehicleParams.from_model(build_world(MODEL))
HB = AeroCoefficients(**HUMMINGBIRD)
TAU = 0.005
SPEED_LAG = Mismatch(motor_tau=TAU, motor_model="speed", aero=HB)
AIR = np.array([1.0, -0.5, 0.2])  # m/s, world frame
X0 = np.zeros(12)
X0[S.Z], X0[S.XDOT], X0[S.YDOT] = 2.0, 3.0, 1.0  # at forward speed, well above the ground
SAMPLE = 0.01  # s between commands


def _doublets(t: float) -> np.ndarray:
    """Rotor thrusts (N) of the hover wrench plus doublets in roll, pitch, yaw torque and collective thrust."""
    w = np.array([PARAMS.hover_thrust, 0.0, 0.0, 0.0])
    for axis, start, amplitude in ((1, 0.2, 0.01), (2, 0.6, 0.01), (3, 1.0, 0.003), (0, 1.4, 1.0)):
        if start <= t < start + 0.1:
            w[axis] += amplitude
        elif start + 0.1 <= t < start + 0.2:
            w[axis] -= amplitude
    return np.clip(np.linalg.solve(Mixer.from_params(PARAMS).matrix, w), 0.0, PARAMS.thrust_max)


@pytest.fixture(scope="module")
def rotorpy_doublets() -> np.ndarray:
    """RotorPy's (200, 12) thesis states after each of 2 s of doublet commands, held 10 ms each."""
    return twin.open_loop(PARAMS, HB, TAU, X0, AIR, _doublets, 200, SAMPLE)


def _fly_doublets(kind: str, physics_dt: float = 0.002) -> np.ndarray:
    plant = make_plant(kind, MODEL, SPEED_LAG, physics_dt)
    plant.reset(X0, np.full(4, PARAMS.hover_rotor_thrust))
    plant.set_air(AIR)
    x = np.zeros(12)
    out = []
    for j in range(200):
        plant.advance(_doublets(j * SAMPLE), round(SAMPLE / physics_dt))
        plant.read_state(x)
        out.append(x.copy())
    return np.array(out)


@pytest.mark.slow
def test_open_loop_nonlinear_plant_matches_rotorpy(rotorpy_doublets):
    """Aerodynamics on, rotor-speed lag, wind: 2 s of doublets at 3 m/s. The nonlinear plant's RK4 at 2 ms, with
    the motor lag solved in closed form at each stage, against RotorPy's adaptive RK45 at 1e-10: what remains is
    RK4's truncation error (order h^4), 1e-7 m here. A sign error in any coefficient's force moves it by metres."""
    ours = _fly_doublets("nonlinear")
    moved = np.abs(rotorpy_doublets[-1, S.POSITION] - X0[S.POSITION]).max()
    assert moved > 1.0 and np.abs(rotorpy_doublets[:, S.ATTITUDE]).max() > 0.1  # the doublets do move it
    err = np.abs(ours - rotorpy_doublets)
    assert err[:, S.POSITION].max() < 1e-6
    assert err[:, S.VELOCITY].max() < 1e-6
    assert err[:, S.ATTITUDE].max() < 1e-6


@pytest.mark.slow
def test_open_loop_mujoco_plant_matches_rotorpy_to_its_first_order_step(rotorpy_doublets):
    """The mujoco plant applies the rotor thrusts and the aerodynamic wrench computed at the start of each step
    (MuJoCo's semi-implicit Euler): a first-order method. At 2 ms it agrees with RotorPy to about 1 cm after 2 s
    and 6 m of flight; halving the step halves the error, which shows that the rest is integration error."""
    coarse = np.abs(_fly_doublets("mujoco", 0.002) - rotorpy_doublets)
    fine = np.abs(_fly_doublets("mujoco", 0.001) - rotorpy_doublets)
    assert coarse[:, S.POSITION].max() < 0.02 and coarse[:, S.ATTITUDE].max() < 2e-3
    ratio = coarse[:, S.POSITION].max() / fine[:, S.POSITION].max()
    assert 1.7 < ratio < 2.3


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["model3", "mpc"])
def test_closed_loop_figure8_matches_rotorpy(controller):
    """The shipped figure8 (one loop) with the Hummingbird coefficients and a 5 ms rotor-speed lag: the same controller flown
    on MuJoCo and on RotorPy (reference, rate, mixer, initial state the same) scores within 15 % of it. Off, model 3
    tracks to a fraction of a millimetre; the aerodynamics cost it tens of times that, the MPC (whose disturbance
    estimate absorbs them) much less."""
    figure8 = twin.one_loop_figure8()
    scenario = figure8.with_overrides(aero="hummingbird", plant={"motor_model": "speed", "motor_tau": TAU})
    on_mujoco, on_rotorpy = twin.closed_loop_rmse(scenario, controller)
    assert abs(on_mujoco / on_rotorpy - 1.0) < 0.15
    without = fly(prepare_flight(figure8, controller, "mujoco")).metrics["rmse"]["position"]
    if controller == "model3":
        assert on_mujoco > 20 * without and on_mujoco > 5e-3
    else:
        assert on_mujoco < 5e-3


def _lagged_thrust(integrator: str) -> tuple[np.ndarray, np.ndarray]:
    """(t, delivered thrust of rotor 1) after a step of the command, on the mujoco plant with a 5 ms thrust lag."""
    plant = make_plant("mujoco", MODEL, Mismatch(motor_tau=TAU), integrator=integrator)
    hover = np.full(4, PARAMS.hover_rotor_thrust)
    plant.reset(X0, hover)
    t, thrust = [], []
    for k in range(1, 11):
        plant.advance(hover + 1.0, 1)
        t.append(k * plant.physics_dt)
        thrust.append(float(plant.data.act[0]))
    return np.array(t), np.array(thrust)


@pytest.mark.parametrize("integrator, tolerance", [("euler", 1e-9), ("implicitfast", 1e-9), ("rk4", 2e-4)])
def test_thrust_lag_is_the_first_order_lag_under_every_integrator(integrator, tolerance):
    """The delivered thrust after a 1 N step of the command is ``1 - exp(-t / tau)`` of it, under each of MuJoCo's
    integrators: exactly under the Euler ones (FILTEREXACT), to RK4's truncation error of exp(-h / tau) at
    h / tau = 0.4 under RK4 (plain FILTER; 8.5e-5 per step). Before the fix, FILTEREXACT under RK4 behaved like a
    6.3 ms lag: 0.06 N off at the first step."""
    t, thrust = _lagged_thrust(integrator)
    expected = PARAMS.hover_rotor_thrust + (1.0 - np.exp(-t / TAU))
    assert np.abs(thrust - expected).max() < tolerance


def test_speed_motors_follow_a_lag_on_rotor_speed():
    """With motor_model = "speed" the rotor speed, not the thrust, is the first-order lag: after one time constant
    the speed is ``Wc + (W0 - Wc) exp(-t / tau)``; the thrust (k_eta w^2) has covered less of its step than that on
    the way up, by the factor (W + W0) / (Wc + W0)."""
    plant = make_plant("nonlinear", MODEL, Mismatch(motor_tau=TAU, motor_model="speed"))
    hover = np.full(4, PARAMS.hover_rotor_thrust)
    plant.reset(X0, hover)
    w0, w1 = (math.sqrt(f / PARAMS.motor_constant) for f in (PARAMS.hover_rotor_thrust, PARAMS.hover_rotor_thrust + 1))
    plant.advance(hover + 1.0, 5)
    t = 4 * plant.physics_dt  # the airframe reports the start of the last step
    speed = plant.observe_air()[1][0]
    assert speed == pytest.approx(w1 + (w0 - w1) * math.exp(-t / TAU), rel=1e-9)
    fraction = (PARAMS.motor_constant * speed**2 - PARAMS.hover_rotor_thrust) / 1.0
    assert fraction == pytest.approx((1.0 - math.exp(-t / TAU)) * (speed + w0) / (w1 + w0), rel=1e-9)
    assert fraction < 1.0 - math.exp(-t / TAU) - 0.01


@pytest.mark.parametrize("kind", ["mujoco", "nonlinear"])
def test_zero_coefficients_fly_as_no_aerodynamics(kind):
    """An [aero] table of zeros goes through the airframe's per-step path and must give the plain plant's flight."""
    scenario = load_scenario("figure8").with_overrides(duration=6.0, plant={"motor_tau": TAU})
    zeros = scenario.with_overrides(aero={"c_D": [0, 0, 0], "k_d": 0, "k_z": 0, "k_h": 0})
    plain, through = (fly(prepare_flight(s, "model3", kind)) for s in (scenario, zeros))
    assert plain.rotor_speed is None and through.rotor_speed is not None
    assert np.abs(plain.x - through.x).max() < 1e-9


def test_drag_pushes_a_hovering_vehicle_downwind():
    """At rest in a 3 m/s wind along +x, level, at hover rotor speed W: the first instant's acceleration is the
    model's forces evaluated by hand (airspeed -3 m/s along body x): rotor drag 4 k_d W 3 and frame drag
    c_Dx 3^2 downwind, translational lift 4 k_h 3^2 up."""
    plant = make_plant("nonlinear", MODEL, Mismatch(aero=HB), physics_dt=1e-4)
    x0 = np.zeros(12)
    x0[S.Z] = 1.0
    hover = np.full(4, PARAMS.hover_rotor_thrust)
    plant.reset(x0, hover)
    plant.set_air(np.array([3.0, 0.0, 0.0]))
    plant.advance(hover, 1)
    x = np.zeros(12)
    plant.read_state(x)
    W = math.sqrt(PARAMS.hover_rotor_thrust / PARAMS.motor_constant)
    ax = (4 * HB.k_d * W * 3.0 + HB.c_D[0] * 9.0) / PARAMS.mass
    az = 4 * HB.k_h * 9.0 / PARAMS.mass
    assert x[S.XDOT] / 1e-4 == pytest.approx(ax, rel=1e-3)
    assert x[S.ZDOT] / 1e-4 == pytest.approx(az, rel=1e-3)
    assert abs(x[S.YDOT]) < 1e-9


@pytest.mark.parametrize("kind", ["mujoco", "nonlinear"])
def test_the_wind_force_and_the_aerodynamic_forces_add_on_every_axis(kind):
    """A wind force (N, world frame) acts beside the aerodynamics: in a 3 m/s air along +x (then +y), level at hover
    rotor speed, the first step's acceleration is the drag and lift evaluated by hand plus the wind force, each axis
    its own, over the mass, on both plants that step the airframe."""
    W = math.sqrt(PARAMS.hover_rotor_thrust / PARAMS.motor_constant)
    force = np.array([0.05, -0.08, 0.03])
    for axis in (0, 1):  # the air along world x, then along world y
        plant = make_plant(kind, MODEL, Mismatch(aero=HB), physics_dt=1e-4)
        x0 = np.zeros(12)
        x0[S.Z] = 1.0
        hover = np.full(4, PARAMS.hover_rotor_thrust)
        plant.reset(x0, hover)
        air = np.zeros(3)
        air[axis] = 3.0
        plant.set_air(air)
        plant.set_wind(force)
        plant.advance(hover, 1)
        x = np.zeros(12)
        plant.read_state(x)
        expected = force + [0.0, 0.0, 4 * HB.k_h * 9.0]
        expected[axis] += 4 * HB.k_d * W * 3.0 + HB.c_D[axis] * 9.0
        np.testing.assert_allclose(x[S.VELOCITY] / 1e-4, expected / PARAMS.mass, rtol=2e-3)


def test_ground_effect_gain():
    """Cheeseman-Bennett: 1 / (1 - (R / 4z)^2); held below half a rotor radius; 1 far from the ground."""
    R = 0.1
    assert ground_effect_gain(R, R) == pytest.approx(16.0 / 15.0)
    assert ground_effect_gain(2 * R, R) == pytest.approx(64.0 / 63.0)
    assert ground_effect_gain(0.01 * R, R) == ground_effect_gain(0.5 * R, R) == pytest.approx(4.0 / 3.0)
    assert ground_effect_gain(100.0, R) == pytest.approx(1.0, abs=1e-6)


def test_ground_effect_lifts_a_vehicle_hovering_near_the_floor():
    """At hover thrust with the rotors two radii above the floor, the vehicle accelerates up at g (64/63 - 1)."""
    model = build_world(MODEL)
    plant = make_plant("mujoco", MODEL, Mismatch(aero=AeroCoefficients(ground_effect=True)), physics_dt=1e-4)
    R, rotor_z = PARAMS.rotor_radius, PARAMS.rotor_positions[0][2]
    x0 = np.zeros(12)
    floor = float(model.geom_pos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor"), 2])
    x0[S.Z] = floor + 2 * R - rotor_z
    hover = np.full(4, PARAMS.hover_rotor_thrust)
    plant.reset(x0, hover)
    plant.advance(hover, 10)
    x = np.zeros(12)
    plant.read_state(x)
    assert x[S.ZDOT] / 1e-3 == pytest.approx(PARAMS.gravity / 63.0, rel=1e-3)


def test_dryden_autocorrelation_is_mil_f_8785c():
    """The sampled shaping filters' autocorrelation at lag tau (from their exact discretization) is MIL-F-8785C's:
    exp(-V tau / L) along the wind, exp(-V tau / L) (1 - V tau / (2 L)) across it and vertically."""
    V, L = 3.0, 10.0
    for kind in ("u", "v"):
        A, B, C = shaping_filter(kind, L, V)
        P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
        for tau in (0.0, 0.5, 2.0, 7.0):
            phi = scipy.linalg.expm(A * tau)
            r = float((C @ phi @ P @ C.T)[0, 0])
            a = V * tau / L
            expected = math.exp(-a) if kind == "u" else math.exp(-a) * (1.0 - a / 2.0)
            assert r == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize(("kind", "L", "V", "dt"), [("u", 10.0, 3.0, 0.01), ("v", 2.0, 10.0, 0.01),
                                                   ("w", 20.0, 1.5, 0.002)])
def test_dryden_samples_are_the_exact_sampling_of_the_shaping_filter(kind, L, V, dt):
    """The samples are the shaping filter sampled exactly, rebuilt from the same stream's normals by another route:
    the transition expm(A dt) and the step's noise covariance P - Phi P Phi^T (the stationary covariance P kept
    from one sample to the next, scipy's Lyapunov solver; the samples use Van Loan's integral), a stationary
    start from P, the output C x times the intensity. A sign or an index in the two-state recursion changes them."""
    sigma = 0.8
    samples = dryden(kind, sigma, L, V, dt, 3000, np.random.default_rng(11))
    A, B, C = shaping_filter(kind, L, V)
    P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    Phi = scipy.linalg.expm(A * dt)
    Q = P - Phi @ P @ Phi.T
    rng = np.random.default_rng(11)
    x = np.linalg.cholesky(P) @ rng.standard_normal(A.shape[0])
    drive = rng.standard_normal((3000, A.shape[0])) @ np.linalg.cholesky(Q).T
    expected = np.empty(3000)
    for i in range(3000):
        expected[i] = sigma * float(C[0] @ x)
        x = Phi @ x + drive[i]
    # the rebuilt P - Phi P Phi^T cancels: its smallest entry (~dt^3 / 3 of a slow filter) to 1e-6, hence 1e-5 m/s
    np.testing.assert_allclose(samples, expected, rtol=0, atol=1e-5)
    assert np.std(samples) > 0.3 * sigma  # a real series, not a constant


@pytest.mark.extended
def test_dryden_samples_are_stationary_with_the_intensity():
    """200 000 samples: the variance is intensity^2 from the first sample on (within the statistical error of a
    correlated series) and the lag-one correlation is the formula's."""
    V, L, dt, sigma = 3.0, 10.0, 0.01, 0.7
    rng = np.random.default_rng(5)
    runs = np.array([dryden("w", sigma, L, V, dt, 50, rng) for _ in range(2000)])
    assert np.var(runs[:, 0]) == pytest.approx(sigma**2, rel=0.1)  # stationary start
    long = dryden("u", sigma, L, V, dt, 200_000, rng)
    assert np.std(long) == pytest.approx(sigma, rel=0.05)
    lag = round(1.0 / dt)
    corr = np.corrcoef(long[:-lag], long[lag:])[0, 1]
    assert corr == pytest.approx(math.exp(-V * 1.0 / L), abs=0.03)


def test_turbulence_rides_on_the_mean_wind_and_is_seeded():
    scenario = load_scenario("hover").with_overrides(
        aero="hummingbird", wind={"velocity": [0.0, 3.0, 0.0], "turbulence": {"intensity": 0.5}})
    a = air_samples(scenario.wind, 5000, 0.01, seed=1)
    b = air_samples(scenario.wind, 5000, 0.01, seed=1)
    c = air_samples(scenario.wind, 5000, 0.01, seed=2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert a.mean(axis=0) == pytest.approx([0.0, 3.0, 0.0], abs=0.3)
    # along the mean wind (y) the correlation time is L / V = 3.3 s; the lateral and vertical have the same sigma
    assert np.std(a, axis=0) == pytest.approx([0.5, 0.5, 0.5], rel=0.5)
    flight = prepare_flight(scenario, "model3", "mujoco")
    plain = prepare_flight(load_scenario("hover"), "model3", "mujoco")
    assert np.array_equal(np.nan_to_num(flight.noise), np.nan_to_num(plain.noise))  # its own random stream


def test_wind_velocity_turns_with_the_scenario():
    scenario = load_scenario("hover").with_overrides(aero="hummingbird", wind={"velocity": [3.0, 0.0, 0.0]})
    turned = scenario.rotated(math.pi / 2)
    assert turned.wind.velocity == pytest.approx([0.0, 3.0, 0.0], abs=1e-12)


def test_a_flight_with_aerodynamics_is_heading_symmetric():
    """Rotating the scenario, its wind included, rotates the flight (the aerodynamics are those of the body)."""
    scenario = load_scenario("hover").with_overrides(
        duration=3.0, aero="hummingbird", wind={"velocity": [2.0, 1.0, 0.0]}, plant={"motor_model": "speed",
                                                                                       "motor_tau": TAU})
    a = fly(prepare_flight(scenario, "model3", "nonlinear"))
    b = fly(prepare_flight(scenario.rotated(1.0), "model3", "nonlinear"))
    c, s = math.cos(1.0), math.sin(1.0)
    xa, ya = a.x[:, S.X], a.x[:, S.Y]
    assert np.abs(c * xa - s * ya - b.x[:, S.X]).max() < 1e-6
    assert np.abs(s * xa + c * ya - b.x[:, S.Y]).max() < 1e-6
    assert np.abs(xa).max() > 1e-3  # the wind did push it


@pytest.mark.parametrize("table, message", [
    ({"wind": {"velocity": [3.0, 0.0, 0.0]}}, "wind.velocity and wind.turbulence move the air"),
    ({"aero": "hummingbird", "wind": {"turbulence": {"intensity": 0.5}}}, "needs wind.velocity of at least 0.5"),
    ({"aero": "cessna"}, "aero.preset"),
    ({"aero": {"k_d": -1.0}}, "aero.k_d"),
    ({"aero": {"c_D": [0.1, 0.1]}}, "aero.c_D"),
    ({"plant": {"motor_model": "rpm"}}, "plant.motor_model"),
    ({"aero": {"k_dd": 1.0}}, "did you mean 'k_d'"),
])
def test_bad_aero_keys_are_refused_naming_them(table, message):
    with pytest.raises(UserError, match=message):
        load_scenario("hover").with_overrides(**table)


def test_aero_preset_fills_what_is_not_given():
    scenario = load_scenario("hover").with_overrides(aero={"preset": "hummingbird", "k_d": 2e-4})
    assert scenario.aero.k_d == 2e-4 and scenario.aero.k_z == HUMMINGBIRD["k_z"]
    assert load_scenario("hover").with_overrides(aero={"k_d": 2e-4}).aero.k_z == 0.0


def test_a_vehicle_without_motor_constant_is_refused_for_rotor_speeds(tmp_path):
    text = MODEL.read_text()
    start = text.index('<numeric name="motor_constant"')
    vehicle = tmp_path / "no_k_eta.xml"
    vehicle.write_text(text[:start] + text[text.index("/>", start) + 2:])
    scenario = load_scenario("hover").with_overrides(vehicle={"model": str(vehicle)}, aero="hummingbird")
    with pytest.raises(UserError, match="vehicle.model: .aero. needs rotor speeds, and no_k_eta.xml has no"):
        prepare_flight(scenario, "model3", "mujoco")
    prepare_flight(scenario.with_overrides(aero=None), "model3", "mujoco")  # without them it flies


def test_the_linear_plant_says_it_has_no_aerodynamics():
    flight = prepare_flight(load_scenario("hover").with_overrides(aero="hummingbird"), "model3", "linear")
    assert any("the linear plant has no aerodynamics" in w for w in flight.warnings)


@pytest.mark.slow
def test_a_sweep_varies_the_aerodynamics_and_the_wind(tmp_path):
    """``aero.*`` and ``wind.velocity`` are sweep parameters: each sample's scenario holds its draw, and the drag
    it draws shows in the flight (more rotor drag, more error, for model 3 in a steady wind)."""
    from quadsim.batch.sweep.run import run_sweep
    from quadsim.batch.sweep.spec import load_sweep

    (tmp_path / "base.toml").write_text('duration = 3.0\naero = "hummingbird"\n[reference]\n'
                                        'waypoints = [ { t = 0.0, x = 0.0, y = 0.0, z = 1.0, psi = 0.0 } ]\n')
    (tmp_path / "sweep.toml").write_text(
        'scenario = "base.toml"\ncontrollers = ["model3"]\nplant = "nonlinear"\nsamples = 2\n'
        '[vary."aero.k_d"]\ndistribution = "grid"\nvalues = [0.0, 4e-4]\n'
        '[vary."wind.velocity"]\ndistribution = "grid"\nvalues = [[3.0, 0.0, 0.0]]\n')
    rows = run_sweep(load_sweep(tmp_path / "sweep.toml"), tmp_path / "out", workers=1).rows
    by_kd = {row["aero.k_d"]: row for row in rows}
    assert set(by_kd) == {0.0, 4e-4} and all(row["wind.velocity.x"] == 3.0 for row in rows)
    assert by_kd[4e-4]["rmse_position"] > 2 * by_kd[0.0]["rmse_position"]


def test_the_recording_has_the_airspeed_rotor_speeds_and_rotor_forces(tmp_path):
    from rrd import read_recording, series

    scenario = load_scenario("windy").with_overrides(duration=0.5)
    run = fly(prepare_flight(scenario, "model3", "mujoco"))
    run.write(tmp_path)
    entities = read_recording(tmp_path / "recording.rrd")
    t, airspeed = series(entities, "/aero/airspeed")
    assert airspeed.shape == (run.samples, 3) and np.allclose(airspeed, run.airspeed)
    assert np.allclose(series(entities, "/rotor/speed")[1], run.rotor_speed)
    assert np.allclose(series(entities, "/aero/rotor/3")[1], run.rotor_aero[:, 2])
    assert np.allclose(series(entities, "/aero/air")[1][-1], run.air[-1])
    # the body's airspeed is its velocity minus the air's, rotated into the body (recorded 8 ms into the sample)
    k = run.samples - 1
    R = np.array(euler_rotation(run.x[k, S.PHI], run.x[k, S.THETA], run.x[k, S.PSI]))
    assert airspeed[k] == pytest.approx(R.T @ (run.x[k, S.VELOCITY] - run.air[k]), abs=0.02)
    hub = np.asarray(run.rotor_aero[-1])
    assert np.all(hub[:, 0] > 0.0)  # flying into a +x wind at heading 0: the rotor drag pushes downwind


UP, DOWN = 0.0125, 0.025
"""s: RotorS's Hummingbird rotor time constants, spinning up and down (hummingbird.xacro)."""


@pytest.mark.parametrize(("kind", "integrator"), [("mujoco", "euler"), ("mujoco", "implicitfast"), ("mujoco", "rk4"),
                                                  ("nonlinear", None)])
@pytest.mark.parametrize("model", ["thrust", "speed"])
def test_rotors_spin_up_and_down_with_their_own_time_constants(kind, integrator, model):
    """A 1 N step up of rotor 1's command for 20 ms, then back down: the lagged quantity (thrust, or rotor speed)
    follows ``c + (v0 - c) exp(-t / tau)`` with tau_up on the way up and tau_down on the way down, to round-off
    (the closed form, not an integration), under every integrator; the other rotors, commanded as before, hold."""
    mismatch = Mismatch(motor_tau=UP, motor_tau_down=DOWN, motor_model=model)
    plant = make_plant(kind, MODEL, mismatch, integrator=integrator)
    hover = np.full(4, PARAMS.hover_rotor_thrust)
    up = hover.copy()
    up[0] += 1.0
    plant.reset(X0, hover)
    h, k_eta = plant.physics_dt, PARAMS.motor_constant

    def lagged(thrust: float) -> float:
        return thrust if model == "thrust" else math.sqrt(thrust / k_eta)

    def observed() -> np.ndarray:
        speeds = np.array(plant.observe_air()[1])  # at the start of the last step
        return k_eta * speeds**2 if model == "thrust" else speeds

    v0, c = lagged(hover[0]), lagged(up[0])
    for n in range(1, 11):
        plant.advance(up, 1)
        t = (n - 1) * h
        assert observed()[0] == pytest.approx(c + (v0 - c) * math.exp(-t / UP), rel=1e-12)
        assert observed()[1] == pytest.approx(lagged(hover[1]), rel=1e-12)
    top = c + (v0 - c) * math.exp(-10 * h / UP)
    for n in range(1, 11):
        plant.advance(hover, 1)
        t = (n - 1) * h
        assert observed()[0] == pytest.approx(v0 + (top - v0) * math.exp(-t / DOWN), rel=1e-12)


def test_the_linear_plant_says_it_lags_both_ways_with_the_mean():
    scenario = load_scenario("hover").with_overrides(plant={"kind": "linear", "motor_tau_up": UP,
                                                            "motor_tau_down": DOWN})
    flight = prepare_flight(scenario, "model3")
    assert any("plant.motor_tau_up, motor_tau_down: the linear plant's rotors lag with one time constant, their "
               "mean (0.01875 s)" in w for w in flight.warnings)
    assert flight.plant.mismatch.mean_motor_tau == pytest.approx(0.5 * (UP + DOWN))
    same = load_scenario("hover").with_overrides(plant={"motor_tau": UP, "motor_tau_up": UP})
    assert not prepare_flight(same, "model3").plant.mismatch.asymmetric  # one time constant given twice


def test_the_motors_deliver_small_thrusts_as_commanded_and_a_rotor_without_a_spin_down_lag_drops_at_once():
    """Without a lag a rotor delivers its command, however small (a Crazyflie's rotor hovers on 0.07 N), as thrust
    and as the speed sqrt(T / k_eta) on either motor model (the speed model's thrust being k_eta W^2); with a lag up
    and none down, a rotor commanded down delivers its command within the step while one commanded up lags."""
    from quadsim.vehicle.motors import Motors

    h, k = 0.002, PARAMS.motor_constant
    asked = [0.07, 0.3, 0.5, 0.9]
    for model in ("thrust", "speed"):
        motors = Motors(model, 0.0, k, PARAMS.thrust_max, h)
        motors.reset([0.3] * 4)
        motors.command(asked)
        end = motors.profile()[2]
        assert motors.thrusts(end) == pytest.approx(asked, rel=1e-12), model
        assert motors.speeds(end) == pytest.approx([math.sqrt(c / k) for c in asked], rel=1e-12), model
    drops = Motors("thrust", UP, k, PARAMS.thrust_max, h, tau_down=0.0)
    drops.reset([3.0] * 4)
    drops.command([1.0, 1.0, 4.0, 3.0])
    _, middle, end = drops.profile()
    assert middle[:2] == end[:2] == [1.0, 1.0] and end[2] == pytest.approx(4.0 - math.exp(-h / UP), rel=1e-15)
    drops.step()
    assert drops.profile()[0][:2] == [1.0, 1.0]


def test_the_motors_midpoints_and_ends_are_the_closed_form_each_way():
    """What the nonlinear plant's Runge-Kutta stages are given: at the start, the middle and the end of a step, the
    lagged quantity ``c + (v - c) exp(-t / tau)`` with tau_up for a rotor commanded up, tau_down for one commanded
    down, and the command itself at once without a lag."""
    from quadsim.vehicle.motors import Motors

    h = 0.002
    motors = Motors("thrust", UP, PARAMS.motor_constant, PARAMS.thrust_max, h, tau_down=DOWN)
    motors.reset([2.0, 2.0, 2.0, 2.0])
    motors.command([3.0, 1.0, 2.0, 2.0])
    start, middle, end = motors.profile()
    assert start == [2.0, 2.0, 2.0, 2.0]
    assert middle[0] == pytest.approx(3.0 - math.exp(-0.5 * h / UP), rel=1e-15)
    assert middle[1] == pytest.approx(1.0 + math.exp(-0.5 * h / DOWN), rel=1e-15)
    assert end[0] == pytest.approx(3.0 - math.exp(-h / UP), rel=1e-15)
    assert end[1] == pytest.approx(1.0 + math.exp(-h / DOWN), rel=1e-15)
    assert middle[2:] == end[2:] == [2.0, 2.0]  # commanded as they are: no change
    motors.step()
    assert motors.profile()[0] == end
    instant = Motors("speed", 0.0, PARAMS.motor_constant, PARAMS.thrust_max, h)
    instant.reset([1.0] * 4)
    instant.command([4.0] * 4)
    assert instant.profile()[1] == instant.profile()[2] == [math.sqrt(4.0 / PARAMS.motor_constant)] * 4
