"""The three plants: the ODE is MuJoCo's physics, the linear model agrees to first order, mismatch and wind act."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadsim.errors import PlantFault
from quadsim.sim.plant import LinearPlant, MujocoPlant, NonlinearPlant, make_plant
from quadsim.sim.status import Status
from quadsim.sim.world import Mismatch
from quadsim.vehicle import state as S
from quadsim.vehicle.dynamics import RigidBodyODE
from quadsim.vehicle.mixer import Mixer

CONTROL_DT = 0.01


def doublet(plant, amplitude, params, duration=1.0, force=(0.0, 0.0, 0.0)):
    """Open loop from hover at 1 m: a 0.1 s + 0.1 s torque doublet on all three axes; states every 10 ms."""
    mixer = Mixer.from_params(params)
    x0 = np.zeros(12)
    x0[S.Z] = 1.0
    plant.reset(x0, np.full(4, params.hover_rotor_thrust))
    nsub = round(CONTROL_DT / plant.physics_dt)
    out, states = np.zeros(12), []
    plant.set_wind(np.asarray(force))
    for k in range(round(duration / CONTROL_DT)):
        t = k * CONTROL_DT
        s = 1.0 if t < 0.1 else (-1.0 if t < 0.2 else 0.0)
        wrench = np.array([params.hover_thrust * (1 + 2 * amplitude * s), 0.7 * amplitude * s, amplitude * s, 0.3 * amplitude * s])
        thrusts, saturated = mixer.allocate(wrench)
        assert not saturated
        plant.advance(thrusts, nsub)
        plant.read_state(out)
        states.append(out.copy())
    return np.array(states)


def test_nonlinear_ode_is_mujocos_rigid_body_physics(vehicle_path, params):
    """With MuJoCo's RK4 at the same step, the thesis's ODE (typos fixed) and MuJoCo agree to round-off."""
    mj = MujocoPlant(vehicle_path)
    mj.model.opt.integrator = 1  # mjINT_RK4
    ode = NonlinearPlant(params)
    a = doublet(mj, 0.05, params, force=(0.3, -0.2, 0.1))
    b = doublet(ode, 0.05, params, force=(0.3, -0.2, 0.1))
    assert np.abs(a[:, S.ATTITUDE]).max() > 0.05  # a real manoeuvre, not a hover
    assert np.abs(a - b).max() < 1e-8


def test_mujoco_default_integrator_stays_close_to_the_ode(vehicle_path, params):
    """docs/vehicle.md: with MuJoCo's semi-implicit Euler at 2 ms the two differ by under 1 mm and 1 mrad."""
    a = doublet(MujocoPlant(vehicle_path), 0.05, params)
    b = doublet(NonlinearPlant(params), 0.05, params)
    assert np.abs(a[:, S.ATTITUDE] - b[:, S.ATTITUDE]).max() < 1e-3  # rad; semi-implicit Euler at 2 ms
    assert np.abs(a[:, S.POSITION] - b[:, S.POSITION]).max() < 1e-3  # m


def test_linear_model_agrees_to_first_order_and_departs_for_large_manoeuvres(params):
    errors = []
    for amplitude in (0.005, 0.05):
        lin = doublet(LinearPlant(params), amplitude, params)
        ode = doublet(NonlinearPlant(params), amplitude, params)
        errors.append(np.abs(lin[:, S.POSITION] - ode[:, S.POSITION]).max())
    small, large = errors
    assert small < 5e-4  # m, for attitude excursions under 0.01 rad
    assert large > 5e-3  # m, for excursions of about 0.07 rad
    assert 50 < large / small < 200  # the error is second order: 10x the amplitude, about 100x the error


@pytest.mark.parametrize("kind", ["mujoco", "nonlinear", "linear"])
def test_a_heavier_plant_sinks_under_nominal_hover_thrust(vehicle_path, params, kind):
    plant = make_plant(kind, vehicle_path, Mismatch(mass_scale=1.2))
    x0 = np.zeros(12)
    x0[S.Z] = 1.0
    hover = np.full(4, params.hover_rotor_thrust)  # nominal: what a controller designed on 0.68 kg commands
    plant.reset(x0, hover)
    plant.advance(hover, 250)  # 0.5 s
    x = np.zeros(12)
    plant.read_state(x)
    z = x[S.Z]
    expected_drop = 0.5 * params.gravity * (1 - 1 / 1.2) * 0.5**2
    assert 1.0 - z == pytest.approx(expected_drop, rel=0.02)


@pytest.mark.parametrize("kind", ["mujoco", "nonlinear", "linear"])
def test_weak_rotors_lag_and_wind(vehicle_path, params, kind):
    """thrust_scale, motor_tau and a wind force each act as their closed forms say (vertical and x axes)."""
    tau, scale, extra, wind = 0.05, 0.9, 1.0, 0.2
    plant = make_plant(kind, vehicle_path, Mismatch(thrust_scale=scale, motor_tau=tau))
    x0 = np.zeros(12)
    x0[S.Z] = 1.0
    hover = params.hover_rotor_thrust
    plant.reset(x0, np.full(4, hover / scale))  # delivering exactly the hover thrust
    t = 0.2
    plant.set_wind(np.array([wind, 0.0, 0.0]))
    plant.advance(np.full(4, hover / scale + extra), round(t / plant.physics_dt))
    x = np.zeros(12)
    plant.read_state(x)
    # delivered extra thrust 4*scale*extra*(1 - exp(-t/tau)): zdot = 4 scale extra / m * (t - tau (1 - e^{-t/tau}))
    zdot = 4 * scale * extra / params.mass * (t - tau * (1 - math.exp(-t / tau)))
    assert x[S.ZDOT] == pytest.approx(zdot, rel=0.01)
    assert x[S.XDOT] == pytest.approx(wind / params.mass * t, rel=0.01)


@pytest.mark.parametrize("kind", ["mujoco", "nonlinear", "linear"])
def test_more_inertia_turns_slower(vehicle_path, params, kind):
    plant = make_plant(kind, vehicle_path, Mismatch(inertia_scale=2.0))
    x0 = np.zeros(12)
    x0[S.Z] = 1.0
    plant.reset(x0, np.full(4, params.hover_rotor_thrust))
    thrusts, _ = Mixer.from_params(params).allocate(np.array([params.hover_thrust, 0.01, 0.0, 0.0]))
    plant.advance(thrusts, 50)  # 0.1 s of roll torque
    x = np.zeros(12)
    plant.read_state(x)
    phi = x[S.PHI]
    assert phi == pytest.approx(0.5 * 0.01 / (2 * params.inertia[0]) * 0.1**2, rel=0.02)


@pytest.mark.parametrize("airframe", [False, True])
def test_mujoco_ground_holds_a_resting_vehicle_and_a_drop_is_a_crash(vehicle_path, airframe):
    """Standing on its feet with the rotors off it rests; dropped from 1 m it touches down too fast: a crash, with
    the rotors' own aerodynamics stepped too (the airframe's path through MuJoCo reads the vertical speed itself)."""
    from quadsim.vehicle.aero import HUMMINGBIRD, AeroCoefficients

    plant = MujocoPlant(vehicle_path, Mismatch(aero=AeroCoefficients(**HUMMINGBIRD))) if airframe else \
        MujocoPlant(vehicle_path)
    plant.reset(np.zeros(12), np.zeros(4))
    plant.advance(np.zeros(4), 500)  # 1 s with rotors off, standing on its feet
    x = np.zeros(12)
    assert plant.read_state(x) == pytest.approx(1.0)  # level
    assert abs(x[S.Z]) < 1e-3
    x0 = np.zeros(12)
    x0[S.Z] = 1.0
    plant.reset(x0, np.zeros(4))
    with pytest.raises(PlantFault) as fault:
        for _ in range(100):
            plant.advance(np.zeros(4), 5)
    assert fault.value.status is Status.CRASHED and "touched down" in fault.value.reason


def test_unknown_plant_kind_is_refused(vehicle_path):
    with pytest.raises(ValueError, match=r"^unknown plant kind 'quantum' \(expected one of mujoco, nonlinear, linear\)$"):
        make_plant("quantum", vehicle_path)


def textbook_rk4(ode: RigidBodyODE, s, w0, wh, w1, force, h):
    """Classical RK4 from four calls of the ODE's right-hand side, stage states s + h/2 k1, s + h/2 k2, s + h k3,
    combined as s + h/6 (k1 + 2 (k2 + k3) + k4): the step the nonlinear plant takes, written the plain way."""
    h2, h6 = 0.5 * h, h / 6.0
    k1 = ode.derivative(s, w0, force)
    k2 = ode.derivative([a + h2 * b for a, b in zip(s, k1)], wh, force)
    k3 = ode.derivative([a + h2 * b for a, b in zip(s, k2)], wh, force)
    k4 = ode.derivative([a + h * b for a, b in zip(s, k3)], w1, force)
    return tuple(a + h6 * (b1 + 2 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4))


def test_the_written_out_rk4_step_is_the_textbook_step_to_the_bit(params):
    """``RigidBodyODE.rk4_step`` writes the four stages out for speed; from random states, three different
    wrenches (a rotor lag's start, middle and end) and a wind, it gives the textbook step's every bit."""
    ode = RigidBodyODE(params)
    rng = np.random.default_rng(7)
    scale = np.array([20.0, 0.5, 0.5, 0.05])
    for _ in range(2000):
        s = tuple(rng.uniform(-1.5, 1.5, 12))
        w0, wh, w1 = (tuple(rng.uniform(-1.0, 1.0, 4) * scale) for _ in range(3))
        force = tuple(rng.uniform(-2.0, 2.0, 3))
        assert ode.rk4_step(s, w0, wh, w1, force, 0.002) == textbook_rk4(ode, s, w0, wh, w1, force, 0.002)


def test_the_ode_is_mujocos_physics_for_a_vehicle_whose_three_inertias_differ():
    """The gyroscopic coupling terms ((Jy - Jz)/Jx q r, and so on) vanish about an axis of symmetry: the Crazyflie,
    whose Jx, Jy and Jz all differ, exercises every one against MuJoCo (RK4 at the same step)."""
    from quadsim.sim.vehicle_file import load_vehicle
    from quadsim.sim.world import resolve_model

    path = resolve_model("crazyflie")
    _, params = load_vehicle(path)
    assert len(set(params.inertia)) == 3
    mj = MujocoPlant(path)
    mj.model.opt.integrator = 1  # mjINT_RK4
    a = doublet(mj, 2e-4, params, force=(0.003, -0.002, 0.001))
    b = doublet(NonlinearPlant(params), 2e-4, params, force=(0.003, -0.002, 0.001))
    assert np.abs(a[:, S.ATTITUDE]).max() > 0.05 and np.abs(a[:, S.PSIDOT]).max() > 0.05  # a real tumble
    assert np.abs(a - b).max() < 1e-8


def test_a_body_force_is_turned_into_the_world_by_the_attitude(params):
    """``derivative_body`` (the ODE under the airframe's body-frame forces): a body force (bx, by, bz) accelerates
    the vehicle by R(phi, theta, psi) (bx, by, bz) / m, R from ``quadsim.vehicle.state.rotation_matrix`` (the
    attitude's own definition), plus a world force / m and gravity; its other entries are ``derivative``'s."""
    ode = RigidBodyODE(params)
    s = (0.1, -0.2, 1.0, 0.3, -0.1, 0.2, 0.3, -0.2, 0.7, 0.4, -0.3, 0.5)
    force_B, moment_B, force_W = (0.4, -0.7, 6.0), (0.01, -0.02, 0.005), (0.2, -0.3, 0.1)
    d = ode.derivative_body(s, force_B, moment_B, force_W)
    R = S.rotation_matrix(s[6], s[7], s[8])
    expected = (R @ np.array(force_B) + np.array(force_W)) / params.mass - np.array([0.0, 0.0, params.gravity])
    np.testing.assert_allclose(d[3:6], expected, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(d, ode.derivative(s, (0.0, *moment_B), force_W)[:3] + tuple(d[3:6])
                               + ode.derivative(s, (0.0, *moment_B), force_W)[6:], rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize(("entry", "value", "wind", "warning"), [
    (S.X, np.nan, 0.0, "BADQPOS"), (S.XDOT, np.inf, 0.0, "BADQVEL"), (S.XDOT, 1e11, 0.0, "BADQVEL"),
    (S.X, 0.0, 1e12, "BADQACC")])
def test_an_unstable_mujoco_step_ends_the_flight_as_diverged_saying_what_mujoco_reported(tmp_path, params, entry,
                                                                                          value, wind, warning):
    """A state MuJoCo cannot integrate (a non-finite position, a velocity that is not finite or beyond MuJoCo's
    1e10, a force that makes the acceleration so) trips one of its warnings, each on its own; the plant ends the
    flight with it named (``PlantFault``: diverged), rather than flying on from MuJoCo's reset. On the shipped file
    the reset pose stands on the floor, whose contact would also stop the step; a file whose body sits 1 m up
    resets into the air, so the warning alone must end it."""
    from quadsim.sim.world import resolve_model

    for raised in (False, True):
        text = resolve_model("hummingbird").read_text()
        if raised:
            text = text.replace('<body name="quad" childclass="quad">', '<body name="quad" childclass="quad" pos="0 0 1">')
        path = tmp_path / f"raised_{raised}.xml"
        path.write_text(text)
        plant = MujocoPlant(path)
        x0 = np.zeros(12)
        x0[S.Z], x0[entry] = 1.0, value
        plant.reset(x0, np.full(4, params.hover_rotor_thrust))
        plant.set_wind(np.array([wind, 0.0, 0.0]))
        with pytest.raises(PlantFault) as fault:
            plant.advance(np.full(4, params.hover_rotor_thrust), 5)
        assert fault.value.status is Status.DIVERGED
        assert fault.value.reason == f"MuJoCo reported mjWARN_{warning} (unstable simulation)"


def test_the_wind_force_and_its_gusts_are_scaled_together_for_another_vehicle():
    """``wind.sized_for``: every force (the steady one and each gust while it blows) times the factor, the same
    accelerations on a vehicle of another mass."""
    from quadsim.scenario import WindSpec
    from quadsim.sim.wind import force_samples

    wind = WindSpec(force=[0.2, -0.1, 0.0], gusts=[{"t": 0.5, "duration": 0.25, "force": [0.0, 0.4, 0.1]}])
    t = np.arange(10) * 0.1
    scaled = force_samples(wind, t, 0.25)
    gusting = (t >= 0.5) & (t < 0.75)
    np.testing.assert_allclose(scaled[~gusting], np.tile([0.05, -0.025, 0.0], (int((~gusting).sum()), 1)), rtol=1e-15)
    np.testing.assert_allclose(scaled[gusting], np.tile([0.05, 0.075, 0.025], (int(gusting.sum()), 1)), rtol=1e-15)
    assert scaled.dtype == np.float64


@pytest.mark.parametrize("kind", ["mujoco", "nonlinear", "linear"])
def test_a_plant_reads_how_upright_it_is_and_writes_only_into_a_state_array(vehicle_path, params, kind):
    """``read_into`` returns the body z axis's world z component, cos(phi) cos(theta) (what the loop's gate reads
    to tell a vehicle tipped over); ``read_state`` writes into a contiguous float64 array of 12, and refuses any
    other."""
    plant = make_plant(kind, vehicle_path, nominal=params)
    x0 = np.zeros(12)
    x0[S.Z], x0[S.PHI], x0[S.THETA], x0[S.PSI] = 1.0, 0.5, 0.3, 1.2
    plant.reset(x0, np.full(4, params.hover_rotor_thrust))
    row = np.empty((1, 12))
    up = plant.read_into(memoryview(row).cast("B"), 0)
    assert up == pytest.approx(math.cos(0.5) * math.cos(0.3), rel=1e-9)
    np.testing.assert_allclose(row[0], x0, atol=1e-9)
    for wrong in (np.zeros(12, dtype=np.float32), np.zeros(24)[::2], np.zeros(13)):
        with pytest.raises(ValueError, match=r"^read_state writes into a contiguous float64 array of 12$"):
            plant.read_state(wrong)


@pytest.mark.parametrize("kind", ["mujoco", "nonlinear"])
def test_an_ideal_imu_reads_the_body_rates_and_the_thrust_over_the_mass(vehicle_path, params, kind):
    """A vehicle tilted and turning, rotors at hover: its gyroscope reads the body rates of its Euler rates, its
    accelerometer the specific force, thrust / m along body z whatever the tilt (gravity is not felt in free
    flight; independent source: MuJoCo's own sensors at the site at the centre of mass, on the mujoco plant)."""
    plant = make_plant(kind, vehicle_path, nominal=params, imu=True)
    x0 = np.zeros(12)
    x0[S.Z], x0[S.PHI], x0[S.THETA], x0[S.PSI] = 1.0, 0.2, -0.1, 0.5
    x0[S.PHIDOT], x0[S.THETADOT], x0[S.PSIDOT] = 0.3, -0.2, 0.1
    plant.reset(x0, np.full(4, params.hover_rotor_thrust))
    gyro, accel = plant.imu()
    rates = S.euler_rates_to_body_rates(0.2, -0.1, 0.3, -0.2, 0.1)
    np.testing.assert_allclose(gyro, rates, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(accel, [0.0, 0.0, params.gravity], rtol=1e-6, atol=1e-9)


def test_turbulence_of_any_intensity_blows_from_the_first_sample_and_none_leaves_the_mean_wind():
    """Dryden turbulence of 1 m/s (the intensity is its standard deviation) moves the air from its first sample on,
    even in a flight of one sample; an intensity of 0 leaves the air at the mean wind, a calm one included."""
    from quadsim.scenario import WindSpec
    from quadsim.sim.wind import air_samples

    gusty = WindSpec(velocity=[3.0, 0.0, 0.0], turbulence={"intensity": 1.0})
    air = air_samples(gusty, 40000, 0.01, seed=3)  # 400 s: some 120 of its time constants, L / V = 3.3 s
    assert 0.75 < air[:, 0].std() < 1.25 and air.dtype == np.float64
    assert not np.array_equal(air_samples(gusty, 1, 0.01, seed=3), [[3.0, 0.0, 0.0]])
    calm = WindSpec(velocity=[0.0, 0.0, 0.0], turbulence={"intensity": 0.0})
    assert np.array_equal(air_samples(calm, 5, 0.01, seed=3), np.zeros((5, 3)))


def test_a_file_whose_rotor_actuators_are_out_of_order_is_refused_by_the_mujoco_plant(tmp_path):
    """The mujoco plant writes the four thrusts into MuJoCo's first four controls, in rotor order: a file that
    declares rotor2 before rotor1 would fly each command on the wrong rotor, and is refused instead."""
    from quadsim.sim.world import resolve_model

    text = resolve_model("hummingbird").read_text()
    one = '<motor name="rotor1" site="rotor1" gear="0 0 1 0 0 -0.016" ctrlrange="0 6.003"/>'
    two = '<motor name="rotor2" site="rotor2" gear="0 0 1 0 0 0.016" ctrlrange="0 6.003"/>'
    path = tmp_path / "swapped.xml"
    path.write_text(text.replace(f"{one}\n    {two}", f"{two}\n    {one}"))
    assert path.read_text() != text
    with pytest.raises(ValueError, match=r"^actuators rotor1\.\.rotor4 must be the model's first four actuators, in "
                                         r"order$"):
        MujocoPlant(path)


def test_the_linear_plants_imu_reads_its_rates_and_its_own_acceleration(vehicle_path, params):
    """The linear plant's IMU: body rates of its Euler rates, and R^T (a + g e3) of the hover model's acceleration
    a; level and turning at hover thrust, a is zero and the accelerometer reads g along body z; tilted by theta, the
    model accelerates along x by g theta (xddot = g theta), which the turned accelerometer reads."""
    plant = make_plant("linear", vehicle_path, nominal=params, imu=True)
    x0 = np.zeros(12)
    x0[S.Z], x0[S.PSI], x0[S.PHIDOT], x0[S.THETADOT], x0[S.PSIDOT] = 1.0, 0.5, 0.3, -0.2, 0.1
    plant.reset(x0, np.full(4, params.hover_rotor_thrust))
    gyro, accel = plant.imu()
    np.testing.assert_allclose(gyro, S.euler_rates_to_body_rates(0.0, 0.0, 0.3, -0.2, 0.1), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(accel, [0.0, 0.0, params.gravity], rtol=1e-9, atol=1e-9)
    x0[S.THETA], x0[S.PSI] = 0.1, 0.5  # tilted at a heading: xddot = g theta cos psi, yddot = g theta sin psi
    plant.reset(x0, np.full(4, 1.1 * params.hover_rotor_thrust))  # and 10 % above hover: zddot = 0.1 g
    g = params.gravity
    a = np.array([g * 0.1 * math.cos(0.5), g * 0.1 * math.sin(0.5), 0.1 * g])
    expected = S.rotation_matrix(0.0, 0.1, 0.5).T @ (a + [0.0, 0.0, g])
    np.testing.assert_allclose(plant.imu()[1], expected, rtol=1e-9, atol=1e-9)


def test_the_ode_turns_by_eulers_equations_on_a_vehicle_whose_three_inertias_differ():
    """Euler's rotation equations, J w' = tau - w x (J w), for the Crazyflie's three distinct inertias, in both the
    thrust form (``derivative``) and the body-force form (``derivative_body``) of the ODE."""
    from quadsim.sim.vehicle_file import load_vehicle
    from quadsim.sim.world import resolve_model

    _, params = load_vehicle(resolve_model("crazyflie"))
    Jx, Jy, Jz = params.inertia
    ode = RigidBodyODE(params)
    p, q, r = 3.0, -2.0, 1.5
    s = (0.0, 0.0, 1.0, 0.1, 0.0, 0.0, 0.2, -0.1, 0.3, p, q, r)
    tau = (1e-4, -2e-4, 5e-5)
    expected = [(tau[0] + (Jy - Jz) * q * r) / Jx, (tau[1] + (Jz - Jx) * r * p) / Jy,
                (tau[2] + (Jx - Jy) * p * q) / Jz]
    np.testing.assert_allclose(ode.derivative(s, (0.3, *tau))[9:], expected, rtol=1e-12)
    np.testing.assert_allclose(ode.derivative_body(s, (0.0, 0.0, 0.3), tau)[9:], expected, rtol=1e-12)


def test_the_ode_plants_imu_reads_the_wind_and_the_thrust_it_delivers(vehicle_path, params):
    """On the ODE plant an accelerometer feels every force but gravity: the delivered thrust (here 90 % of the
    command, plant.thrust_scale) along body z and the wind force turned into the body frame, over the mass; the
    plant's own mixer is the simulated vehicle's (what a batch of such plants allocates with)."""
    plant = make_plant("nonlinear", vehicle_path, Mismatch(mass_scale=1.2, thrust_scale=0.9), nominal=params,
                       imu=True)
    x0 = np.zeros(12)
    x0[S.Z], x0[S.PHI], x0[S.THETA], x0[S.PSI] = 1.0, 0.2, -0.1, 0.5
    plant.reset(x0, np.full(4, params.hover_rotor_thrust))
    wind = np.array([0.3, -0.2, 0.1])
    plant.set_wind(wind)
    m = 1.2 * params.mass
    expected = S.rotation_matrix(0.2, -0.1, 0.5).T @ wind / m + [0.0, 0.0, 0.9 * params.hover_thrust / m]
    np.testing.assert_allclose(plant.imu()[1], expected, rtol=1e-12)
    assert plant.mixer.matrix.tolist() == Mixer.from_params(plant.params).matrix.tolist()
    plant.advance(np.full(4, 1.2 * params.hover_rotor_thrust), 1)  # no lag: the new command is delivered at once
    expected = S.rotation_matrix(0.2, -0.1, 0.5).T @ wind / m + [0.0, 0.0, 0.9 * 1.2 * params.hover_thrust / m]
    np.testing.assert_allclose(plant.imu()[1], expected, rtol=1e-9)  # equal thrusts: no torque, the same attitude


def test_the_mujoco_plants_imu_is_its_own_two_sensors_after_the_files_own(tmp_path, params):
    """A vehicle file with a sensor of its own: the IMU build_world adds comes after it, and the plant reads the
    gyroscope and the accelerometer it added, not the file's."""
    from quadsim.sim.world import resolve_model

    text = resolve_model("hummingbird").read_text().replace(
        "</actuator>", '</actuator>\n  <sensor><framepos name="mine" objtype="site" objname="imu"/></sensor>')
    path = tmp_path / "sensed.xml"
    path.write_text(text)
    plant = make_plant("mujoco", path, nominal=params, imu=True)
    x0 = np.zeros(12)
    x0[S.Z], x0[S.PHIDOT] = 1.0, 0.4
    plant.reset(x0, np.full(4, params.hover_rotor_thrust))
    gyro, accel = plant.imu()
    np.testing.assert_allclose(gyro, [0.4, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(accel, [0.0, 0.0, params.gravity], rtol=1e-6)


def test_the_ode_plants_step_at_the_files_own_time_step(tmp_path, params):
    """A vehicle file's ``<option timestep>`` is the physics step of every plant, not only MuJoCo's."""
    from quadsim.sim.world import resolve_model

    path = tmp_path / "fine.xml"
    path.write_text(resolve_model("hummingbird").read_text().replace('timestep="0.002"', 'timestep="0.001"'))
    assert [make_plant(kind, path).physics_dt for kind in ("mujoco", "nonlinear", "linear")] == [0.001] * 3


def test_feet_that_collide_one_way_are_still_landing_gear(tmp_path, params):
    """MuJoCo collides two geoms when either's contype meets the other's conaffinity: feet with conaffinity 0
    still stand on the floor, and a vehicle resting on them has not crashed (a hull that touched would have)."""
    from quadsim.sim.world import resolve_model

    text = resolve_model("hummingbird").read_text()
    feet = text.replace('class="collision" type="sphere"', 'class="collision" conaffinity="0" type="sphere"')
    assert feet.count('class="collision" conaffinity="0"') == 4
    path = tmp_path / "one_way_feet.xml"
    path.write_text(feet)
    plant = MujocoPlant(path)
    plant.reset(np.zeros(12), np.full(4, 0.5 * params.hover_rotor_thrust))  # standing, rotors at half hover
    plant.advance(np.full(4, 0.5 * params.hover_rotor_thrust), 50)  # resting on its feet: no fault
