"""The closed loop through the Python API: hover, step, determinism, metrics, and the gap between plants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import flown, scenario_file

from quadsim.outputs import metrics as M
from quadsim.scenario import load_scenario
from quadsim.sim.status import Status
from quadsim.vehicle import state as S


def test_hover_holds_within_millimetres_on_mujoco():
    run = flown("hover", plant="mujoco")
    assert run.status is Status.COMPLETED
    after = run.t >= 4.0  # take-off ends at 3 s
    z_err = np.abs(run.x[after, S.Z] - 1.0)
    assert z_err.max() < 2e-3
    assert np.abs(run.x[after][:, S.POSITION[:2]]).max() < 1e-3


def test_step_settles(tmp_path):
    run = flown("step", plant="mujoco")
    assert run.status is Status.COMPLETED
    settled = run.t >= 9.0  # 4 s after the 1 m step
    assert np.abs(run.x[settled, S.X] - 1.0).max() < 0.02
    assert np.abs(run.x[settled, S.XDOT]).max() < 0.05
    assert run.x[run.t < 5.0, S.X].max() < 0.01  # nothing moves before the step


def test_runs_are_deterministic_with_noise():
    sc = load_scenario("noisy").with_overrides(duration=6.0)
    a, b = flown(sc, plant="mujoco"), flown(sc, plant="mujoco")
    assert np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y) and np.array_equal(a.thrust, b.thrust)
    ma, mb = M.metrics(a), M.metrics(b)
    for timing in ("solve_time_ms", "wall_time_s", "realtime_factor"):
        ma.pop(timing), mb.pop(timing)
    assert ma == mb
    c = flown(sc, plant="mujoco", seed=5)
    assert not np.array_equal(a.y, c.y)  # another seed, other noise


def test_linear_plant_flatters_the_design_on_the_figure_eight():
    """Mismatch is visible: the same model 3 tracks the figure-eight several times better on its own design model."""
    lin = M.rmse(flown("figure8", plant="linear"))["position"]
    mj = M.rmse(flown("figure8", plant="mujoco"))["position"]
    assert mj < 1e-3  # still sub-millimetre on rigid-body physics with feed-forward
    assert mj > 3.0 * lin


def test_metrics_follow_from_the_arrays():
    run = flown("hover", plant="linear")
    m = M.metrics(run)
    err = run.x[:, S.Z] - run.x_ref[:, S.Z]
    assert m["rmse"]["z"] == pytest.approx(np.sqrt(np.mean(err**2)))
    assert m["max_abs_error"]["z"] == pytest.approx(np.abs(err).max())
    assert set(m["rmse"]) == {"x", "y", "z", "psi", "position"} and run.referenced == ("x", "y", "z", "psi")
    assert m["saturation_fraction"] == 0.0 and m["status"] == "completed" and m["duration_s"] == pytest.approx(10.0)
    # hovering at the trim thrust, momentum theory gives 4 (mg/4)^1.5 / sqrt(2 rho A) watts (Eq. 2.24)
    v = run.vehicle
    hover_power = 4 * (0.68 * 9.81 / 4) ** 1.5 / math.sqrt(2 * v.air_density * v.rotor_disc_area)
    assert m["energy_J"] == pytest.approx(hover_power * 10.0, rel=0.01)
    for key in ("scenario", "controller", "plant", "seed", "physics_dt", "control_rate", "final_position_error_m",
                "max_tilt_deg", "rotor_thrust_min_N", "rotor_thrust_max_N", "thrust_variation_N", "estimate_rmse",
                "solve_time_ms", "wall_time_s", "realtime_factor"):
        assert key in m


def test_an_upside_down_start_is_a_crash_with_its_samples_kept(tmp_path):
    path = scenario_file(tmp_path, """
        duration = 5.0
        [reference]
        waypoints = [ { t = 0.0, x = 0.0, z = 2.0 } ]
        [initial]
        attitude_offset = [3.0, 0.0, 0.0]
        """)
    run = flown(path, plant="nonlinear")
    assert run.status is Status.CRASHED and "tilted past 90 degrees" in run.reason
    assert run.samples == 1 and M.metrics(run)["status"] == "crashed"  # the upside-down state itself is kept
    assert M.metrics(run)["max_tilt_deg"] > 90.0


def test_a_hard_landing_on_mujoco_is_a_crash(tmp_path):
    path = scenario_file(tmp_path, """
        duration = 5.0
        [plant]
        thrust_scale = 0.2   # far too weak to hover: falls from 3 m
        [reference]
        waypoints = [ { t = 0.0, x = 0.0, z = 3.0 } ]
        """)
    run = flown(path, plant="mujoco")
    assert run.status is Status.CRASHED and "touched down" in run.reason
    assert 0.5 < run.flown_s < 1.5 and run.samples == len(run.x) == len(run.thrust)
