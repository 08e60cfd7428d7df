"""A flight you step yourself: for users who write their own control loop (as do-mpc and Gym users do).

    sim = quadsim.Simulator("figure8", plant="mujoco")
    y = sim.reset(seed=0)                       # the measured 12-state at t = 0
    while not sim.done:
        y, done = sim.step(wrench=my_law(sim.t, y, sim.reference_state()))
    run = sim.result()                          # the same Run as ``quadsim.fly``: metrics, plots, recording

It is the scenario's flight exactly as ``quadsim.fly`` flies it (the same plant, mismatch, wind, sensor noise,
crash and divergence checks, recorded arrays), through the same loop (``quadsim.sim.loop.flight_loop``); only the
commands come from the caller. One ``step`` is one control period (``dt`` s): the command is held while the plant
advances, and the next measurement is returned.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Generator
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from quadsim.controllers.base import ReferenceSamples
from quadsim.scenario import Scenario, load_scenario
from quadsim.sim.flight import Flight, build_flight
from quadsim.sim.loop import Command, Hooks, Reading, Request, StopFlight, flight_loop
from quadsim.sim.plan import FlightRequest, plan_open_loop
from quadsim.sim.run import Run
from quadsim.vehicle.params import VehicleParams


class Simulator:
    """A scenario's plant stepped one control period at a time.

    Args:
        scenario: a shipped scenario's name, a TOML path, or a ``Scenario``.
        plant: ``"mujoco"``, ``"nonlinear"`` or ``"linear"``; default the scenario's.
        rate_hz: control rate (one ``step`` is 1 / rate_hz s); default the scenario's ``controller.rate``, else
            100 Hz. It must be a whole number of physics steps.
        seed: the sensor-noise seed; default the scenario's (``reset(seed=...)`` changes it).
        name: how the caller's controller is named in the Run and its outputs.
        estimator: what each step returns as the next 12-state (``quadsim.estimators``): a built-in's name, a
            plugin's, an import path or a factory; default the scenario's ``[estimator]`` (``measured``: the readings).
    """

    def __init__(self, scenario: str | Path | Scenario, plant: str | None = None, rate_hz: float | None = None,
                 seed: int | None = None, name: str = "own", estimator: Any = None):
        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        self._plant, self._rate, self._name, self._estimator = plant, rate_hz, name, estimator
        self._flight = self._prepare(seed)
        self._loop: Generator[Request, Command, Run] | None = None
        self._request: tuple[int, float, np.ndarray] | None = None
        self._run: Run | None = None
        self._readings: list[Reading] = []
        self._heard: list[Reading] = []

    def _prepare(self, seed: int | None) -> Flight:
        flight = build_flight(plan_open_loop(FlightRequest(self.scenario, plant=self._plant, rate_hz=self._rate,
                                                           seed=seed, estimator=self._estimator)))
        return dataclasses.replace(flight, controller_name=self._name, controller_source="caller")

    @property
    def flight(self) -> Flight:
        """The prepared flight (plant, reference, noise, wind, timing)."""
        return self._flight

    @property
    def params(self) -> VehicleParams:
        """The nominal vehicle (what a controller designs on); the plant carries the scenario's mismatch."""
        return self._flight.params

    @property
    def dt(self) -> float:
        """The control period, s: how long one ``step`` holds its command."""
        return 1.0 / self._flight.rate_hz

    @property
    def reference(self) -> ReferenceSamples:
        """The whole reference at the control period (row j: update j), as a controller's ``reset`` gets it."""
        return self._flight.reference_samples()

    @property
    def j(self) -> int:
        """The index of the control update the next ``step`` answers."""
        return self._request[0] if self._request is not None else -1

    @property
    def t(self) -> float:
        """The time of the next command, s."""
        return self._request[1] if self._request is not None else float("nan")

    @property
    def done(self) -> bool:
        """Whether the flight has ended (completed, crashed, diverged or stopped)."""
        return self._run is not None

    @property
    def readings(self) -> list[Reading]:
        """The raw sensor readings delivered during the last ``reset`` or ``step``, in the order the estimator got
        them: each a ``Reading(t, channel, value)`` (t when it was taken, s; ``"imu"`` readings hold body rates
        and specific force), what a flight stack of the caller's own would fuse."""
        return list(self._readings)

    def _take_readings(self) -> None:
        """What the loop has heard since the last call becomes ``readings``."""
        self._readings = self._heard[:]
        self._heard.clear()

    def reference_state(self) -> np.ndarray:
        """The reference 12-state at the next command's time (thesis order)."""
        return self._flight.reference_samples().x[max(self.j, 0)]

    def reset(self, seed: int | None = None) -> np.ndarray:
        """Start (or restart) the flight; returns the measured 12-state at t = 0 (noise included).

        ``seed`` draws new sensor noise for this and later flights (the scenario's seed otherwise).
        """
        if self._loop is not None:
            self._loop.close()
        if seed is not None:
            self._flight = self._prepare(seed)
        self._run = None
        self._heard = []
        self._loop = loop = flight_loop(self._flight, Hooks(on_reading=self._heard.append))
        try:
            self._request = next(loop)
            self._take_readings()
        except StopIteration as ended:  # it ends before the first update (a crash at t = 0)
            run: Run = ended.value
            self._finish(run)
            return run.x[-1].copy() if run.samples else self._flight.x0.copy()
        return self._request[2].copy()

    def step(self, thrusts: ArrayLike | None = None, *, wrench: ArrayLike | None = None) -> tuple[np.ndarray, bool]:
        """Hold a command for one control period; returns (the next measured 12-state, done).

        Give either ``thrusts``, the four rotor thrusts in N (clipped to the rotors' limits, which counts as
        saturation), or ``wrench`` = [T, tau_x, tau_y, tau_z] in N and N m (through the mixer, as a controller's).
        When the flight ends, the state returned is the last one it reached (without noise) and ``done`` is True.
        """
        if self._run is not None:
            raise RuntimeError(f"the flight is over ({self._run.status}); reset() to fly again")
        if self._loop is None:
            raise RuntimeError("call reset() before step()")
        if (thrusts is None) == (wrench is None):
            raise TypeError("step() takes either thrusts or wrench")
        command, as_thrusts = (thrusts, True) if thrusts is not None else (wrench, False)
        try:
            self._request = self._loop.send((np.asarray(command, dtype=float), as_thrusts, None))
            self._take_readings()
        except StopIteration as ended:
            self._take_readings()
            run: Run = ended.value
            self._finish(run)
            return run.x[-1].copy(), True
        return self._request[2].copy(), False

    def stop(self, reason: str = "stopped by the caller") -> Run:
        """End the flight now (status ``interrupted`` with ``reason``) and return its Run."""
        if self._run is None and self._loop is not None:
            try:
                self._loop.throw(StopFlight(reason))
            except StopIteration as ended:
                self._finish(ended.value)
        return self.result()

    def result(self) -> Run:
        """The Run of the flight once it is over (``done``): the same arrays and metrics as ``quadsim.fly``."""
        if self._run is None:
            raise RuntimeError("the flight is still going: step() until done, or stop() it")
        return self._run

    def _finish(self, run: Run) -> None:
        self._run, self._request, self._loop = run, None, None
