"""Scene data types: the map, the mission and the obstacles, as plain frozen data.

A :class:`Scene` is what a scene file (YAML or JSON, see :mod:`uav_env.scenario.io`) holds
after validation. It knows nothing of PyBullet: :class:`uav_env.sim.world.World` builds collision
bodies from it. All coordinates are metres in the world frame (x east, y north, z up).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
import numpy.typing as npt

Vec3 = tuple[float, float, float]
FloatArray = npt.NDArray[np.float64]

MotionKind = Literal["linear", "bounce", "waypoints"]
MetaValue = str | float | int | bool


@dataclass(frozen=True)
class Box:
    """A box (building, wall slab), rotated by ``yaw`` about the vertical axis.

    Attributes:
        center: (3,) centre of the box, m.
        size: (3,) full edge lengths along the box's own x, y, z axes, m (> 0).
        yaw: rotation about +z, rad.
    """

    center: Vec3
    size: Vec3
    yaw: float = 0.0
    kind: Literal["box"] = "box"

    @property
    def half_extents(self) -> FloatArray:
        """(3,) half edge lengths, m."""
        return 0.5 * np.asarray(self.size, dtype=np.float64)


@dataclass(frozen=True)
class Cylinder:
    """A vertical cylinder (tree trunk, tower, pole).

    Attributes:
        center: (3,) centre of the cylinder (half-way up), m.
        radius: radius, m (> 0).
        height: full height along +z, m (> 0).
    """

    center: Vec3
    radius: float
    height: float
    kind: Literal["cylinder"] = "cylinder"


@dataclass(frozen=True)
class Mesh:
    """A static triangle mesh read from a Wavefront ``.obj`` file (may be concave).

    Attributes:
        path: absolute path to the ``.obj`` file.
        scale: (3,) scale applied to the mesh's vertex coordinates.
        position: (3,) translation of the mesh origin in the world, m.
    """

    path: Path
    scale: Vec3 = (1.0, 1.0, 1.0)
    position: Vec3 = (0.0, 0.0, 0.0)
    kind: Literal["mesh"] = "mesh"


StaticShape = Box | Cylinder | Mesh
DynamicShape = Box | Cylinder


@dataclass(frozen=True)
class DynamicObstacle:
    """An obstacle moved kinematically (it is never pushed by anything).

    Attributes:
        shape: its geometry at time 0 (``center`` is the position at t = 0).
        velocity: (3,) constant velocity, m/s (``linear`` and ``bounce``).
        motion: ``linear`` (straight on forever), ``bounce`` (velocity component reflected when
            the shape's centre would leave the map bounds) or ``waypoints`` (loop through
            ``waypoints`` at the speed ``‖velocity‖``).
        waypoints: (K, 3) loop of centre positions for ``waypoints`` motion, m.
    """

    shape: DynamicShape
    velocity: Vec3
    motion: MotionKind = "linear"
    waypoints: tuple[Vec3, ...] = ()

    def state_at(
        self, t: float, bounds_min: npt.ArrayLike, bounds_max: npt.ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """Centre and velocity at time ``t``.

        ``linear``: ``c0 + v t``. ``bounce``: each coordinate of the centre reflects at the map
        bounds (a triangle wave), the velocity component flips sign there. ``waypoints``: the
        centre runs round the closed loop ``center → waypoints[0] → … → waypoints[-1] →
        center`` at the speed ``‖velocity‖``.

        Args:
            t: time, s.
            bounds_min: (3,) lower map corner, m.
            bounds_max: (3,) upper map corner, m.

        Returns:
            ((3,) centre, m; (3,) velocity, m/s).
        """
        c0 = np.asarray(self.shape.center, dtype=np.float64)
        v = np.asarray(self.velocity, dtype=np.float64)
        if self.motion == "linear":
            return c0 + v * t, v.copy()
        if self.motion == "bounce":
            lo = np.asarray(bounds_min, dtype=np.float64)
            span = np.asarray(bounds_max, dtype=np.float64) - lo
            u = np.mod(c0 - lo + v * t, 2.0 * span)
            back = u > span
            pos = lo + np.where(back, 2.0 * span - u, u)
            return pos, np.where(back, -v, v)
        loop = np.vstack([c0[None, :], np.asarray(self.waypoints, dtype=np.float64), c0[None, :]])
        seg = np.diff(loop, axis=0)
        seg_len = np.linalg.norm(seg, axis=1)
        total = float(seg_len.sum())
        speed = float(np.linalg.norm(v))
        if total == 0.0 or speed == 0.0:
            return c0.copy(), np.zeros(3)
        s = (speed * t) % total
        k = int(np.searchsorted(np.cumsum(seg_len), s, side="right"))
        k = min(k, len(seg_len) - 1)
        s0 = float(np.sum(seg_len[:k]))
        direction = seg[k] / seg_len[k] if seg_len[k] > 0 else np.zeros(3)
        return loop[k] + direction * (s - s0), direction * speed


@dataclass(frozen=True)
class Formation:
    """The follower UAVs at the start and their desired offsets.

    Attributes:
        positions: (N, 3) initial positions of U1..UN, m. U1 is the lead UAV.
        offsets: (N, 3) desired offsets relative to the lead UAV U1 (U1's is 0), m.
    """

    positions: tuple[Vec3, ...]
    offsets: tuple[Vec3, ...]

    @property
    def num_uavs(self) -> int:
        """Number of follower UAVs N."""
        return len(self.positions)


@dataclass(frozen=True)
class Scene:
    """A complete scene: bounds, mission, formation and obstacles.

    Attributes:
        name: a short identifier (file stem for loaded scenes).
        bounds_min: (3,) lower corner of the map box, m.
        bounds_max: (3,) upper corner of the map box, m.
        start: (3,) leader start, m.
        goal: (3,) leader goal, m.
        formation: the follower UAVs.
        static: static obstacles.
        dynamic: kinematically moving obstacles.
        metadata: ``(key, value)`` pairs of plain scalars about where the scene came from
            (an importer's origin ``origin_lat`` / ``origin_lon`` in degrees, its source
            file, …), sorted by key; :attr:`meta` gives them as a dict.
        source: the file the scene was read from, if any (used in error messages).
    """

    name: str
    bounds_min: Vec3
    bounds_max: Vec3
    start: Vec3
    goal: Vec3
    formation: Formation
    static: tuple[StaticShape, ...] = ()
    dynamic: tuple[DynamicObstacle, ...] = ()
    metadata: tuple[tuple[str, MetaValue], ...] = ()
    source: Path | None = field(default=None, compare=False)

    @property
    def meta(self) -> dict[str, MetaValue]:
        """:attr:`metadata` as a dict."""
        return dict(self.metadata)

    @property
    def extent(self) -> FloatArray:
        """(3,) size of the map box, m."""
        return np.asarray(self.bounds_max, dtype=np.float64) - np.asarray(
            self.bounds_min, dtype=np.float64
        )

    def counts(self) -> dict[str, int]:
        """Obstacle counts by kind, static and dynamic (``dynamic_cylinder`` etc.)."""
        out: dict[str, int] = {}
        for s in self.static:
            out[s.kind] = out.get(s.kind, 0) + 1
        for d in self.dynamic:
            key = f"dynamic_{d.shape.kind}"
            out[key] = out.get(key, 0) + 1
        return out
