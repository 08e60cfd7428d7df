"""quadsim's public API: fly a scenario, compare controllers, bring your own controller.

    import quadsim

    run = quadsim.fly("figure8", "model3", plant="mujoco")       # a shipped scenario, a built-in controller
    print(run.metrics["rmse"]["position"])                       # m
    run.write("out/figure8")                                     # metrics.json, tracking.png, recording.rrd

    class Hover(quadsim.Controller):                             # your own: only update() is required
        def __init__(self, ctx): self.m_g = ctx.params.hover_thrust
        def update(self, j, t, y): return [self.m_g, 0.0, 0.0, 0.0]

    quadsim.fly("hover", Hover, plant="nonlinear")               # a factory (a class taking a DesignContext)
    quadsim.compare("thesis", ["model3", "mpc"], ["linear", "mujoco"], workers=2).table()

A scenario is a shipped scenario's name, a TOML path or a ``Scenario``; a controller is a registered name, alias
or import path (``mypkg.ctrl:make_pd``), a factory, or a controller object already built (``Controller``).
Everything under ``quadsim.*`` modules other than what ``quadsim`` itself exports is internal.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from quadsim.errors import FlightWarning, UserError
from quadsim.scenario import Scenario, load_scenario
from quadsim.sim.flight import Flight, build_flight
from quadsim.sim.loop import Hooks, Progress
from quadsim.sim.loop import fly as _fly
from quadsim.sim.plan import ControllerSpec, FlightPlan, FlightRequest, Sources, plan_flight
from quadsim.sim.plant import COMPARED_PLANTS, MujocoPlant
from quadsim.sim.run import Run

PLANTS = COMPARED_PLANTS
"""The plants ``compare`` flies by default."""


def _scenario(scenario: str | Path | Scenario) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def fly(scenario: str | Path | Scenario, controller: ControllerSpec = None, plant: str | None = None, *,
        rate_hz: float | None = None, seed: int | None = None, options: dict[str, Any] | None = None,
        out: str | Path | None = None, record: bool = True, progress: Progress | None = None,
        viewer: bool = False, sources: Sources = Sources(), estimator: Any = None) -> Run:
    """Fly one scenario with one controller on one plant and return its Run.

    Args:
        scenario: a shipped scenario's name, a TOML path or a ``Scenario``.
        controller: a name, alias or import path, a factory, or a built controller; default the scenario's.
        plant: ``"mujoco"``, ``"nonlinear"`` or ``"linear"``; default the scenario's.
        rate_hz: control rate, Hz; default the scenario's, else the controller's own.
        seed: sensor-noise seed; default the scenario's.
        options: controller options (``key`` or ``controller.key`` -> value), validated like a scenario's.
        out: a folder to write metrics.json, tracking.png and (with ``record``) recording.rrd into; the recording
            is streamed while the vehicle flies, and the Run's ``files`` are the files written.
        progress: called as ``progress(samples_done, samples_total)`` about every 1% of the flight.
        viewer: watch the flight live in MuJoCo's viewer, paced to real time (the mujoco plant; needs a display).
        sources: what errors call each argument (a front end names its own flags: ``quadsim run`` its options).
        estimator: what stands between the sensors and the controller (``quadsim.estimators``): a built-in's name
            (``measured``, ``predicted``), a plugin's, an import path, or a factory (an ``Estimator`` subclass);
            default the scenario's ``[estimator]``.
    Warns:
        FlightWarning: a setting that is legal but physically doubtful (said before take-off; the flight flies).
    Raises:
        UserError: bad input (one line naming its source), or a controller that broke its contract.
        OutputError: a file of ``out`` could not be written (the others were; the error holds what was).
    """
    request = FlightRequest(_scenario(scenario), controller, plant, rate_hz, seed, options, estimator, sources)
    return _fly_plan(plan_flight(request), out, record, progress, viewer, sources)


def fly_plan(plan: FlightPlan, *, out: str | Path | None = None, record: bool = True,
             progress: Progress | None = None, viewer: bool = False, sources: Sources = Sources()) -> Run:
    """Fly a flight already planned (``quadsim.sim.plan.plan_flight``: its input checked, its names known) and
    return its Run: what ``fly`` does once it has planned, for a front end that planned the flight itself (the
    command line names its output folder after the plan). Arguments and errors as ``fly``'s."""
    return _fly_plan(plan, out, record, progress, viewer, sources)


def _fly_plan(plan: FlightPlan, out: str | Path | None, record: bool, progress: Progress | None, viewer: bool,
              sources: Sources) -> Run:
    """``fly_plan``, called by it and by ``fly``: the flight's warnings are said at their caller's caller (the
    user's call, two frames up)."""
    flight = build_flight(plan)
    if viewer:
        _check_viewer(flight, sources)
    for warning in flight.warnings:
        warnings.warn(warning, FlightWarning, stacklevel=3)
    if out is None and not viewer:
        return _fly(flight, Hooks(progress=progress))
    from quadsim.outputs.files import RunOutputs

    outputs = RunOutputs.for_flight(Path(out), flight, record=record) if out is not None else None
    live = None
    try:  # from here on, whatever ends the flight (SIGTERM included) leaves no temporary file behind
        if viewer:
            from quadsim.outputs.viewer import LiveViewer

            assert isinstance(flight.plant, MujocoPlant)  # _check_viewer
            live = LiveViewer(flight.plant.model, flight.plant.data, flight.sample_dt)
        run = _fly(flight, Hooks(progress=progress, on_block=outputs.on_block if outputs is not None else None,
                                 on_sample=live.sample if live is not None else None))
    except BaseException:
        if outputs is not None:
            outputs.abandon()
        raise
    finally:
        if live is not None:
            live.close()
    if outputs is None:
        return run
    return run.with_files(outputs.finish(run)[1])


def _check_viewer(flight: Flight, sources: Sources) -> None:
    """Refuse (UserError, naming the viewer's source) a live viewer it cannot show: MuJoCo's viewer shows the
    mujoco plant, on a display."""
    from quadsim.outputs.viewer import has_display

    if flight.plant.kind != "mujoco":
        raise UserError(f"{sources.viewer} shows MuJoCo's own viewer: it needs {sources.plant} mujoco")
    if not has_display():
        raise UserError(f"{sources.viewer} needs a display and this machine has none (DISPLAY and WAYLAND_DISPLAY "
                        "are unset); watch the recording instead: quadsim replay DIR/recording.rrd")


@dataclass(frozen=True)
class Comparison:
    """Every controller on every plant for one scenario: the Runs, in controller-then-plant order.

    Attributes:
        scenario: its title; controllers, plants: what was asked for; runs: what was flown (shorter after Ctrl-C).
        files: what ``compare(out=...)`` wrote (none without ``out``).
    """

    scenario: str
    controllers: tuple[str, ...]
    plants: tuple[str, ...]
    runs: tuple[Run, ...]
    files: tuple[Path, ...] = ()

    @property
    def metrics(self) -> list[dict[str, Any]]:
        """The metrics document of every run."""
        return [r.metrics for r in self.runs]

    def table(self) -> str:
        """The controllers x plants table ``quadsim compare`` prints."""
        from quadsim.outputs.report import compare_table

        return compare_table(self.metrics, list(self.runs[0].referenced) if self.runs else [])

    def document(self) -> dict[str, Any]:
        """compare.json's content."""
        return {"scenario": self.scenario, "controllers": list(self.controllers), "plants": list(self.plants),
                "runs": self.metrics}


def compare(scenario: str | Path | Scenario, controllers: Sequence[ControllerSpec] | None = None,
            plants: Sequence[str] | None = None, *, rate_hz: float | None = None, seed: int | None = None,
            options: dict[str, Any] | None = None, workers: int = 1, out: str | Path | None = None,
            record: bool = True, on_run: Callable[[Run], None] | None = None,
            sources: Sources = Sources(), estimator: Any = None) -> Comparison:
    """Fly every controller on every plant (``fly``'s arguments); ``workers`` > 1 flies them on a process pool.

    ``out`` writes compare.json, compare.png and (with ``record``) compare.rrd there (the Comparison's ``files``).
    ``on_run`` is called with each Run as it lands (in the order they finish). Controllers given as objects or
    factories fly on a pool only if they can be pickled (module-level factories can). Every flight's input is
    checked before any flies or any file is written.

    Raises:
        UserError: bad input (one line naming its source, ``sources``).
        OutputError: a file of ``out`` could not be written (the others were; the error holds compare.json's
            document and what was written).
    """
    from quadsim.batch.compare import compare as _compare
    from quadsim.batch.compare import comparison
    from quadsim.controllers import registry

    sc = _scenario(scenario)
    chosen = list(controllers) if controllers is not None else registry.names()
    kinds = list(plants) if plants is not None else list(PLANTS)
    requests = comparison(sc, chosen, kinds, rate_hz=rate_hz, seed=seed, options=options, sources=sources,
                          estimator=estimator)
    outputs = None
    if out is not None:
        from quadsim.outputs.files import CompareOutputs
        from quadsim.outputs.scene import scene

        outputs = CompareOutputs(Path(out), sc.title, scene(sc), record=record)

    said: set[str] = set()

    def landed(run: Run) -> None:
        for warning in run.warnings:  # said once each, though its flights flew on workers
            if warning not in said:
                said.add(warning)
                warnings.warn(warning, FlightWarning, stacklevel=3)
        if outputs is not None:
            outputs.run_done(run)
        if on_run is not None:
            on_run(run)

    try:
        runs = _compare(requests, on_run=landed, sink=outputs.sink if outputs else None, workers=workers)
    except BaseException:
        if outputs is not None:
            outputs.abandon()
        raise
    names = tuple(c if isinstance(c, str) else getattr(c, "__name__", type(c).__name__) for c in chosen)
    result = Comparison(sc.title, names, tuple(kinds), tuple(runs))
    if outputs is not None:
        result = dataclasses.replace(result, files=tuple(outputs.finish(list(runs), result.document())))
    return result
