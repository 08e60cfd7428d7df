"""A cascaded PD controller for quadsim, in the heading-aligned frame: position PD to a tilt, attitude PD to torques."""

import math
from dataclasses import dataclass

import numpy as np

import quadsim
from quadsim import state as S


@dataclass
class PDOptions:
    """Gains (1/s^2 and 1/s) of the position and attitude loops, and the largest tilt commanded (rad)."""

    kp: float = 4.0
    kd: float = 3.0
    kp_attitude: float = 150.0
    kd_attitude: float = 25.0
    max_tilt: float = 0.5


class PDController(quadsim.Controller):
    """cascaded PD: position to tilt, tilt to torque (an example plugin)"""

    options = PDOptions
    default_rate_hz = 100.0

    def __init__(self, ctx: quadsim.DesignContext):
        self.o, self.p = ctx.options, ctx.params
        self.regulated = np.ones(3)
        self.regulated[[i for i, s in enumerate(S.POSITION) if s in ctx.free]] = 0.0  # free axes: no position error

    def update(self, j, t, y):
        o, p, r = self.o, self.p, self.reference.x[j]
        e = self.regulated * (r[S.POSITION] - y[S.POSITION])
        a = o.kp * e + o.kd * (r[S.VELOCITY] - y[S.VELOCITY])          # world-frame acceleration, m/s^2
        c, s = math.cos(y[S.PSI]), math.sin(y[S.PSI])
        ax, ay = c * a[0] + s * a[1], -s * a[0] + c * a[1]              # in the heading frame
        theta = float(np.clip(r[S.THETA] + ax / p.gravity, -o.max_tilt, o.max_tilt))
        phi = float(np.clip(r[S.PHI] - ay / p.gravity, -o.max_tilt, o.max_tilt))
        thrust = p.mass * (p.gravity + a[2]) / (math.cos(y[S.PHI]) * math.cos(y[S.THETA]))
        yaw = (r[S.PSI] - y[S.PSI] + math.pi) % (2 * math.pi) - math.pi
        Jx, Jy, Jz = p.inertia
        return [thrust, Jx * (o.kp_attitude * (phi - y[S.PHI]) - o.kd_attitude * y[S.PHIDOT]),
                Jy * (o.kp_attitude * (theta - y[S.THETA]) - o.kd_attitude * y[S.THETADOT]),
                Jz * (0.3 * o.kp_attitude * yaw - 0.5 * o.kd_attitude * y[S.PSIDOT])]
