"""Regenerate the generated blocks of the README and docs/: every measured number in them comes from here, and
every reference table from the code it describes; none is typed.

A generated block in a Markdown file sits between two marker lines::

    <!-- generated: NAME (python docs/generate.py NAME) -->
    ...
    <!-- end generated: NAME -->

and ``python docs/generate.py [NAME ...]`` computes what the block shows (``docs/blocks.py``) and rewrites what is
between the markers (every block when no name is given; ``--list`` names them with what each costs). A block's
text is written only when its whole computation has succeeded, so an interrupted run leaves the files as they were.
The benchmarks need the bench extra (``pip install -e ".[bench]"``).
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import blocks as B

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Block:
    """A generated block: where it lives, what it costs, and the function that writes its Markdown."""

    name: str
    file: str
    cost: str
    make: Callable[[], str]


BLOCKS = [
    Block("quickstart-output", "README.md", "about 10 s", B.quickstart_output),
    Block("readme-figure", "README.md", "about 10 s", B.readme_figure),
    Block("aero-table", "README.md", "about 1 min", B.aero_table),
    Block("compare-thesis", "docs/results.md", "about 10 s", B.compare_thesis),
    Block("compare-figure8-fast", "docs/results.md", "about 5 s", B.compare_figure8_fast),
    Block("compare-mismatch", "docs/results.md", "about 5 s", B.compare_mismatch),
    Block("compare-figure8-fast-crazyflie", "docs/results.md", "about 5 s", B.compare_figure8_fast_crazyflie),
    Block("compare-mismatch-crazyflie", "docs/results.md", "about 5 s", B.compare_mismatch_crazyflie),
    Block("vehicle-scale", "docs/results.md", "about 20 s", B.vehicle_scale),
    Block("fault-tolerance", "docs/results.md", "about 1 min", B.fault_tolerance),
    Block("delay-margin", "docs/results.md", "about 10 min", B.delay_margin),
    Block("delay-margin-short", "README.md", "about 10 min (with delay-margin: once)", B.delay_margin_short),
    Block("kalman", "docs/results.md", "about 5 s", B.kalman),
    Block("sweep-mass", "docs/results.md", "about 1 min", B.sweep_mass),
    Block("sweep-wind", "docs/results.md", "about 1 min", B.sweep_wind),
    Block("controllers-table", "docs/controllers.md", "instant", B.controllers_table),
    Block("controller-options", "docs/controllers.md", "instant", B.controller_options),
    Block("controller-contract", "docs/controllers.md", "instant", B.controller_contract),
    Block("estimator-contract", "docs/estimators.md", "instant", B.estimator_contract),
    Block("estimators-table", "docs/estimators.md", "instant", B.estimators_table),
    Block("estimator", "docs/estimators.md", "about 10 min", B.estimator_table),
    Block("heading-source", "docs/controllers.md", "about 15 s", B.heading_source),
    Block("heading-crash", "docs/controllers.md", "about 1 min", B.heading_crash_table),
    Block("shipped-scenarios", "docs/scenarios.md", "instant", B.shipped_scenarios),
    Block("sweep-parameters", "docs/scenarios.md", "instant", B.sweep_parameters),
    Block("recording-entities", "docs/recordings.md", "instant", B.recording_entities),
    Block("speed-loop", "docs/speed.md", "about 1 min", B.speed_loop),
    Block("speed-end-to-end", "docs/speed.md", "about 2 min", B.speed_end_to_end),
    Block("speed-mpc", "docs/speed.md", "about 4 min", B.speed_mpc),
    Block("speed-sweep", "docs/speed.md", "about 2 min", B.speed_sweep),
    Block("speed-batch", "docs/speed.md", "about 3 min", B.speed_batch),
    Block("speed-thousand", "docs/speed.md", "about 3 min", B.speed_thousand),
    Block("speed-batch-mpc", "docs/speed.md", "about 2 min", B.speed_batch_mpc),
    Block("speed-long-flight", "docs/speed.md", "about 1 min", B.speed_long_flight),
    Block("speed-before-after", "docs/speed.md", "about 10 min", B.speed_before_after),
    Block("export-footprint", "docs/export.md", "about 30 s", B.export_footprint),
    Block("mutation-counts", "docs/testing.md", "about 1 h", B.mutation_counts),
]


def replace_block(text: str, name: str, body: str) -> str:
    """``text`` with the block ``name`` holding ``body``; KeyError if the file has no such block."""
    pattern = re.compile(rf"(<!-- generated: {re.escape(name)}\b[^\n]*-->\n)(.*?)(<!-- end generated: "
                         rf"{re.escape(name)} -->)", re.S)
    if not pattern.search(text):
        raise KeyError(name)
    return pattern.sub(lambda m: m.group(1) + body.rstrip() + "\n" + m.group(3), text, count=1)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="blocks to regenerate (default: all)")
    parser.add_argument("--list", action="store_true", help="list the blocks and stop")
    args = parser.parse_args(argv)
    by_name = {b.name: b for b in BLOCKS}
    if args.list:
        for b in BLOCKS:
            print(f"{b.name:<22} {b.file:<22} {b.cost}")
        return 0
    unknown = [n for n in args.names if n not in by_name]
    if unknown:
        print(f"docs/generate.py: unknown block(s) {', '.join(unknown)}; see --list", file=sys.stderr)
        return 2
    for block in [by_name[n] for n in args.names] or BLOCKS:
        start = time.perf_counter()
        body = block.make()
        path = ROOT / block.file
        path.write_text(replace_block(path.read_text(encoding="utf-8"), block.name, body), encoding="utf-8")
        print(f"{block.name}: {block.file} ({time.perf_counter() - start:.0f} s)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
