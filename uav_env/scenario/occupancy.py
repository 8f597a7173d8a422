"""Coarse occupancy grids of a scene, grid connectivity and grid shortest paths (pure numpy).

Used to check generated scenes (is the goal reachable from the start with the planners'
safety margin?) and to measure how hard a scene is (free-space fraction, shortest path length
relative to the straight line). Nothing here touches PyBullet: distances come from the
analytic signed distances of :mod:`uav_env.sim.geometry`.

The grid is a lattice over the closed map box: node ``(i, j, k)`` sits at
``origin + resolution * (i, j, k)`` with ``origin = scene.bounds_min``, so a box of extent
``E`` along an axis holds ``floor(E / resolution) + 1`` nodes and, for integer scenes at 1 m,
start and goal are nodes themselves. A node stands for the cell of edge ``resolution`` centred
on it; the cell is occupied when the node's clearance to the nearest obstacle surface is less
than ``margin``. The map bounds themselves are no obstacle (as in
:meth:`uav_env.sim.world.World.is_free`).

Meshes: a node's signed distance to a mesh is its exact distance to the nearest triangle,
negative where the generalised winding number says the node is inside.

Dynamic obstacles (only when asked for) are placed at their pose at time ``t``
(:meth:`uav_env.scenario.scene.DynamicObstacle.state_at`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from uav_env.scenario.scene import Box, Cylinder, Mesh, Scene
from uav_env.sim.geometry import (
    box_aabb,
    box_signed_distance,
    cylinder_aabb,
    cylinder_signed_distance,
    mesh_signed_distance,
    read_obj_vertices_faces,
    triangle_distance,
)

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]
Shape = Box | Cylinder | Mesh


# --------------------------------------------------------------------------------------------
# Obstacle geometry
# --------------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=64)
def mesh_triangles(mesh: Mesh) -> FloatArray:
    """(F, 3, 3) triangles of a mesh in the world frame (scaled, then translated), m.

    Cached per :class:`Mesh` value (the file is read once per process); the array is
    read-only.
    """
    verts, faces = read_obj_vertices_faces(str(mesh.path))
    verts = verts * np.asarray(mesh.scale, dtype=np.float64) + np.asarray(mesh.position)
    tris = np.asarray(verts[faces])
    tris.flags.writeable = False
    return tris


def _shapes_at(scene: Scene, t: float, include_dynamic: bool) -> list[Shape]:
    """Static shapes, then (optionally) dynamic shapes moved to their pose at ``t``."""
    shapes: list[Shape] = list(scene.static)
    if include_dynamic:
        for d in scene.dynamic:
            pos, _ = d.state_at(t, scene.bounds_min, scene.bounds_max)
            c = (float(pos[0]), float(pos[1]), float(pos[2]))
            if isinstance(d.shape, Box):
                shapes.append(Box(center=c, size=d.shape.size, yaw=d.shape.yaw))
            else:
                shapes.append(Cylinder(center=c, radius=d.shape.radius, height=d.shape.height))
    return shapes


def _aabb(shape: Shape, triangles: FloatArray | None) -> FloatArray:
    """(2, 3) axis-aligned bounds of a shape, m."""
    if isinstance(shape, Box):
        return box_aabb(shape.center, shape.size, shape.yaw)
    if isinstance(shape, Cylinder):
        return cylinder_aabb(shape.center, shape.radius, shape.height)
    assert triangles is not None
    flat = triangles.reshape(-1, 3)
    return np.stack([flat.min(axis=0), flat.max(axis=0)])


def shape_aabb(shape: Shape) -> FloatArray:
    """(2, 3) axis-aligned bounds (min, max corner) of a box, cylinder or mesh, m."""
    return _aabb(shape, mesh_triangles(shape) if isinstance(shape, Mesh) else None)


def _signed_distance(shape: Shape, points: FloatArray, triangles: FloatArray | None) -> FloatArray:
    """(M,) signed distance from points to one shape, m."""
    if isinstance(shape, Box):
        return box_signed_distance(points, shape.center, shape.size, shape.yaw)
    if isinstance(shape, Cylinder):
        return cylinder_signed_distance(points, shape.center, shape.radius, shape.height)
    assert triangles is not None
    return mesh_signed_distance(points, triangles)


def clearance(
    scene: Scene,
    points: npt.ArrayLike,
    *,
    t: float = 0.0,
    include_dynamic: bool = False,
) -> FloatArray:
    """Signed distance from each point to the nearest obstacle surface (negative inside).

    Args:
        scene: the scene.
        points: (M, 3) query points, m, world frame.
        t: time at which dynamic obstacles are placed, s.
        include_dynamic: also count the dynamic obstacles (at time ``t``).

    Returns:
        (M,) clearance, m; ``+inf`` when the scene has no obstacle.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points: expected shape (M, 3), got {np.shape(points)}")
    out = np.full(len(pts), np.inf)
    for shape in _shapes_at(scene, t, include_dynamic):
        tris = mesh_triangles(shape) if isinstance(shape, Mesh) else None
        out = np.minimum(out, _signed_distance(shape, pts, tris))
    return out


# --------------------------------------------------------------------------------------------
# Occupancy grid
# --------------------------------------------------------------------------------------------


def grid_shape(scene: Scene, resolution: float) -> tuple[int, int, int]:
    """Number of lattice nodes ``(nx, ny, nz)`` of the scene's grid at ``resolution``."""
    _check_resolution(resolution)
    n = np.floor(scene.extent / resolution + 1e-9).astype(np.int64) + 1
    return (int(n[0]), int(n[1]), int(n[2]))


def _check_resolution(resolution: float) -> None:
    if not (math.isfinite(resolution) and resolution > 0):
        raise ValueError(f"resolution: must be a finite number > 0, got {resolution!r}")


def _nodes_near(
    box: FloatArray, reach: float, origin: FloatArray, step: FloatArray, n: IntArray
) -> tuple[tuple[slice, slice, slice], FloatArray, tuple[int, ...]] | None:
    """The lattice nodes ``origin + step * ijk`` (``n`` per axis) inside the (2, 3) box
    ``box`` grown by ``reach``: ``(window, points, block shape)`` — the index window of the
    sub-block, its (M, 3) node positions in C order, the sub-block's shape — or ``None`` when
    no node lies there. The nodes outside are farther than ``reach`` from anything in
    ``box``, which is why each obstacle is evaluated on its own sub-block only."""
    lo = np.maximum(np.ceil((box[0] - reach - origin) / step - 1e-9), 0).astype(int)
    hi = np.minimum(np.floor((box[1] + reach - origin) / step + 1e-9), n - 1).astype(int)
    if np.any(hi < lo):
        return None
    axes = [origin[k] + step[k] * np.arange(lo[k], hi[k] + 1) for k in range(3)]
    xx, yy, zz = np.meshgrid(*axes, indexing="ij")
    window = (slice(lo[0], hi[0] + 1), slice(lo[1], hi[1] + 1), slice(lo[2], hi[2] + 1))
    return window, np.stack([xx, yy, zz], axis=-1).reshape(-1, 3), xx.shape


def _rasterise(
    shapes: Sequence[Shape],
    origin: FloatArray,
    shape: tuple[int, int, int],
    step: npt.ArrayLike,
    margin: float,
) -> BoolArray:
    """Nodes ``origin + step * ijk`` whose clearance to any shape is < ``margin``.

    Each shape is evaluated only on the sub-block of nodes inside its bounding box grown by
    ``margin``: nodes outside are farther than ``margin`` from it.

    Args:
        shapes: the obstacles.
        origin: (3,) position of node (0, 0, 0), m.
        shape: number of nodes per axis.
        step: scalar or (3,) node spacing per axis, m.
        margin: clearance below which a node is occupied, m.
    """
    h = np.broadcast_to(np.asarray(step, dtype=np.float64), (3,))
    n = np.asarray(shape, dtype=np.int64)
    occ = np.zeros(shape, dtype=bool)
    for s in shapes:
        tris = mesh_triangles(s) if isinstance(s, Mesh) else None
        near = _nodes_near(_aabb(s, tris), margin, origin, h, n)
        if near is not None:
            window, pts, block = near
            occ[window] |= (_signed_distance(s, pts, tris) < margin).reshape(block)
    return occ


def clearance_field(
    shapes: Sequence[Shape],
    origin: FloatArray,
    shape: tuple[int, int, int],
    step: FloatArray,
    cap: float,
) -> FloatArray:
    """(nx, ny, nz) clearance of the nodes ``origin + step * ijk``, capped at ``cap``, m.

    Args:
        shapes: the obstacles.
        origin: (3,) position of node (0, 0, 0), m.
        shape: number of nodes per axis.
        step: (3,) node spacing per axis, m.
        cap: largest clearance computed, m.

    Each shape is evaluated only on the nodes inside its bounding box grown by ``cap``
    (nodes outside are farther than ``cap`` from it), so the cost follows the obstacles'
    volume, not the map's.
    """
    return _min_distance_field(shapes, origin, shape, step, cap, np.zeros((1, 3)), meshes=True)


def cell_cover_field(
    shapes: Sequence[Shape],
    origin: FloatArray,
    shape: tuple[int, int, int],
    step: FloatArray,
    cap: float,
) -> FloatArray:
    """(nx, ny, nz) per cell (centre ``origin + step * ijk``, edges ``step``): the smallest, over
    the convex obstacles (boxes and cylinders), of the largest signed distance from the cell's
    eight corners to that obstacle, capped at ``cap``, m.

    The distance to a convex set is a convex function, so over a box it is largest at a
    corner: a value below ``m`` proves that every point of the cell lies within ``m`` of one
    obstacle (a sharper test than the centre's clearance minus the half-diagonal, which a
    wall thinner than a cell escapes). Meshes, which may be concave, are left out. A cell
    whose centre is farther than ``cap`` from a shape has a corner as far (the centre is
    their mean), so each shape is evaluated on the cells of its bounding box grown by
    ``cap`` only, as in :func:`clearance_field`; the cost is eight times that of one
    clearance evaluation there.
    """
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    corners = 0.5 * signs * step  # (8, 3) offsets of a cell's corners from its centre
    return _min_distance_field(shapes, origin, shape, step, cap, corners, meshes=False)


def _min_distance_field(
    shapes: Sequence[Shape],
    origin: FloatArray,
    shape: tuple[int, int, int],
    step: FloatArray,
    cap: float,
    offsets: FloatArray,
    *,
    meshes: bool,
) -> FloatArray:
    """(nx, ny, nz): the smallest over the shapes (meshes only with ``meshes``) of the largest
    signed distance from the points ``node + offsets`` ((K, 3)) to the shape, capped at
    ``cap``, m; each shape on the nodes within ``cap`` of its bounding box (:func:`_nodes_near`;
    offsets shorter than the distance to a node outside do not reach it either, for the
    corners of :func:`cell_cover_field` because the node is their mean)."""
    n = np.asarray(shape, dtype=np.int64)
    field_ = np.full(shape, cap, dtype=np.float64)
    for s in shapes:
        if isinstance(s, Mesh) and not meshes:
            continue
        tris = mesh_triangles(s) if isinstance(s, Mesh) else None
        near = _nodes_near(_aabb(s, tris), cap, origin, step, n)
        if near is None:
            continue
        window, pts, block = near
        d = _signed_distance(s, pts + offsets[0], tris)
        for off in offsets[1:]:
            np.maximum(d, _signed_distance(s, pts + off, tris), out=d)
        np.minimum(field_[window], d.reshape(block), out=field_[window])
    return field_


def clearance_at(shapes: Sequence[Shape], points: FloatArray, cap: float) -> FloatArray:
    """(M,) clearance of scattered points, capped at ``cap``, m: :func:`clearance_field` for
    points that are no lattice (the cells :func:`~uav_env.scenario.reachability.reachability`
    refines locally).

    Args:
        shapes: the obstacles.
        points: (M, 3) points, m.
        cap: largest clearance computed, m.
    """
    return _min_distance_points(shapes, points, cap, np.zeros((1, 3)), meshes=True)


def cell_cover_at(
    shapes: Sequence[Shape], centres: FloatArray, step: FloatArray, cap: float
) -> FloatArray:
    """(M,) :func:`cell_cover_field` of scattered cells: per cell (centre ``centres[i]``, (3,)
    edges ``step``), the smallest over the boxes and cylinders of the largest signed distance
    from its eight corners to the obstacle, capped at ``cap``, m.

    Args:
        shapes: the obstacles (meshes are left out).
        centres: (M, 3) cell centres, m.
        step: (3,) cell edges, m.
        cap: largest value computed, m.
    """
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    return _min_distance_points(shapes, centres, cap, 0.5 * signs * step, meshes=False)


def _min_distance_points(
    shapes: Sequence[Shape],
    points: FloatArray,
    cap: float,
    offsets: FloatArray,
    *,
    meshes: bool,
) -> FloatArray:
    """:func:`_min_distance_field` on (M, 3) scattered ``points`` instead of a lattice: each
    shape on the points within ``cap`` of its bounding box only (found by sorting the
    points along x once and bisecting), so the cost follows the obstacles near the points."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    order = np.argsort(pts[:, 0], kind="stable")
    sorted_pts = pts[order]
    xs = sorted_pts[:, 0]
    out = np.full(len(pts), cap, dtype=np.float64)
    for s in shapes:
        if isinstance(s, Mesh) and not meshes:
            continue
        tris = mesh_triangles(s) if isinstance(s, Mesh) else None
        box = _aabb(s, tris)
        i0 = int(np.searchsorted(xs, box[0, 0] - cap, side="left"))
        i1 = int(np.searchsorted(xs, box[1, 0] + cap, side="right"))
        if i1 <= i0:
            continue
        yz = sorted_pts[i0:i1, 1:]
        near = np.all((yz >= box[0, 1:] - cap) & (yz <= box[1, 1:] + cap), axis=1)
        sel = i0 + np.flatnonzero(near)
        if sel.size == 0:
            continue
        p = sorted_pts[sel]
        d = _signed_distance(s, p + offsets[0], tris)
        for off in offsets[1:]:
            np.maximum(d, _signed_distance(s, p + off, tris), out=d)
        np.minimum(out[sel], d, out=d)
        out[sel] = d
    result = np.empty_like(out)
    result[order] = out
    return result


def occupancy_grid(
    scene: Scene,
    resolution: float,
    margin: float,
    t: float = 0.0,
    *,
    include_dynamic: bool = False,
) -> tuple[BoolArray, FloatArray]:
    """Rasterise the scene's obstacles, grown by ``margin``, on a lattice over the map box.

    Args:
        scene: the scene.
        resolution: node spacing, m (> 0).
        margin: a node is occupied when its clearance is < ``margin``, m (≥ 0).
        t: time at which dynamic obstacles are placed, s (only with ``include_dynamic``).
        include_dynamic: also rasterise the dynamic obstacles at time ``t``.

    Returns:
        ``(grid, origin)``: (nx, ny, nz) bool array, True = occupied, node ``(i, j, k)`` at
        ``origin + resolution * (i, j, k)``; origin (3,) = ``scene.bounds_min``, m.

    Raises:
        ValueError: non-positive resolution or negative margin.
    """
    _check_resolution(resolution)
    if not (math.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin: must be a finite number ≥ 0, got {margin!r}")
    origin = np.asarray(scene.bounds_min, dtype=np.float64)
    shapes = _shapes_at(scene, t, include_dynamic)
    grid = _rasterise(shapes, origin, grid_shape(scene, resolution), resolution, margin)
    return grid, origin


def free_fraction(scene: Scene, resolution: float, margin: float = 0.0) -> float:
    """Fraction of the map volume outside the static obstacles (grown by ``margin``).

    Estimated on the centres of ``round(extent / resolution)`` cells per axis tiling the map
    box (the midpoint rule), which converges to the exact volume fraction as ``resolution``
    → 0.

    Raises:
        ValueError: non-positive resolution or negative margin.
    """
    _check_resolution(resolution)
    if not (math.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin: must be a finite number ≥ 0, got {margin!r}")
    n = np.maximum(np.round(scene.extent / resolution).astype(np.int64), 1)
    step = scene.extent / n  # the cells tile the box exactly; ≈ resolution on every axis
    origin = np.asarray(scene.bounds_min, dtype=np.float64) + 0.5 * step
    shape = (int(n[0]), int(n[1]), int(n[2]))
    occ = _rasterise(list(scene.static), origin, shape, step, margin)
    return float(1.0 - occ.mean())


# --------------------------------------------------------------------------------------------
# Connectivity and shortest paths
# --------------------------------------------------------------------------------------------


def _check_cell(grid: BoolArray, cell: Sequence[int], name: str) -> tuple[int, int, int]:
    idx = tuple(int(c) for c in cell)
    if len(idx) != 3 or any(not 0 <= c < n for c, n in zip(idx, grid.shape, strict=True)):
        raise ValueError(f"{name}: cell {tuple(cell)} outside the grid of shape {grid.shape}")
    return (idx[0], idx[1], idx[2])


def connected(grid: BoolArray, a_cell: Sequence[int], b_cell: Sequence[int]) -> bool:
    """Whether two free cells are joined by a 6-connected chain of free cells.

    The answer is the same for 26-connectivity without corner cutting (as in
    :func:`grid_shortest_path`), since every such diagonal step spans free cells only.

    Args:
        grid: (nx, ny, nz) occupancy, True = occupied.
        a_cell: (3,) integer index of the first cell.
        b_cell: (3,) integer index of the second cell.

    Returns:
        False when either cell is occupied or no chain exists.

    Raises:
        ValueError: a cell index outside the grid.
    """
    a = _check_cell(grid, a_cell, "a_cell")
    b = _check_cell(grid, b_cell, "b_cell")
    if grid[a] or grid[b]:
        return False
    labels, _ = ndimage.label(~grid, structure=ndimage.generate_binary_structure(3, 1))
    return bool(labels[a] == labels[b])


def point_cell(
    grid: BoolArray, origin: npt.ArrayLike, resolution: float, point: npt.ArrayLike
) -> tuple[int, int, int] | None:
    """The free lattice node nearest to ``point`` among the corners of its grid cell.

    Args:
        grid: (nx, ny, nz) occupancy, True = occupied.
        origin: (3,) position of node (0, 0, 0), m.
        resolution: node spacing, m.
        point: (3,) position, m.

    Returns:
        The node index, or None when all (up to 8) surrounding nodes are occupied.

    Raises:
        ValueError: the point lies outside the grid's box.
    """
    p = np.asarray(point, dtype=np.float64)
    o = np.asarray(origin, dtype=np.float64)
    u = (p - o) / resolution
    n = np.asarray(grid.shape)
    if p.shape != (3,) or np.any(u < -1e-9) or np.any(u > n - 1 + 1e-9):
        raise ValueError(f"point {p.tolist()}: outside the grid box")
    base = np.clip(np.floor(u), 0, n - 1).astype(int)
    best: tuple[int, int, int] | None = None
    best_d = np.inf
    for corner in np.ndindex(2, 2, 2):
        c = np.minimum(base + np.asarray(corner), n - 1)
        d = float(np.linalg.norm(u - c))
        if not grid[tuple(c)] and d < best_d:
            best, best_d = (int(c[0]), int(c[1]), int(c[2])), d
    return best


def _neighbour_offsets() -> list[tuple[int, int, int]]:
    """The 13 offsets of one half of the 26-neighbourhood (the other half is their negative)."""
    out = []
    for d in np.ndindex(3, 3, 3):
        off = tuple(int(x) - 1 for x in d)
        if off > (0, 0, 0):
            out.append(off)
    return out  # type: ignore[return-value]


def _base(free: BoolArray, off: Sequence[int]) -> tuple[slice, ...]:
    """Slices selecting the nodes p for which p + off is inside the grid."""
    return tuple(
        slice(0, n - o) if o >= 0 else slice(-o, n) for o, n in zip(off, free.shape, strict=True)
    )


def _lattice_graph(free: BoolArray) -> tuple[coo_matrix, IntArray]:
    """Undirected 26-connected graph over the free nodes, without corner cutting.

    A step ``p → p + d`` exists when every node ``p + e`` with ``e`` between 0 and ``d``
    componentwise (the corners of the cube the step spans) is free; its weight is ``‖d‖``
    in units of the resolution.
    """
    index = np.full(free.shape, -1, dtype=np.int64)
    index[free] = np.arange(int(free.sum()))
    rows, cols, weights = [], [], []
    for off in _neighbour_offsets():
        nz = [k for k in range(3) if off[k] != 0]
        ok = free[_base(free, off)].copy()
        # all corners of the spanned cube (every sub-offset of off) must be free
        for mask in np.ndindex(*(2,) * len(nz)):
            sub = [0, 0, 0]
            for k, m in zip(nz, mask, strict=True):
                sub[k] = off[k] * m
            if any(sub):
                window = _base(free, off)
                shifted = tuple(
                    slice(w.start + s, w.stop + s) for w, s in zip(window, sub, strict=True)
                )
                ok &= free[shifted]
        src = index[_base(free, off)][ok]
        dst_window = tuple(
            slice(w.start + s, w.stop + s) for w, s in zip(_base(free, off), off, strict=True)
        )
        dst = index[dst_window][ok]
        rows.append(src)
        cols.append(dst)
        weights.append(np.full(len(src), math.sqrt(sum(o * o for o in off))))
    n = int(free.sum())
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    )
    return graph, index


def grid_shortest_path(
    grid: BoolArray,
    origin: npt.ArrayLike,
    resolution: float,
    start: npt.ArrayLike,
    goal: npt.ArrayLike,
) -> tuple[float, FloatArray]:
    """Shortest path between two points through the free nodes of an occupancy grid.

    Dijkstra (``scipy.sparse.csgraph``) on the 26-connected lattice of free nodes; a diagonal
    step is allowed only when every corner of the cube it spans is free (no corner cutting).
    ``start`` and ``goal`` are joined to the nearest free corner of their cell
    (:func:`point_cell`) by a straight segment.

    Args:
        grid: (nx, ny, nz) occupancy, True = occupied.
        origin: (3,) position of node (0, 0, 0), m.
        resolution: node spacing, m.
        start: (3,) start position, m.
        goal: (3,) goal position, m.

    Returns:
        ``(length, points)``: the path length in m (``inf`` when no path exists or an end has
        no free node) and the (K, 3) path ``start, nodes..., goal`` (empty when no path).

    Raises:
        ValueError: non-positive resolution, or start/goal outside the grid box.
    """
    _check_resolution(resolution)
    o = np.asarray(origin, dtype=np.float64)
    s_cell = point_cell(grid, o, resolution, start)
    g_cell = point_cell(grid, o, resolution, goal)
    empty = np.zeros((0, 3))
    if s_cell is None or g_cell is None:
        return math.inf, empty
    free = ~grid
    graph, index = _lattice_graph(free)
    s_idx, g_idx = int(index[s_cell]), int(index[g_cell])
    dist, pred = dijkstra(graph.tocsr(), directed=False, indices=s_idx, return_predecessors=True)
    if not np.isfinite(dist[g_idx]):
        return math.inf, empty
    chain = [g_idx]
    while chain[-1] != s_idx:
        chain.append(int(pred[chain[-1]]))
    cells = np.argwhere(free)[np.asarray(chain[::-1])]  # argwhere order == index order
    nodes = o + resolution * cells
    pts = np.vstack([np.asarray(start, dtype=np.float64), nodes, np.asarray(goal, float)])
    length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    return length, pts


def grid_shortest_path_length(
    grid: BoolArray,
    origin: npt.ArrayLike,
    resolution: float,
    start: npt.ArrayLike,
    goal: npt.ArrayLike,
) -> float:
    """Length of :func:`grid_shortest_path`, m (``inf`` when there is no path)."""
    return grid_shortest_path(grid, origin, resolution, start, goal)[0]


def segment_clear(
    scene: Scene, a: npt.ArrayLike, b: npt.ArrayLike, margin: float, spacing: float = 0.1
) -> bool:
    """Whether the segment a-b keeps at least ``margin`` from every static obstacle.

    The clearance is sampled every ``spacing`` (or less) along the segment; since it is
    1-Lipschitz, requiring ``margin + spacing / 2`` at the samples makes the answer exact in
    the conservative direction: True means the whole segment is clear.

    Args:
        scene: the scene.
        a: (3,) segment start, m.
        b: (3,) segment end, m.
        margin: required clearance, m.
        spacing: largest distance between samples, m (> 0).
    """
    if not (math.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing: must be a finite number > 0, got {spacing!r}")
    p, q = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    n = math.ceil(float(np.linalg.norm(q - p)) / spacing) + 1
    pts = p + np.linspace(0.0, 1.0, n)[:, None] * (q - p)
    return bool(clearance(scene, pts).min() >= margin + 0.5 * spacing)


def shortcut_path(
    scene: Scene, points: npt.ArrayLike, margin: float, spacing: float = 0.1
) -> FloatArray:
    """Pull a polyline taut: from each kept vertex jump to the farthest vertex still in sight.

    Line of sight is :func:`segment_clear` with ``margin``. From vertex ``i`` the next kept
    vertex is the last ``j`` such that every segment ``i → i+1 … j`` is clear (a forward
    scan), so the result is never longer than the input and every segment of it is clear
    when the input's segments are.

    Args:
        scene: the scene (static obstacles).
        points: (K, 3) polyline, m, e.g. from :func:`grid_shortest_path`.
        margin: required clearance of every shortcut, m.
        spacing: sampling interval of the segment checks, m.

    Returns:
        (K', 3) polyline with K' ≤ K, same endpoints.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points: expected shape (K, 3), got {pts.shape}")
    if len(pts) <= 2:
        return pts.copy()
    keep = [0]
    i = 0
    while i < len(pts) - 1:
        j = i + 1
        while j + 1 < len(pts) and segment_clear(scene, pts[i], pts[j + 1], margin, spacing):
            j += 1
        keep.append(j)
        i = j
    return pts[keep]


def path_length(points: npt.ArrayLike) -> float:
    """Length of a (K, 3) polyline, m."""
    pts = np.asarray(points, dtype=np.float64)
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()) if len(pts) > 1 else 0.0


__all__ = [
    "cell_cover_at",
    "cell_cover_field",
    "clearance",
    "clearance_at",
    "clearance_field",
    "connected",
    "free_fraction",
    "grid_shape",
    "grid_shortest_path",
    "grid_shortest_path_length",
    "mesh_signed_distance",
    "mesh_triangles",
    "occupancy_grid",
    "path_length",
    "point_cell",
    "segment_clear",
    "shape_aabb",
    "shortcut_path",
    "triangle_distance",
]
