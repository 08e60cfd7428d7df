"""Assembling a flight from a scenario: vehicle, plant, controller, reference, noise and wind, all before take-off.

Everything that can be wrong with the input is found here and reported as a one-line ``UserError`` naming the
file and key, so that a flight that starts has nothing left to refuse.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quadsim.controllers import registry
from quadsim.controllers.base import Controller, DesignContext, NoiseLevels, ReferenceSamples
from quadsim.errors import UserError, VehicleModelError
from quadsim.scenario import ReferenceSpec, Scenario
from quadsim.sim.plant import PLANT_KINDS, Plant, make_plant
from quadsim.sim.reference import FigureEight, KeyframeAxis, Reference, Trajectory
from quadsim.sim.wind import air_samples, force_samples
from quadsim.sim.world import Mismatch, build_world, ground_height, resolve_model
from quadsim.validation import did_you_mean
from quadsim.vehicle import state as S
from quadsim.vehicle.mixer import Mixer
from quadsim.vehicle.params import VehicleParams

SAMPLE_DT_TARGET = 0.01
"""s: rows of a Run are at most this far apart, whatever the controller's rate (a divisor of its period)."""


@dataclass(frozen=True, eq=False)
class Flight:
    """A flight ready to fly (see ``quadsim.sim.loop.fly``).

    Attributes:
        scenario: the validated scenario (with command-line overrides applied).
        controller_name: the controller's name ("" for an open loop, ``prepare_open_loop``).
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
    warnings: tuple[str, ...] = field(default=())
    controller_source: str = "built-in"
    air: np.ndarray | None = None

    def reference_samples(self) -> ReferenceSamples:
        """The reference at the control period, as a controller's ``reset`` gets it (row j: update j)."""
        every = self.updates_every
        return ReferenceSamples(np.ascontiguousarray(self.trajectory.x[::every]),
                                np.ascontiguousarray(self.trajectory.u[::every]))


def build_reference(spec: ReferenceSpec, params: VehicleParams) -> Reference:
    """The scenario's reference: each axis through the waypoints that name it, plus a figure-eight.

    An axis interpolates between the waypoints that name it, holds its first value before the first of them and
    its last value after the last; waypoints that do not name it do not affect it.
    """
    axes: dict[str, KeyframeAxis] = {}
    for axis in S.AXES:
        named = [(w.t, getattr(w, axis)) for w in spec.waypoints if getattr(w, axis) is not None]
        if named:
            times, values = zip(*named)
            axes[axis] = KeyframeAxis(tuple(times), tuple(values), spec.interpolation)
    eight = None
    if spec.figure_eight is not None:
        f = spec.figure_eight
        eight = FigureEight(f.start, f.period, f.cycles, (f.size[0], f.size[1]), f.ramp or f.period / 2, f.rotation)
    return Reference(axes=axes, figure_eight=eight, params=params)


def parse_option_value(text: str) -> Any:
    """A command-line option value as TOML (``0.05``, ``[1, 2]``, ``"daqp"``), else the bare string."""
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


@dataclass(frozen=True)
class Sources:
    """Where each override of a flight came from, so that an error names it: a command-line flag, a key of a file,
    or an argument of ``quadsim.fly`` (the default)."""

    controller: str = "controller"
    rate: str = "rate_hz"
    options: str = "options"
    plant: str = "plant"
    seed: str = "seed"


COMMAND_LINE = Sources(controller="--controller", rate="--rate", options="--option", plant="--plant", seed="--seed")
"""The flags of ``quadsim run``."""

COMPARE_COMMAND_LINE = Sources(controller="--controllers", rate="--rate", options="--option", plant="--plants",
                               seed="--seed")
"""The flags of ``quadsim compare``."""


def _controller_options(scenario: Scenario, entry: registry.ControllerEntry,
                        cli_options: Mapping[str, Any], sources: Sources = Sources()) -> Any:
    """The controller's options: its table in the scenario (``[controller.NAME]``, any alias), then --option."""
    where = str(scenario.source or "<scenario>")
    from_file, table_key = {}, entry.name
    for key, table in scenario.controller.option_tables.items():
        try:
            owner = registry.lookup(key)
        except UserError:
            extra = did_you_mean(key, registry.names()) or f"; controllers: {', '.join(registry.names())}"
            raise UserError(f"{where}: controller.{key}: not a controller's option table{extra}") from None
        if owner.name == entry.name:
            from_file, table_key = {**from_file, **table}, key
    registry.parse_options(entry, from_file, where, f"controller.{table_key}.")
    mine = {}
    for key, value in cli_options.items():
        owner, _, name = key.rpartition(".") if ":" not in key.rpartition(".")[2] else ("", "", key)
        try:
            applies = not owner or registry.lookup(owner).name == entry.name
        except UserError as exc:
            raise UserError(f"{sources.options}: {key}: {exc}") from None
        if applies:
            mine[name] = value
    known = registry.option_names(entry)
    for name in mine:
        if name not in known:
            listing = f"its options: {', '.join(known)}" if known else "it takes no options"
            raise UserError(f"{sources.options}: {name}: unknown key for {entry.name}"
                            f"{did_you_mean(name, known) or f' ({listing})'}")
    return registry.parse_options(entry, {**from_file, **mine}, sources.options, "")


def _timing(scenario: Scenario, rate_hz: float, where: str) -> tuple[float, int, int, int]:
    """(sample_dt, updates_every, physics_steps per sample, n_samples) for a rate; refuses impossible rates, naming
    ``where`` the rate came from."""
    dt = scenario.plant.physics_dt
    steps = 1.0 / (rate_hz * dt)
    per_update = round(steps)
    if per_update < 1 or abs(steps - per_update) > 1e-6 * steps:
        raise UserError(
            f"{where}: controller rate {rate_hz:g} Hz is not a whole number of physics steps of {dt:g} s "
            f"(plant.physics_dt; 1 / (rate * physics_dt) = {steps:.4g}); try {1.0 / (max(per_update, 1) * dt):g} Hz"
        )
    per_sample = math.gcd(per_update, max(1, round(SAMPLE_DT_TARGET / dt)))
    sample_dt = per_sample * dt
    n_samples = max(1, math.ceil(scenario.duration / sample_dt - 1e-9))
    return sample_dt, per_update // per_sample, per_sample, n_samples


ControllerSpec = Any
"""What a flight may be given as its controller: a registered name, alias or import path (str), a
``ControllerEntry``, a factory (a callable taking a DesignContext, such as a ``Controller`` subclass) or a
controller already built (an object with ``update``)."""


@dataclass(frozen=True)
class _Choice:
    """A flight's controller and rate, resolved: a registry entry, or an object already built."""

    name: str
    entry: registry.ControllerEntry | None
    built: Any
    rate: float
    rate_from: str


def _choose(scenario: Scenario, controller: ControllerSpec, rate_hz: float | None, options,
            sources: Sources) -> _Choice:
    where = str(scenario.source or "<scenario>")
    built, entry = None, None
    if controller is None or isinstance(controller, str):
        try:
            entry = registry.lookup(controller or scenario.controller.name)
        except UserError as exc:
            raise UserError(f"{sources.controller}: {exc}" if controller
                            else f"{where}: controller.name: {exc}") from None
    elif isinstance(controller, registry.ControllerEntry):
        entry = controller
    elif isinstance(controller, type) or not callable(getattr(controller, "update", None)):
        name = str(getattr(controller, "name", None) or getattr(controller, "__name__", type(controller).__name__))
        entry = registry.entry_for(controller, name, "object")
    else:  # built already: it flies as it is, options and design context aside
        if options:
            raise UserError(f"{sources.options}: a controller object is already built; give its options to its "
                            "constructor")
        built = controller
    name = entry.name if entry is not None else str(getattr(built, "name", None) or type(built).__name__)
    if rate_hz:
        rate, rate_from = float(rate_hz), sources.rate
    elif scenario.controller.rate:
        rate, rate_from = float(scenario.controller.rate), f"{where}: controller.rate"
    else:
        rate = entry.default_rate_hz if entry is not None else float(getattr(built, "default_rate_hz", 100.0))
        rate_from = f"controller {name} (its default rate)"
    return _Choice(name, entry, built, rate, rate_from)


def prepare_flight(
    scenario: Scenario,
    controller: ControllerSpec = None,
    plant: str | None = None,
    rate_hz: float | None = None,
    seed: int | None = None,
    options: Mapping[str, Any] | None = None,
    sources: Sources = Sources(),
) -> Flight:
    """Everything a flight needs, from a scenario and optional overrides.

    Args:
        scenario: the validated scenario.
        controller: what flies (``ControllerSpec``); default the scenario's ``controller.name``.
        plant: "mujoco", "nonlinear" or "linear"; default the scenario's ``plant.kind``.
        rate_hz: control rate; default the scenario's ``controller.rate``, else the controller's own default.
        seed: random seed; default the scenario's.
        options: controller options, ``key`` or ``controller.key`` -> value (over the scenario's tables).
        sources: where the overrides came from, for the errors.
    """
    scenario = _overridden(scenario, plant, seed, sources)
    where = str(scenario.source or "<scenario>")
    choice = _choose(scenario, controller, rate_hz, options, sources)
    if choice.built is not None:
        built = choice.built
        return _assemble(scenario, choice.name, lambda ctx: built, choice.rate, choice.rate_from,
                         bool(getattr(built, "continuous", False)), source="object")
    entry = choice.entry
    return _assemble(scenario, entry.name, lambda ctx: registry.build(entry, ctx, where), choice.rate,
                     choice.rate_from, entry.continuous,
                     lambda: _controller_options(scenario, entry, options or {}, sources), entry.source)


def validate_flight(scenario: Scenario, controller: ControllerSpec = None, plant: str | None = None,
                    rate_hz: float | None = None, seed: int | None = None,
                    options: Mapping[str, Any] | None = None, sources: Sources = Sources()) -> None:
    """Refuse (UserError) what ``prepare_flight`` would refuse of the input itself, without building anything:
    the controller's name and options, the rate, the vehicle file. A batch checks every flight this way before
    any flies, and prepares each only in the process that flies it (a design that cannot be computed is still
    found there, as it is designed)."""
    scenario = _overridden(scenario, plant, seed, sources)
    where = str(scenario.source or "<scenario>")
    choice = _choose(scenario, controller, rate_hz, options, sources)
    if choice.entry is not None:
        _controller_options(scenario, choice.entry, options or {}, sources)
        if choice.entry.needs is not None:
            check_sensors(scenario, choice.name, choice.entry.needs)
    _timing(scenario, choice.rate, choice.rate_from)
    try:
        resolve_model(scenario.vehicle.model, scenario.base_dir)
    except FileNotFoundError as exc:
        raise UserError(f"{where}: vehicle.model: {exc}") from None


@dataclass(frozen=True, eq=False)
class Scene:
    """What a recording of a scenario draws before any flight: the vehicle, the floor and the reference.

    Attributes:
        params: the nominal vehicle; floor_height: m; t: (K,) s; x_ref: (K, 12); referenced: the named axes.
    """

    params: VehicleParams
    floor_height: float
    t: np.ndarray
    x_ref: np.ndarray
    referenced: tuple[str, ...]


def scene(scenario: Scenario) -> Scene:
    """The scene of a scenario, its reference sampled every ``SAMPLE_DT_TARGET`` s over the flight."""
    where = str(scenario.source or "<scenario>")
    try:
        world = build_world(resolve_model(scenario.vehicle.model, scenario.base_dir))
        params = VehicleParams.from_model(world)
    except (FileNotFoundError, VehicleModelError, ValueError) as exc:
        raise UserError(f"{where}: vehicle.model: {exc}") from None
    n = max(1, math.ceil(scenario.duration / SAMPLE_DT_TARGET - 1e-9))
    try:
        trajectory = build_reference(scenario.reference, params).sample(SAMPLE_DT_TARGET, n)
    except ValueError as exc:
        raise UserError(f"{where}: reference: {exc}") from None
    return Scene(params, ground_height(world), trajectory.t, trajectory.x, trajectory.referenced)


def prepare_open_loop(scenario: Scenario, plant: str | None = None, rate_hz: float | None = None,
                      seed: int | None = None, sources: Sources = Sources()) -> Flight:
    """A flight with no controller, for a loop the caller writes (``quadsim.Simulator``): the control rate is
    ``rate_hz``, else the scenario's, else 100 Hz."""
    scenario = _overridden(scenario, plant, seed, sources)
    where = str(scenario.source or "<scenario>")
    if rate_hz:
        rate, rate_from = float(rate_hz), sources.rate
    elif scenario.controller.rate:
        rate, rate_from = float(scenario.controller.rate), f"{where}: controller.rate"
    else:
        rate, rate_from = 100.0, "the default rate of a Simulator"
    return _assemble(scenario, "", None, rate, rate_from, False)


def _overridden(scenario: Scenario, plant: str | None, seed: int | None, sources: Sources = Sources()) -> Scenario:
    overrides: dict[str, Any] = {}
    if plant is not None:
        if plant not in PLANT_KINDS:
            raise UserError(f"{sources.plant}: unknown plant {plant!r} (expected {', '.join(PLANT_KINDS)})"
                            f"{did_you_mean(str(plant), PLANT_KINDS)}")
        overrides["plant"] = {"kind": plant}
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise UserError(f"{sources.seed}: a seed is a whole number >= 0, got {seed!r}")
        overrides["seed"] = seed
    return scenario.with_overrides(**overrides) if overrides else scenario


def _assemble(scenario: Scenario, name: str, design, rate: float, rate_from: str, continuous: bool,
              options=lambda: None, source: str = "built-in") -> Flight:
    """The flight of a scenario at a rate; ``design(ctx)`` builds its controller (None: no controller)."""
    where = str(scenario.source or "<scenario>")
    try:
        vehicle_path = resolve_model(scenario.vehicle.model, scenario.base_dir)
        nominal_world = build_world(vehicle_path)
        params = VehicleParams.from_model(nominal_world)
    except (FileNotFoundError, VehicleModelError, ValueError) as exc:
        raise UserError(f"{where}: vehicle.model: {exc}") from None

    sample_dt, updates_every, physics_steps, n_samples = _timing(scenario, rate, rate_from)
    reference = build_reference(scenario.reference, params)
    noise_levels = NoiseLevels(**scenario.noise.model_dump())
    sensors = tuple(scenario.sensors.channels)
    ctrl = None
    if design is not None:
        ctx = DesignContext(params=params, rate_hz=rate, free=reference.free, noise=noise_levels, sensors=sensors,
                            options=options())
        ctrl = design(ctx)
        check_sensors(scenario, name, tuple(getattr(ctrl, "measures", S.ALL_CHANNELS)))
    preview = int(getattr(ctrl, "preview", 0) or 0)
    if preview < 0:
        raise UserError(f"controller {name}: preview must be a whole number >= 0, got {preview}")
    pad = (preview + 1) * updates_every
    try:
        trajectory = reference.sample(sample_dt, n_samples + pad)
    except ValueError as exc:
        raise UserError(f"{where}: reference: {exc}") from None

    p = scenario.plant
    aero = scenario.aero.coefficients() if scenario.aero is not None else None
    mismatch = Mismatch(p.mass_scale, p.inertia_scale, p.thrust_scale, p.motor_tau, p.motor_model, aero)
    if mismatch.needs_airframe and p.kind != "linear" and params.motor_constant is None:
        why = "plant.motor_model = \"speed\"" if p.motor_model == "speed" else "[aero]"
        raise UserError(f"{where}: vehicle.model: {why} needs rotor speeds, and {vehicle_path.name} has no "
                        f"<numeric name=\"motor_constant\" data=\"...\"/> (k_eta, thrust per squared rotor speed, "
                        f"N/(rad/s)^2)")
    sim_plant = make_plant(p.kind, vehicle_path, mismatch, p.physics_dt, nominal=params, integrator=p.integrator)

    x0 = reference.initial_state()
    x0[S.POSITION] += scenario.initial.position_offset
    x0[S.VELOCITY] += scenario.initial.velocity
    x0[S.ATTITUDE] += scenario.initial.attitude_offset

    rng = np.random.default_rng(scenario.seed)
    n_updates = math.ceil(n_samples / updates_every)
    noise = rng.standard_normal((n_updates, S.NX)) * noise_levels.per_state()
    unmeasured = np.setdiff1d(np.arange(S.NX), S.measured_states(sensors))
    noise[:, unmeasured] = np.nan  # what the sensors do not provide, the controller does not see
    wind = force_samples(scenario.wind, trajectory.t[:n_samples])
    air = None if aero is None else air_samples(scenario.wind, n_samples, sample_dt, scenario.seed)

    warnings = feasibility_warnings(scenario, params, rate)
    if ctrl is not None:
        warnings += rate_warnings(name, continuous, ctrl, params, rate)
    return Flight(
        scenario=scenario, controller_name=name, plant=sim_plant, controller=ctrl,
        mixer=Mixer.from_params(params), params=params, rate_hz=rate, sample_dt=sample_dt,
        updates_every=updates_every, physics_steps=physics_steps, n_samples=n_samples, trajectory=trajectory,
        x0=x0, noise=noise, wind=wind, floor_height=ground_height(nominal_world), warnings=tuple(warnings),
        controller_source=source, air=air,
    )


SAMPLES_PER_MODE = 5.0
"""A continuous design sampled at fewer than this many times its fastest closed-loop mode gets a warning."""


def check_sensors(scenario: Scenario, name: str, reads: Sequence[str]) -> None:
    """Refuse (UserError, naming the scenario's ``sensors.channels``) a controller that reads a sensor channel the
    scenario does not provide."""
    missing = [c for c in reads if c not in scenario.sensors.channels]
    if missing:
        where = str(scenario.source or "<scenario>")
        estimators = " and ".join(e.name for e in registry.BUILT_IN if e.needs is None)
        raise UserError(f"{where}: sensors.channels: {name} reads {', '.join(missing)}, which the sensors do not "
                        f"provide (they provide {', '.join(scenario.sensors.channels)}); {estimators} estimate "
                        f"what is not measured")


def rate_warnings(name: str, continuous: bool, controller: Controller, params: VehicleParams,
                  rate_hz: float) -> list[str]:
    """A continuous design run too slowly for its own closed loop is said before the flight (it still flies)."""
    K = getattr(controller, "K", None)
    if not continuous or not isinstance(K, np.ndarray) or K.shape != (S.NU, S.NX):
        return []
    from quadsim.vehicle.linear import hover_model

    model = hover_model(params)
    fastest = float(np.abs(np.linalg.eigvals(model.A - model.B @ K)).max())  # rad/s
    needed = SAMPLES_PER_MODE * fastest / (2.0 * math.pi)
    if rate_hz >= needed:
        return []
    return [f"{name} is a continuous design whose fastest closed-loop mode is {fastest:.3g} rad/s; at "
            f"{rate_hz:g} Hz it is sampled too slowly to behave as designed (use at least {needed:.3g} Hz, or a "
            f"discrete design such as model4)"]


def feasibility_warnings(scenario: Scenario, params: VehicleParams, rate_hz: float) -> list[str]:
    """Legal but physically doubtful settings, said before the flight (the flight still runs)."""
    p = scenario.plant
    out = []
    available = 4 * params.thrust_max * p.thrust_scale
    needed = params.hover_thrust * p.mass_scale
    if available <= needed:
        out.append(f"the rotors deliver at most {available:.3g} N but hovering needs {needed:.3g} N "
                   f"(thrust_scale {p.thrust_scale:g}, mass_scale {p.mass_scale:g}): the vehicle cannot fly")
    elif available < 1.3 * needed:
        out.append(f"thrust margin is only {available / needed:.2f}x the hover thrust: expect saturation")
    if p.integrator != "euler" and p.kind != "mujoco":
        where = str(scenario.source or "<scenario>")
        how = "integrates with RK4 at plant.physics_dt" if p.kind == "nonlinear" else "is stepped exactly (ZOH)"
        out.append(f"{where}: plant.integrator = {p.integrator!r} is MuJoCo's integrator and applies to the mujoco "
                   f"plant only; the {p.kind} plant {how}")
    if scenario.aero is not None and p.kind == "linear":
        where = str(scenario.source or "<scenario>")
        out.append(f"{where}: aero: the linear plant has no aerodynamics (and the air's velocity does not act on "
                   f"it); fly the mujoco or nonlinear plant to feel them")
    elif scenario.aero is not None and scenario.aero.ground_effect and p.kind != "mujoco":
        where = str(scenario.source or "<scenario>")
        out.append(f"{where}: aero.ground_effect: the {p.kind} plant has no ground, so no ground effect")
    return out
