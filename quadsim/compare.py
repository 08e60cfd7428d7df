"""Flying every controller on every plant for one scenario."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from quadsim.flight import Flight, prepare_flight
from quadsim.run import Run
from quadsim.scenario import Scenario
from quadsim.sim import BlockSink, fly


def compare(
    scenario: Scenario,
    controllers: Sequence[str],
    plants: Sequence[str],
    rate_hz: float | None = None,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
    on_run: Callable[[Run], None] | None = None,
    sink_for: Callable[[Flight], BlockSink | None] | None = None,
) -> list[Run]:
    """Prepare every controller x plant flight first (so bad input fails before any flight), then fly them all.

    ``on_run`` is called with each finished Run (progress, streaming output); ``sink_for(flight)`` gives the block
    sink that streams a flight while it flies (the recording), or None.
    """
    flights = [prepare_flight(scenario, controller=c, plant=p, rate_hz=rate_hz, seed=seed, options=options)
               for c in controllers for p in plants]
    runs = []
    for flight in flights:
        run = fly(flight, on_block=sink_for(flight) if sink_for is not None else None)
        runs.append(run)
        if on_run is not None:
            on_run(run)
        if run.status.value == "interrupted":
            break
    return runs
