"""How a flight ended."""

from __future__ import annotations

from enum import Enum


class Status(str, Enum):
    """Outcome of a flight. A flight that ends early is a result, not an exception."""

    COMPLETED = "completed"
    CRASHED = "crashed"        # hit the ground hard, or tilted past 90 degrees
    DIVERGED = "diverged"      # non-finite or runaway state or command, or a physics-engine instability
    LOST = "lost"              # left its flight envelope: too far from its reference, or too fast ([limits])
    INTERRUPTED = "interrupted"  # stopped by the user (Ctrl-C)

    def __str__(self) -> str:
        return self.value

    @property
    def failed(self) -> bool:
        """A crash, a divergence or a lost vehicle: the flight did not do what it was asked (an interruption is not
        a failure)."""
        return self in (Status.CRASHED, Status.DIVERGED, Status.LOST)

