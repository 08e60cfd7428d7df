"""Sweep throughput on 1 and 2 workers, and what the sweep machinery costs per run.

Flies the first samples of ``scenarios/sweeps/mass.toml`` (six controllers on the 30 s payload flight) with one
and with two local workers, and reports runs per second, the parallel efficiency, and the per-run overhead of
the sweep (preparing, metrics, the row, scheduling) beyond the flight loop itself, against one ``quadsim run`` of
the same flight from the command line. Prints numbers; asserts nothing.

    python benchmarks/sweep_throughput.py [--samples 20]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from quadsim.resources import scenarios_dir

try:
    from quadsim.batch.sweep.run import run_sweep
    from quadsim.batch.sweep.spec import Sweep, load_sweep
except ImportError:  # earlier layouts, for benchmarks/revisions.py
    try:
        from quadsim.batch.sweep import Sweep, load_sweep, run_sweep
    except ImportError:  # quadsim 0.1's
        from quadsim.sweep import Sweep, load_sweep, run_sweep


def limited(sweep: Sweep, samples: int) -> Sweep:
    return Sweep(spec=sweep.spec.model_copy(update={"samples": samples}), scenario=sweep.scenario, source=sweep.source)


def timed(sweep: Sweep, workers: int, cluster: str | None = None) -> tuple[float, list[dict]]:
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        result = run_sweep(sweep, Path(out), workers=workers, cluster=cluster)
        return time.perf_counter() - start, result.rows


def _pair_flight(_) -> float:
    from threadpoolctl import threadpool_limits

    from quadsim.scenario import load_scenario
    try:
        from quadsim.sim.flight import prepare_flight
        from quadsim.sim.loop import fly
    except ImportError:  # quadsim 0.1
        from quadsim.flight import prepare_flight
        from quadsim.sim import fly

    threadpool_limits(limits=1, user_api="blas")
    scenario = load_scenario("payload")
    return min(fly(prepare_flight(scenario, controller="model3", plant="mujoco")).wall_time_s for _ in range(3))


def pair_flights() -> tuple[float, float]:
    """(one flight alone, each of two identical flights at once), s: how much two quadsim flights slow each other."""
    import multiprocessing

    alone = _pair_flight(0)
    with multiprocessing.get_context("fork").Pool(2) as pool:
        pair = pool.map(_pair_flight, [0, 1])
    return alone, max(pair)


def _bare_stepping(steps: int) -> float:
    """s to call ``mj_step`` ``steps`` times on the shipped vehicle, hovering (its rotors at hover thrust), in a
    process of its own: the physics alone, nothing of quadsim in the loop."""
    import mujoco

    from quadsim.sim.world import build_world, resolve_model
    from quadsim.vehicle.params import VehicleParams

    model = build_world(resolve_model("hummingbird"))
    data = mujoco.MjData(model)
    data.qpos[2] = 1.0
    data.ctrl[:] = VehicleParams.from_model(model).hover_rotor_thrust
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return time.perf_counter() - start


def _interpreter_stepping(steps: int) -> float:
    """s to take ``steps`` RK4 steps of the nonlinear plant's ODE (pure Python floats), in a process of its own: an
    interpreter's work with no C library in the loop."""
    from quadsim.sim.world import build_world, resolve_model
    from quadsim.vehicle.dynamics import RigidBodyODE
    from quadsim.vehicle.params import VehicleParams

    params = VehicleParams.from_model(build_world(resolve_model("hummingbird")))
    ode, s = RigidBodyODE(params), (0.0, 0.0, 1.0) + (0.0,) * 9
    w, force = (params.hover_thrust, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    start = time.perf_counter()
    for _ in range(steps):
        s = ode.rk4_step(s, w, w, w, force, 0.002)
    return time.perf_counter() - start


def side_by_side(work, seconds: float = 2.0) -> tuple[float, float]:
    """(``work`` alone, each of two at once), s, each running about ``seconds`` alone in a fresh process
    (spawned) of its own, the two started together once both have imported what they need."""
    import multiprocessing

    context = multiprocessing.get_context("spawn")
    with context.Pool(1) as pool:
        probe = pool.apply(work, (20000,))
        steps = int(20000 * seconds / probe)
        alone = min(pool.apply(work, (steps,)) for _ in range(2))
    with context.Pool(2) as pool:
        pool.map(work, [1000, 1000], chunksize=1)  # both started and imported before the clock
        pair = max(pool.map(work, [steps, steps], chunksize=1))
    return alone, pair


def bare_ceiling(seconds: float = 2.0) -> tuple[float, float]:
    """(one bare MuJoCo stepping process alone, each of two at once), s: what two processes can reach on this
    machine whatever quadsim does (shared caches, virtual cores that share a physical one)."""
    return side_by_side(_bare_stepping, seconds)


STATIC = ("model1", "model2", "model3", "model4", "model6")
"""The static designs: fixed gains or a fixed affine preview law, no estimator, no solver."""


def static_sweep(samples: int = 24) -> tuple[float, float, int, int]:
    """(s for ``quadsim sweep`` end to end on one worker, s of bare ``mj_step`` for the same physics steps, flights,
    flights completed): the mass sweep with the static designs, ``samples`` samples each (24: 120 flights)."""
    import csv

    source = (scenarios_dir() / "sweeps" / "mass.toml").read_text()
    lines = [f"controllers = {list(STATIC)!r}".replace("'", '"') if line.startswith("controllers =") else
             f"samples = {samples}" if line.startswith("samples =") else line for line in source.splitlines()]
    with tempfile.TemporaryDirectory() as folder:
        spec = Path(folder) / "static.toml"
        spec.write_text("\n".join(lines) + "\n")
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "quadsim", "sweep", str(spec), "--workers", "1", "--out",
                        str(Path(folder) / "out")], check=True, capture_output=True)
        wall = time.perf_counter() - start
        with open(Path(folder) / "out" / "rows.csv") as f:
            statuses = [row["status"] for row in csv.DictReader(f)]
    sweep = load_sweep(scenarios_dir() / "sweeps" / "mass.toml")
    steps = round(sweep.scenario.duration / sweep.scenario.plant.physics_dt) * len(statuses)
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(1) as pool:
        bare = pool.apply(_bare_stepping, (steps,))
    return wall, bare, len(statuses), statuses.count("completed")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=20)
    args = parser.parse_args()
    sweep = limited(load_sweep(scenarios_dir() / "sweeps" / "mass.toml"), args.samples)
    n = args.samples * len(sweep.spec.controllers)
    wall1, rows = timed(sweep, 1)
    wall2, _ = timed(sweep, 2)
    rps1, rps2 = n / wall1, n / wall2
    flight = float(np.mean([r["flight_wall_s"] for r in rows]))
    print(f"{n} flights of {sweep.scenario.duration:g} s ({', '.join(sweep.spec.controllers)})")
    print(f"1 worker:  {wall1:6.1f} s, {rps1:.2f} runs/s")
    print(f"2 workers: {wall2:6.1f} s, {rps2:.2f} runs/s, {wall1 / wall2:.2f}x, parallel efficiency "
          f"{rps2 / rps1 / 2:.0%}")
    try:
        from distributed import LocalCluster
    except ImportError:
        print("Dask LocalCluster: unavailable (pip install -e '.[cluster]')")
    else:
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            timed(limited(sweep, 1), 1, cluster.scheduler_address)  # the workers' imports, before the clock
            wall_dask, _ = timed(sweep, 1, cluster.scheduler_address)
        print(f"Dask LocalCluster, 2 workers: {wall_dask:6.1f} s, {n / wall_dask:.2f} runs/s, {wall1 / wall_dask:.2f}x")
    bare_alone, bare_pair = bare_ceiling()
    ceiling = 2 * bare_alone / bare_pair
    print(f"this machine's ceiling: bare MuJoCo stepping, one process alone {bare_alone:.2f} s, two at once "
          f"{bare_pair:.2f} s each: two processes reach {ceiling:.2f}x one; 2 workers above reach "
          f"{wall1 / wall2 / ceiling:.0%} of it")
    alone, pair = pair_flights()
    print(f"two quadsim flights side by side: one alone {alone * 1e3:.0f} ms, two at once {pair * 1e3:.0f} ms each: "
          f"{2 * alone / pair:.2f}x one")
    alone, pair = side_by_side(_interpreter_stepping)
    print(f"two bare Python interpreters side by side (the ODE's RK4 in pure Python floats): one alone {alone:.2f} s, "
          f"two at once {pair:.2f} s each: {2 * alone / pair:.2f}x one")
    print(f"per run on 1 worker: {wall1 / n * 1e3:.0f} ms, of which the flight loop {flight * 1e3:.0f} ms: sweep "
          f"overhead {(wall1 / n - flight) * 1e3:.0f} ms per run (preparing, metrics, the row; plots and tables once)")
    wall, bare, flights, completed = static_sweep()
    print(f"'quadsim sweep' of {flights} flights of the static designs ({', '.join(STATIC)}; {completed} completed) on "
          f"1 worker, end to end: {wall:.1f} s against {bare:.1f} s of bare MuJoCo stepping of the same physics "
          f"steps: {wall / bare:.2f}x")
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "quadsim", "run", "payload", "--controller", "model3", "--no-recording",
                        "--out", out], check=True, capture_output=True)
        print(f"one 'quadsim run' of the same flight, end to end: {time.perf_counter() - start:.1f} s "
              f"(start-up, plots and files included)")


if __name__ == "__main__":
    main()
