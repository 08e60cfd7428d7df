"""Metrics: plain functions of a Run, gathered into the ``metrics.json`` document.

Errors are scored on the axes the scenario references, over every sample flown. Yaw errors are wrapped.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from quadsim.vehicle import state as S
from quadsim.vehicle.heading import yaw_difference

if TYPE_CHECKING:  # a Run is what these functions are given: the simulation layer sits below
    from quadsim.sim.run import Run

POSITION_AXES = ("x", "y", "z")


def axis_errors(run: Run) -> dict[str, np.ndarray]:
    """(K,) tracking error of each referenced axis (m or rad), yaw wrapped into [-pi, pi)."""
    out = {}
    for axis in run.referenced:
        i = S.AXIS_INDEX[axis]
        e = run.x[:, i] - run.x_ref[:, i]
        out[axis] = yaw_difference(run.x[:, i], run.x_ref[:, i]) if axis == "psi" else e
    return out


def _rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(v**2))) if v.size else float("nan")


def rmse(run: Run) -> dict[str, float]:
    """RMS error per referenced axis, plus ``position``: RMS of the 3-D error over referenced position axes."""
    errors = axis_errors(run)
    out = {a: _rms(e) for a, e in errors.items()}
    pos = [errors[a] for a in POSITION_AXES if a in errors]
    if pos and run.samples:
        out["position"] = float(np.sqrt(np.mean(np.sum(np.square(pos), axis=0))))
    return out


def max_abs_error(run: Run) -> dict[str, float]:
    """Largest absolute error per referenced axis, plus ``position`` (largest 3-D error norm)."""
    errors = axis_errors(run)
    out = {a: float(np.abs(e).max()) if e.size else float("nan") for a, e in errors.items()}
    pos = [errors[a] for a in POSITION_AXES if a in errors]
    if pos and run.samples:
        out["position"] = float(np.sqrt(np.sum(np.square(pos), axis=0)).max())
    return out


def final_position_error(run: Run) -> float:
    """3-D position error at the last sample over the referenced position axes, m (nan if none)."""
    errors = axis_errors(run)
    pos = [errors[a][-1] for a in POSITION_AXES if a in errors and run.samples]
    return float(np.linalg.norm(pos)) if pos else float("nan")


def tilt_deg(run: Run) -> np.ndarray:
    """(K,) angle between body z and world z, degrees."""
    c = np.cos(run.x[:, S.PHI]) * np.cos(run.x[:, S.THETA])  # within [-1, 1] as computed: a product of two cosines
    return np.degrees(np.arccos(c))


def rotor_power(run: Run) -> np.ndarray:
    """(K,) total ideal rotor power from momentum theory, thesis Eq. 2.24 per rotor: T^1.5 / sqrt(2 rho A), W."""
    return run.vehicle.ideal_power(run.thrust)


def energy(run: Run) -> float:
    """Ideal rotor energy over the flight, J (power of the commanded thrusts, held over each sample)."""
    return float(np.sum(rotor_power(run)) * run.sample_dt)


def battery(run: Run) -> dict[str, float] | None:
    """The battery's state of charge at the end (0..1), its lowest terminal voltage (V) and the electrical energy
    drawn from it (J), for a flight with a ``[battery]``."""
    if run.battery is None:
        return None
    if not run.samples:
        return {"final_soc": float("nan"), "min_voltage_V": float("nan"), "energy_drawn_J": 0.0}
    soc, voltage, power = run.battery.T
    return {"final_soc": float(soc[-1]), "min_voltage_V": float(voltage.min()),
            "energy_drawn_J": float(power.sum() * run.sample_dt)}


def thrust_variation(run: Run) -> float:
    """Mean absolute change of the rotor commands between consecutive control updates, N."""
    commands = run.thrust[run.update_rows]
    return float(np.mean(np.abs(np.diff(commands, axis=0)))) if len(commands) > 1 else 0.0


def _update_errors(run: Run, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """3-D position and attitude errors (m, rad) of ``values`` against the true state at the control updates.

    Scored at the update instants, where the controller formed them: between updates they are held while the
    vehicle moves on, and that staleness is not an estimation or sensor error.
    """
    rows = run.update_rows
    dp = values[rows][:, S.POSITION] - run.x[rows][:, S.POSITION]
    da = values[rows][:, S.ATTITUDE] - run.x[rows][:, S.ATTITUDE]
    da[:, 2] = yaw_difference(values[rows][:, S.PSI], run.x[rows][:, S.PSI])
    return np.sqrt(np.sum(dp**2, axis=1)), np.sqrt(np.sum(da**2, axis=1))


def estimate_rmse(run: Run) -> dict[str, float] | None:
    """RMS of the 3-D position and attitude estimate errors at the control updates (m, rad), for estimators."""
    if run.estimate is None or not run.samples:
        return None
    dp, da = _update_errors(run, run.estimate)
    return {"position": _rms(dp), "attitude": _rms(da)}


def measurement_rmse(run: Run) -> dict[str, float]:
    """RMS of the 3-D position and attitude errors of what the controller was handed at the control updates (m,
    rad): with the default estimator, the sensor noise."""
    if not run.samples:
        return {"position": float("nan"), "attitude": float("nan")}
    dp, da = _update_errors(run, run.y)
    return {"position": _rms(dp), "attitude": _rms(da)}


def solve_time_ms(run: Run) -> dict[str, float]:
    """Median, 99th percentile and maximum controller update time, ms."""
    if not run.solve_time_s.size:
        return {"median": float("nan"), "p99": float("nan"), "max": float("nan")}
    ms = run.solve_time_s * 1e3
    return {"median": float(np.median(ms)), "p99": float(np.percentile(ms, 99)), "max": float(ms.max())}


def metrics(run: Run) -> dict[str, Any]:
    """The metrics.json document of a run."""
    return {
        "scenario": run.scenario,
        "vehicle": run.vehicle_name,
        "controller": run.controller,
        "plant": run.plant,
        "status": str(run.status),
        "reason": run.reason,
        "seed": run.seed,
        "duration_s": run.flown_s,
        "requested_duration_s": run.duration_s,
        "physics_dt": run.physics_dt,
        "control_rate": run.control_rate_hz,
        "referenced": list(run.referenced),
        "rmse": rmse(run),
        "max_abs_error": max_abs_error(run),
        "final_position_error_m": final_position_error(run),
        "max_tilt_deg": float(tilt_deg(run).max()) if run.samples else float("nan"),
        "rotor_thrust_min_N": float(run.thrust.min()) if run.samples else float("nan"),
        "rotor_thrust_max_N": float(run.thrust.max()) if run.samples else float("nan"),
        "saturation_fraction": float(np.mean(run.saturated)) if run.saturated.size else 0.0,
        "thrust_variation_N": thrust_variation(run),
        "estimate_rmse": estimate_rmse(run),
        "measurement_rmse": measurement_rmse(run),
        **({"lost_readings": {c: int(t.size) for c, t in run.lost_readings.items()}} if run.lost_readings else {}),
        "energy_J": energy(run),
        "battery": battery(run),
        "solve_time_ms": solve_time_ms(run),
        "wall_time_s": run.wall_time_s,
        "realtime_factor": run.flown_s / run.wall_time_s if run.wall_time_s > 0 else float("inf"),
        **{k: v for k, v in run.controller_stats.items()},
    }
