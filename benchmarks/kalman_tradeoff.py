"""Model 5 against model 4 on noisy sensors: what the Kalman filter buys (estimate, smoothness) and costs (tracking).

For the shipped ``noisy`` scenario (all four sensor channels, MuJoCo) and several settings of the filter's process
noise, prints side by side, model 5 over model 4 on the raw measurement:

* the flight: position RMSE ratio, the estimate's error over the raw measurement's, and how many times less the
  rotor commands vary between updates;
* the theory: the same tracking ratio at steady-state hover from the discrete Lyapunov equations of the closed
  loops on the hover model (scipy's ``solve_discrete_lyapunov``), with model 4's gain and the filter's gain as
  designed: for the raw loop ``x+ = (A - B K) x - B K v``; for the filter's, the state and the filter's prior
  driven by the same white noise v.

The two agree, which says that the filter's larger tracking error is the linear-Gaussian result for this gain and
these noise levels, not a flaw of the flight: the estimate's error is slow and the loop follows it, while the raw
noise is white and the loop averages it out.   python benchmarks/kalman_tradeoff.py
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.vehicle import state as S
from quadsim.vehicle.linear import discretize, hover_model

SETTINGS = ((0.1, 0.5), (0.3, 0.5), (1.0, 0.5), (0.1, 0.05), (3.0, 0.05))
"""(process_accel m/s^2, process_angular_accel rad/s^2): the default first."""


def steady_state_ratio(flight_lqg, flight_raw) -> float:
    """Steady-state 3-D position RMS of the filter's loop over the raw loop's, at hover on the hover model."""
    params = flight_raw.params
    model = discretize(hover_model(params), 1.0 / flight_raw.rate_hz)
    A, B = model.A, model.B
    K = flight_raw.controller.K
    kf = flight_lqg.controller.kf
    V = np.diag(_levels(flight_raw) ** 2)
    pos = S.POSITION
    raw = scipy.linalg.solve_discrete_lyapunov(A - B @ K, B @ K @ V @ K.T @ B.T)
    L = np.zeros((S.NX, S.NX))
    L[:, kf.measured] = kf.L[:S.NX]
    eye = np.eye(S.NX)
    closed = A - B @ K
    # z = [x, prior]; posterior = L (x + v) + (I - L) prior; u = -K posterior
    M = np.block([[A - B @ K @ L, -B @ K @ (eye - L)], [closed @ L, closed @ (eye - L)]])
    G = np.vstack([-B @ K @ L, closed @ L])
    lqg = scipy.linalg.solve_discrete_lyapunov(M, G @ V @ G.T)
    return float(np.sqrt(np.trace(lqg[np.ix_(pos, pos)])) / np.sqrt(np.trace(raw[np.ix_(pos, pos)])))


def _levels(flight) -> np.ndarray:
    from quadsim.controllers.base import NoiseLevels

    return NoiseLevels(**flight.scenario.noise.model_dump()).per_state()


def rows() -> list[dict]:
    """One row per filter setting: flight and theory, model 5 over model 4."""
    scenario = load_scenario("noisy")
    raw_flight = prepare_flight(scenario, controller="model4")
    raw = fly(prepare_flight(scenario, controller="model4")).metrics
    out = []
    for accel, angular in SETTINGS:
        options = {"process_accel": accel, "process_angular_accel": angular}
        flight = prepare_flight(scenario, controller="model5", options=options)
        m = fly(prepare_flight(scenario, controller="model5", options=options)).metrics
        out.append({
            "process_accel": accel, "process_angular_accel": angular,
            "tracking": m["rmse"]["position"] / raw["rmse"]["position"],
            "theory": steady_state_ratio(flight, raw_flight),
            "estimate": m["estimate_rmse"]["position"] / m["measurement_rmse"]["position"],
            "smoother": raw["thrust_variation_N"] / m["thrust_variation_N"],
            "rmse": m["rmse"]["position"], "raw_rmse": raw["rmse"]["position"],
        })
    return out


def main() -> None:
    print("noisy scenario on MuJoCo, every sensor channel; model 5 over model 4 on the raw measurement")
    print(f"{'process_accel':>14} {'angular':>8} {'tracking':>9} {'theory':>7} {'estimate':>9} {'smoother':>9}")
    for r in rows():
        print(f"{r['process_accel']:>14g} {r['process_angular_accel']:>8g} {r['tracking']:>9.3f} {r['theory']:>7.3f} "
              f"{r['estimate']:>9.3f} {r['smoother']:>8.2f}x")


if __name__ == "__main__":
    main()
