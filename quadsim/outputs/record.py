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
    {run}/state/<name>                    the 12 states (x, xdot, ..., psidot)
    /reference/<axis>                     the referenced axes
    {run}/estimate/<name>                 the controller's state estimate, where it has one
    {run}/control/<T|tau_x|tau_y|tau_z>   the wrench the controller asked for
    {run}/rotor/thrust/<1..4>             rotor thrust commands after the mixer
    {run}/controller/solve_time_ms        controller update time, at each update
    {run}/controller/saturated            1 where the mixer had to clip, at each update
    {run}/controller/fallbacks            cumulative fallback count (MPC), at each update
    {run}/wind/force                      world-frame wind force, three series

Timelines: ``sim_time`` (a duration, s) and ``step`` (the control-update index in effect, a sequence).
"""

from __future__ import annotations

import uuid
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from quadsim.sim.run import Run
from quadsim.vehicle import state as S
from quadsim.vehicle.heading import follow
from quadsim.vehicle.params import VehicleParams

ARROW_M_PER_N = 0.1
"""Length of a thrust arrow per newton of rotor thrust, m."""
PATH_POINTS = 20000
"""Most points drawn for a flown path (longer paths are thinned evenly)."""
PALETTE = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
           (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]


def run_prefix(run: Run | None, compare: bool) -> str:
    """Entity prefix of a run: empty for a single run, ``/runs/<controller>/<plant>`` in a comparison."""
    return f"/runs/{run.controller}/{run.plant}" if compare and run is not None else ""


def single_run_blueprint(referenced: Sequence[str]) -> rrb.Blueprint:
    """3-D view beside time series: position vs reference, attitude, rotor thrusts."""
    pos = [f"/state/{a}" for a in ("x", "y", "z")] + [f"/reference/{a}" for a in ("x", "y", "z") if a in referenced]
    att = [f"/state/{a}" for a in ("phi", "theta", "psi")] + [f"/reference/{a}" for a in ("phi", "theta", "psi")
                                                             if a in referenced]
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
    """3-D view of every run beside one panel per referenced axis with every run overlaid."""
    panels = [rrb.TimeSeriesView(origin="/", contents=[f"/runs/**/state/{a}", f"/reference/{a}"], name=a)
              for a in referenced]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/", contents=["/world/**", "/runs/**/world/**"], name="all runs"),
            rrb.Vertical(*panels),
        ),
        collapse_panels=False,
    )


class Recording:
    """A rerun recording streamed into one .rrd file.

    Args:
        path: the .rrd to write (callers write to a temporary name and rename it when done).
        name: recording name shown in the viewer.
        blueprint: the default layout stored in the file.
    """

    def __init__(self, path: Path, name: str, blueprint: rrb.Blueprint):
        self._rec = rr.RecordingStream("quadsim", recording_id=str(uuid.uuid4()))
        self._rec.save(str(path), default_blueprint=blueprint)
        self._rec.send_recording_name(name)
        self._styled: set[str] = set()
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
        for axis in referenced:
            path = f"/reference/{axis}"
            rec.log(path, rr.SeriesLines(names=[f"{axis} ref"], colors=[(160, 160, 160)]), static=True)
            rec.send_columns(path, indexes=times, columns=rr.Scalars.columns(scalars=x_ref[:, S.AXIS_INDEX[axis]]))
        self._vehicle = vehicle

    def log_block(self, run: Run, start: int, prefix: str = "") -> None:
        """Rows ``start`` onwards of a (partial) run."""
        if start >= run.samples:
            return
        rec = self._rec
        self._style(run, prefix)
        rows = slice(start, run.samples)
        t = run.t[rows]
        n = len(t)
        every = max(1, round(1.0 / (run.control_rate_hz * run.sample_dt)))
        step = np.arange(start, run.samples) // every
        times = [rr.TimeColumn("sim_time", duration=t), rr.TimeColumn("step", sequence=step)]
        x = run.x[rows]
        rec.send_columns(f"{prefix}/world/quad", indexes=times, columns=rr.Transform3D.columns(
            translation=x[:, S.POSITION],
            quaternion=_xyzw(S.euler_to_quat(x[:, S.PHI], x[:, S.THETA], x[:, S.PSI]))))
        origins = np.tile(self._rotor_positions(), (n, 1))
        vectors = np.zeros((n * 4, 3))
        vectors[:, 2] = run.thrust[rows].reshape(-1) * ARROW_M_PER_N
        rec.send_columns(f"{prefix}/world/quad/thrust", indexes=times,
                         columns=rr.Arrows3D.columns(vectors=vectors, origins=origins).partition([4] * n))
        psi_ref = run.x_ref[rows, S.PSI]
        for i, name in enumerate(S.STATE_NAMES):
            value = follow(x[:, i], psi_ref) if i == S.PSI else x[:, i]  # a wrapped yaw follows its reference
            rec.send_columns(f"{prefix}/state/{name}", indexes=times, columns=rr.Scalars.columns(scalars=value))
            if run.estimate is not None:
                value = run.estimate[rows, i]
                value = follow(value, psi_ref) if i == S.PSI else value
                rec.send_columns(f"{prefix}/estimate/{name}", indexes=times, columns=rr.Scalars.columns(scalars=value))
        for i, name in enumerate(S.INPUT_NAMES):
            rec.send_columns(f"{prefix}/control/{name}", indexes=times,
                             columns=rr.Scalars.columns(scalars=run.u[rows, i]))
        for i in range(4):
            rec.send_columns(f"{prefix}/rotor/thrust/{i + 1}", indexes=times,
                             columns=rr.Scalars.columns(scalars=run.thrust[rows, i]))
        rec.send_columns(f"{prefix}/wind/force", indexes=times,
                         columns=rr.Scalars.columns(scalars=run.wind[rows].reshape(-1)).partition([3] * n))
        updates = np.flatnonzero((run.update_rows >= start) & (run.update_rows < run.samples))
        if updates.size:
            at = run.update_rows[updates]
            utimes = [rr.TimeColumn("sim_time", duration=run.t[at]), rr.TimeColumn("step", sequence=updates)]
            for name, values in (("solve_time_ms", run.solve_time_s[updates] * 1e3),
                                 ("saturated", run.saturated[updates].astype(float)),
                                 ("fallbacks", run.fallbacks[updates].astype(float))):
                rec.send_columns(f"{prefix}/controller/{name}", indexes=utimes,
                                 columns=rr.Scalars.columns(scalars=values))
        rec.flush()

    def finish(self, run: Run, prefix: str = "") -> None:
        """The flown path and the run's outcome, once the flight has ended."""
        if run.samples:
            self._rec.log(f"{prefix}/world/path", rr.LineStrips3D([_thin(run.x[:, S.POSITION])],
                                                                  colors=[self._color(prefix)], radii=[0.006]),
                          static=True)
        self._rec.log(f"{prefix}/outcome", rr.TextDocument(f"{run.label}: {run.status}"
                                                           + (f" ({run.reason})" if run.reason else "")), static=True)
        self._rec.flush()

    def close(self) -> None:
        """Write the file's footer and stop the stream."""
        self._rec.flush()
        self._rec.disconnect()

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
        rec.log(f"{prefix}/world/quad/arms", rr.LineStrips3D([[[-d, 0, 0.01], [d, 0, 0.01]], [[0, -d, 0.01], [0, d, 0.01]]],
                                                              radii=[0.008], colors=[(90, 90, 100)]), static=True)
        rec.log(f"{prefix}/world/quad/rotors", rr.Cylinders3D(
            lengths=[0.004] * 4, radii=[r] * 4, centers=self._rotor_positions(),
            colors=[(60, 130, 230, 110), (60, 200, 100, 110), (230, 60, 50, 110), (60, 200, 100, 110)]), static=True)
        rec.log(f"{prefix}/world/quad/thrust", rr.Arrows3D.from_fields(colors=[(250, 200, 40)], radii=[0.004]),
                static=True)
        label = f"{run.controller} on {run.plant}" if prefix else ""
        for name in S.STATE_NAMES:
            rec.log(f"{prefix}/state/{name}", rr.SeriesLines(names=[f"{label} {name}".strip()], colors=[color]),
                    static=True)
        rec.log(f"{prefix}/wind/force", rr.SeriesLines(names=["wind x", "wind y", "wind z"]), static=True)


def _xyzw(wxyz) -> np.ndarray:
    """(K, 4) quaternions in rerun's (x, y, z, w) order from MuJoCo's and ours (w, x, y, z)."""
    w, x, y, z = wxyz
    return np.column_stack([x, y, z, w])


def _thin(points: np.ndarray) -> np.ndarray:
    if len(points) <= PATH_POINTS:
        return points
    return points[np.linspace(0, len(points) - 1, PATH_POINTS).astype(int)]
