"""A vehicle file as quadsim reads it: its world and parameters, or the one reason it cannot be flown.

``load_vehicle`` is what every flight and ``quadsim vehicle check`` go through: MuJoCo's own compile errors (a
misspelt element, an inertia no rigid body can have) and quadsim's refusals (``VehicleParams.from_model``: no free
body, a missing rotor actuator, rotors that are not two opposite pairs, ...) both come out as one
``VehicleModelError`` line. ``describe`` is the report ``quadsim vehicle check`` and ``quadsim vehicles`` print:
every number quadsim takes from the file and what the file leaves out (rotor speeds, without which ``[aero]`` and
rotor-speed motors are refused).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from quadsim.errors import VehicleModelError
from quadsim.sim.world import build_world
from quadsim.vehicle.mixer import Mixer
from quadsim.vehicle.params import VehicleParams


def load_vehicle(path: Path) -> tuple[mujoco.MjModel, VehicleParams]:
    """The compiled world (a floor added) and the parameters of a vehicle file.

    Raises:
        FileNotFoundError: no file at ``path``.
        VehicleModelError: MuJoCo cannot compile it, it has nothing to stand on, or quadsim cannot fly it; the
            message is one line naming the element.
    """
    if not Path(path).is_file():
        raise FileNotFoundError(f"no MJCF file at {path}")
    try:
        world = build_world(path)
    except ValueError as exc:  # MuJoCo's compile errors, and a vehicle without collision geoms
        lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
        text = lines[0].removeprefix("Error: ") if lines else type(exc).__name__
        where = f" ({'; '.join(lines[1:])})" if len(lines) > 1 else ""
        raise VehicleModelError(f"{text}{where}") from None
    return world, VehicleParams.from_model(world)


def describe(path: Path) -> tuple[str, ...]:
    """The report of a vehicle file, line by line: every number quadsim reads from it, what it leaves out, its
    mixer and the default design's fastest pole (raises as ``load_vehicle``)."""
    from quadsim.controllers.base import DesignContext
    from quadsim.controllers.design import BrysonWeights
    from quadsim.controllers.lqr import full_state_lqr_gain
    from quadsim.vehicle.linear import hover_model

    _, p = load_vehicle(path)
    mixer = Mixer.from_params(p)
    hover = p.hover_rotor_thrust
    lines = [
        f"mass {p.mass:.4g} kg, inertia diag({p.inertia[0]:.4g}, {p.inertia[1]:.4g}, {p.inertia[2]:.4g}) kg m^2, "
        f"gravity {p.gravity:.4g} m/s^2",
        f"layout {p.layout}: arm {p.arm:.4g} m, yaw coefficient Cd {p.yaw_coeff:.4g} m, rotor radius "
        f"{p.rotor_radius:.4g} m",
    ]
    for i, (pos, sign) in enumerate(zip(p.rotor_positions, p.yaw_signs)):
        spin = "counter-clockwise" if sign < 0 else "clockwise"
        lines.append(f"  rotor{i + 1} at body ({pos[0]:+.4g}, {pos[1]:+.4g}, {pos[2]:+.4g}) m, reaction torque "
                     f"{'+' if sign > 0 else '-'}Cd T (spins {spin} seen from above)")
    lines.append(f"thrust per rotor {p.thrust_min:.4g} .. {p.thrust_max:.4g} N; hover {hover:.4g} N per rotor "
                 f"({100 * (hover - p.thrust_min) / (p.thrust_max - p.thrust_min):.0f} % of the range), "
                 f"thrust-to-weight {4 * p.thrust_max / p.hover_thrust:.3g}")
    if p.motor_constant is not None:
        lines.append(f"motor constant {p.motor_constant:.4g} N/(rad/s)^2: rotor speed up to "
                     f"{p.rotor_speed_max:.4g} rad/s, {np.sqrt(hover / p.motor_constant):.4g} rad/s at hover")
    else:
        lines.append("no motor_constant numeric: rotor speeds are unknown, so [aero] and plant.motor_model = "
                     "\"speed\" are refused (every other flight is not)")
    lines.append("mixer, wrench [T, tau_x, tau_y, tau_z] = M @ [T1, T2, T3, T4]:")
    lines += ["  " + " ".join(f"{v:+10.4g}" for v in row) for row in mixer.matrix]
    model = hover_model(p)
    K = full_state_lqr_gain(DesignContext(params=p, rate_hz=100.0), BrysonWeights())
    fastest = float(np.abs(np.linalg.eigvals(model.A - model.B @ K)).max())
    lines.append(f"hover model: m g = {p.hover_thrust:.4g} N; open loop 12 poles at 0 (double integrators); the "
                 f"default full-state LQR (model3) closes it with its fastest pole at {fastest:.3g} rad/s")
    return tuple(lines)
