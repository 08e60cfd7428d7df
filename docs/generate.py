"""Regenerate the measured tables of the README and docs/: every number in them comes from here, never typed.

A generated block in a Markdown file sits between two marker lines::

    <!-- generated: NAME (python docs/generate.py NAME) -->
    ...
    <!-- end generated: NAME -->

and ``python docs/generate.py [NAME ...]`` flies what the block needs and rewrites what is between the markers
(every block when no name is given; ``--list`` names them with what each costs). A block's text is written only
when its whole computation has succeeded, so an interrupted run leaves the files as they were.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))


@dataclass(frozen=True)
class Block:
    """A generated block: where it lives, what it costs, and the function that writes its Markdown."""

    name: str
    files: tuple[str, ...]
    cost: str
    make: Callable[[], str]


def markdown_table(head: list[str], rows: list[list[str]], align: str = "") -> str:
    """A Markdown table; ``align`` has one letter per column, l or r (default: first left, the rest right)."""
    align = align or "l" + "r" * (len(head) - 1)
    rule = ["---:" if a == "r" else "---" for a in align]
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join(rule) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def num(v: float, digits: int = 3) -> str:
    return "-" if v is None or v != v else f"{v:.{digits}g}"


# --------------------------------------------------------------------------------------------- any heading
HEADING_STEP = 0.05
"""rad between the headings tried when looking for the first that crashes a world-frame law."""


def _heading_flight(heading: float, controller: str, world_law: bool):
    from quadsim.scenario import load_scenario
    from quadsim.sim.flight import prepare_flight
    from quadsim.sim.loop import fly

    scenario = load_scenario("figure8").rotated(heading)
    options = {"heading_frame": False} if world_law else {}
    return fly(prepare_flight(scenario, controller=controller, plant="mujoco", options=options))


def heading_crash() -> str:
    """The heading at which each thesis design's world-frame law first crashes on the figure-eight, against the
    heading-aware law at every heading."""
    from quadsim.outputs import metrics as M

    headings = [k * HEADING_STEP for k in range(int(math.pi / HEADING_STEP) + 1)]
    spot = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
    rows = []
    for controller in ("model1", "model2", "model3", "model4", "model5", "model6", "mpc"):
        first, rmse_small = None, None
        for h in headings:
            run = _heading_flight(h, controller, world_law=True)
            if h == 0.1:
                rmse_small = M.rmse(run)["position"]
            if run.status.value != "completed":
                first = h
                break
        aware = [_heading_flight(h, controller, world_law=False) for h in spot]
        statuses = {r.status.value for r in aware}
        rmse = [M.rmse(r)["position"] for r in aware]
        rows.append([controller, "none up to pi" if first is None else f"{first:.2f} rad ({math.degrees(first):.0f} deg)",
                     num(rmse_small) if rmse_small is not None else "-",
                     "all completed" if statuses == {"completed"} else ", ".join(sorted(statuses)),
                     num(rmse[0]) + (" at every heading" if num(min(rmse)) == num(max(rmse)) else
                                     f" to {num(max(rmse))}")])
    table = markdown_table(["design", "world-frame law: first heading that crashes",
                            "world-frame law at 0.1 rad: RMSE [m]",
                            "heading-aware law at 0, 0.5, ..., 3 rad", "heading-aware RMSE [m]"], rows, "lrrrr")
    return (f"The shipped `figure8` turned to heading h (`Scenario.rotated(h)`: the figure and the heading together),\n"
            f"on MuJoCo; headings tried every {HEADING_STEP} rad:\n\n{table}")


def heading_source() -> str:
    """Position RMSE of the heading-aware law with the measured yaw, the reference's, and the world-frame law."""
    import heading_source as bench

    rows = [[r["flight"], r["controller"]] + [num(v) if isinstance(v, float) else v for v in
                                              (r["measured"], r["reference"], r["world"])] for r in bench.rows()]
    return markdown_table(["flight", "controller", "measured yaw [m]", "reference yaw [m]", "world frame [m]"],
                          rows, "llrrr")


BLOCKS = [
    Block("heading-crash", ("README.md",), "about 1 min", heading_crash),
    Block("heading-source", ("README.md",), "about 15 s", heading_source),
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
            print(f"{b.name:<20} {', '.join(b.files):<30} {b.cost}")
        return 0
    unknown = [n for n in args.names if n not in by_name]
    if unknown:
        print(f"docs/generate.py: unknown block(s) {', '.join(unknown)}; see --list", file=sys.stderr)
        return 2
    for block in [by_name[n] for n in args.names] or BLOCKS:
        start = time.perf_counter()
        body = block.make()
        for name in block.files:
            path = ROOT / name
            path.write_text(replace_block(path.read_text(encoding="utf-8"), block.name, body), encoding="utf-8")
        print(f"{block.name}: {', '.join(block.files)} ({time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
