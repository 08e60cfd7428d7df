"""A flight's plan: its input resolved before anything is built - which controller, at which rate, with which
options, on which plant and seed and vehicle file - and where each came from, so that an error names it.

``plan_flight`` makes every check of the input itself (a one-line ``UserError`` naming the file and key, or the
flag). A batch (``quadsim.batch.compare``) plans every flight before any flies; each is then built from its plan
(``quadsim.sim.flight.build_flight``) in the process that flies it, where what only a build can find (a model that
does not load, a design that cannot be computed) is found.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from quadsim.controllers import registry
from quadsim.errors import UserError
from quadsim.estimators import registry as estimator_registry
from quadsim.estimators.registry import EstimatorEntry
from quadsim.scenario import Scenario
from quadsim.sim.plant import PLANT_KINDS
from quadsim.sim.preflight import check_sensors
from quadsim.sim.sensing import ChannelClock
from quadsim.sim.world import resolve_model
from quadsim.validation import did_you_mean, printable_key
from quadsim.vehicle import state as S

SAMPLE_DT_TARGET = 0.01
"""s: rows of a Run are at most this far apart, whatever the controller's rate (a divisor of its period)."""



@dataclass(frozen=True)
class Sources:
    """Where each override of a flight came from, so that an error names it: a command-line flag, a key of a file,
    or an argument of ``quadsim.fly`` (the default)."""

    controller: str = "controller"
    rate: str = "rate_hz"
    options: str = "options"
    plant: str = "plant"
    seed: str = "seed"
    viewer: str = "viewer"
    estimator: str = "estimator"



def controller_options(scenario: Scenario, entry: registry.ControllerEntry,
                       cli_options: Mapping[str, Any], sources: Sources = Sources()) -> Any:
    """The controller's options: its table in the scenario (``[controller.NAME]``, any alias), then --option."""
    where = scenario.where
    from_file: dict[str, Any] = {}
    table_key = entry.name
    for key, table in scenario.controller.option_tables.items():
        try:
            table_owner = registry.lookup(key)
        except UserError:
            extra = did_you_mean(key, registry.names()) or f"; controllers: {', '.join(registry.names())}"
            raise UserError(f"{where}: controller.{key}: not a controller's option table{extra}") from None
        if table_owner.name == entry.name:
            from_file, table_key = {**from_file, **table}, key
    registry.parse_options(entry, from_file, where, f"controller.{table_key}.")
    mine: dict[str, Any] = {}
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
            raise UserError(f"{sources.options}: {printable_key(name)}: unknown key for {entry.name}"
                            f"{did_you_mean(name, known) or f' ({listing})'}")
    return registry.parse_options(entry, {**from_file, **mine}, sources.options, "")


@dataclass(frozen=True)
class Timing:
    """A flight's clock: ``sample_dt`` s between recorded samples, ``updates_every`` samples per control update,
    ``physics_steps`` physics steps per sample, ``n_samples`` samples in the whole flight; ``channels`` when each
    sensor channel provided is read and delivered (empty: each one continuously, at once), ``delay`` the samples
    between a measurement and the command computed from it taking effect, ``imu`` when the IMU is read and
    delivered (None: no IMU)."""

    sample_dt: float
    updates_every: int
    physics_steps: int
    n_samples: int
    channels: tuple[ChannelClock, ...] = ()
    delay: int = 0
    imu: ChannelClock | None = None


def timing(scenario: Scenario, rate_hz: float, where: str) -> Timing:
    """The clock of a flight at a control rate (Hz); refuses a rate that is not a whole number of physics steps,
    naming ``where`` the rate came from."""
    dt = scenario.plant.physics_dt
    steps = 1.0 / (rate_hz * dt)
    per_update = round(steps)
    if per_update < 1 or abs(steps - per_update) > 1e-6 * steps:
        raise UserError(
            f"{where}: controller rate {rate_hz:g} Hz is not a whole number of physics steps of {dt:g} s "
            f"(plant.physics_dt; 1 / (rate * physics_dt) = {steps:.4g}); try {1.0 / (max(per_update, 1) * dt):g} Hz"
        )
    sensors, here = scenario.sensors, scenario.where
    delay = _steps(scenario.controller.delay, dt, f"{here}: controller.delay")
    clocks = []  # (name, latency, period) in physics steps
    for channel in (c for c in S.ALL_CHANNELS if c in sensors.channels) if sensors.timed else ():
        latency, rate = sensors.timing(channel)
        key = "latency" if getattr(sensors, channel).latency is not None else None
        latency_steps = _steps(latency, dt, f"{here}: sensors.{channel}.latency" if key else f"{here}: sensors.latency")
        period = None if rate is None else _steps(1.0 / rate, dt, f"{here}: sensors.{channel}.rate", rate)
        clocks.append((channel, latency_steps, period))
    imu = sensors.imu
    imu_steps = None if imu is None else (_steps(imu.latency, dt, f"{here}: sensors.imu.latency"),
                                          _steps(1.0 / imu.rate, dt, f"{here}: sensors.imu.rate", imu.rate))
    per_sample = math.gcd(per_update, max(1, round(SAMPLE_DT_TARGET / dt)), delay, *(imu_steps or ()),
                          *(n for _, latency_steps, period in clocks for n in (latency_steps, period or 0)))
    sample_dt = per_sample * dt
    n_samples = max(1, math.ceil(scenario.duration / sample_dt - 1e-9))
    return Timing(sample_dt, per_update // per_sample, per_sample, n_samples,
                  tuple(ChannelClock(c, lat // per_sample, None if per is None else per // per_sample)
                        for c, lat, per in clocks), delay // per_sample,
                  None if imu_steps is None else ChannelClock("imu", imu_steps[0] // per_sample,
                                                              imu_steps[1] // per_sample))


def _steps(seconds: float, dt: float, where: str, rate: float | None = None) -> int:
    """A duration (s) as a whole number of physics steps of ``dt`` s, or a UserError naming ``where``; ``rate``
    (Hz), when the duration is its period, is what the error names instead."""
    steps = seconds / dt
    whole = round(steps)
    if abs(steps - whole) > 1e-6 * max(1.0, steps) or (rate is not None and whole < 1):
        what = f"{rate:g} Hz (a period of {seconds:.6g} s)" if rate is not None else f"{seconds:g} s"
        raise UserError(f"{where}: {what} is not a whole number of physics steps of {dt:g} s (plant.physics_dt)")
    return whole


ControllerSpec = Any
"""What a flight may be given as its controller: a registered name, alias or import path (str), a
``ControllerEntry``, a factory (a callable taking a DesignContext, such as a ``Controller`` subclass) or a
controller already built (an object with ``update``)."""


@dataclass(frozen=True)
class FlightRequest:
    """A flight as its caller asks for it, nothing resolved or checked yet (``plan_flight`` does both); small and
    picklable, so that a batch hands one to the worker that plans and flies it.

    Attributes:
        scenario: the validated scenario.
        controller: what flies (``ControllerSpec``); None: the scenario's ``controller.name`` (for an open loop,
            ``plan_open_loop``: no controller at all).
        plant: "mujoco", "nonlinear" or "linear"; None: the scenario's ``plant.kind``.
        rate_hz: control rate, Hz; None: the scenario's ``controller.rate``, else the controller's own default.
        seed: random seed; None: the scenario's.
        options: controller options, ``key`` or ``controller.key`` -> value (over the scenario's tables).
        estimator: the estimator's name or import path, or its factory (``quadsim.estimators``); None: the
            scenario's ``estimator.kind``.
        sources: where each override came from, for the errors (an argument's name, or a flag's).
    """

    scenario: Scenario
    controller: ControllerSpec = None
    plant: str | None = None
    rate_hz: float | None = None
    seed: int | None = None
    options: Mapping[str, Any] | None = None
    estimator: Any = None
    sources: Sources = Sources()


@dataclass(frozen=True)
class Choice:
    """A flight's controller and rate, resolved: a registry entry, or an object already built."""

    name: str
    entry: registry.ControllerEntry | None
    built: Any
    rate: float
    rate_from: str


def choose(scenario: Scenario, controller: ControllerSpec, rate_hz: float | None, options: Mapping[str, Any] | None,
           sources: Sources) -> Choice:
    """The controller (an entry of the registry, or an object already built) and its rate: ``rate_hz``, else the
    scenario's ``controller.rate``, else the controller's own default."""
    where = scenario.where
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
    return Choice(name, entry, built, rate, rate_from)


def overridden(scenario: Scenario, plant: str | None, seed: int | None, sources: Sources = Sources()) -> Scenario:
    """The scenario with ``plant`` (a kind) and ``seed`` in place of its own, each checked and named by its source."""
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


@dataclass(frozen=True, eq=False)
class FlightPlan:
    """A flight resolved from its input; nothing built yet.

    Attributes:
        scenario: the validated scenario with the overrides (plant, seed) applied.
        controller_name: the controller's name ("" for an open loop, ``plan_open_loop``).
        entry: the registry's entry that designs the controller; None for an object already built or an open loop.
        built: the controller object given already built, else None (it flies as it is).
        options: the entry's parsed options (its options type, or None).
        rate_hz: the control rate, Hz; rate_from: where it came from (a flag, a key, the controller's default).
        timing: the flight's clock at that rate.
        vehicle_path: the vehicle's MJCF file.
        estimator: the registry's entry of the flight's estimator; estimator_options: its parsed options;
        estimator_where: what its refusals while it is built begin with (the key or flag that chose it).
    """

    scenario: Scenario
    controller_name: str
    entry: registry.ControllerEntry | None
    built: Any
    options: Any
    rate_hz: float
    rate_from: str
    timing: Timing
    vehicle_path: Path
    estimator: EstimatorEntry = field(default_factory=lambda: estimator_registry.lookup(estimator_registry.DEFAULT))
    estimator_options: Any = None
    estimator_where: str = "estimator measured"

    @property
    def continuous(self) -> bool:
        """The controller is a continuous-time design (its rate is checked against its closed loop)."""
        if self.entry is not None:
            return self.entry.continuous
        return bool(getattr(self.built, "continuous", False))

    @property
    def controller_source(self) -> str:
        """``built-in``, ``plugin <distribution>``, ``import path`` or ``object`` (a factory or a built object)."""
        return self.entry.source if self.entry is not None else "object" if self.built is not None else "built-in"


def plan_flight(request: FlightRequest) -> FlightPlan:
    """A flight's plan, refusing (``UserError``, naming the request's ``sources``) what is wrong with its input:
    the plant, the seed, the controller's name and options, the sensors it reads (when known before its design),
    the rate, the estimator, the vehicle file."""
    sources, options, estimator = request.sources, request.options, request.estimator
    scenario = overridden(request.scenario, request.plant, request.seed, sources)
    choice = choose(scenario, request.controller, request.rate_hz, options, sources)
    parsed = None
    if choice.entry is not None:
        parsed = controller_options(scenario, choice.entry, options or {}, sources)
    shorthand = f"controller {choice.name}" if getattr(parsed, "compensate_latency", False) else None
    chosen = choose_estimator(scenario, estimator, sources, shorthand)
    if choice.entry is not None and choice.entry.measures is not None:
        check_sensors(scenario, choice.name, choice.entry.measures, chosen[0].provides)
    return FlightPlan(scenario, choice.name, choice.entry, choice.built, parsed, choice.rate, choice.rate_from,
                      timing(scenario, choice.rate, choice.rate_from), _vehicle_path(scenario), *chosen)


def choose_estimator(scenario: Scenario, estimator: Any, sources: Sources,
                     shorthand: str | None = None) -> tuple[EstimatorEntry, Any, str]:
    """The flight's estimator, its parsed options and the prefix of its refusals: ``estimator`` (a name, an
    import path or a factory), else the scenario's ``[estimator]``; ``shorthand`` names the controller whose
    ``compensate_latency`` asks for the predicted estimator (taken when anything is late: a channel's latency or
    rate, or a command delay)."""
    where, spec = scenario.where, scenario.estimator
    if estimator is not None and not isinstance(estimator, str):  # a factory given as an object
        name = str(getattr(estimator, "__name__", None) or type(estimator).__name__)
        entry = estimator_registry.entry_for(estimator, name, "object")
    else:
        try:
            entry = estimator_registry.lookup(estimator or spec.kind)
        except UserError as exc:
            raise UserError(f"{sources.estimator}: {exc}" if estimator else f"{where}: estimator.kind: {exc}") \
                from None
    from_file = spec.options if estimator is None or _same(entry, spec.kind) else {}
    parsed = estimator_registry.parse_options(entry, from_file, where, "estimator.")
    late = scenario.sensors.timed or scenario.controller.delay > 0.0
    if shorthand is None or not late:
        return entry, parsed, f"{where}: estimator {entry.name}" if estimator is None else \
            f"{sources.estimator}: estimator {entry.name}"
    if entry.name != estimator_registry.DEFAULT:
        chosen = sources.estimator if estimator else f"{where}: estimator.kind"
        raise UserError(f"{sources.options}: compensate_latency flies the predicted estimator, and {chosen} asks "
                        f"for {entry.name}: give one of the two")
    predicted = estimator_registry.lookup("predicted")
    return predicted, None, f"{where}: {shorthand}: compensate_latency (the predicted estimator)"


def _same(entry: EstimatorEntry, name: str) -> bool:
    """Whether the scenario's ``estimator.kind`` names ``entry`` (its options then apply)."""
    try:
        return estimator_registry.lookup(name) == entry
    except UserError:
        return False


def plan_open_loop(request: FlightRequest) -> FlightPlan:
    """The plan of a flight with no controller, for a loop the caller writes (``quadsim.Simulator``): the control
    rate is the request's ``rate_hz``, else the scenario's, else 100 Hz; a request that names a controller is a
    mistake of the caller's (``ValueError``)."""
    if request.controller is not None:
        raise ValueError("an open loop flies no controller: its request names none")
    sources = request.sources
    scenario = overridden(request.scenario, request.plant, request.seed, sources)
    if request.rate_hz:
        rate, rate_from = float(request.rate_hz), sources.rate
    elif scenario.controller.rate:
        rate, rate_from = float(scenario.controller.rate), f"{scenario.where}: controller.rate"
    else:
        rate, rate_from = 100.0, "the default rate of a Simulator"
    return FlightPlan(scenario, "", None, None, None, rate, rate_from, timing(scenario, rate, rate_from),
                      _vehicle_path(scenario), *choose_estimator(scenario, request.estimator, sources))


def _vehicle_path(scenario: Scenario) -> Path:
    try:
        return resolve_model(scenario.vehicle.model, scenario.base_dir)
    except FileNotFoundError as exc:
        raise UserError(f"{scenario.where}: vehicle.model: {exc}") from None
