"""Every exception quadsim raises on purpose, in one place.

``UserError`` is what the command line reports as one line and exit code 2 (bad input), never as a traceback. The
others are raised below the command line and turned into a ``UserError`` (a refused vehicle or design) or into a
flight's status (a plant fault) where they are caught.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from collections.abc import Sequence
    from pathlib import Path

    from quadsim.sim.status import Status


class UserError(ValueError):
    """Bad input from the user: a file, a key or a command-line value. The message's first line names the source
    (``file: key: ...``, ``--flag: ...``); a document with several problems lists the others on the lines after.
    A ``ValueError``, so that a caller's ``except ValueError`` around quadsim's API catches bad input too."""


class VehicleModelError(ValueError):
    """The MJCF is not a vehicle quadsim can fly (with the reason in the message)."""


class DesignError(ValueError):
    """A controller design that cannot be computed; the message says why."""


class ControllerError(UserError):
    """A controller that broke its contract (``quadsim.controllers.base``): it raised, or returned something other
    than four finite numbers at its first update. The message names the controller and the update."""


class EstimatorError(UserError):
    """An estimator that broke its contract (``quadsim.estimators``): it raised, or its first estimate is not a
    12-state. The message names the estimator, the call and the time."""


class OutputError(Exception):
    """Output files that could not be written (a full disk, a folder without write permission). What could be
    written was; the message is one line naming the first file that failed and its OS error, and the command line
    exits with code 4.

    Attributes:
        failures: ``(path, OSError)`` of every file not written; written: the paths that were; document: the
            metrics document of the flight or comparison, when there is one; unreleased_writer: a recording's
            writer failed and could not be released (``quadsim.outputs.record``): this process would hang in
            rerun's exit handler, so the command line ends it with ``os._exit`` once it has reported.
    """

    def __init__(self, failures: Sequence[tuple[Path, BaseException]], written: Sequence[Path] = (),
                 document: dict[str, Any] | None = None, unreleased_writer: bool = False):
        path, error = failures[0]
        more = f" (and {len(failures) - 1} more file{'s' if len(failures) > 2 else ''})" if len(failures) > 1 else ""
        super().__init__(f"could not write {path}: {describe_os_error(error)}{more}")
        self.failures, self.written, self.document = list(failures), list(written), document
        self.unreleased_writer = unreleased_writer


def describe_os_error(error: BaseException) -> str:
    """``[Errno 28] No space left on device`` without the file name (which the caller names)."""
    if isinstance(error, OSError) and error.strerror:
        return f"[Errno {error.errno}] {error.strerror}" if error.errno else error.strerror
    return str(error)


class FlightWarning(UserWarning):
    """A setting that is legal but physically doubtful (too little thrust, a continuous design sampled too slowly,
    an option the chosen plant ignores), said before take-off by ``quadsim.fly``; the flight still flies."""


class PlantFault(Exception):
    """Raised by a plant when the flight cannot go on; carries the status and a one-line reason."""

    def __init__(self, status: Status, reason: str):
        super().__init__(reason)
        self.status = status
        self.reason = reason
