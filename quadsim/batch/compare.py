"""Flying every controller on every plant for one scenario."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from quadsim.batch.parallel import FlightSpec, fly_spec, run_all
from quadsim.scenario import Scenario
from quadsim.sim.flight import Flight, prepare_flight
from quadsim.sim.loop import BlockSink, fly
from quadsim.sim.run import Run


def compare(
    scenario: Scenario,
    controllers: Sequence[str],
    plants: Sequence[str],
    rate_hz: float | None = None,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
    on_run: Callable[[Run], None] | None = None,
    sink_for: Callable[[Flight], BlockSink | None] | None = None,
    workers: int = 1,
) -> list[Run]:
    """Every controller x plant flight, in that order.

    All flights are prepared here first, so that bad input fails before any flight. With one worker they fly in
    this process, each streamed through ``sink_for(flight)`` while it flies (the recording); with more, on a
    process pool (``quadsim.batch.parallel``), each delivered whole when it lands. ``on_run`` is called with each
    finished Run. After Ctrl-C the list holds the runs that were flown (interrupted ones included), so it is
    shorter than controllers x plants or ends with an interrupted run.
    """
    options = dict(options or {})
    specs = [FlightSpec(scenario, c, p, rate_hz, seed, options) for c in controllers for p in plants]
    flights = [prepare_flight(s.scenario, controller=s.controller, plant=s.plant, rate_hz=s.rate_hz, seed=s.seed,
                              options=s.options) for s in specs]
    if workers > 1 and len(specs) > 1:
        def deliver(i: int, run: Run) -> None:
            if sink_for is not None and (sink := sink_for(flights[i])) is not None:
                sink(run, 0)
            if on_run is not None:
                on_run(run)

        return [r for r in run_all(specs, fly_spec, workers, deliver) if r is not None]
    runs = []
    try:
        for flight in flights:
            run = fly(flight, on_block=sink_for(flight) if sink_for is not None else None)
            runs.append(run)
            if on_run is not None:
                on_run(run)
            if run.status.value == "interrupted":
                break
    except KeyboardInterrupt:  # between flights: the runs flown so far are the result
        pass
    return runs
