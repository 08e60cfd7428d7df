"""A flight built from its plan: vehicle, plant, controller, reference, noise and wind, all before take-off.

The input was checked when the flight was planned (``quadsim.sim.plan``); what only building can find (a vehicle
file that does not load, a designed controller that reads a sensor the scenario lacks) is reported here, as a
one-line ``UserError`` naming the file and key, so that a flight that starts has nothing left to refuse.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from quadsim.controllers import registry
from quadsim.controllers.base import Controller, DesignContext, NoiseLevels, ReferenceSamples
from quadsim.controllers.contract import Contract
from quadsim.errors import UserError, VehicleModelError
from quadsim.estimators import registry as estimator_registry
from quadsim.estimators.base import ChannelFigures, Estimator, EstimatorContext
from quadsim.scenario import Scenario
from quadsim.sim.build_cache import BuildCache, VehicleFile
from quadsim.sim.endings import Envelope
from quadsim.sim.plan import ControllerSpec, FlightPlan, FlightRequest, Sources, plan_flight
from quadsim.sim.plant import Plant, make_plant
from quadsim.sim.preflight import check_sensors, feasibility_warnings, rate_warnings
from quadsim.sim.reference import Trajectory, build_reference
from quadsim.sim.sensing import ChannelClock, ImuReadings, Sensing, schedules
from quadsim.sim.supply import SupplyPlan
from quadsim.sim.vehicle_file import load_vehicle
from quadsim.sim.wind import air_samples, force_samples
from quadsim.sim.world import Mismatch, ground_height, resolve_model, vehicle_name
from quadsim.vehicle import state as S
from quadsim.vehicle.imu import ImuFigures
from quadsim.vehicle.mixer import Mixer
from quadsim.vehicle.params import VehicleParams


@dataclass(frozen=True, eq=False)
class Flight:
    """A flight ready to fly (see ``quadsim.sim.loop.fly``).

    Attributes:
        scenario: the validated scenario (with command-line overrides applied).
        controller_name: the controller's name ("" for an open loop, ``quadsim.sim.plan.plan_open_loop``).
        plant: the simulated vehicle; controller: designed on ``params`` (None for an open loop); mixer: nominal
        rotor limits.
        params: the nominal vehicle parameters.
        rate_hz: control rate; sample_dt: s between recorded samples; updates_every: samples per control update;
        physics_steps: physics steps per sample; n_samples: samples in the whole flight.
        trajectory: reference at sample_dt, padded beyond the end for the controller's preview.
        x0: initial state; noise: (updates, 12) measurement noise; wind: (n_samples, 3) force in N.
        air: (n_samples, 3) velocity of the air, world frame, m/s, or None when the scenario has no aerodynamics.
        floor_height: world z of the ground, m.
        warnings: physically doubtful settings, to be said before the flight.
        sensing: when each sensor channel is read and delivered, and its readings' noise; estimator: what the
            controller is handed (``quadsim.estimators``), built for this flight; estimator_name: its name
            (``measured`` by default); estimator_source: ``built-in``, ``plugin <distribution>`` or ``import
            path``; delay: samples from a measurement to its command's effect (``controller.delay``).
        envelope: where the flight is ``lost`` (``[limits]`` about the reference, ``quadsim.sim.endings``).
        supply: the rotor faults and the battery between the mixer and the plant (None: neither), built per flight.
        contract: what the flight uses of its controller (``quadsim.controllers.contract``), read when it is
            built; None without a controller.
    """

    scenario: Scenario
    controller_name: str
    plant: Plant
    controller: Controller | None
    mixer: Mixer
    params: VehicleParams
    rate_hz: float
    sample_dt: float
    updates_every: int
    physics_steps: int
    n_samples: int
    trajectory: Trajectory
    x0: np.ndarray
    noise: np.ndarray
    wind: np.ndarray
    floor_height: float
    sensing: Sensing
    estimator: Estimator
    envelope: Envelope
    estimator_name: str = "measured"
    estimator_source: str = "built-in"
    warnings: tuple[str, ...] = field(default=())
    controller_source: str = "built-in"
    air: np.ndarray | None = None
    delay: int = 0
    supply: SupplyPlan | None = None
    contract: Contract | None = None

    def reference_samples(self) -> ReferenceSamples:
        """The reference at the control period, as a controller's ``reset`` gets it (row j: update j)."""
        every = self.updates_every
        return ReferenceSamples(np.ascontiguousarray(self.trajectory.x[::every]),
                                np.ascontiguousarray(self.trajectory.u[::every]),
                                np.ascontiguousarray(self.trajectory.acceleration[::every]),
                                np.ascontiguousarray(self.trajectory.jerk[::every]))


def _wind_scale(scenario: Scenario, params: VehicleParams, load: Callable[[Path], VehicleFile]) -> float:
    """The factor on the scenario's wind forces: 1, or with ``wind.sized_for`` the flown vehicle's mass over the
    mass of the shipped vehicle they are sized for (exactly 1 when that is the flown one)."""
    sized_for = scenario.wind.sized_for
    if sized_for is None:
        return 1.0
    return params.mass / load(resolve_model(sized_for)).params.mass


def _vehicle_file(path: Path) -> VehicleFile:
    """A vehicle file's parameters and floor (raises as ``load_vehicle``)."""
    world, params = load_vehicle(path)
    return VehicleFile(params=params, floor_height=ground_height(world))


def build_flight(plan: FlightPlan, cache: BuildCache | None = None) -> Flight:
    """The flight of a plan, built: the vehicle loaded, the controller designed, the plant, the reference, the
    initial state, the noise and the wind computed, and the pre-flight checks made (``quadsim.sim.preflight``).
    With a ``cache``, the vehicle file is read and a built-in controller designed once for every flight built
    with it (``quadsim.sim.build_cache``; the flight is the same).

    Raises:
        UserError: the vehicle file does not load, the reference cannot be sampled, or the designed controller
            reads a sensor the scenario does not provide or asks for a negative preview.
    """
    scenario, name, clock = plan.scenario, plan.controller_name, plan.timing
    where = scenario.where
    load = _vehicle_file if cache is None else partial(cache.vehicle, load=_vehicle_file)
    try:
        vehicle = load(plan.vehicle_path)
    except (FileNotFoundError, VehicleModelError) as exc:
        raise UserError(f"{where}: vehicle.model: {plan.vehicle_path.name}: {exc}") from None
    params = vehicle.params

    reference = build_reference(scenario.reference, params)
    noise_levels = NoiseLevels(**scenario.noise.model_dump())
    sensors = tuple(scenario.sensors.channels)
    handed = plan.estimator.provides or sensors  # what the controller is handed: the estimator may fill the rest
    ctx = DesignContext(params=params, rate_hz=plan.rate_hz, free=reference.free, noise=noise_levels, sensors=handed,
                        options=plan.options, latency=_latency(scenario), delay=scenario.controller.delay)
    ctrl = _design(plan, cache, ctx)
    contract = Contract.of(ctrl) if ctrl is not None else None
    if contract is not None:
        check_sensors(scenario, name, contract.measures, plan.estimator.provides)
    preview = int(contract.preview or 0) if contract is not None else 0
    if preview < 0:
        raise UserError(f"controller {name}: preview must be a whole number >= 0, got {preview}")
    n_samples, updates_every = clock.n_samples, clock.updates_every
    pad = (preview + 1) * updates_every
    try:
        trajectory = reference.sample(clock.sample_dt, n_samples + pad)
    except ValueError as exc:
        raise UserError(f"{where}: reference: {exc}") from None

    p = scenario.plant
    try:
        aero = scenario.aero.coefficients(vehicle_name(scenario)) if scenario.aero is not None else None
    except ValueError as exc:
        raise UserError(f"{where}: aero: {exc}") from None
    up, down = p.motor_taus
    mismatch = Mismatch(p.mass_scale, p.inertia_scale, p.thrust_scale, up, p.motor_model, aero,
                        motor_tau_down=down if down != up else None)
    if mismatch.needs_airframe and p.kind != "linear" and params.motor_constant is None:
        why = ("plant.motor_model = \"speed\"" if p.motor_model == "speed" else "[aero]" if aero is not None else
               "plant.motor_tau_up and motor_tau_down (stepped with the rotors' own model)")
        raise UserError(f"{where}: vehicle.model: {why} needs rotor speeds, and {plan.vehicle_path.name} has no "
                        f"<numeric name=\"motor_constant\" data=\"...\"/> (k_eta, thrust per squared rotor speed, "
                        f"N/(rad/s)^2)")
    imu = scenario.sensors.imu
    if imu is not None and p.kind == "nonlinear" and mismatch.needs_airframe:
        raise UserError(f"{where}: sensors.imu: the nonlinear plant's IMU reads the thrust and the wind alone, and "
                        "[aero] or rotor-speed motors add forces it does not see; fly it on the mujoco plant")
    try:
        sim_plant = make_plant(p.kind, plan.vehicle_path, mismatch, p.physics_dt, nominal=params,
                               integrator=p.integrator, imu=imu is not None)
    except ValueError as exc:  # no imu site
        raise UserError(f"{where}: vehicle.model: {plan.vehicle_path.name} {exc}") from None

    x0 = reference.initial_state()
    x0[S.POSITION] += scenario.initial.position_offset
    x0[S.VELOCITY] += scenario.initial.velocity
    x0[S.ATTITUDE] += scenario.initial.attitude_offset

    rng = np.random.default_rng(scenario.seed)
    n_updates = math.ceil(n_samples / updates_every)
    noise = rng.standard_normal((n_updates, S.NX)) * noise_levels.per_state()
    unmeasured = np.setdiff1d(np.arange(S.NX), S.measured_states(sensors))
    noise[:, unmeasured] = np.nan  # what the sensors do not provide, the controller does not see
    clocks = clock.channels or tuple(ChannelClock(c, 0) for c in S.ALL_CHANNELS if c in sensors)
    drops: dict[str, tuple[list[list[float]], float]] = {
        c: (getattr(scenario.sensors, c).dropouts, getattr(scenario.sensors, c).dropout_probability)
        for c in sensors if getattr(scenario.sensors, c).drops}
    sensing = Sensing(schedules(clocks, updates_every, n_samples, noise, noise_levels.per_state(), scenario.seed,
                                clock.sample_dt, drops),
                      updates_every, clock.sample_dt, noisy=bool(clock.channels) or bool(np.any(noise)),
                      imu=None if imu is None or clock.imu is None else
                      ImuReadings(clock.imu, _imu_errors(imu.figures(), clock.imu, n_samples, clock.sample_dt,
                                                         scenario.seed)))
    estimator = estimator_registry.build(plan.estimator, _estimator_context(plan, params, noise_levels),
                                         plan.estimator_where)
    wind = force_samples(scenario.wind, trajectory.t[:n_samples], _wind_scale(scenario, params, load))
    air = None if aero is None else air_samples(scenario.wind, n_samples, clock.sample_dt, scenario.seed)

    limits = scenario.limits
    envelope = Envelope(trajectory.x, trajectory.free, limits.max_position_error, limits.max_speed)
    supply = None if not scenario.faults and scenario.battery is None else SupplyPlan(
        tuple(scenario.faults), scenario.battery, params, scenario.plant.thrust_scale, clock.sample_dt, n_samples)

    warnings = feasibility_warnings(scenario, params, plan.rate_hz)
    if contract is not None:
        warnings += rate_warnings(name, plan.continuous, contract.gain, params, plan.rate_hz)
    return Flight(
        scenario=scenario, controller_name=name, plant=sim_plant, controller=ctrl,
        mixer=Mixer.from_params(params), params=params, rate_hz=plan.rate_hz, sample_dt=clock.sample_dt,
        updates_every=updates_every, physics_steps=clock.physics_steps, n_samples=n_samples,
        trajectory=trajectory, x0=x0, noise=noise, wind=wind, floor_height=vehicle.floor_height,
        sensing=sensing, estimator=estimator, envelope=envelope, estimator_name=plan.estimator.name,
        estimator_source=plan.estimator.source, warnings=tuple(warnings), controller_source=plan.controller_source,
        air=air, delay=clock.delay, supply=supply, contract=contract,
    )


def _latency(scenario: Scenario) -> float | None:
    """s: the one latency of every sensor channel provided, when each is continuous and equally late; else None."""
    timings = {scenario.sensors.timing(c) for c in scenario.sensors.channels}
    if len(timings) != 1:
        return None
    ((latency, rate),) = timings
    return latency if rate is None else None


def _imu_errors(figures: ImuFigures, imu: ChannelClock, n_samples: int, sample_dt: float, seed: int) -> np.ndarray:
    """(readings, 6) the errors of a flight's IMU readings, gyroscope then accelerometer, each sensor from a stream
    of its own (``default_rng([seed, 3, 0])`` and ``[seed, 3, 1]``)."""
    assert imu.period is not None
    n, dt = (n_samples - 1) // imu.period + 1, imu.period * sample_dt
    return np.hstack([figures.gyro.errors(n, dt, np.random.default_rng([seed, 3, 0])),
                      figures.accel.errors(n, dt, np.random.default_rng([seed, 3, 1]))])


def _estimator_context(plan: FlightPlan, params: VehicleParams, noise: NoiseLevels) -> EstimatorContext:
    """What the plan's estimator is built from: the nominal vehicle, the control rate, each channel provided with
    its latency, rate and noise, the controller's delay and the estimator's options."""
    sensors = plan.scenario.sensors
    channels = tuple(ChannelFigures(c, *sensors.timing(c), getattr(noise, c)) for c in S.ALL_CHANNELS
                     if c in sensors.channels)
    imu = sensors.imu
    return EstimatorContext(params=params, rate_hz=plan.rate_hz, channels=channels,
                            delay=plan.scenario.controller.delay, options=plan.estimator_options,
                            imu=None if imu is None else imu.figures(), imu_rate_hz=0.0 if imu is None else imu.rate,
                            imu_latency=0.0 if imu is None else imu.latency)


def _design(plan: FlightPlan, cache: BuildCache | None, ctx: DesignContext) -> Controller | None:
    """The plan's controller: designed by its entry on ``ctx`` (through ``cache`` if there is one), the object
    given built, or None (an open loop)."""
    if plan.entry is None:
        return plan.built
    entry = plan.entry

    def design() -> Controller:
        return registry.build(entry, ctx, plan.scenario.where)

    return design() if cache is None else cache.design(entry, ctx, design)


def prepare_flight(
    scenario: Scenario,
    controller: ControllerSpec = None,
    plant: str | None = None,
    rate_hz: float | None = None,
    seed: int | None = None,
    options: Mapping[str, Any] | None = None,
    sources: Sources = Sources(),
    cache: BuildCache | None = None,
    estimator: Any = None,
) -> Flight:
    """A flight planned and built in one call, for scripts and tests: ``build_flight(plan_flight(FlightRequest(
    scenario, controller, ...)), cache)`` (the arguments are ``quadsim.sim.plan.FlightRequest``'s fields)."""
    request = FlightRequest(scenario, controller, plant, rate_hz, seed, options, estimator, sources)
    return build_flight(plan_flight(request), cache)
