"""Latency compensation: the state now, predicted from a late measurement and the commands already sent.

A measurement that arrives ``latency`` s late (``[sensors] latency``) is the vehicle as it was then, and a command
that takes effect ``delay`` s after it was computed (``controller.delay``) acts on the vehicle as it will be then.
A design option, ``compensate_latency``, closes that gap for any built-in design: before the law sees the
measurement, ``LatencyPredictor`` carries it forward over latency + delay with the hover model (linearized at
the measured heading, ``quadsim.vehicle.linear.hover_model``), integrating exactly (zero-order hold) the
commands in effect over that interval: the ones this controller already sent, as the mixer delivers them (clipped
to the rotors' limits), and hover before the first. The law then works on the predicted state as if nothing were
late: a Smith-predictor in state form (Smith 1957; for state feedback, e.g. Franklin, Powell and Workman,
"Digital Control of Dynamic Systems", the delay section).

It needs the whole state at one age: every sensor channel, each continuous and equally late.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy.linalg import expm

from quadsim.controllers.base import Controller, DesignContext, ReferenceSamples
from quadsim.errors import DesignError
from quadsim.vehicle import state as S
from quadsim.vehicle.linear import hover_model
from quadsim.vehicle.mixer import Mixer


class LatencyPredictor:
    """The state at ``t + delay`` from a measurement of the state at ``t - latency`` (s).

    Args:
        ctx: the design context (the nominal vehicle, the control rate, the latency and the delay).
    """

    def __init__(self, ctx: DesignContext):
        if ctx.latency is None:
            raise DesignError("compensate_latency needs every sensor channel continuous and equally late (one "
                              "[sensors] latency, no channel rate of its own)")
        if set(ctx.sensors) != set(S.ALL_CHANNELS):
            raise DesignError("compensate_latency predicts the whole state: it needs all four sensor channels")
        self.params, self.latency, self.delay = ctx.params, ctx.latency, ctx.delay
        self.mixer = Mixer.from_params(ctx.params)
        self.u_op = np.array([ctx.params.hover_thrust, 0.0, 0.0, 0.0])
        span = self.latency + self.delay
        self._sent: deque[tuple[float, np.ndarray]] = deque(maxlen=int(np.ceil(span * ctx.rate_hz + 1e-9)) + 2)

    def reset(self) -> None:
        self._sent.clear()

    def sent(self, t: float, wrench: np.ndarray) -> None:
        """The command computed at t (a wrench [T, tau_x, tau_y, tau_z], N and N m), in effect from t + delay as the
        mixer delivers it."""
        thrusts, _ = self.mixer.allocate(np.asarray(wrench, dtype=float))
        self._sent.append((t + self.delay, self.mixer.wrench(thrusts)))

    def predict(self, y: np.ndarray, t: float) -> np.ndarray:
        """The 12-state at t + delay from y, the state at t - latency (before take-off: the initial state)."""
        model = hover_model(self.params, heading=float(y[S.PSI]))
        start, end = max(t - self.latency, 0.0), t + self.delay
        cuts = [start] + [e for e, _ in self._sent if start < e < end] + [end]
        x = y - model.x_op
        nx, nu = S.NX, S.NU
        M = np.zeros((nx + nu, nx + nu))
        M[:nx, :nx], M[:nx, nx:] = model.A, model.B
        for a, b in zip(cuts[:-1], cuts[1:]):
            if b <= a:
                continue
            E = expm(M * (b - a))
            x = E[:nx, :nx] @ x + E[:nx, nx:] @ (self._in_effect(a) - self.u_op)
        return x + model.x_op

    def _in_effect(self, when: float) -> np.ndarray:
        """The wrench in effect at ``when``: the latest sent that has taken effect by then, else hover."""
        wrench = self.u_op
        for effect, w in self._sent:
            if effect <= when + 1e-12:
                wrench = w
        return wrench


class Compensated(Controller):
    """A built-in design (a ``Controller`` that commands a wrench) flown on the predicted state
    (``LatencyPredictor``): what it returns, and everything the loop reads back from it (``estimate``,
    ``fallbacks``, ``stats``, and ``preview`` and a gain ``K`` before take-off), are its own; its
    ``estimate`` is the prediction when it has none of its own. It reads every channel (the prediction needs
    them)."""

    def __init__(self, inner: Controller, ctx: DesignContext):
        if inner.command != "wrench":
            raise DesignError("compensate_latency predicts with the wrench a design commands; this one commands "
                              "rotor thrusts")
        self.inner, self.predictor = inner, LatencyPredictor(ctx)
        self.preview = inner.preview
        self.K = getattr(inner, "K", None)  # the loop's rate check reads a gain, where there is one
        self._predicted = np.zeros(S.NX)

    def reset(self, x0: np.ndarray, reference: ReferenceSamples) -> None:
        self.predictor.reset()
        self._predicted = x0.copy()
        self.inner.reset(x0, reference)

    def update(self, j: int, t: float, y: np.ndarray) -> np.ndarray:
        self._predicted = self.predictor.predict(y, t)
        wrench = np.asarray(self.inner.update(j, t, self._predicted), dtype=float)
        self.predictor.sent(t, wrench)
        return wrench

    @property
    def estimate(self) -> np.ndarray:  # type: ignore[override]  # read-only here; a plain attribute in the base
        own = self.inner.estimate
        return own if isinstance(own, np.ndarray) else self._predicted

    @property
    def fallbacks(self) -> int:  # type: ignore[override]  # the inner design's count
        return self.inner.fallbacks

    def stats(self) -> dict[str, float]:
        return self.inner.stats()


def compensated(controller: Controller, ctx: DesignContext) -> Controller:
    """A built-in design, flown on the predicted state when its options ask for it (``compensate_latency``, a
    ``DesignOptions`` field) and there is a latency or a delay to compensate."""
    if not ctx.options.compensate_latency or (ctx.latency == 0.0 and ctx.delay == 0.0):
        return controller  # nothing is late: the design flies as it is, whatever its sensors
    return Compensated(controller, ctx)

