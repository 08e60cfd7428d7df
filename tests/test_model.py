"""The MJCF vehicle and scene: compile, step cleanly, hover, stand on the floor."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from quadsim.errors import VehicleModelError
from quadsim.resources import models_dir
from quadsim.sim.world import build_world, floor_height
from quadsim.vehicle.params import VehicleParams


def _warnings(data):
    return {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning) if w.number}


def test_hummingbird_parameters_read_from_the_mjcf(params):
    assert params.mass == pytest.approx(0.68)
    assert params.inertia == pytest.approx((0.007, 0.007, 0.012))
    assert params.arm == pytest.approx(0.17)
    assert params.yaw_coeff == pytest.approx(0.016)
    assert (params.thrust_min, params.thrust_max) == pytest.approx((0.0, 8.54858e-6 * 838**2), abs=1e-3)
    assert params.rotor_radius == pytest.approx(0.1)
    assert params.gravity == pytest.approx(9.81)
    assert params.air_density == pytest.approx(1.225)


def test_random_thrusts_inside_ctrlrange_step_without_warnings(world, params):
    data = mujoco.MjData(world)
    mujoco.mj_resetDataKeyframe(world, data, world.key("hover").id)
    rng = np.random.default_rng(1)
    for _ in range(3000):  # 6 s at 2 ms, new random thrusts every step, contact with the floor included
        data.ctrl[:] = rng.uniform(params.thrust_min, params.thrust_max, 4)
        mujoco.mj_step(world, data)
    assert _warnings(data) == {}
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))


def test_hover_keyframe_is_an_equilibrium(world, params):
    key = world.key("hover")
    assert key.ctrl == pytest.approx(np.full(4, params.hover_rotor_thrust), abs=1e-4)
    data = mujoco.MjData(world)
    mujoco.mj_resetDataKeyframe(world, data, key.id)
    start = data.qpos.copy()
    mujoco.mj_step(world, data, 1000)  # 2 s
    assert np.linalg.norm(data.qpos[:3] - start[:3]) < 1e-3
    assert np.abs(data.qpos[3:] - start[3:]).max() < 1e-6


def test_state_z_zero_stands_on_the_floor_in_scene_and_built_world(world):
    scene = mujoco.MjModel.from_xml_path(str(models_dir() / "scene.xml"))
    floor = mujoco.mj_name2id(scene, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    assert scene.geom_pos[floor][2] == pytest.approx(floor_height(world), abs=1e-9)
    for model in (scene, world):
        data = mujoco.MjData(model)
        for z, contacts in ((1e-4, 0), (-1e-6, 4)):  # just above: airborne; just below: on its four feet
            data.qpos[:7] = [0, 0, z, 1, 0, 0, 0]
            mujoco.mj_forward(model, data)
            assert data.ncon == contacts
            assert all(abs(data.contact[i].dist + 1e-6) < 1e-9 for i in range(data.ncon))
            feet = {model.geom(data.contact[i].geom[j]).name for i in range(data.ncon) for j in (0, 1)}
            assert feet <= {"floor", "foot1", "foot2", "foot3", "foot4"}


def test_rotor_sites_are_a_plus_layout_with_rotor1_on_minus_x(world):
    pos = {f"rotor{i}": world.site(f"rotor{i}").pos[:2] for i in range(1, 5)}
    assert pos["rotor1"] == pytest.approx([-0.17, 0.0])
    assert pos["rotor2"] == pytest.approx([0.0, 0.17])
    assert pos["rotor3"] == pytest.approx([0.17, 0.0])
    assert pos["rotor4"] == pytest.approx([0.0, -0.17])


def test_a_model_whose_rotors_are_not_opposite_pairs_is_refused(tmp_path, vehicle_path):
    text = vehicle_path.read_text().replace('site name="rotor1" pos="-0.17 0 0.025"', 'site name="rotor1" pos="0.17 0 0.025"')
    bad = tmp_path / "swapped.xml"
    bad.write_text(text)
    with pytest.raises(VehicleModelError, match=r"rotor1 at body \(x, y\) = \(0.17, 0\) and rotor3 at \(0.17, 0\) must be opposite"):
        VehicleParams.from_model(build_world(bad))


def test_a_world_with_mismatch_is_the_model_compiled_with_it(vehicle_path):
    """build_world compiles the file once per process and writes the mismatch into copies: every numeric field,
    and a flight, equal those of the file compiled by MuJoCo with the mismatch in its spec."""
    import mujoco

    from quadsim.sim.world import FLOOR_NAME, ROTOR_NAMES, Mismatch, vehicle_body_id

    mismatch = Mismatch(mass_scale=1.3, inertia_scale=0.8, thrust_scale=0.9, motor_tau=0.03)
    spec = mujoco.MjSpec.from_file(str(vehicle_path))
    nominal = spec.compile()
    spec.worldbody.add_geom(name=FLOOR_NAME, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                            pos=[0, 0, floor_height(nominal)], rgba=[0.25, 0.3, 0.35, 1])
    spec.worldbody.add_light(pos=[0, 0, 5.0], dir=[0, 0, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    body = spec.bodies[vehicle_body_id(nominal)]
    body.mass *= mismatch.mass_scale
    body.inertia = np.asarray(body.inertia) * mismatch.inertia_scale
    for name in ROTOR_NAMES:
        act = spec.actuator(name)
        act.gear = np.asarray(act.gear) * mismatch.thrust_scale
        act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
        act.dynprm = [mismatch.motor_tau] + [0.0] * (len(act.dynprm) - 1)
    spec.option.timestep = 0.001
    compiled = spec.compile()
    copied = build_world(vehicle_path, mismatch, 0.001)
    for name in dir(compiled):
        a, b = getattr(compiled, name), getattr(copied, name)
        if isinstance(a, np.ndarray) and a.dtype.kind in "fiu":
            assert np.array_equal(a, b), name
    states = []
    for model in (compiled, copied):
        data = mujoco.MjData(model)
        data.qpos[2] = 1.0
        data.ctrl[:] = [1.9, 1.8, 1.85, 1.9]
        mujoco.mj_step(model, data, 1500)
        states.append(data.qpos.copy())
    assert np.array_equal(*states)
    assert build_world(vehicle_path).body_mass[1] == pytest.approx(0.68)  # the cached model itself is untouched


def test_a_batch_of_vehicles_steps_as_each_vehicle_alone():
    """``RigidBodyBatch.rk4_step`` over arrays (the batched loop's ODE) gives each vehicle the step its own
    ``RigidBodyODE`` takes alone, for three vehicles whose masses, inertias (every axis its own) and gravities all
    differ, in a tumbling state under different wrenches and winds (to rounding: numpy's sine against the math
    module's)."""
    import dataclasses

    from quadsim.sim.vehicle_file import load_vehicle
    from quadsim.sim.world import resolve_model
    from quadsim.vehicle.dynamics import RigidBodyBatch, RigidBodyODE

    _, base = load_vehicle(resolve_model("hummingbird"))
    vehicles = [base, dataclasses.replace(base, mass=0.9, inertia=(0.006, 0.009, 0.014)),
                dataclasses.replace(base, mass=0.5, inertia=(0.011, 0.005, 0.008), gravity=9.0)]
    rng = np.random.default_rng(7)
    states = rng.uniform(-1.0, 1.0, (12, 3))
    wrenches = [rng.uniform([3.0, -0.1, -0.1, -0.05], [9.0, 0.1, 0.1, 0.05], (3, 4)).T for _ in range(3)]
    wind = rng.uniform(-0.5, 0.5, (3, 3))
    h = 0.002
    batch = RigidBodyBatch(vehicles).rk4_step(tuple(states), *(tuple(w) for w in wrenches), tuple(wind), h)
    for i, vehicle in enumerate(vehicles):
        alone = RigidBodyODE(vehicle).rk4_step(tuple(states[:, i]), *(tuple(w[:, i]) for w in wrenches),
                                              tuple(wind[:, i]), h)
        np.testing.assert_allclose([b[i] for b in batch], alone, rtol=1e-13, atol=1e-15)
