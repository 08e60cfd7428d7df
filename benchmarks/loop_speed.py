"""How much the closed loop costs beyond the physics engine, and how fast every controller flies.

1. Overhead ratio: model 3 on ``scenarios/thesis.toml`` on MuJoCo, against bare ``mj_step`` of the same model for
   the same physics steps in the same process (the flight's own rotor commands replayed, so both pay for the same
   contacts).
2. Real-time factor of every controller on every plant on the thesis flight.
3. The nonlinear ODE plant against MuJoCo: the same flights, flown alternately, the best of five of each.
(What a user waits for end to end is ``benchmarks/end_to_end.py``.)

Prints numbers; asserts nothing.   python benchmarks/loop_speed.py [--quick | --plants]
"""

from __future__ import annotations

import platform
import sys
import time

import mujoco
import numpy as np

from quadsim.scenario import load_scenario

try:
    from quadsim.controllers import registry
    from quadsim.sim.flight import prepare_flight
    from quadsim.sim.loop import fly
except ImportError:  # quadsim 0.1's layout, for benchmarks/revisions.py
    from controllers import registry
    from quadsim.flight import prepare_flight
    from quadsim.sim import fly

CONTROLLERS = [e.name for e in getattr(registry, "BUILT_IN", None) or registry.REGISTRY]

PEERS = [
    ("gym-pybullet-drones, one drone (its README)", "15-21x"),
    ("safe-control-gym, quadrotor (its README)", "about 9x"),
    ("MuJoCo alone, this vehicle at 500 Hz (design notes)", "about 1,100x"),
]


def overhead_ratio(scenario, repeats: int = 7) -> tuple[float, float, float]:
    """(ratio, loop us per sample, bare us per sample) of model 3 on MuJoCo: the best of ``repeats`` of each (the
    machine's noise only ever adds time), bare mj_step replaying the flight's own rotor commands."""
    loops, bares = [], []
    for _ in range(repeats):
        flight = prepare_flight(scenario, controller="model3", plant="mujoco")
        run = fly(flight)
        plant = flight.plant
        plant.reset(flight.x0, np.full(4, flight.params.hover_rotor_thrust))
        model, data, steps = plant.model, plant.data, flight.physics_steps
        commands, ctrl = run.thrust.copy(), data.ctrl
        start = time.perf_counter()
        for row in commands:
            ctrl[:] = row
            mujoco.mj_step(model, data, steps)
        bares.append((time.perf_counter() - start) / run.samples * 1e6)
        loops.append(run.wall_time_s / run.samples * 1e6)
    return min(loops) / min(bares), min(loops), min(bares)


def plants_side_by_side(scenario, controllers=("model3", "model1", "mpc"), repeats: int = 5) -> None:
    """Section 3: each controller's thesis flight on the nonlinear plant and on MuJoCo, flown alternately."""
    print("\n3. the nonlinear ODE plant against MuJoCo, thesis flight (best of 5 each, flown alternately)")
    for name in controllers:
        best = {"nonlinear": float("inf"), "mujoco": float("inf")}
        for _ in range(repeats):
            for plant in best:
                best[plant] = min(best[plant], fly(prepare_flight(scenario, controller=name, plant=plant)).wall_time_s)
        print(f"{name:<8} nonlinear {best['nonlinear'] * 1e3:6.0f} ms, mujoco {best['mujoco'] * 1e3:6.0f} ms: "
              f"nonlinear / mujoco {best['nonlinear'] / best['mujoco']:.2f}")


def main() -> None:
    quick = "--quick" in sys.argv  # section 1 only
    scenario = load_scenario("thesis")
    print(f"{platform.machine()}, Python {platform.python_version()}, mujoco {mujoco.__version__}")
    if "--plants" in sys.argv:  # section 3 only
        plants_side_by_side(scenario)
        return
    ratio, loop_us, bare_us = overhead_ratio(scenario)
    print(f"\n1. model 3, thesis flight, MuJoCo: {loop_us:.1f} us per 10 ms sample against {bare_us:.1f} us of bare "
          f"mj_step (5 physics steps): overhead ratio {ratio:.2f}; MuJoCo alone: {1e4 / bare_us:.0f}x real time")
    if quick:
        return
    print("\n2. real-time factor on the thesis flight (100 s simulated)")
    plants = ["linear", "nonlinear", "mujoco"]
    print(f"{'controller':<12}" + "".join(f"{p:>12}" for p in plants))
    for name in CONTROLLERS:
        factors = [100.0 / min(fly(prepare_flight(scenario, controller=name, plant=p)).wall_time_s for _ in range(3))
                   for p in plants]
        print(f"{name:<12}" + "".join(f"{f:>11.0f}x" for f in factors))
    plants_side_by_side(scenario)
    print("\npeers, for context:")
    for name, figure in PEERS:
        print(f"   {name}: {figure} real time")


if __name__ == "__main__":
    main()
