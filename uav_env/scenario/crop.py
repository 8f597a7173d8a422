"""Crop a city to a map box, and choose a start and a goal the free space connects.

* :func:`crop_shapes` / :func:`crop` — keep the obstacles that meet a box and clip them to
  it. An axis-aligned box (yaw a multiple of π/2) is clipped exactly and stays a box. A
  yawed box or a cylinder wholly inside the box across the sides stays what it is, clipped
  in height; one that crosses a side becomes the prism over its footprint clipped to the
  box (:func:`shape_footprint`: the rotated rectangle, or for a cylinder the regular
  polygon of :data:`CYLINDER_SIDES` sides circumscribed about its circle, so the clipped
  obstacle never leaves out a point of the real one), cut by shapely and written as a mesh
  by :func:`uav_env.scenario.footprints.footprint_obstacles`, as building footprints are
  (:func:`uav_env.scenario.footprints.clip_footprints`). A mesh that meets the box is kept
  whole.
* :func:`choose_endpoints` — two points far apart at a flight altitude that the free space
  provably joins (a chain of occupancy cells whose every point keeps the margin, see
  :func:`uav_env.scenario.reachability.reachability`), with a V formation behind the start.

All coordinates are metres in the world frame (x east, y north, z up).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy import ndimage
from shapely.geometry import Polygon

from uav_env.scenario.footprints import Footprint, clip_footprints, footprint_obstacles
from uav_env.scenario.occupancy import clearance_field, shape_aabb
from uav_env.scenario.random_city import v_formation
from uav_env.scenario.reachability import cell_tiling
from uav_env.scenario.scene import Box, Cylinder, Formation, Mesh, Scene, StaticShape, Vec3

FloatArray = npt.NDArray[np.float64]

#: cells of the grid :func:`choose_endpoints` searches (about; memory and time bound)
ENDPOINT_CELLS = 1_000_000
#: sides of the regular polygon that stands for a cylinder's circle when the cylinder is cut
#: across the sides of a map box: circumscribed (its edges touch the circle), so it holds the
#: whole disc; its area exceeds the disc's by N·tan(π/N)/π − 1, 0.32 % for 32 sides
CYLINDER_SIDES = 32


def _bounds(bounds_min: npt.ArrayLike, bounds_max: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    lo = np.asarray(bounds_min, dtype=np.float64)
    hi = np.asarray(bounds_max, dtype=np.float64)
    if (
        lo.shape != (3,)
        or hi.shape != (3,)
        or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)))
    ):
        raise ValueError(
            f"bounds: expected two corners of 3 finite numbers, got {lo.tolist()}, {hi.tolist()}"
        )
    if np.any(hi <= lo):
        raise ValueError(
            f"bounds: max must exceed min on every axis, got {lo.tolist()}, {hi.tolist()}"
        )
    return lo, hi


def _vec(a: npt.ArrayLike) -> Vec3:
    v = np.asarray(a, dtype=np.float64) + 0.0
    return (float(v[0]), float(v[1]), float(v[2]))


def _axis_aligned(yaw: float) -> bool:
    quarter = yaw / (0.5 * math.pi)
    return abs(quarter - round(quarter)) < 1e-9


def shape_footprint(shape: Box | Cylinder, *, sides: int = CYLINDER_SIDES) -> Footprint:
    """The prism a box or a cylinder is: its outline seen from above (a box's rotated
    rectangle; a cylinder's circle as the regular polygon of ``sides`` sides circumscribed
    about it, a vertex at angle 0) from its base to its top, m.

    Raises:
        ValueError: fewer than 3 sides.
    """
    if sides < 3:
        raise ValueError(f"sides: must be ≥ 3, got {sides}")
    cx, cy, cz = shape.center
    if isinstance(shape, Box):
        hx, hy, half = 0.5 * shape.size[0], 0.5 * shape.size[1], 0.5 * shape.size[2]
        c, s = math.cos(shape.yaw), math.sin(shape.yaw)
        local = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
        ring = [(cx + c * u - s * v, cy + s * u + c * v) for u, v in local]
        kind = "box"
    else:
        half = 0.5 * shape.height
        reach = shape.radius / math.cos(math.pi / sides)  # the vertices of the circumscribed
        angles = 2.0 * math.pi * np.arange(sides) / sides
        ring = [(cx + reach * math.cos(a), cy + reach * math.sin(a)) for a in angles]
        kind = "cylinder"
    return Footprint(Polygon(ring), cz - half, cz + half, kind, "shape")


def crop_shapes(
    shapes: Sequence[StaticShape],
    bounds_min: npt.ArrayLike,
    bounds_max: npt.ArrayLike,
    *,
    mesh_dir: str | os.PathLike[str] | None = None,
    prefix: str = "cropped",
) -> list[StaticShape]:
    """The static obstacles that meet the box ``[bounds_min, bounds_max]``, clipped to it.

    A shape that only touches the box (no volume inside) is dropped. See the module
    docstring for how each kind is clipped: a yawed box or a cylinder that crosses a side
    of the box becomes a prism mesh ``mesh_dir/<prefix>_<k>.obj`` (``k`` counts those
    meshes from 0).

    Args:
        shapes: the obstacles.
        bounds_min: (3,) lower corner, m.
        bounds_max: (3,) upper corner, m.
        mesh_dir: folder of the meshes of the obstacles cut across the sides (made when one
            is needed).
        prefix: file-name prefix of those meshes.

    Returns:
        The kept (clipped) obstacles, in the given order.

    Raises:
        ValueError: corners that are not finite or not ordered; an unreadable mesh; a yawed
            box or a cylinder crossing a side without ``mesh_dir`` (nothing is written).
    """
    lo, hi = _bounds(bounds_min, bounds_max)
    out: list[StaticShape | int] = []  # an int: the index of a cut footprint
    cut: list[Footprint] = []
    for i, shape in enumerate(shapes):
        box = shape_aabb(shape)
        a, b = np.maximum(box[0], lo), np.minimum(box[1], hi)
        if np.any(b - a <= 1e-9):
            continue
        if isinstance(shape, Mesh):
            out.append(shape)
        elif isinstance(shape, Box) and _axis_aligned(shape.yaw):
            out.append(Box(center=_vec(0.5 * (a + b)), size=_vec(b - a)))
        elif np.all(box[0, :2] >= lo[:2]) and np.all(box[1, :2] <= hi[:2]):
            # a yawed box or a cylinder inside across the sides: exact in height
            z0, z1 = a[2], b[2]
            centre = (shape.center[0], shape.center[1], float(0.5 * (z0 + z1)))
            if isinstance(shape, Box):
                size = (shape.size[0], shape.size[1], float(z1 - z0))
                out.append(Box(center=centre, size=size, yaw=shape.yaw))
            else:
                out.append(Cylinder(center=centre, radius=shape.radius, height=float(z1 - z0)))
        else:  # crosses a side: the prism over its clipped footprint
            if mesh_dir is None:
                kind = "yawed box" if isinstance(shape, Box) else "cylinder"
                raise ValueError(
                    f"crop: obstacle {i} (a {kind} at {list(shape.center)}) crosses a side of "
                    f"the box {lo.tolist()}..{hi.tolist()}; its clipped part is a prism mesh: "
                    "give mesh_dir, the folder to write it to"
                )
            parts = clip_footprints([shape_footprint(shape)], lo, hi)
            for part in parts:  # one (the footprint is convex), or none for a sliver
                out.append(len(cut))
                cut.append(part)
    made = footprint_obstacles(cut, mesh_dir, prefix=prefix) if mesh_dir is not None else []
    return [made[x] if isinstance(x, int) else x for x in out]


def crop(
    scene: Scene,
    bounds_min: Sequence[float],
    bounds_max: Sequence[float],
    *,
    start: Sequence[float] | None = None,
    goal: Sequence[float] | None = None,
    formation: Formation | None = None,
    mesh_dir: str | os.PathLike[str] | None = None,
) -> Scene:
    """The scene cut to a new map box: its static obstacles cropped (:func:`crop_shapes`),
    its dynamic obstacles kept, its metadata kept.

    Args:
        scene: the scene.
        bounds_min: (3,) lower corner of the new map box, m.
        bounds_max: (3,) upper corner, m.
        start: (3,) new leader start, m (default the scene's).
        goal: (3,) new goal, m (default the scene's).
        formation: the formation (default: the scene's when the start is kept, else its
            offsets placed at the new start).
        mesh_dir: folder of the prism meshes of the yawed boxes and cylinders cut across the
            sides (:func:`crop_shapes`).

    Returns:
        The cropped scene, not yet validated (:func:`~uav_env.scenario.io.validate_scene`
        or :func:`~uav_env.scenario.io.save_scene` checks it).

    Raises:
        ValueError: bad corners, a start or goal outside the new box (named, with the
            remedy), or an obstacle that needs a mesh without ``mesh_dir``.
    """
    lo, hi = _bounds(bounds_min, bounds_max)
    new_start = _vec(start if start is not None else scene.start)
    new_goal = _vec(goal if goal is not None else scene.goal)
    for label, p, given in (("start", new_start, start), ("goal", new_goal, goal)):
        if np.any(np.asarray(p) < lo) or np.any(np.asarray(p) > hi):
            hint = "" if given is not None else f" (give a new {label}, or choose_endpoints)"
            raise ValueError(
                f"crop: {label} {list(p)} is outside the box {lo.tolist()}..{hi.tolist()}{hint}"
            )
    if formation is None:
        formation = scene.formation
        if new_start != scene.start:
            offsets = np.asarray(formation.offsets)
            positions = tuple(_vec(np.asarray(new_start) + o) for o in offsets)
            formation = Formation(positions=positions, offsets=formation.offsets)
    return dataclasses.replace(
        scene,
        bounds_min=_vec(lo),
        bounds_max=_vec(hi),
        start=new_start,
        goal=new_goal,
        formation=formation,
        static=tuple(crop_shapes(scene.static, lo, hi, mesh_dir=mesh_dir)),
        source=None,
    )


def choose_endpoints(
    shapes: Sequence[StaticShape],
    bounds_min: npt.ArrayLike,
    bounds_max: npt.ArrayLike,
    margin: float,
    *,
    altitude: float | None = None,
    num_uavs: int = 5,
    spacing: float = 2.0,
    cells: int = ENDPOINT_CELLS,
) -> tuple[Vec3, Vec3, Formation]:
    """A start and a goal far apart that the free space joins, and a V formation.

    On a grid of about ``cells`` cells tiling the box (edge ``h``, half-diagonal ``r``) a
    cell is *clear* when its centre keeps ``margin + r`` from every obstacle, so each of its
    points keeps ``margin``; clear face-neighbours joined by their centres make a path that
    keeps the margin. In the layer of cells nearest ``altitude``, the start is a clear cell
    that keeps in addition the formation's radius (so every UAV of the V behind it keeps the
    margin) and the goal a clear cell of the same 6-connected clear region; of the largest
    regions, the pair farthest apart (two sweeps: the farthest candidate from the region's
    centre, then the farthest from that) is returned. Deterministic.

    Args:
        shapes: the static obstacles.
        bounds_min: (3,) lower map corner, m.
        bounds_max: (3,) upper map corner, m.
        margin: clearance to keep, m (the planners' δ_safe).
        altitude: flight height above ``bounds_min[2]``, m (default: 5 m, or half the map
            height when that is lower).
        num_uavs: UAVs of the V formation (:func:`~uav_env.scenario.random_city.v_formation`).
        spacing: the V's spacing, m.
        cells: about how many cells the grid has.

    Returns:
        ``(start, goal, formation)``, m; the formation's U1 is at the start.

    Raises:
        ValueError: bad arguments, or no clear cell at that altitude (the message says what
            to change).
    """
    lo, hi = _bounds(bounds_min, bounds_max)
    if not (math.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin: must be a finite number ≥ 0, got {margin!r}")
    if cells < 8:
        raise ValueError(f"cells: must be ≥ 8, got {cells}")
    height = float(hi[2] - lo[2])
    alt = altitude if altitude is not None else min(5.0, 0.5 * height)
    if not (math.isfinite(alt) and 0.0 <= alt <= height):
        raise ValueError(f"altitude: must be within the map's height 0..{height:g} m, got {alt!r}")
    formation0 = v_formation((0.0, 0.0, 0.0), num_uavs, spacing)
    radius = float(np.linalg.norm(np.asarray(formation0.offsets), axis=1).max()) + 1e-3
    probe = Scene(
        name="endpoints",
        bounds_min=_vec(lo),
        bounds_max=_vec(hi),
        start=_vec(lo),
        goal=_vec(hi),
        formation=formation0,
        static=tuple(shapes),
    )
    h = (float(np.prod(hi - lo)) / cells) ** (1.0 / 3.0)
    origin, step, n = cell_tiling(probe, h)
    r = 0.5 * float(np.linalg.norm(step)) + 1e-3
    c = clearance_field(list(shapes), origin, n, step, margin + r + radius)
    clear = c >= margin + r
    labels, count = ndimage.label(clear, structure=ndimage.generate_binary_structure(3, 1))
    k = int(np.clip(round((alt - 0.5 * step[2]) / step[2]), 0, n[2] - 1))
    layer = labels[:, :, k]
    roomy = (c[:, :, k] >= margin + r + radius) & (layer > 0)
    # the formation must fit inside the map too (its bounds are no obstacle)
    centres = [origin[ax] + step[ax] * np.arange(n[ax]) for ax in (0, 1)]
    inside = [(v - lo[ax] >= radius) & (hi[ax] - v >= radius) for ax, v in enumerate(centres)]
    roomy &= inside[0][:, None] & inside[1][None, :]
    if not roomy.any():
        raise ValueError(
            f"choose_endpoints: no free place at altitude {alt:g} m keeps {margin:g} m plus the "
            f"{num_uavs}-UAV formation's {radius:.1f} m from the obstacles (grid {step.max():.2f} "
            "m); try another --altitude, fewer UAVs or a smaller spacing"
        )
    sizes = np.bincount(layer[roomy], minlength=count + 1)
    best: tuple[float, FloatArray, FloatArray] | None = None
    for region in np.argsort(sizes)[::-1][:5]:
        if sizes[region] == 0:
            break
        starts = np.argwhere(roomy & (layer == region))
        goals = np.argwhere(layer == region)
        s_pts = origin[:2] + step[:2] * starts
        g_pts = origin[:2] + step[:2] * goals
        a = s_pts[np.argmax(np.linalg.norm(s_pts - s_pts.mean(axis=0), axis=1))]
        b = g_pts[np.argmax(np.linalg.norm(g_pts - a, axis=1))]
        a = s_pts[np.argmax(np.linalg.norm(s_pts - b, axis=1))]
        d = float(np.linalg.norm(a - b))
        if best is None or d > best[0]:
            best = (d, a, b)
    assert best is not None
    z = float(origin[2] + step[2] * k)
    start = _vec(np.round([best[1][0], best[1][1], z], 3))
    goal = _vec(np.round([best[2][0], best[2][1], z], 3))
    return start, goal, v_formation_towards(start, goal, num_uavs, spacing)


def v_formation_towards(start: Vec3, goal: Vec3, num_uavs: int, spacing: float) -> Formation:
    """:func:`~uav_env.scenario.random_city.v_formation` with U1 at ``start``, turned so that
    the V flies towards ``goal`` (about the vertical).

    Raises:
        ValueError: ``num_uavs < 1`` or a spacing that is not > 0.
    """
    base = v_formation((0.0, 0.0, 0.0), num_uavs, spacing)
    heading = math.atan2(goal[1] - start[1], goal[0] - start[0])
    c, s = math.cos(heading), math.sin(heading)
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    offsets = tuple(_vec(np.round(turn @ np.asarray(o), 6)) for o in base.offsets)
    positions = tuple(_vec(np.asarray(start) + np.asarray(o)) for o in offsets)
    return Formation(positions=positions, offsets=offsets)


__all__ = [
    "CYLINDER_SIDES",
    "ENDPOINT_CELLS",
    "choose_endpoints",
    "crop",
    "crop_shapes",
    "shape_footprint",
    "v_formation_towards",
]
