"""Whose heading a law should rotate by: the measured yaw, the reference's, or none (the thesis's world frame).

Flies every controller on MuJoCo through three flights where the choice matters, side by side in one run, and
prints the position RMSE of each: the heading-aware law with the measured (or estimated) yaw (the default), the
same law with the reference's yaw, and the thesis's world-frame law.

* ``yaw-off``: hold 1.5 rad then move 1 m, starting 1 rad off the reference's heading and already moving at
  0.8 m/s: until the yaw has caught up, the reference's heading points the thrust the wrong way.
* ``turning-eight``: the shipped figure-eight while the heading turns through a full revolution.
* ``facing-1rad``: the shipped figure-eight flown facing 1 rad (the figure not turned).

Prints numbers; asserts nothing.   python benchmarks/heading_source.py
"""

from __future__ import annotations

import tempfile
import textwrap
from pathlib import Path

from quadsim.controllers import registry
from quadsim.outputs import metrics as M
from quadsim.scenario import Scenario, load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly

LAWS = {"measured": {}, "reference": {"heading": "reference"}, "world": {"heading_frame": False}}

YAW_OFF = """
duration = 12.0
[initial]
attitude_offset = [0.0, 0.0, -1.0]   # starts 1 rad off the reference's heading
velocity = [0.8, 0.0, 0.0]
[reference]
interpolation = "smooth"
waypoints = [
  { t = 0.0, x = 0.0, y = 0.0, z = 1.0, psi = 1.5 },
  { t = 3.0, x = 0.0, y = 0.0 },
  { t = 7.0, x = 1.0, y = 0.0 },
]
"""


def flights() -> dict[str, Scenario]:
    """The three flights of the module docstring, by name."""
    folder = Path(tempfile.mkdtemp(prefix="quadsim-heading-"))
    (folder / "yaw-off.toml").write_text(textwrap.dedent(YAW_OFF))
    eight = load_scenario("figure8")
    turning = eight.reference.model_dump()
    turning["waypoints"] = [{**turning["waypoints"][0]},
                            {**turning["waypoints"][1], "psi": 0.0},
                            {"t": 30.0, "psi": 6.283, **{k: None for k in ("x", "y", "z", "phi", "theta")}}]
    facing = eight.reference.model_dump()
    facing["waypoints"] = [{**w, "psi": 1.0 if w["psi"] is not None else None} for w in facing["waypoints"]]
    return {"yaw-off": load_scenario(folder / "yaw-off.toml"),
            "turning-eight": eight.with_overrides(reference=turning),
            "facing-1rad": eight.with_overrides(reference=facing)}


def rows(controllers=None) -> list[dict]:
    """One row per (flight, controller): position RMSE (m) per law, or the status where a flight did not complete."""
    out = []
    for name, scenario in flights().items():
        for controller in controllers or [e.name for e in registry.BUILT_IN]:
            row = {"flight": name, "controller": controller}
            for law, options in LAWS.items():
                run = fly(prepare_flight(scenario, controller=controller, plant="mujoco", options=options))
                row[law] = M.rmse(run)["position"] if run.status.value == "completed" else str(run.status)
            out.append(row)
    return out


def main() -> None:
    print(f"{'flight':<15}{'controller':<12}" + "".join(f"{law + ' [m]':>16}" for law in LAWS))
    for row in rows():
        cells = [f"{v:>16.4g}" if isinstance(v, float) else f"{v:>16}" for v in (row[law] for law in LAWS)]
        print(f"{row['flight']:<15}{row['controller']:<12}" + "".join(cells))


if __name__ == "__main__":
    main()
