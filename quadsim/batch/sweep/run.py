"""Flying a sweep: each (sample, controller) flight on a worker, its row appended as it lands, the summary and the
plots at the end."""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from quadsim.batch.lockstep.groups import BATCH, batch_limit
from quadsim.batch.sweep.output import RowLog, row_columns, summarize, typed_row, write_tables
from quadsim.batch.sweep.plan import MAX_FLIGHTS, SampleTask, check_size, sample_count, swept_parameters, tasks
from quadsim.batch.sweep.spec import Sweep
from quadsim.errors import UserError
from quadsim.interrupts import held
from quadsim.sim.build_cache import BuildCache
from quadsim.sim.plan import FlightRequest, plan_flight


def run_tasks(tasks: list[SampleTask], cache: BuildCache | None = None, threads: int = 1,
              batch: int = BATCH) -> list[dict[str, Any]]:
    """Fly tasks and make their rows, in order: the flights that can be flown in lockstep are
    (``quadsim.batch.lockstep``, at most ``batch`` at once on ``threads`` native threads), the others one by one.
    Any exception of a flight becomes its ``error`` row (it never stops the sweep). The flights are built with
    ``cache``, or in a worker process with the worker's own (``quadsim.batch.parallel.worker_cache``)."""
    from quadsim.batch.lockstep.groups import fly_all
    from quadsim.batch.parallel import one_blas_thread, stop_if_requested, worker_cache
    from quadsim.sim.flight import prepare_flight

    one_blas_thread()  # on a Dask worker too, which has no initializer of ours
    cache = cache or worker_cache()
    outcomes: list[Any] = [None] * len(tasks)
    flights, flown = [], []
    for i, task in enumerate(tasks):
        if task.error or task.scenario is None:  # the sample's scenario is invalid: there is no flight
            outcomes[i] = task.error
            continue
        try:
            flights.append(prepare_flight(task.scenario, controller=task.controller, cache=cache))
            flown.append(i)
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # a flight that cannot be built is a result of the sweep
            outcomes[i] = exc
    for i, outcome in zip(flown, fly_all(flights, threads, stop_if_requested, batch)):
        outcomes[i] = outcome
    return [_row(task, outcome) for task, outcome in zip(tasks, outcomes)]


def _row(task: SampleTask, outcome: Any) -> dict[str, Any]:
    """A task's row: its flight's metrics, or an ``error`` row naming what went wrong (the invalid sample's reason,
    or the exception)."""
    from quadsim.outputs.metrics import metrics

    row: dict[str, Any] = {"sample": task.index, "controller": task.controller, **task.parameters, "row_end": 1}
    if isinstance(outcome, str):
        return {**row, "status": "error", "reason": outcome}
    if isinstance(outcome, BaseException):
        return {**row, "status": "error", "reason": _said(outcome)}
    try:
        m = metrics(outcome)
    except Exception as exc:  # a failing run is a result of the sweep
        return {**row, "status": "error", "reason": _said(exc)}
    return {
        **row, "status": m["status"], "reason": m["reason"], "rmse_position": m["rmse"].get("position"),
        "max_position_error": m["max_abs_error"].get("position"), "final_position_error": m["final_position_error_m"],
        "max_tilt_deg": m["max_tilt_deg"], "saturation_fraction": m["saturation_fraction"],
        "energy_J": m["energy_J"], "mpc_fallbacks": m.get("mpc_fallbacks"), "flight_wall_s": m["wall_time_s"],
    }


def _said(exc: BaseException) -> str:
    """An exception as an error row's one-line reason."""
    return f"{type(exc).__name__}: {exc}".replace("\n", " ")


def batches(todo: list[SampleTask], batch: int, workers: int, samples: int) -> list[list[SampleTask]]:
    """The tasks cut into the lists a worker prepares and flies together (``run_tasks``): near-equal parts of at
    most ``batch`` tasks (fewer for flights of many ``samples``, ``batch_limit``), at least one per worker where
    there are as many tasks, each part every ``parts``-th task (so that each holds its share of every controller:
    the parts cost about the same)."""
    if not todo:
        return []
    parts = max(-(-len(todo) // batch_limit(samples, batch)), min(workers, len(todo)))
    return [todo[p::parts] for p in range(parts)]


@dataclass(frozen=True)
class SweepResult:
    """What a sweep leaves: every row (earlier ones included on resume), the summary, and whether it finished."""

    rows: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    complete: bool
    files: list[Path]


def run_sweep(sweep: Sweep, out_dir: Path, workers: int = 1, cluster: str | None = None, resume: bool = False,
              on_row=None, max_flights: int = MAX_FLIGHTS, batch: int = BATCH, threads: int = 1) -> SweepResult:
    """Fly every missing (sample, controller) of a sweep, appending rows as they land, then write the summary.

    Each worker (this process with ``workers`` 1) flies its share in lockstep batches of at most ``batch`` flights,
    their physics on ``threads`` native threads (``run_tasks``; ``batch`` 1: one flight at a time).

    ``on_row(row, done, total)`` is called for each new row. Refuses (UserError) a sweep of more than
    ``max_flights`` flights (before listing them), and to write into a folder that holds another sweep's rows, or
    this sweep's rows without ``resume``.
    """
    from quadsim.batch.parallel import run_all
    from quadsim.outputs.artifacts import write_json

    check_size(sweep, max_flights)
    out_dir = Path(out_dir)
    log = RowLog(out_dir / "rows.csv", row_columns(sweep.spec))
    meta_path = out_dir / "sweep.json"
    kept: list[dict[str, Any]] = []
    if log.path.exists() or meta_path.exists():
        if not resume:
            raise UserError(f"{out_dir} already holds a sweep's rows; add --resume to continue it, or choose another "
                            "--out")
        meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
        if meta.get("fingerprint") != sweep.fingerprint:
            raise UserError(f"{out_dir}: --resume: its rows belong to a different sweep (the file or its scenario "
                            "changed)")
        kept = log.read()
    write_json(meta_path, {"sweep": str(sweep.source), "title": sweep.title, "fingerprint": sweep.fingerprint,
                           "controllers": sweep.spec.controllers, "samples": sample_count(sweep.spec)})
    log.start(kept)
    done = {(int(r["sample"]), r["controller"]) for r in kept}
    todo = tasks(sweep, done)
    total = len(todo) + len(done)
    rows: list[dict[str, Any]] = [dict(r) for r in kept]
    interrupted = False

    def landed(i: int, part: list[dict[str, Any]]) -> None:
        nonlocal interrupted
        for row in part:
            if row["status"] == "interrupted":
                interrupted = True  # not a result: it is flown again on resume
                continue
            log.append(row)
            rows.append(row)
            if on_row is not None:
                on_row(row, len(rows), total)

    # in this process, the flights share a cache of this sweep's own (a worker process keeps one for its life)
    in_process = workers <= 1 and cluster is None
    work = partial(run_tasks, cache=BuildCache() if in_process else None, threads=threads, batch=batch)
    most_samples = max(plan_flight(FlightRequest(sweep.scenario, c)).timing.n_samples for c in sweep.spec.controllers)
    results = run_all(batches(todo, batch, 1 if in_process else workers, most_samples), work, workers, landed,
                      cluster)
    complete = not interrupted and all(r is not None for r in results)
    rows.sort(key=lambda r: (int(r["sample"]), sweep.spec.controllers.index(r["controller"])))
    typed = [typed_row(r, sweep.spec) for r in rows]
    summary = summarize(typed, sweep.spec.controllers)
    with held():  # the summary, tables and plots written whole: a stop signal now takes effect once they are
        files = [log.path, write_json(out_dir / "summary.json", {"sweep": sweep.title, "complete": complete,
                                                                 "summary": summary})]
        files += write_tables(out_dir, typed, summary, row_columns(sweep.spec))
        from quadsim.outputs.plots import save_png
        from quadsim.outputs.sweep_plots import sweep_figures

        title = f"sweep {sweep.title} on {sweep.scenario.title}"
        for name, fig in sweep_figures(typed, sweep.spec.controllers, swept_parameters(sweep.spec), title).items():
            files.append(save_png(fig, out_dir / f"{name}.png"))
    return SweepResult(rows=typed, summary=summary, complete=complete, files=files)
