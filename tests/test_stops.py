"""A stop at any moment (SIGINT or SIGTERM, from start-up to the last file written) leaves, for ``quadsim run``,
``compare`` and ``sweep``, the complete files of what was flown or none: never a temporary file, never a file cut
short; and a sweep stopped on a Dask cluster stops the flights it has in the air there.

How the moments are found: each is a condition watched from outside the command, never a sleep: at once (the
interpreter still starting, the same for every command), a library mapped into the process (``/proc/PID/maps``:
MuJoCo, rerun's bindings, in the order quadsim imports them), a file appearing in the output folder (the recording's temporary file, the plot's, the summary),
or a line the command has written to its standard error (a flight landed, a tenth flown). The signal is sent the
moment the condition is seen (polled every 20 ms). Signals alternate between SIGINT and SIGTERM from one moment to
the next.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import processes, scenario_file, wait_for
from matplotlib.image import imread
from rrd import read_recording

LONG = """
    duration = 3000.0
    [reference]
    waypoints = [ { t = 0.0, x = 0.0, y = 0.0, z = 1.0, psi = 0.0 } ]
    """
SHORT = LONG.replace("3000.0", "1.0")
SWEEP = """
    scenario = "base.toml"
    controllers = ["model3"]
    samples = 2
    [vary."plant.mass_scale"]
    distribution = "uniform"
    low = 0.9
    high = 1.1
    """

FILES = {"run": {"metrics.json", "tracking.png", "recording.rrd"},
         "compare": {"compare.json", "compare.png", "compare.rrd"}}
"""The files of a run and of a compare: all of them, or none."""
SWEEP_START = {"sweep.json", "rows.csv"}
SWEEP_TABLES = {"summary.json", "summary.csv", "rows.parquet"}
SWEEP_PLOTS = {"rmse_vs_parameters.png"}
"""A sweep's files: those it writes before its first flight (its rows are kept for --resume), and those it writes
when it ends, also when stopped: its summary and tables (the summary says whether it is complete), and its plot
where it has rows to plot (one swept parameter: one plot)."""


def _mapped(pid: int, library: str) -> bool:
    try:
        return library in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def _temporary(out: Path, name: str) -> bool:
    return out.is_dir() and any(out.glob(f".{name}.*.tmp"))


def _said(err: Path, text: str) -> bool:
    return err.exists() and text in err.read_text()


# (command, moment name, scenario, condition(pid, out, stderr file)), each a moment of start-up, flight or writing
MOMENTS = [
    ("run", "at once", LONG, lambda pid, out, err: True),
    ("run", "MuJoCo loaded", LONG, lambda pid, out, err: _mapped(pid, "libmujoco")),
    ("run", "recording opened", LONG, lambda pid, out, err: _temporary(out, "recording.rrd")),
    ("run", "rerun loaded", LONG, lambda pid, out, err: _mapped(pid, "rerun_bindings")),
    ("run", "a tenth flown", LONG, lambda pid, out, err: _said(err, "of 3000 s flown")),
    ("run", "plot being written", SHORT, lambda pid, out, err: _temporary(out, "tracking.png")),
    ("compare", "MuJoCo loaded", LONG, lambda pid, out, err: _mapped(pid, "libmujoco")),
    ("compare", "recording opened", LONG, lambda pid, out, err: _temporary(out, "compare.rrd")),
    ("compare", "a flight landed", LONG.replace("3000.0", "300.0"), lambda pid, out, err: _said(err, "(1/4)")),
    ("compare", "plot being written", SHORT, lambda pid, out, err: _temporary(out, "compare.png")),
    ("sweep", "MuJoCo loaded", LONG, lambda pid, out, err: _mapped(pid, "libmujoco")),
    ("sweep", "rows begun", LONG, lambda pid, out, err: (out / "rows.csv").exists()),
    ("sweep", "a row landed", LONG.replace("3000.0", "60.0"),
     lambda pid, out, err: (out / "rows.csv").exists() and len((out / "rows.csv").read_text().splitlines()) >= 2),
    ("sweep", "summary being written", SHORT, lambda pid, out, err: (out / "summary.json").exists()),
]


def _command(kind: str, folder: Path, out: Path) -> list[str]:
    if kind == "run":
        return ["run", str(folder / "base.toml"), "--plant", "linear", "--out", str(out)]
    if kind == "compare":
        return ["compare", str(folder / "base.toml"), "--controllers", "model3,model4", "--plants", "linear,mujoco",
                "--workers", "1", "--out", str(out)]
    return ["sweep", str(scenario_file(folder, SWEEP, "sweep.toml")), "--workers", "1", "--out", str(out)]


def _assert_complete_or_none(kind: str, out: Path) -> None:
    """No temporary file; every file there is whole (it parses, loads or reads back); the set is all or none."""
    names = {p.name for p in out.iterdir()} if out.exists() else set()
    assert not [n for n in names if n.endswith(".tmp")], names
    for name in names:
        path = out / name
        if name.endswith(".json"):
            json.loads(path.read_text())
        elif name.endswith(".png"):
            assert imread(path).size > 0
        elif name.endswith(".rrd"):
            read_recording(path)
        elif name.endswith(".csv"):
            with path.open() as f:
                rows = list(csv.reader(f))
            assert rows and all(len(r) == len(rows[0]) for r in rows), name  # a header, and no row cut short
    if kind == "sweep":
        assert names in (set(), SWEEP_START, SWEEP_START | SWEEP_TABLES, SWEEP_START | SWEEP_TABLES | SWEEP_PLOTS), names
    else:
        assert names in (set(), FILES[kind]), names


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "moment", "scenario", "condition"), MOMENTS,
                         ids=[f"{k}-{m.replace(' ', '-')}" for k, m, _, _ in MOMENTS])
def test_a_stop_at_any_moment_leaves_complete_files_or_none(tmp_path, kind, moment, scenario, condition):
    signum = (signal.SIGINT, signal.SIGTERM)[MOMENTS.index((kind, moment, scenario, condition)) % 2]
    scenario_file(tmp_path, scenario, "base.toml")
    out, err = tmp_path / "out", tmp_path / "stderr.txt"
    with err.open("w") as stderr:
        proc = subprocess.Popen([sys.executable, "-m", "quadsim", *_command(kind, tmp_path, out)],
                                stdout=subprocess.DEVNULL, stderr=stderr, start_new_session=True)
    try:
        wait_for(lambda: condition(proc.pid, out, err) or proc.poll() is not None, f"{kind}: {moment}", 120)
        assert proc.poll() is None, f"{kind} ended before the moment '{moment}': {err.read_text()[-1500:]}"
        proc.send_signal(signum)
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = err.read_text()
    assert "Traceback" not in text or moment == "at once", text  # before quadsim's handlers: Python's own
    _assert_complete_or_none(kind, out)
    wait_for(lambda: not [p for p, (state, _, group) in processes().items() if group == proc.pid and state != "Z"],
             "every process of the command to exit", 30)


CLUSTER_SWEEP = """
    scenario = "long.toml"
    controllers = ["model3"]
    samples = 1
    [vary."plant.mass_scale"]
    distribution = "uniform"
    low = 0.9
    high = 1.1
    """


@pytest.mark.slow
@pytest.mark.xdist_group("pools")  # starts a cluster of its own (pyproject.toml's addopts)
def test_a_sweep_stopped_on_a_dask_cluster_stops_its_flight_in_the_air(tmp_path):
    """A one-thread Dask worker flying a 20000 s hover (minutes of flight) for a sweep that is then stopped by
    SIGTERM (SIGINT takes the same path: both are a KeyboardInterrupt in the sweep's process): the worker is free
    again within a minute (a task submitted after the stop runs), because the flight read the run's stop flag and
    ended. Cancelling its future alone, as before, left the worker flying it to the end."""
    signum = signal.SIGTERM
    distributed = pytest.importorskip("distributed")
    scenario_file(tmp_path, LONG.replace("3000.0", "20000.0"), "long.toml")
    sweep = scenario_file(tmp_path, CLUSTER_SWEEP, "sweep.toml")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as c, \
            distributed.Client(c) as client:
        err = tmp_path / "stderr.txt"
        with err.open("w") as stderr:
            proc = subprocess.Popen([sys.executable, "-m", "quadsim", "sweep", str(sweep), "--cluster",
                                     c.scheduler_address, "--out", str(tmp_path / "out")],
                                    stdout=subprocess.DEVNULL, stderr=stderr, start_new_session=True)
        try:
            wait_for(lambda: any(client.processing().values()), "the flight on the cluster's worker", 120)
            proc.send_signal(signum)
            assert proc.wait(timeout=120) == 128 + signum, err.read_text()
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        # the worker's one thread takes this only once the flight has let it go
        assert client.submit(os.getpid, pure=False).result(timeout=60) > 0
    assert "interrupted after" in err.read_text()
