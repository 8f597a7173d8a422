"""Typed readers of scene-file values, each failure a ``ValueError`` naming file and field.

The building blocks of :mod:`uav_env.scenario.parse`: a :class:`Context` (what messages start
with), mappings with known keys (:func:`check_keys`), finite numbers (:func:`number`,
:func:`positive`) and (3,) vectors (:func:`vec3`, :func:`positive_vec3`, :func:`vec3_list`),
and :func:`show`, the short rendering of a value that messages quote.
"""

from __future__ import annotations

import difflib
import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any, NoReturn

import numpy as np

from uav_env.scenario.scene import Vec3

_SEQUENCES = (list, tuple, np.ndarray)  # accepted as vectors (files give lists)
_SHOW_DEPTH = 3  # nesting shown in error messages (YAML aliases can make data cyclic)


class Context:
    """Where errors point: the label (file) that every message starts with."""

    def __init__(self, label: str) -> None:
        self.label = label

    def fail(self, where: str, message: str) -> NoReturn:
        """Raise ``ValueError("<label>: <where>: <message>")`` (no ``where``: one colon less)."""
        raise ValueError(
            f"{self.label}: {where}: {message}" if where else f"{self.label}: {message}"
        )


def join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def show(value: Any, limit: int = 80, depth: int = 0) -> str:
    """A short YAML-like rendering of a value for error messages."""
    if value is None:
        text = "null"
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        text = str(int(value))
    elif isinstance(value, np.ndarray):
        text = show(value.tolist(), limit, depth)
    elif isinstance(value, (list, tuple)) and depth >= _SHOW_DEPTH:
        text = "[...]"
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(show(v, limit, depth + 1) for v in value) + "]"
    elif isinstance(value, Mapping) and depth >= _SHOW_DEPTH:
        text = "{...}"
    elif isinstance(value, Mapping):
        items = (f"{k}: {show(v, limit, depth + 1)}" for k, v in value.items())
        text = "{" + ", ".join(items) + "}"
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def type_name(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, numbers.Real):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return "a list"
    return type(value).__name__


def check_keys(
    ctx: Context,
    raw: Any,
    where: str,
    required: Sequence[str],
    optional: Sequence[str],
    hints: Mapping[str, str] | None = None,
) -> Mapping[str, Any]:
    """``raw`` as a mapping with no unknown and no missing keys."""
    allowed = [*required, *optional]
    if not isinstance(raw, Mapping):
        ctx.fail(
            where,
            f"expected a mapping with fields {', '.join(allowed)}, got {type_name(raw)} "
            f"{show(raw)}",
        )
    for key in raw:
        if not isinstance(key, str):
            ctx.fail(where, f"field names must be strings, got {show(key)}")
        if key not in allowed:
            if hints and key in hints:
                ctx.fail(join(where, key), hints[key])
            close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            ctx.fail(join(where, key), f"unknown field{hint}; allowed fields: {', '.join(allowed)}")
    for key in required:
        if key not in raw:
            ctx.fail(join(where, key), "missing required field")
    return raw


def number(ctx: Context, raw: Any, where: str) -> float:
    """A finite float from a YAML/JSON (or numpy) number; booleans and strings are refused."""
    if isinstance(raw, bool) or not isinstance(raw, numbers.Real):
        message = f"expected a number, got {type_name(raw)} {show(raw)}"
        if isinstance(raw, str) and _looks_numeric(raw):
            message += " (write numbers without quotes)"
        ctx.fail(where, message)
    try:
        value = float(raw)
    except OverflowError:
        value = math.inf
    if not math.isfinite(value):
        ctx.fail(where, f"expected a finite number, got {show(raw)}")
    return value


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def positive(ctx: Context, raw: Any, where: str) -> float:
    value = number(ctx, raw, where)
    if value <= 0.0:
        ctx.fail(where, f"must be > 0, got {show(raw)}")
    return value


def vec3(ctx: Context, raw: Any, where: str) -> Vec3:
    """A (3,) vector [x, y, z] of finite floats."""
    if not isinstance(raw, _SEQUENCES):
        ctx.fail(where, f"expected a list of 3 numbers [x, y, z], got {type_name(raw)} {show(raw)}")
    if len(raw) != 3:
        ctx.fail(where, f"expected 3 numbers [x, y, z], got {len(raw)}: {show(raw)}")
    x, y, z = (number(ctx, v, f"{where}[{i}]") for i, v in enumerate(raw))
    return (x, y, z)


def positive_vec3(ctx: Context, raw: Any, where: str) -> Vec3:
    vec = vec3(ctx, raw, where)
    if min(vec) <= 0.0:
        ctx.fail(where, f"all entries must be > 0, got {show(raw)}")
    return vec


def vec3_list(ctx: Context, raw: Any, where: str) -> tuple[Vec3, ...]:
    """A (K, 3) list of vectors."""
    if not isinstance(raw, _SEQUENCES):
        ctx.fail(where, f"expected a list of [x, y, z] vectors, got {type_name(raw)} {show(raw)}")
    return tuple(vec3(ctx, v, f"{where}[{i}]") for i, v in enumerate(raw))


__all__ = [
    "Context",
    "check_keys",
    "join",
    "number",
    "positive",
    "positive_vec3",
    "show",
    "type_name",
    "vec3",
    "vec3_list",
]
