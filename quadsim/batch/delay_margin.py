"""The delay margin of a design: the largest sensor latency it still flies, computed and flown.

The latency is ``[sensors] latency``: every channel's reading reaches the controller that long after it was taken
(``quadsim.sim.sensing``), a whole number d of physics steps h (``plant.physics_dt``). Margins are counted in
physics steps: the answer is exact to one step, and a finer grid is a finer ``physics_dt``.

**Computed** (the theory): the design's closed loop on the hover model (the linear plant's own matrices,
``quadsim.sim.plant.LinearPlant.matrices``, stepped exactly over each physics step) with its small-signal law
(``Controller.linear_law``) updated every N physics steps and each command held until the next, the measurement
handed to update j being the state d steps before it. Over one control update that loop is a linear map of

    z_j = [x_{jN}, x_{(j-1)N}, ..., x_{(j-p)N}, w_{j-1}, ..., w_{j-p}, s_j]      (p = ceil(d / N))

(the plant's state at the last p + 1 updates, the wrenches held since, the law's own state): the reading is
``x_{jN-d} = Ad^(pN-d) x_{(j-p)N} + G_(pN-d) w_{j-p}`` (G_m the response of m steps to a held wrench). The loop is
stable at d while that map's spectral radius is below 1; the computed margin is the largest such d below the first
that is not.

**Flown** (what "flies" means, decided in the estimator issue): a 120 s hover started 0.1 m off in x, y and z and
0.1 rad off in yaw flies a latency when it completes and its position error's peak over the last 20 s is below
its peak over the first 20 s. The flown margin is the largest latency that flies, by bisection on the physics
steps between one that flies and one that does not (a latency that flies is taken to fly at every smaller one).

**The figure-eight's margin**: the largest latency at which ``figure8_fast`` completes with a position RMSE at most
twice its RMSE without latency, by the same bisection.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from quadsim.controllers.base import LinearLaw
from quadsim.outputs import metrics as M
from quadsim.scenario import Scenario, load_scenario
from quadsim.sim.flight import Flight, prepare_flight
from quadsim.sim.loop import fly
from quadsim.sim.plant import LinearPlant
from quadsim.sim.run import Run
from quadsim.sim.status import Status
from quadsim.vehicle import state as S
from quadsim.vehicle.linear import zoh_matrices

TRIAL_S = 120.0
"""s: the hover trial's length"""
WINDOW_S = 20.0
"""s: the windows at its start and end whose position-error peaks are compared"""
OFFSET_M, OFFSET_YAW = 0.1, 0.1
"""the trial's initial offsets: m in x, y and z, rad in yaw"""
FIGURE_EIGHT_FACTOR = 2.0
"""the figure-eight flies a latency when its position RMSE is at most this times its RMSE without latency"""
MAX_STEPS = 2000
"""the longest latency looked at, physics steps (4 s at the default 2 ms)"""


def hover_trial(base: Scenario | None = None) -> Scenario:
    """The flown margin's hover: ``base``'s vehicle, plant and sensors (default the shipped ``hover``), holding
    1 m for ``TRIAL_S`` from the offsets above, without noise, wind or latency of its own."""
    base = base if base is not None else load_scenario("hover")
    hold = {"x": 0.0, "y": 0.0, "z": 1.0, "psi": 0.0}
    return base.with_overrides(
        duration=TRIAL_S,
        reference={"interpolation": "linear", "waypoints": [{"t": 0.0, **hold}, {"t": TRIAL_S, **hold}]},
        initial={"position_offset": [OFFSET_M] * 3, "velocity": [0.0] * 3, "attitude_offset": [0.0, 0.0, OFFSET_YAW]},
    )


def late(scenario: Scenario, steps: int) -> Scenario:
    """``scenario`` with every channel's reading ``steps`` physics steps late."""
    return scenario.with_overrides(sensors={"latency": steps * scenario.plant.physics_dt})


# --- computed -------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class HoverLoop:
    """What the computed margin needs of a design and its plant.

    Attributes:
        law: the design's small-signal law; every: physics steps per control update (N).
        Ad, Gd: the plant over one physics step, ``x+ = Ad x + Gd w`` (w: the wrench's deviation from hover trim,
            through the nominal mixer; x the linear plant's state, its first 12 entries the 12-state).
    """

    law: LinearLaw
    every: int
    Ad: np.ndarray
    Gd: np.ndarray

    @classmethod
    def of(cls, flight: Flight) -> HoverLoop | None:
        """The loop of a flight prepared on the linear plant; None when its controller gives no linear law."""
        plant, contract = flight.plant, flight.contract
        if not isinstance(plant, LinearPlant):
            raise ValueError(f"the computed delay margin is of the linear plant, not {plant.kind}")
        law = contract.linear_law() if contract is not None else None
        if law is None:
            return None
        A, B = plant.matrices()
        Ad, Gd = zoh_matrices(A, B @ np.linalg.inv(flight.mixer.matrix), plant.physics_dt)
        return cls(law, flight.updates_every * flight.physics_steps, Ad, Gd)

    def _held(self, m: int) -> tuple[np.ndarray, np.ndarray]:
        """(Ad^m, G_m): m physics steps from a state, under a held wrench."""
        n = self.Ad.shape[0]
        power, response = np.eye(n), np.zeros((n, 4))
        for _ in range(m):
            response = self.Ad @ response + self.Gd
            power = self.Ad @ power
        return power, response

    def update_map(self, d: int) -> np.ndarray:
        """The closed loop over one control update at a latency of d physics steps (the module docstring's z)."""
        N, law = self.every, self.law
        n, ns = self.Ad.shape[0], law.A.shape[0]
        p = -(-d // N)
        size = n * (p + 1) + 4 * p + ns
        T = np.zeros((size, size))
        x_at = [slice(i * n, (i + 1) * n) for i in range(p + 1)]  # x_{(j-i)N}
        w_at = [slice(n * (p + 1) + 4 * i, n * (p + 1) + 4 * (i + 1)) for i in range(p)]  # w_{j-1-i}
        s_at = slice(size - ns, size)
        # the reading, as a map of z: e = R z
        power, response = self._held(p * N - d)
        R = np.zeros((S.NX, size))
        R[:, x_at[p]] = power[:S.NX]
        if p:
            R[:, w_at[p - 1]] = response[:S.NX]
        W = law.D @ R  # the wrench w_j
        W[:, s_at] += law.C
        full, held = self._held(N)
        T[x_at[0]] = held @ W
        T[x_at[0], x_at[0]] += full
        for i in range(1, p + 1):
            T[x_at[i], x_at[i - 1]] = np.eye(n)
        if p:
            T[w_at[0]] = W
            for i in range(1, p):
                T[w_at[i], w_at[i - 1]] = np.eye(4)
        T[s_at] = law.B @ R
        T[s_at, s_at] += law.A
        return T

    def radius(self, d: int) -> float:
        """The spectral radius of the loop over one control update at a latency of d physics steps."""
        return float(np.max(np.abs(np.linalg.eigvals(self.update_map(d)))))


def computed_margin(loop: HoverLoop, max_steps: int = MAX_STEPS) -> int | None:
    """The largest latency (physics steps) below the first at which the loop's spectral radius reaches 1 (found
    by doubling, then bisection: the radius is taken to grow with the latency); None when the loop is not stable
    without latency, ``max_steps`` when it is at every latency up to it."""
    return last_true(lambda d: loop.radius(d) < 1.0, max_steps, guess=max_steps // 64)


# --- flown -----------------------------------------------------------------------------------------------------


def hover_flies(run: Run) -> bool:
    """Decision 2: the trial completed and its position error's peak over the last ``WINDOW_S`` is below its peak
    over the first."""
    if run.status is not Status.COMPLETED:
        return False
    error = np.linalg.norm(run.x[:, S.POSITION] - run.x_ref[:, S.POSITION], axis=1)
    first, last = error[run.t < WINDOW_S], error[run.t >= run.t[-1] - WINDOW_S]
    return bool(last.max() < first.max())


def flown_margin(trial: Scenario, controller: str, plant: str, guess: int = 0, max_steps: int = MAX_STEPS,
                 on_flight: Callable[[int, bool], None] | None = None) -> int | None:
    """The largest latency (physics steps) at which ``controller`` flies the hover ``trial`` on ``plant``
    (``hover_flies``), searched from ``guess`` (the computed margin, say); None when it flies at none.
    ``on_flight(steps, flew)`` hears every flight."""

    def flies(d: int) -> bool:
        flew = hover_flies(fly(prepare_flight(late(trial, d), controller, plant)))
        if on_flight is not None:
            on_flight(d, flew)
        return flew

    return last_true(flies, max_steps, guess)


def figure_eight_margin(scenario: Scenario, controller: str, plant: str, guess: int = 0,
                        max_steps: int = MAX_STEPS) -> int | None:
    """The largest latency (physics steps) at which ``controller`` completes ``scenario`` (``figure8_fast``) on
    ``plant`` with a position RMSE at most ``FIGURE_EIGHT_FACTOR`` times its RMSE without latency; None when it
    does not complete it without latency."""
    on_time = fly(prepare_flight(scenario, controller, plant))
    if on_time.status is not Status.COMPLETED:
        return None
    limit = FIGURE_EIGHT_FACTOR * M.rmse(on_time)["position"]

    def flies(d: int) -> bool:
        run = fly(prepare_flight(late(scenario, d), controller, plant))
        return run.status is Status.COMPLETED and M.rmse(run)["position"] <= limit

    return last_true(flies, max_steps, guess, known_true=0)


def last_true(test: Callable[[int], bool], limit: int, guess: int = 0, known_true: int | None = None) -> int | None:
    """The largest d in [0, limit] with ``test(d)`` true below the first false, for a test that is true up to some
    d and false beyond: ``guess`` first, then steps doubling away from it until the answer is bracketed, then
    bisection (a good guess: two tests). None when no d >= 0 passes, ``limit`` when it does. ``known_true``: a d
    already known to pass (not tested again)."""
    guess = min(max(guess, 0), limit)
    good: int | None = known_true
    bad: int | None = None
    if good is None or guess > good:
        if test(guess):
            good = guess
        else:
            bad = guess
    step = 1
    while good is None:  # below a failing guess
        assert bad is not None
        if bad == 0:
            return None
        d = max(bad - step, 0)
        if test(d):
            good = d
        else:
            bad = d
        step *= 2
    step = 1
    while bad is None:  # above a passing one
        if good >= limit:
            return limit
        d = min(good + step, limit)
        if test(d):
            good = d
        else:
            bad = d
        step *= 2
    while bad - good > 1:
        middle = (good + bad) // 2
        if test(middle):
            good = middle
        else:
            bad = middle
    return good
