"""Resolving a flight's input before anything is built: which controller, at which rate, with which options, on
which plant and seed, and where each came from (so that an error names it).

Every check here is of the input itself: a batch (``quadsim.batch.compare``) runs them on every flight before any
flies.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from quadsim.controllers import registry
from quadsim.errors import UserError
from quadsim.scenario import Scenario
from quadsim.sim.plant import PLANT_KINDS
from quadsim.validation import did_you_mean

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


COMMAND_LINE = Sources(controller="--controller", rate="--rate", options="--option", plant="--plant", seed="--seed")
"""The flags of ``quadsim run``."""

COMPARE_COMMAND_LINE = Sources(controller="--controllers", rate="--rate", options="--option", plant="--plants",
                               seed="--seed")
"""The flags of ``quadsim compare``."""


def controller_options(scenario: Scenario, entry: registry.ControllerEntry,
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


def timing(scenario: Scenario, rate_hz: float, where: str) -> tuple[float, int, int, int]:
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
class Choice:
    """A flight's controller and rate, resolved: a registry entry, or an object already built."""

    name: str
    entry: registry.ControllerEntry | None
    built: Any
    rate: float
    rate_from: str


def choose(scenario: Scenario, controller: ControllerSpec, rate_hz: float | None, options,
            sources: Sources) -> Choice:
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
    return Choice(name, entry, built, rate, rate_from)


def overridden(scenario: Scenario, plant: str | None, seed: int | None, sources: Sources = Sources()) -> Scenario:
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
