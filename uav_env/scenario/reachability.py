"""Reachability: are the start and the goal connected at a margin? Proven on a coarse grid
first and refined only where undecided, so large maps stay fast (:func:`reachability`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from uav_env.scenario.occupancy import (
    Shape,
    cell_cover_at,
    cell_cover_field,
    clearance_at,
    clearance_field,
)
from uav_env.scenario.scene import Scene

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]

ReachStatus = Literal["connected", "disconnected", "unknown"]

#: default cap on the cells of one grid of :func:`reachability` (memory and time bound)
REACH_MAX_CELLS = 4_000_000
#: default number of cells of the first (coarsest) grid of :func:`reachability`
REACH_FIRST_CELLS = 250_000


@dataclass(frozen=True)
class Reachability:
    """The answer of :func:`reachability`: are start and goal connected at ``margin``?

    ``connected`` and ``disconnected`` are proofs (see :func:`reachability`); ``unknown``
    means the finest grid allowed could decide neither (a passage or a wall thinner than
    its cells).

    Attributes:
        status: ``connected``, ``disconnected`` or ``unknown``.
        margin: the clearance asked for, m.
        resolution: largest cell edge of the grid that decided (or the finest tried), m.
        resolutions: largest cell edge of every grid tried, coarse to fine, m.
        seconds: wall time of the check, s.
        enclosed: ``start`` or ``goal``: the end whose free region is the smaller one
            (``disconnected`` only; empty otherwise).
        enclosed_volume: volume of that free region (an upper bound), m³.
        blocking_min: (3,) lower corner of the obstacles that close that region off, m.
        blocking_max: (3,) upper corner of the same, m.
        origin: (3,) centre of cell (0, 0, 0) of the deciding grid, m.
        step: (3,) cell edges of the deciding grid, m.
        region_xy: (nx, ny) top view of the enclosed region's cells (any height).
        blocking_xy: (nx, ny) top view of the cells that close it off.
        refined_cells: how many cells of the deciding grid were refined locally (each into
            ``refined_factor``³ cells of edge ``resolution``; 0 when the whole grid decided).
        refined_factor: how many fine cells per edge a refined cell holds (1: none).
    """

    status: ReachStatus
    margin: float
    resolution: float
    resolutions: tuple[float, ...]
    seconds: float
    enclosed: str = ""
    enclosed_volume: float = 0.0
    blocking_min: tuple[float, float, float] | None = None
    blocking_max: tuple[float, float, float] | None = None
    origin: FloatArray = field(default_factory=lambda: np.zeros(3), compare=False, repr=False)
    step: FloatArray = field(default_factory=lambda: np.ones(3), compare=False, repr=False)
    region_xy: BoolArray = field(
        default_factory=lambda: np.zeros((0, 0), dtype=bool), compare=False, repr=False
    )
    blocking_xy: BoolArray = field(
        default_factory=lambda: np.zeros((0, 0), dtype=bool), compare=False, repr=False
    )
    refined_cells: int = 0
    refined_factor: int = 1

    def describe(self, name: str) -> str:
        """One sentence for an error message or a report, naming the scene ``name``."""
        grid = f"{self.resolution:.2g} m grid, {self.seconds:.2f} s"
        if self.refined_cells:
            coarse = self.resolution * self.refined_factor
            grid = (
                f"{coarse:.2g} m grid refined to {self.resolution:.2g} m in "
                f"{self.refined_cells} cells, {self.seconds:.2f} s"
            )
        if self.status == "connected":
            return f"{name}: start and goal are connected at margin {self.margin:g} m ({grid})"
        if self.status == "unknown":
            return (
                f"{name}: connectivity of start and goal at margin {self.margin:g} m is "
                f"undecided down to a {self.resolution:.2g} m grid ({self.seconds:.2f} s)"
            )
        assert self.blocking_min is not None and self.blocking_max is not None
        lo, hi = self.blocking_min, self.blocking_max
        where = ", ".join(
            f"{axis} {a:.1f}..{b:.1f}" for axis, a, b in zip("xyz", lo, hi, strict=True)
        )
        other = "goal" if self.enclosed == "start" else "start"
        return (
            f"{name}: the goal cannot be reached from the start at margin {self.margin:g} m: "
            f"the {self.enclosed}'s free region (≤ {self.enclosed_volume:.0f} m³) does not "
            f"hold the {other} and is closed off by the obstacles in {where} m "
            f"(proved on a {grid})"
        )


def cell_tiling(scene: Scene, h: float) -> tuple[FloatArray, FloatArray, tuple[int, int, int]]:
    """Cells of edge ≤ ``h`` tiling the scene's map box exactly.

    Returns:
        ((3,) centre of cell (0, 0, 0), m; (3,) cell edges, m; cells per axis).
    """
    n = np.maximum(np.ceil(scene.extent / h - 1e-9).astype(np.int64), 1)
    step = scene.extent / n
    origin = np.asarray(scene.bounds_min, dtype=np.float64) + 0.5 * step
    return origin, step, (int(n[0]), int(n[1]), int(n[2]))


def _cell_of(
    scene: Scene, step: FloatArray, n: tuple[int, int, int], p: FloatArray
) -> tuple[int, ...]:
    u = np.floor((p - np.asarray(scene.bounds_min)) / step).astype(np.int64)
    return tuple(int(c) for c in np.clip(u, 0, np.asarray(n) - 1))


def reachability(
    scene: Scene,
    margin: float,
    *,
    start: npt.ArrayLike | None = None,
    goal: npt.ArrayLike | None = None,
    first_cells: int = REACH_FIRST_CELLS,
    max_cells: int = REACH_MAX_CELLS,
    finest: float | None = None,
) -> Reachability:
    """Whether ``goal`` can be reached from ``start`` inside the map keeping ``margin`` from
    the static obstacles: a check that proves its answer, coarse grid first.

    The map box is tiled by cells of edge ``h`` (half-diagonal ``r``); the clearance ``c`` of
    each cell's centre is computed once per grid (cost in proportion to the obstacles'
    volume). Since the clearance is 1-Lipschitz, a cell with ``c < margin - r`` holds no
    point with clearance ≥ ``margin`` (*blocked*) and one with ``c ≥ margin + r`` holds only
    such points (*clear*). A path keeping the margin crosses cells that are not blocked, each
    touching the next (26-neighbours): if no chain of non-blocked cells joins the start's
    cell to the goal's, **no path exists** (``disconnected``). Before a grid is refined, a
    cell all of whose corners lie within ``margin`` of one box or cylinder is blocked too
    (the distance to a convex obstacle is convex: :func:`~uav_env.scenario.occupancy.
    cell_cover_field`), which proves walls thinner than the cells. If a chain of clear
    face-neighbours joins them, the polyline through their centres keeps the margin
    (``connected``). Otherwise the edge is halved and the check repeated, until a grid would
    exceed ``max_cells`` cells or its edge would go below ``finest``. From then on only the
    undecided cells that a path from the start to the goal may need (neither blocked nor
    clear, between two clear regions or holding an end: a band along a thin wall, say) are
    split, each into ``k``³ cells for ``k`` = 2, 4, …, and the same two proofs are made on
    the partition of coarse and fine cells, while the fine cells number at most
    ``max_cells`` and their edge is at least ``finest`` (then ``unknown``). A 0.2 m wall
    across a 400 m × 400 m × 40 m map is proved this way on 0.74 m cells along the wall.

    Dynamic obstacles are not counted (a path blocked by static obstacles alone is blocked
    at any time).

    Args:
        scene: the scene.
        margin: clearance to keep, m (≥ 0), e.g. the planners' δ_safe.
        start: (3,) start, m (default ``scene.start``).
        goal: (3,) goal, m (default ``scene.goal``).
        first_cells: about how many cells the first grid has.
        max_cells: no grid has more cells than this.
        finest: smallest cell edge tried, m (default ``margin / 4``, at least 0.05 m).

    Returns:
        The :class:`Reachability` (status, the grids tried, the time; for ``disconnected``
        the enclosed end, its region and the obstacles closing it off).

    Raises:
        ValueError: a negative or non-finite margin, a cell count < 1, or a start or goal
            outside the map box.
    """
    t0 = time.perf_counter()
    if not (math.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin: must be a finite number ≥ 0, got {margin!r}")
    if first_cells < 1 or max_cells < 1:
        raise ValueError(f"first_cells, max_cells: must be ≥ 1, got {first_cells}, {max_cells}")
    lo = np.asarray(scene.bounds_min, dtype=np.float64)
    hi = np.asarray(scene.bounds_max, dtype=np.float64)
    ends = {}
    for label, value, default in (("start", start, scene.start), ("goal", goal, scene.goal)):
        p = np.asarray(default if value is None else value, dtype=np.float64)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"{label}: expected 3 finite numbers, got {p.tolist()}")
        if np.any(p < lo - 1e-9) or np.any(p > hi + 1e-9):
            raise ValueError(
                f"{label} {p.tolist()}: outside the map box {lo.tolist()}..{hi.tolist()}"
            )
        ends[label] = p
    finest = finest if finest is not None else max(margin / 4.0, 0.05)
    volume = float(np.prod(np.maximum(scene.extent, 1e-9)))
    h = max((volume / first_cells) ** (1.0 / 3.0), finest)
    shapes = list(scene.static)
    tried: list[float] = []
    six = ndimage.generate_binary_structure(3, 1)
    while True:
        origin, step, n = cell_tiling(scene, h)
        tried.append(float(step.max()))
        r = 0.5 * float(np.linalg.norm(step))
        c = clearance_field(shapes, origin, n, step, margin + r)
        a = _cell_of(scene, step, n, ends["start"])
        b = _cell_of(scene, step, n, ends["goal"])
        passable = c >= margin - r
        labels = _apart(passable, a, b)
        if labels is not None:
            return _disconnected(scene, margin, tried, t0, origin, step, labels, passable, a, b)
        clear = c >= margin + r
        if clear[a] and clear[b]:
            labels, _ = ndimage.label(clear, structure=six)
            if labels[a] == labels[b]:
                return Reachability(
                    "connected", margin, tried[-1], tuple(tried), time.perf_counter() - t0
                )
        # undecided: before halving, the sharper test that a cell lies within the margin of
        # one convex obstacle everywhere (a wall thinner than the cells, which the centre's
        # clearance misses)
        passable &= cell_cover_field(shapes, origin, n, step, margin) >= margin - _ROUNDING
        labels = _apart(passable, a, b)
        if labels is not None:
            return _disconnected(scene, margin, tried, t0, origin, step, labels, passable, a, b)
        h = float(step.max()) / 2.0
        cells = float(np.prod(np.ceil(scene.extent / h - 1e-9)))
        if h < finest or cells > max_cells:
            grid = _Grid(scene, origin, step, n, a, b, ends["start"], ends["goal"])
            local = _refine_locally(grid, shapes, margin, passable, clear, max_cells, finest)
            seconds = time.perf_counter() - t0
            if local is None:
                return Reachability("unknown", margin, tried[-1], tuple(tried), seconds)
            report, fine_edges = local
            return dataclasses.replace(
                report,
                resolutions=(*tried, *fine_edges),
                seconds=seconds,
            )


def _apart(passable: BoolArray, a: tuple[int, ...], b: tuple[int, ...]) -> IntArray | None:
    """The 26-connected components of ``passable`` when the cells ``a`` and ``b`` are not in
    the same one (either may be blocked), else ``None``."""
    labels, _ = ndimage.label(passable, structure=_CUBE)
    return labels if labels[a] == 0 or labels[b] == 0 or labels[a] != labels[b] else None


#: distances this close below the margin are not taken as proof that a cell is blocked
#: (a corridor of exactly the margin stays undecided rather than closed by a rounding error)
_ROUNDING = 1e-9
_CUBE = ndimage.generate_binary_structure(3, 3)
_SIX = ndimage.generate_binary_structure(3, 1)
_WALL_STEPS = 64  # how far (in cells) the two fronts of _thinnest_wall grow at most


def _thinnest_wall(a: BoolArray, b: BoolArray, blocked: BoolArray) -> BoolArray:
    """The blocked cells where two regions, grown into the blocked cells one cell at a time,
    first meet: the middle of the thinnest obstacle between them (empty when they do not
    meet within :data:`_WALL_STEPS` cells)."""
    for _ in range(_WALL_STEPS):
        a_next = ndimage.binary_dilation(a, structure=_CUBE) & (blocked | a)
        meet = a_next & ndimage.binary_dilation(b, structure=_CUBE) & blocked
        if meet.any():
            return meet
        b_next = ndimage.binary_dilation(b, structure=_CUBE) & (blocked | b)
        meet = a_next & b_next & blocked
        if meet.any():
            return meet
        if (a_next == a).all() and (b_next == b).all():
            break
        a, b = a_next, b_next
    return np.zeros(a.shape, dtype=bool)


def _disconnected(
    scene: Scene,
    margin: float,
    tried: list[float],
    t0: float,
    origin: FloatArray,
    step: FloatArray,
    labels: IntArray,
    passable: BoolArray,
    a: tuple[int, ...],
    b: tuple[int, ...],
) -> Reachability:
    """The report of a disconnection proved on one grid: the smaller end region and what
    closes it."""
    regions = []
    for end in (a, b):
        if labels[end]:
            regions.append(labels == labels[end])
        else:  # the end's own cell is blocked: it is its own region
            own = np.zeros(labels.shape, dtype=bool)
            own[end] = True
            regions.append(own)
    cell = float(np.prod(step))
    volumes = (float(regions[0].sum()) * cell, float(regions[1].sum()) * cell)
    report = _report(scene, margin, origin, step, (regions[0], regions[1]), volumes, ~passable)
    return dataclasses.replace(
        report, resolution=tried[-1], resolutions=tuple(tried), seconds=time.perf_counter() - t0
    )


def _report(
    scene: Scene,
    margin: float,
    origin: FloatArray,
    step: FloatArray,
    regions: tuple[BoolArray, BoolArray],
    volumes: tuple[float, float],
    blocked: BoolArray,
) -> Reachability:
    """A ``disconnected`` report (its grids and time left for the caller to fill in) from the
    cells of the grid ``origin``, ``step`` that hold the start's and the goal's free regions
    (``regions``, of volumes ``volumes`` in m³) and the cells that may close them off
    (``blocked``): the smaller region is the enclosed one, the obstacles closing it off are
    the middle of the thinnest wall between the two (:func:`_thinnest_wall`)."""
    enclosed = "start" if volumes[0] <= volumes[1] else "goal"
    region = regions[0] if enclosed == "start" else regions[1]
    blocking = _thinnest_wall(regions[0], regions[1], blocked)
    if not blocking.any():
        blocking = ndimage.binary_dilation(region, structure=_CUBE) & ~region
    idx = np.argwhere(blocking)
    centres = origin + step * idx
    lo = np.maximum(centres.min(axis=0) - 0.5 * step, scene.bounds_min)
    hi = np.minimum(centres.max(axis=0) + 0.5 * step, scene.bounds_max)
    return Reachability(
        "disconnected",
        margin,
        0.0,
        (),
        0.0,
        enclosed=enclosed,
        enclosed_volume=volumes[0] if enclosed == "start" else volumes[1],
        blocking_min=(float(lo[0]), float(lo[1]), float(lo[2])),
        blocking_max=(float(hi[0]), float(hi[1]), float(hi[2])),
        origin=origin,
        step=step,
        region_xy=np.asarray(region.any(axis=2), dtype=bool),
        blocking_xy=np.asarray(blocking.any(axis=2), dtype=bool),
    )


@dataclass(frozen=True)
class _Grid:
    """The coarse grid local refinement starts from: the scene, the cells (centre of cell
    (0, 0, 0) ``origin``, (3,) edges ``step``, ``n`` per axis, m), the start's and the goal's
    cells and the (3,) points themselves, m."""

    scene: Scene
    origin: FloatArray
    step: FloatArray
    n: tuple[int, int, int]
    a: tuple[int, ...]
    b: tuple[int, ...]
    start: FloatArray
    goal: FloatArray


def _to_refine(
    passable: BoolArray, clear: BoolArray, a: tuple[int, ...], b: tuple[int, ...]
) -> BoolArray:
    """The undecided cells worth refining: the cells neither blocked nor clear (*mixed*) of
    the start's passable component, grouped into 26-connected components, and of those the
    components that touch two different face-connected components of clear cells or hold
    the start or the goal. Any other mixed component touches one clear region at most and
    holds no end, so no path from the start to the goal needs to cross it: refining it
    could neither join nor separate the two."""
    labels, _ = ndimage.label(passable, structure=_CUBE)
    mixed = passable & ~clear & (labels == labels[a])
    mixed_lab, n_mixed = ndimage.label(mixed, structure=_CUBE)
    if n_mixed == 0:
        return mixed
    clear_lab, n_clear = ndimage.label(clear, structure=_SIX)
    big = n_clear + 1
    top = ndimage.maximum_filter(clear_lab, size=3, mode="constant", cval=0)
    low = ndimage.minimum_filter(np.where(clear, clear_lab, big), size=3, mode="constant", cval=big)
    ids = np.arange(1, n_mixed + 1)
    highest = np.asarray(ndimage.maximum(top, mixed_lab, ids))
    lowest = np.asarray(ndimage.minimum(low, mixed_lab, ids))
    keep = np.zeros(n_mixed + 1, dtype=bool)
    keep[1:] = (highest > 0) & (lowest < highest)
    keep[mixed_lab[a]] = keep[mixed_lab[b]] = True
    keep[0] = False
    return np.asarray(keep[mixed_lab], dtype=bool)


def _refine_locally(
    grid: _Grid,
    shapes: list[Shape],
    margin: float,
    passable: BoolArray,
    clear: BoolArray,
    max_cells: int,
    finest: float,
) -> tuple[Reachability, tuple[float, ...]] | None:
    """Decide on the coarse grid with only the undecided cells (:func:`_to_refine`) split
    into ``k``³ cells of edge ``step / k``, for ``k`` = 2, 4, 8, … while the fine cells
    number at most ``max_cells`` and their edge is at least ``finest``.

    The cells of the two-level partition are classified as on one grid (blocked, clear,
    the corner test for blocked), and the same two proofs apply: the start and the goal in
    different components of the non-blocked cells, any two *touching* (a path crosses from a
    cell only into one it touches), is a disconnection; a chain of clear cells, each sharing
    a face with the next, joins them (the segment between the centres of a coarse cell and
    of a fine cell on its face crosses that fine face, so it stays in the two cells) is a
    connection.

    Returns:
        (the report, the fine cell edges tried, m), or ``None`` when undecided.
    """
    refine = _to_refine(passable, clear, grid.a, grid.b)
    parents = np.argwhere(refine)
    if len(parents) == 0:
        return None
    lo = np.asarray(grid.scene.bounds_min, dtype=np.float64)
    edges: list[float] = []
    k = 2
    while float(grid.step.max()) / k >= finest and len(parents) * k**3 <= max_cells:
        fine = grid.step / k
        offsets = np.stack(np.meshgrid(*[np.arange(k)] * 3, indexing="ij"), axis=-1)
        cells = (k * parents[:, None, :] + offsets.reshape(1, -1, 3)).reshape(-1, 3)
        centres = lo + (cells + 0.5) * fine
        r = 0.5 * float(np.linalg.norm(fine))
        c = clearance_at(shapes, centres, margin + r)
        fine_passable = c >= margin - r
        fine_clear = c >= margin + r
        # the corner test can only block a cell neither blocked nor clear by its centre
        undecided = np.flatnonzero(fine_passable & ~fine_clear)
        cover = cell_cover_at(shapes, centres[undecided], fine, margin)
        fine_passable[undecided[cover < margin - _ROUNDING]] = False
        edges.append(float(fine.max()))
        ends = (grid.start, grid.goal)
        walls = _TwoLevel(grid, passable & ~refine, parents, fine_passable, k, touch=True)
        ca, cb = (walls.component(p) for p in ends)
        if ca < 0 or cb < 0 or ca != cb:
            regions = (walls.region(ca, grid.a), walls.region(cb, grid.b))
            volumes = (walls.volume(ca, fine), walls.volume(cb, fine))
            report = _report(
                grid.scene, margin, grid.origin, grid.step, regions, volumes, ~passable | refine
            )
            return (
                dataclasses.replace(
                    report, resolution=edges[-1], refined_cells=len(parents), refined_factor=k
                ),
                tuple(edges),
            )
        chain = _TwoLevel(grid, clear & ~refine, parents, fine_clear, k, touch=False)
        ca, cb = (chain.component(p) for p in ends)
        if ca >= 0 and ca == cb:
            report = Reachability(
                "connected", margin, edges[-1], (), 0.0, refined_cells=len(parents),
                refined_factor=k,
            )  # fmt: skip
            return report, tuple(edges)
        k *= 2
    return None


class _TwoLevel:
    """Connected components of a set of cells of a two-level partition of ``grid``: the
    coarse cells ``coarse`` (none of them refined) and the fine cells ``member`` of the
    refined coarse cells ``parents`` ((M, 3) indices), each split into ``k``³ fine cells of
    edge ``grid.step / k`` (fine cell ``i`` is cell ``i mod k³`` of parent ``i // k³``, in C
    order). Two cells are neighbours when they touch (``touch``: share a corner at least) or
    share part of a face (otherwise)."""

    def __init__(
        self,
        grid: _Grid,
        coarse: BoolArray,
        parents: IntArray,
        member: BoolArray,
        k: int,
        *,
        touch: bool,
    ) -> None:
        self.grid, self.coarse, self.parents, self.member, self.k = grid, coarse, parents, member, k
        n = np.asarray(grid.n, dtype=np.int64)
        k3 = k**3
        coarse_lab, n_coarse = ndimage.label(coarse, structure=_CUBE if touch else _SIX)
        self.parent_id = np.full(grid.n, -1, dtype=np.int64)
        self.parent_id[tuple(parents.T)] = np.arange(len(parents))
        child = np.flatnonzero(member)
        pid, local = np.divmod(child, k3)
        o = np.stack(np.unravel_index(local, (k, k, k))).astype(np.int64)  # (3, N)
        g = parents[pid].T * k + o  # (3, N) fine indices
        low_side, high_side = o == 0, o == k - 1
        if touch:
            deltas = [np.asarray(d) - 1 for d in np.ndindex(3, 3, 3) if d != (1, 1, 1)]
        else:
            deltas = [np.asarray(d) - 1 for d in np.ndindex(3, 3, 3) if _manhattan(d) == 1]
        rows, cols = [], []
        for d in deltas:
            if tuple(d) > (0, 0, 0):  # fine-fine, each pair once
                h = g + d[:, None]
                ok = np.all((h >= 0) & (h < (n * k)[:, None]), axis=0)
                h = h[:, ok]
                qid = self.parent_id[tuple(h // k)]
                hk = h % k
                j = qid * k3 + (hk[0] * k + hk[1]) * k + hk[2]
                hit = qid >= 0
                hit[hit] = member[j[hit]]
                rows.append(n_coarse + child[ok][hit])
                cols.append(n_coarse + j[hit])
            # fine-coarse: a fine cell on its parent's side facing d touches the coarse
            # neighbour across that side
            side = np.ones(len(child), dtype=bool)
            for axis in range(3):
                if d[axis] < 0:
                    side &= low_side[axis]
                elif d[axis] > 0:
                    side &= high_side[axis]
            q = parents[pid[side]] + d
            inside = np.all((q >= 0) & (q < n), axis=1)
            lab = coarse_lab[tuple(q[inside].T)]
            hit = lab > 0
            rows.append(n_coarse + child[side][inside][hit])
            cols.append(lab[hit].astype(np.int64) - 1)
        size = n_coarse + len(member)
        row, col = np.concatenate(rows), np.concatenate(cols)
        graph = coo_matrix((np.ones(len(row), dtype=np.int8), (row, col)), shape=(size, size))
        _, comp = connected_components(graph.tocsr(), directed=False)
        self.coarse_comp = np.where(coarse_lab > 0, comp[np.maximum(coarse_lab - 1, 0)], -1)
        self.fine_comp = np.where(member, comp[n_coarse:], -1)

    def component(self, point: FloatArray) -> int:
        """The component of the cell holding the (3,) ``point``, −1 when that cell is not in
        the set."""
        g, k = self.grid, self.k
        cell = _cell_of(g.scene, g.step, g.n, point)
        if self.coarse[cell]:
            return int(self.coarse_comp[cell])
        pid = int(self.parent_id[cell])
        if pid < 0:
            return -1
        u = np.floor((point - np.asarray(g.scene.bounds_min)) / (g.step / k)).astype(np.int64)
        o = np.clip(u - k * np.asarray(cell), 0, k - 1)
        return int(self.fine_comp[pid * k**3 + (o[0] * k + o[1]) * k + o[2]])

    def region(self, comp: int, end: tuple[int, ...]) -> BoolArray:
        """The coarse cells holding a cell of component ``comp`` (the ``end`` cell alone
        when ``comp`` < 0: the end's own cell is blocked)."""
        region = np.zeros(self.grid.n, dtype=bool)
        if comp < 0:
            region[end] = True
            return region
        region |= self.coarse_comp == comp
        parents = self.parents[np.flatnonzero(self.fine_comp == comp) // self.k**3]
        region[tuple(parents.T)] = True
        return region

    def volume(self, comp: int, fine: FloatArray) -> float:
        """Volume of the cells of component ``comp``, m³ (one fine cell's when < 0)."""
        if comp < 0:
            return float(np.prod(fine))
        coarse = float((self.coarse_comp == comp).sum() * np.prod(self.grid.step))
        return coarse + float((self.fine_comp == comp).sum() * np.prod(fine))


def _manhattan(d: tuple[int, ...]) -> int:
    """Number of axes along which the offset ``d − 1`` (entries 0, 1, 2) moves."""
    return sum(abs(x - 1) for x in d)


def require_reachable(scene: Scene, margin: float, *, label: str | None = None) -> Reachability:
    """:func:`reachability` of the scene's start and goal; raise when it proves them apart.

    Args:
        scene: the scene.
        margin: clearance to keep, m.
        label: what the message names (default ``scene <name>``).

    Returns:
        The report (``connected`` or ``unknown``).

    Raises:
        ValueError: start and goal are not connected at ``margin``; the message names the
            scene, the margin, the enclosed end and the box of the obstacles closing it off.
    """
    report = reachability(scene, margin)
    if report.status == "disconnected":
        raise ValueError(report.describe(label or f"scene {scene.name!r}"))
    return report


__all__ = [
    "REACH_FIRST_CELLS",
    "REACH_MAX_CELLS",
    "Reachability",
    "cell_tiling",
    "reachability",
    "require_reachable",
]
