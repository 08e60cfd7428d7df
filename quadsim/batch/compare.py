"""Flying every controller on every plant for one scenario."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from quadsim.batch.parallel import FlightSpec, fly_spec, run_all
from quadsim.scenario import Scenario
from quadsim.sim.build_cache import BuildCache
from quadsim.sim.flight import prepare_flight, validate_flight
from quadsim.sim.loop import BlockSink, fly
from quadsim.sim.plan import Sources
from quadsim.sim.run import Run
from quadsim.sim.status import Status


def comparison(scenario: Scenario, controllers: Sequence[Any], plants: Sequence[str], rate_hz: float | None = None,
               seed: int | None = None, options: dict[str, Any] | None = None,
               sources: Sources = Sources(), estimator: Any = None) -> list[FlightSpec]:
    """Every controller x plant flight of a comparison, in that order, each one's input checked
    (``validate_flight``): bad input is refused here, before any flight or file, naming its ``sources``."""
    options = dict(options or {})
    specs = [FlightSpec(scenario, c, p, rate_hz, seed, options, estimator) for c in controllers for p in plants]
    for s in specs:
        validate_flight(s.scenario, controller=s.controller, plant=s.plant, rate_hz=s.rate_hz, seed=s.seed,
                        options=s.options, sources=sources, estimator=s.estimator)
    return specs


def compare(
    specs: Sequence[FlightSpec],
    on_run: Callable[[Run], None] | None = None,
    sink: BlockSink | None = None,
    workers: int = 1,
) -> list[Run]:
    """Fly a comparison's flights (``comparison``); each is prepared once, in the process that flies it.

    With one worker they fly in this process, each streamed through ``sink`` while it flies (the recording); with
    more, on a process pool (``quadsim.batch.parallel``), the longest first, each delivered whole to ``sink`` when
    it lands. ``on_run`` is called with each finished Run. The runs come back in the specs' order. After Ctrl-C
    the list holds the runs that were flown (interrupted ones included), so it is shorter than the specs or ends
    with an interrupted run.
    """
    if workers > 1 and len(specs) > 1:
        def deliver(i: int, run: Run) -> None:
            if sink is not None:
                sink(run, 0)
            if on_run is not None:
                on_run(run)

        order = sorted(range(len(specs)), key=lambda i: -expected_cost(specs[i]))
        return [r for r in run_all(specs, fly_spec, workers, deliver, order=order) if r is not None]
    runs = []
    cache = BuildCache()  # each controller designed once for its flights on every plant
    try:
        for s in specs:
            flight = prepare_flight(s.scenario, controller=s.controller, plant=s.plant, rate_hz=s.rate_hz,
                                    seed=s.seed, options=s.options, cache=cache, estimator=s.estimator)
            run = fly(flight, on_block=sink)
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


def expected_cost(spec: FlightSpec) -> float:
    """A rough guess of a flight's wall time, to hand the longest flights out first (a pool then finishes together:
    the longest-processing-time-first rule)."""
    controller = spec.controller if isinstance(spec.controller, str) else ""
    factor = 2.0 if controller.casefold() in ("mpc", "constrained-mpc") else 1.0
    return spec.scenario.duration * PLANT_COST.get(spec.plant, 1.0) * factor
