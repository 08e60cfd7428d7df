"""A sweep of 1000 flights, end to end: ``quadsim sweep`` as a user runs it, timed.

Four static designs (model1, model3, model4, model6) by 250 draws of mass and inertia on the 10 s ``hover``
scenario, on one plant, with the command's defaults (every core; on revisions that have them, lockstep batches).
Written to run on any revision with ``quadsim sweep`` (``benchmarks/revisions.py``). Prints the wall time;
asserts nothing.

    python benchmarks/sweep_thousand.py [--plant mujoco|nonlinear|linear]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CONTROLLERS = ("model1", "model3", "model4", "model6")
SAMPLES = 250


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plant", default="mujoco", choices=("mujoco", "nonlinear", "linear"))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        spec = Path(folder) / "thousand.toml"
        spec.write_text(f'name = "thousand"\nscenario = "hover"\nplant = "{args.plant}"\n'
                        + f"controllers = {list(CONTROLLERS)!r}\n".replace("'", '"')
                        + f"samples = {SAMPLES}\nseed = 0\n\n"
                        '[vary."plant.mass_scale"]\ndistribution = "uniform"\nlow = 0.6\nhigh = 1.4\n\n'
                        '[vary."plant.inertia_scale"]\ndistribution = "uniform"\nlow = 0.8\nhigh = 1.2\n')
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "quadsim", "sweep", str(spec), "--out", str(Path(folder) / "out")],
                       check=True, capture_output=True)
        wall = time.perf_counter() - start
    print(f"'quadsim sweep' of {len(CONTROLLERS) * SAMPLES} flights of 10 s ({', '.join(CONTROLLERS)} x {SAMPLES} "
          f"draws of mass and inertia, hover) on the {args.plant} plant, end to end: {wall:.1f} s")


if __name__ == "__main__":
    main()
