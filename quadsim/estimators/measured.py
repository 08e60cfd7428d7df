"""The default estimator: each channel's latest reading as it was delivered, noise included."""

from __future__ import annotations

import numpy as np

from quadsim.estimators.base import Estimator, EstimatorContext, Pending, nan_state
from quadsim.vehicle import state as S


class Measured(Estimator):
    """What the sensors last delivered: each channel's latest reading (its three entries of the 12-state, noise
    included), NaN for a channel the scenario does not provide. No filtering, no prediction: the measurement the
    built-in designs were written for (model 5 and the MPC estimate what they need themselves).

    Args:
        ctx: the estimator context (unused: the readings say all this estimator needs).
    """

    summary = "each channel's latest reading as delivered, noise included (the default)"

    def __init__(self, ctx: EstimatorContext | None = None):
        self._y = nan_state()
        self._entries = S.CHANNEL_SLICES

    def reset(self, x0: np.ndarray) -> None:
        self._y[:] = np.nan  # every channel's first reading is delivered at t = 0, before the first estimate

    def fix(self, t: float, channel: str, value: np.ndarray) -> None:
        self._y[self._entries[channel]] = value

    def estimate(self, j: int, t: float, pending: Pending) -> np.ndarray:
        return self._y
