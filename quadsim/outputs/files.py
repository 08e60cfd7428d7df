"""The files a run or a comparison leaves in its output folder, written so that none is ever half-written.

``quadsim run``: ``metrics.json``, ``tracking.png`` and (unless ``--no-recording``) ``recording.rrd``.
``quadsim compare``: ``compare.json``, ``compare.png`` and ``compare.rrd`` (one entity tree per run).
The recording streams into a hidden temporary file beside its final name while the vehicle flies and is renamed
into place when the flight has ended, however it ended; a failed or killed run never replaces what was there.

A file that cannot be written (a full disk) does not stop the others: each artifact is attempted, and
``finish`` raises ``OutputError`` naming what failed, with what was written. A recording whose writer fails
mid-flight is dropped (its temporary file removed) while the flight goes on. Temporary files left behind by a
killed predecessor (``.NAME.*.tmp``) are removed when a new run writes into the same folder.

A stop signal never leaves a temporary file: the recording's is made with its removal attached
(``weakref.finalize``: removed when the recording is dropped, whichever exception dropped it, and at exit), and
the files of a flight that has ended are written whole, the stop signals held off until they are
(``quadsim.interrupts.held``): a stop at any moment leaves the complete files of what was flown, or none.
"""

from __future__ import annotations

import os
import weakref
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from quadsim.errors import OutputError
from quadsim.interrupts import held
from quadsim.outputs.artifacts import lock, remove_leftovers, temporary_beside, write_json
from quadsim.outputs.scene import Scene
from quadsim.sim.flight import Flight

if TYPE_CHECKING:  # a Run is what these functions are given: the simulation layer sits below
    from quadsim.sim.run import Run


class _StreamedRecording:
    """A recording written to a temporary name and renamed into place by ``commit``.

    Every call into the recording goes through ``guarded``: the first failure to write it is kept as ``failure``
    (rerun's writer raises RuntimeError, not the OS error: that is found by writing to the file ourselves, unless
    the writer is merely stuck), and the recording is written no further and never closed: rerun cannot release a
    failed writer (``quadsim.outputs.record``), so ``unreleased`` is set and the file's space stays held until the
    process ends.
    """

    def __init__(self, path: Path, name: str, blueprint, details: bool = True):
        from quadsim.outputs.record import Recording  # rerun is imported only when recording

        self.path = path
        self.failure: BaseException | None = None
        self.unreleased = False
        with held():  # the temporary file, its lock (remove_leftovers leaves a locked one alone) and its removal
            self._tmp = temporary_beside(path)
            # removal whenever this recording is dropped uncommitted (an exception in the middle of start-up
            # included) and at exit; called by commit and abandon, then a no-op
            self._discard = weakref.finalize(self, _discard, self._tmp, lock(self._tmp))
        try:
            self.rec = Recording(self._tmp, name, blueprint, details)
        except BaseException:
            self._discard()
            raise

    def guarded(self, call, *args) -> None:
        from quadsim.outputs.record import WriterStuck

        if self.failure is not None:
            return
        try:
            call(*args)
        except WriterStuck as exc:
            self.failure, self.unreleased = OSError(str(exc)), True
        except (RuntimeError, OSError) as exc:
            self.failure = exc if isinstance(exc, OSError) else _os_error_of(self._tmp, exc)
            self.unreleased = True

    def commit(self) -> Path | None:
        """Close the recording and rename it into place; None (the temporary file removed) if it failed."""
        try:
            self._close()
            if self.failure is None:
                try:
                    os.replace(self._tmp, self.path)
                    return self.path
                except OSError as exc:
                    self.failure = exc
            return None
        finally:
            self._discard()  # the lock released; the temporary file removed unless renamed into place

    def abandon(self) -> None:
        try:
            self._close()
        finally:
            self._discard()

    def _close(self) -> None:
        """Close the recording and its file, unless its writer has failed (it could not be released)."""
        if self.failure is None:
            self.guarded(self.rec.close)


def _discard(tmp: Path, fd: int) -> None:
    """Remove a recording's temporary file (if it is still there: not renamed into place) and release its lock."""
    try:
        tmp.unlink(missing_ok=True)
    finally:
        os.close(fd)


def _os_error_of(path: Path, error: BaseException) -> BaseException:
    """The OS error behind a failure of rerun's file writer, found by writing to its file ourselves (a full disk
    refuses this too); an OSError with the writer's own message where the write succeeds."""
    try:
        with open(path, "ab") as f:
            f.write(b"\0" * 65536)
            f.flush()
            os.fsync(f.fileno())
    except OSError as exc:
        return exc
    return OSError(f"rerun's file writer failed: {error}")


def _drop_if_failed(recording: _StreamedRecording | None, failed: list) -> _StreamedRecording | None:
    """A recording that failed during the flight is removed now (its failure noted), freeing its space for the
    files still to write; one that did not is returned, to be committed last."""
    if recording is not None and recording.failure is not None:
        _commit(recording, [], failed)
        return None
    return recording


def _commit(recording: _StreamedRecording, written: list[Path], failed: list) -> None:
    if recording.commit() is not None:
        written.append(recording.path)
    else:
        failed.append((recording.path, recording.failure))


def _failed(failed: list, written: list[Path], document, recording: _StreamedRecording | None) -> OutputError:
    return OutputError(failed, written, document, unreleased_writer=recording is not None and recording.unreleased)


def _attempt(path: Path, write, written: list[Path], failed: list) -> None:
    """Write one artifact; an OS error is noted in ``failed`` and the next artifact is still attempted."""
    try:
        written.append(write())
    except OSError as exc:
        failed.append((path, exc))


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
        remove_leftovers(self.out_dir, ("metrics.json", "tracking.png", "recording.rrd"))
        self._recording = None
        if record:
            from quadsim.outputs.record import single_run_blueprint

            self._recording = _StreamedRecording(self.out_dir / "recording.rrd", title,
                                                 single_run_blueprint(referenced))
            try:
                self._recording.guarded(self._recording.rec.log_scene, vehicle, floor_height, t, x_ref, referenced)
            except BaseException:  # a stop signal while the scene is logged
                self.abandon()
                raise

    @classmethod
    def for_flight(cls, out_dir: Path, flight: Flight, record: bool = True) -> RunOutputs:
        """The outputs of a flight about to fly (its recording streamed as it flies)."""
        n, traj = flight.n_samples, flight.trajectory
        title = f"{flight.scenario.title}: {flight.controller_name} on {flight.plant.kind}"
        return cls(out_dir, title, flight.params, flight.floor_height, traj.t[:n], traj.x[:n], traj.referenced, record)

    @classmethod
    def for_run(cls, out_dir: Path, run: Run, record: bool = True) -> RunOutputs:
        """The outputs of a flight already flown (its recording written from the Run)."""
        outputs = cls(out_dir, f"{run.scenario}: {run.label}", run.vehicle, run.floor_height, run.t, run.x_ref,
                      run.referenced, record)
        if outputs.on_block is not None:
            outputs.on_block(run, 0)
        return outputs

    @property
    def on_block(self):
        recording = self._recording
        if recording is None:
            return None
        return lambda run, start: recording.guarded(recording.rec.log_block, run, start)

    def finish(self, run: Run) -> tuple[dict[str, Any], list[Path]]:
        """Write metrics.json and tracking.png, and put the recording in place; returns (metrics, paths).

        Raises:
            OutputError: a file could not be written (the others were; the error holds the metrics and paths).
        """
        written: list[Path] = []
        failed: list = []
        with held():  # written whole: a stop signal now takes effect once they are
            document = self._write(run, written, failed)
        if failed:
            raise _failed(failed, written, document, self._recording)
        return document, written

    def _write(self, run: Run, written: list[Path], failed: list) -> dict[str, Any]:
        from quadsim.outputs.plots import save_png, tracking_figure

        try:
            document = run.metrics
            recording = _drop_if_failed(self._recording, failed)  # its space, for the small files
            _attempt(self.out_dir / "metrics.json", lambda: write_json(self.out_dir / "metrics.json", document),
                     written, failed)
            _attempt(self.out_dir / "tracking.png",
                     lambda: save_png(tracking_figure(run), self.out_dir / "tracking.png"), written, failed)
            if recording is not None:
                recording.guarded(recording.rec.finish, run)
                _commit(recording, written, failed)
        except BaseException:
            self.abandon()
            raise
        return document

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
        scene: what the recording draws before any run (``quadsim.outputs.scene.scene``); title: the scenario's.
    """

    def __init__(self, out_dir: Path, title: str, scene: Scene, record: bool = True):
        self.out_dir = Path(out_dir)
        self._title = title
        remove_leftovers(self.out_dir, ("compare.json", "compare.png", "compare.rrd"))
        self._recording = None
        if record:
            from quadsim.outputs.record import compare_blueprint

            self._recording = _StreamedRecording(self.out_dir / "compare.rrd", f"compare {title}",
                                                 compare_blueprint(scene.referenced), details=False)
            try:
                self._recording.guarded(self._recording.rec.log_scene, scene.params, scene.floor_height, scene.t,
                                        scene.x_ref, scene.referenced)
            except BaseException:  # a stop signal while the scene is logged
                self.abandon()
                raise

    @property
    def sink(self):
        """The block sink of every flight of the comparison (None without recording): each run has its tree."""
        if self._recording is None:
            return None
        from quadsim.outputs.record import run_prefix

        recording = self._recording

        def sink(run: Run, start: int) -> None:
            recording.guarded(recording.rec.log_block, run, start, run_prefix(run, compare=True))

        return sink

    def run_done(self, run: Run) -> None:
        """Close one run's part of the recording (its flown path and outcome)."""
        if self._recording is not None:
            from quadsim.outputs.record import run_prefix

            self._recording.guarded(self._recording.rec.finish, run, run_prefix(run, compare=True))

    def finish(self, runs: Sequence[Run], document: dict[str, Any]) -> list[Path]:
        """Write compare.json and compare.png and put the recording in place; returns the paths.

        Raises:
            OutputError: a file could not be written (the others were).
        """
        written: list[Path] = []
        failed: list = []
        with held():  # written whole: a stop signal now takes effect once they are
            self._write(runs, document, written, failed)
        if failed:
            raise _failed(failed, written, document, self._recording)
        return written

    def _write(self, runs: Sequence[Run], document: dict[str, Any], written: list[Path], failed: list) -> None:
        from quadsim.outputs.plots import compare_figure, save_png

        try:
            recording = _drop_if_failed(self._recording, failed)
            _attempt(self.out_dir / "compare.json", lambda: write_json(self.out_dir / "compare.json", document),
                     written, failed)
            if runs:
                controllers = len(dict.fromkeys(r.controller for r in runs))
                plants = ", ".join(dict.fromkeys(r.plant for r in runs))
                title = f"{self._title}: {controllers} controller{'s' if controllers > 1 else ''} on {plants}"
                _attempt(self.out_dir / "compare.png",
                         lambda: save_png(compare_figure(runs, title), self.out_dir / "compare.png"), written, failed)
            if recording is not None:
                _commit(recording, written, failed)
        except BaseException:
            self.abandon()
            raise

    def abandon(self) -> None:
        """Drop the recording of a comparison that did not finish writing."""
        if self._recording is not None:
            self._recording.abandon()
