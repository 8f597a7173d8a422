"""Configuration files: reading YAML/JSON mappings strictly (duplicate keys are errors),
loading overrides onto :class:`~uav_env.config.groups.Config` and saving a run's resolved
configuration.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import yaml

from uav_env.config.groups import Config
from uav_env.config.schema import dump_config, override


def _check_yaml_duplicate_keys(path: Path, text: str) -> None:
    """Reject duplicate mapping keys, which a YAML load silently collapses (last one wins).

    Runs the (C, when available) composer only: no Python objects are constructed.

    Raises:
        ValueError: ``"<file>:<line>: duplicate key '<key>'"``.
    """
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    root = yaml.compose(text, Loader=loader)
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


def _json_pairs_without_duplicates(path: Path) -> Any:
    """A ``json.loads`` ``object_pairs_hook`` rejecting duplicate keys (JSON keeps the last).

    Raises:
        ValueError: ``"<file>: duplicate key '<key>'"``.
    """

    def pairs(items: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, value in items:
            if key in out:
                raise ValueError(f"{path}: duplicate key {key!r}")
            out[key] = value
        return out

    return pairs


def read_mapping(path: str | Path) -> dict[str, Any]:
    """Read a YAML (``.yaml``/``.yml``) or JSON (``.json``) file holding a mapping.

    Raises:
        ValueError: unreadable file, bad syntax, a duplicate key (plain parsers silently keep
            the last one), unknown extension or not a mapping; the message names the file
            (and the line of a duplicate YAML key).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{path}: cannot read file ({exc.strerror})") from exc
    suffix = path.suffix.lower()
    try:
        if suffix in (".yaml", ".yml"):
            # a safe loader only: the C one when PyYAML has it, else the pure-Python one
            data = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
            _check_yaml_duplicate_keys(path, text)
        elif suffix == ".json":
            data = json.loads(text, object_pairs_hook=_json_pairs_without_duplicates(path))
        else:
            raise ValueError(f"{path}: unknown extension {suffix!r} (use .yaml, .yml or .json)")
    except (yaml.YAMLError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: cannot parse: {exc}") from exc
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


__all__ = ["load_config", "read_mapping", "save_config", "to_dict"]
