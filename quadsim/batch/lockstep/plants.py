"""Plants of many flights stepped together, behind one interface (``BatchPlant``).

Each flight keeps its own plant object (``quadsim.sim.plant``), built and reset as if it flew alone; the batch
takes over their states and steps them together: ``MujocoBatch`` on ``mujoco.batch.Batch`` (each simulation on its
flight's own compiled model, mismatch included, bit-identical to ``mj_step`` on it at any thread count),
``NonlinearBatch`` as the ODE's Runge-Kutta step over arrays, and ``LinearBatch`` as stacked transition matrices.
States are the thesis 12-state, rows in the batch's order.
"""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np

from quadsim.errors import PlantFault
from quadsim.sim.plant import LinearPlant, MujocoPlant, NonlinearPlant, Plant
from quadsim.vehicle import state as S
from quadsim.vehicle.dynamics import RigidBodyBatch


class BatchPlant(Protocol):
    """What the batched loop needs from the plants of its flights."""

    def read(self, out: np.ndarray) -> np.ndarray:
        """Write every flight's thesis 12-state into ``out`` (B, 12); return cos(tilt) per flight (B,), as
        ``Plant.read_state``."""

    def set_wind(self, rows: np.ndarray, force_W: np.ndarray) -> None:
        """The world-frame force on the centre of mass (N), (len(rows), 3), of the flights ``rows`` from now on."""

    def advance(self, rows: np.ndarray, thrusts: np.ndarray, nsteps: int) -> dict[int, PlantFault]:
        """Hold the rotor thrust commands (len(rows), 4) of the flights ``rows`` for nsteps physics steps; return the
        faults of those that cannot go on, by row."""


def batch_key(plant: Plant) -> tuple | None:
    """What flights must share to be stepped together (their plants' kind, physics step and the layout of their
    state; the ODE's rotor lag or none, and mixer), or None for a plant no batch steps: one that steps its own
    rotors and air (``quadsim.sim.airframe``)."""
    if isinstance(plant, MujocoPlant) and plant._airframe is None:
        m = plant.model
        return ("mujoco", m.nq, m.nv, m.na, m.nu, m.nbody, m.ngeom, m.nsensordata, m.opt.timestep,
                plant._qadr, plant._vadr, plant._body)
    if isinstance(plant, LinearPlant):
        return ("linear", len(plant._xi), plant.physics_dt)
    if isinstance(plant, NonlinearPlant) and plant._airframe is None:
        return ("nonlinear", plant.mismatch.motor_tau > 0.0, plant.physics_dt, plant.mixer)
    return None


def make_batch_plant(plants: list[Plant], threads: int) -> BatchPlant:
    """The batch of plants that share a ``batch_key``, each already reset to its flight's start."""
    if isinstance(plants[0], MujocoPlant):
        return MujocoBatch([p for p in plants if isinstance(p, MujocoPlant)], threads)
    if isinstance(plants[0], NonlinearPlant):
        return NonlinearBatch([p for p in plants if isinstance(p, NonlinearPlant)])
    return LinearBatch([p for p in plants if isinstance(p, LinearPlant)])


def thesis_states(qpos: np.ndarray, qvel: np.ndarray, out: np.ndarray) -> np.ndarray:
    """The thesis 12-states (B, 12) of free joints' positions [x, y, z, qw, qx, qy, qz] (B, 7) and velocities
    [world linear (m/s), body angular (rad/s)] (B, 6) into ``out``; returns cos(tilt) (B,). The operations of
    ``MujocoPlant.read_into``, elementwise (``quadsim.vehicle.state``: quat_to_euler, body_rates_to_euler_rates)."""
    qw, qx, qy, qz = qpos[:, 3], qpos[:, 4], qpos[:, 5], qpos[:, 6]
    p, q, r = qvel[:, 3], qvel[:, 4], qvel[:, 5]
    out[:, S.X], out[:, S.Y], out[:, S.Z] = qpos[:, 0], qpos[:, 1], qpos[:, 2]
    out[:, S.XDOT], out[:, S.YDOT], out[:, S.ZDOT] = qvel[:, 0], qvel[:, 1], qvel[:, 2]
    up = 1.0 - 2.0 * (qx * qx + qy * qy)
    with np.errstate(invalid="ignore", divide="ignore"):  # a flight whose state is no longer finite ends on it
        phi = np.arctan2(2.0 * (qw * qx + qy * qz), up)
        theta = np.arcsin(np.clip(2.0 * (qw * qy - qz * qx), -1.0, 1.0))
        psi = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        _euler(phi, theta, psi, p, q, r, out)
    return up


def _euler(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray, p: np.ndarray, q: np.ndarray, r: np.ndarray,
           out: np.ndarray) -> None:
    """The attitude (rad) and its Euler rates from body rates p, q, r (rad/s) into the thesis states ``out``
    (B, 12): ``quadsim.vehicle.state.body_rates_to_euler_rates`` elementwise."""
    sphi, cphi, ctheta = np.sin(phi), np.cos(phi), np.cos(theta)
    ttheta = np.sin(theta) / ctheta
    out[:, S.PHIDOT] = p + sphi * ttheta * q + cphi * ttheta * r
    out[:, S.THETADOT] = cphi * q - sphi * r
    out[:, S.PSIDOT] = (sphi * q + cphi * r) / ctheta
    out[:, S.PHI], out[:, S.THETA], out[:, S.PSI] = phi, theta, psi


class MujocoBatch:
    """The MuJoCo plants of a batch of flights on one ``mujoco.batch.Batch`` (persistent: one MjData each).

    A step's checks are the plant's own (``MujocoPlant._check_step``: MuJoCo's instability warnings, contacts),
    run on the flight's plant with the simulation's data copied into it, for the few flights whose step touched
    something or was unstable. An unstable step is told by the simulation's clock: MuJoCo answers its warning by
    resetting the data (time 0) and stepping on, so that the simulation's time falls behind the others' (the batch
    does not expose the warning counters themselves: measured, they stay 0).

    Args:
        plants: reset to their flights' starts, sharing a ``batch_key``.
        threads: native threads that step the batch (1: the caller's alone).
    """

    def __init__(self, plants: list[MujocoPlant], threads: int):
        from mujoco.batch import Batch

        self.plants = plants
        first = plants[0]
        self.batch = Batch(first.model, len(plants), nthread=max(1, threads), persistent=True)
        self.batch.set_models([p.model for p in plants])
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        for i, p in enumerate(plants):
            mujoco.mj_getState(p.model, p.data, self.batch.state[i], spec)
        q, v, body = first._qadr, first._vadr, first._body
        self._qpos = self.batch.bind("qpos")[:, q:q + 7]
        self._qvel = self.batch.bind("qvel")[:, v:v + 6]
        self._ctrl = self.batch.bind("ctrl")
        self._force = self.batch.bind("xfrc_applied")[:, body]
        self._ncon = self.batch.bind("ncon").reshape(-1)
        self._time = self.batch.bind("time")
        self._clock = float(first.data.time)  # every simulation's time, added up as MuJoCo adds it
        self._timestep = float(first.model.opt.timestep)

    def read(self, out: np.ndarray) -> np.ndarray:
        return thesis_states(self._qpos, self._qvel, out)

    def set_wind(self, rows: np.ndarray, force_W: np.ndarray) -> None:
        self._force[rows, :3] = force_W

    def advance(self, rows: np.ndarray, thrusts: np.ndarray, nsteps: int) -> dict[int, PlantFault]:
        self._ctrl[rows, :4] = thrusts
        zdot = self._qvel[rows, 2].tolist()  # the descent speeds before any touchdown in this step
        self.batch.step(rows if len(rows) < len(self.plants) else None, nstep=nsteps)
        for _ in range(nsteps):
            self._clock += self._timestep
        warned = (self._time[rows] != self._clock) | (self._ncon[rows] != 0)
        faults: dict[int, PlantFault] = {}
        for w in np.flatnonzero(warned).tolist():
            i = int(rows[w])
            plant = self.plants[i]
            self.batch.get_data(i, plant.data)
            plant._zdot = zdot[w]
            try:
                plant._check_step()
            except PlantFault as fault:
                faults[i] = fault
        return faults


class LinearBatch:
    """The linear plants of a batch of flights: their exact transitions over a sample, stacked (``LinearPlant``)."""

    def __init__(self, plants: list[LinearPlant]):
        self.plants = plants
        self.xi = np.stack([p._xi for p in plants])  # (B, n)
        self.v = np.stack([p._v for p in plants])  # (B, 8): thrust commands, wind force, 1
        self._steps: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def read(self, out: np.ndarray) -> np.ndarray:
        out[:] = self.xi[:, :S.NX]
        return np.cos(out[:, S.PHI]) * np.cos(out[:, S.THETA])

    def set_wind(self, rows: np.ndarray, force_W: np.ndarray) -> None:
        self.v[rows, 4:7] = force_W

    def advance(self, rows: np.ndarray, thrusts: np.ndarray, nsteps: int) -> dict[int, PlantFault]:
        if nsteps not in self._steps:
            pairs = [p._transition(nsteps) for p in self.plants]
            self._steps[nsteps] = (np.stack([a for a, _ in pairs]), np.stack([b for _, b in pairs]))
        Ad, Bd = self._steps[nsteps]
        self.v[rows, :4] = thrusts
        self.xi[rows] = (np.einsum("bij,bj->bi", Ad[rows], self.xi[rows])
                         + np.einsum("bij,bj->bi", Bd[rows], self.v[rows]))
        return {}


class NonlinearBatch:
    """The nonlinear plants of a batch of flights: ``NonlinearPlant.advance``'s Runge-Kutta steps with every
    vehicle's state entry an array over the batch (``quadsim.vehicle.dynamics.RigidBodyBatch``), the rotor lag, if
    any, solved in closed form as there. Every flight is stepped (those that have ended too, whose states are no
    longer read); the states of those not in ``rows`` are put back."""

    def __init__(self, plants: list[NonlinearPlant]):
        self.ode = RigidBodyBatch([p.params for p in plants])
        self.s = np.array([list(p._s) for p in plants], dtype=float).T  # (12, B): rigid states
        self.f = np.array([list(p._f) for p in plants], dtype=float).T  # (4, B): rotor thrusts in effect
        self.command = self.f.copy()
        self.wind = np.zeros((3, len(plants)))
        self.scale = np.array([p._scale for p in plants])
        self.lags = plants[0].mismatch.motor_tau > 0.0
        self.half = np.array([p._lag_half for p in plants])
        self.full = np.array([p._lag_full for p in plants])
        self.wrench_of = plants[0]._wrench_of
        self.h = plants[0].physics_dt

    def read(self, out: np.ndarray) -> np.ndarray:
        x, y, z, vx, vy, vz, phi, theta, psi, p, q, r = self.s
        out[:, S.X], out[:, S.Y], out[:, S.Z] = x, y, z
        out[:, S.XDOT], out[:, S.YDOT], out[:, S.ZDOT] = vx, vy, vz
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            _euler(phi, theta, psi, p, q, r, out)
            return np.cos(phi) * np.cos(theta)

    def set_wind(self, rows: np.ndarray, force_W: np.ndarray) -> None:
        self.wind[:, rows] = force_W.T

    def advance(self, rows: np.ndarray, thrusts: np.ndarray, nsteps: int) -> dict[int, PlantFault]:
        self.command[:, rows] = thrusts.T
        cmd, k, h, step, wrench_of = self.command, self.scale, self.h, self.ode.rk4_step, self.wrench_of
        s, f, wind = tuple(self.s), self.f, tuple(self.wind)
        with np.errstate(invalid="ignore", over="ignore"):  # an ended flight's state may have left the finite
            if self.lags:
                for _ in range(nsteps):
                    fh = cmd + (f - cmd) * self.half
                    f1 = cmd + (f - cmd) * self.full
                    s = step(s, wrench_of(*(k * f)), wrench_of(*(k * fh)), wrench_of(*(k * f1)), wind, h)
                    f = f1
            else:
                w = wrench_of(*(k * cmd))
                for _ in range(nsteps):
                    s = step(s, w, w, w, wind, h)
                f = cmd.copy()
        new = np.array(s)
        self.s[:, rows], self.f[:, rows] = new[:, rows], f[:, rows]
        return {}
