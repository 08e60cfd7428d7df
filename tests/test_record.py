"""Recordings, plots and replay: read the files back and check them against the run that made them."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest
from helpers import quadsim, quadsim_background, scenario_file
from matplotlib.image import imread
from rrd import blueprints, read_recording, series

pytestmark = pytest.mark.xdist_group("record")  # one worker: the module's step run flown once


@pytest.fixture(scope="module")
def step_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("step")
    proc = quadsim("run", "step", "--controller", "model5", "--out", out)
    assert proc.returncode == 0, proc.stderr
    return out, json.loads((out / "metrics.json").read_text()), read_recording(out / "recording.rrd")


GROUPS = ("position", "velocity", "attitude", "rate")


def test_recording_has_the_documented_entities_and_timelines(step_run):
    out, m, rec = step_run
    expected = {"/world/quad", "/world/quad/thrust", "/world/quad/rotors", "/world/quad/arms", "/world/path",
                "/world/reference", "/world/floor", "/controller/solve_time_ms", "/controller/saturated",
                "/controller/fallbacks", "/control", "/rotor/thrust", "/reference/position"}
    expected |= {f"/state/{g}" for g in GROUPS} | {f"/estimate/{g}" for g in GROUPS}
    assert expected <= set(rec)
    assert "/wind/force" not in rec  # the step has no wind: nothing to draw
    assert "sim_time" in rec["/state/position"] and {"sim_time", "step"} <= set(rec["/control"])
    assert "Transform3D:quaternion" in rec["/world/quad"] and "Transform3D:translation" in rec["/world/quad"]
    assert blueprints(out / "recording.rrd")  # a default layout is stored in the file


def test_recorded_series_reproduce_the_metrics(step_run):
    _, m, rec = step_run
    t, position = series(rec, "/state/position")
    t_ref, reference = series(rec, "/reference/position")  # the referenced axes: x, y, z in that order
    assert len(t) == round(12.0 / 0.01) and np.array_equal(t, t_ref)
    x, x_ref = position[:, 0], reference[:, 0]
    assert np.sqrt(np.mean((x - x_ref) ** 2)) == pytest.approx(m["rmse"]["x"], rel=1e-9)
    assert np.abs(x - x_ref).max() == pytest.approx(m["max_abs_error"]["x"], rel=1e-9)
    t_u, thrust = series(rec, "/rotor/thrust")
    assert len(t_u) == round(12.0 * 10)  # model 5 updates at 10 Hz: one row per update
    assert thrust.min() == pytest.approx(m["rotor_thrust_min_N"], abs=1e-12)
    assert thrust.max() == pytest.approx(m["rotor_thrust_max_N"], abs=1e-12)


def test_quaternions_are_xyzw_and_match_the_attitude(step_run):
    _, _, rec = step_run
    quats = np.array([q for c in rec["/world/quad"]["Transform3D:quaternion"] for q in c.to_pylist()]).reshape(-1, 4)
    t_pose = np.concatenate([np.asarray(c.cast("int64")) for c in rec["/world/quad"]["sim_time"]]) * 1e-9
    t, attitude = series(rec, "/state/attitude")
    theta = attitude[np.searchsorted(t, t_pose), 1]  # the state at the pose's times (poses are logged at 20 Hz)
    assert np.median(np.diff(t_pose)) == pytest.approx(0.05)
    # pure pitch: (x, y, z, w) = (0, sin(theta/2), 0, cos(theta/2)) up to the small roll and yaw of the flight
    k = int(np.argmax(np.abs(theta)))
    assert abs(theta[k]) > 0.1
    assert quats[k, 1] == pytest.approx(np.sin(theta[k] / 2), abs=0.02)
    assert quats[k, 3] == pytest.approx(np.cos(theta[k] / 2), abs=0.02)


def test_a_run_and_a_compare_write_their_plots(step_run, tmp_path):
    """The PNGs exist, are the size of their panels (``quadsim.outputs.plots``) and are not blank canvases."""
    from quadsim.outputs.plots import DPI, ROW_IN, WIDTH_IN

    out, m, _ = step_run
    img = imread(out / "tracking.png")
    rows = len(m["referenced"]) + 1  # one per referenced axis, plus rotor thrusts
    assert img.shape[1] == WIDTH_IN * DPI and img.shape[0] > rows * ROW_IN * DPI
    assert img[..., :3].std() > 0.05
    proc = quadsim("compare", "hover", "--controllers", "model3,mpc", "--plants", "linear,mujoco", "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    img = imread(tmp_path / "compare.png")
    assert img.shape[1] == WIDTH_IN * DPI and img.shape[0] > 4 * ROW_IN * DPI and img[..., :3].std() > 0.05
    rec = read_recording(tmp_path / "compare.rrd")
    for c in ("model3", "mpc"):
        for p in ("linear", "mujoco"):
            assert f"/runs/{c}/{p}/state/position" in rec and f"/runs/{c}/{p}/world/quad" in rec
            assert f"/runs/{c}/{p}/estimate/position" not in rec  # a comparison keeps what is compared
    t, position = series(rec, "/runs/mpc/mujoco/state/position")
    assert position[-1, 2] == pytest.approx(1.0, abs=1e-3) and t[-1] == pytest.approx(9.99)


def test_a_crashed_run_exits_3_and_leaves_metrics_and_a_recording_that_loads(tmp_path):
    path = scenario_file(tmp_path, """
        duration = 5.0
        [plant]
        thrust_scale = 0.2
        [reference]
        waypoints = [ { t = 0.0, z = 3.0 } ]
        """)
    proc = quadsim("run", path, "--out", tmp_path / "out")
    assert proc.returncode == 3
    assert "cannot fly" in proc.stderr  # warned before the flight
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["status"] == "crashed" and m["duration_s"] < 5.0
    rec = read_recording(tmp_path / "out" / "recording.rrd")
    t, position = series(rec, "/state/position")
    assert 0.5 < t[-1] < 1.5 and position[0, 2] == pytest.approx(3.0)
    assert "/outcome" in rec


def test_an_interrupted_run_stops_within_a_second_writes_and_loads(tmp_path):
    """Ctrl-C during a long run: the flight stops within a second of flight time (measured from the progress line
    read just before the signal, at the run's own real-time factor), exit 130, and what was flown is written."""
    path = scenario_file(tmp_path, """
        duration = 1200.0
        [reference]
        waypoints = [ { t = 0.0, x = 0.0, z = 0.0 }, { t = 10.0, z = 1.0 } ]
        """)
    proc = quadsim_background("run", path, "--out", tmp_path / "out")
    line = proc.stderr.readline()  # without a terminal, a long run says each tenth flown
    assert line.startswith("quadsim: model3 on mujoco: 120 of 1200 s flown"), line
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["status"] == "interrupted" and 120 <= m["duration_s"] < 1200
    assert (m["duration_s"] - 120) / m["realtime_factor"] < 1.0  # s of wall time from the line to the stop
    t, _ = series(read_recording(tmp_path / "out" / "recording.rrd"), "/state/position")
    assert t[-1] == pytest.approx(m["duration_s"] - 0.01, abs=0.02)
    assert not [p for p in os.listdir(tmp_path / "out") if p.endswith(".tmp")]


def test_replay_without_a_display_says_what_works(tmp_path, step_run):
    out, _, _ = step_run
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-m", "quadsim", "replay", str(out / "recording.rrd")], capture_output=True,
                          text=True, env=env, timeout=60)
    assert proc.returncode == 1 and proc.stderr.count("\n") == 1
    assert "no display" in proc.stderr and "--web" in proc.stderr and "rrd print" in proc.stderr
    proc = quadsim("replay", tmp_path / "missing.rrd")
    assert proc.returncode == 2 and "no such recording" in proc.stderr


def test_live_viewer_is_refused_without_a_display(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-m", "quadsim", "run", "hover", "--viewer", "--out", str(tmp_path)],
                          capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 2 and "--viewer needs a display" in proc.stderr
    assert not (tmp_path / "metrics.json").exists()


def test_replay_web_prints_its_url_serves_on_localhost_and_names_a_port_in_use(tmp_path, step_run):
    """The URL printed is the page served (fetched here from this machine's loopback only); a second replay on the
    same port is refused in one line naming the port and the flag."""
    import socket
    import urllib.request

    from helpers import wait_for

    out, _, _ = step_run
    with socket.socket() as probe:  # a port nothing listens on, for this test
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "quadsim", "replay", "--web", "--port", str(port),
                             str(out / "recording.rrd")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith(f"serving {out / 'recording.rrd'} at http://localhost:{port}/?url=rerun%2Bhttp"), line
        url = line.split(" at ", 1)[1].split(" ", 1)[0]

        def page() -> bool:
            try:
                with urllib.request.urlopen(url.replace("localhost", "127.0.0.1"), timeout=2) as response:
                    return response.status == 200
            except OSError:
                return False

        wait_for(page, "the web viewer's page", 60)
        second = quadsim("replay", "--web", "--port", port, out / "recording.rrd")
        assert second.returncode == 2
        assert second.stderr.strip() == f"quadsim: error: --port: 127.0.0.1:{port}: in use; choose another"
        with socket.socket() as other:  # bound to loopback only: this machine's other addresses are not served
            other.settimeout(1)
            assert other.connect_ex(("127.0.0.2", port)) != 0
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.communicate(timeout=60)
    assert quadsim("replay", "--port", "9090", out / "recording.rrd").stderr.strip() == \
        "quadsim: error: --port: only with --web"
