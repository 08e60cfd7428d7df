"""The Crazyflie on quadsim's plants against RotorPy configured as the same vehicle, as tests/test_aero.py does for
the Hummingbird.

Independent source: RotorPy (PyPI ``rotorpy``, Folk et al. 2023), given the vehicle quadsim reads from
``models/crazyflie.xml`` (``tests/rotorpy_twin.py``: its X-layout rotor positions, spins, k_eta, Cd k_eta, speed
range) and RotorPy's own Crazyflie aerodynamic coefficients (``aero = "crazyflie"``), integrated by its adaptive
RK45 at tight tolerances. What differs is quadsim's fixed-step integration, and in closed loop the MuJoCo plant's
first-order step.
"""

from __future__ import annotations

import numpy as np
import pytest
import rotorpy_twin as twin

from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.sim.plant import make_plant
from quadsim.sim.world import Mismatch, build_world, resolve_model
from quadsim.vehicle import state as S
from quadsim.vehicle.aero import CRAZYFLIE, AeroCoefficients
from quadsim.vehicle.mixer import Mixer
from quadsim.vehicle.params import VehicleParams

MODEL = resolve_model("crazyflie")
PARAMS = VehicleParams.from_model(build_world(MODEL))
CF = AeroCoefficients(**CRAZYFLIE)
TAU = 0.02
"""s, rotor-speed lag of these tests (the Crazyflie's identified 72 ms crashes the default designs: docs/results.md)."""
AIR = np.array([1.0, -0.5, 0.2])  # m/s, world frame
X0 = np.zeros(12)
X0[S.Z], X0[S.XDOT], X0[S.YDOT] = 2.0, 3.0, 1.0
SAMPLE = 0.01


def _doublets(t: float) -> np.ndarray:
    """Rotor thrusts (N): hover plus doublets in roll, pitch, yaw torque and thrust, sized for the Crazyflie."""
    jx, jy, jz = PARAMS.inertia
    w = np.array([PARAMS.hover_thrust, 0.0, 0.0, 0.0])
    for axis, start, amplitude in ((1, 0.2, 20 * jx), (2, 0.6, 20 * jy), (3, 1.0, 5 * jz), (0, 1.4, 0.05)):
        if start <= t < start + 0.1:
            w[axis] += amplitude
        elif start + 0.1 <= t < start + 0.2:
            w[axis] -= amplitude
    return np.clip(np.linalg.solve(Mixer.from_params(PARAMS).matrix, w), 0.0, PARAMS.thrust_max)


def _fly_doublets(kind: str, physics_dt: float = 0.002) -> np.ndarray:
    plant = make_plant(kind, MODEL, Mismatch(motor_tau=TAU, motor_model="speed", aero=CF), physics_dt)
    plant.reset(X0, np.full(4, PARAMS.hover_rotor_thrust))
    plant.set_air(AIR)
    x, out = np.zeros(12), []
    for j in range(200):
        plant.advance(_doublets(j * SAMPLE), round(SAMPLE / physics_dt))
        plant.read_state(x)
        out.append(x.copy())
    return np.array(out)


@pytest.fixture(scope="module")
def rotorpy_doublets() -> np.ndarray:
    """RotorPy's (200, 12) thesis states after each of 2 s of doublet commands, held 10 ms each."""
    return twin.open_loop(PARAMS, CF, TAU, X0, AIR, _doublets, 200, SAMPLE)


@pytest.mark.slow
def test_open_loop_the_crazyflie_matches_rotorpy_to_integration_error(rotorpy_doublets):
    """2 s of doublets at 3 m/s in wind: the nonlinear plant (RK4, 2 ms) within 1e-6 of RotorPy; the mujoco plant
    (semi-implicit Euler) within a few centimetres, halving with its step: integration error, not a model error.
    A wrong sign in the X mixer or a spin moves the vehicle by metres and radians."""
    moved = np.abs(rotorpy_doublets[:, S.ATTITUDE]).max()
    assert moved > 0.1  # the doublets do turn it
    ours = np.abs(_fly_doublets("nonlinear") - rotorpy_doublets)
    assert ours.max() < 1e-6
    coarse = np.abs(_fly_doublets("mujoco", 0.002) - rotorpy_doublets)
    fine = np.abs(_fly_doublets("mujoco", 0.001) - rotorpy_doublets)
    assert coarse[:, S.POSITION].max() < 0.05
    assert 1.7 < coarse[:, S.POSITION].max() / fine[:, S.POSITION].max() < 2.3


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["model3", "mpc"])
def test_closed_loop_figure8_on_the_crazyflie_matches_rotorpy(controller):
    """figure8 (one loop) on the Crazyflie with its RotorPy aerodynamics and a 20 ms rotor-speed lag: the same controller on
    MuJoCo and on RotorPy scores within 15 %; the aerodynamics cost model 3 tens of times its still-air error."""
    figure8 = twin.one_loop_figure8()
    scenario = figure8.with_overrides(vehicle={"model": "crazyflie"}, aero="crazyflie",
                                      plant={"motor_model": "speed", "motor_tau": TAU})
    on_mujoco, on_rotorpy = twin.closed_loop_rmse(scenario, controller)
    assert abs(on_mujoco / on_rotorpy - 1.0) < 0.15
    still = figure8.with_overrides(vehicle={"model": "crazyflie"})
    without = fly(prepare_flight(still, controller, "mujoco")).metrics["rmse"]["position"]
    assert on_mujoco > (20 if controller == "model3" else 3) * without
