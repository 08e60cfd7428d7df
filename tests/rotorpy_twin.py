"""quadsim's vehicle configured in RotorPy (PyPI ``rotorpy``; Folk et al. 2023), the independent simulator the
aerodynamics are checked against.

RotorPy is given the vehicle quadsim reads from its MJCF: mass, inertia, rotor positions relative to the centre of
mass (in quadsim's rotor order), thrust per squared rotor speed ``k_eta`` (the MJCF's ``motor_constant``),
yaw torque ``k_m = Cd k_eta`` with the spin directions of the MJCF's yaw gears (``VehicleParams.yaw_signs``; the
Hummingbird's -1, +1, -1, +1), the speed range implied by the thrust range, and a first-order lag on rotor speed. Its
own integrator (``scipy.integrate.solve_ivp``) is run at tight tolerances, so that what differs between the two is
quadsim's fixed-step integration.
"""

from __future__ import annotations

import math

import numpy as np

from quadsim.vehicle import state as S
from quadsim.vehicle.params import VehicleParams

TIGHT = {"method": "RK45", "rtol": 1e-10, "atol": 1e-12}
"""solve_ivp tolerances at which RotorPy's own integration error is far below quadsim's."""


def quad_params(params: VehicleParams, coefficients, motor_tau: float) -> dict:
    """RotorPy's ``quad_params`` for quadsim's vehicle with aerodynamic ``coefficients`` (``AeroCoefficients``)."""
    jx, jy, jz = params.inertia
    k_eta = params.motor_constant
    c = coefficients
    return {
        "mass": params.mass, "Ixx": jx, "Iyy": jy, "Izz": jz, "Ixy": 0.0, "Iyz": 0.0, "Ixz": 0.0,
        "num_rotors": 4, "rotor_radius": params.rotor_radius,
        "rotor_pos": {f"r{i + 1}": np.array(r) for i, r in enumerate(params.rotor_positions)},
        "rotor_directions": np.array(params.yaw_signs), "rI": np.zeros(3),
        "c_Dx": c.c_D[0], "c_Dy": c.c_D[1], "c_Dz": c.c_D[2],
        "k_eta": k_eta, "k_m": params.yaw_coeff * k_eta, "k_d": c.k_d, "k_z": c.k_z, "k_h": c.k_h,
        "k_flap": c.k_flap,
        "tau_m": motor_tau, "rotor_speed_min": 0.0, "rotor_speed_max": params.rotor_speed_max,
        "motor_noise_std": 0.0,
    }


def vehicle(params: VehicleParams, coefficients, motor_tau: float):
    """A RotorPy ``Multirotor`` of quadsim's vehicle, commanded in rotor speeds, aerodynamics on."""
    from rotorpy.vehicles.multirotor import Multirotor

    return Multirotor(quad_params(params, coefficients, motor_tau), control_abstraction="cmd_motor_speeds",
                      aero=True, integrator_kwargs=TIGHT)


def rotorpy_state(x: np.ndarray, speeds, wind) -> dict:
    """RotorPy's state dict of thesis state ``x``, rotor speeds (rad/s) and the air's velocity (world, m/s)."""
    w, qx, qy, qz = S.euler_to_quat(x[S.PHI], x[S.THETA], x[S.PSI])
    rates = S.euler_rates_to_body_rates(x[S.PHI], x[S.THETA], x[S.PHIDOT], x[S.THETADOT], x[S.PSIDOT])
    return {"x": np.array(x[S.POSITION], dtype=float), "v": np.array(x[S.VELOCITY], dtype=float),
            "q": np.array([qx, qy, qz, w]), "w": np.array(rates, dtype=float),
            "wind": np.array(wind, dtype=float), "rotor_speeds": np.array(speeds, dtype=float)}


def thesis_state(state: dict) -> np.ndarray:
    """The thesis 12-state of a RotorPy state dict."""
    qx, qy, qz, w = state["q"]
    phi, theta, psi = S.quat_to_euler(w, qx, qy, qz)
    p, q, r = state["w"]
    phidot, thetadot, psidot = S.body_rates_to_euler_rates(phi, theta, p, q, r)
    (px, py, pz), (vx, vy, vz) = state["x"], state["v"]
    return np.array([px, vx, py, vy, pz, vz, phi, phidot, theta, thetadot, psi, psidot])


def speed_commands(thrusts, params: VehicleParams) -> np.ndarray:
    """The rotor speeds (rad/s) that deliver rotor thrusts (N) in steady state."""
    return np.sqrt(np.clip(np.asarray(thrusts, dtype=float), 0.0, params.thrust_max) / params.motor_constant)


def hover_speed(params: VehicleParams) -> float:
    return math.sqrt(params.hover_rotor_thrust / params.motor_constant)


CLOSED_LOOP = {"method": "RK45", "rtol": 1e-7, "atol": 1e-9}
"""solve_ivp tolerances for closed-loop flights: far below the millimetre errors compared, at a third of the cost."""


def fly(flight, integrator_kwargs=CLOSED_LOOP) -> np.ndarray:
    """Fly a prepared quadsim flight's controller on RotorPy instead of the flight's plant: the same reference,
    rate, mixer and initial state, the plant's aerodynamic coefficients and rotor-speed lag, the flight's air
    (constant per sample). Returns the (n_samples, 12) thesis state at the samples, as ``Run.x``."""
    from rotorpy.vehicles.multirotor import Multirotor

    mismatch = flight.plant.mismatch
    params = flight.params
    rotorpy = Multirotor(quad_params(params, mismatch.aero, mismatch.motor_tau), control_abstraction="cmd_motor_speeds",
                         aero=True, integrator_kwargs=integrator_kwargs)
    controller, mixer = flight.controller, flight.mixer
    air = flight.air if flight.air is not None else np.zeros((flight.n_samples, 3))
    controller.reset(flight.x0.copy(), flight.reference_samples())
    x = flight.x0.copy()
    state = rotorpy_state(x, np.full(4, hover_speed(params)), air[0])
    states = np.empty((flight.n_samples, S.NX))
    thrusts = np.zeros(4)
    for k in range(flight.n_samples):
        states[k] = x
        if k % flight.updates_every == 0:
            mixer.allocate_into(controller.update(k // flight.updates_every, k * flight.sample_dt, x),
                                memoryview(thrusts).cast("B"), 0)
        state["wind"] = np.array(air[k])
        state = rotorpy.step(state, {"cmd_motor_speeds": speed_commands(thrusts, params)}, flight.sample_dt)
        x = thesis_state(state)
    return states


def closed_loop_rmse(scenario, controller: str) -> tuple[float, float]:
    """(on MuJoCo, on RotorPy): the 3-D position RMSE of a controller flying a scenario on quadsim's mujoco plant
    and on RotorPy (``fly``), against the same reference (m); the MuJoCo flight must complete."""
    from quadsim.sim.flight import prepare_flight
    from quadsim.sim.loop import fly as fly_quadsim

    run = fly_quadsim(prepare_flight(scenario, controller, "mujoco"))
    assert run.status.value == "completed"
    states = fly(prepare_flight(scenario, controller, "mujoco"))
    error = states[:, S.POSITION] - run.x_ref[:, S.POSITION]
    return run.metrics["rmse"]["position"], float(np.sqrt(np.mean(np.sum(error**2, axis=1))))


def open_loop(params: VehicleParams, coefficients, motor_tau: float, x0: np.ndarray, air, thrusts, n: int,
              dt: float) -> np.ndarray:
    """RotorPy's (n, 12) thesis states after each of n commands held ``dt`` s, ``thrusts(t)`` the rotor thrusts (N)
    at time t, from state ``x0`` hovering in air of velocity ``air`` (world, m/s)."""
    rotorpy = vehicle(params, coefficients, motor_tau)
    state = rotorpy_state(x0, np.full(4, hover_speed(params)), air)
    out = []
    for j in range(n):
        state = rotorpy.step(state, {"cmd_motor_speeds": speed_commands(thrusts(j * dt), params)}, dt)
        out.append(thesis_state(state))
    return np.array(out)


def one_loop_figure8():
    """The shipped figure8 with one loop of its figure-eight instead of two (20 s instead of 36 s): the closed-loop
    comparisons check how alike two simulators fly the same loop, which a second identical loop only repeats."""
    from quadsim.scenario import load_scenario

    scenario = load_scenario("figure8")
    reference = scenario.model_dump()["reference"]
    reference["figure_eight"]["cycles"] = 1
    return scenario.with_overrides(reference=reference, duration=20.0)
