"""What the UAVs sense each step: obstacles within the sensing radius, each other, collisions,
leaving the map and (optionally) lidar (docs/model.md §1.3).

:func:`sense` is one batched query of the collision world for the N UAVs and the virtual
leader, and pure array arithmetic for the rest; it returns a typed :class:`Sensing`. It
knows no reward and no observation layout.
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


def sense(
    world: World,
    p: FloatArray,
    leader_p: FloatArray,
    alive: BoolArray,
    *,
    r_u: float,
    k: int,
    delta_safe: float,
    r_s: float,
    lost_box: tuple[FloatArray, FloatArray],
    lidar_rays: FloatArray | None = None,
    off_diagonal: BoolArray | None = None,
) -> Sensing:
    """Sense obstacles, neighbours, collisions and the map edge for every UAV.

    Args:
        world: the collision world (queried once for the N + 1 points, and for lidar).
        p: (N, 3) UAV positions, m, world frame (finite float64).
        leader_p: (3,) virtual-leader position, m.
        alive: (N,) bool, the UAVs still flying; the others are nobody's neighbour and
            neither collide nor get lost.
        r_u: sensing radius, m.
        k: obstacle slots per point, ≥ 1.
        delta_safe: obstacle safety distance, m.
        r_s: inter-UAV safety distance, m.
        lost_box: ``(lo, hi)``, (3,) each: a UAV outside it is lost, m.
        lidar_rays: (n_rays, 3) ray vectors (direction × range), m, or None for no lidar.
        off_diagonal: the (N, N) ``~eye`` mask, if the caller keeps one.

    Returns:
        The step's :class:`Sensing`.
    """
    n = p.shape[0]
    if off_diagonal is None:
        off_diagonal = ~np.eye(n, dtype=bool)
    every = bool(alive.all())
    hits = world.nearby_obstacles(np.concatenate([p, leader_p[None, :]]), r_u, k)
    dist = hits.distance
    mask = np.isfinite(dist)
    points = np.where(mask[..., None], hits.point, 0.0)
    min_obs = np.minimum(dist[:n, 0], r_u)

    diff = p[:, None, :] - p[None, :, :]
    dmat = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
    pair_ok = off_diagonal if every else off_diagonal & alive & alive[:, None]
    min_nb = np.where(pair_ok, dmat, np.inf).min(axis=1)
    collided = alive & ((min_obs < delta_safe) | (min_nb < r_s))
    lo, hi = lost_box
    lost = alive & ((p < lo) | (p > hi)).any(axis=1)

    lidar = None
    if lidar_rays is not None:
        n_rays = len(lidar_rays)
        origins = np.repeat(p, n_rays, axis=0)
        ends = origins + np.tile(lidar_rays, (n, 1))
        lidar = world.ray_cast(origins, ends).fraction.reshape(n, n_rays)
    return Sensing(points, hits.velocity, mask, min_obs, min_nb, collided, lost, lidar)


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


def stack_sensing(sensings: list[Sensing]) -> Sensing:
    """The sensings of B teams as one :class:`Sensing` with a leading team axis: (B, N+1, K,
    3) points, (B, N) distances and flags, (B, N, n_rays) lidar or None."""
    rays = [s.lidar for s in sensings if s.lidar is not None]
    lidar = np.stack(rays) if rays else None
    return Sensing(
        np.stack([s.points for s in sensings]),
        np.stack([s.velocity for s in sensings]),
        np.stack([s.mask for s in sensings]),
        np.stack([s.min_obstacle for s in sensings]),
        np.stack([s.min_neighbour for s in sensings]),
        np.stack([s.collided for s in sensings]),
        np.stack([s.lost for s in sensings]),
        lidar,
    )


__all__ = ["Sensing", "lidar_directions", "sense", "stack_sensing"]
