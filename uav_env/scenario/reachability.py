"""Reachability: are the start and the goal connected at a margin? Proven on a coarse grid
first and refined only where undecided, so large maps stay fast (:func:`reachability`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from uav_env.scenario.occupancy import cell_cover_field, clearance_field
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

    def describe(self, name: str) -> str:
        """One sentence for an error message or a report, naming the scene ``name``."""
        grid = f"{self.resolution:.2g} m grid, {self.seconds:.2f} s"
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
    exceed ``max_cells`` cells or its edge would go below ``finest`` (then ``unknown``).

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
            return Reachability(
                "unknown", margin, tried[-1], tuple(tried), time.perf_counter() - t0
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
    """The report of a proved disconnection: the smaller end region and what closes it."""
    sizes = np.bincount(labels.ravel())
    size_a = int(sizes[labels[a]]) if labels[a] else 0
    size_b = int(sizes[labels[b]]) if labels[b] else 0
    enclosed = "start" if size_a <= size_b else "goal"
    regions = []
    for end in (a, b):
        if labels[end]:
            regions.append(labels == labels[end])
        else:  # the end's own cell is blocked: it is its own region
            own = np.zeros(labels.shape, dtype=bool)
            own[end] = True
            regions.append(own)
    region = regions[0] if enclosed == "start" else regions[1]
    blocking = _thinnest_wall(regions[0], regions[1], ~passable)
    if not blocking.any():
        blocking = ndimage.binary_dilation(region, structure=_CUBE) & ~region
    idx = np.argwhere(blocking)
    centres = origin + step * idx
    lo = np.maximum(centres.min(axis=0) - 0.5 * step, scene.bounds_min)
    hi = np.minimum(centres.max(axis=0) + 0.5 * step, scene.bounds_max)
    return Reachability(
        "disconnected",
        margin,
        tried[-1],
        tuple(tried),
        time.perf_counter() - t0,
        enclosed=enclosed,
        enclosed_volume=float(region.sum() * np.prod(step)),
        blocking_min=(float(lo[0]), float(lo[1]), float(lo[2])),
        blocking_max=(float(hi[0]), float(hi[1]), float(hi[2])),
        origin=origin,
        step=step,
        region_xy=np.asarray(region.any(axis=2), dtype=bool),
        blocking_xy=np.asarray(blocking.any(axis=2), dtype=bool),
    )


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
