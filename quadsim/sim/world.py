"""Building the MuJoCo world that a flight runs in: the vehicle MJCF, a floor, and any plant mismatch.

A vehicle file (``models/hummingbird.xml``) holds only the vehicle. If the file has no ground plane (a scene
file such as ``models/scene.xml`` has one), a floor is added at the height of the vehicle's lowest collision
point, so that the state z = 0 means "standing on the ground" whatever the vehicle.
"""

from __future__ import annotations

import copy
import functools
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from quadsim.resources import models_dir
from quadsim.vehicle.aero import AeroCoefficients
from quadsim.vehicle.params import ROTOR_NAMES, vehicle_body_id

FLOOR_NAME = "floor"


@dataclass(frozen=True)
class Mismatch:
    """How the simulated vehicle differs from the nominal one that controllers are designed on.

    Attributes:
        mass_scale: factor on the vehicle's mass (> 0).
        inertia_scale: factor on all three principal moments of inertia (> 0).
        thrust_scale: each rotor delivers this fraction of its commanded thrust and yaw torque (> 0).
        motor_tau: time constant of the motors' first-order lag, s (>= 0; 0 = none).
        motor_tau_down: its time constant while a rotor spins down, s, where it differs from ``motor_tau`` (which
            is then the spin-up one; None: one time constant both ways).
        motor_model: what the lag acts on: "thrust" (the delivered thrust) or "speed" (the rotor speed; thrust
            k_eta w^2), ``quadsim.vehicle.motors``.
        aero: rotor and frame aerodynamic coefficients (``quadsim.vehicle.aero.AeroCoefficients``), or None for
            none.
    """

    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    thrust_scale: float = 1.0
    motor_tau: float = 0.0
    motor_model: str = "thrust"
    aero: AeroCoefficients | None = None
    motor_tau_down: float | None = None

    @property
    def needs_airframe(self) -> bool:
        """Whether a plant must step the rotors itself (``quadsim.sim.airframe``): anything beyond a thrust lag,
        which MuJoCo's actuator dynamics solve."""
        return self.aero is not None or self.motor_model == "speed" or self.asymmetric

    @property
    def asymmetric(self) -> bool:
        """Whether the rotors spin down with another time constant than they spin up."""
        return self.motor_tau_down is not None and self.motor_tau_down != self.motor_tau

    @property
    def mean_motor_tau(self) -> float:
        """The mean of the up and down time constants, s (what a linear plant lags with)."""
        down = self.motor_tau_down
        return self.motor_tau if down is None else 0.5 * (self.motor_tau + down)


RENAMED_MODELS = {"quadrotor_plus": "hummingbird"}
"""Shipped models' former names, still accepted: scenario files written for an earlier release keep working."""


def available_models() -> list[str]:
    """Names of the shipped MJCF files (without .xml)."""
    return sorted(p.stem for p in models_dir().glob("*.xml"))


def resolve_model(model: str, base_dir: Path | None = None) -> Path:
    """Path of an MJCF given a shipped model's name or a file path (relative paths against ``base_dir``).

    Raises FileNotFoundError naming the shipped models when nothing matches.
    """
    as_path = Path(model)
    if as_path.suffix == ".xml" or as_path.parent != Path("."):
        candidate = as_path if as_path.is_absolute() or base_dir is None else base_dir / as_path
        if candidate.is_file():
            return candidate
        raise FileNotFoundError(f"no MJCF file at {candidate}")
    shipped = models_dir() / f"{RENAMED_MODELS.get(model, model)}.xml"
    if shipped.is_file():
        return shipped
    raise FileNotFoundError(f"unknown vehicle model {model!r} (shipped: {', '.join(available_models())})")


def vehicle_name(scenario) -> str:
    """The name a scenario's vehicle goes by in results: a shipped vehicle's (former names mapped to today's), or
    its file's stem (``mine.xml``: ``"mine"``)."""
    model = scenario.vehicle.model
    return RENAMED_MODELS.get(model, Path(model).stem)


def floor_height(model: mujoco.MjModel) -> float:
    """World z (m) of the vehicle's lowest collision point with the vehicle's origin at z = 0, level."""
    data = mujoco.MjData(model)
    body = vehicle_body_id(model)
    qadr = model.jnt_qposadr[model.body_jntadr[body]]
    data.qpos[qadr:qadr + 7] = [0, 0, 0, 1, 0, 0, 0]
    mujoco.mj_kinematics(model, data)
    lowest = np.inf
    for g in range(model.ngeom):
        if model.geom_bodyid[g] != body or (model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0):
            continue
        lowest = min(lowest, geom_bottom(model, data, g))
    if not np.isfinite(lowest):
        raise ValueError("the vehicle has no collision geoms to stand on")
    return float(lowest)


def ground_height(model: mujoco.MjModel) -> float:
    """World z of the model's ground plane, m (the first plane geom of the world body)."""
    for g in range(model.ngeom):
        if model.geom_bodyid[g] == 0 and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            return float(model.geom_pos[g][2])
    raise ValueError("the world has no ground plane")


def geom_bottom(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> float:
    """Lowest world z of a geom (exact for spheres, capsules and boxes; bounding sphere otherwise)."""
    z = data.geom_xpos[g][2]
    size = model.geom_size[g]
    R = data.geom_xmat[g].reshape(3, 3)
    kind = model.geom_type[g]
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return z - size[0]
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return z - abs(R[2, 2]) * size[1] - size[0]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return z - float(np.abs(R[2, :]) @ size)
    return z - model.geom_rbound[g]


INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "rk4": mujoco.mjtIntegrator.mjINT_RK4,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}
"""MuJoCo's integrators by the names a scenario uses (``plant.integrator``)."""


IMU_SITE = "imu"
"""The site of a vehicle file at which an IMU reads (``[sensors.imu]``)."""


def build_world(path: Path, mismatch: Mismatch = Mismatch(), timestep: float | None = None,
                integrator: str | None = None, imu: bool = False) -> mujoco.MjModel:
    """The world of a vehicle file with the given mismatch applied to the simulated vehicle.

    The file is parsed and compiled once per process (per version of the file and kind of rotor lag,
    ``_compiled``); every world is a copy of that model with the mismatch written into it and MuJoCo's derived
    constants recomputed (``mj_setConst``), which is what compiling it with the mismatch gives (tested).

    A thrust lag is MuJoCo's own actuator dynamics: ``mjDYN_FILTEREXACT`` under the Euler integrators, whose
    activation step it integrates exactly, and ``mjDYN_FILTER`` under RK4, which integrates a plain filter's
    derivative to fourth order (FILTEREXACT's closed-form update applied at each RK4 stage overshoots: a 5 ms lag
    behaved like 6.3 ms). A mismatch that a plant steps itself (``Mismatch.needs_airframe``) leaves the actuators
    without dynamics.

    Args:
        path: vehicle or scene MJCF.
        mismatch: scale factors and rotor lag (see ``Mismatch``).
        timestep: physics step in s; ``None`` keeps the file's.
        integrator: "euler", "implicitfast" or "rk4"; ``None`` keeps the file's.
        imu: add a gyroscope and an accelerometer at the vehicle's ``imu`` site, in that order, as the model's
            first sensors after the file's own (ValueError if it has no such site).
    """
    stat = Path(path).stat()
    chosen = INTEGRATORS[integrator] if integrator is not None else None
    key = str(Path(path).resolve()), (stat.st_mtime_ns, stat.st_size)
    lag = None
    if mismatch.motor_tau > 0.0 and not mismatch.needs_airframe:
        effective = chosen if chosen is not None else _compiled(*key, None).opt.integrator  # else the file's
        lag = "rk4" if effective == mujoco.mjtIntegrator.mjINT_RK4 else "euler"
    model = copy.copy(_compiled(*key, lag, imu))
    body = vehicle_body_id(model)
    model.body_mass[body] *= mismatch.mass_scale
    model.body_inertia[body] *= mismatch.inertia_scale
    for name in ROTOR_NAMES:
        act = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if act < 0:
            continue  # VehicleParams.from_model reports the missing actuator with a clear message
        model.actuator_gear[act] *= mismatch.thrust_scale
        if lag:
            model.actuator_dynprm[act, 0] = mismatch.motor_tau
    if timestep is not None:
        model.opt.timestep = timestep
    if chosen is not None:
        model.opt.integrator = chosen
    mujoco.mj_setConst(model, mujoco.MjData(model))  # the derived constants of the new mass, inertia and gear
    return model


@functools.lru_cache(maxsize=16)
def _compiled(path: str, version: tuple[int, int], lag: str | None, imu: bool = False) -> mujoco.MjModel:
    """The world of a vehicle file, compiled: a floor added where the file has no ground plane, and the rotors
    given a first-order lag for the Euler integrators or for RK4 (``lag``: "euler" or "rk4", its time constant
    1 s until ``build_world`` sets it) or none. ``version`` (modification time, size) makes an edited file compile
    again."""
    spec = mujoco.MjSpec.from_file(path)
    nominal = spec.compile()
    if not any(g.type == mujoco.mjtGeom.mjGEOM_PLANE for g in spec.worldbody.geoms):
        spec.worldbody.add_geom(
            name=FLOOR_NAME,
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[0.0, 0.0, 0.05],
            pos=[0.0, 0.0, floor_height(nominal)],
            rgba=[0.25, 0.3, 0.35, 1.0],
        )
        spec.worldbody.add_light(pos=[0.0, 0.0, 5.0], dir=[0.0, 0.0, -1.0],
                                 type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    if lag is not None:
        for name in ROTOR_NAMES:
            act = spec.actuator(name)
            if act is not None:
                act.dyntype = {"euler": mujoco.mjtDyn.mjDYN_FILTEREXACT, "rk4": mujoco.mjtDyn.mjDYN_FILTER}[lag]
                dynprm = np.zeros(len(act.dynprm))
                dynprm[0] = 1.0
                act.dynprm = dynprm
    if imu:
        if not any(site.name == IMU_SITE for site in spec.sites):
            raise ValueError(f'has no <site name="{IMU_SITE}"/> for [sensors.imu] to read at (add one to the '
                             "vehicle's body, at the IMU's place)")
        for kind in (mujoco.mjtSensor.mjSENS_GYRO, mujoco.mjtSensor.mjSENS_ACCELEROMETER):
            spec.add_sensor(type=kind, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=IMU_SITE)
    return spec.compile()
