"""The result of one flight: arrays of what happened, how it ended, and what it cost.

Metrics, recordings and plots are all functions of a ``Run``. Arrays are samples-first: row k is the sample at
``t[k] = k * sample_dt`` (the state at that instant, and the command held from then until the next sample).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from quadsim.sim.status import Status
from quadsim.vehicle.params import VehicleParams


@dataclass(frozen=True, eq=False)
class Run:
    """One flight.

    Attributes:
        scenario, controller, plant: names; seed: the scenario's seed.
        duration_s: the requested flight time, s (a run that ended early has fewer samples).
        physics_dt: s; control_rate_hz: Hz; sample_dt: s between rows.
        t: (K,) s.
        x: (K, 12) true state (thesis order).
        x_ref: (K, 12) reference state; referenced: the axes the scenario names; free: unregulated state indices.
        y: (K, 12) what the controller was last handed: its estimator's estimate (``quadsim.estimators``; by
            default the measurement, noise included).
        estimate: (K, 12) the controller's state estimate, or None.
        u: (K, 4) wrench the controller asked for [T, tau_x, tau_y, tau_z] (N, N m).
        thrust: (K, 4) rotor thrust commands after the mixer (N).
        wind: (K, 3) world-frame wind force (N).
        update_rows: (M,) row index of each control update (every one below the run's sample count).
        saturated: (M,) whether the mixer clipped at each control update.
        solve_time_s: (M,) wall time of each controller update, s.
        fallbacks: (M,) the controller's cumulative count of fallback commands after each update (zeros for
            controllers without fallbacks; the MPC has them).
        vehicle: the nominal vehicle (thrust limits, rotor size and air density for the momentum-theory power).
        vehicle_name: the vehicle's name: a shipped one's (``"crazyflie"``) or its file's stem.
        floor_height: world z of the ground plane, m (drawn for every plant; only MuJoCo collides with it).
        status, reason: how the flight ended.
        wall_time_s: wall time of the loop itself.
        controller_stats: counters reported by the controller (e.g. mpc_fallbacks).
        air: (K, 3) the air's velocity, world frame, m/s; airspeed: (K, 3) the body's velocity relative to the
            air, body frame, m/s; rotor_speed: (K, 4) rad/s; rotor_aero: (K, 4, 3) each rotor's aerodynamic
            force, body frame, N. Each is None for a flight without them (``air`` and ``airspeed`` need
            ``[aero]``, ``rotor_speed`` a plant that steps its rotors: aerodynamics or rotor-speed motors);
            plant values are those at the start of the sample's last physics step.
        files: the files this Run was written to by ``quadsim.fly(out=...)`` (none otherwise).
        delivered: (K, 4) the rotor commands the plant was given (N): ``thrust`` with the scenario's rotor faults
            applied and the battery's thrust ceiling (``quadsim.sim.supply``); None for a flight with neither.
        battery: (K, 3) the battery's state of charge (0..1), terminal voltage (V) and electrical power (W) over
            each sample; None without a ``[battery]``.
        warnings: what was said before take-off of a setting legal but physically doubtful (``FlightWarning``).
        lost_readings: s, when each sensor reading lost on its way was taken (``dropouts``,
            ``dropout_probability``), per channel that loses readings.
        imu: with ``[sensors.imu]``, (times taken in s, (N, 6) readings): the gyroscope's body rates (rad/s) and
            the accelerometer's specific force (m/s^2), body frame (x forward, y left, z up), errors included;
            None without an IMU.
    """

    scenario: str
    controller: str
    plant: str
    seed: int
    duration_s: float
    physics_dt: float
    control_rate_hz: float
    sample_dt: float
    t: np.ndarray
    x: np.ndarray
    x_ref: np.ndarray
    referenced: tuple[str, ...]
    free: np.ndarray
    y: np.ndarray
    estimate: np.ndarray | None
    u: np.ndarray
    thrust: np.ndarray
    wind: np.ndarray
    update_rows: np.ndarray
    saturated: np.ndarray
    solve_time_s: np.ndarray
    fallbacks: np.ndarray
    vehicle: VehicleParams
    floor_height: float
    status: Status
    reason: str
    wall_time_s: float
    controller_stats: dict[str, float] = field(default_factory=dict)
    air: np.ndarray | None = None
    airspeed: np.ndarray | None = None
    rotor_speed: np.ndarray | None = None
    rotor_aero: np.ndarray | None = None
    files: tuple[Path, ...] = ()
    vehicle_name: str = "hummingbird"
    delivered: np.ndarray | None = None
    battery: np.ndarray | None = None
    warnings: tuple[str, ...] = ()
    lost_readings: dict[str, np.ndarray] = field(default_factory=dict)
    imu: tuple[np.ndarray, np.ndarray] | None = None

    def with_files(self, files: Sequence[Path]) -> Run:
        """This Run with the files it was written to (``quadsim.fly(out=...)``); its metrics, once computed, are
        carried over (the same flight)."""
        run = dataclasses.replace(self, files=tuple(files))
        if "metrics" in vars(self):
            vars(run)["metrics"] = vars(self)["metrics"]  # functools.cached_property's own slot
        return run

    @property
    def samples(self) -> int:
        return len(self.t)

    @property
    def flown_s(self) -> float:
        """Simulated time actually flown, s."""
        return self.samples * self.sample_dt

    @property
    def thrust_limits(self) -> tuple[float, float]:
        """(min, max) rotor thrust, N."""
        return self.vehicle.thrust_min, self.vehicle.thrust_max

    @property
    def label(self) -> str:
        """``controller on plant``."""
        return f"{self.controller} on {self.plant}"

    @functools.cached_property
    def metrics(self) -> dict[str, Any]:
        """The metrics.json document of this run (``quadsim.outputs.metrics.metrics``), computed once."""
        from quadsim.outputs.metrics import metrics  # outputs sit above the simulation: imported when asked for

        return metrics(self)

    def write(self, out_dir: str | Path, recording: bool = True) -> list[Path]:
        """Write metrics.json, tracking.png and (with ``recording``) recording.rrd into ``out_dir``; returns them."""
        from quadsim.outputs.files import write_run

        return write_run(self, Path(out_dir), recording)[1]
