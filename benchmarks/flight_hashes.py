"""Every shipped flight, hashed: the check that a refactor of the loop, the sensing or the estimator stage changes
no flight to the bit.

Flies every built-in design on every plant in every shipped scenario (``quadsim.compare``, no files), and a few
variants that reach the sensing paths the shipped scenarios do not (late channels, a channel at its own rate, a
command delay, ``compensate_latency``), and prints one SHA-256 per flight over its recorded arrays (state,
measurement, estimate, wrench, thrusts) and its status.

    python benchmarks/flight_hashes.py --write before.json     # on the code before the change
    python benchmarks/flight_hashes.py --check before.json     # after: lists every flight that differs
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

import quadsim
from quadsim.controllers import registry
from quadsim.scenario import available_scenarios, load_scenario

PLANTS = ("mujoco", "nonlinear", "linear")
VARIANTS = {
    "noisy+latency20ms": {"sensors": {"latency": 0.02}},
    "noisy+position50Hz+latency10ms": {"sensors": {"position": {"rate": 50.0, "latency": 0.01}}},
    "noisy+delay10ms": {"controller": {"delay": 0.01}},
    "noisy+latency20ms+compensated": {"sensors": {"latency": 0.02}, "compensate_latency": True},
}
"""Variants of ``noisy`` (name -> what changes): the sensing and actuation paths beyond the shipped scenarios'."""


def digest(run: quadsim.Run) -> str:
    """SHA-256 of a Run's recorded arrays and its status."""
    h = hashlib.sha256()
    for a in (run.x, run.y, run.estimate, run.u, run.thrust):
        if a is not None:
            h.update(np.ascontiguousarray(a).tobytes())
    h.update(f"{run.status}|{run.reason}".encode())
    return h.hexdigest()


def variant(name: str, change: dict):
    scenario = load_scenario("noisy")
    options = {"compensate_latency": True} if change.get("compensate_latency") else None
    update = {}
    if "sensors" in change:
        sensors = scenario.sensors.model_dump()
        for key, value in change["sensors"].items():
            if isinstance(value, dict):
                sensors[key].update(value)
            else:
                sensors[key] = value
        update["sensors"] = type(scenario.sensors).model_validate(sensors)
    if "controller" in change:
        update["controller"] = scenario.controller.model_copy(update=change["controller"])
    return scenario.model_copy(update=update | {"name": f"noisy {name}"}), options


def hashes(workers: int) -> dict[str, str]:
    out: dict[str, str] = {}
    designs = [e.name for e in registry.BUILT_IN]
    flights = [(name, load_scenario(name), None) for name in available_scenarios()]
    flights += [(name, *variant(name, change)) for name, change in VARIANTS.items()]
    for name, scenario, options in flights:
        comparison = quadsim.compare(scenario, designs, PLANTS, workers=workers, record=False, options=options)
        for run in comparison.runs:
            out[f"{name}/{run.controller}/{run.plant}"] = digest(run)
        print(f"{name}: {len(comparison.runs)} flights", file=sys.stderr, flush=True)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", type=Path, help="write the hashes to this JSON file")
    parser.add_argument("--check", type=Path, help="compare with the hashes in this JSON file")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    now = hashes(args.workers)
    if args.write:
        args.write.write_text(json.dumps(now, indent=1, sort_keys=True) + "\n")
    print(f"{len(now)} flights hashed")
    if args.check:
        before = json.loads(args.check.read_text())
        changed = sorted(k for k in before.keys() | now.keys() if before.get(k) != now.get(k))
        for key in changed:
            print(f"differs: {key}")
        print(f"{len(now) - len(changed)} of {len(now)} flights unchanged to the bit")
        return 1 if changed else 0
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
