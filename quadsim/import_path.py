"""Code named by an import path: ``module:attribute`` or ``path/to/file.py:attribute``, loaded as ``python -m``
would find it (a module on ``sys.path``, else in the current folder; a file once per process, under its stem's
name so that its classes pickle by name for a pool's workers). One home for controllers' and estimators' import
paths; every failure is a one-line ``UserError`` naming the path and what it was to load.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from importlib.metadata import EntryPoint
from pathlib import Path
from types import ModuleType
from typing import Any

from quadsim.errors import UserError


def resolve(path: str, kind: str, examples: str) -> Any:
    """What an import path names (``module:attribute``, the attribute dotted if need be); ``examples`` is what the
    refusal of a malformed path shows."""
    module_name, _, attribute = path.rpartition(":")  # the last colon: a file's path may hold one (C:\\...)
    if not module_name or not attribute:
        raise UserError(f"{kind} {path!r}: an import path is module:factory, {examples}")
    target: Any = import_target(path, module_name, kind)
    for part in attribute.split("."):
        if not hasattr(target, part):
            raise UserError(f"{kind} {path!r}: {module_name} has no attribute {attribute!r}")
        target = getattr(target, part)
    return target


def load_entry_point(point: EntryPoint, kind: str) -> tuple[Any, str]:
    """(what a plugin's entry point names, its source: ``plugin <distribution>``); a broken plugin is a one-line
    UserError naming it, not a traceback."""
    dist = getattr(point, "dist", None)
    source = f"plugin {dist.name}" if dist is not None else "plugin"
    try:
        return point.load(), source
    except Exception as exc:
        raise UserError(f"{kind} plugin {point.name!r} ({point.value}) failed to load: "
                        f"{type(exc).__name__}: {exc}") from exc


def import_target(path: str, module_name: str, kind: str) -> ModuleType:
    """The module of an import path's ``module_name`` (a ``.py`` file or a dotted module); ``kind`` (``controller``,
    ``estimator``) is what the refusals call the path."""
    return _import_file(path, module_name, kind) if module_name.endswith(".py") else _import_module(path,
                                                                                                     module_name,
                                                                                                     kind)


def _import_module(path: str, module_name: str, kind: str) -> ModuleType:
    """The module, imported as ``python -m`` would find it: on ``sys.path``, else from the current folder."""
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        top, here = module_name.split(".")[0], os.getcwd()
        local = Path(here, top + ".py").is_file() or Path(here, top).is_dir()
        if exc.name != top or not local or here in sys.path:
            hint = f"; a file flies as path/to/{top}.py:factory" if exc.name == top else ""
            raise UserError(f"{kind} {path!r}: cannot import {module_name!r} ({type(exc).__name__}: {exc}; "
                            f"looked on sys.path and in the current folder {here}){hint}") from exc
        sys.path.insert(0, here)  # as ``python -m`` does: the current folder first
        return _import_module(path, module_name, kind)
    except Exception as exc:
        raise UserError(f"{kind} {path!r}: cannot import {module_name!r} ({type(exc).__name__}: {exc})") from exc


def _import_file(path: str, file: str, kind: str) -> ModuleType:
    """The module of a Python file, named after it (``alt.py`` is ``alt``), loaded once per process."""
    source = Path(file).expanduser().resolve()
    if not source.is_file():
        raise UserError(f"{kind} {path!r}: {file}: no such file")
    name = source.stem
    loaded = sys.modules.get(name)
    known = getattr(loaded, "__file__", None)
    if loaded is not None and known and Path(known).resolve() == source:
        return loaded
    if loaded is not None:
        raise UserError(f"{kind} {path!r}: a module named {name!r} is already imported from elsewhere "
                        f"({getattr(loaded, '__file__', 'built in')}); rename {source.name}")
    spec = importlib.util.spec_from_file_location(name, source)
    if spec is None or spec.loader is None:
        raise UserError(f"{kind} {path!r}: {file}: not a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # so that its classes pickle by name, as a pool's workers need
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[name]
        raise UserError(f"{kind} {path!r}: importing {file} raised {type(exc).__name__}: {exc}") from exc
    return module
