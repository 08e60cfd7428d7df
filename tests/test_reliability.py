"""Faults and bad input end to end: divergence, interrupts, atomic writes, refused designs, determinism."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from helpers import busy_workers, quadsim, quadsim_background, scenario_file, wait_for
from rrd import read_recording, series

from quadsim.errors import PlantFault
from quadsim.sim.plant import MujocoPlant
from quadsim.sim.status import Status

TIMINGS = ("solve_time_ms", "wall_time_s", "realtime_factor")


def test_a_runaway_flight_is_diverged_with_exit_3_and_valid_artifacts(tmp_path):
    path = scenario_file(tmp_path, """
        duration = 5.0
        [reference]
        waypoints = [ { t = 0.0, x = 0.0, z = 1.0 } ]
        [wind]
        force = [900000.0, 0.0, 0.0]   # N: no vehicle holds this
        """)
    proc = quadsim("run", path, "--plant", "linear", "--out", tmp_path / "out")
    assert proc.returncode == 3, proc.stderr
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["status"] == "diverged" and "finite range" in m["reason"] and m["duration_s"] < 5.0
    t, x = series(read_recording(tmp_path / "out" / "recording.rrd"), "/state/position")
    assert len(t) == round(m["duration_s"] / 0.01) and np.isfinite(x).all()
    assert (tmp_path / "out" / "tracking.png").stat().st_size > 10_000


def test_mujoco_instability_is_a_divergence(vehicle_path):
    plant = MujocoPlant(vehicle_path)
    x0 = np.zeros(12)
    x0[4] = 1.0
    plant.reset(x0, np.full(4, 1.6677))
    plant.data.qvel[3] = np.nan  # what an unstable integration produces
    with pytest.raises(PlantFault) as fault:
        plant.advance(np.full(4, 1.6677), 5)
    assert fault.value.status is Status.DIVERGED and "MuJoCo reported" in fault.value.reason


def test_interrupted_compare_keeps_the_runs_flown(tmp_path):
    path = scenario_file(tmp_path, """
        duration = 600.0
        [reference]
        waypoints = [ { t = 0.0, x = 0.0, z = 1.0 } ]
        """)
    out = tmp_path / "out"
    proc = quadsim_background("compare", path, "--controllers", "model3,model4,model6", "--plants", "linear",
                              "--workers", "1", "--out", out)
    progress = []
    for line in proc.stderr:  # without a terminal, compare says each flight as it lands
        progress.append(line)
        if "(1/3)" in line:
            break
    size_after_first = next(out.glob(".compare.rrd.*.tmp")).stat().st_size
    assert progress and "model3 on linear: completed (1/3)" in progress[-1], progress
    (recording,) = out.glob(".compare.rrd.*.tmp")
    wait_for(lambda: recording.stat().st_size > size_after_first + 10_000, "the second flight to stream", 60)
    proc.send_signal(signal.SIGINT)  # the second flight is in the air
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    doc = json.loads((out / "compare.json").read_text())
    statuses = [r["status"] for r in doc["runs"]]
    assert 1 < len(statuses) <= 3 and statuses[-1] == "interrupted"
    assert all(s == "completed" for s in statuses[:-1])
    rec = read_recording(out / "compare.rrd")  # loads, with the interrupted run's samples so far
    t, _ = series(rec, f"/runs/{doc['runs'][-1]['controller']}/linear/state/position")
    assert t[-1] == pytest.approx(doc["runs"][-1]["duration_s"] - 0.01, abs=0.02)


@pytest.mark.xdist_group("pools")  # starts a pool or a cluster of its own (pyproject.toml's addopts)
def test_interrupted_parallel_compare_stops_its_workers_promptly(tmp_path):
    """Ctrl-C with two flights in the air on two workers: the first interrupted flight lands within two seconds
    and three progress ticks (the workers stop at their next tick, 1 % of a flight: 0.2 s here on a quiet machine,
    at the flights' own pace on a loaded one; the rest is the Run coming back through the pool), exit 130, the
    runs flown are written."""
    path = scenario_file(tmp_path, """
        duration = 1500.0
        [reference]
        waypoints = [ { t = 0.0, x = 0.0, z = 1.0 } ]
        """)
    out = tmp_path / "out"
    proc = quadsim_background("compare", path, "--controllers", "model3,model4", "--plants", "nonlinear,mujoco",
                              "--workers", "2", "--no-recording", "--out", out)
    wait_for(lambda: busy_workers(proc.pid) >= 2, "two flights in the air", 120)
    proc.send_signal(signal.SIGINT)
    stopped = time.monotonic()
    landed = None
    for line in proc.stderr:  # without a terminal, compare says each flight as it lands
        if "interrupted" in line:
            landed = time.monotonic() - stopped
            break
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    runs = json.loads((out / "compare.json").read_text())["runs"]
    tick_s = 0.01 * 1500.0 / min(r["realtime_factor"] for r in runs)  # a progress tick's wall time, as flown
    assert landed is not None and landed < 2.0 + 3 * tick_s, (landed, tick_s)
    statuses = [r["status"] for r in runs]
    assert "interrupted" in statuses and set(statuses) <= {"completed", "interrupted"}


def test_a_killed_write_leaves_the_previous_file_intact(tmp_path):
    target = tmp_path / "metrics.json"
    target.write_text('{"previous": true}\n')
    writer = textwrap.dedent(f"""
        import time
        from pathlib import Path
        from quadsim.outputs.artifacts import atomic_write

        def slow(tmp):
            with open(tmp, "w") as f:
                for i in range(10_000):
                    f.write("x" * 1000)
                    f.flush()
                    time.sleep(0.001)  # a slow writer (a network disk), not a wait

        atomic_write(Path({str(target)!r}), slow)
        """)
    proc = subprocess.Popen([sys.executable, "-c", writer])
    wait_for(lambda: any(p.stat().st_size > 10_000 for p in tmp_path.glob(".metrics.json.*.tmp")),
             "the write to be under way", 60)
    proc.kill()  # SIGKILL: no cleanup runs
    proc.wait(timeout=30)
    assert json.loads(target.read_text()) == {"previous": True}
    leftovers = [p.name for p in tmp_path.iterdir() if p != target]
    assert leftovers and all(n.startswith(".metrics.json.") and n.endswith(".tmp") for n in leftovers)


def test_a_refused_run_leaves_the_output_folder_untouched(tmp_path):
    out = tmp_path / "out"
    assert quadsim("run", "hover", "--plant", "linear", "--out", out).returncode == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    proc = quadsim("run", "hover", "--plant", "linear", "--option", "max_position=-1", "--out", out)
    assert proc.returncode == 2
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_impossible_designs_are_refused_before_the_flight(tmp_path):
    proc = quadsim("run", "hover", "--controller", "model6", "--option", "horizon=1", "--option", "terminal='stage'",
                   "--option", "weights='thesis'", "--out", tmp_path / "o")
    assert proc.returncode == 2 and "design failed" in proc.stderr and "does not stabilise" in proc.stderr
    assert proc.stderr.count("\n") == 1 and not (tmp_path / "o").exists()
    proc = quadsim("run", "hover", "--option", "r=[1.0, 1.0]", "--out", tmp_path / "o")
    assert proc.returncode == 2 and "r needs 4 entries" in proc.stderr


def test_runs_are_deterministic_across_processes(tmp_path):
    docs = []
    for i in range(2):
        proc = quadsim("run", "noisy", "--controller", "model5", "--no-recording", "--out", tmp_path / str(i))
        assert proc.returncode == 0, proc.stderr
        m = json.loads((tmp_path / str(i) / "metrics.json").read_text())
        docs.append({k: v for k, v in m.items() if k not in TIMINGS})
    assert docs[0] == docs[1]
