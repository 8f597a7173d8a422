"""Scene writing: a :class:`Scene` as a plain mapping and as YAML or JSON text.

:func:`scene_to_dict` is the inverse of :func:`uav_env.scenario.parse.scene_from_dict`;
:func:`scene_text` renders it the way hand-written files look (vectors and obstacles on one
line each). Saving to a file is :func:`uav_env.scenario.io.save_scene`.
"""

from __future__ import annotations

import json
import numbers
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from uav_env.scenario.parse import FORMAT_VERSION
from uav_env.scenario.scene import Box, Cylinder, DynamicObstacle, Scene, StaticShape


def scene_to_dict(scene: Scene, *, base_dir: Path | None = None) -> dict[str, Any]:
    """The scene as a plain mapping in the file format (inverse of :func:`scene_from_dict`).

    Optional fields at their defaults (``yaw: 0``, ``motion: linear``, mesh ``scale`` and
    ``position``) are left out. Floats are kept exactly.

    Args:
        scene: the scene.
        base_dir: if given, mesh paths are written relative to it where possible (as
            :func:`save_scene` does with the file's directory); else absolute.

    Returns:
        A mapping of lists, floats and strings (YAML/JSON serialisable).
    """
    out: dict[str, Any] = {
        "version": FORMAT_VERSION,
        "name": scene.name,
        "bounds": {"min": _list(scene.bounds_min), "max": _list(scene.bounds_max)},
        "start": _list(scene.start),
        "goal": _list(scene.goal),
        "formation": {
            "positions": [_list(p) for p in scene.formation.positions],
            "offsets": [_list(d) for d in scene.formation.offsets],
        },
        "static": [_shape_to_dict(s, base_dir) for s in scene.static],
        "dynamic": [_dynamic_to_dict(d) for d in scene.dynamic],
    }
    if scene.metadata:
        out["metadata"] = dict(scene.metadata)
    return out


def scene_text(scene: Scene, *, as_json: bool, base_dir: Path | None = None) -> str:
    """The scene file's text: JSON (indented) or YAML (vectors and obstacles in flow style).

    Args:
        scene: the scene.
        as_json: JSON if true, else YAML.
        base_dir: as for :func:`scene_to_dict`.

    Raises:
        ValueError: a non-finite number (JSON only).
    """
    data = scene_to_dict(scene, base_dir=base_dir)
    if as_json:
        return json.dumps(data, indent=2, allow_nan=False) + "\n"
    return str(
        yaml.dump(
            _flow_style(data), Dumper=_SceneDumper, sort_keys=False, width=100, allow_unicode=True
        )
    )


def _list(v: Sequence[float]) -> list[Any]:
    """Real numbers (numpy scalars too) as floats; anything else is left for the validator."""
    return [_scalar(x) for x in v]


def _scalar(x: Any) -> Any:
    return float(x) if isinstance(x, numbers.Real) and not isinstance(x, bool) else x


def _shape_to_dict(shape: StaticShape, base_dir: Path | None) -> dict[str, Any]:
    if isinstance(shape, Box):
        out: dict[str, Any] = {"type": "box", "center": _list(shape.center)}
        out["size"] = _list(shape.size)
        if shape.yaw != 0.0:
            out["yaw"] = _scalar(shape.yaw)
        return out
    if isinstance(shape, Cylinder):
        return {
            "type": "cylinder",
            "center": _list(shape.center),
            "radius": _scalar(shape.radius),
            "height": _scalar(shape.height),
        }
    out = {"type": "mesh", "path": _mesh_path_text(shape.path, base_dir)}
    if tuple(shape.scale) != (1.0, 1.0, 1.0):
        out["scale"] = _list(shape.scale)
    if tuple(shape.position) != (0.0, 0.0, 0.0):
        out["position"] = _list(shape.position)
    return out


def _mesh_path_text(path: Path, base_dir: Path | None) -> str:
    absolute = Path(os.path.abspath(path))
    if base_dir is not None:
        try:
            return Path(os.path.relpath(absolute, base_dir)).as_posix()
        except ValueError:  # another drive on Windows
            pass
    return absolute.as_posix()


def _dynamic_to_dict(obstacle: DynamicObstacle) -> dict[str, Any]:
    out = _shape_to_dict(obstacle.shape, None)
    out["velocity"] = _list(obstacle.velocity)
    if obstacle.motion != "linear":
        out["motion"] = obstacle.motion
    if obstacle.waypoints:
        out["waypoints"] = [_list(w) for w in obstacle.waypoints]
    return out


class _FlowList(list[Any]):
    """A list written inline: ``[1.0, 2.0, 3.0]``."""


class _FlowDict(dict[str, Any]):
    """A mapping written inline: ``{type: box, center: [...], size: [...]}``."""


class _SceneDumper(yaml.SafeDumper):
    """Safe dumper writing vectors and obstacles in flow style, like hand-written files."""


_SceneDumper.add_representer(
    _FlowList, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True)
)
_SceneDumper.add_representer(
    _FlowDict, lambda d, v: d.represent_mapping("tag:yaml.org,2002:map", v, flow_style=True)
)


def _flow_style(data: Any, depth: int = 0) -> Any:
    """Mark vectors (lists of numbers) and obstacles (mappings inside lists) as flow style."""
    if isinstance(data, Mapping):
        items = {k: _flow_style(v, depth + 1) for k, v in data.items()}
        return _FlowDict(items) if "type" in data else items
    if isinstance(data, list):
        if all(isinstance(x, (int, float)) for x in data) and data:
            return _FlowList(data)
        return [_flow_style(x, depth + 1) for x in data]
    return data


__all__ = ["scene_text", "scene_to_dict"]
