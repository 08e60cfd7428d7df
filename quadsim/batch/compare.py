"""Flying every controller on every plant for one scenario."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from quadsim.batch.parallel import fly_request, run_all
from quadsim.scenario import Scenario
from quadsim.sim.build_cache import BuildCache
from quadsim.sim.flight import build_flight
from quadsim.sim.loop import BlockSink, Hooks, fly
from quadsim.sim.plan import FlightRequest, Sources, plan_flight
from quadsim.sim.run import Run
from quadsim.sim.status import Status


def comparison(scenario: Scenario, controllers: Sequence[Any], plants: Sequence[str], rate_hz: float | None = None,
               seed: int | None = None, options: dict[str, Any] | None = None,
               sources: Sources = Sources(), estimator: Any = None) -> list[FlightRequest]:
    """Every controller x plant flight of a comparison, in that order, each one's input checked (planned, the plan
    discarded): bad input is refused here, before any flight or file, naming its ``sources``."""
    options = dict(options or {})
    requests = [FlightRequest(scenario, c, p, rate_hz, seed, options, estimator, sources)
                for c in controllers for p in plants]
    for r in requests:
        plan_flight(r)
    return requests


def compare(
    requests: Sequence[FlightRequest],
    on_run: Callable[[Run], None] | None = None,
    sink: BlockSink | None = None,
    workers: int = 1,
) -> list[Run]:
    """Fly a comparison's flights (``comparison``); each is prepared once, in the process that flies it.

    With one worker they fly in this process, each streamed through ``sink`` while it flies (the recording); with
    more, on a process pool (``quadsim.batch.parallel``), the longest first, each delivered whole to ``sink`` when
    it lands. ``on_run`` is called with each finished Run. The runs come back in the requests' order. After
    Ctrl-C the list holds the runs that were flown (interrupted ones included), so it is shorter than the requests
    or ends with an interrupted run.
    """
    if workers > 1 and len(requests) > 1:
        def deliver(i: int, run: Run) -> None:
            if sink is not None:
                sink(run, 0)
            if on_run is not None:
                on_run(run)

        order = sorted(range(len(requests)), key=lambda i: -expected_cost(requests[i]))
        return [r for r in run_all(requests, fly_request, workers, deliver, order=order) if r is not None]
    runs = []
    cache = BuildCache()  # each controller designed once for its flights on every plant
    try:
        for request in requests:
            flight = build_flight(plan_flight(request), cache)
            run = fly(flight, Hooks(on_block=sink))
            runs.append(run)
            if on_run is not None:
                on_run(run)
            if run.status is Status.INTERRUPTED:
                break
    except KeyboardInterrupt:  # between flights: the runs flown so far are the result
        pass
    return runs


PLANT_COST = {"linear": 0.3, "nonlinear": 1.5, "mujoco": 1.0}
"""Rough wall time of a simulated second on each plant, relative to MuJoCo's (measured: benchmarks/loop_speed.py)."""


def expected_cost(request: FlightRequest) -> float:
    """A rough guess of a flight's wall time, to hand the longest flights out first (a pool then finishes together:
    the longest-processing-time-first rule)."""
    controller = request.controller if isinstance(request.controller, str) else ""
    factor = 2.0 if controller.casefold() in ("mpc", "constrained-mpc") else 1.0
    return request.scenario.duration * PLANT_COST.get(request.plant or request.scenario.plant.kind, 1.0) * factor
