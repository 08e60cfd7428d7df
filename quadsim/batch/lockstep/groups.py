"""Many prepared flights flown: those the batched loop can fly, in lockstep by kind; the others one at a time."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import cast

from quadsim.batch.lockstep.loop import Outcome, batchable, flight_key, fly_batch
from quadsim.sim.flight import Flight
from quadsim.sim.loop import Hooks, fly

BATCH = 64
"""The most flights flown in lockstep at once by default (``benchmarks/batch_speed.py``: beyond a few tens of
flights the batch's own cost per sample is spread thin, and memory grows with it)."""

BATCH_MEMORY_BYTES = 1 << 30
"""About how much memory the flights of one batch may hold at once (their references, wind and noise, their
buffers and the batch's own arrays): a batch of long flights is smaller (``batch_limit``)."""

BYTES_PER_SAMPLE = 1500
"""A prepared and flying flight's arrays per sample, bytes, counted from what they hold (the reference's states,
wrenches, accelerations and jerks; wind, air and noise; the flight's buffers and the batch's copy of them; an
affine law's folded reference): about 1 kB, rounded up."""


def batch_limit(samples: int, batch: int = BATCH) -> int:
    """The most flights of ``samples`` samples each that fly in one batch: ``batch``, fewer when their arrays
    would pass ``BATCH_MEMORY_BYTES`` (at least 1)."""
    return max(1, min(batch, BATCH_MEMORY_BYTES // (BYTES_PER_SAMPLE * max(1, samples))))


def fly_all(flights: Sequence[Flight], threads: int = 1, progress: Callable[[int, int], None] | None = None,
            batch: int = BATCH) -> list[Outcome]:
    """Every flight's outcome, in order: the ``batchable`` ones flown in lockstep with the others of their
    ``flight_key`` (at most ``batch_limit`` at once, on ``threads`` native threads), the rest alone
    (``loop.fly``).

    A flight's exception (a user controller that raises, say) is its outcome; a KeyboardInterrupt from
    ``progress`` ends the flights in the air as interrupted, and each later one at its first progress call.
    """
    outcomes: list[Outcome | None] = [None] * len(flights)
    groups: dict[tuple, list[int]] = {}
    for i, f in enumerate(flights):
        if batch_limit(f.n_samples, batch) > 1 and batchable(f) is None:
            groups.setdefault(flight_key(f), []).append(i)
        else:
            outcomes[i] = _alone(f, progress)
    for members in groups.values():
        size = batch_limit(flights[members[0]].n_samples, batch)  # one length per key
        for start in range(0, len(members), size):
            part = members[start:start + size]
            if len(part) == 1:
                outcomes[part[0]] = _alone(flights[part[0]], progress)
                continue
            for i, outcome in zip(part, fly_batch([flights[i] for i in part], threads, progress)):
                outcomes[i] = outcome
    assert all(o is not None for o in outcomes)  # every flight flown, alone or in its batch
    return cast(list[Outcome], outcomes)


def _alone(flight: Flight, progress: Callable[[int, int], None] | None) -> Outcome:
    try:
        return fly(flight, Hooks(progress=progress))
    except Exception as error:  # the flight's result, as in a batch
        return error
