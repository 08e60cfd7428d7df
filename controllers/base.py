"""The controller contract: what a controller is given, what it returns, and when. It is stated here and only here
(docs/controllers.md shows this text); ``quadsim.sim.loop`` holds every controller to it.

What a controller is: an object with ``update(j, t, y)``. Subclass ``Controller`` and implement ``update``; every
other part below has a default there, and an object that is not a ``Controller`` may leave them out too. It is
built once before take-off by a factory: a callable taking a ``DesignContext`` (the nominal vehicle's parameters,
the control rate, the free state entries, the scenario's sensor noise and channels, and the controller's
validated options) and returning the controller. A class whose ``__init__`` takes the context is such a factory.
A factory may carry ``options`` (a pydantic model or a dataclass, validated like the built-ins' options, strictly:
unknown keys and wrong types refused), ``default_rate_hz``, ``summary``, ``aliases`` and ``continuous``. The
built-in factories are ``quadsim.controllers.registry``'s; a plugin declares its own (the entry-point group
``quadsim.controllers``), and any factory flies by import path (``mypkg.ctrl:PD``). Controllers never see MuJoCo,
only the derived models of ``quadsim.vehicle``.

When it is called: ``reset(x0, reference)`` once, before the first update, with the believed initial state and the
whole reference sampled at the control period (``ReferenceSamples``; row j is update j, plus ``preview`` rows
beyond the end). Then at every control update j (time t = j / rate_hz, s) ``update(j, t, y)`` with the 12-state
y that the flight's estimator hands on (``quadsim.estimators``). By default that is the measurement: what the
sensors have delivered by t (noise included; with ``[sensors] latency`` or a channel's own rate, an older reading,
``quadsim.sim.sensing``; the entries of channels the scenario's sensors do not provide are NaN). y is read-only:
in a noiseless flight it is the recorded state itself, and writing into it is the controller raising.

What it returns: a body wrench ``[T, tau_x, tau_y, tau_z]`` (N, N m: thrust along body z, torques about the body
axes), which the mixer turns into rotor thrusts, or with ``command = "thrusts"`` the four rotor thrusts (N),
clipped to the rotors' limits. It takes effect ``controller.delay`` after t (at once by default; the rotors hold
hover until the first one does) and is held until the next one does. The first command is checked: a shape other
than (4,) or a non-finite value is a ``ControllerError`` naming the controller; a later non-finite command ends
the flight as diverged. A controller that raises is named in the error with the update and the time (a
built-in one's exception keeps its traceback: it is a bug of quadsim's).

What the loop reads back: ``estimate``, when it is an array once ``reset`` has run, at every sample (the Run's
``estimate``); ``fallbacks``, when the controller sets it on the instance or on a class of its own, after every
update (the Run's ``fallbacks``); ``stats()`` once, at the end (metrics.json's counters). ``measures`` is checked
before take-off: a scenario whose sensors do not provide a channel it names refuses the controller. The flight never
calls ``linear_law()``: it gives the law's small-signal form about hover (``LinearLaw``) to analyses such as the
delay margin's theory (``quadsim.batch.delay_margin``), and is None by default.

A flight stack's view: ``quadsim.state.flight_stack(y)`` gives the measurement as position, velocity, attitude
quaternion (w, x, y, z) and body rates (p, q, r, about the body's forward, left and up axes), and the reference
carries its acceleration and jerk (``ReferenceSamples.acceleration``, ``.jerk``) beside its yaw rate.

Frames and units: the thesis state ``[x, xdot, y, ydot, z, zdot, phi, phidot, theta, thetadot, psi, psidot]``
(m, m/s, rad, rad/s; world frame z up, ZYX Euler angles), indexed by name in ``quadsim.state`` (``S.Z``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from quadsim.vehicle import state as S
from quadsim.vehicle.heading import yaw_difference
from quadsim.vehicle.params import VehicleParams


class ReferenceSamples(NamedTuple):
    """A flight's reference at the controller's period: row j is the j-th control update.

    Attributes:
        x: (M + preview, 12) reference states (thesis order), held at the end so the last preview is defined; the
            yaw rate is ``x[:, S.PSIDOT]``.
        u: (M + preview, 4) reference wrenches (N, N m), hover trim and feed-forward included.
        acceleration: (M + preview, 3) the reference position's acceleration (m/s^2, world frame), the path's own
            second derivative (the feed-forward of a geometric or flatness-based controller); None when the
            samples were made by hand without it.
        jerk: (M + preview, 3) its derivative (m/s^3): exact for a referenced axis, differentiated for a free one
            (``quadsim.sim.reference``); None likewise.
    """

    x: np.ndarray
    u: np.ndarray
    acceleration: np.ndarray | None = None
    jerk: np.ndarray | None = None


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
        sensors: the channels the scenario's sensors provide (of ``quadsim.vehicle.state.CHANNELS``); the
            measurement's other entries are NaN.
        options: the controller's own options (already validated by its Options model).
        latency: s, how late the measurement arrives when every channel is continuous and equally late
            (``[sensors] latency``), else None; delay: s, how long after an update its command takes effect
            (``controller.delay``). A design may compensate them (``compensate_latency``).
    """

    params: VehicleParams
    rate_hz: float
    free: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    noise: NoiseLevels = NoiseLevels()
    sensors: tuple[str, ...] = S.ALL_CHANNELS
    options: Any = None
    latency: float | None = 0.0
    delay: float = 0.0

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz


@dataclass(frozen=True)
class LinearLaw:
    """A controller's small-signal law about level hover at heading 0, one step per control update j:

        s_{j+1} = A s_j + B e_j,        w_j = C s_j + D e_j

    where e_j = y_j - x_hover is the handed-on 12-state's deviation from the hover it regulates (thesis order,
    m, m/s, rad, rad/s), w_j the wrench's deviation from hover trim ([T, tau_x, tau_y, tau_z], N and N m) and s_j
    the law's own state (its estimator's prior, say; none for a static law: A is 0x0). What the delay margin's
    theory needs (``quadsim.batch.delay_margin``).

    Attributes:
        A: (n, n); B: (n, 12); C: (4, n); D: (4, 12).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @classmethod
    def static(cls, D: np.ndarray) -> LinearLaw:
        """A law without a state of its own: ``w = D e``."""
        return cls(np.zeros((0, 0)), np.zeros((0, S.NX)), np.zeros((4, 0)), np.asarray(D, dtype=float))

    @classmethod
    def on_a_filter(cls, A: np.ndarray, B: np.ndarray, L: np.ndarray, C: np.ndarray, G: np.ndarray) -> LinearLaw:
        """A gain G (4, n) on the posterior of a filter of the model ``s+ = A s + B w`` (n states, of which the
        first 12 are the 12-state), corrected by ``post = prior + L (C e - C prior)`` with C (m, n) the selection
        of the measured entries: its state is the prior."""
        n = A.shape[0]
        keep = np.eye(n) - L @ C
        gain = L @ C[:, :S.NX]
        loop = A + B @ G
        return cls(loop @ keep, loop @ gain, G @ keep, G @ gain)


class Controller:
    """Base class of every controller; only ``update`` must be written.

    Attributes (class-level defaults; set them on the instance or the class):
        command: ``"wrench"`` (default: [T, tau_x, tau_y, tau_z] in N and N m, through the mixer) or ``"thrusts"``
            (the four rotor thrusts in N, clipped to the rotors' limits).
        preview: how many reference rows beyond the current one ``update`` reads (0).
        estimate: the latest full-state estimate (12,), or None if the controller uses the measurement as is; when
            it is an array at ``reset``, the loop records it at every sample.
        fallbacks: how many updates so far used a fallback command (0; the MPC counts its failed solves).
        default_rate_hz: the control rate when neither the scenario nor the command line sets one (100 Hz).
        continuous: designed in continuous time (the loop warns when the rate is slow for its closed loop, which
            it reads from a (4, 12) gain ``K`` if there is one).
        measures: the sensor channels ``update`` reads (all four by default: a full-state law); a flight whose
            scenario does not provide one of them is refused before it starts.
    """

    command: str = "wrench"
    preview: int = 0
    estimate: np.ndarray | None = None
    fallbacks: int = 0
    default_rate_hz: float = 100.0
    continuous: bool = False
    measures: tuple[str, ...] = S.ALL_CHANNELS

    def reset(self, x0: np.ndarray, reference: ReferenceSamples) -> None:
        """Start of a flight at the believed state x0 (12,) with the whole reference (kept as ``self.reference``)."""
        self.reference = reference

    def update(self, j: int, t: float, y: np.ndarray) -> np.ndarray:
        """The command to hold until the next update, from the measurement y (12,) at update j, time t (s)."""
        raise NotImplementedError(f"{type(self).__name__} must implement update(j, t, y)")

    def stats(self) -> dict[str, float]:
        """Counters for metrics.json (e.g. ``mpc_fallbacks``); none by default."""
        return {}

    def linear_law(self) -> LinearLaw | None:
        """The law's small-signal form about hover (``LinearLaw``), or None when it is not known (the delay margin
        is then only flown, not computed). Read after ``reset``."""
        return None


def tracking_error(y: np.ndarray, x_ref: np.ndarray, free: np.ndarray) -> np.ndarray:
    """State error ``y - x_ref`` with free entries zeroed and the yaw error wrapped into [-pi, pi)."""
    e = y - x_ref
    if free.size:
        e[free] = 0.0
    e[S.PSI] = yaw_difference(e.item(S.PSI), 0.0)
    return e
