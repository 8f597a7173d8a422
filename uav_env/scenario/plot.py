"""Draw a scene with matplotlib: a top view and a 3D view (headless, Agg-safe).

These functions draw onto axes they are given and never call ``show()``; callers decide where
the figure goes. Planner paths, trees and trajectories are drawn on top by other modules.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uav_env.scenario.scene import Box, Cylinder, Mesh, Scene
from uav_env.sim.geometry import read_obj_vertices_faces, yaw_matrix

STATIC_COLOUR = "#8c8c8c"
DYNAMIC_COLOUR = "#d62728"


def _box_corners(center: Any, size: Any, yaw: float) -> np.ndarray:
    """(8, 3) corners of a yawed box, m."""
    h = 0.5 * np.asarray(size, dtype=float)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return np.asarray(center, dtype=float) + (signs * h) @ yaw_matrix(yaw).T


def draw_scene_top(
    ax: Any,
    scene: Scene,
    *,
    t: float = 0.0,
    show_mission: bool = True,
    track_horizon: float = 200.0,
) -> None:
    """Draw the scene seen from above (x right, y up) on a 2D matplotlib axes.

    Dynamic obstacles are drawn at time ``t`` with a dashed track of their centre over the
    next ``track_horizon`` seconds (so movers that start outside the map still show).

    Args:
        ax: a matplotlib ``Axes``.
        scene: the scene.
        t: time at which dynamic obstacles are drawn, s.
        show_mission: mark the start, the goal and the formation.
        track_horizon: how far ahead the tracks of dynamic obstacles go, s.
    """
    from matplotlib.patches import Circle, Polygon

    def patch(shape: Box | Cylinder, center: Any, colour: str, alpha: float) -> None:
        if isinstance(shape, Box):
            c = _box_corners(center, shape.size, shape.yaw)[[0, 2, 6, 4], :2]
            ax.add_patch(Polygon(c, closed=True, fc=colour, ec="k", lw=0.4, alpha=alpha))
        else:
            ax.add_patch(
                Circle(tuple(center[:2]), shape.radius, fc=colour, ec="k", lw=0.4, alpha=alpha)
            )

    for s in sorted(scene.static, key=lambda s: _top(s)):
        if isinstance(s, Mesh):
            v, f = read_obj_vertices_faces(str(s.path))
            v = v * np.asarray(s.scale) + np.asarray(s.position)
            for tri in v[f][:, :, :2]:
                ax.add_patch(Polygon(tri, closed=True, fc=STATIC_COLOUR, ec="none", alpha=0.5))
        else:
            shade = 0.35 + 0.6 * min(_top(s) / max(scene.bounds_max[2], 1e-9), 1.0)
            patch(s, np.asarray(s.center), str(1.0 - shade * 0.8), 0.9)
    for d in scene.dynamic:
        c, v = d.state_at(t, scene.bounds_min, scene.bounds_max)
        patch(d.shape, c, DYNAMIC_COLOUR, 0.6)
        track = np.array(
            [
                d.state_at(tk, scene.bounds_min, scene.bounds_max)[0]
                for tk in np.linspace(t, t + track_horizon, 101)
            ]
        )
        ax.plot(track[:, 0], track[:, 1], "--", color=DYNAMIC_COLOUR, lw=1.0)
        ax.arrow(c[0], c[1], 5 * v[0], 5 * v[1], width=0.3, color=DYNAMIC_COLOUR)
    if show_mission:
        f = np.asarray(scene.formation.positions)
        ax.plot(f[:, 0], f[:, 1], "^", color="#1f77b4", ms=4, label="formation")
        ax.plot(*scene.start[:2], "go", ms=7, label="start")
        ax.plot(*scene.goal[:2], "r*", ms=11, label="goal")
    lo, hi = scene.bounds_min, scene.bounds_max
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _top(s: Box | Cylinder | Mesh) -> float:
    """Height of the top of a shape, m (meshes: their position's z)."""
    if isinstance(s, Box):
        return float(s.center[2] + 0.5 * s.size[2])
    if isinstance(s, Cylinder):
        return float(s.center[2] + 0.5 * s.height)
    return float(s.position[2])


def draw_scene_3d(ax: Any, scene: Scene, *, t: float = 0.0, show_mission: bool = True) -> None:
    """Draw the scene in 3D on a matplotlib ``Axes3D``.

    Args:
        ax: an axes made with ``projection="3d"``.
        scene: the scene.
        t: time at which dynamic obstacles are drawn, s.
        show_mission: mark the start, the goal and the formation.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    faces_idx = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    polys: list[np.ndarray] = []
    colours: list[str] = []

    def add(shape: Box | Cylinder, center: np.ndarray, colour: str) -> None:
        if isinstance(shape, Box):
            c = _box_corners(center, shape.size, shape.yaw)
            polys.extend(c[list(f)] for f in faces_idx)
            colours.extend([colour] * 6)
        else:
            ang = np.linspace(0, 2 * np.pi, 17)
            ring = np.stack([np.cos(ang), np.sin(ang)], axis=1) * shape.radius + center[:2]
            z0, z1 = center[2] - 0.5 * shape.height, center[2] + 0.5 * shape.height
            for k in range(16):
                a, b = ring[k], ring[k + 1]
                polys.append(np.array([[*a, z0], [*b, z0], [*b, z1], [*a, z1]]))
                colours.append(colour)
            polys.append(np.column_stack([ring, np.full(17, z1)]))
            colours.append(colour)

    for s in scene.static:
        if isinstance(s, Mesh):
            v, f = read_obj_vertices_faces(str(s.path))
            v = v * np.asarray(s.scale) + np.asarray(s.position)
            polys.extend(v[f])
            colours.extend([STATIC_COLOUR] * len(f))
        else:
            add(s, np.asarray(s.center, dtype=float), STATIC_COLOUR)
    for d in scene.dynamic:
        add(d.shape, d.state_at(t, scene.bounds_min, scene.bounds_max)[0], DYNAMIC_COLOUR)
    # autolim=False: the limits are the map's (set below); matplotlib's autoscale reads the
    # padding of ragged polygon lists (quads beside 17-gon cylinder tops) as data and
    # overflowed on uninitialised values
    ax.add_collection3d(
        Poly3DCollection(polys, facecolors=colours, edgecolors="k", linewidths=0.1, alpha=0.45),
        autolim=False,
    )
    if show_mission:
        f = np.asarray(scene.formation.positions)
        ax.scatter(f[:, 0], f[:, 1], f[:, 2], marker="^", color="#1f77b4", s=10)
        ax.scatter(*scene.start, color="g", s=30)
        ax.scatter(*scene.goal, color="r", marker="*", s=60)
    lo, hi = scene.bounds_min, scene.bounds_max
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(float(b - a) for a, b in zip(lo, hi, strict=True)))
    ax.set_zticks(np.linspace(lo[2], hi[2], 3))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
