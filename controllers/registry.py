"""The controllers quadsim can fly, by name: the only place a string picks a controller.

Four sources, looked up in this order:

* an **import path** ``module:attribute`` (``mypkg.ctrl:make_pd``), imported on use, found on ``sys.path`` or else
  in the current folder (as ``python -m`` finds modules); or a file's, ``path/to/file.py:attribute``;
* the **built-ins** (models 1-6 and the MPC) and their aliases;
* an **export folder**, written by ``quadsim export`` (``quadsim.export.flown``): its C, built and flown;
* **plugins**: installed distributions that declare an entry point in the group ``quadsim.controllers``
  (``pd = "mypkg.ctrl:make_pd"`` in their pyproject's ``[project.entry-points."quadsim.controllers"]``), found in
  every process that looks them up, pool and Dask workers included.

Names and aliases match without regard to case. What is registered is a *factory* (``controllers.base``): a
callable taking a ``DesignContext`` and returning a ``Controller``, optionally carrying, as attributes, ``options``
(a pydantic model or a dataclass of its options; none if absent), ``default_rate_hz`` (Hz, default 100),
``summary`` (one line; default its docstring's first line), ``aliases`` and ``continuous``. Options are validated
like the built-ins' (unknown keys refused with a "did you mean", values checked by the model), and a design that
cannot be computed is refused with its reason, before any flight.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model

from quadsim.controllers import cascade, kalman, lqr, mpc, rhc
from quadsim.controllers.base import Controller, DesignContext
from quadsim.controllers.design import DesignOptions
from quadsim.errors import DesignError, UserError
from quadsim.import_path import load_entry_point, resolve
from quadsim.validation import describe_error, did_you_mean
from quadsim.vehicle.state import ALL_CHANNELS

ENTRY_POINT_GROUP = "quadsim.controllers"
"""The entry-point group a distribution declares its controllers in."""


@dataclass(frozen=True)
class ControllerEntry:
    """A controller quadsim can fly.

    Attributes:
        name: the name used on the command line and in scenarios (for an import path, the path itself).
        factory: builds the controller from a DesignContext whose ``options`` is an instance of ``options``.
        options: pydantic model or dataclass of the controller's options, or None when it takes none.
        default_rate_hz: update rate when neither the scenario nor the command line sets one.
        summary: one line for listings.
        aliases: other accepted names.
        continuous: designed in continuous time (its rate must be fast against its closed-loop modes).
        source: ``built-in``, ``plugin <distribution>`` or ``import path``.
        measures: the sensor channels it reads, when that is known before it is designed (the built-in full-state
            laws: all four); None when its design decides (``Controller.measures``, checked once it is built).
    """

    name: str
    factory: Callable[[DesignContext], Controller]
    options: type | None
    default_rate_hz: float
    summary: str
    aliases: tuple[str, ...] = ()
    continuous: bool = False
    source: str = "built-in"
    measures: tuple[str, ...] | None = None

    def matches(self, name: str) -> bool:
        """Whether ``name`` is this entry's name or one of its aliases, without regard to case."""
        folded = name.casefold()
        return folded == self.name.casefold() or any(folded == a.casefold() for a in self.aliases)


THESIS_TS_HZ = 10.0
"""The thesis's sample period for its discrete models, Ts = 0.1 s."""

BUILT_IN: tuple[ControllerEntry, ...] = (
    ControllerEntry("model1", cascade.make_model1, DesignOptions, 100.0,
                    "thesis model 1: continuous LQR on x-y, z and attitude, cascaded", ("cascade-3",), True,
                    measures=ALL_CHANNELS),
    ControllerEntry("model2", cascade.make_model2, DesignOptions, 100.0,
                    "thesis model 2: continuous LQR on translation and rotation, cascaded", ("cascade-2",), True,
                    measures=ALL_CHANNELS),
    ControllerEntry("model3", lqr.make_model3, DesignOptions, 100.0,
                    "thesis model 3: continuous LQR on all twelve states", ("lqr", "full-lqr"), True,
                    measures=ALL_CHANNELS),
    ControllerEntry("model4", lqr.make_model4, DesignOptions, THESIS_TS_HZ,
                    "thesis model 4: discrete LQR on the ZOH model at the control period", ("dlqr",),
                    measures=ALL_CHANNELS),
    ControllerEntry("model5", kalman.make_model5, kalman.KalmanOptions, THESIS_TS_HZ,
                    "thesis model 5: discrete LQR on a steady-state Kalman filter's estimate", ("lqg", "dlqr-kalman")),
    ControllerEntry("model6", rhc.make_model6, rhc.RHCOptions, THESIS_TS_HZ,
                    "thesis model 6: receding-horizon Riccati recursion with reference preview", ("rhc",),
                    measures=ALL_CHANNELS),
    ControllerEntry("mpc", mpc.make_mpc, mpc.MPCOptions, 100.0,
                    "constrained, offset-free MPC on the rotor thrusts (DAQP by default)", ("constrained-mpc",)),
)


def entry_for(factory: Any, name: str, source: str) -> ControllerEntry:
    """The entry of a factory, its metadata read from its attributes (module docstring); UserError if malformed."""
    if not callable(factory):
        raise UserError(f"controller {name!r} ({source}) is {factory!r}, not a factory (a callable taking a "
                        "DesignContext, such as a Controller subclass)")
    options = getattr(factory, "options", None)
    if options is not None and not (isinstance(options, type) and (issubclass(options, BaseModel)
                                                                    or dataclasses.is_dataclass(options))):
        raise UserError(f"controller {name!r} ({source}): its options must be a pydantic model or a dataclass, "
                        f"got {options!r}")
    rate = getattr(factory, "default_rate_hz", 100.0)
    if not isinstance(rate, (int, float)) or not math.isfinite(rate) or rate <= 0:
        raise UserError(f"controller {name!r} ({source}): default_rate_hz must be a positive number, got {rate!r}")
    doc = (getattr(factory, "__doc__", None) or "").strip().splitlines()
    summary = str(getattr(factory, "summary", None) or (doc[0] if doc else name))
    aliases = tuple(str(a) for a in getattr(factory, "aliases", ()))
    return ControllerEntry(name, factory, options, float(rate), summary, aliases,
                           bool(getattr(factory, "continuous", False)), source)


@functools.cache
def _plugin_points() -> tuple[EntryPoint, ...]:
    """The installed entry points of the group, once per process."""
    return tuple(entry_points(group=ENTRY_POINT_GROUP))


@functools.cache
def _load_plugin(point: EntryPoint) -> ControllerEntry:
    factory, source = load_entry_point(point, "controller")
    return entry_for(factory, point.name, source)


def plugins() -> list[ControllerEntry | UserError]:
    """The installed plugins' entries (a plugin that cannot be loaded is its UserError), built-in names excluded."""
    out: list[ControllerEntry | UserError] = []
    for point in _plugin_points():
        if any(e.matches(point.name) for e in BUILT_IN):
            continue  # a built-in's name: the built-in is what that name flies
        try:
            out.append(_load_plugin(point))
        except UserError as exc:
            out.append(exc)
    return out


def entries() -> list[ControllerEntry]:
    """Every controller by name: the built-ins, then the plugins that load."""
    return list(BUILT_IN) + [p for p in plugins() if isinstance(p, ControllerEntry)]


def names() -> list[str]:
    """The names of ``entries()``, built-ins first."""
    return [e.name for e in entries()]


def lookup(name: str) -> ControllerEntry:
    """The entry for a name, an alias or an import path; ``UserError`` with a suggestion for an unknown one."""
    if ":" in name:
        return _import_path(name)
    for entry in BUILT_IN:
        if entry.matches(name):
            return entry
    from quadsim.export.manifest import is_export

    if is_export(name):  # a folder ``quadsim export`` wrote: its C flies
        return _export_entry(name)
    for point in _plugin_points():
        if point.name.casefold() == name.casefold():
            return _load_plugin(point)
    known = entries()
    for entry in known:
        if entry.matches(name):
            return entry
    spellings = [s for e in known for s in (e.name, *e.aliases)]
    listing = ", ".join(e.name + (f" ({', '.join(e.aliases)})" if e.aliases else "") for e in known)
    raise UserError(f"unknown controller {name!r}{did_you_mean(name, spellings)}; available: {listing}; or an "
                    "import path module:factory")


def _export_entry(folder: str) -> ControllerEntry:
    """The entry of an export folder: its C built and flown (``quadsim.export.flown``)."""
    from quadsim.export.flown import ExportFactory

    factory = ExportFactory(folder)
    return ControllerEntry(folder, factory, None, factory.default_rate_hz, factory.summary, (), False, "export",
                           tuple(factory.manifest["measures"]))


def _import_path(path: str) -> ControllerEntry:
    target = resolve(path, "controller", "e.g. mypkg.ctrl:make_pd, or path/to/file.py:factory")
    return entry_for(target, path, "import path")


def option_names(entry: ControllerEntry) -> list[str]:
    """The option keys a controller takes (none when it has no options type)."""
    return option_schema_names(entry.options)


def option_schema_names(options: type | None) -> list[str]:
    """The keys of an options type (a pydantic model or a dataclass; None: no options)."""
    return [] if options is None else list(_schema(options).model_fields)


def parse_options(entry: ControllerEntry, options: Mapping[str, Any], where: str, prefix: str) -> Any:
    """Validate a controller's options; errors name ``where`` (the file, or --option) and ``prefix`` + the key."""
    return validate_options(entry.name, entry.options, options, where, prefix)


def validate_options(name: str, model: type | None, options: Mapping[str, Any], where: str, prefix: str) -> Any:
    """Options for what ``name`` names (a controller, an estimator), validated by its options type ``model``
    strictly; errors name ``where`` and ``prefix`` + the key."""
    options = dict(options)
    if model is None:
        if options:
            key = next(iter(options))
            raise UserError(f"{where}: {prefix}{key}: unknown key ({name} takes no options)")
        return None
    schema = _schema(model)
    try:
        value = schema.model_validate(options)
    except ValidationError as exc:
        raise UserError(describe_error(exc, schema, where, prefix)) from None
    return value if schema is model else model(**dict(value))


def _schema(options: type) -> type[BaseModel]:
    """The pydantic model that validates an options type: the type itself, or its dataclass's schema."""
    if issubclass(options, BaseModel):
        return options
    return _dataclass_schema(typing.cast(Hashable, options))


@functools.cache
def _dataclass_schema(dc: Any) -> type[BaseModel]:
    """A pydantic model of a dataclass's fields, validated as strictly as the built-ins' options (types exact,
    numbers finite, unknown keys refused)."""
    hints = typing.get_type_hints(dc)
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(dc):
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = Field(default_factory=f.default_factory)
        else:
            default = ...
        fields[f.name] = (hints.get(f.name, Any), default)
    config = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False)
    schema: type[BaseModel] = create_model(f"{dc.__name__}Schema", __config__=config, **fields)
    return schema


DESIGN_FAILURES = (DesignError, ArithmeticError, ValueError, np.linalg.LinAlgError)
"""What a built-in design raises when its options make it uncomputable (a plugin's factory may raise anything)."""


def build(entry: ControllerEntry, ctx: DesignContext, where: str = "controller") -> Controller:
    """Design a controller; a design that cannot be computed is a ``UserError`` saying why."""
    try:
        controller = entry.factory(ctx)
    except KeyboardInterrupt:
        raise
    except UserError as exc:  # the factory's own one-line refusal (an export's missing compiler, say)
        raise UserError(f"{where}: controller {entry.name}: {exc}") from None
    except DESIGN_FAILURES as exc:
        raise UserError(f"{where}: controller {entry.name}: design failed{_options_given(ctx.options)}: "
                        f"{_reason(exc)}") from exc
    except Exception as exc:
        if entry.source == "built-in":
            raise  # a bug of ours: its traceback is what is needed
        raise UserError(f"{where}: controller {entry.name}: its factory raised {type(exc).__name__}: {exc}") from exc
    if not callable(getattr(controller, "update", None)):
        raise UserError(f"{where}: controller {entry.name}: its factory returned {controller!r}, which has no "
                        "update(j, t, y)")
    return controller


def _options_given(options) -> str:
    """`` with max_position = 1e-300`` for the options set away from their defaults (from the scenario's table or
    --option), so that the refusal says which values the design could not be computed with."""
    fields = getattr(type(options), "model_fields", None)
    if not fields:
        return ""
    changed = [f"{name} = {getattr(options, name)!r}" for name, field in fields.items()
               if not field.is_required() and getattr(options, name) != field.get_default(call_default_factory=True)]
    return f" with {', '.join(changed)}" if changed else ""


def _reason(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    return text if isinstance(exc, DesignError) else f"{type(exc).__name__}: {text}"
