"""Pydantic validation errors as one line: ``key: what was expected``, with a "did you mean" for typos.

Used by every schema quadsim reads (scenario files, sweep files, controller options), so that a refusal reads the
same wherever the value came from.
"""

from __future__ import annotations

import difflib
from typing import Any

from pydantic import BaseModel, ValidationError


def did_you_mean(name: str, choices, cutoff: float = 0.6) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``choices`` to a misspelt ``name`` (case aside), else ``""``.

    The one place a suggestion is made, for keys, choices, controllers, scenarios and sweep parameters alike.
    """
    choices = [str(c) for c in choices]
    folded = {c.casefold(): c for c in choices}
    hint = difflib.get_close_matches(str(name).casefold(), list(folded), n=1, cutoff=cutoff)
    return f" (did you mean {folded[hint[0]]!r}?)" if hint else ""


def describe_error(exc: ValidationError, root: type[BaseModel] | None) -> str:
    """One line for the first error of a pydantic validation: ``key: what was expected``."""
    errors = exc.errors(include_url=False)
    err = errors[0]
    loc = [p for p in err["loc"] if p not in ("function-after",)]
    key = _key_path(loc)
    kind, given = err["type"], err.get("input")
    if kind == "extra_forbidden":
        known = _fields_at(root, loc[:-1])
        hint = did_you_mean(str(loc[-1]), known)
        text = "unknown key" + (hint or f" (expected one of: {', '.join(known)})")
    elif kind == "missing":
        text = "required key is missing"
    elif kind == "literal_error":
        choices = err.get("ctx", {}).get("expected", "")
        options = [c.strip(" '") for c in choices.replace(" or ", ",").split(",")]
        text = f"expected {choices}, got {given!r}" + did_you_mean(str(given), options)
    elif kind == "value_error":
        text = str(err.get("ctx", {}).get("error", err["msg"]))
    elif kind in ("model_type", "dict_type"):
        text = f"must be a table ([section] or {{ key = value }}), got {given!r}"
    elif kind in ("too_short", "too_long"):
        ctx = err.get("ctx", {})
        size = _declared_length(root, loc)
        if size:
            text = f"must have {size} items, got {given!r}"
        elif kind == "too_short":
            text = f"must have at least {ctx.get('min_length')} item(s), got {given!r}"
        else:
            text = f"must have at most {ctx.get('max_length')} item(s), got {given!r}"
    else:
        text = f"{err['msg'].replace('Input should be', 'must be')}, got {given!r}"
    more = f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})" if len(errors) > 1 else ""
    return f"{key}: {text}{more}" if key else f"{text}{more}"


def _declared_length(root: type[BaseModel], loc: list[Any]) -> int | None:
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
            out += f".{part}" if out else part
    return out


def _fields_at(root: type[BaseModel], loc: list[Any]) -> list[str]:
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
