"""What every controller is given and what it must provide.

A controller is designed once, at construction, from a ``DesignContext``: the nominal vehicle's parameters (from
which it derives its design model with ``quadsim.vehicle.linear``), its update rate, which state entries are free, the
scenario's measurement-noise levels and its own options. It never sees MuJoCo.

The reference of a flight is known before take-off, so a controller is given all of it, sampled at its own
period, in ``reset(x0, reference)``: it may precompute whatever depends only on the reference (the static laws
fold their feed-forward into three vectors per update, ``quadsim.controllers.affine``). At the j-th control
update the loop calls ``update(j, t, y)`` with the (noisy) measured 12-state; rows j .. j + preview of the reference are "now" and the
preview. It returns the body wrench [T, tau_x, tau_y, tau_z] (N, N m); the mixer turns it into rotor thrusts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol

import numpy as np

from quadsim.vehicle import state as S
from quadsim.vehicle.heading import yaw_difference
from quadsim.vehicle.params import VehicleParams


class ReferenceSamples(NamedTuple):
    """A flight's reference at the controller's period: row j is the j-th control update.

    Attributes:
        x: (M + preview, 12) reference states (thesis order), held at the end so the last preview is defined.
        u: (M + preview, 4) reference wrenches (N, N m), hover trim and feed-forward included.
    """

    x: np.ndarray
    u: np.ndarray


@dataclass(frozen=True)
class NoiseLevels:
    """Measurement-noise standard deviations the scenario declares (m, m/s, rad, rad/s)."""

    position: float = 0.0
    velocity: float = 0.0
    attitude: float = 0.0
    rate: float = 0.0

    def per_state(self) -> np.ndarray:
        """(12,) standard deviation of each state entry's measurement noise."""
        std = np.empty(S.NX)
        std[S.POSITION], std[S.VELOCITY] = self.position, self.velocity
        std[S.ATTITUDE], std[S.RATE] = self.attitude, self.rate
        return std


@dataclass(frozen=True)
class DesignContext:
    """Everything a controller may be designed from.

    Attributes:
        params: the nominal vehicle (what the controller believes it flies).
        rate_hz: control update rate; discrete designs use the period 1 / rate_hz.
        free: state indices whose error is not regulated (unreferenced positions, see quadsim.sim.reference).
        noise: measurement-noise levels of the scenario.
        options: the controller's own options (already validated by its Options model).
    """

    params: VehicleParams
    rate_hz: float
    free: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    noise: NoiseLevels = NoiseLevels()
    options: Any = None

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz


class Controller(Protocol):
    """The protocol the simulation loop drives."""

    rate_hz: float
    preview: int
    """How many reference samples beyond the current one ``update`` reads."""
    estimate: np.ndarray | None
    """The controller's latest full-state estimate (12), or None if it uses the measurement as is."""
    # optional: ``fallbacks: int``, how many of its updates so far used a fallback command (the MPC)

    def reset(self, x0: np.ndarray, reference: ReferenceSamples) -> None:
        """Start of a flight at (believed) state x0, with the whole reference."""

    def update(self, j: int, t: float, y: np.ndarray) -> np.ndarray:
        """The wrench to hold until the next update, from the measurement y (12, read only) at time t (s)."""

    def stats(self) -> dict[str, float]:
        """Counters for metrics (e.g. ``mpc_fallbacks``); empty for most controllers."""


def tracking_error(y: np.ndarray, x_ref: np.ndarray, free: np.ndarray) -> np.ndarray:
    """State error ``y - x_ref`` with free entries zeroed and the yaw error wrapped into [-pi, pi)."""
    e = y - x_ref
    if free.size:
        e[free] = 0.0
    e[S.PSI] = yaw_difference(e.item(S.PSI), 0.0)
    return e
