"""Every exception quadsim raises on purpose, in one place.

``UserError`` is what the command line reports as one line and exit code 2 (bad input), never as a traceback. The
others are raised below the command line and turned into a ``UserError`` (a refused vehicle or design) or into a
flight's status (a plant fault) where they are caught.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from quadsim.sim.status import Status


class UserError(Exception):
    """Bad input from the user: a file, a key or a command-line value. The message's first line names the source
    (``file: key: ...``, ``--flag: ...``); a document with several problems lists the others on the lines after."""


class VehicleModelError(ValueError):
    """The MJCF is not a vehicle quadsim can fly (with the reason in the message)."""


class DesignError(ValueError):
    """A controller design that cannot be computed; the message says why."""


class ControllerError(UserError):
    """A controller that broke its contract (``quadsim.controllers.base``): it raised, or returned something other
    than four finite numbers at its first update. The message names the controller and the update."""


class PlantFault(Exception):
    """Raised by a plant when the flight cannot go on; carries the status and a one-line reason."""

    def __init__(self, status: "Status", reason: str):
        super().__init__(reason)
        self.status = status
        self.reason = reason
