"""The schema of the configuration tree: :func:`param` fields, the :class:`Validated` mixin,
validated :func:`override`, :func:`describe` and :func:`dump_config` (the documentation of
every field).

Every group of :mod:`uav_env.config.groups` is a frozen dataclass of :func:`param` fields,
checked on construction the same way: type, finiteness, range, choices and the ordered pairs
the class declares.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from collections.abc import Mapping
from dataclasses import field
from typing import Any, ClassVar, TypeVar

import yaml

T = TypeVar("T")


def param(
    default: Any,
    *,
    doc: str,
    symbol: str = "",
    unit: str = "",
    eq: str = "",
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """Declare a configuration field with its documentation and admissible range.

    Args:
        default: default value (the paper's where printed).
        doc: what the parameter does.
        symbol: the paper's symbol, e.g. ``"δ_max"``.
        unit: SI unit, ``""`` for dimensionless.
        eq: the equation / table / section it belongs to.
        lo: lower bound (inclusive unless ``lo_open``).
        hi: upper bound (inclusive).
        lo_open: whether ``lo`` itself is excluded.
        choices: the admissible values of a string field.
    """
    meta: dict[str, Any] = {"doc": doc, "symbol": symbol, "unit": unit, "eq": eq}
    meta.update(lo=lo, hi=hi, lo_open=lo_open, choices=choices)
    if isinstance(default, (list, dict)):
        raise TypeError("mutable defaults are not allowed; use a tuple")
    if choices is not None and not isinstance(default, str):
        raise TypeError("choices apply to string fields only")
    return field(default=default, metadata=meta)


class Validated:
    """Mixin for frozen config dataclasses: every field is checked on construction.

    A value of the wrong type, a non-finite number or one outside the field's declared range
    raises ``ValueError`` naming ``ClassName.field``; ints given for float fields become
    floats. Pairs of fields that must be ordered (``small ≤ large``) are declared in the
    class variable ``ordered``; every group is checked this one way.
    """

    ordered: ClassVar[tuple[tuple[str, str], ...]] = ()

    def __post_init__(self) -> None:
        check_fields(self, where=f"{type(self).__name__}.")


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    """The resolved field types of a config class (cached: resolving them is slow)."""
    return typing.get_type_hints(cls)


def _check_value(cls: type, f: dataclasses.Field[Any], value: Any, where: str) -> Any:
    """Return ``value`` converted to the field's type, or raise ``ValueError``."""
    hint = _hints(cls)[f.name]
    key = f"{where}{f.name}"
    if hint is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{key}: expected a boolean, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{key}: expected an integer, got {value!r}")
    elif hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{key}: expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"{key}: expected a finite number, got {value!r}")
    elif hint is str:
        if not isinstance(value, str):
            raise ValueError(f"{key}: expected a string, got {value!r}")
        choices = f.metadata.get("choices")
        if choices is not None and value not in choices:
            raise ValueError(f"{key}: {value!r} is not one of {', '.join(choices)}")
        return value
    else:  # pragma: no cover - every field is bool/int/float/str
        raise ValueError(f"{key}: unsupported field type {hint}")
    lo, hi, lo_open = f.metadata.get("lo"), f.metadata.get("hi"), f.metadata.get("lo_open")
    if lo is not None and (value < lo or (lo_open and value == lo)):
        op = ">" if lo_open else "≥"
        raise ValueError(f"{key}: {value!r} out of range, must be {op} {lo}")
    if hi is not None and value > hi:
        raise ValueError(f"{key}: {value!r} out of range, must be ≤ {hi}")
    return value


def override(obj: T, values: Mapping[str, Any], *, where: str = "") -> T:
    """Return a copy of the dataclass ``obj`` with ``values`` applied, validated.

    Nested dataclass fields take nested mappings. ``where`` prefixes key names in errors
    (e.g. ``"run.yaml: planner."``).

    Raises:
        ValueError: unknown key, wrong type or out-of-range value, naming the key.
    """
    if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        raise TypeError("override() needs a dataclass instance")
    if not isinstance(values, Mapping):
        raise ValueError(f"{where or 'config'}: expected a mapping, got {type(values).__name__}")
    fields = {f.name: f for f in dataclasses.fields(obj)}
    changes: dict[str, Any] = {}
    for key, value in values.items():
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise ValueError(f"{where}{key}: unknown key (known: {known})")
        current = getattr(obj, key)
        if dataclasses.is_dataclass(current):
            if value is None:  # an empty group (``planner:`` alone) changes nothing
                continue
            if not isinstance(value, Mapping):
                raise ValueError(
                    f"{where}{key}: expected a mapping of its fields, got {type(value).__name__}"
                )
            changes[key] = override(current, value, where=f"{where}{key}.")
        else:
            changes[key] = _check_value(type(obj), fields[key], value, where)
    merged = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)} | changes
    _cross_check(type(obj), merged, where)
    return dataclasses.replace(obj, **changes)


def check_fields(obj: Any, where: str = "") -> None:
    """Raise ``ValueError`` unless every scalar field of ``obj`` has its type and range.

    Nested config groups are checked when they are built; ints in float fields are
    converted in place (the dataclass is frozen, so through ``object.__setattr__``).
    """
    values = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            continue
        checked = _check_value(type(obj), f, value, where)
        if checked is not value:
            object.__setattr__(obj, f.name, checked)
        values[f.name] = checked
    _cross_check(type(obj), values, where)


def _cross_check(cls: type, v: Mapping[str, Any], where: str) -> None:
    """Constraints between fields of one group (``v``: field values by name): every pair
    ``(small, large)`` of the class's ``ordered`` must have ``small ≤ large``."""
    for small, large in getattr(cls, "ordered", ()):
        if v[small] > v[large]:
            raise ValueError(f"{where}{small}: {v[small]} exceeds {large} {v[large]}")


def describe(cls: type, prefix: str = "") -> list[dict[str, Any]]:
    """One row per field of the config class ``cls``: name, default, symbol, unit, eq, doc,
    range. Fields that are groups themselves are described field by field, with dotted
    names (``"bit_star.batch_size"``)."""
    rows = []
    hints = _hints(cls)
    for f in dataclasses.fields(cls):
        sub = hints[f.name]
        if dataclasses.is_dataclass(sub) and isinstance(sub, type):
            rows.extend(describe(sub, prefix=f"{prefix}{f.name}."))
            continue
        default = f.default if f.default is not dataclasses.MISSING else None
        rows.append({**dict(f.metadata), "name": f"{prefix}{f.name}", "default": default})
    return rows


def parse_set_items(items: typing.Iterable[str], *, flag: str = "--set") -> dict[str, Any]:
    """Command-line overrides ``["planner.n_max=3000", "env.init_noise=0.2"]`` as the nested
    mapping :func:`override` takes; values are read as YAML scalars (``3000`` an int,
    ``1e3`` a number, ``true`` a boolean, ``fallback`` a string).

    Raises:
        ValueError: an item without ``=``, without a ``group.field`` key, or whose value is
            not a YAML scalar, naming it (as ``flag`` says, e.g. ``"--set 'a.b=1'"``).
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        parts = key.strip().split(".")
        if not sep or len(parts) < 2 or not all(parts):
            raise ValueError(
                f"--set {item!r}: expected GROUP.FIELD=VALUE (e.g. planner.n_max=3000)"
            )
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError as exc:
            raise ValueError(f"{flag} {item!r}: cannot read the value ({exc})") from None
        if isinstance(value, str) and _looks_like_float(value):
            value = float(value)  # YAML 1.1 reads "1e3" as a string
        node = out
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ValueError(f"{flag} {item!r}: {part} is set both as a value and a group")
            node = child
        node[parts[-1]] = value
    return out


def _looks_like_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return not text.strip().lower().lstrip("+-").isalpha()  # not "inf" / "nan" words


def _scalar_yaml(value: Any) -> str:
    """``value`` as a YAML scalar that reads back as the same value."""
    text = yaml.safe_dump(value, default_flow_style=True, allow_unicode=True)
    return text.removesuffix("\n...\n").strip()


def _field_note(meta: Mapping[str, Any]) -> str:
    """The comment of a field in :func:`dump_config`: doc [symbol; unit; paper; range]."""
    tags = [t for t in (meta.get("symbol"), meta.get("unit"), meta.get("eq")) if t]
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None or hi is not None:
        left = "" if lo is None else f"{lo} {'<' if meta.get('lo_open') else '≤'} "
        right = "" if hi is None else f" ≤ {hi}"
        tags.append(f"{left}x{right}")
    if meta.get("choices"):
        tags.append(" | ".join(meta["choices"]))
    note = meta.get("doc", "")
    return f"{note} [{'; '.join(tags)}]" if tags else note


def dump_config(cfg: Any, *, indent: int = 0) -> str:
    """The whole configuration tree as commented YAML: every field with its value, its doc,
    the paper's symbol, unit, section and admissible range.

    Reading the text back (:func:`uav_env.config.load_config`) gives ``cfg`` again exactly.
    """
    lines: list[str] = []
    pad = "  " * indent
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if dataclasses.is_dataclass(value):
            doc = (type(value).__doc__ or "").strip().splitlines()
            lines.append(f"{pad}{f.name}:" + (f"  # {doc[0]}" if doc else ""))
            lines.append(dump_config(value, indent=indent + 1).rstrip("\n"))
        else:
            lines.append(f"{pad}{f.name}: {_scalar_yaml(value)}  # {_field_note(f.metadata)}")
    return "\n".join(lines) + "\n"


__all__ = [
    "Validated",
    "check_fields",
    "describe",
    "dump_config",
    "override",
    "param",
    "parse_set_items",
]
