"""Scene files: the YAML/JSON format, its validator, the writer and the shipped scenes.

A scene file is a mapping (YAML or JSON, same structure)::

    name: paper_urban
    bounds: {min: [0, 0, 0], max: [150, 60, 20]}
    start: [2, 30, 5]
    goal: [145, 30, 5]
    formation:
      positions: [[2, 30, 5], [2, 32, 5], [2, 28, 5]]
      offsets: [[0, 0, 0], [-2, 2, 0], [-2, -2, 0]]
    static:
      - {type: box, center: [20, 30, 10], size: [8, 8, 20], yaw: 0.3}
      - {type: cylinder, center: [40, 20, 3], radius: 0.4, height: 6}
      - {type: mesh, path: meshes/block.obj, scale: [1, 1, 1], position: [60, 10, 0]}
    dynamic:
      - {type: cylinder, center: [82.8, 65, 10], radius: 3, height: 20, velocity: [0, -0.325, 0]}

The complete reference (every field, unit, default and error message) is
``docs/scene-format.md``. :func:`scene_from_dict` is the validator: anything it accepts is a
well-formed :class:`~uav_env.scenario.scene.Scene` whose start, goal and formation positions
are inside the map bounds and clear of every obstacle at t = 0. Every error is a
``ValueError`` whose message starts with the file, then the section, obstacle index and field,
e.g. ``scenes/x.yaml: static[3].size: all entries must be > 0, got [2, -1, 4]``.

Files are parsed with ``yaml.safe_load`` / ``json.loads`` only (no object construction).
All coordinates are metres in the world frame (x east, y north, z up); angles are radians.
"""

from __future__ import annotations

import difflib
import json
import math
import numbers
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import numpy.typing as npt
import yaml

from uav_env.config import Validated, param, read_mapping
from uav_env.scenario.scene import (
    Box,
    Cylinder,
    DynamicObstacle,
    DynamicShape,
    Formation,
    Mesh,
    MotionKind,
    Scene,
    StaticShape,
    Vec3,
)
from uav_env.sim.geometry import (
    box_signed_distance,
    cylinder_signed_distance,
    mesh_signed_distance,
    read_obj_vertices_faces,
)

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

FORMAT_VERSION = 1
"""The scene-file format version this module reads and writes (optional ``version`` key)."""

DATA_DIR = Path(__file__).resolve().parent / "data"
"""Directory of the shipped scenes (``<name>.yaml``)."""

SCENE_SUFFIXES = (".yaml", ".yml", ".json")

_TOP_REQUIRED = ("bounds", "start", "goal", "formation")
_TOP_OPTIONAL = ("version", "name", "static", "dynamic")
_SHAPE_FIELDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # type: (required fields besides ``type``, optional fields)
    "box": (("center", "size"), ("yaw",)),
    "cylinder": (("center", "radius", "height"), ()),
    "mesh": (("path",), ("scale", "position")),
}
_DYNAMIC_TYPES = ("box", "cylinder")
_MOTIONS: tuple[MotionKind, ...] = ("linear", "bounce", "waypoints")
_MOTION_FIELDS = ("velocity", "motion", "waypoints")
_SEQUENCES = (list, tuple, np.ndarray)  # accepted as vectors (files give lists)
_SHOW_DEPTH = 3  # nesting shown in error messages (YAML aliases can make data cyclic)


@dataclass(frozen=True)
class SceneChecks(Validated):
    """Thresholds of the placement checks of :func:`scene_from_dict`."""

    min_clearance: float = param(
        1e-6,
        doc="start, goal and every formation position must be farther than this from every "
        "obstacle surface at t = 0; the default rejects points inside or touching an obstacle "
        "(up to round-off). Raise it to δ_safe to demand a collision-free start",
        unit="m",
        lo=0.0,
    )


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------


_TOUCH = SceneChecks().min_clearance  # distances up to this are "touching" in messages


def load_scene(path: str | os.PathLike[str], *, checks: SceneChecks | None = None) -> Scene:
    """Read and validate a scene file (YAML by ``.yaml``/``.yml``, JSON by ``.json``).

    Mesh paths in the file are relative to the file's directory. The scene's ``name``
    defaults to the file stem and its ``source`` is the file's absolute path.

    Args:
        path: the scene file.
        checks: placement-check thresholds (default :class:`SceneChecks`).

    Returns:
        The validated scene.

    Raises:
        ValueError: the file is missing or unreadable, has bad syntax, a duplicate key, a top
            level that is not a mapping, or fails validation; the message names the file,
            then the section, index and field.
    """
    path = Path(path)
    data = read_mapping(path)
    return _build_scene(
        data,
        label=str(path),
        source=Path(os.path.abspath(path)),
        base_dir=Path(os.path.abspath(path.parent)),
        checks=checks or SceneChecks(),
    )


def scene_from_dict(
    data: Mapping[str, Any],
    *,
    source: Path | None = None,
    base_dir: Path | None = None,
    checks: SceneChecks | None = None,
) -> Scene:
    """Validate a scene mapping (the parsed content of a scene file) and build the Scene.

    Args:
        data: the mapping, with the structure of ``docs/scene-format.md``.
        source: the file it came from; names the file in errors, gives the default ``name``
            (its stem) and the default ``base_dir`` (its directory).
        base_dir: directory that relative mesh paths are resolved against (default: the
            directory of ``source``, else the current directory).
        checks: placement-check thresholds (default :class:`SceneChecks`).

    Returns:
        The validated scene (vectors as tuples of floats, mesh paths absolute).

    Raises:
        ValueError: ``"<file>: <section>[<index>].<field>: <what is wrong>"``.
    """
    if base_dir is None:
        base_dir = source.parent if source is not None else Path.cwd()
    return _build_scene(
        data,
        label=str(source) if source is not None else "scene",
        source=source,
        base_dir=Path(os.path.abspath(base_dir)),
        checks=checks or SceneChecks(),
    )


def validate_scene(scene: Scene, *, checks: SceneChecks | None = None) -> Scene:
    """Run the checks of :func:`scene_from_dict` on a Scene built in code.

    Useful for generated scenes. Returns an equal scene (types normalised to floats).

    Raises:
        ValueError: as :func:`scene_from_dict`, naming ``scene.source`` or ``scene <name>``.
    """
    label = str(scene.source) if scene.source is not None else f"scene {scene.name!r}"
    return _build_scene(
        scene_to_dict(scene),
        label=label,
        source=scene.source,
        base_dir=Path.cwd(),
        checks=checks or SceneChecks(),
    )


def list_scenes() -> list[str]:
    """Names of the shipped scenes (the ``.yaml`` files in :data:`DATA_DIR`), sorted."""
    if not DATA_DIR.is_dir():
        return []
    return sorted(p.stem for p in DATA_DIR.glob("*.yaml") if p.is_file())


def get_scene(name_or_path: str | os.PathLike[str], *, checks: SceneChecks | None = None) -> Scene:
    """A shipped scene by name (``"paper_urban"``) or any scene file by path.

    A :class:`~pathlib.Path`, or a string with a directory separator or a ``.yaml``,
    ``.yml`` or ``.json`` suffix, is a path; any other string is a shipped scene's name.

    Raises:
        ValueError: unknown name (the message lists the shipped scenes) or any error of
            :func:`load_scene`.
    """
    text = os.fspath(name_or_path)
    is_path = (
        not isinstance(name_or_path, str)
        or "/" in text
        or os.sep in text
        or Path(text).suffix.lower() in SCENE_SUFFIXES
    )
    if is_path:
        return load_scene(text, checks=checks)
    names = list_scenes()
    if text not in names:
        close = difflib.get_close_matches(text, names, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        shipped = ", ".join(names) if names else "none"
        raise ValueError(f"unknown scene {text!r}{hint}; shipped scenes: {shipped}")
    return load_scene(DATA_DIR / f"{text}.yaml", checks=checks)


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


class _Context:
    """Where errors point: the file label and the directory of relative mesh paths."""

    def __init__(self, label: str, base_dir: Path) -> None:
        self.label = label
        self.base_dir = base_dir
        self.meshes: dict[Path, tuple[FloatArray, IntArray]] = {}

    def fail(self, where: str, message: str) -> NoReturn:
        raise ValueError(
            f"{self.label}: {where}: {message}" if where else f"{self.label}: {message}"
        )


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _show(value: Any, limit: int = 80, depth: int = 0) -> str:
    """A short YAML-like rendering of a value for error messages."""
    if value is None:
        text = "null"
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        text = str(int(value))
    elif isinstance(value, np.ndarray):
        text = _show(value.tolist(), limit, depth)
    elif isinstance(value, (list, tuple)) and depth >= _SHOW_DEPTH:
        text = "[...]"
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(_show(v, limit, depth + 1) for v in value) + "]"
    elif isinstance(value, Mapping) and depth >= _SHOW_DEPTH:
        text = "{...}"
    elif isinstance(value, Mapping):
        items = (f"{k}: {_show(v, limit, depth + 1)}" for k, v in value.items())
        text = "{" + ", ".join(items) + "}"
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _type_name(value: Any) -> str:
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


def _check_keys(
    ctx: _Context,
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
            f"expected a mapping with fields {', '.join(allowed)}, got {_type_name(raw)} "
            f"{_show(raw)}",
        )
    for key in raw:
        if not isinstance(key, str):
            ctx.fail(where, f"field names must be strings, got {_show(key)}")
        if key not in allowed:
            if hints and key in hints:
                ctx.fail(_join(where, key), hints[key])
            close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            ctx.fail(
                _join(where, key), f"unknown field{hint}; allowed fields: {', '.join(allowed)}"
            )
    for key in required:
        if key not in raw:
            ctx.fail(_join(where, key), "missing required field")
    return raw


def _number(ctx: _Context, raw: Any, where: str) -> float:
    """A finite float from a YAML/JSON (or numpy) number; booleans and strings are refused."""
    if isinstance(raw, bool) or not isinstance(raw, numbers.Real):
        message = f"expected a number, got {_type_name(raw)} {_show(raw)}"
        if isinstance(raw, str) and _looks_numeric(raw):
            message += (
                " (write numbers without quotes; YAML needs a decimal point in exponents: "
                "1.0e3, not 1e3)"
            )
        ctx.fail(where, message)
    try:
        value = float(raw)
    except OverflowError:
        value = math.inf
    if not math.isfinite(value):
        ctx.fail(where, f"expected a finite number, got {_show(raw)}")
    return value


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _positive(ctx: _Context, raw: Any, where: str) -> float:
    value = _number(ctx, raw, where)
    if value <= 0.0:
        ctx.fail(where, f"must be > 0, got {_show(raw)}")
    return value


def _vec3(ctx: _Context, raw: Any, where: str) -> Vec3:
    """A (3,) vector [x, y, z] of finite floats."""
    if not isinstance(raw, _SEQUENCES):
        ctx.fail(
            where, f"expected a list of 3 numbers [x, y, z], got {_type_name(raw)} {_show(raw)}"
        )
    if len(raw) != 3:
        ctx.fail(where, f"expected 3 numbers [x, y, z], got {len(raw)}: {_show(raw)}")
    x, y, z = (_number(ctx, v, f"{where}[{i}]") for i, v in enumerate(raw))
    return (x, y, z)


def _positive_vec3(ctx: _Context, raw: Any, where: str) -> Vec3:
    vec = _vec3(ctx, raw, where)
    if min(vec) <= 0.0:
        ctx.fail(where, f"all entries must be > 0, got {_show(raw)}")
    return vec


def _vec3_list(ctx: _Context, raw: Any, where: str) -> tuple[Vec3, ...]:
    """A (K, 3) list of vectors."""
    if not isinstance(raw, _SEQUENCES):
        ctx.fail(where, f"expected a list of [x, y, z] vectors, got {_type_name(raw)} {_show(raw)}")
    return tuple(_vec3(ctx, v, f"{where}[{i}]") for i, v in enumerate(raw))


def _build_scene(
    data: Mapping[str, Any],
    *,
    label: str,
    source: Path | None,
    base_dir: Path,
    checks: SceneChecks,
) -> Scene:
    ctx = _Context(label, base_dir)
    if not isinstance(data, Mapping):
        ctx.fail("", f"top level must be a mapping, got {_type_name(data)}")
    _check_keys(ctx, data, "", _TOP_REQUIRED, _TOP_OPTIONAL)

    if "version" in data:
        version = data["version"]
        if isinstance(version, bool) or version != FORMAT_VERSION:
            ctx.fail(
                "version",
                f"unsupported scene format version {_show(version)} "
                f"(this release reads version {FORMAT_VERSION})",
            )

    if "name" in data:
        name = data["name"]
        if not isinstance(name, str) or not name.strip():
            ctx.fail("name", f"expected a non-empty string, got {_type_name(name)} {_show(name)}")
    else:
        name = source.stem if source is not None else "unnamed"

    bounds = _check_keys(ctx, data["bounds"], "bounds", ("min", "max"), ())
    lo = _vec3(ctx, bounds["min"], "bounds.min")
    hi = _vec3(ctx, bounds["max"], "bounds.max")
    for axis, a, b in zip("xyz", lo, hi, strict=True):
        if b <= a:
            ctx.fail(
                "bounds",
                f"max must exceed min on every axis, got min {_show(lo)}, max {_show(hi)} "
                f"(axis {axis})",
            )

    start = _inside_bounds(ctx, _vec3(ctx, data["start"], "start"), "start", lo, hi)
    goal = _inside_bounds(ctx, _vec3(ctx, data["goal"], "goal"), "goal", lo, hi)
    formation = _formation(ctx, data["formation"], lo, hi)

    static_raw = _obstacle_list(ctx, data.get("static", []), "static")
    static = tuple(_static_shape(ctx, raw, f"static[{i}]") for i, raw in enumerate(static_raw))
    dynamic_raw = _obstacle_list(ctx, data.get("dynamic", []), "dynamic")
    dynamic = tuple(
        _dynamic_obstacle(ctx, raw, f"dynamic[{i}]", lo, hi) for i, raw in enumerate(dynamic_raw)
    )

    points = [("start", start), ("goal", goal)]
    points += [(f"formation.positions[{i}]", p) for i, p in enumerate(formation.positions)]
    _check_clearance(ctx, points, static, dynamic, checks.min_clearance)

    return Scene(
        name=name,
        bounds_min=lo,
        bounds_max=hi,
        start=start,
        goal=goal,
        formation=formation,
        static=static,
        dynamic=dynamic,
        source=source,
    )


def _inside_bounds(
    ctx: _Context, point: Vec3, where: str, lo: Vec3, hi: Vec3, why: str = ""
) -> Vec3:
    """``point``, if inside the closed map box [lo, hi]."""
    for axis, a, p, b in zip("xyz", lo, point, hi, strict=True):
        if not a <= p <= b:
            ctx.fail(
                where,
                f"{_show(point)} is outside the bounds {_show(lo)} – {_show(hi)} "
                f"({axis} = {_show(p)} not in [{_show(a)}, {_show(b)}]){why}",
            )
    return point


def _formation(ctx: _Context, raw: Any, lo: Vec3, hi: Vec3) -> Formation:
    section = _check_keys(ctx, raw, "formation", ("positions", "offsets"), ())
    positions = _vec3_list(ctx, section["positions"], "formation.positions")
    offsets = _vec3_list(ctx, section["offsets"], "formation.offsets")
    if not positions:
        ctx.fail("formation.positions", "needs at least 1 UAV, got 0")
    if len(offsets) != len(positions):
        ctx.fail(
            "formation.offsets",
            f"has {len(offsets)} entries but formation.positions has {len(positions)} "
            "(one offset per UAV)",
        )
    if offsets[0] != (0.0, 0.0, 0.0):
        ctx.fail(
            "formation.offsets[0]",
            f"the lead UAV U1's offset must be [0, 0, 0], got {_show(offsets[0])}",
        )
    for i, p in enumerate(positions):
        _inside_bounds(ctx, p, f"formation.positions[{i}]", lo, hi)
    for key, vectors in (("positions", positions), ("offsets", offsets)):
        first: dict[Vec3, int] = {}
        for i, v in enumerate(vectors):
            if v in first:
                ctx.fail(
                    f"formation.{key}[{i}]",
                    f"{_show(v)} coincides with formation.{key}[{first[v]}] "
                    "(two UAVs at one point)",
                )
            first[v] = i
    return Formation(positions=positions, offsets=offsets)


def _obstacle_list(ctx: _Context, raw: Any, where: str) -> Sequence[Any]:
    if raw is None:  # ``static:`` with nothing under it
        return []
    if not isinstance(raw, (list, tuple)):
        ctx.fail(where, f"expected a list of obstacles, got {_type_name(raw)} {_show(raw)}")
    return raw


def _shape_type(ctx: _Context, raw: Any, where: str, allowed: Sequence[str]) -> str:
    if not isinstance(raw, Mapping):
        ctx.fail(
            where, f"expected a mapping with a 'type' field, got {_type_name(raw)} {_show(raw)}"
        )
    if "type" not in raw:
        ctx.fail(f"{where}.type", f"missing required field (one of {', '.join(allowed)})")
    kind = raw["type"]
    if not isinstance(kind, str) or kind not in allowed:
        if kind == "mesh" and "mesh" not in allowed:
            ctx.fail(f"{where}.type", "a mesh cannot move; dynamic obstacles are box or cylinder")
        close = (
            difflib.get_close_matches(kind.lower(), allowed, n=1) if isinstance(kind, str) else []
        )
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        ctx.fail(
            f"{where}.type",
            f"unknown obstacle type {_show(kind)}{hint}; one of {', '.join(allowed)}",
        )
    return kind


def _shape(
    ctx: _Context,
    raw: Mapping[str, Any],
    where: str,
    kind: str,
    extra_required: Sequence[str],
    extra_optional: Sequence[str],
    hints: Mapping[str, str] | None,
) -> StaticShape:
    required, optional = _SHAPE_FIELDS[kind]
    _check_keys(
        ctx, raw, where, ("type", *required, *extra_required), (*optional, *extra_optional), hints
    )
    if kind == "mesh":
        return _mesh(ctx, raw, where)
    center = _vec3(ctx, raw["center"], f"{where}.center")
    if kind == "box":
        size = _positive_vec3(ctx, raw["size"], f"{where}.size")
        yaw = _number(ctx, raw["yaw"], f"{where}.yaw") if "yaw" in raw else 0.0
        return Box(center=center, size=size, yaw=yaw)
    return Cylinder(
        center=center,
        radius=_positive(ctx, raw["radius"], f"{where}.radius"),
        height=_positive(ctx, raw["height"], f"{where}.height"),
    )


def _mesh(ctx: _Context, raw: Mapping[str, Any], where: str) -> Mesh:
    text = raw["path"]
    if not isinstance(text, str) or not text.strip():
        ctx.fail(
            f"{where}.path", f"expected a file path string, got {_type_name(text)} {_show(text)}"
        )
    rel = Path(text)
    if rel.suffix.lower() != ".obj":
        ctx.fail(f"{where}.path", f"only Wavefront .obj meshes are supported, got {text!r}")
    path = Path(os.path.abspath(rel if rel.is_absolute() else ctx.base_dir / rel))
    scale = (
        _positive_vec3(ctx, raw["scale"], f"{where}.scale") if "scale" in raw else (1.0, 1.0, 1.0)
    )
    position = (
        _vec3(ctx, raw["position"], f"{where}.position") if "position" in raw else (0.0, 0.0, 0.0)
    )
    if path not in ctx.meshes:
        try:
            ctx.meshes[path] = read_obj_vertices_faces(str(path))
        except ValueError as exc:
            ctx.fail(f"{where}.path", f"cannot use mesh {text!r}: {exc}")
    return Mesh(path=path, scale=scale, position=position)


def _static_shape(ctx: _Context, raw: Any, where: str) -> StaticShape:
    kind = _shape_type(ctx, raw, where, tuple(_SHAPE_FIELDS))
    move = "static obstacles do not move; put this obstacle under 'dynamic'"
    return _shape(ctx, raw, where, kind, (), (), dict.fromkeys(_MOTION_FIELDS, move))


def _dynamic_obstacle(ctx: _Context, raw: Any, where: str, lo: Vec3, hi: Vec3) -> DynamicObstacle:
    kind = _shape_type(ctx, raw, where, _DYNAMIC_TYPES)
    shape = _shape(ctx, raw, where, kind, ("velocity",), ("motion", "waypoints"), None)
    assert isinstance(shape, (Box, Cylinder))
    velocity = _vec3(ctx, raw["velocity"], f"{where}.velocity")
    motion_raw = raw.get("motion", "linear")
    if motion_raw not in _MOTIONS:
        ctx.fail(
            f"{where}.motion", f"unknown motion {_show(motion_raw)}; one of {', '.join(_MOTIONS)}"
        )
    motion: MotionKind = motion_raw
    waypoints: tuple[Vec3, ...] = ()
    if motion == "waypoints":
        if "waypoints" not in raw:
            ctx.fail(f"{where}.waypoints", "missing required field (motion is 'waypoints')")
        waypoints = _vec3_list(ctx, raw["waypoints"], f"{where}.waypoints")
        if len(waypoints) < 2:
            ctx.fail(f"{where}.waypoints", f"needs at least 2 waypoints, got {len(waypoints)}")
        loop = np.array([shape.center, *waypoints, shape.center])
        if not np.any(np.diff(loop, axis=0)):
            ctx.fail(
                f"{where}.waypoints",
                "every waypoint equals the centre: the loop centre → waypoints → centre has "
                "zero length",
            )
        if not any(velocity):
            ctx.fail(
                f"{where}.velocity",
                "is [0, 0, 0], but motion 'waypoints' moves at the speed ‖velocity‖",
            )
    elif "waypoints" in raw:
        ctx.fail(f"{where}.waypoints", f"only used with motion 'waypoints' (motion is {motion!r})")
    if motion == "bounce":
        why = "; a 'bounce' obstacle must start with its centre inside the bounds"
        _inside_bounds(ctx, shape.center, f"{where}.center", lo, hi, why)
    dyn_shape: DynamicShape = shape
    return DynamicObstacle(shape=dyn_shape, velocity=velocity, motion=motion, waypoints=waypoints)


# --------------------------------------------------------------------------------------------
# Placement checks
# --------------------------------------------------------------------------------------------


def _check_clearance(
    ctx: _Context,
    points: Sequence[tuple[str, Vec3]],
    static: Sequence[StaticShape],
    dynamic: Sequence[DynamicObstacle],
    min_clearance: float,
) -> None:
    """Every point must be farther than ``min_clearance`` from every obstacle at t = 0."""
    xyz = np.array([p for _, p in points], dtype=np.float64)
    shapes: list[tuple[str, StaticShape]] = [(f"static[{i}]", s) for i, s in enumerate(static)]
    shapes += [(f"dynamic[{i}]", d.shape) for i, d in enumerate(dynamic)]
    for obstacle, shape in shapes:
        distance = _signed_distance(ctx, xyz, shape, min_clearance)
        bad = np.flatnonzero(distance <= min_clearance)
        if bad.size == 0:
            continue
        label, point = points[int(bad[0])]
        d = float(distance[bad[0]])
        what = f"{obstacle} ({shape.kind}{' at t = 0' if obstacle.startswith('dyn') else ''})"
        if d < 0.0:
            ctx.fail(label, f"{_show(point)} is inside {what}: signed distance {d:.3g} m")
        if d <= _TOUCH:
            ctx.fail(label, f"{_show(point)} touches {what}: distance {abs(d):.3g} m")
        ctx.fail(
            label,
            f"{_show(point)} is {d:.3g} m from {what}, closer than min_clearance = "
            f"{min_clearance:g} m",
        )


def _signed_distance(
    ctx: _Context, points: FloatArray, shape: StaticShape, min_clearance: float
) -> FloatArray:
    """(M,) signed distance from (M, 3) points to ``shape``, m (negative inside).

    For meshes, points farther than ``min_clearance`` from the mesh's bounding box get a
    lower bound of their distance (the bounding-box distance) instead of the exact value.
    """
    if isinstance(shape, Box):
        return box_signed_distance(points, shape.center, shape.size, shape.yaw)
    if isinstance(shape, Cylinder):
        return cylinder_signed_distance(points, shape.center, shape.radius, shape.height)
    vertices, faces = ctx.meshes[shape.path]
    world = vertices * np.asarray(shape.scale) + np.asarray(shape.position)
    lo, hi = world.min(axis=0), world.max(axis=0)
    out = np.linalg.norm(np.maximum(np.maximum(lo - points, points - hi), 0.0), axis=1)
    near = out <= min_clearance
    if near.any():
        triangles = world[faces]
        out[near] = mesh_signed_distance(points[near], triangles)
    return out


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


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
    return {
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


def save_scene(scene: Scene, path: str | os.PathLike[str]) -> Path:
    """Write ``scene`` to a YAML (``.yaml``/``.yml``) or JSON (``.json``) file.

    Mesh paths are written relative to the file's directory when possible, so a scene
    folder can be moved as a whole. ``load_scene(save_scene(s, p)) == s``.

    Returns:
        The path written.

    Raises:
        ValueError: unknown extension.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SCENE_SUFFIXES:
        raise ValueError(f"{path}: unknown extension {suffix!r} (use .yaml, .yml or .json)")
    path.parent.mkdir(parents=True, exist_ok=True)
    data = scene_to_dict(scene, base_dir=Path(os.path.abspath(path.parent)))
    if suffix == ".json":
        text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    else:
        text = yaml.dump(
            _flow_style(data), Dumper=_SceneDumper, sort_keys=False, width=100, allow_unicode=True
        )
    path.write_text(text, encoding="utf-8")
    return path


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


__all__ = [
    "DATA_DIR",
    "FORMAT_VERSION",
    "SCENE_SUFFIXES",
    "SceneChecks",
    "get_scene",
    "list_scenes",
    "load_scene",
    "save_scene",
    "scene_from_dict",
    "scene_to_dict",
    "validate_scene",
]
