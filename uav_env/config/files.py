"""Configuration files: reading YAML/JSON mappings strictly (duplicate keys are errors),
loading overrides onto :class:`~uav_env.config.groups.Config` and saving a run's resolved
configuration.

:func:`read_mapping` is the one reader of YAML/JSON input (run files and scene files alike):
every way a file can be bad — missing, not a regular file (a FIFO would block), not UTF-8,
bad syntax, a duplicate key, nesting too deep, an integer too long to convert — is a
``ValueError`` that starts with the file. :func:`read_bytes` is its file access, shared with
the mesh reader.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import stat
import sys
from pathlib import Path
from typing import Any

import yaml

from uav_env.config.groups import Config
from uav_env.config.schema import dump_config, override

_BaseLoader: type[yaml.SafeLoader] = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

_FILE_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def read_bytes(path: str | os.PathLike[str], what: str = "file") -> bytes:
    """The bytes of a regular file, refusing anything else before reading from it.

    Opening is non-blocking, so a FIFO (or a device) named like a data file is refused at
    once instead of waiting for a writer forever.

    Args:
        path: the file.
        what: what the file is, for messages (``"file"``, ``"mesh"``).

    Raises:
        ValueError: ``"<path>: cannot read <what> (<reason>)"`` or
            ``"<path>: cannot read <what>: not a regular file (a FIFO)"``.
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise ValueError(f"{path}: cannot read {what} ({exc.strerror})") from exc
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            kind = next((name for test, name in _FILE_KINDS if test(mode)), "a special file")
            raise ValueError(f"{path}: cannot read {what}: not a regular file ({kind})")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            return fh.read()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read {what} ({exc.strerror})") from exc
    finally:
        os.close(fd)


def _decode_utf8(path: Path, data: bytes) -> str:
    """``data`` as UTF-8 text.

    Raises:
        ValueError: ``"<file>:<line>: not UTF-8 text (byte 0x.. at column <c>); ..."``; the
            column counts bytes.
    """
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line_start = data.rfind(b"\n", 0, exc.start) + 1
        line = data.count(b"\n", 0, exc.start) + 1
        raise ValueError(
            f"{path}:{line}: not UTF-8 text (byte 0x{data[exc.start]:02x} at column "
            f"{exc.start - line_start + 1}); save the file as UTF-8"
        ) from None


class _IntTooLongError(ValueError):
    """An integer literal longer than Python converts (``sys.get_int_max_str_digits``)."""

    def __init__(self, digits: int) -> None:
        super().__init__(
            f"an integer of {digits} digits (at most {sys.get_int_max_str_digits()} are read)"
        )


def _int(text: str) -> int:
    """A JSON integer literal as an int (:class:`_IntTooLongError` past Python's digit limit)."""
    digits = len(text.lstrip("-"))
    if digits > sys.get_int_max_str_digits() > 0:
        raise _IntTooLongError(digits)
    return int(text)


class _Loader(_BaseLoader):  # type: ignore[valid-type, misc]
    """The safe loader (C when available), reading exponents as users write them.

    YAML 1.1 (PyYAML) makes ``1e3`` and ``1.0e3`` strings: its floats need a point and a
    signed exponent (``1.0e+3``). Here any decimal with an exponent is a float, as in YAML 1.2
    and JSON; an integer too long to convert is an error with its line.
    """

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        """An int, or a ``ConstructorError`` with the line (an ``!!int`` tag, too many digits)."""
        try:
            return int(super().construct_yaml_int(node))
        except ValueError as exc:
            digits = sum(c.isdigit() for c in str(node.value))
            too_long = digits > sys.get_int_max_str_digits() > 0
            message = str(_IntTooLongError(digits)) if too_long else str(exc)
            raise yaml.constructor.ConstructorError(None, None, message, node.start_mark) from None


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)
_Loader.add_constructor("tag:yaml.org,2002:int", _Loader.construct_yaml_int)


def _check_yaml_duplicate_keys(path: Path, text: str) -> None:
    """Reject duplicate mapping keys, which a YAML load silently collapses (last one wins).

    Runs the (C, when available) composer only: no Python objects are constructed.

    Raises:
        ValueError: ``"<file>:<line>: duplicate key '<key>'"``.
    """
    root = yaml.compose(text, Loader=_Loader)
    stack: list[yaml.Node] = [root] if root is not None else []
    visited: set[int] = set()  # aliases make the node graph a DAG, or even cyclic
    while stack:
        node = stack.pop()
        if id(node) in visited:
            continue
        visited.add(id(node))
        if isinstance(node, yaml.MappingNode):
            seen: set[str] = set()
            for key, value in node.value:
                if isinstance(key, yaml.ScalarNode):
                    if key.value in seen:
                        line = key.start_mark.line + 1
                        raise ValueError(f"{path}:{line}: duplicate key {key.value!r}")
                    seen.add(key.value)
                stack.extend((key, value))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend(node.value)


class _DuplicateKeyError(ValueError):
    """A duplicate JSON key; its message already names the file."""


def _json_pairs_without_duplicates(path: Path) -> Any:
    """A ``json.loads`` ``object_pairs_hook`` rejecting duplicate keys (JSON keeps the last).

    Raises:
        ValueError: ``"<file>: duplicate key '<key>'"``.
    """

    def pairs(items: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, value in items:
            if key in out:
                raise _DuplicateKeyError(f"{path}: duplicate key {key!r}")
            out[key] = value
        return out

    return pairs


def read_mapping(path: str | Path) -> dict[str, Any]:
    """Read a YAML (``.yaml``/``.yml``) or JSON (``.json``) file holding a mapping.

    YAML numbers with an exponent are floats however they are written (``1e3``, ``1.0e3``,
    ``1.0e+3``); a quoted one stays a string.

    Raises:
        ValueError: unreadable or not a regular file, not UTF-8, bad syntax, a duplicate key
            (plain parsers silently keep the last one), nesting too deep, an integer too
            long to convert, unknown extension or not a mapping; the message starts with the
            file (and its line where known).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".yaml", ".yml", ".json"):
        raise ValueError(f"{path}: unknown extension {suffix!r} (use .yaml, .yml or .json)")
    text = _decode_utf8(path, read_bytes(path))
    try:
        if suffix == ".json":
            data = json.loads(
                text, object_pairs_hook=_json_pairs_without_duplicates(path), parse_int=_int
            )
        else:
            data = yaml.load(text, Loader=_Loader)
    except _DuplicateKeyError:
        raise
    except RecursionError:
        raise ValueError(
            f"{path}: cannot parse: nested too deeply (deeper than Python's recursion limit)"
        ) from None
    except (yaml.YAMLError, ValueError) as exc:  # ValueError: e.g. '!!float x', '!!timestamp'
        raise ValueError(f"{path}: cannot parse: {exc}") from exc
    if suffix != ".json":
        _check_yaml_duplicate_keys(path, text)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: top level must be a mapping, got {type(data).__name__}")
    return data


def load_config(path: str | Path | None = None, base: Config | None = None) -> Config:
    """Load overrides from a YAML/JSON file on top of ``base`` (default: the paper's values).

    Raises:
        ValueError: naming the file and the offending key.
    """
    cfg = base if base is not None else Config()
    if path is None:
        return cfg
    return override(cfg, read_mapping(path), where=f"{path}: ")


def to_dict(obj: Any) -> dict[str, Any]:
    """The configuration as a plain nested mapping (YAML/JSON serialisable)."""
    return dataclasses.asdict(obj)


def save_config(cfg: Any, path: str | Path) -> Path:
    """Write the resolved configuration to ``path``: JSON by a ``.json`` extension, else the
    commented YAML of :func:`~uav_env.config.schema.dump_config` (every field with its doc,
    unit and paper reference). Loading the file back gives ``cfg`` exactly."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".json":
        path.write_text(json.dumps(to_dict(cfg), indent=2) + "\n", encoding="utf-8")
    else:
        path.write_text(dump_config(cfg), encoding="utf-8")
    return path


__all__ = ["load_config", "read_bytes", "read_mapping", "save_config", "to_dict"]
