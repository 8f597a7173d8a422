"""A scene's boxes and cylinders as arrays: analytic obstacle sensing for many missions at once.

:class:`ShapeTable` answers the question :meth:`uav_env.sim.world.World.nearby_obstacles`
answers — the ``k`` nearest obstacles of each query point within a radius, one closest
surface point each — for the boxes and cylinders of a scene, by their exact analytic distance
(:func:`~uav_env.sim.geometry.primitives_closest_points`), for T missions flying the scene
at once, each on its own clock (the dynamic obstacles are where they are at each mission's
time). No PyBullet call is made: it is the env's ``env.sensing = "analytic"`` mode
(docs/model.md §7.8). Meshes are not in the table: the world asks PyBullet for those.

PyBullet's closest points agree with these to < 2 mm (tests/sim/test_shapes.py): the two
modes give different, not better or worse, episodes, so the mode is a setting.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from uav_env.scenario.scene import Box, Cylinder, Scene
from uav_env.sim.geometry import (
    box_aabb,
    box_primitive,
    cylinder_aabb,
    cylinder_primitive,
    primitive_rows,
    primitives_closest_points,
    signed_distance_rows,
)

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


class ObstacleHits(NamedTuple):
    """Closest obstacle points for a batch of query points.

    For :meth:`World.closest_obstacles <uav_env.sim.world.World.closest_obstacles>` the
    leading shape is (M,); for :meth:`World.nearby_obstacles
    <uav_env.sim.world.World.nearby_obstacles>` it is (M, k) and for
    :meth:`ShapeTable.nearby` (T, M, k), sorted by distance. Missing entries (nothing within
    the radius) have ``distance = inf``, ``point = normal = nan``, ``obstacle_id = -1`` and
    ``velocity = 0``.

    Attributes:
        distance: signed distance from the query point to the obstacle surface, m
            (negative inside).
        point: (..., 3) closest point on the obstacle surface, m, world frame.
        normal: (..., 3) unit vector from the obstacle point towards the query point.
        obstacle_id: index of the obstacle (static obstacles first, then dynamic ones).
        velocity: (..., 3) the obstacle's velocity, m/s.
    """

    distance: FloatArray
    point: FloatArray
    normal: FloatArray
    obstacle_id: IntArray
    velocity: FloatArray


def _shape_row_and_box(shape: Box | Cylinder) -> tuple[tuple[float, ...], FloatArray]:
    if isinstance(shape, Box):
        return box_primitive(shape.center, shape.size, shape.yaw), box_aabb(
            shape.center, shape.size, shape.yaw
        )
    return cylinder_primitive(shape.center, shape.radius, shape.height), cylinder_aabb(
        shape.center, shape.radius, shape.height
    )


class ShapeTable:
    """The boxes and cylinders of ``scene`` as arrays (module doc).

    Args:
        scene: the scene; its meshes are left out (``has_meshes`` says whether it has any).

    Attributes:
        has_meshes: the scene has mesh obstacles, which this table does not answer for.
    """

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        n_static = len(scene.static)
        prims, boxes, ids = [], [], []
        for i, shape in enumerate(scene.static):
            if isinstance(shape, (Box, Cylinder)):
                row, box = _shape_row_and_box(shape)
                prims.append(row)
                boxes.append(box)
                ids.append(i)
        self.has_meshes = len(ids) < n_static
        #: (P, 9) static primitives, their (P, 2, 3) bounds and (P,) obstacle indices
        self.static_rows = primitive_rows(prims)
        self.static_aabb = np.asarray(boxes, dtype=np.float64).reshape(-1, 2, 3)
        self.static_ids = np.asarray(ids, dtype=np.int64)
        dyn = scene.dynamic
        rows_d, half = [], []
        for d in dyn:
            row, box = _shape_row_and_box(d.shape)
            rows_d.append(row)
            half.append(0.5 * (box[1] - box[0]))
        #: (D, 9) dynamic primitives (centres replaced at each time), (D, 3) AABB half sizes
        self.dynamic_rows = primitive_rows(rows_d)
        self.dynamic_half = np.asarray(half, dtype=np.float64).reshape(-1, 3)
        self.dynamic_ids = n_static + np.arange(len(dyn), dtype=np.int64)
        self._linear = np.array([d.motion == "linear" for d in dyn], dtype=bool)
        self._c0 = np.array([d.shape.center for d in dyn], dtype=np.float64).reshape(-1, 3)
        self._v0 = np.array([d.velocity for d in dyn], dtype=np.float64).reshape(-1, 3)
        self._other = np.flatnonzero(~self._linear).tolist()
        self._lo = np.asarray(scene.bounds_min, dtype=np.float64)
        self._hi = np.asarray(scene.bounds_max, dtype=np.float64)

    def dynamic_state(self, times: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Centres and velocities of the dynamic obstacles at each of T times.

        Args:
            times: (T,) mission clocks, s.

        Returns:
            ((T, D, 3) centres, m; (T, D, 3) velocities, m/s), as
            :meth:`~uav_env.scenario.scene.DynamicObstacle.state_at` computes them.
        """
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        centre = self._c0[None] + self._v0[None] * t[:, None, None]
        velocity = np.broadcast_to(self._v0, centre.shape).copy()
        for j in self._other:
            obstacle = self.scene.dynamic[j]
            for i, ti in enumerate(t.tolist()):
                centre[i, j], velocity[i, j] = obstacle.state_at(ti, self._lo, self._hi)
        return centre, velocity

    def nearby(self, points: FloatArray, times: FloatArray, radius: float, k: int) -> ObstacleHits:
        """Up to ``k`` boxes and cylinders within ``radius`` of each point, nearest first.

        Args:
            points: (T, M, 3) query points of T missions, m.
            times: (T,) their clocks, s (where the dynamic obstacles are).
            radius: sensing radius, m (obstacles farther away are not reported).
            k: slots per point, ≥ 1.

        Returns:
            The :class:`ObstacleHits`, (T, M, k) and (T, M, k, 3).
        """
        t_count, m = points.shape[0], points.shape[1]
        q = points.reshape(-1, 3)
        qi, rows, ids, vel = self._pairs(q, m, times, radius)
        dist = signed_distance_rows(rows, q[qi])
        within = dist <= radius
        qi, dist, rows, ids, vel = qi[within], dist[within], rows[within], ids[within], vel[within]
        # the k nearest of each query point: sort by (point, distance, obstacle), rank in group
        order = np.lexsort((ids, dist, qi))
        qi, dist, rows, ids, vel = qi[order], dist[order], rows[order], ids[order], vel[order]
        rank = np.arange(len(qi)) - np.searchsorted(qi, qi, side="left")
        top = rank < k
        qi, rank, rows = qi[top], rank[top], rows[top]
        # closest points of the kept pairs only (the same distances, computed again)
        _, point, normal = primitives_closest_points(rows, q[qi])
        out_d = np.full((len(q), k), np.inf)
        out_p = np.full((len(q), k, 3), np.nan)
        out_n = np.full((len(q), k, 3), np.nan)
        out_id = np.full((len(q), k), -1, dtype=np.int64)
        out_v = np.zeros((len(q), k, 3))
        out_d[qi, rank] = dist[top]
        out_p[qi, rank] = point
        out_n[qi, rank] = normal
        out_id[qi, rank] = ids[top]
        out_v[qi, rank] = vel[top]
        return ObstacleHits(
            out_d.reshape(t_count, m, k), out_p.reshape(t_count, m, k, 3),
            out_n.reshape(t_count, m, k, 3), out_id.reshape(t_count, m, k),
            out_v.reshape(t_count, m, k, 3),
        )  # fmt: skip

    def clearance(self, points: FloatArray, times: FloatArray, radius: float) -> FloatArray:
        """(T, M) distance from each point to the nearest box or cylinder, m (negative
        inside), capped at ``radius``: :meth:`nearby`'s first slot, without the points.

        Args:
            points: (T, M, 3) query points of T missions, m.
            times: (T,) their clocks, s.
            radius: how far to look, m.
        """
        t_count, m = points.shape[0], points.shape[1]
        q = points.reshape(-1, 3)
        qi, rows, _, _ = self._pairs(q, m, times, radius)
        out = np.full(len(q), float(radius))
        np.minimum.at(out, qi, signed_distance_rows(rows, q[qi]))
        return out.reshape(t_count, m)

    def _pairs(
        self, q: FloatArray, m: int, times: FloatArray, radius: float
    ) -> tuple[IntArray, FloatArray, IntArray, FloatArray]:
        """The (query, shape) pairs whose boxes overlap, for the (T·M, 3) points ``q`` of T
        missions of M points at ``times``: (P,) query indices, (P, 9) primitives at the
        missions' times, (P,) obstacle indices, (P, 3) obstacle velocities."""
        r = min(radius, 1e9)
        lo, hi = q - r, q + r
        # static candidates: the query box overlaps the AABB, x first on the whole table
        a = self.static_aabb
        qi, oi = np.nonzero(
            (lo[:, None, 0] <= a[None, :, 1, 0]) & (hi[:, None, 0] >= a[None, :, 0, 0])
        )
        keep = np.all((lo[qi, 1:] <= a[oi, 1, 1:]) & (hi[qi, 1:] >= a[oi, 0, 1:]), axis=1)
        qi, oi = qi[keep], oi[keep]
        rows = self.static_rows[oi]
        ids = self.static_ids[oi]
        vel = np.zeros((len(qi), 3))
        if len(self.dynamic_ids):
            centre, velocity = self.dynamic_state(times)  # (T, D, 3)
            half = self.dynamic_half
            team = np.arange(len(q)) // m
            c = centre[team]  # (TM, D, 3)
            near = np.all((lo[:, None, :] <= c + half) & (hi[:, None, :] >= c - half), axis=2)
            dq, dj = np.nonzero(near)
            drows = self.dynamic_rows[dj].copy()
            drows[:, 1:4] = centre[team[dq], dj]
            qi = np.concatenate([qi, dq])
            rows = np.concatenate([rows, drows])
            ids = np.concatenate([ids, self.dynamic_ids[dj]])
            vel = np.concatenate([vel, velocity[team[dq], dj]])
        return qi, rows, ids, vel


def merge_hits(a: ObstacleHits, b: ObstacleHits, k: int) -> ObstacleHits:
    """The ``k`` nearest of two :class:`ObstacleHits` of the same points (shapes, meshes)."""
    dist = np.concatenate([a.distance, b.distance], axis=-1)
    order = np.argsort(dist, axis=-1, kind="stable")[..., :k]
    pick = np.take_along_axis

    def vec(x: FloatArray, y: FloatArray) -> FloatArray:
        both = np.concatenate([x, y], axis=-2)
        return pick(both, order[..., None], axis=-2)

    return ObstacleHits(
        pick(dist, order, axis=-1), vec(a.point, b.point), vec(a.normal, b.normal),
        pick(np.concatenate([a.obstacle_id, b.obstacle_id], axis=-1), order, axis=-1),
        vec(a.velocity, b.velocity),
    )  # fmt: skip


__all__ = ["ObstacleHits", "ShapeTable", "merge_hits"]
