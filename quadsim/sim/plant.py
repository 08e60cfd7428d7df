"""Three plants behind one interface: MuJoCo rigid-body physics, the thesis's nonlinear ODE, and the linear model.

Every plant takes the four rotor thrust commands (N), holds them for a number of physics steps, and reports the
thesis 12-state; a world-frame wind force and the air's velocity are set separately, when they change. The plant,
not the controller, owns model mismatch (``quadsim.sim.world.Mismatch``): the simulated vehicle may be heavier,
have more inertia, weaker rotors, a rotor lag on thrust or on rotor speed, and rotor and frame aerodynamics
(``quadsim.sim.airframe``), while controllers keep the nominal model. Only the MuJoCo plant has a ground (and so
ground effect); the linear plant has no aerodynamics and no rotor speeds.

A plant raises ``PlantFault`` when a flight cannot go on (a hard ground impact, a physics-engine instability).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol, get_args

import mujoco
import numpy as np

from quadsim.errors import PlantFault
from quadsim.scenario import PlantKind
from quadsim.sim.airframe import Airframe
from quadsim.sim.status import Status
from quadsim.sim.world import Mismatch, build_world, floor_height, geom_bottom
from quadsim.vehicle import state as S
from quadsim.vehicle.dynamics import RigidBodyODE, rigid_state, thesis_state
from quadsim.vehicle.linear import hover_model, zoh_matrices
from quadsim.vehicle.mixer import Mixer, byte_view
from quadsim.vehicle.params import VehicleParams, rotor_actuator_ids, vehicle_body_id

PLANT_KINDS: tuple[str, ...] = get_args(PlantKind)
"""Every plant kind, the default first."""
COMPARED_PLANTS = ("linear", "nonlinear", "mujoco")
"""The plants a comparison flies by default, in the order of the model's fidelity (the thesis's progression)."""

CRASH_SPEED = 2.0
"""m/s: touching the ground while descending faster than this is a crash (and any touch by a non-landing geom)."""


class Plant(Protocol):
    """What the simulation loop needs from a plant."""

    kind: str
    physics_dt: float
    params: VehicleParams
    """The simulated vehicle's parameters, mismatch included."""

    def reset(self, x0: np.ndarray, thrusts: np.ndarray) -> None:
        """Place the vehicle at thesis state x0 with rotors delivering ``thrusts`` (N)."""

    def set_wind(self, force_W: np.ndarray) -> None:
        """The world-frame force on the centre of mass (N) from now on."""

    def set_air(self, velocity_W: np.ndarray) -> None:
        """The air's velocity (world frame, m/s) from now on; it acts through the aerodynamics, if any."""

    def observe_air(self):
        """``Airframe.observe()`` of the last step (airspeed, rotor speeds, rotor aerodynamic forces), or None for a
        plant without an airframe."""

    def advance(self, thrusts: np.ndarray, nsteps: int) -> None:
        """Hold rotor thrust commands (N) for nsteps physics steps."""

    def imu(self) -> tuple[np.ndarray, np.ndarray]:
        """What an ideal IMU reads now: body rates (rad/s) and specific force (m/s^2), body frame (x forward, y
        left, z up), under the commands in effect over the sample just flown."""

    def read_state(self, out: np.ndarray) -> float:
        """Write the thesis 12-state into ``out``; return cos(tilt) = cos(phi) cos(theta), the world-z component
        of the body z axis (negative: tilted past 90 degrees; not finite: the state is not finite)."""

    def read_into(self, buffer: memoryview, offset: int) -> float:
        """``read_state`` into the 12 float64 at byte ``offset`` of ``buffer`` (the loop's fast path: packing floats
        into a buffer costs half of assigning them to an array row)."""


STATE_STRUCT = struct.Struct("12d")
"""The thesis 12-state as packed into a float64 buffer."""


def read_state(plant, out: np.ndarray) -> float:
    """``read_state`` of a plant that implements ``read_into``: into a contiguous float64 array of 12."""
    if out.dtype != np.float64 or not out.flags.c_contiguous or out.shape != (S.NX,):
        raise ValueError("read_state writes into a contiguous float64 array of 12")
    return plant.read_into(byte_view(out), 0)


class MujocoPlant:
    """Full rigid-body physics in MuJoCo, with ground contact.

    The 12-state is read from the free joint: position and world-frame velocity directly, ZYX Euler angles from
    the quaternion (wxyz), Euler rates from the body angular velocity by thesis Eq. 2.9.
    """

    kind = "mujoco"

    def __init__(self, model_path: Path, mismatch: Mismatch = Mismatch(), physics_dt: float | None = None,
                 nominal: VehicleParams | None = None, integrator: str | None = None, imu: bool = False):
        nominal = nominal or VehicleParams.from_model(build_world(model_path))
        self.model = build_world(model_path, mismatch, physics_dt, integrator, imu)
        self._imu = (slice(0, 0), slice(0, 0))
        if imu:  # the gyroscope and the accelerometer build_world added, the model's last two sensors
            gyro, accel = (int(a) for a in self.model.sensor_adr[-2:])
            self._imu = (slice(gyro, gyro + 3), slice(accel, accel + 3))
        self.data = mujoco.MjData(self.model)
        self.physics_dt = float(self.model.opt.timestep)
        self.params = nominal.scaled(mismatch.mass_scale, mismatch.inertia_scale)
        self.mismatch = mismatch
        self._body = vehicle_body_id(self.model)
        self._actuators = np.array(rotor_actuator_ids(self.model))
        if not np.array_equal(self._actuators, np.arange(4)):
            raise ValueError("actuators rotor1..rotor4 must be the model's first four actuators, in order")
        self._qadr = int(self.model.jnt_qposadr[self.model.body_jntadr[self._body]])
        self._vadr = int(self.model.jnt_dofadr[self.model.body_jntadr[self._body]])
        self._floor = floor_height(self.model)
        self._landing = self._landing_geoms()
        self._vehicle_geoms = {g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] == self._body}
        self._zdot = 0.0
        # views into MjData, cached: attribute access builds a new array wrapper every time
        d = self.data
        self._ctrl = d.ctrl[:4]
        self._force = d.xfrc_applied[self._body, :3]
        self._qpos = d.qpos[self._qadr:self._qadr + 7]
        self._qvel = d.qvel[self._vadr:self._vadr + 6]
        self._warning_counts = d.warning.number
        self._bad_qacc, self._bad_qpos, self._bad_qvel = (
            int(w) for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
                             mujoco.mjtWarning.mjWARN_BADQVEL))
        self._airframe = None
        if mismatch.needs_airframe:  # the rotors and the air stepped here, one physics step at a time
            self._airframe = Airframe(self.params, mismatch, self.physics_dt, ground=self._floor)
            self._wrench = d.xfrc_applied[self._body]
            self._wind = [0.0, 0.0, 0.0]
            self.advance = self._advance_airframe  # type: ignore[method-assign]  # chosen once, not per sample

    def _landing_geoms(self) -> set[int]:
        """Collision geoms whose bottom touches the floor when the vehicle stands level (its landing gear)."""
        data = mujoco.MjData(self.model)
        data.qpos[self._qadr:self._qadr + 7] = [0, 0, 0, 1, 0, 0, 0]
        mujoco.mj_kinematics(self.model, data)
        return {
            g for g in range(self.model.ngeom)
            if self.model.geom_bodyid[g] == self._body and self.model.geom_contype[g] | self.model.geom_conaffinity[g]
            and geom_bottom(self.model, data, g) <= self._floor + 1e-3
        }

    def reset(self, x0: np.ndarray, thrusts: np.ndarray) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        px, vx, py, vy, pz, vz, phi, phidot, theta, thetadot, psi, psidot = (float(v) for v in x0)
        d.qpos[self._qadr:self._qadr + 7] = (px, py, pz, *S.euler_to_quat(phi, theta, psi))
        body_rates = S.euler_rates_to_body_rates(phi, theta, phidot, thetadot, psidot)
        d.qvel[self._vadr:self._vadr + 6] = (vx, vy, vz, *body_rates)
        d.ctrl[:4] = thrusts
        if m.na:
            d.act[:4] = thrusts
        if self._airframe is not None:
            self._airframe.reset(thrusts)
            self._wind = [0.0, 0.0, 0.0]
        mujoco.mj_forward(m, d)
        self._zdot = vz

    def set_wind(self, force_W: np.ndarray) -> None:
        if self._airframe is not None:
            self._wind = [float(v) for v in force_W]
        else:
            self._force[:] = force_W

    def set_air(self, velocity_W: np.ndarray) -> None:
        if self._airframe is not None:
            self._airframe.set_air(velocity_W)

    def observe_air(self):
        return None if self._airframe is None else self._airframe.observe()

    def advance(self, thrusts: np.ndarray, nsteps: int) -> None:
        d = self.data
        self._ctrl[:] = thrusts
        self._zdot = self._qvel.item(2)  # the descent speed before any touchdown in this step
        mujoco.mj_step(self.model, d, nsteps)
        counts = self._warning_counts.tolist()  # _check_step, inline on the fast path
        if counts[self._bad_qacc] or counts[self._bad_qpos] or counts[self._bad_qvel] or d.ncon:
            self._check_step()

    def _advance_airframe(self, thrusts: np.ndarray, nsteps: int) -> None:
        """``advance`` with the airframe: at the start of every physics step the actuators are commanded the
        motors' thrusts and the body is given the aerodynamic force and moment (and the wind force) at its centre
        of mass, from the state and the air at that instant."""
        airframe, wrench, wind = self._airframe, self._wrench, self._wind
        assert airframe is not None  # this method is ``advance`` only with an airframe
        airframe.command(thrusts)
        qpos, qvel, ctrl = self._qpos, self._qvel, self._ctrl
        m, d = self.model, self.data
        self._zdot = qvel.item(2)
        for _ in range(nsteps):
            airframe.begin_step()
            rotor_thrusts, force, moment = airframe.mujoco_forces(qpos.tolist(), qvel.tolist())
            ctrl[:] = rotor_thrusts
            wrench[:] = (wind[0] + force[0], wind[1] + force[1], wind[2] + force[2], *moment)
            mujoco.mj_step(m, d)
            airframe.end_step()
        self._check_step()

    def _check_step(self) -> None:
        d = self.data
        counts = self._warning_counts.tolist()
        if counts[self._bad_qacc] or counts[self._bad_qpos] or counts[self._bad_qvel]:
            names = [mujoco.mjtWarning(w).name for w in (self._bad_qacc, self._bad_qpos, self._bad_qvel) if counts[w]]
            raise PlantFault(Status.DIVERGED, f"MuJoCo reported {', '.join(names)} (unstable simulation)")
        if d.ncon:
            self._check_contacts()

    def _check_contacts(self) -> None:
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            for g in (c.geom1, c.geom2):
                if g not in self._vehicle_geoms:
                    continue
                if g not in self._landing:
                    name = mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom {g}"
                    raise PlantFault(Status.CRASHED, f"{name} hit the ground")
                if self._zdot < -CRASH_SPEED:
                    raise PlantFault(Status.CRASHED, f"touched down at {-self._zdot:.1f} m/s (limit {CRASH_SPEED} m/s)")

    read_state = read_state

    def imu(self) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's own gyroscope and accelerometer at the ``imu`` site, evaluated now (``mj_forward``: the state
        as it is, under the commands in effect over the sample just flown): body rates (rad/s) and specific force
        (m/s^2), site frame."""
        mujoco.mj_forward(self.model, self.data)
        gyro, accel = self._imu
        return self.data.sensordata[gyro].copy(), self.data.sensordata[accel].copy()

    def read_into(self, buffer: memoryview, offset: int) -> float:
        px, py, pz, qw, qx, qy, qz = self._qpos.tolist()
        vx, vy, vz, p, q, r = self._qvel.tolist()
        phi, theta, psi = S.quat_to_euler(qw, qx, qy, qz)
        phidot, thetadot, psidot = S.body_rates_to_euler_rates(phi, theta, p, q, r)
        STATE_STRUCT.pack_into(buffer, offset, px, vx, py, vy, pz, vz, phi, phidot, theta, thetadot, psi, psidot)
        return 1.0 - 2.0 * (qx * qx + qy * qy)


class NonlinearPlant:
    """The thesis's nonlinear ODE (``quadsim.vehicle.dynamics``) integrated by fixed-step RK4 at the physics step.

    A rotor lag is solved in closed form inside each step; there is no ground. With rotor-speed motors or
    aerodynamics the body wrench of every Runge-Kutta stage comes from the airframe (``Airframe.ode_wrench``).
    """

    kind = "nonlinear"

    def __init__(self, nominal: VehicleParams, mismatch: Mismatch = Mismatch(), physics_dt: float = 0.002):
        self.params = nominal.scaled(mismatch.mass_scale, mismatch.inertia_scale)
        self.physics_dt = float(physics_dt)
        self.mismatch = mismatch
        self._ode = RigidBodyODE(self.params)
        self.mixer = Mixer.from_params(self.params)  # the simulated vehicle's (what a batch of plants shares)
        self._wrench_of = self.mixer.wrench_of
        self._scale = mismatch.thrust_scale
        tau = mismatch.motor_tau
        self._lag_half = math.exp(-0.5 * physics_dt / tau) if tau > 0 else 0.0
        self._lag_full = math.exp(-physics_dt / tau) if tau > 0 else 0.0
        self._s: Sequence[float] = [0.0] * 12
        self._f: Sequence[float] = [0.0] * 4
        self._wind = [0.0, 0.0, 0.0]
        self._airframe = None
        if mismatch.needs_airframe:
            self._airframe = Airframe(self.params, mismatch, self.physics_dt)
            self.advance = self._advance_airframe  # type: ignore[method-assign]  # chosen once, not per sample

    def reset(self, x0: np.ndarray, thrusts: np.ndarray) -> None:
        self._s = rigid_state(x0)
        self._f = [float(v) for v in thrusts]
        self._wind = [0.0, 0.0, 0.0]
        if self._airframe is not None:
            self._airframe.reset(thrusts)

    def set_wind(self, force_W: np.ndarray) -> None:
        self._wind = [float(v) for v in force_W]

    def set_air(self, velocity_W: np.ndarray) -> None:
        if self._airframe is not None:
            self._airframe.set_air(velocity_W)

    def observe_air(self):
        return None if self._airframe is None else self._airframe.observe()

    def _advance_airframe(self, thrusts: np.ndarray, nsteps: int) -> None:
        airframe, force, h = self._airframe, self._wind, self.physics_dt
        assert airframe is not None  # this method is ``advance`` only with an airframe
        airframe.command(thrusts)
        step, stage_wrench = self._ode.rk4_step_body, airframe.ode_wrench

        def wrench_at(stage, s):
            return stage_wrench(stage, s, force)

        s = self._s
        for _ in range(nsteps):
            airframe.begin_step()
            s = step(s, wrench_at, h)
            airframe.end_step()
        self._s = s

    def advance(self, thrusts: np.ndarray, nsteps: int) -> None:
        cmd = thrusts.tolist()
        force = self._wind
        wrench_of, k, h = self._wrench_of, self._scale, self.physics_dt
        step = self._ode.rk4_step
        s, f = self._s, self._f
        if self.mismatch.motor_tau > 0.0:
            eh, ef = self._lag_half, self._lag_full
            for _ in range(nsteps):
                fh = [c + (fi - c) * eh for c, fi in zip(cmd, f)]
                f1 = [c + (fi - c) * ef for c, fi in zip(cmd, f)]
                w0 = wrench_of(k * f[0], k * f[1], k * f[2], k * f[3])
                wh = wrench_of(k * fh[0], k * fh[1], k * fh[2], k * fh[3])
                w1 = wrench_of(k * f1[0], k * f1[1], k * f1[2], k * f1[3])
                s = step(s, w0, wh, w1, force, h)
                f = f1
        else:
            w = wrench_of(k * cmd[0], k * cmd[1], k * cmd[2], k * cmd[3])
            for _ in range(nsteps):
                s = step(s, w, w, w, force, h)
            f = cmd
        self._s, self._f = s, f

    read_state = read_state

    def imu(self) -> tuple[np.ndarray, np.ndarray]:
        """Body rates (rad/s) and specific force (m/s^2, body frame) now, at the centre of mass: the thrust in
        effect along body z and the wind force turned into the body frame, over the mass (an IMU's frame is the
        body's; ``[aero]`` and rotor-speed motors are refused with an IMU on this plant)."""
        s = self._s
        T = sum(self._f) * self._scale
        R = S.rotation_matrix(s[6], s[7], s[8])
        accel = R.T @ np.asarray(self._wind) / self.params.mass
        accel[2] += T / self.params.mass
        return np.array(s[9:12], dtype=float), accel

    def read_into(self, buffer: memoryview, offset: int) -> float:
        STATE_STRUCT.pack_into(buffer, offset, *thesis_state(self._s))
        return math.cos(self._s[6]) * math.cos(self._s[7])


class LinearPlant:
    """The hover linearization itself, stepped exactly (zero-order hold over the physics steps).

    The plant's own mass and inertia (mismatch included) set its matrices; gravity enters as the affine term
    -B u_op so that a heavier plant sinks under the nominal hover thrust. A rotor lag adds four states. The
    operating point is level hover at the heading the flight starts with (``reset``): like any linear design
    model, the plant is exact for small excursions about it and does not follow the vehicle's yaw.
    """

    kind = "linear"

    def __init__(self, nominal: VehicleParams, mismatch: Mismatch = Mismatch(), physics_dt: float = 0.002):
        self.params = nominal.scaled(mismatch.mass_scale, mismatch.inertia_scale)
        self.physics_dt = float(physics_dt)
        self.mismatch = mismatch
        self._lag = mismatch.mean_motor_tau > 0.0
        n = S.NX + (4 if self._lag else 0)
        self._xi = np.zeros(n)
        self._v = np.zeros(8)  # inputs: 4 thrust commands, 3 wind force, 1 constant
        self._v[7] = 1.0
        self._heading: float | None = None
        self._steps: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._linearize(0.0)

    def _linearize(self, heading: float) -> None:
        """The continuous matrices about level hover at ``heading`` (rad); transitions are recomputed lazily."""
        if heading == self._heading:
            return
        mismatch = self.mismatch
        model = hover_model(self.params, heading)
        mix = Mixer.from_params(self.params).matrix * mismatch.thrust_scale
        E = np.zeros((S.NX, 3))
        E[S.VELOCITY, :] = np.eye(3) / self.params.mass
        n = len(self._xi)
        Ac = np.zeros((n, n))
        Bc = np.zeros((n, 8))
        Ac[:S.NX, :S.NX] = model.A
        if self._lag:
            Ac[:S.NX, S.NX:] = model.B @ mix
            Ac[S.NX:, S.NX:] = -np.eye(4) / mismatch.mean_motor_tau
            Bc[S.NX:, :4] = np.eye(4) / mismatch.mean_motor_tau
        else:
            Bc[:S.NX, :4] = model.B @ mix
        Bc[:S.NX, 4:7] = E
        Bc[:S.NX, 7] = -model.B @ model.u_op
        self._Ac, self._Bc = Ac, Bc
        self._heading = heading
        self._steps = {}

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) about level hover at the heading of the last ``reset`` (0 before one): the continuous state
        matrix (n, n) of the plant's state (the 12-state, then the four rotor thrusts when the rotors lag, N) and
        its matrix (n, 4) of the rotor-thrust commands' deviation from hover, N."""
        return self._Ac, self._Bc[:, :4]

    def _transition(self, nsteps: int) -> tuple[np.ndarray, np.ndarray]:
        if nsteps not in self._steps:
            self._steps[nsteps] = zoh_matrices(self._Ac, self._Bc, nsteps * self.physics_dt)
        return self._steps[nsteps]

    def reset(self, x0: np.ndarray, thrusts: np.ndarray) -> None:
        self._linearize(float(x0[S.PSI]))
        self._xi[:S.NX] = x0
        if self._lag:
            self._xi[S.NX:] = thrusts
        self._v[:4] = thrusts  # in effect until the first advance (what an IMU reads at t = 0)
        self._v[4:7] = 0.0

    def set_wind(self, force_W: np.ndarray) -> None:
        self._v[4:7] = force_W

    def set_air(self, velocity_W: np.ndarray) -> None:
        """The linear plant has no aerodynamics: the air's velocity does not act on it."""

    def observe_air(self):
        return None

    def advance(self, thrusts: np.ndarray, nsteps: int) -> None:
        Ad, Bd = self._transition(nsteps)
        self._v[:4] = thrusts
        self._xi = Ad @ self._xi + Bd @ self._v

    read_state = read_state

    def imu(self) -> tuple[np.ndarray, np.ndarray]:
        """Body rates (rad/s) from the state's Euler rates, and the specific force (m/s^2, body frame) of the
        linear model's own acceleration now, under the commands in effect: R^T (a + g e3)."""
        x = self._xi[:S.NX]
        rates = S.euler_rates_to_body_rates(x[S.PHI], x[S.THETA], x[S.PHIDOT], x[S.THETADOT], x[S.PSIDOT])
        a = (self._Ac @ self._xi + self._Bc @ self._v)[S.VELOCITY]
        a[2] += self.params.gravity
        return np.array(rates, dtype=float), S.rotation_matrix(x[S.PHI], x[S.THETA], x[S.PSI]).T @ a

    def read_into(self, buffer: memoryview, offset: int) -> float:
        x = self._xi[:S.NX].tolist()
        STATE_STRUCT.pack_into(buffer, offset, *x)
        return math.cos(x[S.PHI]) * math.cos(x[S.THETA])


def make_plant(kind: str, model_path: Path, mismatch: Mismatch = Mismatch(), physics_dt: float | None = None,
               nominal: VehicleParams | None = None, integrator: str | None = None, imu: bool = False) -> Plant:
    """The plant of a kind ("mujoco", "nonlinear" or "linear") for a vehicle MJCF.

    The ODE plants take their nominal parameters from the same MJCF, so all three fly the same vehicle; a caller
    that has read them already passes them as ``nominal`` (and ``physics_dt``) to save compiling the model again.
    ``integrator`` is MuJoCo's ("euler", "implicitfast", "rk4"; None keeps the file's) and applies to the mujoco
    plant only. The linear plant has no aerodynamics (``mismatch.aero`` does not act on it; ``quadsim.sim.flight``
    warns) and its rotor lag is the thrust lag whichever ``motor_model``: a lag of time constant tau on rotor speed
    is, linearized about hover, a lag of the same tau on thrust. Rotors that spin up and down at different rates
    are not linear: the linear plant lags them with the mean of the two time constants (and says so). ``imu``
    gives the mujoco plant MuJoCo's own gyroscope and accelerometer (the others compute theirs, ``Plant.imu``).
    """
    if kind == "mujoco":
        return MujocoPlant(model_path, mismatch, physics_dt, nominal, integrator, imu)
    if nominal is None or physics_dt is None:
        nominal_model = build_world(model_path)
        nominal = nominal or VehicleParams.from_model(nominal_model)
        physics_dt = float(nominal_model.opt.timestep) if physics_dt is None else physics_dt
    dt = physics_dt
    if kind == "nonlinear":
        return NonlinearPlant(nominal, mismatch, dt)
    if kind == "linear":
        return LinearPlant(nominal, mismatch, dt)
    raise ValueError(f"unknown plant kind {kind!r} (expected one of {', '.join(PLANT_KINDS)})")
