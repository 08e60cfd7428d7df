"""What every controller is given and what it must provide.

A controller is designed once, at construction, from a ``DesignContext``: the nominal vehicle's parameters (from
which it derives its design model with ``quadsim.linear``), its update rate, which state entries are free, the
scenario's measurement-noise levels and its own options. It never sees MuJoCo.

At every control update the loop calls ``update(t, y, ref)`` with the (noisy) measured 12-state and a window of
the reference starting now (row 0) and reaching ``preview`` samples ahead at the controller's own period, and
gets back the body wrench [T, tau_x, tau_y, tau_z] (N, N m). The mixer turns it into rotor thrusts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol

import numpy as np

from quadsim import state as S
from quadsim.params import VehicleParams


class RefWindow(NamedTuple):
    """Reference samples at the controller's period from now on.

    Attributes:
        x: (H, 12) reference states (thesis order); row 0 is now.
        u: (H, 4) reference wrenches (N, N m), hover trim and feed-forward included.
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
        free: state indices whose error is not regulated (unreferenced positions, see quadsim.reference).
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
    fallbacks: int
    """How many of its updates so far used a fallback command (0 for controllers that have none)."""

    def reset(self, x0: np.ndarray) -> None:
        """Start of a flight at (believed) state x0."""

    def update(self, t: float, y: np.ndarray, ref: RefWindow) -> np.ndarray:
        """The wrench to hold until the next update, from the measurement y (12) at time t (s)."""

    def stats(self) -> dict[str, float]:
        """Counters for metrics (e.g. ``mpc_fallbacks``); empty for most controllers."""


def tracking_error(y: np.ndarray, x_ref: np.ndarray, free: np.ndarray) -> np.ndarray:
    """State error ``y - x_ref`` with free entries zeroed and the yaw error wrapped into [-pi, pi)."""
    e = y - x_ref
    e[free] = 0.0
    e[S.PSI] = (e[S.PSI] + math.pi) % (2.0 * math.pi) - math.pi
    return e
