"""A Gymnasium environment on ``quadsim.Simulator``: any scenario, plant and mismatch, one control period a step.

    pip install -e ".[gym]"
    import gymnasium, quadsim.gym
    env = gymnasium.make("quadsim/FigureEight-v0", plant="mujoco")    # or quadsim/Hover-v0, or QuadsimEnv(...)

**Observation** (24 float64): the measured 12-state y (thesis order: x, xdot, y, ydot, z, zdot, phi, phidot, theta,
thetadot, psi, psidot; m, m/s, rad, rad/s; sensor noise included), then the tracking error y - x_ref (the same
units, the yaw error wrapped into [-pi, pi), zero on axes the scenario does not reference). The entries of channels
the scenario's sensors do not provide (``[sensors] channels``) are 0; the reward is computed from the observation, so
a scenario to learn on should provide position.

**Action** (4 float64 in [-1, 1], clipped): with ``action="thrusts"`` (default) the rotor thrusts, -1 for the
rotors' least and +1 for their most; with ``action="wrench"`` the wrench about hover,
``[T, tau_x, tau_y, tau_z] = u_hover + a * u_scale`` with ``u_hover = [m g, 0, 0, 0]`` and
``u_scale = [m g, d (Tmax - Tmin), d (Tmax - Tmin), 2 Cd (Tmax - Tmin)]`` (``ACTION_SCALE``), through the mixer.

**Reward**, per step of dt seconds: ``-dt (|e_p|^2 / 0.1^2 + e_psi^2 / 0.2^2 + 0.01 |a - a_hover|^2)``, with e_p the
3-D position error over referenced axes (m), e_psi the wrapped yaw error if referenced (rad), and a_hover the
action that holds hover: tracking error and control effort in Bryson's units (0.1 m, 0.2 rad).

**Episode**: ``terminated`` when the flight crashes or diverges, ``truncated`` at the scenario's end; ``info``
holds ``t`` (s), ``status`` and, at the end, ``run`` (the ``Run``: metrics, plots, recording as ``quadsim.fly``'s).
``reset(seed=N)`` flies the scenario with sensor-noise seed N; ``reset()`` draws the noise seed from the env's
``np_random`` (Gymnasium's convention: fresh noise each episode, a reproducible sequence after a seeded reset).
The physics is deterministic.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike

from quadsim.scenario import Scenario
from quadsim.sim.simulator import Simulator
from quadsim.vehicle import state as S
from quadsim.vehicle.heading import yaw_difference

POSITION_SCALE = 0.1
"""m: a position error of this size costs 1 per second."""
YAW_SCALE = 0.2
"""rad: a yaw error of this size costs 1 per second."""
EFFORT_WEIGHT = 0.01
"""Cost per second of a unit squared action deviation from hover."""


class QuadsimEnv(gymnasium.Env):
    """A quadsim scenario as a Gymnasium environment (module docstring).

    Args:
        scenario: a shipped scenario's name, a TOML path or a ``Scenario``.
        plant: ``"mujoco"``, ``"nonlinear"`` or ``"linear"``; default the scenario's.
        rate_hz: control rate (steps per simulated second); default the scenario's, else 100 Hz.
        action: ``"thrusts"`` or ``"wrench"``.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: str | Path | Scenario = "hover", plant: str | None = None,
                 rate_hz: float | None = None, action: str = "thrusts"):
        if action not in ("thrusts", "wrench"):
            raise ValueError(f"action must be 'thrusts' or 'wrench', got {action!r}")
        self.sim = Simulator(scenario, plant=plant, rate_hz=rate_hz, name=f"gym-{action}")
        self.action_kind = action
        p = self.sim.params
        self._lo, self._hi = p.thrust_min, p.thrust_max
        self._hover = np.array([p.hover_thrust, 0.0, 0.0, 0.0])
        span = p.thrust_max - p.thrust_min
        self.action_scale = np.array([p.hover_thrust, p.arm * span, p.arm * span, 2.0 * p.yaw_coeff * span])
        self.hover_action = (self.command_to_action(np.full(4, p.hover_rotor_thrust)) if action == "thrusts"
                             else np.zeros(4))
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2 * S.NX,), dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float64)
        flight = self.sim.flight
        referenced = set(flight.trajectory.referenced)
        self._scored = np.array([S.AXIS_INDEX[a] for a in ("x", "y", "z") if a in referenced], dtype=int)
        self._yaw_scored = "psi" in referenced
        self._free = flight.trajectory.free

    def command_to_action(self, command: np.ndarray) -> np.ndarray:
        """The action that asks for a command (rotor thrusts in N, or a wrench in N and N m, by ``action``)."""
        command = np.asarray(command, dtype=float)
        if self.action_kind == "thrusts":
            return 2.0 * (command - self._lo) / (self._hi - self._lo) - 1.0
        return (command - self._hover) / self.action_scale

    def _command(self, action: np.ndarray) -> np.ndarray:
        a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
        if self.action_kind == "thrusts":
            return self._lo + 0.5 * (a + 1.0) * (self._hi - self._lo)
        return self._hover + a * self.action_scale

    def _observe(self, y: np.ndarray) -> np.ndarray:
        x_ref = self.sim.reference_state() if not self.sim.done else self.sim.result().x_ref[-1]
        e = y - x_ref
        e[S.PSI] = yaw_difference(y[S.PSI], x_ref[S.PSI])
        e[self._free] = 0.0
        return np.nan_to_num(np.concatenate([y, e]), nan=0.0)  # channels the sensors do not provide read 0

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is None:  # Gymnasium's convention: an unseeded episode gets fresh randomness from np_random
            seed = int(self.np_random.integers(2**31))
        y = self.sim.reset(seed=seed)
        return self._observe(y), {"t": 0.0, "status": "flying"}

    def step(self, action: ArrayLike) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
        command = self._command(a)
        dt = self.sim.dt
        if self.action_kind == "thrusts":
            y, done = self.sim.step(thrusts=command)
        else:
            y, done = self.sim.step(wrench=command)
        obs = self._observe(y)
        e = obs[S.NX:]
        cost = float(e[self._scored] @ e[self._scored]) / POSITION_SCALE**2
        if self._yaw_scored:
            cost += float(e[S.PSI]) ** 2 / YAW_SCALE**2
        cost += EFFORT_WEIGHT * float(np.sum((a - self.hover_action) ** 2))
        reward = -dt * cost
        info = {"t": self.sim.t if not done else self.sim.result().flown_s, "status": "flying"}
        terminated = truncated = False
        if done:
            run = self.sim.result()
            info.update(status=str(run.status), run=run)
            terminated = run.status.failed
            truncated = not terminated
        if not math.isfinite(reward):
            reward, terminated, truncated = -1e6, True, False
        return obs, reward, terminated, truncated, info


def _register() -> None:
    for env_id, scenario in (("quadsim/Hover-v0", "hover"), ("quadsim/FigureEight-v0", "figure8")):
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="quadsim.gym:QuadsimEnv", kwargs={"scenario": scenario})


_register()
