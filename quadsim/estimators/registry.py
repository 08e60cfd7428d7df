"""The estimators quadsim can fly, by name: the only place a string picks an estimator.

Three sources, looked up in this order: an **import path** (``mine.py:Filter``, ``pkg.mod:Filter``,
``quadsim.import_path``); the **built-ins** (``measured``, the default, and ``predicted``); **plugins**, installed
distributions that declare an entry point in the group ``quadsim.estimators``. Names match without regard to case.
What is registered is a factory (``quadsim.estimators``' contract), optionally carrying ``options`` (a pydantic
model or a dataclass, validated like a controller's) and ``summary``.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from pydantic import BaseModel

from quadsim.controllers.registry import DESIGN_FAILURES, option_schema_names, validate_options
from quadsim.errors import UserError
from quadsim.estimators.base import Estimator, EstimatorContext
from quadsim.estimators.ekf import Ekf
from quadsim.estimators.measured import Measured
from quadsim.estimators.predicted import Predicted
from quadsim.import_path import load_entry_point, resolve
from quadsim.validation import did_you_mean
from quadsim.vehicle.state import ALL_CHANNELS

ENTRY_POINT_GROUP = "quadsim.estimators"
"""The entry-point group a distribution declares its estimators in."""

DEFAULT = "measured"
"""The estimator of a flight that names none: today's measurement, so every flight is what it was before the
estimator stage."""


@dataclass(frozen=True)
class EstimatorEntry:
    """An estimator quadsim can fly: its name (for an import path, the path), factory, options type (None: it
    takes none), one-line summary, source (``built-in``, ``plugin <distribution>``, ``import path``) and the
    channels its estimate fills whatever the sensors provide (None: those the sensors provide)."""

    name: str
    factory: Callable[[EstimatorContext], Estimator]
    options: type | None
    summary: str
    source: str = "built-in"
    provides: tuple[str, ...] | None = None


def entry_for(factory: Any, name: str, source: str) -> EstimatorEntry:
    """The entry of a factory, its options and summary read from its attributes; UserError if malformed."""
    if not callable(factory):
        raise UserError(f"estimator {name!r} ({source}) is {factory!r}, not a factory (a callable taking an "
                        "EstimatorContext, such as an Estimator subclass)")
    options = getattr(factory, "options", None)
    if options is not None and not (isinstance(options, type) and (issubclass(options, BaseModel)
                                                                    or dataclasses.is_dataclass(options))):
        raise UserError(f"estimator {name!r} ({source}): its options must be a pydantic model or a dataclass, "
                        f"got {options!r}")
    doc = (getattr(factory, "__doc__", None) or "").strip().splitlines()
    summary = str(getattr(factory, "summary", None) or (doc[0] if doc else name))
    provides = getattr(factory, "provides", None)
    if provides is not None and (isinstance(provides, str) or not set(provides) <= set(ALL_CHANNELS)):
        raise UserError(f"estimator {name!r} ({source}): provides must name channels of {', '.join(ALL_CHANNELS)}, "
                        f"got {provides!r}")
    return EstimatorEntry(name, factory, options, summary, source, None if provides is None else tuple(provides))


BUILT_IN: tuple[EstimatorEntry, ...] = tuple(entry_for(factory, name, "built-in") for name, factory in
                                              (("measured", Measured), ("predicted", Predicted), ("ekf", Ekf)))
"""quadsim's own estimators, their options, summaries and channels read as any factory's."""


@functools.cache
def _plugin_points() -> tuple[EntryPoint, ...]:
    return tuple(entry_points(group=ENTRY_POINT_GROUP))


@functools.cache
def _load_plugin(point: EntryPoint) -> EstimatorEntry:
    factory, source = load_entry_point(point, "estimator")
    return entry_for(factory, point.name, source)


def names() -> list[str]:
    """The built-in estimators' names, then the installed plugins'."""
    builtin = [e.name for e in BUILT_IN]
    return builtin + [p.name for p in _plugin_points() if p.name.casefold() not in builtin]


def lookup(name: str) -> EstimatorEntry:
    """The entry for a name or an import path; ``UserError`` with a suggestion for an unknown one."""
    if ":" in name:
        target = resolve(name, "estimator", "e.g. mypkg.filters:Filter, or path/to/file.py:Filter")
        return entry_for(target, name, "import path")
    for entry in BUILT_IN:
        if entry.name == name.casefold():
            return entry
    for point in _plugin_points():
        if point.name.casefold() == name.casefold():
            return _load_plugin(point)
    known = names()
    raise UserError(f"unknown estimator {name!r}{did_you_mean(name, known)}; available: {', '.join(known)}; or "
                    "an import path module:factory")


def option_names(entry: EstimatorEntry) -> list[str]:
    """The option keys an estimator takes (none when it has no options type)."""
    return option_schema_names(entry.options)


def parse_options(entry: EstimatorEntry, options: Mapping[str, Any], where: str, prefix: str) -> Any:
    """An estimator's options validated; errors name ``where`` (the file) and ``prefix`` + the key."""
    return validate_options(entry.name, entry.options, options, where, prefix)


def build(entry: EstimatorEntry, ctx: EstimatorContext, where: str) -> Estimator:
    """The estimator of a flight; one that cannot be built is a one-line ``UserError`` naming ``where``."""
    try:
        estimator = entry.factory(ctx)
    except KeyboardInterrupt:
        raise
    except UserError as exc:
        raise UserError(f"{where}: {exc}") from None
    except DESIGN_FAILURES as exc:
        raise UserError(f"{where}: {exc}") from exc
    except Exception as exc:
        if entry.source == "built-in":
            raise  # a bug of ours: its traceback is what is needed
        raise UserError(f"{where}: its factory raised {type(exc).__name__}: {exc}") from exc
    missing = [m for m in ("fix", "estimate") if not callable(getattr(estimator, m, None))]
    if missing:
        raise UserError(f"{where}: its factory returned {estimator!r}, which has no "
                        f"{' and no '.join(m + '(...)' for m in missing)}")
    return estimator
