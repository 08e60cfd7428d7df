"""Static state-feedback tracking laws: the thesis's models 1-4.

Every one of them is ``u = u_ref - K (y - x_ref)`` with a 4x12 gain K designed once on the hover model; they differ
only in how K is designed:

* model 3: continuous LQR (CARE) on all twelve states, inputs [T, tau_x, tau_y, tau_z];
* model 4: discrete LQR (DARE) on the ZOH discretization at the controller's period;
* models 1 and 2: cascades (``quadsim.controllers.cascade``), whose two linear loops compose into one such K.

``u_ref`` carries the hover trim and the reference's feed-forward (thrust from zddot, torques from the attitude
accelerations), ``x_ref`` the reference velocities and the attitude implied by the reference's acceleration, so the
law tracks a moving reference rather than only reacting to its error.
"""

from __future__ import annotations

import numpy as np

from quadsim.controllers.affine import AffineLaw
from quadsim.controllers.base import DesignContext, ReferenceSamples
from quadsim.controllers.design import BrysonWeights, dlqr, lqr
from quadsim.controllers.frame import law_frame
from quadsim.vehicle.heading import Projection, WrenchPair
from quadsim.vehicle.linear import discretize, hover_model


class StateFeedback(AffineLaw):
    """``u = u_ref - K e`` with e the tracking error in the law's frame (free entries ignored, yaw wrapped).

    Attributes:
        K: (4, 12) gain on the thesis state error, wrench units (N, N m) per state unit.
    """

    def __init__(self, K: np.ndarray, ctx: DesignContext):
        super().__init__(K, ctx.free, law_frame(ctx.options), WrenchPair(*ctx.params.inertia[:2]))
        self.K = np.ascontiguousarray(K)

    def reset(self, x0: np.ndarray, reference: ReferenceSamples) -> None:
        self.bind(self._feedforward, reference.x, reference.u)

    def _feedforward(self, P: Projection, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """u_ref + K z(x_ref): the reference's part of ``u_ref - K z(y - x_ref)``."""
        return P.wrench(U) + P.state(self.zero_free(X)) @ self.K_tracking.T


def full_state_lqr_gain(ctx: DesignContext, weights: BrysonWeights) -> np.ndarray:
    """Model 3's gain: CARE on the 12-state hover model."""
    model = hover_model(ctx.params)
    Q, R = weights.matrices(model.states, model.inputs, ctx.params)
    return lqr(model.A, model.B, Q, R)[0]


def discrete_lqr_gain(ctx: DesignContext, weights: BrysonWeights) -> np.ndarray:
    """Model 4's gain: DARE on the hover model discretized (ZOH) at the controller's period."""
    model = discretize(hover_model(ctx.params), ctx.dt)
    Q, R = weights.matrices(model.states, model.inputs, ctx.params)
    return dlqr(model.A, model.B, Q, R)[0]


def make_model3(ctx: DesignContext) -> StateFeedback:
    return StateFeedback(full_state_lqr_gain(ctx, ctx.options), ctx)


def make_model4(ctx: DesignContext) -> StateFeedback:
    return StateFeedback(discrete_lqr_gain(ctx, ctx.options), ctx)
