"""Occupancy grids, connectivity and grid shortest paths against hand-computed values."""

from __future__ import annotations

import heapq
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from uav_env.scenario import occupancy as oc
from uav_env.scenario.scene import Box, Cylinder, DynamicObstacle, Formation, Mesh, Scene
from uav_env.sim.geometry import box_signed_distance

SQ2, SQ3 = math.sqrt(2.0), math.sqrt(3.0)


def scene(static=(), dynamic=(), hi=(10.0, 10.0, 10.0)) -> Scene:  # type: ignore[no-untyped-def]
    return Scene(
        name="t",
        bounds_min=(0.0, 0.0, 0.0),
        bounds_max=hi,
        start=(0.0, 0.0, 0.0),
        goal=hi,
        formation=Formation(((0.0, 0.0, 0.0),), ((0.0, 0.0, 0.0),)),
        static=tuple(static),
        dynamic=tuple(dynamic),
    )


CUBE = Box(center=(5.0, 5.0, 5.0), size=(2.0, 2.0, 2.0))  # occupies [4, 6]^3


# --- occupancy_grid ------------------------------------------------------------------------


def test_grid_is_a_lattice_over_the_closed_box() -> None:
    grid, origin = oc.occupancy_grid(scene(hi=(10.0, 6.0, 3.0)), 1.0, 0.0)
    assert grid.shape == (11, 7, 4)
    np.testing.assert_array_equal(origin, [0.0, 0.0, 0.0])
    assert not grid.any()
    assert oc.grid_shape(scene(hi=(10.0, 6.0, 3.0)), 0.4) == (26, 16, 8)


@pytest.mark.parametrize(
    ("margin", "count"),
    [
        (0.0, 1),  # only the node (5,5,5) is strictly inside; face nodes are at distance 0
        (0.5, 27),  # nodes 4..6 on every axis (distance 0 on the surface)
        (1.2, 27 + 6 * 9),  # plus the 3x3 patch at distance 1 beyond each face (edges: √2)
        (1.5, 27 + 6 * 9 + 12 * 3),  # plus the 3 nodes at distance √2 beyond each edge
    ],
)
def test_box_occupancy_counts(margin: float, count: int) -> None:
    grid, _ = oc.occupancy_grid(scene([CUBE]), 1.0, margin)
    assert int(grid.sum()) == count
    assert grid[5, 5, 5]


def test_cylinder_occupancy_matches_its_definition() -> None:
    cyl = Cylinder(center=(5.0, 5.0, 5.0), radius=2.0, height=4.0)  # z in [3, 7]
    grid, _ = oc.occupancy_grid(scene([cyl]), 1.0, 0.0)
    i, j, k = np.nonzero(grid)
    r2 = (i - 5.0) ** 2 + (j - 5.0) ** 2
    assert np.all(r2 < 4.0) and np.all((k > 3) & (k < 7))
    # in each of the layers z = 4, 5, 6 the 9 nodes with (dx, dy) in {-1, 0, 1}^2 (r ≤ √2);
    # (±2, 0) and (0, ±2) lie on the surface (distance 0, not < 0), so 9 per layer
    assert int(grid.sum()) == 27


def test_yawed_box_grid_agrees_with_signed_distance() -> None:
    box = Box(center=(5.2, 4.7, 3.1), size=(5.0, 1.5, 4.0), yaw=0.6)
    grid, origin = oc.occupancy_grid(scene([box]), 0.5, 0.8)
    idx = np.argwhere(np.ones(grid.shape, dtype=bool))
    pts = origin + 0.5 * idx
    expect = box_signed_distance(pts, box.center, box.size, box.yaw) < 0.8
    np.testing.assert_array_equal(grid.ravel(), expect)


def test_dynamic_obstacles_only_when_asked_and_at_their_time() -> None:
    mover = DynamicObstacle(
        shape=Cylinder(center=(2.0, 5.0, 5.0), radius=0.5, height=10.0), velocity=(1.0, 0.0, 0.0)
    )
    s = scene(dynamic=[mover])
    static_only, _ = oc.occupancy_grid(s, 1.0, 0.0, t=3.0)
    assert not static_only.any()
    at0, _ = oc.occupancy_grid(s, 1.0, 0.0, t=0.0, include_dynamic=True)
    at3, _ = oc.occupancy_grid(s, 1.0, 0.0, t=3.0, include_dynamic=True)
    assert set(np.argwhere(at0)[:, 0].tolist()) == {2}
    assert set(np.argwhere(at3)[:, 0].tolist()) == {5}
    np.testing.assert_allclose(oc.clearance(s, [[5.0, 7.0, 5.0]], t=3.0, include_dynamic=True), 1.5)


def test_bounce_motion_reflects_at_the_bounds() -> None:
    mover = DynamicObstacle(
        shape=Cylinder(center=(8.0, 5.0, 5.0), radius=0.4, height=10.0),
        velocity=(1.0, 0.0, 0.0),
        motion="bounce",
    )
    grid, _ = oc.occupancy_grid(scene(dynamic=[mover]), 1.0, 0.0, t=5.0, include_dynamic=True)
    assert set(np.argwhere(grid)[:, 0].tolist()) == {7}  # 8 → 10 (t = 2) → back to 7


def write_cube_obj(path: Path, lo: float, hi: float) -> Path:
    """A closed, outward-oriented cube [lo, hi]^3 as 12 triangles."""
    v = [(x, y, z) for x in (lo, hi) for y in (lo, hi) for z in (lo, hi)]
    quads = [(1, 2, 4, 3), (5, 7, 8, 6), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5), (2, 6, 8, 4)]
    lines = [f"v {x} {y} {z}" for x, y, z in v] + [f"f {a} {b} {c} {d}" for a, b, c, d in quads]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_mesh_occupancy_equals_the_same_box(tmp_path: Path) -> None:
    obj = write_cube_obj(tmp_path / "cube.obj", 0.0, 3.0)
    mesh = Mesh(path=obj, position=(2.3, 3.1, 1.7))
    box = Box(center=(3.8, 4.6, 3.2), size=(3.0, 3.0, 3.0))
    for margin in (0.0, 0.66):  # (0.7 would tie with corner distances of exactly 0.7)
        g_mesh, _ = oc.occupancy_grid(scene([mesh]), 0.5, margin)
        g_box, _ = oc.occupancy_grid(scene([box]), 0.5, margin)
        assert g_box.any()
        np.testing.assert_array_equal(g_mesh, g_box)
    rng = np.random.default_rng(3)
    pts = rng.uniform(0.0, 8.0, (300, 3))
    np.testing.assert_allclose(
        oc.clearance(scene([mesh]), pts),
        box_signed_distance(pts, box.center, box.size),
        atol=1e-9,
    )


def test_occupancy_grid_errors() -> None:
    with pytest.raises(ValueError, match="resolution"):
        oc.occupancy_grid(scene(), 0.0, 0.8)
    with pytest.raises(ValueError, match="resolution"):
        oc.occupancy_grid(scene(), math.nan, 0.8)
    with pytest.raises(ValueError, match="margin"):
        oc.occupancy_grid(scene(), 1.0, -0.1)
    with pytest.raises(ValueError, match="points"):
        oc.clearance(scene(), np.zeros((2, 2)))


# --- free_fraction ---------------------------------------------------------------------------


def test_free_fraction_hand_values() -> None:
    half = Box(center=(2.5, 5.0, 5.0), size=(5.0, 10.0, 10.0))
    assert oc.free_fraction(scene([half]), 1.0) == pytest.approx(0.5)
    assert oc.free_fraction(scene(), 1.0) == 1.0
    cyl = Cylinder(center=(5.0, 5.0, 5.0), radius=3.0, height=6.0)
    exact = 1.0 - math.pi * 9.0 * 6.0 / 1000.0
    assert oc.free_fraction(scene([cyl]), 0.1) == pytest.approx(exact, abs=2e-3)
    # a margin grows the half-space box by 0.8 m (cells at 0.1 m: 5.8 m of 10 occupied)
    assert oc.free_fraction(scene([half]), 0.1, margin=0.8) == pytest.approx(0.42)
    with pytest.raises(ValueError, match="resolution"):
        oc.free_fraction(scene(), -1.0)
    with pytest.raises(ValueError, match="margin"):
        oc.free_fraction(scene(), 1.0, margin=-1.0)


# --- connectivity ---------------------------------------------------------------------------


def test_connected_through_a_hole_only() -> None:
    wall = Box(center=(5.0, 5.0, 5.0), size=(1.0, 12.0, 12.0))  # beyond the bounds
    grid, _ = oc.occupancy_grid(scene([wall]), 1.0, 0.0)
    assert not oc.connected(grid, (0, 5, 5), (10, 5, 5))
    grid[5, 2, 2] = False  # punch a hole
    assert oc.connected(grid, (0, 5, 5), (10, 5, 5))
    assert not oc.connected(grid, (5, 5, 5), (10, 5, 5))  # an occupied end
    with pytest.raises(ValueError, match="b_cell"):
        oc.connected(grid, (0, 0, 0), (11, 0, 0))
    with pytest.raises(ValueError, match="a_cell"):
        oc.connected(grid, (0, -1, 0), (1, 0, 0))


# --- shortest paths -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("goal", "length"),
    [
        ((10.0, 0.0, 0.0), 10.0),
        ((3.0, 4.0, 0.0), 3 * SQ2 + 1),
        ((3.0, 4.0, 9.0), 3 * SQ3 + SQ2 + 5),  # octile distance in 3D
    ],
)
def test_free_space_path_is_the_26_connected_metric(goal: tuple[float, ...], length: float) -> None:
    grid = np.zeros((11, 11, 11), dtype=bool)
    got, pts = oc.grid_shortest_path(grid, np.zeros(3), 1.0, (0.0, 0.0, 0.0), goal)
    assert got == pytest.approx(length)
    np.testing.assert_array_equal(pts[0], [0, 0, 0])
    np.testing.assert_array_equal(pts[-1], goal)


def test_path_round_a_wall_without_corner_cutting() -> None:
    grid = np.zeros((11, 11, 1), dtype=bool)
    grid[5, 0:9, 0] = True  # wall x = 5, y = 0..8
    length, pts = oc.grid_shortest_path(grid, np.zeros(3), 1.0, (0.0, 0.0, 0.0), (10.0, 0.0, 0.0))
    # (0,0) → (4,9) octile, (4,9) → (6,9) straight (the corner (4,8)→(5,9) is not cut),
    # (6,9) → (10,0) octile
    assert length == pytest.approx(2 * (4 * SQ2 + 5) + 2)
    cells = np.round(pts).astype(int)
    assert not grid[cells[:, 0], cells[:, 1], cells[:, 2]].any()
    # the path also scales with the resolution and origin
    scaled, _ = oc.grid_shortest_path(grid, (1.0, 2.0, 3.0), 0.5, (1.0, 2.0, 3.0), (6.0, 2.0, 3.0))
    assert scaled == pytest.approx(0.5 * length)


def test_diagonal_squeeze_between_two_cells_is_blocked() -> None:
    grid = np.zeros((2, 2, 1), dtype=bool)
    grid[1, 0, 0] = grid[0, 1, 0] = True
    length, pts = oc.grid_shortest_path(grid, np.zeros(3), 1.0, (0.0, 0.0, 0.0), (1.0, 1.0, 0.0))
    assert length == math.inf and len(pts) == 0
    grid[1, 0, 0] = False  # one side free is not enough: the way is round it
    assert oc.grid_shortest_path_length(
        grid, np.zeros(3), 1.0, (0.0, 0.0, 0.0), (1.0, 1.0, 0.0)
    ) == pytest.approx(2.0)
    grid[0, 1, 0] = False
    assert oc.grid_shortest_path_length(
        grid, np.zeros(3), 1.0, (0.0, 0.0, 0.0), (1.0, 1.0, 0.0)
    ) == pytest.approx(SQ2)


def test_endpoints_snap_to_a_free_corner_of_their_cell() -> None:
    grid = np.zeros((5, 5, 5), dtype=bool)
    grid[1, 1, 1] = True
    assert oc.point_cell(grid, np.zeros(3), 1.0, (0.9, 0.8, 0.7)) == (1, 1, 0)  # nearest free
    # start off-lattice: the connecting segment is part of the length
    got = oc.grid_shortest_path_length(grid, np.zeros(3), 1.0, (0.0, 0.0, 0.4), (4.0, 0.0, 0.0))
    assert got == pytest.approx(0.4 + 4.0)
    grid[:2, :2, :2] = True
    assert oc.point_cell(grid, np.zeros(3), 1.0, (0.5, 0.5, 0.5)) is None
    assert oc.grid_shortest_path_length(grid, np.zeros(3), 1.0, (0.5, 0.5, 0.5), (4, 4, 4)) == (
        math.inf
    )
    with pytest.raises(ValueError, match="outside the grid box"):
        oc.grid_shortest_path_length(grid, np.zeros(3), 1.0, (0.0, 0.0, 0.0), (4.0, 4.0, 4.5))
    with pytest.raises(ValueError, match="resolution"):
        oc.grid_shortest_path_length(grid, np.zeros(3), 0.0, (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))


def reference_length(grid: np.ndarray, a: tuple[int, ...], b: tuple[int, ...]) -> float:
    """Plain heapq Dijkstra, cell by cell, with the same no-corner-cutting rule: a step from
    ``p`` needs every cell of the box it spans from ``p`` free (``p`` + each 0/±1 corner)."""
    shape = grid.shape
    blocked = grid.tolist()  # nested lists: indexed in plain Python
    moves = []  # (offset, length, corners) of the 26 steps
    for off in itertools.product((-1, 0, 1), repeat=3):
        if any(off):
            corners = list(itertools.product(*[(0, o) if o else (0,) for o in off]))
            moves.append((off, math.sqrt(sum(o * o for o in off)), corners))
    best = {a: 0.0}
    heap = [(0.0, a)]
    while heap:
        d, p = heapq.heappop(heap)
        if p == b:
            return d
        if d > best[p]:
            continue
        x, y, z = p
        for (ox, oy, oz), step, corners in moves:
            q = (x + ox, y + oy, z + oz)
            if not all(0 <= c < n for c, n in zip(q, shape, strict=True)):
                continue
            if any(blocked[x + cx][y + cy][z + cz] for cx, cy, cz in corners):
                continue
            nd = d + step
            if nd < best.get(q, math.inf):
                best[q] = nd
                heapq.heappush(heap, (nd, q))
    return math.inf


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shortest_path_matches_a_plain_dijkstra(seed: int) -> None:
    rng = np.random.default_rng(seed)
    grid = rng.random((9, 8, 5)) < 0.3
    grid[0, 0, 0] = grid[8, 7, 4] = False
    got = oc.grid_shortest_path_length(grid, np.zeros(3), 1.0, (0, 0, 0), (8, 7, 4))
    assert got == pytest.approx(reference_length(grid, (0, 0, 0), (8, 7, 4)))
    assert oc.connected(grid, (0, 0, 0), (8, 7, 4)) == math.isfinite(got)


def test_grid_path_keeps_the_margin_in_a_scene() -> None:
    wall = Box(center=(5.0, 4.0, 5.0), size=(1.0, 8.0, 10.0))  # y in [0, 8]: pass at y > 8
    s = scene([wall])
    grid, origin = oc.occupancy_grid(s, 0.5, 0.8)
    length, pts = oc.grid_shortest_path(grid, origin, 0.5, (1.0, 1.0, 5.0), (9.0, 1.0, 5.0))
    assert np.all(oc.clearance(s, pts) >= 0.8)
    assert pts[:, 1].max() >= 8.8
    # the true shortest path: tangent to the 0.8 m circles round the wall's top edges
    # (centres (4.5, 8) and (5.5, 8)), along their arcs and over the 1 m top
    to_c = math.hypot(4.5 - 1.0, 8.0 - 1.0)
    tangent = math.sqrt(to_c**2 - 0.8**2)
    arc = math.pi / 2 + math.atan2(7.0, 3.5) - math.acos(0.8 / to_c)  # rad, tangent pt → top
    geodesic = 2 * (tangent + 0.8 * arc) + 1.0
    assert geodesic == pytest.approx(18.506, abs=1e-3)
    assert geodesic <= length
    assert length == pytest.approx(0.5 * reference_length(grid, (2, 2, 10), (18, 2, 10)))
    taut = oc.shortcut_path(s, pts, 0.8)
    assert geodesic <= oc.path_length(taut) < length
    assert all(oc.segment_clear(s, a, b, 0.8) for a, b in itertools.pairwise(taut))


# --- shortcuts ------------------------------------------------------------------------------


def test_segment_clear_and_shortcut_path() -> None:
    s = scene([CUBE])
    assert oc.segment_clear(s, (0, 0, 0), (10, 0, 0), 0.8)
    assert not oc.segment_clear(s, (0, 5, 5), (10, 5, 5), 0.8)
    assert not oc.segment_clear(s, (0, 6.5, 5), (10, 6.5, 5), 0.8)  # 0.5 m from the face
    assert oc.segment_clear(s, (0, 6.9, 5), (10, 6.9, 5), 0.8)
    poly = np.array([[0, 0, 0], [2, 0, 0], [4, 0, 0], [6, 1, 0], [10, 0, 0]], dtype=float)
    np.testing.assert_array_equal(oc.shortcut_path(s, poly, 0.8), poly[[0, 4]])
    around = np.array([[0, 5, 5], [3, 7.5, 5], [7, 7.5, 5], [10, 5, 5]], dtype=float)
    kept = oc.shortcut_path(s, around, 0.8)
    np.testing.assert_array_equal(kept, around)
    assert oc.path_length(kept) == pytest.approx(2 * math.hypot(3, 2.5) + 4)
    with pytest.raises(ValueError, match="spacing"):
        oc.segment_clear(s, (0, 0, 0), (1, 0, 0), 0.8, spacing=0.0)
    with pytest.raises(ValueError, match="points"):
        oc.shortcut_path(s, np.zeros((3, 2)), 0.8)
