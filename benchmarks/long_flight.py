"""One simulated hour with recording: wall time, peak memory, recording size.

The flight's arrays are allocated before take-off (they grow with the duration, about 0.5 kB per sample) and the
recording is streamed to disk in blocks (it does not grow in memory). Prints numbers; asserts nothing.

    python benchmarks/long_flight.py [--minutes 60] [--no-recording]
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

from quadsim.outputs.files import RunOutputs
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import Hooks, fly


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--no-recording", action="store_true")
    args = parser.parse_args()
    duration = args.minutes * 60.0
    base = load_scenario("figure8")
    scenario = base.with_overrides(duration=duration, reference={
        **base.reference.model_dump(), "figure_eight": {"start": 4.0, "period": 12.0, "cycles": (duration - 10) // 12,
                                                        "size": [1.5, 0.75], "ramp": 3.0}})
    start = time.perf_counter()
    flight = prepare_flight(scenario, controller="model3", plant="mujoco")
    with tempfile.TemporaryDirectory() as out:
        outputs = RunOutputs.for_flight(Path(out), flight, record=not args.no_recording)
        run = fly(flight, Hooks(on_block=outputs.on_block))
        metrics, written = outputs.finish(run)
        size = sum(p.stat().st_size for p in written) / 1e6
    wall = time.perf_counter() - start
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"{duration / 3600:.2f} h simulated ({run.samples} samples, status {run.status}) in {wall:.1f} s "
          f"({duration / wall:.0f}x real time), recording {'off' if args.no_recording else 'on'}: "
          f"peak memory {peak_mb:.0f} MB, files {size:.0f} MB, position RMSE {metrics['rmse']['position']:.2e} m")


if __name__ == "__main__":
    main()
