"""The MPC in a lockstep batch against the MPC flown alone: wall time per flight, side by side in one run.

Twenty MPC flights of the 30 s ``payload`` scenario (mass drawn from 0.6 to 1.4 of nominal) on MuJoCo, flown one
at a time (``quadsim.sim.loop.fly``) and as one batch (``quadsim.batch.lockstep``: its solves are per flight, its
physics and bookkeeping the batch's), alternately, best of ``--rounds`` of each. Prints numbers; asserts nothing.

    python benchmarks/batch_mpc.py [--rounds 3] [--flights 20]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from quadsim.batch.lockstep.loop import fly_batch
from quadsim.scenario import load_scenario
from quadsim.sim.build_cache import BuildCache
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly


def flights(count: int, cache: BuildCache, controller: str) -> list:
    base = load_scenario("payload")
    return [prepare_flight(base.model_copy(update={"plant": base.plant.model_copy(update={"mass_scale": float(m)})}),
                           controller=controller, cache=cache) for m in np.linspace(0.6, 1.4, count)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--flights", type=int, default=20)
    args = parser.parse_args()
    cache = BuildCache()
    print(f"{args.flights} flights of 30 s (payload, MuJoCo), wall time per flight (the flight loop, preparation "
          f"not counted); best of {args.rounds} alternating rounds:")
    print()
    print("| controller | alone (ms) | in one batch (ms) | batch / alone |")
    print("| --- | ---: | ---: | ---: |")
    for controller in ("mpc", "model5", "model3"):
        best = {"alone": np.inf, "batch": np.inf}
        for r in range(args.rounds):
            for how in (("alone", "batch") if r % 2 == 0 else ("batch", "alone")):
                todo = flights(args.flights, cache, controller)
                start = time.perf_counter()
                if how == "alone":
                    for f in todo:
                        fly(f)
                else:
                    fly_batch(todo)
                best[how] = min(best[how], (time.perf_counter() - start) / args.flights)
        print(f"| {controller} | {best['alone'] * 1e3:.0f} | {best['batch'] * 1e3:.0f} | "
              f"{best['batch'] / best['alone']:.2f} |")


if __name__ == "__main__":
    main()
