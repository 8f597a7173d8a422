"""The collision world: one PyBullet ``DIRECT`` client holding the scene's obstacles.

:class:`World` builds one static body per obstacle (never compound shapes: PyBullet's
``getClosestPoints`` answers wrong distances on ``createCollisionShapeArray`` compounds), moves
the dynamic obstacles kinematically, and answers geometric queries in world coordinates:

* :meth:`World.closest_obstacles` / :meth:`World.nearby_obstacles` — closest obstacle points
  to a batch of query points within a radius (the controller's sensing, the planner's
  ``d_obs``);
* :meth:`World.segments_free` — whether segments keep a clearance margin (the planner's edge
  check), exact up to the capsule-length quantum;
* :meth:`World.ray_cast` — batched ray casts (``rayTestBatch``) for lidar-like sensing;
* :meth:`World.clearance`, :meth:`World.contains`, :meth:`World.is_free`.

A numpy broadphase over the obstacles' axis-aligned bounding boxes picks the few candidate
obstacles of each query; PyBullet then computes the exact distances. Every ``p.*`` call passes
``physicsClientId``. The client is connected lazily and dropped on pickling, so copies made by
vectorised RL wrappers get independent clients; :meth:`close` is idempotent.
"""

from __future__ import annotations

import contextlib
import enum
import math
import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from uav_env.config import WorldConfig
from uav_env.scenario.io import validate_scene
from uav_env.scenario.scene import Box, Cylinder, Mesh, Scene
from uav_env.sim.geometry import (
    Primitive,
    box_aabb,
    box_primitive,
    certificate_distances,
    cylinder_aabb,
    cylinder_primitive,
    primitive_signed_distance,
    primitives_signed_distance,
    read_obj_vertices_faces,
    winding_number,
)
from uav_env.sim.native import LazyPyBullet
from uav_env.sim.shapes import ObstacleHits, ShapeTable, merge_hits

p: Any = LazyPyBullet()  # imported at the first use: a quiet command line is set by then

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: distances this far (m) from the margin are decided by the analytic certificates of
#: :meth:`World._sweep_hits` without PyBullet; Bullet's closest points are good to < 2 mm
#: (tests/test_world.py), so both always agree.
_CERTIFICATE_TOL = 5e-3
#: :meth:`World._sweep_hits` results: a hit certified at the sweep's end point ``b``, any
#: other hit (0 = no hit).
_HIT_AT_END = 1
_HIT = 2


class SegmentStatus(enum.IntEnum):
    """What :meth:`World.segment_status` finds on a segment ``a → b``."""

    FREE = 0  #: the segment keeps the margin
    END_BLOCKED = 1  #: the end point ``b`` does not
    GRAZES = 2  #: ``b`` does, the segment does not (it clips an obstacle on its way)


class _Sweep(NamedTuple):
    """A segment's capsule and what the analytic certificates need of it."""

    shape: int  # PyBullet capsule shape id
    centre: list[float]  # (3,) midpoint, m
    orn: tuple[float, float, float, float]  # quaternion x y z w: +z onto the segment
    a: tuple[float, float, float]  # (3,) start, m
    b: tuple[float, float, float]  # (3,) end, m
    half: float  # half the capsule's (rounded-up) axis length, m


_SMALL_BATCH = 8  # up to this many queries use PyBullet's broadphase, more use numpy's
# PyBullet's limits on a mesh handed over as arrays (B3_MAX_NUM_VERTICES / _INDICES of its
# SharedMemoryPublic.h, smaller on macOS); a larger mesh goes through a temporary .obj file
_MAX_MESH_VERTICES, _MAX_MESH_INDICES = (
    (8192, 32768) if sys.platform == "darwin" else (131072, 524288)
)
_RAY_BATCH = 8192  # below pybullet's batch limit (its 16384th ray comes back empty)


class RayHits(NamedTuple):
    """Results of :meth:`World.ray_cast` for M rays.

    Attributes:
        fraction: (M,) hit position as a fraction of the ray, 1.0 when nothing is hit.
        point: (M, 3) hit point, m (the ray's end when nothing is hit).
        normal: (M, 3) surface normal at the hit (0 when nothing is hit).
        obstacle_id: (M,) obstacle index, -1 when nothing is hit.
    """

    fraction: FloatArray
    point: FloatArray
    normal: FloatArray
    obstacle_id: IntArray


def _yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation by ``yaw`` rad about +z."""
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def _z_to_direction_quaternion(d: Sequence[float]) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) rotating +z onto the unit vector ``d``."""
    # half-way vector trick: q = (z × d, 1 + z·d), normalised; antiparallel handled apart.
    w = 1.0 + d[2]
    if w < 1e-9:
        return (1.0, 0.0, 0.0, 0.0)
    x, y = -d[1], d[0]
    n = math.sqrt(x * x + y * y + w * w)
    return (x / n, y / n, 0.0, w / n)


def _as_points(points: npt.ArrayLike, name: str = "points") -> FloatArray:
    """Validate a (M, 3) batch of finite points."""
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim == 1 and arr.shape == (3,):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name}: expected shape (M, 3), got {arr.shape}")
    if not math.isfinite(float(arr.sum())) and not np.all(np.isfinite(arr)):  # sum: fast path
        bad = int(np.argwhere(~np.isfinite(arr))[0, 0])
        raise ValueError(f"{name}[{bad}]: not finite: {arr[bad].tolist()}")
    return arr


def _primitive(shape: Box | Cylinder, center: Sequence[float]) -> Primitive:
    """The analytic :data:`Primitive` of a box or cylinder placed at ``center`` (3,) m."""
    if isinstance(shape, Box):
        return box_primitive(center, shape.size, shape.yaw)
    return cylinder_primitive(center, shape.radius, shape.height)


def _point3(v: npt.ArrayLike, name: str) -> tuple[float, float, float]:
    """One (3,) point as three finite floats; ``ValueError`` naming ``name`` otherwise."""
    if isinstance(v, np.ndarray) and v.dtype == np.float64 and v.shape == (3,):
        x, y, z = v.tolist()  # the planners' case, without a Python-level loop
    else:
        try:
            x, y, z = (float(c) for c in v)  # type: ignore[union-attr, arg-type]
        except (TypeError, ValueError):
            raise ValueError(f"{name}: expected 3 numbers, got shape {np.shape(v)}") from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ValueError(f"{name}: not finite: {[x, y, z]}")
    return x, y, z


class World:
    """The scene's obstacles in a PyBullet ``DIRECT`` client, with geometric queries.

    Obstacle ids run over ``scene.static`` first, then ``scene.dynamic``. Dynamic obstacles
    move kinematically with :meth:`step` / :meth:`set_time` (see
    :meth:`DynamicObstacle.state_at`).

    The scene is checked first with :func:`uav_env.scenario.io.validate_scene` (the scene
    file's rules and messages: finite numbers, positive sizes, readable meshes, start, goal
    and formation clear of obstacles). Each mesh is read once, here: PyBullet is given these
    very triangles (as vertex arrays, or a temporary file for a mesh beyond PyBullet's array
    limits), never the file again, so a mesh edited later, or PyBullet's process-wide file
    cache, cannot change the world or its copies.

    Args:
        scene: the scene to build.
        config: world settings (probe radius, capsule-length quantum).

    Raises:
        ValueError: the scene fails :func:`~uav_env.scenario.io.validate_scene`; the message
            starts with ``scene.source`` or ``scene '<name>'``.

    Example:
        >>> world = World(scene)
        >>> hits = world.closest_obstacles([[10.0, 30.0, 5.0]], radius=5.0)
        >>> world.segments_free([[2, 30, 5]], [[4, 30, 5]], margin=0.8)
        >>> world.close()
    """

    def __init__(self, scene: Scene, config: WorldConfig | None = None) -> None:
        # each mesh read once, here: the validator checks, and PyBullet is given, these triangles
        read: dict[Path, tuple[FloatArray, IntArray]] = {}
        for shape in scene.static:
            if isinstance(shape, Mesh):
                with contextlib.suppress(ValueError):  # the validator reads it and says where
                    read[Path(os.path.abspath(shape.path))] = read_obj_vertices_faces(
                        str(shape.path)
                    )
        validate_scene(scene, meshes=read)  # the scene file's rules and messages
        self.scene = scene
        self.config = config if config is not None else WorldConfig()
        self._time = 0.0
        self._closed = False
        self._client: int | None = None
        self._bodies: list[int] = []
        self._body_to_obstacle: dict[int, int] = {}
        self._probe = -1
        self._capsules: dict[int, int] = {}
        self._shapes: ShapeTable | None = None  # built at the first analytic query
        n_static = len(scene.static)
        self.num_static = n_static
        self.num_obstacles = n_static + len(scene.dynamic)
        self._lo = np.asarray(scene.bounds_min, dtype=np.float64)
        self._hi = np.asarray(scene.bounds_max, dtype=np.float64)
        # Static geometry that needs no client: AABBs and mesh triangles (for inside tests).
        self._aabb = np.zeros((self.num_obstacles, 2, 3))
        self._velocity = np.zeros((self.num_obstacles, 3))
        self._mesh_triangles: dict[int, FloatArray] = {}
        # each mesh as read above, in file coordinates, without unused vertices: PyBullet gets
        # these (never the file again, which may have changed, nor its process-wide file cache)
        self._mesh_arrays: dict[int, tuple[FloatArray, IntArray]] = {}
        for i, shape in enumerate(scene.static):
            if isinstance(shape, Mesh):
                verts, faces = read[Path(os.path.abspath(shape.path))]
                used, inverse = np.unique(faces, return_inverse=True)
                verts, faces = verts[used], inverse.reshape(-1, 3)
                self._mesh_arrays[i] = (verts, faces)
                verts = verts * np.asarray(shape.scale) + np.asarray(shape.position)
                self._mesh_triangles[i] = verts[faces]
                self._aabb[i] = np.stack([verts.min(axis=0), verts.max(axis=0)])
            else:
                self._aabb[i] = self._shape_aabb(shape, np.asarray(shape.center, dtype=float))
        # analytic form of every box and cylinder (None: a mesh), for the edge certificates
        self._sdf: list[Primitive | None] = [
            None if isinstance(shape, Mesh) else _primitive(shape, shape.center)
            for shape in scene.static
        ] + [None] * len(scene.dynamic)
        # the same as a (K, 9) table (NaN rows: meshes), built at the first segment query
        self._sdf_rows: FloatArray | None = None
        self._update_dynamic_state()

    # ---------------------------------------------------------------- lifecycle / pickling

    @staticmethod
    def _shape_aabb(shape: Box | Cylinder, center: FloatArray) -> FloatArray:
        if isinstance(shape, Box):
            return box_aabb(center, shape.size, shape.yaw)
        return cylinder_aabb(center, shape.radius, shape.height)

    def _connect(self) -> int:
        """The client id, connecting and building the bodies on first use."""
        if self._closed:
            raise RuntimeError("World is closed; create a new World")
        if self._client is not None:
            return self._client
        cid = p.connect(p.DIRECT)
        if cid < 0:
            raise RuntimeError("pybullet.connect(DIRECT) failed")
        self._client = cid
        try:
            p.setPhysicsEngineParameter(enableFileCaching=0, physicsClientId=cid)
            self._build(cid)
        except Exception:
            self._disconnect()
            raise
        return cid

    def _shape_id(self, obstacle: int, shape: Box | Cylinder | Mesh, cid: int) -> int:
        if isinstance(shape, Box):
            return int(
                p.createCollisionShape(
                    p.GEOM_BOX, halfExtents=shape.half_extents.tolist(), physicsClientId=cid
                )
            )
        if isinstance(shape, Cylinder):
            return int(
                p.createCollisionShape(
                    p.GEOM_CYLINDER,
                    radius=shape.radius,
                    height=shape.height,
                    physicsClientId=cid,
                )
            )
        verts, faces = self._mesh_arrays[obstacle]
        mesh: dict[str, Any] = {
            "meshScale": list(shape.scale),
            "flags": p.GEOM_FORCE_CONCAVE_TRIMESH,
            "physicsClientId": cid,
        }
        if len(verts) <= _MAX_MESH_VERTICES and faces.size <= _MAX_MESH_INDICES:
            return int(
                p.createCollisionShape(
                    p.GEOM_MESH, vertices=verts.tolist(), indices=faces.ravel().tolist(), **mesh
                )
            )
        with tempfile.TemporaryDirectory(prefix="uav_env_mesh_") as folder:
            path = os.path.join(folder, "mesh.obj")
            with open(path, "w", encoding="ascii") as fh:
                fh.writelines(f"v {x!r} {y!r} {z!r}\n" for x, y, z in verts.tolist())
                fh.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces.tolist())
            return int(p.createCollisionShape(p.GEOM_MESH, fileName=path, **mesh))

    def _build(self, cid: int) -> None:
        self._bodies = []
        shapes = [*self.scene.static, *(d.shape for d in self.scene.dynamic)]
        for i, shape in enumerate(shapes):
            sid = self._shape_id(i, shape, cid)
            if isinstance(shape, Mesh):
                pos, orn = list(shape.position), (0.0, 0.0, 0.0, 1.0)
            else:
                pos = list(shape.center)
                orn = _yaw_quaternion(shape.yaw) if isinstance(shape, Box) else (0, 0, 0, 1)
            body = int(
                p.createMultiBody(
                    baseMass=0.0,
                    baseCollisionShapeIndex=sid,
                    basePosition=pos,
                    baseOrientation=orn,
                    physicsClientId=cid,
                )
            )
            self._bodies.append(body)
            self._body_to_obstacle[body] = i
        self._probe = int(
            p.createCollisionShape(
                p.GEOM_SPHERE, radius=self.config.probe_radius, physicsClientId=cid
            )
        )
        self._capsules = {}
        self._place_dynamic_bodies()

    def _disconnect(self) -> None:
        if self._client is not None:
            try:
                if p.isConnected(physicsClientId=self._client):
                    p.disconnect(physicsClientId=self._client)
            finally:
                self._client = None
                self._bodies = []
                self._body_to_obstacle = {}
                self._capsules = {}
                self._probe = -1

    def close(self) -> None:
        """Disconnect the PyBullet client. Idempotent; later queries raise RuntimeError
        until :meth:`reopen`."""
        self._disconnect()
        self._closed = True

    def reopen(self) -> None:
        """Allow queries again after :meth:`close` (the client is made again on the next
        one, as after unpickling). Free when the world is open."""
        self._closed = False

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - depends on the garbage collector
        with contextlib.suppress(Exception):
            self._disconnect()

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state.update(_client=None, _bodies=[], _body_to_obstacle={}, _capsules={}, _probe=-1)
        # a copy moves its dynamic obstacles on its own: nothing mutable may be shared
        for key, value in state.items():
            if isinstance(value, np.ndarray):
                state[key] = value.copy()
        state["_sdf"] = list(self._sdf)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    @property
    def client_id(self) -> int:
        """The PyBullet client id (connects on first use)."""
        return self._connect()

    # ------------------------------------------------------------------ dynamic obstacles

    @property
    def time(self) -> float:
        """Current time of the dynamic obstacles, s."""
        return self._time

    def _init_dynamic(self) -> None:
        """Constants of the dynamic obstacles: AABB half-sizes, linear-motion arrays."""
        dyn = self.scene.dynamic
        self._dyn_half = np.zeros((len(dyn), 3))
        self._dyn_center = np.zeros((len(dyn), 3))
        self._dyn_orn: list[tuple[float, float, float, float]] = []
        for j, d in enumerate(dyn):
            c = np.asarray(d.shape.center, dtype=np.float64)
            box = self._shape_aabb(d.shape, c)
            self._dyn_half[j] = 0.5 * (box[1] - box[0])
            self._dyn_orn.append(
                _yaw_quaternion(d.shape.yaw) if isinstance(d.shape, Box) else (0.0, 0.0, 0.0, 1.0)
            )
        prims = [_primitive(d.shape, d.shape.center) for d in dyn]
        self._dyn_prim = [(prim[0], prim[4:]) for prim in prims]
        self._linear = np.array([d.motion == "linear" for d in dyn], dtype=bool)
        self._c0 = np.array([d.shape.center for d in dyn], dtype=np.float64).reshape(-1, 3)
        self._v0 = np.array([d.velocity for d in dyn], dtype=np.float64).reshape(-1, 3)
        self._other_motion = np.flatnonzero(~self._linear).tolist()
        self._velocity[self.num_static :][self._linear] = self._v0[self._linear]

    def _update_dynamic_state(self) -> None:
        """Centres, velocities and AABBs of the dynamic obstacles at ``self._time``."""
        if not hasattr(self, "_dyn_half"):
            self._init_dynamic()
        s = self.num_static
        # linear movers in one vectorised update (their velocity is constant: set once)
        np.add(self._c0, self._v0 * self._time, out=self._dyn_center, where=self._linear[:, None])
        for j in self._other_motion:
            c, v = self.scene.dynamic[j].state_at(self._time, self._lo, self._hi)
            self._dyn_center[j], self._velocity[s + j] = c, v
        np.subtract(self._dyn_center, self._dyn_half, out=self._aabb[s:, 0])
        np.add(self._dyn_center, self._dyn_half, out=self._aabb[s:, 1])
        # their analytic forms: the constant part (kind, sizes, yaw) with the new centre
        for j, (x, y, z) in enumerate(self._dyn_center.tolist()):
            kind, rest = self._dyn_prim[j]
            self._sdf[s + j] = (kind, x, y, z, *rest)
        if self._sdf_rows is not None:
            self._sdf_rows[s:, 1:4] = self._dyn_center

    def _certificate_rows(self) -> FloatArray:
        """(K, 9) the analytic form of every obstacle now (NaN rows: meshes)."""
        if self._sdf_rows is None:
            rows = np.full((self.num_obstacles, 9), np.nan)
            for i, prim in enumerate(self._sdf):
                if prim is not None:
                    rows[i] = (*prim, 0.0, 0.0, 0.0)[:9]
            self._sdf_rows = rows
        return self._sdf_rows

    def _place_dynamic_bodies(self) -> None:
        if self._client is None:
            return
        for j, center in enumerate(self._dyn_center.tolist()):
            p.resetBasePositionAndOrientation(
                self._bodies[self.num_static + j],
                center,
                self._dyn_orn[j],
                physicsClientId=self._client,
            )

    def set_time(self, t: float) -> None:
        """Move every dynamic obstacle to its pose at time ``t`` (s)."""
        if not math.isfinite(t):
            raise ValueError(f"time: not finite: {t}")
        self._time = float(t)
        if self.scene.dynamic:
            self._update_dynamic_state()
            self._place_dynamic_bodies()

    def reset(self, t: float = 0.0) -> None:
        """Put the dynamic obstacles back at time ``t`` (default 0)."""
        self.set_time(t)

    def step(self, dt: float) -> None:
        """Advance the dynamic obstacles by ``dt`` seconds."""
        self.set_time(self._time + dt)

    def obstacle_velocities(self) -> FloatArray:
        """(K, 3) velocity of every obstacle at the current time, m/s (0 for static)."""
        return self._velocity.copy()

    def obstacle_aabbs(self) -> FloatArray:
        """(K, 2, 3) axis-aligned bounds [min, max] of every obstacle now, m."""
        return self._aabb.copy()

    # -------------------------------------------------------------------- point queries

    def _candidates(self, lo: FloatArray, hi: FloatArray) -> tuple[list[int], list[int]]:
        """Pairs (query index, obstacle index) whose AABBs overlap: the broadphase.

        Small batches ask PyBullet's own broadphase (``getOverlappingObjects``, about a
        microsecond a query); larger ones test all obstacle boxes at once in numpy.

        Args:
            lo: (M, 3) lower corners of the query boxes.
            hi: (M, 3) upper corners of the query boxes.
        """
        if self.num_obstacles == 0:
            return [], []
        if len(lo) <= _SMALL_BATCH:
            cid = self._connect()
            qi: list[int] = []
            oi: list[int] = []
            for i, (lo_i, hi_i) in enumerate(zip(lo.tolist(), hi.tolist(), strict=True)):
                found = self._overlapping(cid, lo_i, hi_i)
                qi.extend([i] * len(found))
                oi.extend(found)
            return qi, oi
        a = self._aabb
        # x first on the whole (M, K) table, then y and z only on the pairs that overlap in x
        # (a few per query in a city): the full 3-axis table costs ~10x more on 800 queries
        q_idx, o_idx = np.nonzero(
            (lo[:, None, 0] <= a[None, :, 1, 0]) & (hi[:, None, 0] >= a[None, :, 0, 0])
        )
        keep = np.all(
            (lo[q_idx, 1:] <= a[o_idx, 1, 1:]) & (hi[q_idx, 1:] >= a[o_idx, 0, 1:]), axis=1
        )
        return q_idx[keep].tolist(), o_idx[keep].tolist()

    def _overlapping(self, cid: int, lo: list[float], hi: list[float]) -> list[int]:
        """Obstacles whose AABBs overlap the box ``[lo, hi]`` (PyBullet's broadphase)."""
        hits = p.getOverlappingObjects(lo, hi, physicsClientId=cid)
        to_obstacle = self._body_to_obstacle
        return [o for o in (to_obstacle.get(body) for body, _link in hits or ()) if o is not None]

    def _point_distance(
        self, cid: int, obstacle: int, q: FloatArray, radius: float
    ) -> tuple[float, FloatArray, FloatArray] | None:
        """Exact signed distance from ``q`` to one obstacle, if within ``radius``."""
        r0 = self.config.probe_radius
        res = p.getClosestPoints(
            bodyA=self._bodies[obstacle],
            bodyB=-1,
            distance=max(min(radius, 1e6) - r0, 0.0),
            collisionShapeB=self._probe,
            collisionShapePositionB=q.tolist(),
            physicsClientId=cid,
        )
        if not res:
            return None
        best = min(res, key=lambda r: r[8])
        dist = best[8] + r0
        if dist > radius:
            return None
        point = np.asarray(best[5], dtype=np.float64)
        normal = -np.asarray(best[7], dtype=np.float64)
        tris = self._mesh_triangles.get(obstacle)
        if tris is not None and abs(winding_number(q[None, :], tris)[0]) > 0.5:  # either winding
            dist, normal = -abs(dist), -normal
        return dist, point, normal

    def nearby_obstacles(
        self, points: npt.ArrayLike, radius: float, k: int, *, meshes_only: bool = False
    ) -> ObstacleHits:
        """Up to ``k`` obstacles near each point, one closest surface point per obstacle.

        PyBullet's closest points, at the world's :attr:`time`.

        Args:
            points: (M, 3) query points, m, world frame.
            radius: sensing radius, m; obstacles farther away are not reported.
            k: how many obstacles per point (the nearest ones).
            meshes_only: look at the mesh obstacles only (what :meth:`nearby_obstacles_at`
                leaves to PyBullet).

        Returns:
            :class:`ObstacleHits` with shapes (M, k) and (M, k, 3), sorted by distance.
        """
        q = _as_points(points)
        if not radius >= 0.0:
            raise ValueError(f"radius: must be ≥ 0, got {radius}")
        if k < 1:
            raise ValueError(f"k: must be ≥ 1, got {k}")
        m = len(q)
        dist = np.full((m, k), np.inf)
        point = np.full((m, k, 3), np.nan)
        normal = np.full((m, k, 3), np.nan)
        ids = np.full((m, k), -1, dtype=np.int64)
        vel = np.zeros((m, k, 3))
        r_box = min(radius, 1e9)
        qi, oi = self._candidates(q - r_box, q + r_box)
        if meshes_only:
            pairs = [(i, o) for i, o in zip(qi, oi, strict=True) if o in self._mesh_triangles]
            qi, oi = [i for i, _ in pairs], [o for _, o in pairs]
        if not qi:
            return ObstacleHits(dist, point, normal, ids, vel)
        cid = self._connect()
        found: list[list[tuple[float, int, FloatArray, FloatArray]]] = [[] for _ in range(m)]
        for i, o in zip(qi, oi, strict=True):
            hit = self._point_distance(cid, o, q[i], radius)
            if hit is not None:
                found[i].append((hit[0], o, hit[1], hit[2]))
        for i, hits in enumerate(found):
            hits.sort(key=lambda h: h[0])
            for j, (d, o, pt, nm) in enumerate(hits[:k]):
                dist[i, j], ids[i, j] = d, o
                point[i, j], normal[i, j] = pt, nm
                vel[i, j] = self._velocity[o]
        return ObstacleHits(dist, point, normal, ids, vel)

    @property
    def shapes(self) -> ShapeTable:
        """The scene's boxes and cylinders as a :class:`~uav_env.sim.shapes.ShapeTable`."""
        if self._shapes is None:
            self._shapes = ShapeTable(self.scene)
        return self._shapes

    def nearby_obstacles_at(
        self, points: npt.ArrayLike, times: npt.ArrayLike, radius: float, k: int
    ) -> ObstacleHits:
        """:meth:`nearby_obstacles` for T missions flying this scene, each at its own time.

        Boxes and cylinders by their exact analytic distance, all missions at once
        (:meth:`ShapeTable.nearby <uav_env.sim.shapes.ShapeTable.nearby>`); meshes, which are
        static, by PyBullet's closest points. The world's own :attr:`time` is not used nor
        changed.

        Args:
            points: (T, M, 3) query points, m.
            times: (T,) the missions' clocks, s.
            radius: sensing radius, m.
            k: how many obstacles per point, ≥ 1.

        Returns:
            :class:`ObstacleHits` with shapes (T, M, k) and (T, M, k, 3), nearest first.
        """
        q = np.asarray(points, dtype=np.float64)
        if q.ndim != 3 or q.shape[2] != 3:
            raise ValueError(f"points: expected shape (T, M, 3), got {q.shape}")
        _as_points(q.reshape(-1, 3))
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        if len(t) != len(q) or not np.isfinite(t).all():
            raise ValueError(f"times: expected {len(q)} finite clocks, got {t.tolist()}")
        if not radius >= 0.0:
            raise ValueError(f"radius: must be ≥ 0, got {radius}")
        if k < 1:
            raise ValueError(f"k: must be ≥ 1, got {k}")
        hits = self.shapes.nearby(q, t, radius, k)
        if not self._mesh_triangles:
            return hits
        meshes = self.nearby_obstacles(q.reshape(-1, 3), radius, k, meshes_only=True)
        shape = (*q.shape[:2], k)
        return merge_hits(
            hits,
            ObstacleHits(
                meshes.distance.reshape(shape), meshes.point.reshape(*shape, 3),
                meshes.normal.reshape(*shape, 3), meshes.obstacle_id.reshape(shape),
                meshes.velocity.reshape(*shape, 3),
            ),
            k,
        )  # fmt: skip

    def clearance_at(self, points: FloatArray, times: FloatArray, radius: float) -> FloatArray:
        """(T, M) distance of each of the (T, M, 3) points of T missions at their (T,)
        ``times`` to the nearest obstacle surface, m, capped at ``radius``: the first slot of
        :meth:`nearby_obstacles_at`, for inputs it has checked (boxes and cylinders
        analytic, all missions at once; meshes by PyBullet)."""
        d = self.shapes.clearance(points, times, radius)
        if self._mesh_triangles:
            meshes = self.nearby_obstacles(points.reshape(-1, 3), radius, 1, meshes_only=True)
            d = np.minimum(d, meshes.distance.reshape(d.shape))
        return d

    def closest_obstacles(self, points: npt.ArrayLike, radius: float) -> ObstacleHits:
        """The closest obstacle point to each query point within ``radius``.

        Args:
            points: (M, 3) query points, m, world frame.
            radius: search radius, m.

        Returns:
            :class:`ObstacleHits` with shapes (M,) and (M, 3).
        """
        q = _as_points(points)
        if not radius >= 0.0:
            raise ValueError(f"radius: must be ≥ 0, got {radius}")
        m = len(q)
        dist = np.full(m, np.inf)
        point = np.full((m, 3), np.nan)
        normal = np.full((m, 3), np.nan)
        ids = np.full(m, -1, dtype=np.int64)
        r_box = min(radius, 1e9)
        qi, oi = self._candidates(q - r_box, q + r_box)
        if qi:
            cid = self._connect()
            for i, o in zip(qi, oi, strict=True):
                hit = self._point_distance(cid, o, q[i], radius)
                if hit is not None and hit[0] < dist[i]:
                    dist[i], point[i], normal[i], ids[i] = hit[0], hit[1], hit[2], o
        vel = np.zeros((m, 3))
        if qi:
            seen = ids >= 0
            vel[seen] = self._velocity[ids[seen]]
        return ObstacleHits(dist, point, normal, ids, vel)

    def clearance(self, points: npt.ArrayLike, radius: float = math.inf) -> FloatArray:
        """Signed distance from each point to the nearest obstacle surface (negative inside).

        Boxes and cylinders give their exact analytic distance (vectorised over every
        point–obstacle pair the broadphase finds), meshes PyBullet's closest points.

        Args:
            points: (M, 3) query points, m.
            radius: look no farther; points with nothing closer get ``radius``.

        Returns:
            (M,) clearance, m.
        """
        q = _as_points(points)
        d = np.full(len(q), float(radius))
        r_box = min(radius, 1e9)
        qi, oi = self._candidates(q - r_box, q + r_box)
        cid = self._connect() if qi else -1
        prim_q: list[int] = []
        prims: list[Primitive] = []
        for j, o in zip(qi, oi, strict=True):
            prim = self._sdf[o]
            if prim is None:  # a mesh: PyBullet's closest points
                hit = self._point_distance(cid, o, q[j], radius)
                if hit is not None and hit[0] < d[j]:
                    d[j] = hit[0]
            else:
                prim_q.append(j)
                prims.append(prim)
        if prims:  # boxes and cylinders: their exact analytic distance, all pairs at once
            idx = np.asarray(prim_q, dtype=np.int64)
            np.minimum.at(d, idx, primitives_signed_distance(prims, q[idx]))
        if not self._mesh_triangles:
            return d
        deep = (d > 0) & self._inside_meshes(q)  # inside a mesh, farther than radius from it
        if np.any(deep):
            cid = self._connect()
            for i in np.nonzero(deep)[0]:
                depths = [
                    hit[0]
                    for o in self._mesh_triangles
                    if (hit := self._point_distance(cid, o, q[i], math.inf)) is not None
                ]
                d[i] = min(depths)
        return d

    def _inside_meshes(self, q: FloatArray) -> npt.NDArray[np.bool_]:
        """(M,) whether each point lies inside a closed mesh obstacle (winding number)."""
        inside = np.zeros(len(q), dtype=bool)
        for o, tris in self._mesh_triangles.items():
            box = np.all((q >= self._aabb[o, 0]) & (q <= self._aabb[o, 1]), axis=1)
            if np.any(box):
                inside[box] |= np.abs(winding_number(q[box], tris)) > 0.5
        return inside

    def contains(self, points: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """(M,) whether each point lies inside (or on) an obstacle."""
        q = _as_points(points)
        touching = self.clearance(q, radius=2.0 * self.config.probe_radius) <= 0.0
        return touching | self._inside_meshes(q)

    def is_free(self, points: npt.ArrayLike, margin: float) -> npt.NDArray[np.bool_]:
        """(M,) whether each point is inside the map bounds with clearance ≥ ``margin``."""
        q = _as_points(points)
        inside = np.all((q >= self._lo) & (q <= self._hi), axis=1)
        return inside & (self.clearance(q, radius=margin + 1e-9) >= margin)

    # ------------------------------------------------------------------ segment queries

    def _capsule(self, cid: int, length: float) -> tuple[int, float]:
        """A cached capsule shape at least ``length`` long, and its actual length."""
        quantum = self.config.segment_length_quantum
        n = max(1, math.ceil(length / quantum - 1e-9))
        sid = self._capsules.get(n)
        if sid is None:
            sid = int(
                p.createCollisionShape(
                    p.GEOM_CAPSULE,
                    radius=self.config.probe_radius,
                    height=n * quantum,
                    physicsClientId=cid,
                )
            )
            self._capsules[n] = sid
        return sid, n * quantum

    def segments_free(
        self, a: npt.ArrayLike, b: npt.ArrayLike, margin: float
    ) -> npt.NDArray[np.bool_]:
        """Whether each segment ``a[i] → b[i]`` keeps a clearance ≥ ``margin`` to obstacles.

        The exact test sweeps a capsule whose length is rounded up to
        ``config.segment_length_quantum`` (so it errs on the safe side by at most half a
        quantum beyond each end). Only obstacles whose bounding boxes come within ``margin``
        of the segment's box are tested. Map bounds are not checked here.

        Args:
            a: (M, 3) segment starts, m.
            b: (M, 3) segment ends, m.
            margin: required clearance, m (≥ 0).

        Returns:
            (M,) True where the segment is free.
        """
        a_ = _as_points(a, "a")
        b_ = _as_points(b, "b")
        if a_.shape != b_.shape:
            raise ValueError(f"b: shape {b_.shape} differs from a: {a_.shape}")
        if not margin >= 0.0:
            raise ValueError(f"margin: must be ≥ 0, got {margin}")
        free = np.ones(len(a_), dtype=bool)
        qi, oi = self._candidates(np.minimum(a_, b_) - margin, np.maximum(a_, b_) + margin)
        if not qi:
            return free
        pending = self._certified(a_, b_, np.asarray(qi), np.asarray(oi), margin, free)
        if not pending:
            return free
        cid = self._connect()
        current = -1
        ends = np.concatenate([a_, b_], axis=1).tolist()
        sweep = _Sweep(-1, [0.0, 0.0, 0.0], (0.0, 0.0, 0.0, 1.0), (0, 0, 0), (0, 0, 0), 0.0)
        for i, o in pending:
            if not free[i]:
                continue
            if i != current:
                current = i
                e = ends[i]
                sweep = self._sweep(cid, (e[0], e[1], e[2]), (e[3], e[4], e[5]))
            if self._sweep_hits(cid, o, sweep, margin, certified=True):
                free[i] = False
        return free

    def _certified(
        self,
        a: FloatArray,
        b: FloatArray,
        qi: IntArray,
        oi: IntArray,
        margin: float,
        free: npt.NDArray[np.bool_],
    ) -> list[tuple[int, int]]:
        """:meth:`_sweep_hits`'s analytic certificates on every (segment, box or cylinder)
        pair at once: segments certified to hit are marked in ``free``; the pairs neither
        certificate decides (and every mesh pair) are returned, in order, for PyBullet."""
        rows = self._certificate_rows()[oi]
        prim = ~np.isnan(rows[:, 0])
        if not prim.any():
            return list(zip(qi.tolist(), oi.tolist(), strict=True))
        pa, pb, pr = a[qi[prim]], b[qi[prim]], rows[prim]
        limit = margin - _CERTIFICATE_TOL
        d = pb - pa
        length = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])
        quantum = self.config.segment_length_quantum
        half = 0.5 * (np.maximum(1.0, np.ceil(length / quantum - 1e-9)) * quantum)
        centre = np.stack(
            [0.5 * (pa[:, 0] + pb[:, 0]), 0.5 * (pa[:, 1] + pb[:, 1]), 0.5 * (pa[:, 2] + pb[:, 2])],
            axis=1,
        )
        hit = (certificate_distances(pr, pb) < limit) | (certificate_distances(pr, pa) < limit)
        clear = ~hit & (certificate_distances(pr, centre) >= half + margin + _CERTIFICATE_TOL)
        free[qi[prim][hit]] = False
        decided = np.zeros(len(qi), dtype=bool)
        decided[np.flatnonzero(prim)[hit | clear]] = True
        keep = ~decided & free[qi]
        return list(zip(qi[keep].tolist(), oi[keep].tolist(), strict=True))

    def _sweep(
        self, cid: int, a: tuple[float, float, float], b: tuple[float, float, float]
    ) -> _Sweep:
        """The capsule covering segment ``a → b`` ((3,) each, m)."""
        dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        d = (dx / length, dy / length, dz / length) if length > 0 else (0.0, 0.0, 1.0)
        shape, axis = self._capsule(cid, length)
        centre = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])]
        return _Sweep(shape, centre, _z_to_direction_quaternion(d), a, b, 0.5 * axis)

    def _sweep_hits(
        self, cid: int, obstacle: int, sweep: _Sweep, margin: float, *, certified: bool = False
    ) -> int:
        """Whether ``obstacle`` comes closer than ``margin`` to the capsule ``sweep``.

        Boxes and cylinders are first tried with two exact certificates on their analytic
        signed distance φ (1-Lipschitz): an end point with φ < margin collides; a midpoint
        with φ ≥ half-length + margin clears the whole capsule. Each applies only
        :data:`_CERTIFICATE_TOL` away from the boundary; the rest goes to PyBullet's closest
        points. For a mesh an end point inside it (winding number) is a hit first.

        With ``certified`` the caller has tried a box's or cylinder's certificates already
        (:meth:`_certified`), and PyBullet decides.

        Returns:
            0 if the obstacle keeps ``margin``; :data:`_HIT_AT_END` if the end point ``b`` is
            certified within ``margin`` of it (inside it, for a mesh); :data:`_HIT` for any
            other hit (``b`` may still be within the margin).
        """
        prim = self._sdf[obstacle]
        if prim is not None and certified:
            pass
        elif prim is not None:
            limit = margin - _CERTIFICATE_TOL
            phi = primitive_signed_distance
            if phi(prim, sweep.b) < limit:
                return _HIT_AT_END
            if phi(prim, sweep.a) < limit:
                return _HIT
            if phi(prim, sweep.centre) >= sweep.half + margin + _CERTIFICATE_TOL:
                return 0
        else:
            # a mesh is a surface to PyBullet: a segment wholly inside it touches no triangle,
            # so an end point inside (winding number) is a hit of its own
            ends = np.array([sweep.b, sweep.a])
            inside = np.abs(winding_number(ends, self._mesh_triangles[obstacle])) > 0.5
            if inside[0]:
                return _HIT_AT_END
            if inside[1]:
                return _HIT
        r0 = self.config.probe_radius
        res = p.getClosestPoints(
            bodyA=self._bodies[obstacle],
            bodyB=-1,
            distance=max(margin - r0, 0.0),
            collisionShapeB=sweep.shape,
            collisionShapePositionB=sweep.centre,
            collisionShapeOrientationB=sweep.orn,
            physicsClientId=cid,
        )
        return _HIT if any(r[8] + r0 < margin for r in res) else 0

    def segment_free(self, a: npt.ArrayLike, b: npt.ArrayLike, margin: float) -> bool:
        """Whether the single segment ``a → b`` ((3,) each, m) keeps a clearance ≥ ``margin``.

        The same test as :meth:`segments_free` (PyBullet's broadphase on the margin-grown box,
        then the capsule sweep), on plain floats: a planner's edge checks are mostly single
        edges, and there the array bookkeeping of the batch method costs more than the
        geometry.

        Raises:
            ValueError: ``a`` or ``b`` is not three finite numbers, or ``margin`` < 0.
        """
        found = self._segment_candidates(a, b, margin)
        if found is None:
            return True
        cid, obstacles, sweep = found
        return not any(self._sweep_hits(cid, o, sweep, margin) for o in obstacles)

    def _segment_candidates(
        self, a: npt.ArrayLike, b: npt.ArrayLike, margin: float
    ) -> tuple[int, list[int], _Sweep] | None:
        """The single-segment checks' common part: ``a`` and ``b`` checked, the obstacles
        PyBullet's broadphase finds in the margin-grown box and the capsule of ``a → b``;
        ``None`` when no obstacle is near (the segment is free)."""
        ax, ay, az = _point3(a, "a")
        bx, by, bz = _point3(b, "b")
        if not margin >= 0.0:
            raise ValueError(f"margin: must be ≥ 0, got {margin}")
        if self.num_obstacles == 0:
            return None
        cid = self._connect()
        obstacles = self._overlapping(
            cid,
            [min(ax, bx) - margin, min(ay, by) - margin, min(az, bz) - margin],
            [max(ax, bx) + margin, max(ay, by) + margin, max(az, bz) + margin],
        )
        if not obstacles:
            return None
        return cid, obstacles, self._sweep(cid, (ax, ay, az), (bx, by, bz))

    def segment_status(self, a: npt.ArrayLike, b: npt.ArrayLike, margin: float) -> SegmentStatus:
        """:meth:`segment_free` that also says, for a blocked segment, whether its end is.

        The answers are those of :meth:`segment_free` ``(a, b)`` and ``(b, b)``, mostly for
        the price of the first: a blocked segment is most often blocked by the end point's
        own certificate (φ(b) < margin), which answers both; only a segment blocked
        elsewhere makes the second call.

        Returns:
            :attr:`SegmentStatus.FREE` (the segment keeps ``margin``),
            :attr:`SegmentStatus.END_BLOCKED` (``b`` itself does not), or
            :attr:`SegmentStatus.GRAZES` (``b`` does, the segment does not).

        Raises:
            ValueError: as :meth:`segment_free`.
        """
        found = self._segment_candidates(a, b, margin)
        if found is None:
            return SegmentStatus.FREE
        cid, obstacles, sweep = found
        for o in obstacles:
            hit = self._sweep_hits(cid, o, sweep, margin)
            if hit == _HIT_AT_END:
                return SegmentStatus.END_BLOCKED
            if hit:
                break
        else:
            return SegmentStatus.FREE
        end = sweep.b
        if not self.segment_free(end, end, margin):
            return SegmentStatus.END_BLOCKED
        return SegmentStatus.GRAZES

    # --------------------------------------------------------------------------- rays

    def ray_cast(self, origins: npt.ArrayLike, ends: npt.ArrayLike) -> RayHits:
        """Cast rays ``origins[i] → ends[i]`` against the obstacles (first hit each).

        Rays that start inside an obstacle do not hit it (Bullet's convention).

        Args:
            origins: (M, 3) ray starts, m.
            ends: (M, 3) ray ends, m.

        Returns:
            :class:`RayHits`.
        """
        o = _as_points(origins, "origins")
        e = _as_points(ends, "ends")
        if o.shape != e.shape:
            raise ValueError(f"ends: shape {e.shape} differs from origins: {o.shape}")
        m = len(o)
        fraction = np.ones(m)
        point = e.copy()
        normal = np.zeros((m, 3))
        ids = np.full(m, -1, dtype=np.int64)
        if m == 0 or self.num_obstacles == 0:
            return RayHits(fraction, point, normal, ids)
        cid = self._connect()
        for s in range(0, m, _RAY_BATCH):
            res = p.rayTestBatch(
                o[s : s + _RAY_BATCH].tolist(),
                e[s : s + _RAY_BATCH].tolist(),
                numThreads=1,
                physicsClientId=cid,
            )
            for j, r in enumerate(res):
                if r[0] >= 0:
                    k = s + j
                    ids[k] = self._body_to_obstacle.get(int(r[0]), -1)
                    fraction[k] = r[2]
                    point[k] = r[3]
                    normal[k] = r[4]
        return RayHits(fraction, point, normal, ids)


__all__ = ["ObstacleHits", "RayHits", "SegmentStatus", "World"]
