"""Drawing large scenes (issue #12 §1): only what meets the map bounds is drawn, and the
static obstacles are one collection whatever their number (not one artist per obstacle)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure

from uav_env.scenario.footprints import prism_triangles, write_obj
from uav_env.scenario.plot import draw_scene_3d, draw_scene_top
from uav_env.scenario.scene import Box, Cylinder, Formation, Mesh, Scene

TOP = (100.0, 50.0, 20.0)


def city(inside: int, outside: int, *extra: Box | Cylinder | Mesh) -> Scene:
    """A 100 m x 50 m x 20 m map with ``inside`` boxes (x < 90) and ``outside`` boxes and
    cylinders beyond x = 120 (wholly outside the map), then ``extra``."""
    rng = np.random.default_rng(0)
    static: list[Box | Cylinder | Mesh] = []
    for i in range(inside):
        x, y = rng.uniform([5.0, 5.0], [90.0, 45.0])
        yaw = float(rng.uniform(0, np.pi)) if i % 2 else 0.0
        static.append(Box(center=(float(x), float(y), 5.0), size=(2.0, 3.0, 10.0), yaw=yaw))
    for i in range(outside):
        x, y = rng.uniform([120.0, 0.0], [300.0, 50.0])
        if i % 2:
            static.append(Cylinder(center=(float(x), float(y), 5.0), radius=1.0, height=10.0))
        else:
            static.append(Box(center=(float(x), float(y), 5.0), size=(2.0, 3.0, 10.0)))
    static.extend(extra)
    start, goal = (1.0, 1.0, 5.0), (99.0, 49.0, 5.0)
    return Scene(
        name="plot",
        bounds_min=(0.0, 0.0, 0.0),
        bounds_max=TOP,
        start=start,
        goal=goal,
        formation=Formation((start,), ((0.0, 0.0, 0.0),)),
        static=tuple(static),
    )


def top_view(scene: Scene) -> Any:
    """The axes of a figure (no pyplot, no backend: headless) with the scene's top view."""
    ax = Figure().add_subplot()
    draw_scene_top(ax, scene, show_mission=False)
    return ax


def obstacle_collection(ax: Any) -> PolyCollection:
    (coll,) = [c for c in ax.collections if isinstance(c, PolyCollection)]
    return coll


@pytest.mark.parametrize(("inside", "outside"), [(3, 0), (40, 0), (40, 400), (400, 40)])
def test_the_top_view_draws_what_is_inside_as_one_collection(inside: int, outside: int) -> None:
    ax = top_view(city(inside, outside))
    # one artist for all obstacles, however many; no patch per obstacle
    assert len(ax.collections) == 1 and len(ax.patches) == 0 and len(ax.lines) == 0
    paths = obstacle_collection(ax).get_paths()
    assert len(paths) == inside  # the obstacles outside the bounds are absent
    for path in paths:
        xy = path.vertices
        assert xy[:, 0].max() < 100.0 and xy[:, 1].min() > 0.0 and xy[:, 1].max() < 50.0


def test_a_mesh_is_drawn_by_its_roof_in_the_same_collection(tmp_path: Path) -> None:
    from shapely.geometry import Polygon

    ell = Polygon([(10, 10), (30, 10), (30, 20), (20, 20), (20, 30), (10, 30)])
    inside, outside = tmp_path / "in.obj", tmp_path / "out.obj"
    write_obj(inside, prism_triangles(ell, 0.0, 12.0))
    write_obj(outside, prism_triangles(ell, 0.0, 12.0) + np.array([200.0, 0.0, 0.0]))
    ax = top_view(city(5, 5, Mesh(path=inside), Mesh(path=outside)))
    assert len(ax.collections) == 1 and len(ax.patches) == 0
    paths = obstacle_collection(ax).get_paths()
    # the inside mesh's roof: the triangles of the L, covering it exactly; the outside mesh
    # (x ≥ 210) is absent, and so are its triangles
    tris = [p.vertices for p in paths if len(np.unique(p.vertices, axis=0)) == 3]
    assert len(paths) == 5 + len(tris)
    assert sum(Polygon(np.unique(v, axis=0)).convex_hull.area for v in tris) == pytest.approx(
        ell.area
    )
    assert all(v[:, 0].min() >= 10.0 - 1e-9 and v[:, 0].max() <= 30.0 + 1e-9 for v in tris)


def test_the_3d_view_draws_what_is_inside_as_one_collection() -> None:
    counts = []
    for inside, outside in ((10, 0), (10, 300), (100, 0)):
        fig = Figure()
        FigureCanvasAgg(fig)
        ax = fig.add_subplot(projection="3d")
        draw_scene_3d(ax, city(inside, outside), show_mission=False)
        fig.canvas.draw()  # a 3D collection's (projected) paths are made when it is drawn
        (coll,) = ax.collections
        counts.append((len(ax.collections), len(coll.get_paths())))
    # 6 faces per box; the 300 outside add nothing
    assert counts == [(1, 60), (1, 60), (1, 600)]
