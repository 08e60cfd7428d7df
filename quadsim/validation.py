"""Pydantic validation errors as one line: ``key: what was expected``, with a "did you mean" for typos.

Used by every schema quadsim reads (scenario files, sweep files, controller options), so that a refusal reads the
same wherever the value came from.
"""

from __future__ import annotations

import difflib
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from quadsim.errors import UserError


def did_you_mean(name: str, choices, cutoff: float = 0.6) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``choices`` to a misspelt ``name`` (case aside), else ``""``.

    The one place a suggestion is made, for keys, choices, controllers, scenarios and sweep parameters alike.
    """
    choices = [str(c) for c in choices]
    folded = {c.casefold(): c for c in choices}
    hint = difflib.get_close_matches(str(name).casefold(), list(folded), n=1, cutoff=cutoff)
    return f" (did you mean {folded[hint[0]]!r}?)" if hint else ""


def resolve_named_file(text: str, what: str, shipped: dict[str, Path], listing: str) -> Path:
    """A file from a path, or the name of a shipped one (``thesis``, ``mass``): the one resolution rule of scenarios
    and sweeps. A path that does not exist, or a name that is not shipped, is refused with the nearest shipped name
    and the command that lists them (``listing``)."""
    path = Path(text)
    if path.suffix == ".toml" or path.exists() or "/" in text:
        if path.is_file():
            return path
        if path.exists():
            raise UserError(f"{path}: not a {what} file (it is a folder)")
        hint = did_you_mean(path.stem, shipped)
        if path.stem in shipped:
            hint = f" (the shipped {what} {path.stem!r} is named without a path: {path.stem})"
        raise UserError(f"{path}: no such {what} file{hint}; shipped ones are listed by '{listing}'")
    if text in shipped:
        return shipped[text]
    if "." in path.name:  # not a shipped name, but a file name: a mistyped one beside the right file, perhaps
        beside = did_you_mean(path.name, [p.name for p in Path(".").glob("*.toml")], cutoff=0.8)
        if beside:
            raise UserError(f"{path}: no such {what} file{beside}")
    raise UserError(f"unknown {what} {text!r}{did_you_mean(text, shipped)}; shipped: {', '.join(shipped)} "
                    f"(or give a path to a .toml file)")


MAX_FILE_BYTES = 16 * 1024 * 1024
"""The largest scenario or sweep file read (16 MiB: a dense waypoint path of an hour at 20 Hz is a few MB)."""
MAX_NESTING = 32
"""The deepest nesting of tables and arrays in a scenario or sweep file (the schemas need 4)."""
MAX_NAME_LENGTH = 100
"""The longest ``name`` of a scenario or sweep (it becomes part of a folder name)."""
SAFE_NAME = re.compile(r"[^A-Za-z0-9._+-]+")


def read_toml(path: Path) -> dict[str, Any]:
    """A TOML file's contents, refused (``UserError`` naming the file) when it cannot be read, is larger than
    ``MAX_FILE_BYTES``, is not UTF-8 text, is not TOML, or nests deeper than ``MAX_NESTING``."""
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise UserError(f"{path}: {size / 2**20:.0f} MiB is larger than a scenario or sweep file may be "
                            f"({MAX_FILE_BYTES // 2**20} MiB)")
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UserError(f"{path}: not a UTF-8 text file (byte {exc.start}): a scenario or sweep is TOML text") from None
    except OSError as exc:
        raise UserError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UserError(f"{path}: invalid TOML: {exc}") from None
    except RecursionError:
        raise UserError(f"{path}: tables or arrays nested deeper than the TOML reader can follow (at most "
                        f"{MAX_NESTING} levels are accepted)") from None
    depth, where = _nesting(data)
    if depth > MAX_NESTING:
        raise UserError(f"{path}: {where}: tables or arrays nested {depth} deep (at most {MAX_NESTING})")
    return data


def _nesting(data: Any) -> tuple[int, str]:
    """(how many tables and arrays enclose the deepest value of the document ``data``, the key path to it), without
    recursion."""
    deepest, at = 0, ""
    stack = [(data, -1, "")]
    while stack:
        value, depth, path = stack.pop()
        if depth > deepest:
            deepest, at = depth, path
        if isinstance(value, dict):
            stack += [(v, depth + 1, f"{path}.{k}" if path else str(k)) for k, v in value.items()]
        elif isinstance(value, list):
            stack += [(v, depth + 1, path) for v in value]
    return deepest, at[:60] or "<top>"


def safe_folder_name(text: str, limit: int = 80) -> str:
    """``text`` as one folder name that stays where it is put: letters, digits and ``._+-`` only (anything else
    becomes ``-``), no leading dot, at most ``limit`` characters; ``"run"`` if nothing is left. A scenario received
    from someone else must never choose where files land (``../../x`` becomes ``x``)."""
    name = SAFE_NAME.sub("-", text).strip(".-")[:limit].rstrip(".-")
    return name or "run"


MAX_PROBLEMS = 10
"""Most problems listed for one refused document (the rest are counted)."""


def describe_error(exc: ValidationError, root: type[BaseModel] | None, where: str, prefix: str = "") -> str:
    """The refusal of a document: ``where: key: what was expected`` for one problem; for several, a first line
    ``where: N problems`` and then one indented line each, unknown keys (with their "did you mean") first."""
    problems = describe_problems(exc, root)
    if len(problems) == 1:
        return f"{where}: {prefix}{problems[0]}"
    listed = problems[:MAX_PROBLEMS]
    more = [f"  (and {len(problems) - len(listed)} more)"] if len(problems) > len(listed) else []
    return "\n".join([f"{where}: {len(problems)} problems"] + [f"  {prefix}{p}" for p in listed] + more)


def describe_problems(exc: ValidationError, root: type[BaseModel] | None) -> list[str]:
    """Every problem of a pydantic validation, one ``key: what was expected`` each, unknown keys first."""
    seen: set[str] = set()
    unknown: list[str] = []
    other: list[str] = []
    for err in exc.errors(include_url=False):
        loc = [p for p in err["loc"] if p not in ("function-after",)]
        key = _key_path(loc)
        if key in seen:  # a union reports each of its members: the first says it
            continue
        seen.add(key)
        text = _problem(err, loc, root)
        (unknown if err["type"] == "extra_forbidden" else other).append(f"{key}: {text}" if key else text)
    return unknown + other


def _problem(err: Mapping[str, Any], loc: list[Any], root: type[BaseModel] | None) -> str:
    kind, given = err["type"], err.get("input")
    if kind == "extra_forbidden":
        known = _fields_at(root, loc[:-1])
        hint = did_you_mean(str(loc[-1]), known)
        return "unknown key" + (hint or f" (expected one of: {', '.join(known)})")
    if kind == "missing":
        return "required key is missing"
    if kind == "literal_error":
        choices = err.get("ctx", {}).get("expected", "")
        options = [c.strip(" '") for c in choices.replace(" or ", ",").split(",")]
        return f"expected {choices}, got {_short(given)}" + did_you_mean(str(given), options)
    if kind == "value_error":
        return str(err.get("ctx", {}).get("error", err["msg"]))
    if kind == "string_pattern_mismatch" and "x00-" in str(err.get("ctx", {}).get("pattern", "")):
        return f"must be one line, without control characters (newlines, tabs), got {_short(given)}"
    if kind == "string_too_long":
        return f"must be at most {err.get('ctx', {}).get('max_length')} characters, got {len(str(given)):,}"
    if kind in ("model_type", "dict_type"):
        return f"must be a table ([section] or {{ key = value }}), got {_short(given)}"
    if kind in ("too_short", "too_long"):
        ctx = err.get("ctx", {})
        size = _declared_length(root, loc)
        if size:
            return f"must have {size} items, got {_short(given)}"
        if kind == "too_short":
            return f"must have at least {ctx.get('min_length')} item(s), got {_short(given)}"
        return f"must have at most {ctx.get('max_length')} item(s), got {_short(given)}"
    return f"{err['msg'].replace('Input should be', 'must be')}, got {_short(given)}"


def _short(value: Any, limit: int = 60) -> str:
    """A value as it is quoted in a message: its repr, cut to ``limit`` characters (a value may be huge)."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _declared_length(root: type[BaseModel] | None, loc: list[Any]) -> int | None:
    """The exact length a list field requires, if its min and max agree."""
    model: Any = root
    field = None
    for part in loc:
        if isinstance(part, int):
            continue
        field = getattr(model, "model_fields", {}).get(part)
        if field is None:
            return None
        model = _model_of(field.annotation)
    if field is None:
        return None
    lo = [m.min_length for m in field.metadata if getattr(m, "min_length", None) is not None]
    hi = [m.max_length for m in field.metadata if getattr(m, "max_length", None) is not None]
    return lo[0] if lo and hi and lo[0] == hi[0] else None


def _key_path(loc: list[Any]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif not isinstance(part, str) or part in ("float", "int", "list[float]", "none"):
            continue
        else:
            part = printable_key(part)
            out += f".{part}" if out else part
    return out


def printable_key(key: str) -> str:
    """A key as it can be printed on one line: as is if it is a plain word, else quoted with escapes (a key of a
    newline is ``'\\n'``), shortened."""
    if key and all(c.isprintable() and not c.isspace() for c in key):
        return key if len(key) <= 60 else key[:57] + "..."
    return _short(key, 60)


def _fields_at(root: type[BaseModel] | None, loc: list[Any]) -> list[str]:
    """Field names of the model found by walking ``loc`` from ``root`` (for "did you mean")."""
    model: Any = root
    for part in loc:
        if isinstance(part, int):
            continue
        field = getattr(model, "model_fields", {}).get(part)
        if field is None:
            return []
        model = _model_of(field.annotation)
    return [n for n in getattr(model, "model_fields", {}) if n != "source"]


def _model_of(annotation: Any) -> Any:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()):
        found = _model_of(arg)
        if found is not None:
            return found
    return None
