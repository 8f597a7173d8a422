"""What the UAVs sense each step: obstacles within the sensing radius, each other, collisions,
leaving the map and (optionally) lidar (docs/model.md §1.3).

The collision world answers which obstacles are near (:meth:`World.nearby_obstacles
<uav_env.sim.world.World.nearby_obstacles>`, or the analytic
:meth:`~uav_env.sim.world.World.nearby_obstacles_at`) and what lidar sees
(:func:`ray_lidar`); :func:`sense_hits` is the pure array arithmetic for the rest, for B
teams at once, and returns a typed :class:`Sensing`. It knows no reward and no observation
layout.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from uav_env.sim.world import World

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


class Sensing(NamedTuple):
    """One step's sensing of N UAVs (rows 0..N−1) and the virtual leader (row N).

    Obstacle slots hold the K nearest obstacles within the sensing radius, one closest
    surface point each, nearest first; empty slots are masked.

    Attributes:
        points: (N+1, K, 3) closest obstacle points, m, world frame (0 where masked: every
            entry is finite).
        velocity: (N+1, K, 3) those obstacles' velocities, m/s (0 where masked).
        mask: (N+1, K) bool, True where a slot holds an obstacle.
        min_obstacle: (N,) distance to the nearest obstacle surface, m, capped at the sensing
            radius (negative inside an obstacle).
        min_neighbour: (N,) distance to the nearest other flying UAV, m (``inf`` if none).
        collided: (N,) bool: a flying UAV closer than ``delta_safe`` to an obstacle or than
            ``r_s`` to another flying UAV.
        lost: (N,) bool: a flying UAV outside the lost box.
        lidar: (N, n_rays) hit fractions in [0, 1] (1: nothing within range), or None.
    """

    points: FloatArray
    velocity: FloatArray
    mask: BoolArray
    min_obstacle: FloatArray
    min_neighbour: FloatArray
    collided: BoolArray
    lost: BoolArray
    lidar: FloatArray | None


def ray_lidar(world: World, p: FloatArray, lidar_rays: FloatArray) -> FloatArray:
    """(N, n_rays) lidar hit fractions of the (N, 3) UAVs along the (n_rays, 3) ray vectors."""
    n, n_rays = len(p), len(lidar_rays)
    origins = np.repeat(p, n_rays, axis=0)
    ends = origins + np.tile(lidar_rays, (n, 1))
    return world.ray_cast(origins, ends).fraction.reshape(n, n_rays)


def sense_hits(
    distance: FloatArray,
    point: FloatArray,
    velocity: FloatArray,
    p: FloatArray,
    alive: BoolArray,
    *,
    r_u: float,
    delta_safe: float,
    r_s: float,
    lost_lo: FloatArray,
    lost_hi: FloatArray,
    off_diagonal: BoolArray | None = None,
    lidar: FloatArray | None = None,
) -> Sensing:
    """The :class:`Sensing` of B teams at once from the world's answers (no world query).

    Args:
        distance: (B, N+1, K) obstacle distances of each team's N UAVs and its leader
            (:meth:`World.nearby_obstacles`: nearest first, ``inf`` where none), m.
        point: (B, N+1, K, 3) their closest points, m (NaN where none).
        velocity: (B, N+1, K, 3) their obstacles' velocities, m/s.
        p: (B, N, 3) UAV positions, m.
        alive: (B, N) bool, the UAVs still flying.
        r_u: sensing radius, m.
        delta_safe: obstacle safety distance, m.
        r_s: inter-UAV safety distance, m.
        lost_lo, lost_hi: (B, 3) each team's lost box, m.
        off_diagonal: the (N, N) ``~eye`` mask, if the caller keeps one.
        lidar: (B, N, n_rays) hit fractions, or None.

    Returns:
        A :class:`Sensing` whose arrays carry the leading team axis B.
    """
    n = p.shape[1]
    if off_diagonal is None:
        off_diagonal = ~np.eye(n, dtype=bool)
    mask = np.isfinite(distance)
    points = np.where(mask[..., None], point, 0.0)
    min_obs = np.minimum(distance[:, :n, 0], r_u)
    diff = p[:, :, None, :] - p[:, None, :, :]
    dmat = np.sqrt(np.einsum("bijk,bijk->bij", diff, diff))
    pair_ok = off_diagonal & alive[:, None, :] & alive[:, :, None]
    min_nb = np.where(pair_ok, dmat, np.inf).min(axis=2)
    collided = alive & ((min_obs < delta_safe) | (min_nb < r_s))
    lost = alive & ((p < lost_lo[:, None, :]) | (p > lost_hi[:, None, :])).any(axis=2)
    return Sensing(points, velocity, mask, min_obs, min_nb, collided, lost, lidar)


def _indexed(sensed: Sensing, key: int | None) -> Sensing:
    """Every array of ``sensed`` indexed by ``key`` (views)."""
    s = sensed
    return Sensing(
        s.points[key], s.velocity[key], s.mask[key], s.min_obstacle[key], s.min_neighbour[key],
        s.collided[key], s.lost[key], None if s.lidar is None else s.lidar[key],
    )  # fmt: skip


def as_batch(sensed: Sensing) -> Sensing:
    """One team's :class:`Sensing` as a batch of one team (views)."""
    return _indexed(sensed, None)


def team_of(sensed: Sensing, b: int) -> Sensing:
    """Team ``b``'s :class:`Sensing` out of a batch (views)."""
    return _indexed(sensed, b)


def lidar_directions(n: int) -> FloatArray:
    """``n`` unit ray directions spread evenly over the sphere (Fibonacci lattice).

    Args:
        n: number of rays, ≥ 0.

    Returns:
        (n, 3) unit vectors, world frame.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n: expected an integer ≥ 0, got {n!r}")
    i = np.arange(n, dtype=np.float64) + 0.5
    z = 1.0 - 2.0 * i / max(n, 1)
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i  # golden angle
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


__all__ = [
    "Sensing",
    "as_batch",
    "lidar_directions",
    "ray_lidar",
    "sense_hits",
    "team_of",
]
