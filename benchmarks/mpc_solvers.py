"""Controller update time of the MPC for each solver and formulation, against the unconstrained law and CVXPY.

Flies ``figure8_fast`` once with the default MPC on MuJoCo, recording the measurement and reference window of
every control update, then replays that same sequence of updates through each controller configuration and
times ``update()`` as the simulation loop does (estimator + QP + glue). Prints median, 99th percentile and
maximum in microseconds, on this machine, in one run. Timing numbers only: nothing is asserted.

    pip install -e ".[bench]" && python benchmarks/mpc_solvers.py [--scenario NAME] [--horizon N] [--waypoints DT]

``--waypoints DT`` flies the scenario's reference given instead as waypoints every DT seconds, linearly
interpolated (a figure-eight as a user with a recorded path would write it): the velocity steps at each waypoint
are what the explicit step cannot always take.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from quadsim.scenario import load_scenario

try:
    from quadsim.controllers.mpc import ConstrainedMPC
    from quadsim.sim.flight import prepare_flight
    from quadsim.sim.loop import fly
except ImportError:  # quadsim 0.1's layout, for benchmarks/revisions.py
    from controllers.mpc import ConstrainedMPC
    from quadsim.flight import prepare_flight
    from quadsim.sim import fly

PIECES = ("estimator", "vectors", "solve or check", "mapping to thrusts", "prediction")


def as_waypoints(scenario, every: float):
    """The scenario with its reference replaced by waypoints every ``every`` s (x, y, z, psi of the reference,
    linearly interpolated)."""
    from quadsim.scenario import ReferenceSpec, Waypoint
    from quadsim.sim.reference import build_reference
    from quadsim.sim.vehicle_file import load_vehicle
    from quadsim.sim.world import resolve_model
    from quadsim.vehicle import state as S

    _, params = load_vehicle(resolve_model(scenario.vehicle.model))
    n = int(round(scenario.duration / every)) + 1
    x = build_reference(scenario.reference, params).sample(every, n).x
    points = [Waypoint(t=k * every, x=float(r[S.X]), y=float(r[S.Y]), z=float(r[S.Z]), psi=float(r[S.PSI]))
              for k, r in enumerate(x)]
    return scenario.model_copy(update={"reference": ReferenceSpec(waypoints=points, interpolation="linear")})


def record_updates(scenario, horizon: int):
    """(x0, reference, [(j, t, y) of every update]) of an MPC flight."""
    flight = prepare_flight(scenario, controller="mpc", plant="mujoco", options={"horizon": horizon})
    inputs = []
    update, reset = flight.controller.update, flight.controller.reset
    seen = {}

    def recording_reset(x0, reference):
        seen["reference"] = reference
        reset(x0, reference)

    def recording(j, t, y):
        inputs.append((j, t, y.copy()))
        return update(j, t, y)

    flight.controller.reset, flight.controller.update = recording_reset, recording
    fly(flight)
    return flight.x0, seen["reference"], inputs


def time_updates(controller, x0, reference, inputs) -> np.ndarray:
    controller.reset(x0.copy(), reference)
    out = np.empty(len(inputs))
    clock = time.perf_counter_ns
    for i, (j, t, y) in enumerate(inputs):
        start = clock()
        controller.update(j, t, y)
        out[i] = (clock() - start) * 1e-3
    return out


def time_pieces(controller, x0, reference, inputs) -> np.ndarray | None:
    """(updates, 5) time of each piece of each update, us (the controller's own marks), or None without them."""
    if not hasattr(controller, "timings"):
        return None
    controller.timings = []
    controller.reset(x0.copy(), reference)
    for j, t, y in inputs:
        controller.update(j, t, y)
    pieces = np.array([m for m in controller.timings if len(m) == len(PIECES)], dtype=float) * 1e-3
    controller.timings = None
    return pieces


class CvxpyMPC(ConstrainedMPC):
    """The same MPC with its QP written the way most users would: CVXPY variables, parameters, constraints."""

    def __init__(self, ctx):
        import cvxpy as cp

        super().__init__(ctx)
        p = self.problem
        N, nx = p.N, p.nx
        self._x0, self._d = cp.Parameter(nx), cp.Parameter(6)
        self._Xr, self._Ur = cp.Parameter((N, nx)), cp.Parameter((N, 4))
        x, f, s = cp.Variable((N + 1, nx)), cp.Variable((N, 4)), cp.Variable(nonneg=True)
        c = -p.B @ p.u_op + p.E @ self._d
        dx, du = p.shift[:nx] @ self._d, p.shift[nx:] @ self._d
        cost, cons = p.slack_quadratic * cp.square(s) + p.slack_linear * s, [x[0] == self._x0]
        # |v|_Q^2 as sum_squares(L' v) with Q = L L': the form CVXPY can keep parametrized (DPP)
        LR = np.linalg.cholesky(p.R).T
        for j, Qj in enumerate(p.stage_weights()):
            LQ = np.linalg.cholesky(Qj).T
            cons.append(x[j + 1] == p.A @ x[j] + p.B @ p.M @ f[j] + c)
            cost += (cp.sum_squares(LQ @ (x[j + 1] - self._Xr[j] - dx))
                     + cp.sum_squares(LR @ (p.M @ f[j] - self._Ur[j] - du)))
        cons += [f >= p.thrust_min, f <= p.thrust_max]
        for i, limit in zip(p.soft_index, p.soft_limit):
            cons.append(cp.abs(x[1:, i]) <= limit + s)
        self._problem = cp.Problem(cp.Minimize(cost), cons)
        self._f = f
        self._fold = self._fold_qp = None  # every update plans through CVXPY, from the state and the references

    def plan(self, x0, d, Xr, Ur):
        self._x0.value, self._d.value, self._Xr.value, self._Ur.value = x0, d, Xr, Ur
        self._problem.solve(warm_start=True)
        return None if self._f.value is None else self._f.value


EVERY = {"explicit_unconstrained": False}
"""Options that make the MPC call its solver at every update (the solver comparison)."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="figure8_fast")
    parser.add_argument("--horizon", type=int, default=20)
    parser.add_argument("--waypoints", type=float, default=None, metavar="DT",
                        help="the reference as linear waypoints every DT s instead")
    parser.add_argument("--updates", type=int, default=2000, help="updates replayed per configuration")
    parser.add_argument("--repeats", type=int, default=3,
                        help="replays per configuration; the one with the lowest median is shown (the machine's "
                             "noise only ever adds time)")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    if args.waypoints:
        scenario = as_waypoints(scenario, args.waypoints)
    x0, reference, inputs = record_updates(scenario, args.horizon)
    inputs = inputs[: args.updates]
    given = f" as waypoints every {args.waypoints:g} s (linear)" if args.waypoints else ""
    print(f"{len(inputs)} updates of {args.scenario}{given} at 100 Hz, N = {args.horizon}; "
          f"{platform.processor() or platform.machine()}, Python {platform.python_version()}")

    def ctrl(name, **options):
        return prepare_flight(scenario, controller=name, plant="mujoco", options=options).controller

    configs = [
        ("DLQR, no constraints (floor)", lambda: _dlqr(scenario)),
        ("RHC preview law, no constraints (floor)", lambda: _rhc(scenario, args.horizon)),
        ("mpc daqp condensed (default)", lambda: ctrl("mpc", horizon=args.horizon)),
        ("mpc daqp condensed, solver at every update", lambda: ctrl("mpc", horizon=args.horizon,
                                                                    explicit_unconstrained=False)),
        ("mpc osqp sparse", lambda: ctrl("mpc", horizon=args.horizon, solver="osqp", **EVERY)),
        ("mpc osqp condensed", lambda: ctrl("mpc", horizon=args.horizon, solver="osqp", formulation="condensed",
                                            **EVERY)),
        ("mpc qpsolvers:daqp condensed", lambda: ctrl("mpc", horizon=args.horizon, solver="qpsolvers:daqp", **EVERY)),
        ("mpc qpsolvers:osqp sparse", lambda: ctrl("mpc", horizon=args.horizon, solver="qpsolvers:osqp",
                                                   formulation="sparse", **EVERY)),
        ("mpc qpsolvers:quadprog condensed", lambda: ctrl("mpc", horizon=args.horizon, solver="qpsolvers:quadprog",
                                                          **EVERY)),
        ("CVXPY, same problem (parameters, warm start)", lambda: _cvxpy(scenario, args.horizon)),
    ]
    print("rows after the second call their solver at every update (explicit_unconstrained = false), to compare "
          "solvers")
    print(f"{'configuration':<46} {'median us':>10} {'p99 us':>10} {'max us':>10} {'fallbacks':>10}")
    for label, make in configs:
        try:
            controller = make()
        except Exception as exc:  # a backend that is not installed here is reported, not fatal
            print(f"{label:<46} {'unavailable: ' + str(exc)[:60]}")
            continue
        n = len(inputs) if "CVXPY" not in label and "qpsolvers" not in label else min(len(inputs), 500)
        times = min((time_updates(controller, x0, reference, inputs[:n]) for _ in range(args.repeats)), key=np.median)
        fallbacks = controller.stats().get("mpc_fallbacks", 0.0)
        print(f"{label:<46} {np.median(times):>10.1f} {np.percentile(times, 99):>10.1f} {times.max():>10.1f} "
              f"{fallbacks:>10.0f}")
        if label.endswith("(default)") or label.endswith("every update"):
            pieces = min((time_pieces(controller, x0, reference, inputs[:n]) for _ in range(args.repeats)),
                         key=lambda p: np.median(p.sum(axis=1)) if p is not None and len(p) else 0.0)
            if pieces is not None and len(pieces):
                print(f"{'':<6}median per piece, us: " + ", ".join(
                    f"{name} {v:.1f}" for name, v in zip(PIECES, np.median(pieces, axis=0))))


def _dlqr(scenario):
    return prepare_flight(scenario, controller="model4", plant="mujoco", rate_hz=100.0).controller


def _rhc(scenario, horizon):
    return prepare_flight(scenario, controller="model6", plant="mujoco", rate_hz=100.0,
                          options={"horizon": horizon}).controller


def _cvxpy(scenario, horizon):
    from quadsim.controllers.base import DesignContext, NoiseLevels
    from quadsim.controllers.mpc import MPCOptions

    flight = prepare_flight(scenario, controller="mpc", plant="mujoco", options={"horizon": horizon})
    ctx = DesignContext(params=flight.params, rate_hz=flight.rate_hz, free=flight.trajectory.free,
                        noise=NoiseLevels(**scenario.noise.model_dump()),
                        options=MPCOptions(horizon=horizon, **EVERY))
    return CvxpyMPC(ctx)


if __name__ == "__main__":
    main()
