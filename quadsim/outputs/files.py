"""The files a run or a comparison leaves in its output folder, written so that none is ever half-written.

``quadsim run``: ``metrics.json``, ``tracking.png`` and (unless ``--no-recording``) ``recording.rrd``.
``quadsim compare``: ``compare.json``, ``compare.png`` and ``compare.rrd`` (one entity tree per run).
The recording streams into a hidden temporary file beside its final name while the vehicle flies and is renamed
into place when the flight has ended, however it ended; a failed or killed run never replaces what was there.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from quadsim.outputs.artifacts import temporary_beside, write_json
from quadsim.outputs.metrics import metrics
from quadsim.sim.flight import Flight, Scene
from quadsim.sim.run import Run


class _StreamedRecording:
    """A recording written to a temporary name and renamed into place by ``commit``."""

    def __init__(self, path: Path, name: str, blueprint, details: bool = True):
        from quadsim.outputs.record import Recording  # rerun is imported only when recording

        self.path, self._tmp = path, temporary_beside(path)
        self.rec = Recording(self._tmp, name, blueprint, details)

    def commit(self) -> Path:
        self.rec.close()
        os.replace(self._tmp, self.path)
        return self.path

    def abandon(self) -> None:
        try:
            self.rec.close()
        finally:
            self._tmp.unlink(missing_ok=True)


class RunOutputs:
    """Artifacts of one flight in ``out_dir``; ``on_block`` streams the recording during the flight.

    Args:
        out_dir: the run's folder.
        title: the recording's name; vehicle, floor_height: what the scene draws; t (K,), x_ref (K, 12) and
            referenced: the reference over the flight (known before take-off).
        record: write ``recording.rrd``.
    """

    def __init__(self, out_dir: Path, title: str, vehicle, floor_height: float, t, x_ref, referenced,
                 record: bool = True):
        self.out_dir = Path(out_dir)
        self._recording = None
        if record:
            from quadsim.outputs.record import single_run_blueprint

            self._recording = _StreamedRecording(self.out_dir / "recording.rrd", title,
                                                 single_run_blueprint(referenced))
            self._recording.rec.log_scene(vehicle, floor_height, t, x_ref, referenced)

    @classmethod
    def for_flight(cls, out_dir: Path, flight: Flight, record: bool = True) -> "RunOutputs":
        """The outputs of a flight about to fly (its recording streamed as it flies)."""
        n, traj = flight.n_samples, flight.trajectory
        title = f"{flight.scenario.title}: {flight.controller_name} on {flight.plant.kind}"
        return cls(out_dir, title, flight.params, flight.floor_height, traj.t[:n], traj.x[:n], traj.referenced, record)

    @classmethod
    def for_run(cls, out_dir: Path, run: Run, record: bool = True) -> "RunOutputs":
        """The outputs of a flight already flown (its recording written from the Run)."""
        outputs = cls(out_dir, f"{run.scenario}: {run.label}", run.vehicle, run.floor_height, run.t, run.x_ref,
                      run.referenced, record)
        if outputs.on_block is not None:
            outputs.on_block(run, 0)
        return outputs

    @property
    def on_block(self):
        return None if self._recording is None else self._recording.rec.log_block

    def finish(self, run: Run) -> tuple[dict[str, Any], list[Path]]:
        """Write metrics.json and tracking.png, and put the recording in place; returns (metrics, paths)."""
        from quadsim.outputs.plots import save_png, tracking_figure

        try:
            document = metrics(run)
            written = [write_json(self.out_dir / "metrics.json", document),
                       save_png(tracking_figure(run), self.out_dir / "tracking.png")]
            if self._recording is not None:
                self._recording.rec.finish(run)
                written.append(self._recording.commit())
        except BaseException:
            self.abandon()
            raise
        return document, written

    def abandon(self) -> None:
        """Drop a recording whose flight never produced a Run (an error in our own code)."""
        if self._recording is not None:
            self._recording.abandon()


def write_run(run: Run, out_dir: Path, record: bool = True) -> tuple[dict[str, Any], list[Path]]:
    """Write a Run's metrics.json, tracking.png and (with ``record``) recording.rrd into ``out_dir``."""
    return RunOutputs.for_run(out_dir, run, record).finish(run)


class CompareOutputs:
    """Artifacts of a comparison in ``out_dir``: one recording with an entity tree per run.

    Args:
        scene: what the recording draws before any run (``quadsim.sim.flight.scene``); title: the scenario's.
    """

    def __init__(self, out_dir: Path, title: str, scene: Scene, record: bool = True):
        self.out_dir = Path(out_dir)
        self._title = title
        self._recording = None
        if record:
            from quadsim.outputs.record import compare_blueprint

            self._recording = _StreamedRecording(self.out_dir / "compare.rrd", f"compare {title}",
                                                 compare_blueprint(scene.referenced), details=False)
            self._recording.rec.log_scene(scene.params, scene.floor_height, scene.t, scene.x_ref, scene.referenced)

    @property
    def sink(self):
        """The block sink of every flight of the comparison (None without recording): each run has its tree."""
        if self._recording is None:
            return None
        from quadsim.outputs.record import run_prefix

        rec = self._recording.rec

        def sink(run: Run, start: int) -> None:
            rec.log_block(run, start, run_prefix(run, compare=True))

        return sink

    def run_done(self, run: Run) -> None:
        """Close one run's part of the recording (its flown path and outcome)."""
        if self._recording is not None:
            from quadsim.outputs.record import run_prefix

            self._recording.rec.finish(run, run_prefix(run, compare=True))

    def finish(self, runs: Sequence[Run], document: dict[str, Any]) -> list[Path]:
        from quadsim.outputs.plots import compare_figure, save_png

        try:
            written = [write_json(self.out_dir / "compare.json", document)]
            if runs:
                written.append(save_png(compare_figure(runs, f"{self._title}: every controller on every plant"),
                                        self.out_dir / "compare.png"))
            if self._recording is not None:
                written.append(self._recording.commit())
        except BaseException:
            self.abandon()
            raise
        return written

    def abandon(self) -> None:
        """Drop the recording of a comparison that did not finish writing."""
        if self._recording is not None:
            self._recording.abandon()
