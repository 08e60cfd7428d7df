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


def pair_ceiling() -> tuple[float, float]:
    """(one flight alone, each of two identical flights at once), s: how much two processes slow each other on
    this machine, whatever quadsim does (shared caches, or virtual cores that share a physical one)."""
    import multiprocessing

    alone = _pair_flight(0)
    with multiprocessing.get_context("fork").Pool(2) as pool:
        pair = pool.map(_pair_flight, [0, 1])
    return alone, max(pair)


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
    alone, pair = pair_ceiling()
    print(f"this machine's ceiling: one flight alone {alone * 1e3:.0f} ms, two at once {pair * 1e3:.0f} ms each: "
          f"two processes reach at most {2 * alone / pair:.2f}x one")
    print(f"per run on 1 worker: {wall1 / n * 1e3:.0f} ms, of which the flight loop {flight * 1e3:.0f} ms: sweep "
          f"overhead {(wall1 / n - flight) * 1e3:.0f} ms per run (preparing, metrics, the row; plots and tables once)")
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "quadsim", "run", "payload", "--controller", "model3", "--no-recording",
                        "--out", out], check=True, capture_output=True)
        print(f"one 'quadsim run' of the same flight, end to end: {time.perf_counter() - start:.1f} s "
              f"(start-up, plots and files included)")


if __name__ == "__main__":
    main()
