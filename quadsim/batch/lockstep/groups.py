"""Many prepared flights flown: those the batched loop can fly, in lockstep by kind; the others one at a time."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from quadsim.batch.lockstep.loop import Outcome, batchable, flight_key, fly_batch
from quadsim.sim.flight import Flight
from quadsim.sim.loop import fly

BATCH = 64
"""The most flights flown in lockstep at once by default (``benchmarks/batch_speed.py``: beyond a few tens of
flights the batch's own cost per sample is spread thin, and memory grows with it)."""


def fly_all(flights: Sequence[Flight], threads: int = 1, progress: Callable[[int, int], None] | None = None,
            batch: int = BATCH) -> list[Outcome]:
    """Every flight's outcome, in order: the ``batchable`` ones flown in lockstep with the others of their
    ``flight_key`` (at most ``batch`` at once, on ``threads`` native threads), the rest alone (``loop.fly``).

    A flight's exception (a user controller that raises, say) is its outcome; a KeyboardInterrupt from
    ``progress`` ends the flights in the air as interrupted, and each later one at its first progress call.
    """
    outcomes: list[Outcome | None] = [None] * len(flights)
    groups: dict[tuple, list[int]] = {}
    for i, f in enumerate(flights):
        if batch > 1 and batchable(f) is None:
            groups.setdefault(flight_key(f), []).append(i)
        else:
            outcomes[i] = _alone(f, progress)
    for members in groups.values():
        for start in range(0, len(members), batch):
            part = members[start:start + batch]
            if len(part) == 1:
                outcomes[part[0]] = _alone(flights[part[0]], progress)
                continue
            for i, outcome in zip(part, fly_batch([flights[i] for i in part], threads, progress)):
                outcomes[i] = outcome
    return [o for o in outcomes if o is not None]


def _alone(flight: Flight, progress: Callable[[int, int], None] | None) -> Outcome:
    try:
        return fly(flight, progress=progress)
    except Exception as error:  # the flight's result, as in a batch
        return error
