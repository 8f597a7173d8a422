"""Seeded procedural cities: street grid, buildings, walls with windows, parks, movers.

:func:`random_city` draws a :class:`~uav_env.scenario.scene.Scene` from a seed:

1. **Street grid.** Between an open plaza at each end of the map (``plaza_length`` along x),
   blocks of about ``block_size`` are laid out with streets of ``street_width`` between them
   and along the y edges of the map. East-west streets run the whole map length; north-south
   streets run between the block columns.
2. **Buildings.** With probability ``merge_probability`` a block joins the next one across
   an inner east-west street (a superblock), so that streets do not all run straight through.
   ``tree_clusters`` blocks become parks; every other block is split into 1 to
   ``max_lots_per_side`` lots per side, and each lot holds, with probability
   ``building_fill``, a box building set back from the lot edges, of height in
   ``[building_height_min, building_height_max]``, yawed by up to ``max_yaw`` with
   probability ``yaw_probability``.
3. **Walls with windows.** ``walls_with_windows`` street segments are closed by a wall across
   the street, with one square window of ``window_size`` (pier, pier, sill, lintel boxes).
4. **Tree clusters.** Each park holds up to ``trees_per_cluster`` trees (a thin trunk under a
   wider crown, both cylinders).
5. **Movers.** ``num_dynamic`` cylinders and boxes (alternating) move along the centreline of
   streets without walls, at a speed in ``[dynamic_speed_min, dynamic_speed_max]``, and
   ``bounce`` at the map bounds (uninterrupted streets only, so they never meet a static
   obstacle). A mover that finds no start ``mover_keepout`` away from the formation and the
   goal in a bounded number of tries is left out, so there may be fewer.
6. **Mission.** The start is ``start_margin`` from x-min and the goal ``goal_margin`` from
   x-max, on two different random east-west streets (when there are two with room for the
   formation) at ``flight_altitude``. The formation is the V of paper Table 5 generalised
   to ``num_uavs``: U1 at the start and, for k = 1, 2, …, the pair at offsets
   ``(-s k, +s k, 0)`` and ``(-s k, -s k, 0)``, s = ``spacing``.

Guarantees: every static obstacle closer than ``endpoint_clearance`` to the start, the goal
or a formation position is removed, so these keep at least ``endpoint_clearance`` (> the
planners' ``margin``); movers start at least ``mover_keepout`` away from them; and
start and goal are joined through the free space of the static occupancy grid at
``grid_resolution`` with clearance ``margin`` (:mod:`uav_env.scenario.occupancy`). A draw
that fails the check is redrawn from a generator derived from ``(seed, attempt)``; after
``max_attempts`` draws a ``ValueError`` names the seed. All randomness comes from
``numpy.random.default_rng``: the same seed and config give an equal Scene.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from uav_env.config import check_fields, param
from uav_env.scenario import occupancy
from uav_env.scenario.io import validate_scene
from uav_env.scenario.scene import Box, Cylinder, DynamicObstacle, Formation, Scene, Vec3
from uav_env.sim.geometry import box_signed_distance, cylinder_signed_distance

FloatArray = npt.NDArray[np.float64]
Rect = tuple[float, float, float, float]  # x0, x1, y0, y1, m

_WINDOW_FRAME = 0.5  # m of wall kept below and above every window


@dataclass(frozen=True)
class RandomCityConfig:
    """Parameters of :func:`random_city` (lengths in m, speeds in m/s, angles in rad)."""

    size_x: float = param(150.0, doc="map length along x", unit="m", lo=20.0)
    size_y: float = param(60.0, doc="map width along y", unit="m", lo=10.0)
    size_z: float = param(20.0, doc="map height (the ceiling)", unit="m", lo=2.0)
    street_width: float = param(6.0, doc="width of every street", unit="m", lo=0.0, lo_open=True)
    block_size: float = param(
        12.0, doc="nominal block edge (blocks stretch to fill)", unit="m", lo=1.0
    )
    plaza_length: float = param(
        14.0, doc="open plaza at each x end (no building)", unit="m", lo=0.0
    )
    merge_probability: float = param(
        0.4,
        doc="probability that a block joins the next one across an inner east-west street "
        "(a superblock: that street is then interrupted)",
        lo=0.0,
        hi=1.0,
    )
    max_lots_per_side: int = param(2, doc="a block is split into 1..this lots per side", lo=1, hi=4)
    setback_min: float = param(
        0.3, doc="smallest gap from a building to its lot edge", unit="m", lo=0.0
    )
    setback_max: float = param(
        1.2, doc="largest gap from a building to its lot edge", unit="m", lo=0.0
    )
    building_height_min: float = param(6.0, doc="lowest building", unit="m", lo=0.0, lo_open=True)
    building_height_max: float = param(
        20.0, doc="tallest building (≤ size_z)", unit="m", lo=0.0, lo_open=True
    )
    building_fill: float = param(
        0.85, doc="probability that a lot holds a building", lo=0.0, hi=1.0
    )
    yaw_probability: float = param(0.2, doc="probability that a building is yawed", lo=0.0, hi=1.0)
    max_yaw: float = param(
        0.4, doc="largest yaw of a yawed building", unit="rad", lo=0.0, hi=math.pi / 4
    )
    walls_with_windows: int = param(2, doc="street segments closed by a wall with a window", lo=0)
    wall_full_height_probability: float = param(
        0.5,
        doc="probability that a wall reaches the ceiling (else a random height)",
        lo=0.0,
        hi=1.0,
    )
    window_size: float = param(
        4.5, doc="edge of the square window (< street_width)", unit="m", lo=0.0, lo_open=True
    )
    wall_thickness: float = param(0.6, doc="thickness of the walls", unit="m", lo=0.0, lo_open=True)
    tree_clusters: int = param(3, doc="parks, one tree cluster each", lo=0)
    trees_per_cluster: int = param(5, doc="trees per cluster (fewer if the park is full)", lo=1)
    trunk_radius: float = param(0.3, doc="radius of a tree trunk", unit="m", lo=0.0, lo_open=True)
    trunk_height_min: float = param(
        2.0, doc="shortest trunk (the crown sits on it)", unit="m", lo=0.0, lo_open=True
    )
    trunk_height_max: float = param(3.5, doc="tallest trunk", unit="m", lo=0.0, lo_open=True)
    crown_radius_min: float = param(
        1.5, doc="smallest crown radius (> trunk_radius)", unit="m", lo=0.0, lo_open=True
    )
    crown_radius_max: float = param(2.5, doc="largest crown radius", unit="m", lo=0.0, lo_open=True)
    crown_height_min: float = param(4.0, doc="shortest crown", unit="m", lo=0.0, lo_open=True)
    crown_height_max: float = param(
        8.0, doc="tallest crown (trees end below size_z)", unit="m", lo=0.0, lo_open=True
    )
    tree_spacing: float = param(
        4.0, doc="least distance between trunks of a cluster", unit="m", lo=0.0, lo_open=True
    )
    num_dynamic: int = param(2, doc="moving obstacles", lo=0)
    dynamic_speed_min: float = param(0.2, doc="slowest mover", unit="m/s", lo=0.0)
    dynamic_speed_max: float = param(0.8, doc="fastest mover", unit="m/s", lo=0.0)
    dynamic_radius_min: float = param(
        1.0, doc="smallest mover half-width", unit="m", lo=0.0, lo_open=True
    )
    dynamic_radius_max: float = param(
        2.0, doc="largest mover half-width (< street/2)", unit="m", lo=0.0, lo_open=True
    )
    num_uavs: int = param(5, doc="UAVs in the V formation", symbol="N", eq="Table 5", lo=1)
    spacing: float = param(
        2.0, doc="V-formation spacing s", unit="m", eq="Table 5", lo=0.0, lo_open=True
    )
    flight_altitude: float = param(
        5.0, doc="height of start, goal and formation", unit="m", lo=0.0, lo_open=True
    )
    start_margin: float = param(
        10.0, doc="distance of the start from x-min", unit="m", lo=0.0, lo_open=True
    )
    goal_margin: float = param(
        5.0, doc="distance of the goal from x-max", unit="m", lo=0.0, lo_open=True
    )
    mover_keepout: float = param(
        20.0,
        doc="movers start at least this far (horizontally) from start, goal and formation",
        unit="m",
        lo=0.0,
    )
    margin: float = param(
        0.8,
        doc="clearance of the connectivity check",
        symbol="δ_safe",
        unit="m",
        eq="§5.1.1",
        lo=0.0,
    )
    endpoint_clearance: float = param(
        2.0,
        doc="clearance kept round start, goal and formation (> margin)",
        unit="m",
        lo=0.0,
        lo_open=True,
    )
    grid_resolution: float = param(
        1.0, doc="cell size of the connectivity check", unit="m", lo=0.0, lo_open=True
    )
    max_attempts: int = param(10, doc="draws before giving up", lo=1)

    def __post_init__(self) -> None:
        check_fields(self, where="RandomCityConfig.")
        self._cross_check()

    def _cross_check(self) -> None:
        def fail(name: str, message: str) -> None:
            raise ValueError(f"RandomCityConfig.{name}: {message}")

        if self.setback_min > self.setback_max:
            fail("setback_min", f"{self.setback_min} exceeds setback_max {self.setback_max}")
        if self.building_height_min > self.building_height_max:
            fail(
                "building_height_min",
                f"{self.building_height_min} exceeds "
                f"building_height_max {self.building_height_max}",
            )
        if self.building_height_max > self.size_z:
            fail("building_height_max", f"{self.building_height_max} exceeds size_z {self.size_z}")
        if self.dynamic_speed_min > self.dynamic_speed_max:
            fail(
                "dynamic_speed_min",
                f"{self.dynamic_speed_min} exceeds dynamic_speed_max {self.dynamic_speed_max}",
            )
        for small, large in (
            ("trunk_height_min", "trunk_height_max"),
            ("crown_radius_min", "crown_radius_max"),
            ("crown_height_min", "crown_height_max"),
        ):
            if getattr(self, small) > getattr(self, large):
                fail(small, f"{getattr(self, small)} exceeds {large} {getattr(self, large)}")
        if self.crown_radius_min <= self.trunk_radius:
            fail(
                "crown_radius_min",
                f"{self.crown_radius_min} must exceed trunk_radius {self.trunk_radius}",
            )
        if self.trunk_height_max >= self.size_z:
            fail("trunk_height_max", f"{self.trunk_height_max} must be < size_z {self.size_z}")
        if self.dynamic_radius_min > self.dynamic_radius_max:
            fail(
                "dynamic_radius_min",
                f"{self.dynamic_radius_min} exceeds dynamic_radius_max {self.dynamic_radius_max}",
            )
        if self.dynamic_radius_max >= self.street_width / 2:
            fail(
                "dynamic_radius_max",
                f"{self.dynamic_radius_max} must be < street_width/2 = {self.street_width / 2}",
            )
        if self.window_size >= self.street_width:
            fail("window_size", f"{self.window_size} must be < street_width {self.street_width}")
        if self.window_size + 2 * _WINDOW_FRAME > self.size_z:
            fail("window_size", f"{self.window_size} leaves no wall below size_z {self.size_z}")
        if self.flight_altitude >= self.size_z:
            fail("flight_altitude", f"{self.flight_altitude} must be < size_z {self.size_z}")
        if self.endpoint_clearance <= self.margin:
            fail(
                "endpoint_clearance", f"{self.endpoint_clearance} must exceed margin {self.margin}"
            )
        depth = self.spacing * (self.num_uavs // 2)
        if self.start_margin < depth + self.endpoint_clearance:
            fail(
                "start_margin",
                f"{self.start_margin} leaves no room for the V formation "
                f"({depth} m deep, plus endpoint_clearance {self.endpoint_clearance})",
            )
        if 2 * depth + 2 * self.endpoint_clearance > self.size_y:
            fail(
                "num_uavs",
                f"a V of {self.num_uavs} UAVs at spacing {self.spacing} does not "
                f"fit in size_y {self.size_y}",
            )
        for name in ("start_margin", "goal_margin"):
            if getattr(self, name) >= self.plaza_length:
                fail(name, f"{getattr(self, name)} must be < plaza_length {self.plaza_length}")
        if 2 * self.plaza_length + self.block_size > self.size_x:
            fail(
                "plaza_length",
                f"two plazas of {self.plaza_length} leave no block in size_x {self.size_x}",
            )
        if 2 * self.street_width + self.block_size > self.size_y:
            fail(
                "block_size",
                f"{self.block_size} plus two streets does not fit in size_y {self.size_y}",
            )


def v_formation(start: npt.ArrayLike, num_uavs: int, spacing: float) -> Formation:
    """The V of paper Table 5 for ``num_uavs`` UAVs behind ``start`` (which U1 holds).

    Offsets: U1 ``(0, 0, 0)``; then for k = 1, 2, … the pair ``(-s k, +s k, 0)``,
    ``(-s k, -s k, 0)`` (an even count ends with the + side only).

    Args:
        start: (3,) position of U1, m.
        num_uavs: N ≥ 1.
        spacing: s > 0, m.

    Returns:
        The formation, positions = start + offsets.
    """
    if num_uavs < 1:
        raise ValueError(f"num_uavs: must be ≥ 1, got {num_uavs}")
    if not (math.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing: must be a finite number > 0, got {spacing!r}")
    offsets: list[Vec3] = [(0.0, 0.0, 0.0)]
    k = 1
    while len(offsets) < num_uavs:
        offsets.append((-spacing * k, spacing * k, 0.0))
        if len(offsets) < num_uavs:
            offsets.append((-spacing * k, -spacing * k, 0.0))
        k += 1
    s = np.asarray(start, dtype=np.float64)
    positions = tuple(_vec(s + np.asarray(o)) for o in offsets)
    return Formation(positions=positions, offsets=tuple(offsets))


def _vec(v: npt.ArrayLike) -> Vec3:
    a = np.asarray(v, dtype=np.float64) + 0.0  # + 0.0: no -0.0
    return (float(a[0]), float(a[1]), float(a[2]))


def _split(lo: float, hi: float, street: float, nominal: float) -> list[tuple[float, float]]:
    """Blocks filling [lo, hi] with ``street`` between them, each about ``nominal`` long."""
    n = max(1, int((hi - lo + street) // (nominal + street)))
    length = (hi - lo - (n - 1) * street) / n
    return [(lo + k * (length + street), lo + k * (length + street) + length) for k in range(n)]


@dataclass(frozen=True)
class _Layout:
    """The street grid: block rectangles and street centrelines."""

    columns: list[tuple[float, float]]  # x ranges of block columns
    rows: list[tuple[float, float]]  # y ranges of block rows
    ew_streets: list[float]  # y of east-west street centrelines (full map length)
    ns_streets: list[float]  # x of north-south street centrelines (between columns)


def _layout(cfg: RandomCityConfig) -> _Layout:
    w = cfg.street_width
    columns = _split(cfg.plaza_length, cfg.size_x - cfg.plaza_length, w, cfg.block_size)
    rows = _split(w, cfg.size_y - w, w, cfg.block_size)
    ew = [w / 2] + [r[1] + w / 2 for r in rows]
    ns = [c[1] + w / 2 for c in columns[:-1]]
    return _Layout(columns, rows, ew, ns)


def _building(rng: np.random.Generator, lot: Rect, cfg: RandomCityConfig) -> Box | None:
    x0, x1, y0, y1 = lot
    setback = rng.uniform(cfg.setback_min, cfg.setback_max, size=4)
    bx0, bx1, by0, by1 = x0 + setback[0], x1 - setback[1], y0 + setback[2], y1 - setback[3]
    a, b = bx1 - bx0, by1 - by0
    if a < 1.0 or b < 1.0:
        return None
    height = float(rng.uniform(cfg.building_height_min, cfg.building_height_max))
    yaw = 0.0
    if rng.random() < cfg.yaw_probability:
        yaw = float(rng.uniform(-cfg.max_yaw, cfg.max_yaw))
        c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
        shrink = min(a / (a * c + b * s), b / (a * s + b * c))  # keep the AABB in the lot
        a, b = a * shrink, b * shrink
    return Box(
        center=_vec([(bx0 + bx1) / 2, (by0 + by1) / 2, height / 2]),
        size=_vec([a, b, height]),
        yaw=yaw,
    )


def _wall_with_window(
    rng: np.random.Generator,
    across: tuple[float, float],
    at: float,
    along_x: bool,
    cfg: RandomCityConfig,
) -> list[Box]:
    """A wall across a street with one square window: up to 4 boxes (piers, sill, lintel).

    Args:
        across: the (lo, hi) extent the wall spans (the street's width), m.
        at: the wall's position along the street, m.
        along_x: True when the wall spans y (it closes an east-west street).
    """
    lo, hi = across
    win, frame = cfg.window_size, _WINDOW_FRAME
    height = cfg.size_z
    if rng.random() >= cfg.wall_full_height_probability:
        height = float(rng.uniform(max(win + 2 * frame, cfg.building_height_min), cfg.size_z))
    slack = hi - lo - win  # > 0: window_size < street_width
    u0 = float(rng.uniform(lo + 0.1 * slack, hi - win - 0.1 * slack))
    z0 = float(rng.uniform(frame, max(frame, height - win - frame)))
    pieces = [  # (u0, u1, z0, z1) in the wall's plane
        (lo, u0, 0.0, height),
        (u0 + win, hi, 0.0, height),
        (u0, u0 + win, 0.0, z0),
        (u0, u0 + win, z0 + win, height),
    ]
    t = cfg.wall_thickness
    boxes = []
    for a0, a1, b0, b1 in pieces:
        if a1 - a0 < 1e-3 or b1 - b0 < 1e-3:
            continue
        if along_x:  # the wall spans y at x = at
            centre, size = [at, (a0 + a1) / 2, (b0 + b1) / 2], [t, a1 - a0, b1 - b0]
        else:  # the wall spans x at y = at
            centre, size = [(a0 + a1) / 2, at, (b0 + b1) / 2], [a1 - a0, t, b1 - b0]
        boxes.append(Box(center=_vec(centre), size=_vec(size)))
    return boxes


def _trees(rng: np.random.Generator, park: Rect, cfg: RandomCityConfig) -> list[Cylinder]:
    """Up to ``trees_per_cluster`` trunk-and-crown pairs inside the park, spaced apart."""
    x0, x1, y0, y1 = park
    inset = cfg.crown_radius_max
    spots: list[FloatArray] = []
    for _ in range(20 * cfg.trees_per_cluster):  # rejection sampling, bounded
        if len(spots) == cfg.trees_per_cluster or x1 - x0 <= 2 * inset or y1 - y0 <= 2 * inset:
            break
        p = rng.uniform([x0 + inset, y0 + inset], [x1 - inset, y1 - inset])
        if all(np.linalg.norm(p - q) >= cfg.tree_spacing for q in spots):
            spots.append(p)
    out: list[Cylinder] = []
    for p in spots:
        trunk_h = float(rng.uniform(cfg.trunk_height_min, cfg.trunk_height_max))
        crown_r = float(rng.uniform(cfg.crown_radius_min, cfg.crown_radius_max))
        crown_h = float(rng.uniform(cfg.crown_height_min, cfg.crown_height_max))
        crown_h = min(crown_h, cfg.size_z - trunk_h)
        trunk = Cylinder(
            center=_vec([p[0], p[1], trunk_h / 2]), radius=cfg.trunk_radius, height=trunk_h
        )
        crown = Cylinder(
            center=_vec([p[0], p[1], trunk_h + crown_h / 2]), radius=crown_r, height=crown_h
        )
        out += [trunk, crown]
    return out


def _draw(rng: np.random.Generator, cfg: RandomCityConfig, name: str) -> Scene:
    """One draw of the city (no connectivity check yet)."""
    lay = _layout(cfg)
    w = cfg.street_width
    blocks: list[Rect] = []
    merged: set[tuple[int, int]] = set()  # (east-west street, column) covered by a superblock
    for ci, (x0, x1) in enumerate(lay.columns):
        r = 0
        while r < len(lay.rows):
            top = r
            while top + 1 < len(lay.rows) and rng.random() < cfg.merge_probability:
                merged.add((top + 1, ci))  # ew_streets[top + 1] runs between rows top, top + 1
                top += 1
            blocks.append((x0, x1, lay.rows[r][0], lay.rows[top][1]))
            r = top + 1
    if cfg.tree_clusters > len(blocks):
        raise ValueError(
            f"RandomCityConfig.tree_clusters: {cfg.tree_clusters} parks need more blocks than "
            f"the {len(blocks)} of this street grid"
        )
    parks = set(rng.choice(len(blocks), size=cfg.tree_clusters, replace=False).tolist())
    static: list[Box | Cylinder] = []
    for i, (x0, x1, y0, y1) in enumerate(blocks):
        if i in parks:
            continue
        nx, ny = (int(n) for n in rng.integers(1, cfg.max_lots_per_side + 1, size=2))
        for a in range(nx):
            for b in range(ny):
                lot = (
                    x0 + (x1 - x0) * a / nx,
                    x0 + (x1 - x0) * (a + 1) / nx,
                    y0 + (y1 - y0) * b / ny,
                    y0 + (y1 - y0) * (b + 1) / ny,
                )
                if rng.random() < cfg.building_fill:
                    building = _building(rng, lot, cfg)
                    if building is not None:
                        static.append(building)
    # walls across street segments: ("ew", street, column) or ("ns", street, row)
    segments = [
        ("ew", s, c)
        for s in range(len(lay.ew_streets))
        for c in range(len(lay.columns))
        if (s, c) not in merged
    ]
    segments += [("ns", s, r) for s in range(len(lay.ns_streets)) for r in range(len(lay.rows))]
    n_walls = min(cfg.walls_with_windows, len(segments))
    walled: set[tuple[str, int]] = set()
    for k in rng.choice(len(segments), size=n_walls, replace=False).tolist():
        kind, s, j = segments[k]
        walled.add((kind, s))
        if kind == "ew":
            y, col = lay.ew_streets[s], lay.columns[j]
            static += _wall_with_window(rng, (y - w / 2, y + w / 2), sum(col) / 2, True, cfg)
        else:
            x, row = lay.ns_streets[s], lay.rows[j]
            static += _wall_with_window(rng, (x - w / 2, x + w / 2), sum(row) / 2, False, cfg)
    for i in sorted(parks):
        static += _trees(rng, blocks[i], cfg)

    # mission
    room = cfg.spacing * (cfg.num_uavs // 2) + cfg.endpoint_clearance
    ok = [y for y in lay.ew_streets if room <= y <= cfg.size_y - room]
    lines = ok or [cfg.size_y / 2]
    i_start = int(rng.integers(len(lines)))
    others = [i for i in range(len(lines)) if i != i_start] or [i_start]
    i_goal = others[int(rng.integers(len(others)))]  # another street when there is one
    start = _vec([cfg.start_margin, lines[i_start], cfg.flight_altitude])
    goal = _vec([cfg.size_x - cfg.goal_margin, lines[i_goal], cfg.flight_altitude])
    formation = v_formation(start, cfg.num_uavs, cfg.spacing)
    keep = np.array([goal, *formation.positions])
    static = [s for s in static if _signed_distance(s, keep).min() >= cfg.endpoint_clearance]

    # movers along streets without walls
    interrupted = {s for s, _ in merged}
    tracks = [
        ("ew", s)
        for s in range(len(lay.ew_streets))
        if ("ew", s) not in walled and s not in interrupted
    ]
    tracks += [("ns", s) for s in range(len(lay.ns_streets)) if ("ns", s) not in walled]
    dynamic: list[DynamicObstacle] = []
    for k in range(cfg.num_dynamic if tracks else 0):
        kind, s = tracks[int(rng.integers(len(tracks)))]
        radius = float(rng.uniform(cfg.dynamic_radius_min, cfg.dynamic_radius_max))
        speed = float(rng.uniform(cfg.dynamic_speed_min, cfg.dynamic_speed_max))
        sign = 1.0 if rng.random() < 0.5 else -1.0
        for _ in range(50):
            if kind == "ew":
                c = [float(rng.uniform(radius, cfg.size_x - radius)), lay.ew_streets[s]]
                v = (sign * speed, 0.0, 0.0)
            else:
                c = [lay.ns_streets[s], float(rng.uniform(radius, cfg.size_y - radius))]
                v = (0.0, sign * speed, 0.0)
            d = np.linalg.norm(keep[:, :2] - np.asarray(c), axis=1).min()
            if d >= radius * math.sqrt(2) + max(cfg.endpoint_clearance, cfg.mover_keepout):
                break
        else:
            continue
        centre = _vec([c[0], c[1], cfg.size_z / 2])
        shape: Box | Cylinder
        if k % 2 == 0:
            shape = Cylinder(center=centre, radius=radius, height=cfg.size_z)
        else:
            shape = Box(center=centre, size=_vec([2 * radius, 2 * radius, cfg.size_z]))
        dynamic.append(DynamicObstacle(shape=shape, velocity=_vec(v), motion="bounce"))

    return Scene(
        name=name,
        bounds_min=(0.0, 0.0, 0.0),
        bounds_max=_vec([cfg.size_x, cfg.size_y, cfg.size_z]),
        start=start,
        goal=goal,
        formation=formation,
        static=tuple(static),
        dynamic=tuple(dynamic),
    )


def _signed_distance(shape: Box | Cylinder, points: FloatArray) -> FloatArray:
    """(M,) signed distance from points to one box or cylinder, m."""
    if isinstance(shape, Box):
        return box_signed_distance(points, shape.center, shape.size, shape.yaw)
    return cylinder_signed_distance(points, shape.center, shape.radius, shape.height)


def city_is_connected(scene: Scene, resolution: float, margin: float) -> bool:
    """Whether start and goal are joined through the static free space (clearance ``margin``).

    Args:
        scene: the scene.
        resolution: cell size of the occupancy grid, m.
        margin: clearance that free cells keep from the static obstacles, m.
    """
    grid, origin = occupancy.occupancy_grid(scene, resolution, margin)
    a = occupancy.point_cell(grid, origin, resolution, scene.start)
    b = occupancy.point_cell(grid, origin, resolution, scene.goal)
    return a is not None and b is not None and occupancy.connected(grid, a, b)


def random_city(seed: int | np.integer[Any], *, config: RandomCityConfig | None = None) -> Scene:
    """Draw a city scene from ``seed`` (see the module docstring for what it holds).

    Args:
        seed: non-negative integer (Python or numpy); the same seed and config give an equal
            Scene.
        config: generator parameters (default :class:`RandomCityConfig`).

    Returns:
        A validated scene named ``random_city_<seed>`` whose start, goal and formation keep
        ``endpoint_clearance`` from every obstacle at t = 0 and whose start and goal are
        connected at ``margin`` on the grid of ``grid_resolution``.

    Raises:
        ValueError: a bad seed, a config the street grid cannot hold, or no connected draw
            in ``max_attempts`` (the message names the seed).
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {seed!r}")
    cfg = config if config is not None else RandomCityConfig()
    name = f"random_city_{int(seed)}"
    for attempt in range(cfg.max_attempts):
        rng = np.random.default_rng(int(seed) if attempt == 0 else [int(seed), attempt])
        scene = _draw(rng, cfg, name)
        if city_is_connected(scene, cfg.grid_resolution, cfg.margin):
            return dataclasses.replace(validate_scene(scene), name=name)
    raise ValueError(
        f"random_city(seed={seed}): no draw connected start and goal at margin {cfg.margin} m "
        f"in {cfg.max_attempts} attempts"
    )


__all__ = ["RandomCityConfig", "city_is_connected", "random_city", "v_formation"]
