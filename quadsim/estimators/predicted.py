"""The ``predicted`` estimator: the state now, predicted from late readings and the commands already sent.

A measurement that arrives ``latency`` s late (``[sensors] latency``) is the vehicle as it was then, and a command
that takes effect ``delay`` s after it was computed (``controller.delay``) acts on the vehicle as it will be then.
``Predicted`` closes that gap for any controller: it carries the latest readings forward over latency + delay
with the hover model (linearized at the measured heading, ``quadsim.vehicle.linear.hover_model``), integrating
exactly (zero-order hold) the commands in effect over that interval, as the mixer delivers them (``pending``, the
estimator contract's), and hover before the first. The controller then works on the predicted state as if nothing
were late: a Smith predictor in state form (Smith 1957; for state feedback, e.g. Franklin, Powell and Workman,
"Digital Control of Dynamic Systems", the delay section). The built-in designs' option ``compensate_latency`` is
its shorthand.

It needs the whole state at one age: every sensor channel, each read once per update and all equally late.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from quadsim.errors import DesignError
from quadsim.estimators.base import EstimatorContext, Pending
from quadsim.estimators.measured import Measured
from quadsim.vehicle import state as S
from quadsim.vehicle.linear import hover_model
from quadsim.vehicle.mixer import Mixer


class Predicted(Measured):
    """The 12-state at ``t + delay``, predicted from the readings of the state at ``t - latency`` (s).

    Args:
        ctx: the estimator context (the nominal vehicle, each channel's latency, the controller's delay).
    Raises:
        DesignError: a channel is missing, read at a rate of its own, or later than another.
    """

    summary = "the latest readings carried forward over the latency and the delay with the hover model"

    def __init__(self, ctx: EstimatorContext):
        super().__init__(ctx)
        if {c.name for c in ctx.channels} != set(S.ALL_CHANNELS):
            raise DesignError("predicts the whole state: it needs all four sensor channels")
        latency = ctx.latency
        if latency is None:
            raise DesignError("needs every sensor channel continuous and equally late (one [sensors] latency, no "
                              "channel rate of its own)")
        self.params, self.latency, self.delay = ctx.params, latency, ctx.delay
        self.mixer = Mixer.from_params(ctx.params)
        self.u_op = np.array([ctx.params.hover_thrust, 0.0, 0.0, 0.0])

    def estimate(self, j: int, t: float, pending: Pending) -> np.ndarray:
        """The 12-state at t + delay from the readings of t - latency (before take-off: the initial state)."""
        y = self._y
        model = hover_model(self.params, heading=float(y[S.PSI]))
        start, end = max(t - self.latency, 0.0), t + self.delay
        effects = [(issued + self.delay, thrusts) for issued, thrusts in pending]
        cuts = [start] + [e for e, _ in effects if start < e < end] + [end]
        x = y - model.x_op
        nx, nu = S.NX, S.NU
        M = np.zeros((nx + nu, nx + nu))
        M[:nx, :nx], M[:nx, nx:] = model.A, model.B
        for a, b in zip(cuts[:-1], cuts[1:]):
            if b <= a:
                continue
            E = expm(M * (b - a))
            x = E[:nx, :nx] @ x + E[:nx, nx:] @ (self._in_effect(effects, a) - self.u_op)
        return x + model.x_op

    def _in_effect(self, effects: list[tuple[float, np.ndarray]], when: float) -> np.ndarray:
        """The wrench in effect at ``when``: the latest command that has taken effect by then, as the mixer
        delivers it, else hover."""
        wrench = self.u_op
        for effect, thrusts in effects:
            if effect <= when + 1e-12:
                wrench = self.mixer.wrench(thrusts)
        return wrench
