"""Planning fixtures: small box scenes with their PyBullet worlds and analytic checks."""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np
import numpy.typing as npt
import pytest

from uav_env.planning.base import PlanningProblem
from uav_env.scenario.scene import Box, Formation, Scene
from uav_env.sim.geometry import box_signed_distance
from uav_env.sim.world import World

FloatArray = npt.NDArray[np.float64]
Vec3 = tuple[float, float, float]


def box_scene(
    name: str, lo: Vec3, hi: Vec3, start: Vec3, goal: Vec3, boxes: tuple[Box, ...]
) -> Scene:
    """A static scene of axis-aligned or yawed boxes."""
    return Scene(
        name=name,
        bounds_min=lo,
        bounds_max=hi,
        start=start,
        goal=goal,
        formation=Formation((start,), ((0.0, 0.0, 0.0),)),
        static=boxes,
    )


def wall_scene() -> Scene:
    """40 × 20 × 10 m: a full-height wall at x = 20 with a 4 m gap (y ∈ [12, 16]), a block
    on each side of it. Straight line start → goal is blocked."""
    boxes = (
        Box((20.0, 6.0, 5.0), (1.0, 12.0, 10.0)),  # y ∈ [0, 12]
        Box((20.0, 18.0, 5.0), (1.0, 4.0, 10.0)),  # y ∈ [16, 20]
        Box((10.0, 10.0, 3.0), (3.0, 3.0, 6.0)),
        Box((30.0, 12.0, 5.0), (2.0, 4.0, 10.0), 0.4),
    )
    return box_scene("wall", (0, 0, 0), (40, 20, 10), (2, 10, 3), (38, 10, 3), boxes)


def enclosed_scene() -> Scene:
    """The goal sits inside a closed hollow box (inner cube 4 m wide): unreachable."""
    c = np.array([30.0, 10.0, 5.0])
    t, inner = 0.5, 4.0
    outer = inner + 2 * t
    slabs = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            centre = c.copy()
            centre[axis] += sign * (inner / 2 + t / 2)
            size = [outer, outer, outer]
            size[axis] = t
            slabs.append(Box(tuple(centre.tolist()), tuple(size)))  # type: ignore[arg-type]
    return box_scene(
        "enclosed",
        (0, 0, 0),
        (40, 20, 10),
        (2, 10, 3),
        tuple(c.tolist()),
        tuple(slabs),
    )


def wide_scene() -> Scene:
    """100 × 100 × 20 m with start and goal 20 m apart in the middle, a wall between them:
    the start–goal region is small compared with the map (where focused sampling pays)."""
    boxes = (Box((50.0, 50.0, 10.0), (2.0, 12.0, 20.0)),)
    return box_scene("wide", (0, 0, 0), (100, 100, 20), (40, 50, 8), (60, 50, 8), boxes)


@pytest.fixture(scope="session")
def wall_world() -> Iterator[World]:
    w = World(wall_scene())
    yield w
    w.close()


@pytest.fixture(scope="session")
def wall_problem(wall_world: World) -> PlanningProblem:
    return PlanningProblem.from_world(wall_world)


@pytest.fixture(scope="session")
def enclosed_problem() -> Iterator[PlanningProblem]:
    w = World(enclosed_scene())
    yield PlanningProblem.from_world(w)
    w.close()


@pytest.fixture(scope="session")
def wide_problem() -> Iterator[PlanningProblem]:
    w = World(wide_scene())
    yield PlanningProblem.from_world(w)
    w.close()


def analytic_path_clearance(scene: Scene, path: FloatArray, spacing: float = 0.05) -> float:
    """Smallest analytic signed distance from points sampled along ``path`` to the boxes, m."""
    pts = [path[:1]]
    for a, b in itertools.pairwise(path):
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / spacing)) + 1)
        pts.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
    p = np.concatenate(pts)
    d = [
        box_signed_distance(p, s.center, s.size, s.yaw) for s in scene.static if isinstance(s, Box)
    ]
    return float(np.min(d))


def first_solution_iteration(trace: FloatArray, cap: int) -> int:
    """1-based iteration of the first finite best cost, ``cap + 1`` if none."""
    f = np.flatnonzero(np.isfinite(trace))
    return int(f[0]) + 1 if f.size else cap + 1
