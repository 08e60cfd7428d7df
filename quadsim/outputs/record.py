"""Rerun recordings of flights: the only module that imports rerun.

A recording is streamed while the vehicle flies: the static scene and the reference first, then the flight's
arrays in blocks (``log_block``, with ``send_columns``, a block of rows per entity per call), then the flown path
(``finish``). A flight stopped early therefore still leaves a file that loads. Entity paths (the documented
interface; ``{run}`` is empty for ``quadsim run`` and ``/runs/<controller>/<plant>`` in a comparison):

    /world/floor                          the ground (static box)
    /world/reference                      reference path (static line strip)
    {run}/world/quad                      body pose: Transform3D, translation and quaternion (xyzw)
    {run}/world/quad/hull|arms|rotors     the vehicle, drawn in its body frame (static)
    {run}/world/quad/thrust               one arrow per rotor along body z, 0.1 m per newton
    {run}/world/path                      flown path (line strip, written at the end)
    {run}/state/<group>                   the 12 states as four entities of three series each: position
                                          (x, y, z), velocity (xdot, ydot, zdot), attitude (phi, theta, psi),
                                          rate (phidot, thetadot, psidot); every sample
    /reference/position, /reference/attitude   the referenced axes of each (x, y, z; phi, theta, psi)
    {run}/estimate/<group>                the controller's state estimate, where it has one, grouped as the state
    {run}/control                         the wrench the controller asked for: T, tau_x, tau_y, tau_z; at updates
    {run}/rotor/thrust                    rotor thrust commands after the mixer: 1, 2, 3, 4; at updates
    {run}/rotor/delivered                 the commands the plant was given, with the scenario's rotor faults
                                          applied: 1, 2, 3, 4 (with [[faults]]; where they change)
    {run}/battery                         the battery's state of charge (0..1) and terminal voltage (V) (with
                                          [battery]; every sample)
    {run}/controller/solve_time_ms        controller update time, at each update
    {run}/controller/saturated            1 while the mixer clips (where it changes)
    {run}/controller/fallbacks            cumulative fallback count of the MPC (where it changes)
    {run}/wind/force                      world-frame wind force, three series (where it changes; absent if none)
    {run}/aero/air                        the air's velocity, world frame, m/s: x, y, z (with [aero]; where it
                                          changes)
    {run}/aero/airspeed                   the body's velocity relative to the air, body frame, m/s: x, y, z
                                          (with [aero]; every sample)
    {run}/aero/rotor/<1..4>               each rotor's aerodynamic force (rotor drag, inflow, translational lift,
                                          ground effect), body frame, N: x, y, z (with [aero]; every sample)
    {run}/rotor/speed                     rotor speeds, rad/s: 1, 2, 3, 4 (with [aero] or plant.motor_model =
                                          "speed"; every sample)
    {run}/sensors/<channel>/lost          1 at the time each lost reading of that channel was taken (with
                                          dropouts; at the end)
    {run}/sensors/imu/gyro, .../accel     the IMU's readings: body rates (rad/s) and specific force (m/s^2),
                                          body frame, x, y, z (with [sensors.imu]; every reading)
    {run}/outcome                         how the flight ended (text, at its end)

The body pose and the thrust arrows are logged at up to ``POSE_HZ`` (the eye needs no more), series that only
change at control updates at the updates, and step-like series where they change: grouping series into entities
and logging each at the rate it has keeps a recording small (each entity row carries its own time columns).

Timelines: ``sim_time`` (a duration, s) on everything, and ``step`` (the control-update index, a sequence) on the
series logged at control updates.

Every wait on rerun's file writer is bounded (``WRITER_TIMEOUT_S``): a writer that has died (a full disk) or is
blocked may never answer, and an unbounded flush hung a run for good. A writer that failed cannot be released
either: rerun's ``disconnect`` and its exit handler then wait for it forever (measured with rerun 0.41: a writer
blocked on a full pipe, and one failed with EPIPE), so after a failure the stream is left alone, and the command
line ends its process without the interpreter's exit handlers (``OutputError.unreleased_writer``).
"""

from __future__ import annotations

import math
import os
import time
import uuid
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

# rerun's file writer logs its own failures (a full disk) to stderr from Rust before raising; quadsim reports them
# itself in one line (quadsim.outputs.files), so those two loggers are silenced unless the user set RUST_LOG.
os.environ.setdefault("RUST_LOG", "warn,re_log_encoding=off,re_sdk=off")

import rerun as rr  # noqa: E402
import rerun.blueprint as rrb  # noqa: E402

from quadsim.interrupts import held
from quadsim.vehicle import state as S
from quadsim.vehicle.heading import follow
from quadsim.vehicle.params import VehicleParams

if TYPE_CHECKING:  # a Run is what these functions are given: the simulation layer sits below
    from quadsim.sim.run import Run

REFERENCE_GROUPS = (("position", ("x", "y", "z")), ("attitude", ("phi", "theta", "psi")))
"""The reference's entities: the referenced axes of each, in this order."""
STATE_GROUPS = (("position", S.POSITION), ("velocity", S.VELOCITY), ("attitude", S.ATTITUDE), ("rate", S.RATE))
"""The state's entities and the state indices each holds, in series order."""
POSE_HZ = 20.0
"""Most poses (and thrust arrows) per simulated second in a recording."""
ARROW_M_PER_N = 0.1
"""Length of a thrust arrow per newton of rotor thrust, m."""
PATH_POINTS = 2000
"""Most points drawn for a flown path (longer paths are thinned evenly)."""
PALETTE = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
           (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]


def run_prefix(run: Run | None, compare: bool) -> str:
    """Entity prefix of a run: empty for a single run, ``/runs/<controller>/<plant>`` in a comparison."""
    return f"/runs/{run.controller}/{run.plant}" if compare and run is not None else ""


def single_run_blueprint(referenced: Sequence[str]) -> rrb.Blueprint:
    """3-D view beside time series: position vs reference, attitude, rotor thrusts."""
    pos = ["/state/position", "/reference/position"]
    att = ["/state/attitude", "/reference/attitude"]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="vehicle"),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/", contents=pos, name="position vs reference"),
                rrb.TimeSeriesView(origin="/", contents=att, name="attitude"),
                rrb.TimeSeriesView(origin="/rotor/thrust", name="rotor thrusts"),
            ),
        ),
        collapse_panels=False,
    )


def compare_blueprint(referenced: Sequence[str]) -> rrb.Blueprint:
    """3-D view of every run beside a position and an attitude panel with every run and the reference overlaid."""
    panels = [rrb.TimeSeriesView(origin="/", name=group, contents=[f"/runs/**/state/{group}", f"/reference/{group}"])
              for group in ("position", "attitude")]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/", contents=["/world/**", "/runs/**/world/**"], name="all runs"),
            rrb.Vertical(*panels),
        ),
        collapse_panels=False,
    )


WRITER_TIMEOUT_S = 30.0
"""The longest a recording waits for rerun's file writer to take what was sent (s). A healthy writer takes
milliseconds for a block and about a second for the whole of a large comparison on a loaded machine."""


class WriterStuck(RuntimeError):
    """rerun's file writer did not take the recording within ``WRITER_TIMEOUT_S``: it is blocked or has died."""


class Recording:
    """A rerun recording streamed into one .rrd file.

    Args:
        path: the .rrd to write (callers write to a temporary name and rename it when done).
        name: recording name shown in the viewer.
        blueprint: the default layout stored in the file.
        details: also the estimate, the wrench asked for and the update times (a comparison leaves them out: it
            is for comparing flights, and each run's own recording has them).
    """

    def __init__(self, path: Path, name: str, blueprint: rrb.Blueprint, details: bool = True):
        with held():  # a stop inside rerun's constructor leaves a half-made stream whose finalizer prints a traceback
            self._rec = rr.RecordingStream("quadsim", recording_id=str(uuid.uuid4()))
        self._path = Path(path)
        self._rec.save(str(path), default_blueprint=blueprint)
        self._rec.send_recording_name(name)
        self._styled: set[str] = set()
        self._windy: set[str] = set()
        self._details = details
        self._colors: dict[str, tuple[int, int, int]] = {}

    def log_scene(self, vehicle: VehicleParams, floor_height: float, t: np.ndarray, x_ref: np.ndarray,
                  referenced: Sequence[str]) -> None:
        """The floor, the reference path and the referenced axes' reference series (all known before take-off).

        Args:
            t: (K,) s and x_ref: (K, 12) the reference state over the whole flight.
        """
        rec = self._rec
        reference = x_ref[:, S.POSITION]
        lo, hi = reference[:, :2].min(axis=0) - 1.0, reference[:, :2].max(axis=0) + 1.0
        centre, half = (lo + hi) / 2, np.maximum((hi - lo) / 2, 1.0)
        rec.log("/world/floor", rr.Boxes3D(centers=[[centre[0], centre[1], floor_height - 0.005]],
                                           half_sizes=[[half[0], half[1], 0.005]], colors=[(90, 100, 110)],
                                           fill_mode="solid"), static=True)
        rec.log("/world/reference", rr.LineStrips3D([_thin(reference)], colors=[(200, 200, 200)], radii=[0.005]),
                static=True)
        times = [rr.TimeColumn("sim_time", duration=t)]
        for group, axes in REFERENCE_GROUPS:
            mine = [a for a in axes if a in referenced]
            if not mine:
                continue
            rec.log(f"/reference/{group}", rr.SeriesLines(names=[f"{a} ref" for a in mine],
                                                          colors=[(160, 160, 160)] * len(mine)), static=True)
            values = x_ref[:, [S.AXIS_INDEX[a] for a in mine]]
            rec.send_columns(f"/reference/{group}", indexes=times,
                             columns=rr.Scalars.columns(scalars=values.reshape(-1)).partition([len(mine)] * len(t)))
        self._vehicle = vehicle

    def log_block(self, run: Run, start: int, prefix: str = "") -> None:
        """Rows ``start`` onwards of a (partial) run."""
        if start >= run.samples:
            return
        rec = self._rec
        self._style(run, prefix)
        every = max(1, round(1.0 / (run.control_rate_hz * run.sample_dt)))
        rows = np.arange(start, run.samples)
        self._send(f"{prefix}/world/quad", run, rows[(rows % self._pose_every(run) == 0) | (rows == rows[-1])],
                   every, self._pose)
        x = run.x[start:]
        psi = follow(x[:, S.PSI], run.x_ref[start:, S.PSI])  # a wrapped yaw follows its reference
        for group, index in STATE_GROUPS:
            values = x[:, index]
            if group == "attitude":
                values = values.copy()
                values[:, 2] = psi
            self._series(f"{prefix}/state/{group}", run.t[start:], None, values)
            if run.estimate is not None and self._details:
                values = run.estimate[start:, index]
                if group == "attitude":
                    values = values.copy()
                    values[:, 2] = follow(values[:, 2], run.x_ref[start:, S.PSI])
                self._series(f"{prefix}/estimate/{group}", run.t[start:], None, values)
        updates = np.flatnonzero((run.update_rows >= start) & (run.update_rows < run.samples))
        if updates.size:
            at = run.update_rows[updates]
            self._series(f"{prefix}/rotor/thrust", run.t[at], updates, run.thrust[at])
            if self._details:
                self._series(f"{prefix}/control", run.t[at], updates, run.u[at])
                self._series(f"{prefix}/controller/solve_time_ms", run.t[at], updates,
                             run.solve_time_s[updates] * 1e3)
            counts = (("saturated", run.saturated.astype(float)), ("fallbacks", run.fallbacks.astype(float)))
            for name, values in counts:
                keep = _changes(values, updates)
                self._series(f"{prefix}/controller/{name}", run.t[run.update_rows[keep]], keep, values[keep])
        if np.any(run.wind[:run.samples]):
            if prefix not in self._windy:  # the first wind of this run: its style, and every row since take-off
                self._windy.add(prefix)
                rec.log(f"{prefix}/wind/force", rr.SeriesLines(names=["wind x", "wind y", "wind z"]), static=True)
                rows = np.arange(run.samples)
            keep = _changes(run.wind, rows)
            self._series(f"{prefix}/wind/force", run.t[keep], None, run.wind[keep])
        if run.battery is not None:
            self._series(f"{prefix}/battery", run.t[start:run.samples], None, run.battery[start:run.samples, :2])
        if run.delivered is not None:  # step-like, changing at updates and where a fault starts
            keep = _changes(run.delivered, np.arange(start, run.samples))
            self._series(f"{prefix}/rotor/delivered", run.t[keep], None, run.delivered[keep])
        self._log_airframe(run, prefix, start)
        if run.imu is not None:
            t, readings = run.imu
            first = int(np.searchsorted(t, start * run.sample_dt - 1e-9))
            if first < len(t):
                self._series(f"{prefix}/sensors/imu/gyro", t[first:], None, readings[first:, :3])
                self._series(f"{prefix}/sensors/imu/accel", t[first:], None, readings[first:, 3:])
        self._flush()

    def _flush(self) -> None:
        """Wait for rerun's writer to take everything sent so far, at most ``WRITER_TIMEOUT_S``.

        Raises:
            WriterStuck: it did not within that time; RuntimeError: it failed.
        """
        start = time.monotonic()
        try:
            self._rec.flush(timeout_sec=WRITER_TIMEOUT_S)
        except RuntimeError as exc:
            if time.monotonic() - start >= WRITER_TIMEOUT_S:
                raise WriterStuck(f"rerun's file writer did not finish within {WRITER_TIMEOUT_S:g} s") from None
            raise RuntimeError(f"rerun's file writer failed: {exc}") from None

    def _log_airframe(self, run: Run, prefix: str, start: int) -> None:
        """Rotor speeds, airspeed and the rotors' aerodynamic forces of the rows from ``start`` (where the plant
        has them)."""
        t = run.t[start:]
        if run.rotor_speed is not None:
            self._series(f"{prefix}/rotor/speed", t, None, run.rotor_speed[start:])
        if run.airspeed is not None and run.rotor_aero is not None:  # the two come together
            self._series(f"{prefix}/aero/airspeed", t, None, run.airspeed[start:])
            for i in range(4):
                self._series(f"{prefix}/aero/rotor/{i + 1}", t, None, run.rotor_aero[start:, i])
        if run.air is not None:
            rows = np.arange(start, run.samples)
            keep = _changes(run.air, rows)
            self._series(f"{prefix}/aero/air", run.t[keep], None, run.air[keep])

    def _series(self, path: str, t: np.ndarray, step: np.ndarray | None, values: np.ndarray) -> None:
        """Scalar series at times t (s) and, for per-update series, steps: one series, or one per column of a 2-D
        ``values``."""
        values = np.asarray(values, dtype=float)
        times = [rr.TimeColumn("sim_time", duration=t)]
        if step is not None:
            times.append(rr.TimeColumn("step", sequence=step))
        column = rr.Scalars.columns(scalars=values.reshape(-1))
        if values.ndim == 2:
            column = column.partition([values.shape[1]] * values.shape[0])
        self._rec.send_columns(path, indexes=times, columns=column)

    def _pose_every(self, run: Run) -> int:
        return max(1, math.ceil(1.0 / (POSE_HZ * run.sample_dt)))

    def _send(self, path: str, run: Run, rows: np.ndarray, every: int, columns) -> None:
        times = [rr.TimeColumn("sim_time", duration=run.t[rows])]
        for entity, cols in columns(path, run, rows):
            self._rec.send_columns(entity, indexes=times, columns=cols)

    def _pose(self, path: str, run: Run, rows: np.ndarray):
        """The body pose and the thrust arrows at ``rows``."""
        x = run.x[rows]
        n = len(rows)
        yield path, rr.Transform3D.columns(translation=x[:, S.POSITION],
                                           quaternion=_xyzw(S.euler_to_quat(x[:, S.PHI], x[:, S.THETA], x[:, S.PSI])))
        vectors = np.zeros((n * 4, 3))
        vectors[:, 2] = run.thrust[rows].reshape(-1) * ARROW_M_PER_N
        yield f"{path}/thrust", rr.Arrows3D.columns(vectors=vectors).partition([4] * n)  # origins: static

    def finish(self, run: Run, prefix: str = "") -> None:
        """The flown path and the run's outcome, once the flight has ended."""
        if run.samples:
            self._rec.log(f"{prefix}/world/path", rr.LineStrips3D([_thin(run.x[:, S.POSITION])],
                                                                  colors=[self._color(prefix)], radii=[0.006]),
                          static=True)
        for channel, taken in run.lost_readings.items():
            if taken.size:
                self._series(f"{prefix}/sensors/{channel}/lost", taken, None, np.ones(taken.size))
        self._rec.log(f"{prefix}/outcome", rr.TextDocument(f"{run.label}: {run.status}"
                                                           + (f" ({run.reason})" if run.reason else "")), static=True)
        self._flush()

    def close(self) -> None:
        """Write the file's footer, stop the stream, and check that the file is whole.

        Only for a recording whose writer has not failed: after a failure, ``disconnect`` may wait forever.

        Raises:
            WriterStuck, RuntimeError: rerun's file writer did not finish, or failed (``_flush``), or the file has
                no footer: its writer thread failed silently (it does, on a full disk, when the last bytes cannot
                be written).
        """
        self._flush()
        self._rec.disconnect()
        import rerun.chunk as rc

        with warnings.catch_warnings():
            warnings.simplefilter("error")  # "RRD file has no footer": a file cut short
            try:
                rc.RrdReader(str(self._path))
            except (RuntimeError, ValueError, Warning) as exc:
                raise RuntimeError(f"the recording is incomplete: {exc}") from None

    def _rotor_positions(self) -> np.ndarray:
        """(4, 3) rotor thrust points in the body frame, m, as the MJCF places them."""
        return np.array(self._vehicle.rotor_positions)

    def _color(self, prefix: str) -> tuple[int, int, int]:
        if prefix not in self._colors:
            self._colors[prefix] = PALETTE[len(self._colors) % len(PALETTE)]
        return self._colors[prefix]

    def _style(self, run: Run, prefix: str) -> None:
        """Static parts of a run's entities: the vehicle's shape and the series' names and colours."""
        if prefix in self._styled:
            return
        self._styled.add(prefix)
        rec, d, r = self._rec, self._vehicle.arm, self._vehicle.rotor_radius
        color = self._color(prefix)
        rec.log(f"{prefix}/world/quad/hull", rr.Boxes3D(half_sizes=[[0.3 * d, 0.3 * d, 0.12 * d]],
                                                         colors=[(40, 40, 46)], fill_mode="solid"), static=True)
        arms = [[[-d, 0, 0.01], [d, 0, 0.01]], [[0, -d, 0.01], [0, d, 0.01]]]
        rec.log(f"{prefix}/world/quad/arms", rr.LineStrips3D(arms, radii=[0.008], colors=[(90, 90, 100)]), static=True)
        rec.log(f"{prefix}/world/quad/rotors", rr.Cylinders3D(
            lengths=[0.004] * 4, radii=[r] * 4, centers=self._rotor_positions(),
            colors=[(60, 130, 230, 110), (60, 200, 100, 110), (230, 60, 50, 110), (60, 200, 100, 110)]), static=True)
        rec.log(f"{prefix}/world/quad/thrust", rr.Arrows3D.from_fields(
            origins=self._rotor_positions(), colors=[(250, 200, 40)], radii=[0.004]), static=True)
        label = f"{run.controller} on {run.plant} " if prefix else ""
        for group, index in STATE_GROUPS:
            names = [f"{label}{S.STATE_NAMES[i]}" for i in index]
            colors = [color] * len(index) if prefix else None  # in a comparison a run has one colour
            rec.log(f"{prefix}/state/{group}", rr.SeriesLines(names=names, colors=colors), static=True)
            if run.estimate is not None and self._details:
                rec.log(f"{prefix}/estimate/{group}", rr.SeriesLines(names=[f"{n} estimate" for n in names]),
                        static=True)
        rec.log(f"{prefix}/control", rr.SeriesLines(names=[f"{label}{n}" for n in S.INPUT_NAMES]), static=True)
        rec.log(f"{prefix}/rotor/thrust", rr.SeriesLines(names=[f"{label}rotor {i}" for i in range(1, 5)]),
                static=True)
        if run.battery is not None:
            rec.log(f"{prefix}/battery", rr.SeriesLines(names=[f"{label}state of charge", f"{label}voltage [V]"]),
                    static=True)
        if run.delivered is not None:
            rec.log(f"{prefix}/rotor/delivered",
                    rr.SeriesLines(names=[f"{label}rotor {i} delivered" for i in range(1, 5)]), static=True)
        if run.rotor_speed is not None:
            rec.log(f"{prefix}/rotor/speed", rr.SeriesLines(names=[f"{label}rotor {i} speed" for i in range(1, 5)]),
                    static=True)
        if run.airspeed is not None:
            rec.log(f"{prefix}/aero/airspeed", rr.SeriesLines(names=[f"{label}airspeed {c}" for c in "xyz"]),
                    static=True)
            rec.log(f"{prefix}/aero/air", rr.SeriesLines(names=[f"{label}air {c}" for c in "xyz"]), static=True)
            for i in range(1, 5):
                rec.log(f"{prefix}/aero/rotor/{i}", rr.SeriesLines(names=[f"{label}rotor {i} F{c}" for c in "xyz"]),
                        static=True)


def _xyzw(wxyz) -> np.ndarray:
    """(K, 4) quaternions in rerun's (x, y, z, w) order from MuJoCo's and ours (w, x, y, z)."""
    w, x, y, z = wxyz
    return np.column_stack([x, y, z, w])


def _changes(values: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The rows of ``rows`` where ``values`` (indexed by row) differs from the row before, with the row before each
    change (so a line drawn through them keeps its steps) and the first and last rows."""
    if not rows.size:
        return rows
    previous = np.maximum(rows - 1, 0)
    changed = np.any((values[rows] != values[previous]).reshape(len(rows), -1), axis=1)
    keep = set(rows[changed].tolist()) | set(previous[changed].tolist()) | {int(rows[0]), int(rows[-1])}
    return np.array(sorted(k for k in keep if k >= rows[0]), dtype=int)


def _thin(points: np.ndarray) -> np.ndarray:
    if len(points) <= PATH_POINTS:
        return points
    return points[np.linspace(0, len(points) - 1, PATH_POINTS).astype(int)]
