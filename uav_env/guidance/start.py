"""Start states that cannot be silently wrong: every UAV starts inside the map and at least
``δ_safe`` from every obstacle, or the reset fails naming the UAV and the obstacle.

:func:`check_start` checks given positions (the scene's own formation, ``reset(options=
{"positions": ...})``). :func:`place_formation` places generated slots (a formation of
another size than the scene's, or another shape) by a fixed rule, trying in order:

1. the slots as generated, then with the spacing shrunk to 3/4 and 1/2 of it;
2. the same three, rotated so that the formation's +x axis points along the global path's
   first segment (the formations of :mod:`uav_env.control.formation` open towards −x, behind
   the lead);
3. each generated slot in turn takes the free point nearest to it of a grid of
   :data:`GRID_SPACING` around the lead position, inside the map (the formation forms up in
   flight);

and takes the first arrangement whose every position is free. The desired offsets ``d_i``
of the formation are the arrangement's (shrunk, rotated) slots, or for the file the
generated slots (the grid keeps them too).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from uav_env.control.formation import rotate_offsets
from uav_env.sim.world import World

FloatArray = npt.NDArray[np.float64]

#: spacing factors tried for generated slots, in order
SHRINK = (1.0, 0.75, 0.5)
#: spacing of the fall-back grid of start points, m (well above any r_s)
GRID_SPACING = 1.0


def first_blocked(world: World, points: FloatArray, margin: float) -> tuple[int, str] | None:
    """The first of ``points`` that is outside the map box or closer than ``margin`` to an
    obstacle, with the reason; ``None`` when all are free.

    Args:
        world: the collision world (its scene's bounds).
        points: (N, 3) positions, m.
        margin: least clearance, m (``safety.delta_safe``).
    """
    scene = world.scene
    lo = np.asarray(scene.bounds_min, dtype=np.float64)
    hi = np.asarray(scene.bounds_max, dtype=np.float64)
    outside = np.any((points < lo) | (points > hi), axis=1)
    hits = world.closest_obstacles(points, margin + 1e-9)
    close = hits.distance < margin
    for i in range(len(points)):
        if outside[i]:
            return i, f"outside the map {lo.tolist()}..{hi.tolist()}"
        if close[i]:
            o = int(hits.obstacle_id[i])
            kind = "static" if o < len(scene.static) else "dynamic"
            index = o if o < len(scene.static) else o - len(scene.static)
            return i, (
                f"{hits.distance[i]:.2f} m from obstacle {kind}[{index}] "
                f"(less than safety.delta_safe = {margin} m)"
            )
    return None


def check_start(world: World, points: FloatArray, margin: float, what: str) -> None:
    """Raise unless every start position is free (:func:`first_blocked`).

    Raises:
        ValueError: ``"<what>[i]: <position> is <reason>"``.
    """
    blocked = first_blocked(world, points, margin)
    if blocked is not None:
        i, why = blocked
        raise ValueError(f"{what}[{i}]: {np.round(points[i], 3).tolist()} is {why}")


def place_formation(
    world: World, lead: FloatArray, offsets: FloatArray, path: FloatArray, margin: float
) -> tuple[FloatArray, FloatArray]:
    """Free start positions for generated formation slots, by the rule of the module doc.

    Args:
        world: the collision world.
        lead: (3,) the lead UAV's start position (U1's slot), m.
        offsets: (N, 3) the generated slots relative to the lead, m.
        path: (K, 3) the global path (its first segment gives the heading), m.
        margin: least clearance, m.

    Returns:
        ``(positions, offsets)``, each (N, 3), m.

    Raises:
        ValueError: the lead position itself is blocked, or no arrangement is free (names
            the UAV and the obstacle of the last one tried).
    """
    check_start(world, lead[None, :], margin, "formation lead position")
    heading = path[1] - path[0] if len(path) > 1 else np.array([1.0, 0.0, 0.0])
    yaw = math.atan2(float(heading[1]), float(heading[0]))
    last = ""
    for rotate in (False, True):
        for k in SHRINK:
            d = offsets * k
            if rotate:
                d = rotate_offsets(d, yaw)
            p = lead + d
            blocked = first_blocked(world, p, margin)
            if blocked is None:
                return p, d
            last = f"UAV {blocked[0]}: {blocked[1]}"
    grid = _grid_placement(world, lead, offsets, margin)
    if grid is not None:
        return grid, offsets
    raise ValueError(
        f"no free start for {len(offsets)} UAVs at {lead.tolist()}: the slots (shrunk to "
        f"{SHRINK[-1]:g}, rotated) are blocked (last: {last}) and the map has no free "
        f"grid points near the lead for them"
    )


def _grid_placement(
    world: World, lead: FloatArray, offsets: FloatArray, margin: float
) -> FloatArray | None:
    """Each slot in order takes the free grid point nearest to it (the lead keeps its own
    position); ``None`` when the grid runs out of free points."""
    scene = world.scene
    lo = np.asarray(scene.bounds_min, dtype=np.float64)
    hi = np.asarray(scene.bounds_max, dtype=np.float64)
    reach = float(np.abs(offsets).max()) + 2.0 * GRID_SPACING
    axes = [
        np.arange(max(lo[k], lead[k] - reach), min(hi[k], lead[k] + reach) + 1e-9, GRID_SPACING)
        for k in range(3)
    ]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    free = world.closest_obstacles(grid, margin + 1e-9).distance >= margin
    cand = grid[free]
    out = np.empty_like(offsets)
    # each candidate's distance to the nearest point taken so far (the lead, then the slots
    # placed), kept up to date as points are taken: O(N·C), not O(N²·C)
    gap = np.linalg.norm(cand - lead, axis=1)
    for i, d in enumerate(offsets):
        if i == 0 and not d.any():
            out[0] = lead
            continue
        if len(cand) == 0:
            return None
        ok = gap >= GRID_SPACING - 1e-9
        if not ok.any():
            return None
        want = lead + d
        j = int(np.flatnonzero(ok)[np.argmin(np.linalg.norm(cand[ok] - want, axis=1))])
        out[i] = cand[j]
        gap = np.minimum(gap, np.linalg.norm(cand - cand[j], axis=1))
    return out


__all__ = ["GRID_SPACING", "SHRINK", "check_start", "first_blocked", "place_formation"]
