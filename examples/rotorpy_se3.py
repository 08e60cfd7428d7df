"""RotorPy's own geometric controller (``rotorpy.controllers.quadrotor_control.SE3Control``, Lee, Leok and
McClamroch's SE(3) tracking law, IEEE CDC 2010) flown in quadsim through its public contract.

The adapter does what a flight stack's integration would: it hands the controller quadsim's measurement as a flight
stack reads it (``quadsim.state.flight_stack``: position, velocity, attitude quaternion, body rates) and the
reference with its acceleration, jerk and yaw rate (``ReferenceSamples``; RotorPy's SE3 law reads the jerk and
snap only in its other control abstractions), and flies the thrust and body moments it
returns as quadsim's wrench. RotorPy's controller knows nothing of quadsim's conventions (Euler order, signs, frames)
beyond that: if any of them were wrong, it would not fly. tests/test_se3_rotorpy.py flies it on every plant.

    quadsim run figure8 --controller examples/rotorpy_se3.py:SE3

Needs RotorPy (``pip install rotorpy``, in quadsim's test extra).
"""

from __future__ import annotations

import numpy as np

import quadsim
from quadsim import state as S


class SE3(quadsim.Controller):
    """RotorPy's SE3Control with the nominal vehicle's mass and inertia (the rest of its parameters, rotor layout and
    coefficients, are RotorPy's Hummingbird's: the controller uses them only for rotor speeds, which quadsim does not
    read: it flies the wrench)."""

    default_rate_hz = 100.0

    def __init__(self, ctx):
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.vehicles.hummingbird_params import quad_params

        Jx, Jy, Jz = ctx.params.inertia
        self.law = SE3Control({**quad_params, "mass": ctx.params.mass, "Ixx": Jx, "Iyy": Jy, "Izz": Jz})

    def update(self, j, t, y):
        now = quadsim.state.flight_stack(y)
        w, x, yq, z = now.quaternion
        r, a, jerk = self.reference.x[j], self.reference.acceleration[j], self.reference.jerk[j]
        flat = {"x": r[[S.X, S.Y, S.Z]], "x_dot": r[[S.XDOT, S.YDOT, S.ZDOT]], "x_ddot": a, "x_dddot": jerk,
                "x_ddddot": np.zeros(3), "yaw": r[S.PSI], "yaw_dot": r[S.PSIDOT]}
        command = self.law.update(t, {"x": now.position, "v": now.velocity, "q": np.array([x, yq, z, w]),
                                      "w": now.body_rates}, flat)
        return np.concatenate([[command["cmd_thrust"]], command["cmd_moment"]])


if __name__ == "__main__":
    run = quadsim.fly("figure8", SE3, plant="mujoco")
    print(run.status, f"{run.metrics['rmse']['position'] * 1e3:.2f} mm RMSE")
