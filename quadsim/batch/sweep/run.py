"""Flying a sweep: each (sample, controller) flight on a worker, its row appended as it lands, the summary and the
plots at the end."""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from quadsim.batch.sweep.output import RowLog, row_columns, summarize, typed_row, write_tables
from quadsim.batch.sweep.plan import MAX_FLIGHTS, SampleTask, check_size, sample_count, swept_parameters, tasks
from quadsim.batch.sweep.spec import Sweep
from quadsim.errors import UserError
from quadsim.interrupts import held
from quadsim.sim.build_cache import BuildCache


def run_task(task: SampleTask, cache: BuildCache | None = None) -> dict[str, Any]:
    """Fly one task and make its row; any exception becomes an ``error`` row (it never stops the sweep). The
    flight is built with ``cache``, or in a worker process with the worker's own
    (``quadsim.batch.parallel.worker_cache``)."""
    from quadsim.batch.parallel import one_blas_thread, stop_if_requested, worker_cache
    from quadsim.outputs.metrics import metrics
    from quadsim.sim.flight import prepare_flight
    from quadsim.sim.loop import fly

    one_blas_thread()  # on a Dask worker too, which has no initializer of ours
    row: dict[str, Any] = {"sample": task.index, "controller": task.controller, **task.parameters, "row_end": 1}
    if task.error or task.scenario is None:  # the sample's scenario is invalid: there is no flight
        return {**row, "status": "error", "reason": task.error}
    try:
        flight = prepare_flight(task.scenario, controller=task.controller, cache=cache or worker_cache())
        run = fly(flight, progress=stop_if_requested)
        m = metrics(run)
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # a failing run is a result of the sweep
        return {**row, "status": "error", "reason": f"{type(exc).__name__}: {exc}".replace("\n", " ")}
    return {
        **row, "status": m["status"], "reason": m["reason"], "rmse_position": m["rmse"].get("position"),
        "max_position_error": m["max_abs_error"].get("position"), "final_position_error": m["final_position_error_m"],
        "max_tilt_deg": m["max_tilt_deg"], "saturation_fraction": m["saturation_fraction"],
        "energy_J": m["energy_J"], "mpc_fallbacks": m.get("mpc_fallbacks"), "flight_wall_s": m["wall_time_s"],
    }


@dataclass(frozen=True)
class SweepResult:
    """What a sweep leaves: every row (earlier ones included on resume), the summary, and whether it finished."""

    rows: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    complete: bool
    files: list[Path]


def run_sweep(sweep: Sweep, out_dir: Path, workers: int = 1, cluster: str | None = None, resume: bool = False,
              on_row=None, max_flights: int = MAX_FLIGHTS) -> SweepResult:
    """Fly every missing (sample, controller) of a sweep, appending rows as they land, then write the summary.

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

    def landed(i: int, row: dict[str, Any]) -> None:
        nonlocal interrupted
        if row["status"] == "interrupted":
            interrupted = True  # not a result: it is flown again on resume
            return
        log.append(row)
        rows.append(row)
        if on_row is not None:
            on_row(row, len(rows), total)

    # in this process, the flights share a cache of this sweep's own (a worker process keeps one for its life)
    work = partial(run_task, cache=BuildCache()) if workers <= 1 and cluster is None else run_task
    results = run_all(todo, work, workers, landed, cluster)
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
