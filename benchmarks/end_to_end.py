"""What a user waits for: ``quadsim compare thesis`` on one and two workers and ``quadsim run thesis``, end to end.

Each command runs in a fresh process (start-up, imports, flights, plots and recordings included) into a temporary
folder; the best of ``--repeats`` is shown (the machine's noise only ever adds time), with the files' sizes. Beside
them, measured in the same run: the machine's two-process ceiling (two bare MuJoCo stepping processes against one,
``sweep_throughput.bare_ceiling``) for the two-worker compare, and the import floor of ``quadsim run`` (the
libraries it needs, imported together in a bare interpreter). Prints numbers; asserts nothing.

    python benchmarks/end_to_end.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def timed(*args: str, repeats: int) -> tuple[float, dict[str, int]]:
    """(best wall time in s, {file: bytes} of the last run) of ``quadsim ARGS --out TMP``."""
    best, sizes = float("inf"), {}
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            subprocess.run([sys.executable, "-m", "quadsim", *args, "--out", out], check=True, capture_output=True)
            best = min(best, time.perf_counter() - start)
            sizes = {p.name: p.stat().st_size for p in Path(out).iterdir()}
    return best, sizes


FLOOR = "import mujoco, numpy, scipy, matplotlib, rerun, pydantic"
"""What ``quadsim run`` cannot start without, imported in a bare interpreter: the floor of its start-up."""


def import_floor(repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", FLOOR], check=True, capture_output=True)
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    one, _ = timed("compare", "thesis", "--workers", "1", repeats=args.repeats)
    two, files = timed("compare", "thesis", "--workers", "2", repeats=args.repeats)
    bare, _ = timed("compare", "thesis", "--workers", "2", "--no-recording", repeats=args.repeats)
    from sweep_throughput import bare_ceiling

    alone, pair = bare_ceiling()
    ceiling = 2 * alone / pair
    print(f"quadsim compare thesis (21 flights, 2100 s simulated): {one:.1f} s on one worker, {two:.1f} s on two "
          f"({one / two:.2f}x, {one / two / ceiling:.0%} of this machine's two-process ceiling of {ceiling:.2f}x), "
          f"{bare:.1f} s on two without the recording; compare.rrd {files['compare.rrd'] / 1e6:.1f} MB")
    run, files = timed("run", "thesis", repeats=args.repeats)
    floor = import_floor(args.repeats)
    print(f"quadsim run thesis (100 s simulated, plot and recording): {run:.2f} s, {run - floor:.2f} s above the "
          f"import floor of {floor:.2f} s ({FLOOR.removeprefix('import ')}); recording.rrd "
          f"{files['recording.rrd'] / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
