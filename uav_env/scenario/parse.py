"""Scene parsing: the validator that turns a scene mapping into a :class:`Scene`.

:func:`scene_from_dict` (and :func:`build_scene`, which every reader shares) checks a mapping
with the structure of ``docs/scene-format.md``: anything it accepts is a well-formed
:class:`~uav_env.scenario.scene.Scene` whose start, goal and formation positions are inside the
map bounds and clear of every obstacle at t = 0. Every error is a ``ValueError`` whose message
starts with the file, then the section, obstacle index and field, e.g.
``scenes/x.yaml: static[3].size: all entries must be > 0, got [2, -1, 4]``.

Reading files is :func:`uav_env.scenario.io.load_scene`; writing is :mod:`uav_env.scenario.write`.
All coordinates are metres in the world frame (x east, y north, z up); angles are radians.
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from uav_env.config import Validated, param
from uav_env.scenario.fields import (
    Context,
    check_keys,
    number,
    positive,
    positive_vec3,
    show,
    type_name,
    vec3,
    vec3_list,
)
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

_TOP_REQUIRED = ("bounds", "start", "goal", "formation")
_TOP_OPTIONAL = ("version", "name", "static", "dynamic", "metadata")
_SHAPE_FIELDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # type: (required fields besides ``type``, optional fields)
    "box": (("center", "size"), ("yaw",)),
    "cylinder": (("center", "radius", "height"), ()),
    "mesh": (("path",), ("scale", "position")),
}
_DYNAMIC_TYPES = ("box", "cylinder")
_MOTIONS: tuple[MotionKind, ...] = ("linear", "bounce", "waypoints")
_MOTION_FIELDS = ("velocity", "motion", "waypoints")


@dataclass(frozen=True)
class SceneChecks(Validated):
    """Options of the checks of :func:`scene_from_dict`: placement threshold, mesh paths."""

    min_clearance: float = param(
        1e-6,
        doc="start, goal and every formation position must be farther than this from every "
        "obstacle surface at t = 0; the default rejects points inside or touching an obstacle "
        "(up to round-off). Raise it to δ_safe to demand a collision-free start",
        unit="m",
        lo=0.0,
    )
    confine_meshes: bool = param(
        False,
        doc="strict mode for scenes from elsewhere: every mesh file must lie inside the scene "
        "file's folder (or a subfolder) once '..' and symbolic links are resolved; by default "
        "a mesh path may point anywhere ('..', absolute paths)",
    )


_TOUCH = SceneChecks().min_clearance  # distances up to this are "touching" in messages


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
    return build_scene(
        data,
        label=str(source) if source is not None else "scene",
        source=source,
        base_dir=Path(os.path.abspath(base_dir)),
        checks=checks or SceneChecks(),
    )


def build_scene(
    data: Mapping[str, Any],
    *,
    label: str,
    source: Path | None,
    base_dir: Path,
    checks: SceneChecks,
    meshes: Mapping[Path, tuple[FloatArray, IntArray]] | None = None,
) -> Scene:
    """Validate a scene mapping and build the Scene: the one validator every reader shares.

    Args:
        data: the mapping, with the structure of ``docs/scene-format.md``.
        label: what error messages start with (the file as the user named it).
        source: the file the scene came from (``Scene.source``; its stem is the default name).
        base_dir: absolute directory that relative mesh paths are resolved against.
        checks: placement-check thresholds.
        meshes: meshes already read (:func:`~uav_env.sim.geometry.read_obj_vertices_faces`),
            by absolute path; the other mesh files are read here.

    Returns:
        The validated scene.

    Raises:
        ValueError: ``"<label>: <section>[<index>].<field>: <what is wrong>"``.
    """
    ctx = _Context(label, base_dir, confine_meshes=checks.confine_meshes)
    ctx.meshes.update(meshes or {})
    if not isinstance(data, Mapping):
        ctx.fail("", f"top level must be a mapping, got {type_name(data)}")
    check_keys(ctx, data, "", _TOP_REQUIRED, _TOP_OPTIONAL)

    if "version" in data:
        version = data["version"]
        if isinstance(version, bool) or version != FORMAT_VERSION:
            ctx.fail(
                "version",
                f"unsupported scene format version {show(version)} "
                f"(this release reads version {FORMAT_VERSION})",
            )

    if "name" in data:
        name = data["name"]
        if not isinstance(name, str) or not name.strip():
            ctx.fail("name", f"expected a non-empty string, got {type_name(name)} {show(name)}")
    else:
        name = source.stem if source is not None else "unnamed"

    bounds = check_keys(ctx, data["bounds"], "bounds", ("min", "max"), ())
    lo = vec3(ctx, bounds["min"], "bounds.min")
    hi = vec3(ctx, bounds["max"], "bounds.max")
    for axis, a, b in zip("xyz", lo, hi, strict=True):
        if b <= a:
            ctx.fail(
                "bounds",
                f"max must exceed min on every axis, got min {show(lo)}, max {show(hi)} "
                f"(axis {axis})",
            )

    start = _inside_bounds(ctx, vec3(ctx, data["start"], "start"), "start", lo, hi)
    goal = _inside_bounds(ctx, vec3(ctx, data["goal"], "goal"), "goal", lo, hi)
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
    metadata = _metadata(ctx, data.get("metadata", {}))

    return Scene(
        name=name,
        bounds_min=lo,
        bounds_max=hi,
        start=start,
        goal=goal,
        formation=formation,
        static=static,
        dynamic=dynamic,
        metadata=metadata,
        source=source,
    )


def _metadata(ctx: Context, raw: Any) -> tuple[tuple[str, str | float | int | bool], ...]:
    """``metadata``: a mapping of string keys to plain scalars, as sorted pairs."""
    if not isinstance(raw, Mapping):
        ctx.fail("metadata", f"expected a mapping of names to values, got {type_name(raw)}")
    out = []
    for key, value in raw.items():
        if not isinstance(key, str) or not key:
            ctx.fail("metadata", f"keys must be non-empty strings, got {show(key)}")
        ok = isinstance(value, (str, bool, int)) or (
            isinstance(value, float) and np.isfinite(value)
        )
        if not ok:
            ctx.fail(
                f"metadata.{key}",
                f"expected a string, a finite number or a boolean, got {type_name(value)}",
            )
        out.append((key, value))
    return tuple(sorted(out))


class _Context(Context):
    """A :class:`Context` with the folder of relative mesh paths, its rule, the meshes read."""

    def __init__(self, label: str, base_dir: Path, *, confine_meshes: bool) -> None:
        super().__init__(label)
        self.base_dir = base_dir
        self.confine_meshes = confine_meshes
        self.meshes: dict[Path, tuple[FloatArray, IntArray]] = {}


def _inside_bounds(
    ctx: _Context, point: Vec3, where: str, lo: Vec3, hi: Vec3, why: str = ""
) -> Vec3:
    """``point``, if inside the closed map box [lo, hi]."""
    for axis, a, p, b in zip("xyz", lo, point, hi, strict=True):
        if not a <= p <= b:
            ctx.fail(
                where,
                f"{show(point)} is outside the bounds {show(lo)} – {show(hi)} "
                f"({axis} = {show(p)} not in [{show(a)}, {show(b)}]){why}",
            )
    return point


def _formation(ctx: _Context, raw: Any, lo: Vec3, hi: Vec3) -> Formation:
    section = check_keys(ctx, raw, "formation", ("positions", "offsets"), ())
    positions = vec3_list(ctx, section["positions"], "formation.positions")
    offsets = vec3_list(ctx, section["offsets"], "formation.offsets")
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
            f"the lead UAV U1's offset must be [0, 0, 0], got {show(offsets[0])}",
        )
    for i, p in enumerate(positions):
        _inside_bounds(ctx, p, f"formation.positions[{i}]", lo, hi)
    for key, vectors in (("positions", positions), ("offsets", offsets)):
        first: dict[Vec3, int] = {}
        for i, v in enumerate(vectors):
            if v in first:
                ctx.fail(
                    f"formation.{key}[{i}]",
                    f"{show(v)} coincides with formation.{key}[{first[v]}] (two UAVs at one point)",
                )
            first[v] = i
    return Formation(positions=positions, offsets=offsets)


def _obstacle_list(ctx: _Context, raw: Any, where: str) -> Sequence[Any]:
    if raw is None:  # ``static:`` with nothing under it
        return []
    if not isinstance(raw, (list, tuple)):
        ctx.fail(where, f"expected a list of obstacles, got {type_name(raw)} {show(raw)}")
    return raw


def _shape_type(ctx: _Context, raw: Any, where: str, allowed: Sequence[str]) -> str:
    if not isinstance(raw, Mapping):
        ctx.fail(where, f"expected a mapping with a 'type' field, got {type_name(raw)} {show(raw)}")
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
            f"unknown obstacle type {show(kind)}{hint}; one of {', '.join(allowed)}",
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
    check_keys(
        ctx, raw, where, ("type", *required, *extra_required), (*optional, *extra_optional), hints
    )
    if kind == "mesh":
        return _mesh(ctx, raw, where)
    center = vec3(ctx, raw["center"], f"{where}.center")
    if kind == "box":
        size = positive_vec3(ctx, raw["size"], f"{where}.size")
        yaw = number(ctx, raw["yaw"], f"{where}.yaw") if "yaw" in raw else 0.0
        return Box(center=center, size=size, yaw=yaw)
    return Cylinder(
        center=center,
        radius=positive(ctx, raw["radius"], f"{where}.radius"),
        height=positive(ctx, raw["height"], f"{where}.height"),
    )


def _mesh(ctx: _Context, raw: Mapping[str, Any], where: str) -> Mesh:
    text = raw["path"]
    if not isinstance(text, str) or not text.strip():
        ctx.fail(
            f"{where}.path", f"expected a file path string, got {type_name(text)} {show(text)}"
        )
    rel = Path(text)
    if rel.suffix.lower() != ".obj":
        ctx.fail(f"{where}.path", f"only Wavefront .obj meshes are supported, got {text!r}")
    path = Path(os.path.abspath(rel if rel.is_absolute() else ctx.base_dir / rel))
    if ctx.confine_meshes and not _inside_folder(path, ctx.base_dir):
        ctx.fail(
            f"{where}.path",
            f"mesh {text!r} is outside the scene's folder {ctx.base_dir} "
            "(SceneChecks.confine_meshes)",
        )
    scale = (
        positive_vec3(ctx, raw["scale"], f"{where}.scale") if "scale" in raw else (1.0, 1.0, 1.0)
    )
    position = (
        vec3(ctx, raw["position"], f"{where}.position") if "position" in raw else (0.0, 0.0, 0.0)
    )
    if path not in ctx.meshes:
        try:
            ctx.meshes[path] = read_obj_vertices_faces(str(path))
        except ValueError as exc:
            ctx.fail(f"{where}.path", f"cannot use mesh {text!r}: {exc}")
    vertices = ctx.meshes[path][0]
    with np.errstate(over="ignore"):
        placed = vertices * np.asarray(scale) + np.asarray(position)
    if not np.all(np.isfinite(placed)):
        ctx.fail(where, "scale and position put mesh vertices beyond the floating-point range")
    return Mesh(path=path, scale=scale, position=position)


def _inside_folder(path: Path, folder: Path) -> bool:
    """Whether ``path`` lies in ``folder`` or below, with '..' and symbolic links resolved."""
    real, root = os.path.realpath(path), os.path.realpath(folder)
    try:
        return os.path.commonpath([real, root]) == root
    except ValueError:  # another drive on Windows
        return False


def _static_shape(ctx: _Context, raw: Any, where: str) -> StaticShape:
    kind = _shape_type(ctx, raw, where, tuple(_SHAPE_FIELDS))
    move = "static obstacles do not move; put this obstacle under 'dynamic'"
    return _shape(ctx, raw, where, kind, (), (), dict.fromkeys(_MOTION_FIELDS, move))


def _dynamic_obstacle(ctx: _Context, raw: Any, where: str, lo: Vec3, hi: Vec3) -> DynamicObstacle:
    kind = _shape_type(ctx, raw, where, _DYNAMIC_TYPES)
    shape = _shape(ctx, raw, where, kind, ("velocity",), ("motion", "waypoints"), None)
    assert isinstance(shape, (Box, Cylinder))
    velocity = vec3(ctx, raw["velocity"], f"{where}.velocity")
    motion_raw = raw.get("motion", "linear")
    if motion_raw not in _MOTIONS:
        ctx.fail(
            f"{where}.motion", f"unknown motion {show(motion_raw)}; one of {', '.join(_MOTIONS)}"
        )
    motion: MotionKind = motion_raw
    waypoints: tuple[Vec3, ...] = ()
    if motion == "waypoints":
        if "waypoints" not in raw:
            ctx.fail(f"{where}.waypoints", "missing required field (motion is 'waypoints')")
        waypoints = vec3_list(ctx, raw["waypoints"], f"{where}.waypoints")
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
            ctx.fail(label, f"{show(point)} is inside {what}: signed distance {d:.3g} m")
        if d <= _TOUCH:
            ctx.fail(label, f"{show(point)} touches {what}: distance {abs(d):.3g} m")
        ctx.fail(
            label,
            f"{show(point)} is {d:.3g} m from {what}, closer than min_clearance = "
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


__all__ = ["FORMAT_VERSION", "SceneChecks", "build_scene", "scene_from_dict"]
