"""Every number of metrics.json recomputed here from the run's arrays, by the definitions docs/results.md and the
metrics' docstrings give (written out again with plain numpy, not by calling quadsim.outputs.metrics' helpers).

Two runs make every branch count: model 5 on the noisy flight (noise, an estimate, a turn of the yaw reference
across +/-pi) and the MPC on a windy figure-eight (saturation, fallback counter, solver times).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import first_samples, flown

from quadsim.outputs.metrics import metrics
from quadsim.scenario import load_scenario
from quadsim.vehicle import state as S


def _wrapped(d: np.ndarray) -> np.ndarray:
    return (d + math.pi) % (2 * math.pi) - math.pi


@pytest.fixture(scope="module", params=["noisy-model5", "figure8-mpc"])
def run(request):
    if request.param == "noisy-model5":
        scenario = load_scenario("noisy").with_overrides(duration=12.0, reference={
            "interpolation": "smooth", "waypoints": [{"t": 0.0, "x": 0.0, "y": 0.0, "z": 1.0, "psi": 3.0},
                                                     {"t": 8.0, "x": 1.0, "psi": 3.6}]})
        return flown(scenario, controller="model5", plant="nonlinear")
    scenario = load_scenario("figure8_fast").with_overrides(duration=8.0, wind={"force": [0.4, -0.3, 0.0]})
    return flown(scenario, controller="mpc", plant="mujoco")


def test_tracking_errors(run):
    m = metrics(run)
    errors = {}
    for axis in run.referenced:
        i = {"x": S.X, "y": S.Y, "z": S.Z, "phi": S.PHI, "theta": S.THETA, "psi": S.PSI}[axis]
        e = run.x[:, i] - run.x_ref[:, i]
        errors[axis] = _wrapped(e) if axis == "psi" else e
        assert m["rmse"][axis] == pytest.approx(np.sqrt(np.mean(errors[axis] ** 2)), rel=1e-12, abs=1e-15)
        assert m["max_abs_error"][axis] == pytest.approx(np.abs(errors[axis]).max(), rel=1e-12, abs=1e-15)
    position = np.stack([errors[a] for a in ("x", "y", "z")], axis=1)
    norm = np.linalg.norm(position, axis=1)
    assert m["rmse"]["position"] == pytest.approx(np.sqrt(np.mean(norm**2)), rel=1e-12)
    assert m["max_abs_error"]["position"] == pytest.approx(norm.max(), rel=1e-12)
    assert m["final_position_error_m"] == pytest.approx(norm[-1], rel=1e-12)
    assert m["rmse"]["position"] > 1e-4  # a flight with errors to score


def test_attitude_thrust_and_energy(run):
    m = metrics(run)
    tilt = np.degrees(np.arccos(np.cos(run.x[:, S.PHI]) * np.cos(run.x[:, S.THETA])))
    assert m["max_tilt_deg"] == pytest.approx(tilt.max(), rel=1e-12)
    assert m["rotor_thrust_min_N"] == run.thrust.min() and m["rotor_thrust_max_N"] == run.thrust.max()
    v = run.vehicle
    power = (np.clip(run.thrust, 0, None) ** 1.5).sum(axis=1) / math.sqrt(2 * v.air_density * math.pi * v.rotor_radius**2)
    assert m["energy_J"] == pytest.approx(power.sum() * run.sample_dt, rel=1e-12)
    updates = run.thrust[run.update_rows]
    assert m["thrust_variation_N"] == pytest.approx(np.abs(np.diff(updates, axis=0)).mean(), rel=1e-12)
    assert m["saturation_fraction"] == pytest.approx(run.saturated.mean(), abs=1e-15)
    assert m["duration_s"] == pytest.approx(run.samples * run.sample_dt) and m["control_rate"] == run.control_rate_hz


def test_estimates_measurements_and_timing(run):
    m = metrics(run)
    rows = run.update_rows

    def rms_3d(values, index, wrap_last=False):
        d = values[rows][:, index] - run.x[rows][:, index]
        if wrap_last:
            d[:, 2] = _wrapped(d[:, 2])
        return np.sqrt(np.mean(np.sum(d**2, axis=1)))

    assert m["measurement_rmse"]["position"] == pytest.approx(rms_3d(run.y, S.POSITION), rel=1e-12, abs=1e-15)
    assert m["measurement_rmse"]["attitude"] == pytest.approx(rms_3d(run.y, S.ATTITUDE, True), rel=1e-12, abs=1e-15)
    if run.estimate is not None:
        assert m["estimate_rmse"]["position"] == pytest.approx(rms_3d(run.estimate, S.POSITION), rel=1e-12)
        assert m["estimate_rmse"]["attitude"] == pytest.approx(rms_3d(run.estimate, S.ATTITUDE, True), rel=1e-12)
        if m["measurement_rmse"]["position"] > 0:  # a filter on noisy sensors does better than the sensors
            assert 0 < m["estimate_rmse"]["position"] < m["measurement_rmse"]["position"]
    else:
        assert m["estimate_rmse"] is None
    ms = run.solve_time_s * 1e3
    assert m["solve_time_ms"] == pytest.approx({"median": np.median(ms), "p99": np.percentile(ms, 99),
                                                "max": ms.max()}, rel=1e-12)
    assert m["realtime_factor"] == pytest.approx(run.samples * run.sample_dt / run.wall_time_s, rel=1e-12)
    assert m["status"] == str(run.status) and m["referenced"] == list(run.referenced)


DOCUMENTED_KEYS = {
    "scenario", "vehicle", "controller", "plant", "status", "reason", "seed", "duration_s", "requested_duration_s",
    "physics_dt", "control_rate", "referenced", "rmse", "max_abs_error", "final_position_error_m", "max_tilt_deg",
    "rotor_thrust_min_N", "rotor_thrust_max_N", "saturation_fraction", "thrust_variation_N", "estimate_rmse",
    "measurement_rmse", "energy_J", "battery", "solve_time_ms", "wall_time_s", "realtime_factor",
}
"""The keys of metrics.json (docs/results.md; controllers add their own counters, e.g. mpc_fallbacks)."""


def test_the_document_has_its_documented_keys_and_values(run):
    m = metrics(run)
    assert DOCUMENTED_KEYS <= set(m) and set(m) - DOCUMENTED_KEYS == set(run.controller_stats)
    assert (m["scenario"], m["controller"], m["plant"], m["seed"]) == (run.scenario, run.controller, run.plant,
                                                                        run.seed)
    assert m["vehicle"] == run.vehicle_name == "hummingbird"
    assert m["reason"] == run.reason and m["requested_duration_s"] == run.duration_s
    assert m["physics_dt"] == run.physics_dt and m["wall_time_s"] == run.wall_time_s


def test_a_run_without_samples_scores_nan_not_an_error(run):
    """A flight stopped before its first sample (Ctrl-C at take-off) still has a metrics document, with every key:
    NaN where there is nothing to score, and a real-time factor of infinity for no wall time at all."""
    import dataclasses
    import warnings

    empty = dataclasses.replace(first_samples(run, 0), wall_time_s=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing to score is said as NaN, not as numpy's "mean of empty slice"
        m = metrics(empty)
    assert m["duration_s"] == 0.0 and "position" not in m["rmse"] and "position" not in m["max_abs_error"]
    assert all(math.isnan(v) for v in m["rmse"].values()) and all(math.isnan(v) for v in m["max_abs_error"].values())
    for key in ("final_position_error_m", "max_tilt_deg", "rotor_thrust_min_N", "rotor_thrust_max_N"):
        assert math.isnan(m[key]), key
    assert m["saturation_fraction"] == 0.0 and m["thrust_variation_N"] == 0.0 and m["energy_J"] == 0.0
    assert set(m["solve_time_ms"]) == {"median", "p99", "max"}
    assert all(math.isnan(v) for v in m["solve_time_ms"].values())
    assert set(m["measurement_rmse"]) == {"position", "attitude"}
    assert all(math.isnan(v) for v in m["measurement_rmse"].values())
    assert m["estimate_rmse"] is None
    assert m["realtime_factor"] == math.inf


def test_a_heading_a_turn_away_is_the_same_heading_and_a_position_error_is_a_length(run):
    """The yaw error is the shortest turn between the two headings (a heading reported 2 pi away is the same
    heading), while a position error is never folded: 4 m off is 4 m, not 4 - 2 pi."""
    import dataclasses

    x = run.x.copy()
    x[:, S.PSI] += 2 * math.pi
    x[:, S.X] += 4.0
    m, moved = metrics(run), metrics(dataclasses.replace(run, x=x))
    assert "psi" in run.referenced  # both runs reference the heading
    assert moved["rmse"]["psi"] == pytest.approx(m["rmse"]["psi"], rel=1e-9)
    e = x[:, S.X] - run.x_ref[:, S.X]
    assert moved["rmse"]["x"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12) and moved["rmse"]["x"] > 3.5


def test_saturation_and_thrust_variation_count_what_the_updates_did(run):
    """The saturation fraction is the share of updates whose command was clipped; the thrust variation is the mean
    change between consecutive updates' rotor thrusts, none for a flight of a single update."""
    import dataclasses

    saturated = np.arange(run.saturated.size) % 4 == 0
    fraction = metrics(dataclasses.replace(run, saturated=saturated))["saturation_fraction"]
    assert fraction == pytest.approx(saturated.mean(), rel=1e-12) and 0.2 < fraction < 0.3
    every = int(run.update_rows[1])
    assert metrics(first_samples(run, 1))["thrust_variation_N"] == 0.0
    change = np.abs(run.thrust[every] - run.thrust[0]).mean()
    assert change > 0 and metrics(first_samples(run, every + 1))["thrust_variation_N"] == pytest.approx(change)
