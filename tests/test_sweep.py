"""Sweeps: the same rows on 1 and 2 workers and a Dask cluster, failing samples recorded, resume, summaries."""

from __future__ import annotations

import csv
import json
import re
import signal
import textwrap

import numpy as np
import pytest
from helpers import cli, quadsim, quadsim_background, wait_for

from quadsim.batch.sweep.output import summarize
from quadsim.batch.sweep.plan import sample_points
from quadsim.batch.sweep.run import run_sweep
from quadsim.batch.sweep.spec import load_sweep
from quadsim.errors import UserError

SCENARIO = """
duration = 4.0
[reference]
interpolation = "smooth"
waypoints = [ { t = 0.0, x = 0.0, y = 0.0, z = 0.0, psi = 0.0 }, { t = 2.0, z = 1.0 } ]
"""

SWEEP = """
name = "small"
scenario = "base.toml"
controllers = ["model3", "mpc"]
samples = 3
seed = 7

[vary."plant.mass_scale"]
distribution = "uniform"
low = 0.8
high = 1.2

[vary."wind.force"]
distribution = "grid"
values = [[0.0, 0.0, 0.0], [0.5, -0.5, 0.0]]
"""

pytestmark = pytest.mark.xdist_group("pools")  # pools and a cluster of its own; the serial sweep flown once

NUMERIC = ["plant.mass_scale", "wind.force.x", "wind.force.y", "rmse_position", "final_position_error", "energy_J"]


def make(tmp_path, sweep=SWEEP, scenario=SCENARIO):
    (tmp_path / "base.toml").write_text(textwrap.dedent(scenario))
    path = tmp_path / "sweep.toml"
    path.write_text(textwrap.dedent(sweep))
    return path


def key(rows):
    return [(r["sample"], r["controller"], r["status"]) for r in rows]


def numbers(rows):
    return np.array([[r[c] for c in NUMERIC] for r in rows], dtype=float)


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("serial")
    return run_sweep(load_sweep(make(tmp)), tmp / "out", workers=1)


@pytest.mark.extended  # in-process: the mutation runs keep it
def test_samples_come_from_the_seed_and_index_and_cover_the_grid(tmp_path):
    spec = load_sweep(make(tmp_path)).spec
    points = sample_points(spec)
    assert len(points) == 2 * 3  # two grid values x three draws
    again = sample_points(spec)
    assert all(np.array_equal(a[k], b[k]) for a, b in zip(points, again) for k in a)
    masses = [float(p["plant.mass_scale"][0]) for p in points]
    assert all(0.8 <= m <= 1.2 for m in masses) and len(set(masses)) == 6
    assert [list(p["wind.force"]) for p in points[:3]] == [[0.0, 0.0, 0.0]] * 3


@pytest.mark.extended  # in-process: the mutation runs keep it
def test_a_sweep_flown_here_its_rows_summary_and_files(tmp_path):
    """A sweep flown in this process by the test itself (mutmut credits a module fixture's work to the first test
    that asks for it, so the checks of what one sweep leaves are one test): its rows, its summary against its rows,
    and what its files say."""
    result = run_sweep(load_sweep(make(tmp_path)), tmp_path / "out", workers=1)
    rows_summary_and_files(result)
    summary_agrees_with_the_rows(result)
    files_say_what_the_rows_and_the_summary_are(result)


def rows_summary_and_files(serial):
    """Every flight completed, model 3 sagging under the mass error where the MPC does not, the files written."""
    assert serial.complete and len(serial.rows) == 12
    assert key(serial.rows) == [(i, c, "completed") for i in range(6) for c in ("model3", "mpc")]
    mpc = [r["final_position_error"] for r in serial.rows if r["controller"] == "mpc"]
    lqr = [r["final_position_error"] for r in serial.rows if r["controller"] == "model3"]
    assert max(mpc) < 0.01 < max(lqr)  # offset-free against a 20% mass error; model 3 sags
    names = {p.name for p in serial.files}
    assert {"rows.csv", "summary.json", "summary.csv", "rows.parquet", "rmse_vs_parameters.png",
            "success_region.png"} <= names


def summary_agrees_with_the_rows(serial):
    """summary.json's figures per controller recomputed from rows.csv."""
    out = next(p for p in serial.files if p.name == "rows.csv").parent
    with (out / "rows.csv").open() as f:
        rows = list(csv.DictReader(f))
    for s in json.loads((out / "summary.json").read_text())["summary"]:
        rmse = np.array([float(r["rmse_position"]) for r in rows if r["controller"] == s["controller"]])
        assert s["runs"] == len(rmse) == 6 and s["success_rate"] == 1.0
        assert s["rmse_median_m"] == pytest.approx(np.median(rmse), rel=1e-12)
        assert s["rmse_p95_m"] == pytest.approx(np.percentile(rmse, 95), rel=1e-12)
        assert s["rmse_worst_m"] == pytest.approx(rmse.max(), rel=1e-12)


def files_say_what_the_rows_and_the_summary_are(serial):
    """sweep.json names the sweep it holds (what ``--resume`` checks), summary.json is the summary returned, and
    each row carries the flight's own figures: an MPC's fallbacks counted, the flight's time on this machine."""
    out = next(p for p in serial.files if p.name == "rows.csv").parent
    meta = json.loads((out / "sweep.json").read_text())
    sweep = load_sweep(out.parent / "sweep.toml")
    assert meta == {"sweep": str(sweep.source), "title": sweep.title, "fingerprint": sweep.fingerprint,
                    "controllers": ["model3", "mpc"], "samples": 6}
    summary = json.loads((out / "summary.json").read_text())
    assert summary == {"sweep": sweep.title, "complete": True, "summary": serial.summary}
    assert [s["controller"] for s in serial.summary] == ["model3", "mpc"]
    fallbacks = np.array([r["mpc_fallbacks"] for r in serial.rows if r["controller"] == "mpc"])
    assert len(fallbacks) == 6 and np.all(fallbacks >= 0) and np.all(fallbacks == np.round(fallbacks))  # counts
    assert all(np.isnan(r["mpc_fallbacks"]) for r in serial.rows if r["controller"] == "model3")  # it has none
    assert all(r["flight_wall_s"] > 0 for r in serial.rows)
    from quadsim.batch.sweep.plan import tasks
    from quadsim.outputs.metrics import metrics
    from quadsim.sim.flight import prepare_flight
    from quadsim.sim.loop import fly

    first = tasks(sweep)[0]  # sample 0, model 3, flown again alone: its row is its metrics
    m, row = metrics(fly(prepare_flight(first.scenario, controller=first.controller))), serial.rows[0]
    assert (row["sample"], row["controller"], row["status"], row["reason"]) == (0, "model3", m["status"], m["reason"])
    assert [row[c] for c in ("rmse_position", "max_position_error", "final_position_error", "max_tilt_deg",
                             "saturation_fraction", "energy_J")] == pytest.approx(
        [m["rmse"]["position"], m["max_abs_error"]["position"], m["final_position_error_m"], m["max_tilt_deg"],
         m["saturation_fraction"], m["energy_J"]], rel=1e-9)


SIX = """
name = "six"
scenario = "base.toml"
controllers = ["model3"]
samples = 6
seed = 89

[vary."plant.mass_scale"]
distribution = "normal"
mean = 1.0
std = 0.9
"""
"""Six flights drawn (masses 0.54, -0.23, 1.27, 1.45, 0.79, -0.68 of the vehicle's), the second and the last with
no vehicle: their rows are the sample's refusal."""

HOVER = """
duration = 1.0
[reference]
waypoints = [ { t = 0.0, x = 0.0, y = 0.0, z = 0.0, psi = 0.0 } ]
"""


@pytest.mark.extended  # in-process: the mutation runs keep it
def test_a_stopped_sweep_keeps_what_landed_refuses_its_folder_and_resumes_only_what_is_missing(tmp_path,
                                                                                            monkeypatch):
    """In this process, in parts of three (samples 0, 2, 4, then 1, 3, 5): a stop after the first part ends the
    flight in the air as interrupted, which is not a row; the refused samples' rows are kept, the sweep is not
    complete. Its folder is then refused without ``--resume``, and to another sweep; ``--resume`` flies only the
    interrupted flight, on_row counting on from the rows kept. A sweep over ``max_flights`` is refused before it
    writes anything."""
    import quadsim.batch.parallel as P

    path = make(tmp_path, SIX, HOVER)
    out = tmp_path / "out"
    stop = {"now": False}

    def stop_if_requested(done=0, total=0):
        if stop["now"]:
            raise KeyboardInterrupt

    calls = []

    def on_row(row, done, total):
        calls.append((row["sample"], row["status"], done, total))
        stop["now"] = done == 3  # the first part has landed: stop

    monkeypatch.setattr(P, "stop_if_requested", stop_if_requested)
    first = run_sweep(load_sweep(path), out, on_row=on_row, batch=3)
    assert not first.complete
    assert calls == [(0, "completed", 1, 6), (2, "completed", 2, 6), (4, "completed", 3, 6), (1, "error", 4, 6),
                     (5, "error", 5, 6)]
    assert [r["sample"] for r in first.rows] == [0, 1, 2, 4, 5]
    assert all("plant.mass_scale: must be greater than 0" in r["reason"] for r in first.rows if r["sample"] in (1, 5))
    with (out / "rows.csv").open() as f:
        assert sorted(int(r["sample"]) for r in csv.DictReader(f)) == [0, 1, 2, 4, 5]
    assert json.loads((out / "summary.json").read_text())["complete"] is False

    held = f"{out} already holds a sweep's rows; add --resume to continue it, or choose another --out"
    with pytest.raises(UserError) as err:
        run_sweep(load_sweep(path), out)
    assert str(err.value) == held
    (tmp_path / "other").mkdir()
    other = make(tmp_path / "other", SIX.replace("seed = 89", "seed = 90"), HOVER)
    with pytest.raises(UserError) as err:
        run_sweep(load_sweep(other), out, resume=True)
    assert str(err.value) == f"{out}: --resume: its rows belong to a different sweep (the file or its scenario changed)"

    calls.clear()
    resumed = run_sweep(load_sweep(path), out, resume=True, on_row=on_row, batch=3)
    assert resumed.complete and calls == [(3, "completed", 6, 6)]
    assert [r["sample"] for r in resumed.rows] == list(range(6))
    with (out / "rows.csv").open() as f:
        assert sorted(int(r["sample"]) for r in csv.DictReader(f)) == list(range(6))

    (out / "sweep.json").unlink()  # rows whose sweep cannot be told
    with pytest.raises(UserError) as err:
        run_sweep(load_sweep(path), out)
    assert str(err.value) == held
    with pytest.raises(UserError, match="belong to a different sweep"):
        run_sweep(load_sweep(path), out, resume=True)

    with pytest.raises(UserError) as err:
        run_sweep(load_sweep(path), tmp_path / "big", max_flights=5)
    assert str(err.value) == (f"{path}: 6 samples x 1 controller = 6 flights, more than the 5 a sweep runs unless "
                              "told (--max-flights 6)")
    assert not (tmp_path / "big").exists()


@pytest.mark.extended  # in-process: the mutation runs keep it
def test_a_sweep_cuts_its_flights_into_parts_for_this_process_its_workers_or_a_cluster(tmp_path, monkeypatch):
    """What ``run_all`` is handed: in this process (one worker), a part per ``batch`` (one, for six flights of a
    batch of eight) with a cache of the sweep's own; on workers or a cluster, at least a part per worker, each
    worker with its own cache (None), and the cluster's address passed on; the plots titled with the sweep and its
    scenario."""
    import quadsim.batch.parallel as P
    import quadsim.outputs.sweep_plots as plots
    from quadsim.sim.build_cache import BuildCache

    path = make(tmp_path, SIX.replace("std = 0.9", "std = 0.1"), HOVER)
    handed, titles = [], []
    real_run_all, real_figures = P.run_all, plots.sweep_figures

    class Handed(Exception):
        pass

    def run_all(items, work, workers=1, on_result=None, cluster=None, order=None):
        handed.append(([len(i) for i in items], workers, cluster, dict(work.keywords)))
        if workers > 1 or cluster is not None:
            raise Handed  # what was handed is all this test reads
        return real_run_all(items, work, workers, on_result, cluster, order)

    def sweep_figures(rows, controllers, parameters, title):
        titles.append(title)
        return real_figures(rows, controllers, parameters, title)

    monkeypatch.setattr(P, "run_all", run_all)
    monkeypatch.setattr(plots, "sweep_figures", sweep_figures)
    sweep = load_sweep(path)
    assert run_sweep(sweep, tmp_path / "here", batch=8).complete
    (parts, workers, cluster, keywords) = handed[0]
    assert (parts, workers, cluster) == ([6], 1, None)  # six flights, at most eight at once: one part
    assert isinstance(keywords.pop("cache"), BuildCache) and keywords == {"threads": 1, "batch": 8}
    assert titles == [f"sweep {sweep.title} on {sweep.scenario.title}"]
    for given, expect in [({"workers": 2, "threads": 2}, ([3, 3], 2, None)),
                          ({"cluster": "tcp://127.0.0.1:1"}, ([6], 1, "tcp://127.0.0.1:1"))]:
        handed.clear()
        with pytest.raises(Handed):
            run_sweep(sweep, tmp_path / str(len(given)) / "out", **given)
        (parts, workers, cluster, keywords) = handed[0]
        assert (parts, workers, cluster) == expect and keywords == {"cache": None, "threads": given.get("threads", 1),
                                                                    "batch": 64}


@pytest.mark.extended  # in-process: the mutation runs keep it
def test_the_tasks_are_cut_into_parts_of_at_most_the_batch_each_with_its_share_of_every_controller():
    """``batches``: near-equal parts of at most ``batch`` (fewer tasks for flights of many samples, the memory
    bound of ``quadsim.batch.lockstep.groups.batch_limit``), at least one per worker, every parts-th task in each."""
    from quadsim.batch.sweep.run import batches

    todo = list(range(12))
    assert batches(todo, 2, 1, 1000) == [[0, 6], [1, 7], [2, 8], [3, 9], [4, 10], [5, 11]]
    assert batches(todo, 64, 1, 1000) == [todo]
    assert batches(todo[:5], 64, 2, 1000) == [[0, 2, 4], [1, 3]]
    assert batches(todo, 64, 1, 60_000) == [todo[0::2], todo[1::2]]  # 11 flights of 60 000 samples at most
    assert batches(todo[:1], 64, 4, 1000) == [[0]] and batches([], 64, 2, 1000) == []


@pytest.mark.extended  # in-process: the mutation runs keep it
def test_run_tasks_builds_its_flights_with_the_cache_it_is_given(tmp_path):
    """In this process the sweep hands its own cache: each flight's design is asked of it (a worker's cache is
    the worker's, ``worker_cache``); a refused sample's row is its refusal, the samples after it flown."""
    from quadsim.batch.sweep.plan import tasks
    from quadsim.batch.sweep.run import run_tasks
    from quadsim.sim.build_cache import BuildCache

    asked = []

    class Counting(BuildCache):
        def design(self, entry, ctx, build):
            asked.append(entry.name)
            return super().design(entry, ctx, build)

    rows = run_tasks(tasks(load_sweep(make(tmp_path, SIX, HOVER)))[:3], cache=Counting())
    assert asked == ["model3", "model3"]
    assert [r["status"] for r in rows] == ["completed", "error", "completed"]
    assert "plant.mass_scale: must be greater than 0" in rows[1]["reason"]


def test_two_workers_give_the_same_rows(serial, tmp_path):
    parallel = run_sweep(load_sweep(make(tmp_path)), tmp_path / "out", workers=2)
    assert key(parallel.rows) == key(serial.rows)
    assert numbers(parallel.rows) == pytest.approx(numbers(serial.rows), rel=1e-9, abs=1e-12)


@pytest.mark.extended  # in-process: the mutation runs keep it
def test_flights_flown_one_at_a_time_give_the_rows_of_the_batches(serial, tmp_path):
    """``--batch 1`` (every flight alone, ``quadsim.sim.loop``) against the default lockstep batches (``serial``):
    the same rows (the independent source of ``tests/test_lockstep.py``, at the level of the sweep's file)."""
    alone = run_sweep(load_sweep(make(tmp_path)), tmp_path / "out", batch=1)
    assert key(alone.rows) == key(serial.rows)
    assert numbers(alone.rows) == pytest.approx(numbers(serial.rows), rel=1e-9, abs=1e-12)


def test_a_dask_cluster_gives_the_same_rows(serial, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = run_sweep(load_sweep(make(tmp_path)), tmp_path / "out", cluster=cluster.scheduler_address)
    assert key(remote.rows) == key(serial.rows)
    assert numbers(remote.rows) == pytest.approx(numbers(serial.rows), rel=1e-9, abs=1e-12)


def test_a_sample_that_fails_is_recorded_and_the_sweep_completes(tmp_path):
    sweep = SWEEP.replace('distribution = "uniform"\nlow = 0.8\nhigh = 1.2',
                          'distribution = "normal"\nmean = 0.3\nstd = 0.5')  # some draws are negative masses
    result = run_sweep(load_sweep(make(tmp_path, sweep)), tmp_path / "out", workers=2)
    assert result.complete and len(result.rows) == 12
    errors = [r for r in result.rows if r["status"] == "error"]
    assert errors and all("plant.mass_scale: must be greater than 0" in r["reason"] for r in errors)
    assert all(r["plant.mass_scale"] <= 0 for r in errors)
    flown = [r for r in result.rows if r["status"] != "error"]
    assert flown and all(r["plant.mass_scale"] > 0 for r in flown)
    assert sum(s["error"] for s in summarize(result.rows, ["model3", "mpc"])) == len(errors)


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["ctrl-c", "sigterm"])
def test_an_interrupted_sweep_keeps_its_rows_and_resumes(serial, tmp_path, signum, code):
    """Ctrl-C, or SIGTERM (what schedulers send, exit 143), ends a sweep flying in lockstep batches (of two, so that
    rows land before the end) keeping the rows of its finished batches; --resume flies the rest, in batches again,
    to the rows of the same sweep flown without a stop (the ``serial`` one)."""
    sweep = make(tmp_path)
    out = tmp_path / "out"
    proc = quadsim_background("sweep", sweep, "--workers", "1", "--batch", "2", "--out", out)  # rows land in twos
    rows_file = out / "rows.csv"
    wait_for(lambda: rows_file.exists() and len(rows_file.read_text().splitlines()) >= 4, "three rows", 120)
    proc.send_signal(signum)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == code, stderr
    assert "interrupted after" in stderr and "--resume" in stderr
    kept = len(rows_file.read_text().splitlines()) - 1
    assert 3 <= kept < 12
    proc = cli("sweep", sweep, "--workers", "2", "--out", out)
    assert proc.returncode == 2 and "--resume" in proc.stderr  # nothing is overwritten by accident
    proc = quadsim("sweep", sweep, "--workers", "2", "--out", out, "--resume")
    assert proc.returncode == 0, proc.stderr
    assert f"12 flights on 2 workers in batches of up to 64; {kept} flown before, the rest now" in \
        proc.stderr.splitlines()[0]
    with rows_file.open() as f:
        rows = list(csv.DictReader(f))
    assert sorted((int(r["sample"]), r["controller"]) for r in rows) == [(i, c) for i in range(6)
                                                                        for c in ("model3", "mpc")]
    resumed = {(int(r["sample"]), r["controller"]): float(r["rmse_position"]) for r in rows}
    for r in serial.rows:
        assert resumed[(r["sample"], r["controller"])] == pytest.approx(r["rmse_position"], rel=1e-9)


@pytest.mark.extended  # in-process: the mutation runs keep it
@pytest.mark.parametrize("change, message", [
    (('"plant.mass_scale"', '"plant.mass_scal"'), "cannot vary 'plant.mass_scal' (did you mean 'plant.mass_scale'?)"),
    (('"model3", "mpc"', '"model3", "mcp"'), "controllers: unknown controller 'mcp' (did you mean 'mpc'?)"),
    (("low = 0.8\nhigh = 1.2", "low = 0.8"), "a uniform distribution needs high"),
    (("samples = 3", "samples = 0"), "samples: must be greater than or equal to 1"),
])
def test_bad_sweep_files_are_refused_with_the_key(tmp_path, change, message):
    path = make(tmp_path, SWEEP.replace(*change))
    with pytest.raises(UserError, match=None) as err:
        load_sweep(path)
    assert message in str(err.value) and str(path) in str(err.value)


@pytest.mark.extended  # in-process: the mutation runs keep it
def test_shipped_sweeps_load():
    from quadsim.resources import scenarios_dir

    for path in sorted((scenarios_dir() / "sweeps").glob("*.toml")):
        sweep = load_sweep(path)
        assert "mpc" in sweep.spec.controllers and len(sample_points(sweep.spec)) >= 10


@pytest.mark.extended  # in-process: the mutation runs keep it
def test_a_lost_flight_counts_as_a_failure_of_its_controller():
    """summarize counts each failed status (quadsim.sim.status.Status.failed) and errors; success is completion."""
    rows = [{"controller": "a", "status": s, "rmse_position": 0.01}
            for s in ("completed", "lost", "lost", "crashed", "diverged", "error", "completed")]
    (summary,) = summarize(rows, ["a"])
    assert (summary["lost"], summary["crashed"], summary["diverged"], summary["error"]) == (2, 1, 1, 1)
    assert summary["success_rate"] == pytest.approx(2 / 7)
    from quadsim.batch.sweep.output import FAILURES, summary_table
    from quadsim.sim.status import Status

    assert set(FAILURES) == {s.value for s in Status if s.failed} | {"error"}
    assert "lost" in summary_table([summary]).splitlines()[0]


def test_the_time_left_is_said_once_from_the_flights_measured(tmp_path):
    """Without a terminal (no bar), one line after the first flights: how many landed and the time left at the
    pace measured between them (not a guess made before any worker started)."""
    proc = quadsim("sweep", make(tmp_path), "--workers", "1", "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.startswith("quadsim: sweep")]
    assert lines[0].endswith("6 samples x 2 controllers = 12 flights on 1 worker in batches of up to 64")
    assert len(lines) == 2 and re.fullmatch(r"quadsim: sweep \S+: 5 of 12 flights; about \d+ s more at the pace "
                                            r"measured so far", lines[1]), lines


@pytest.mark.extended  # in-process: the mutation runs keep it
def test_a_run_whose_metrics_fail_is_an_error_row_naming_why(tmp_path, monkeypatch):
    """A flown run whose metrics cannot be computed is a row of the sweep too: ``error``, with the exception."""
    import quadsim.outputs.metrics as M
    from quadsim.batch.sweep.plan import tasks
    from quadsim.batch.sweep.run import run_tasks
    from quadsim.sim.build_cache import BuildCache

    def fails(run):
        raise ValueError("no samples to measure")

    monkeypatch.setattr(M, "metrics", fails)
    (row,) = run_tasks(tasks(load_sweep(make(tmp_path, SIX, HOVER)))[:1], cache=BuildCache())
    assert (row["sample"], row["status"], row["reason"]) == (0, "error", "ValueError: no samples to measure")


@pytest.mark.extended  # in-process: the mutation runs keep it
def test_a_flight_that_cannot_be_built_is_an_error_row_on_one_line(tmp_path, monkeypatch):
    """A flight whose building raises is a row of the sweep, not the sweep's end: its reason is the exception's
    type and message on one line (rows.csv is read line by line); the flights beside it fly."""
    import quadsim.sim.flight as F
    from quadsim.batch.sweep.plan import tasks
    from quadsim.batch.sweep.run import run_tasks
    from quadsim.sim.build_cache import BuildCache

    prepare = F.prepare_flight

    def fails_for_the_second(scenario, controller, cache=None):
        if scenario.plant.mass_scale > 1.4:
            raise RuntimeError("the vehicle file\ncannot be read")
        return prepare(scenario, controller=controller, cache=cache)

    monkeypatch.setattr(F, "prepare_flight", fails_for_the_second)
    rows = run_tasks([t for t in tasks(load_sweep(make(tmp_path, SIX, HOVER))) if not t.error], cache=BuildCache())
    assert [r["status"] for r in rows] == ["completed", "completed", "error", "completed"]  # 0.54, 1.27, 1.45, 0.79
    assert rows[2]["reason"] == "RuntimeError: the vehicle file cannot be read"
