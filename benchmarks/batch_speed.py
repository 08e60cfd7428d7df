"""Sweeps flown in lockstep batches against the bare physics: ``quadsim sweep`` end to end, as it runs by default.

The sweep of issue 38: 120 thirty-second flights (model3, model4 and model6 by 40 draws of mass and inertia of the
``payload`` scenario), on MuJoCo and on the nonlinear plant, flown by ``quadsim sweep FILE`` in a fresh process
(start-up, designs, metrics, rows, tables and plots included) with its defaults (a pool of every core, each worker
flying lockstep batches), in one process whose batches step on two threads (``--workers 1 --threads 2``) and with
``--batch 1`` (one flight at a time on the pool, as before batches), against bare serial ``mj_step`` of the same
physics steps on one core, in a process of its own. Rounds alternate the three; the best of each is kept (this
host's speed drifts by half within minutes). Prints numbers; asserts nothing.

    python benchmarks/batch_speed.py [--rounds 2] [--samples 40]
"""

from __future__ import annotations

import argparse
import multiprocessing
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sweep_throughput import _bare_stepping, bare_ceiling  # noqa: E402  (a sibling benchmark's bare stepping)

CONTROLLERS = ("model3", "model4", "model6")
DURATION_S = 30.0
PHYSICS_DT_S = 0.002


def sweep_file(folder: Path, plant: str, samples: int) -> Path:
    """The benchmark's sweep, written into ``folder``."""
    path = folder / f"batch-{plant}.toml"
    path.write_text(f'name = "batch-{plant}"\nscenario = "payload"\nplant = "{plant}"\n'
                    f"controllers = {list(CONTROLLERS)!r}\n".replace("'", '"')
                    + f"samples = {samples}\nseed = 0\n\n"
                    '[vary."plant.mass_scale"]\ndistribution = "uniform"\nlow = 0.6\nhigh = 1.4\n\n'
                    '[vary."plant.inertia_scale"]\ndistribution = "uniform"\nlow = 0.8\nhigh = 1.2\n')
    return path


def sweep_wall(spec: Path, *flags: str) -> float:
    """s for ``quadsim sweep spec`` end to end in a fresh process, into a fresh folder."""
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "quadsim", "sweep", str(spec), "--out", str(Path(out) / "o"), *flags],
                       check=True, capture_output=True)
        return time.perf_counter() - start


def bare_wall(steps: int) -> float:
    """s of bare serial ``mj_step`` for ``steps`` physics steps, in a spawned process of its own."""
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        return pool.apply(_bare_stepping, (steps,))


def import_floor() -> float:
    """s for a fresh interpreter to import what ``quadsim sweep`` imports before its first flight, and exit."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import quadsim.cli, quadsim.batch.sweep.run, quadsim.sim.flight, "
                    "quadsim.batch.lockstep.groups, quadsim.outputs.metrics"], check=True)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--samples", type=int, default=40)
    args = parser.parse_args()
    flights = args.samples * len(CONTROLLERS)
    steps = flights * round(DURATION_S / PHYSICS_DT_S)
    best: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as folder:
        specs = {plant: sweep_file(Path(folder), plant, args.samples) for plant in ("mujoco", "nonlinear")}
        jobs = {
            "bare mj_step, serial": lambda: bare_wall(steps),
            "mujoco, batched (the default)": lambda: sweep_wall(specs["mujoco"]),
            "mujoco, --batch 1": lambda: sweep_wall(specs["mujoco"], "--batch", "1"),
            "mujoco, batched in one process (--workers 1 --threads 2)": lambda: sweep_wall(
                specs["mujoco"], "--workers", "1", "--threads", "2"),
            "nonlinear, batched (the default)": lambda: sweep_wall(specs["nonlinear"]),
            "nonlinear, --batch 1": lambda: sweep_wall(specs["nonlinear"], "--batch", "1"),
            "nonlinear, batched in one process (--workers 1)": lambda: sweep_wall(specs["nonlinear"], "--workers",
                                                                              "1"),
            "import floor (a fresh interpreter importing the sweep's modules)": import_floor,
        }
        names = list(jobs)
        for r in range(args.rounds):
            for name in names if r % 2 == 0 else names[::-1]:
                wall = jobs[name]()
                best[name] = min(best.get(name, wall), wall)
    bare = best["bare mj_step, serial"]
    print(f"'quadsim sweep' of {flights} flights of {DURATION_S:g} s ({', '.join(CONTROLLERS)} x {args.samples} "
          f"draws of mass and inertia, payload), end to end, against bare serial mj_step of the same {steps} physics "
          f"steps; best of {args.rounds} alternating rounds:")
    print()
    print("| run | wall (s) | x bare mj_step |")
    print("| --- | ---: | ---: |")
    for name in names:
        print(f"| {name} | {best[name]:.1f} | {best[name] / bare:.2f} |")
    alone, pair = bare_ceiling()
    print()
    print(f"The ceiling of two processes on this machine: bare MuJoCo stepping alone {alone:.2f} s, two at once "
          f"{pair:.2f} s each: two reach {2 * alone / pair:.2f}x one. The floor of a sweep on two workers is then "
          f"the import floor plus the bare stepping over that: "
          f"{(best[names[-1]] + bare * pair / alone / 2) / bare:.2f}x bare serial stepping, before any design, "
          "metric, row, table or plot.")


if __name__ == "__main__":
    main()
