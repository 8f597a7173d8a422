"""Draw a scene with matplotlib: a top view and a 3D view (headless, Agg-safe).

These functions draw onto axes they are given and never call ``show()``; callers decide where
the figure goes. They draw only what meets the map bounds, with one collection for all static
obstacles, so the top view of a 5,000-building city takes well under a second. Planner paths,
trees and trajectories are drawn on top by other modules.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uav_env.scenario.occupancy import mesh_triangles, shape_aabb
from uav_env.scenario.reachability import Reachability
from uav_env.scenario.scene import Box, Cylinder, Mesh, Scene
from uav_env.sim.geometry import yaw_matrix

STATIC_COLOUR = "#8c8c8c"
DYNAMIC_COLOUR = "#d62728"


def _box_corners(center: Any, size: Any, yaw: float) -> np.ndarray:
    """(8, 3) corners of a yawed box, m."""
    h = 0.5 * np.asarray(size, dtype=float)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return np.asarray(center, dtype=float) + (signs * h) @ yaw_matrix(yaw).T


def _inside(aabb: np.ndarray, scene: Scene, dims: int) -> bool:
    """Whether an axis-aligned box (2, 3) meets the map box on its first ``dims`` axes."""
    lo, hi = np.asarray(scene.bounds_min), np.asarray(scene.bounds_max)
    return bool(np.all(aabb[1, :dims] >= lo[:dims]) and np.all(aabb[0, :dims] <= hi[:dims]))


def _outline(shape: Box | Cylinder, center: np.ndarray) -> np.ndarray:
    """(K, 2) top-view outline of a box (its 4 corners) or a cylinder (a 24-gon), m."""
    if isinstance(shape, Box):
        return _box_corners(center, shape.size, shape.yaw)[[0, 2, 6, 4], :2]
    ang = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False)
    return np.stack([np.cos(ang), np.sin(ang)], axis=1) * shape.radius + center[:2]


def _roof(triangles: np.ndarray) -> np.ndarray:
    """(F', 3, 2) top view of a mesh: its upward-facing triangles, which cover its outline."""
    normal = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    up = triangles[normal[:, 2] > 1e-12]
    return up[:, :, :2] if len(up) else triangles[:, :, :2]


def draw_scene_top(
    ax: Any,
    scene: Scene,
    *,
    t: float = 0.0,
    show_mission: bool = True,
    track_horizon: float = 200.0,
) -> None:
    """Draw the scene seen from above (x right, y up) on a 2D matplotlib axes.

    Only what meets the map bounds is drawn, the static obstacles as one collection (taller
    ones darker and on top; a mesh by its upward-facing triangles). Dynamic obstacles are
    drawn at time ``t`` with a dashed track of their centre over the next ``track_horizon``
    seconds (so movers that start outside the map still show).

    Args:
        ax: a matplotlib ``Axes``.
        scene: the scene.
        t: time at which dynamic obstacles are drawn, s.
        show_mission: mark the start, the goal and the formation.
        track_horizon: how far ahead the tracks of dynamic obstacles go, s.
    """
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Circle, Polygon

    def patch(shape: Box | Cylinder, center: Any, colour: str, alpha: float) -> None:
        if isinstance(shape, Box):
            c = _box_corners(center, shape.size, shape.yaw)[[0, 2, 6, 4], :2]
            ax.add_patch(Polygon(c, closed=True, fc=colour, ec="k", lw=0.4, alpha=alpha))
        else:
            ax.add_patch(
                Circle(tuple(center[:2]), shape.radius, fc=colour, ec="k", lw=0.4, alpha=alpha)
            )

    ceiling = max(float(scene.bounds_max[2]), 1e-9)
    polys: list[np.ndarray] = []
    tops: list[float] = []
    outlined: list[bool] = []
    for s in scene.static:
        box = shape_aabb(s)
        if not _inside(box, scene, 2):
            continue
        if isinstance(s, Mesh):
            roof = _roof(mesh_triangles(s))
            polys.extend(roof)
            tops.extend([float(box[1, 2])] * len(roof))
            outlined.extend([False] * len(roof))
        else:
            polys.append(_outline(s, np.asarray(s.center, dtype=float)))
            tops.append(float(box[1, 2]))
            outlined.append(True)
    if polys:
        order = np.argsort(np.asarray(tops), kind="stable")
        shade = 0.35 + 0.6 * np.minimum(np.asarray(tops)[order] / ceiling, 1.0)
        grey = 1.0 - 0.8 * shade
        faces = np.column_stack([grey, grey, grey, np.full(len(order), 0.9)])
        edges = np.where(np.asarray(outlined)[order][:, None], [[0.0, 0.0, 0.0, 1.0]], faces)
        ax.add_collection(
            PolyCollection(
                [polys[i] for i in order], facecolors=faces, edgecolors=edges, linewidths=0.4
            ),
            autolim=False,
        )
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


def draw_reachability(ax: Any, report: Reachability) -> None:
    """Draw a proved disconnection on a top view: the enclosed end's free region (green),
    the obstacles closing it off (red, cells of the grid that proved it) and their box
    (dashed).

    Args:
        ax: a matplotlib ``Axes`` holding the scene's top view (:func:`draw_scene_top`).
        report: a :func:`~uav_env.scenario.reachability.reachability` report; nothing is drawn
            unless its status is ``disconnected``.
    """
    if report.status != "disconnected" or report.region_xy.size == 0:
        return
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Rectangle

    lo = report.origin - 0.5 * report.step
    n = report.region_xy.shape
    extent = (lo[0], lo[0] + n[0] * report.step[0], lo[1], lo[1] + n[1] * report.step[1])
    layer = np.where(report.blocking_xy, 2.0, np.where(report.region_xy, 1.0, np.nan))
    ax.imshow(
        layer.T, origin="lower", extent=extent, cmap=ListedColormap(["#2ca02c", "#d62728"]),
        vmin=1.0, vmax=2.0, alpha=0.45, interpolation="nearest", zorder=3,
    )  # fmt: skip
    if report.blocking_min is not None and report.blocking_max is not None:
        (x0, y0, _), (x1, y1, _) = report.blocking_min, report.blocking_max
        ax.add_patch(
            Rectangle(
                (x0, y0), x1 - x0, y1 - y0, fill=False, ec="#d62728", lw=1.5, ls="--", zorder=4
            )
        )
    ax.set_title(f"the {report.enclosed}'s free region (green), closed off at {report.margin:g} m")
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])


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
        if not _inside(shape_aabb(s), scene, 3):
            continue
        if isinstance(s, Mesh):
            tris = mesh_triangles(s)
            polys.extend(tris)
            colours.extend([STATIC_COLOUR] * len(tris))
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
