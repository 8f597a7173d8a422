"""Observation layout (encode / decode) and neighbour / obstacle sensing (docs/model.md §7).

Every agent observes a fixed-size float32 vector, the same size for every N. All entries are
normalised and clipped, so the Box bounds are finite: relative positions and velocities lie in
[−1, 1], masks, ranges and lidar in [0, 1]. Layout (fixed order; ``k_n`` neighbours,
``k_o`` obstacle points, ``k_r`` obstacle ranges, ``n_l`` lidar rays; "rel" = other − own,
world frame)::

    name              size          content (÷ scale)
    velocity          3             own v / v_scale
    e_p               3             formation position error p_i − (p_0 + d_i) / pos_scale
    e_v               3             formation velocity error v_i − v_0 / v_scale
    leader_rel_pos    3             p_0 − p_i / pos_scale
    leader_rel_vel    3             v_0 − v_i / (2 v_scale)
    local_target_rel  3             s_local − p_i / pos_scale
    path_point_rel    3             own nearest path point (on the stretch the formation
                                    flies) − p_i / pos_scale
    goal_dir          3             unit vector from p_i to the mission goal
    goal_dist         1             ‖g − p_i‖ / goal_scale
    anchor            10            U1 (``uav_0``, whom U2…UN track, paper §5.2) as a
                                    neighbour slot: rel pos / r_comm (3), rel vel / (2 v_scale)
                                    (3), its e_p / pos_scale (3), mask (1: alive, in range,
                                    not oneself)
    neighbours        k_n × 10      per slot: rel pos / r_comm (3), rel vel / (2 v_scale) (3),
                                    their e_p / pos_scale (3), mask (1); U1 is not among a
                                    follower's neighbours (it is its anchor)
    obstacles         k_o × 7       per slot: rel pos / r_u (3), obstacle velocity
                                    / obstacle_speed (3), mask (1)
    obstacle_ranges   k_r           distance / r_u of the k_r nearest obstacles within r_u,
                                    nearest first, 1 where there is none (what the paper's
                                    environmental complexity η is computed from)
    lidar             n_l           ray hit fraction (1 = nothing within range)

Neighbour slots hold the k nearest *alive* other UAVs within the communication range, nearest
first (for U2…UN: other than U1, which has its own anchor slot); obstacle slots the k nearest
valid points within ``r_u``, nearest first. Empty slots are all zero (mask 0). Whatever a UAV
cannot perceive is not in its observation.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from uav_env.config import Config

FloatArray = npt.NDArray[np.float64]
Float32Array = npt.NDArray[np.float32]
BoolArray = npt.NDArray[np.bool_]

NEIGHBOUR_FEATURES = 10  # rel pos 3, rel vel 3, e_p 3, mask 1
OBSTACLE_FEATURES = 7  # rel pos 3, velocity 3, mask 1
_FIXED = (
    "velocity",
    "e_p",
    "e_v",
    "leader_rel_pos",
    "leader_rel_vel",
    "local_target_rel",
    "path_point_rel",
    "goal_dir",
)
NAMES: tuple[str, ...] = (
    *_FIXED,
    "goal_dist",
    "anchor",
    "neighbours",
    "obstacles",
    "obstacle_ranges",
    "lidar",
    "fold",
)
#: index of the anchor UAV (U1, whom the others track in the paper's §5.2 topology)
ANCHOR = 0


@dataclass(frozen=True)
class ObservationScale:
    """Normalisation of the observation entries, derived from the run's configuration.

    Attributes:
        position: scale of errors and relative positions to leader, target and path, m
            (``env.obs_scale``).
        velocity: velocity scale, m/s (``dynamics.v_max``).
        sensing_radius: scale of obstacle positions and ranges, m (``safety.r_u``).
        obstacle_speed: scale of obstacle velocities, m/s (``dynamics.v_max``).
        comm_range: scale of neighbour positions and the neighbour range, m
            (``safety.r_comm``).
        goal: scale of the goal distance, m (``env.goal_scale``).
    """

    position: float = 10.0
    velocity: float = 3.5
    sensing_radius: float = 5.0
    obstacle_speed: float = 3.5
    comm_range: float = 10.0
    goal: float = 250.0

    def __post_init__(self) -> None:
        for name in (
            "position",
            "velocity",
            "sensing_radius",
            "obstacle_speed",
            "comm_range",
            "goal",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(
                    f"ObservationScale.{name}: must be a finite number > 0, got {value!r}"
                )

    @classmethod
    def from_config(cls, cfg: Config) -> ObservationScale:
        """The scales of ``cfg``: ``env.obs_scale``, ``dynamics.v_max``, ``safety.r_u``,
        ``safety.r_comm``, ``env.goal_scale``."""
        v_max = cfg.dynamics.v_max
        return cls(
            position=cfg.env.obs_scale,
            velocity=v_max,
            sensing_radius=cfg.safety.r_u,
            obstacle_speed=v_max,
            comm_range=cfg.safety.r_comm,
            goal=cfg.env.goal_scale,
        )


@dataclass(frozen=True)
class ObservationLayout:
    """Fixed layout of one agent's observation vector.

    Args:
        k_neighbours: neighbour slots, ≥ 0.
        k_obstacles: obstacle slots, ≥ 0.
        n_lidar: lidar rays, ≥ 0.
        k_ranges: obstacle-range slots, ≥ 0.
        fold: one more entry, the column fold β ∈ [0, 1] of the formation reference
            (``passage.enabled``, docs/model.md §4.6); without it the layout is v1's.
    """

    k_neighbours: int
    k_obstacles: int
    n_lidar: int = 0
    k_ranges: int = 0
    fold: bool = False
    slices: dict[str, slice] = field(init=False, repr=False, compare=False)
    size: int = field(init=False, repr=False, compare=False)
    # float64 copies of low / high for clipping (built once: the properties return new arrays)
    _low64: FloatArray = field(init=False, repr=False, compare=False)
    _high64: FloatArray = field(init=False, repr=False, compare=False)

    @classmethod
    def from_config(cls, cfg: Config) -> ObservationLayout:
        """The layout the env builds from ``cfg.env`` (its slot counts)."""
        e = cfg.env
        return cls(
            k_neighbours=e.k_neighbours, k_obstacles=e.k_obstacles, n_lidar=e.n_lidar,
            k_ranges=e.k_ranges, fold=cfg.passage.enabled,
        )  # fmt: skip

    def __post_init__(self) -> None:
        for name in ("k_neighbours", "k_obstacles", "n_lidar", "k_ranges"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise ValueError(f"{name}: expected an integer ≥ 0, got {value!r}")
        sizes = dict.fromkeys(_FIXED, 3)
        sizes["goal_dist"] = 1
        sizes["anchor"] = NEIGHBOUR_FEATURES
        sizes["neighbours"] = self.k_neighbours * NEIGHBOUR_FEATURES
        sizes["obstacles"] = self.k_obstacles * OBSTACLE_FEATURES
        sizes["obstacle_ranges"] = self.k_ranges
        sizes["lidar"] = self.n_lidar
        sizes["fold"] = int(bool(self.fold))
        slices: dict[str, slice] = {}
        start = 0
        for name in NAMES:
            slices[name] = slice(start, start + sizes[name])
            start += sizes[name]
        object.__setattr__(self, "slices", slices)
        object.__setattr__(self, "size", start)
        object.__setattr__(self, "_low64", self.low.astype(np.float64))
        object.__setattr__(self, "_high64", self.high.astype(np.float64))

    @property
    def low(self) -> Float32Array:
        """(size,) lower bounds of the Box: −1, except 0 for masks, distances and lidar."""
        low = -np.ones(self.size, dtype=np.float32)
        for name in ("goal_dist", "obstacle_ranges", "lidar", "fold"):
            low[self.slices[name]] = 0.0
        low[self._mask_indices()] = 0.0
        return low

    @property
    def high(self) -> Float32Array:
        """(size,) upper bounds of the Box: 1 everywhere."""
        return np.ones(self.size, dtype=np.float32)

    def _mask_indices(self) -> npt.NDArray[np.int64]:
        nb = self.slices["neighbours"].start + NEIGHBOUR_FEATURES * np.arange(self.k_neighbours)
        ob = self.slices["obstacles"].start + OBSTACLE_FEATURES * np.arange(self.k_obstacles)
        anchor = [self.slices["anchor"].start + 9]
        return np.concatenate([anchor, nb + 9, ob + 6]).astype(np.int64)

    def decode(
        self, obs: npt.ArrayLike, scale: ObservationScale | None = None
    ) -> dict[str, npt.NDArray[np.floating]]:
        """Split observations into named parts.

        Args:
            obs: (..., size) observations.
            scale: with the env's :class:`ObservationScale`, every part is returned in SI
                units (m, m/s; the ranges in m, ``r_u`` where there is none) instead of
                normalised. Entries the encoder clipped stay clipped.

        Returns:
            The names of :data:`NAMES`: the fixed parts (..., 3), ``goal_dist`` (...),
            ``anchor`` (..., 10), ``neighbours`` (..., k_n, 10), ``obstacles``
            (..., k_o, 7), ``obstacle_ranges`` (..., k_r), ``lidar`` (..., n_l), ``fold``
            (..., 0 or 1); plus views
            ``anchor_rel_pos``, ``anchor_rel_vel``, ``anchor_e_p`` (..., 3),
            ``anchor_mask`` (...), ``neighbour_rel_pos``, ``neighbour_rel_vel``,
            ``neighbour_e_p`` (..., k_n, 3), ``neighbour_mask`` (..., k_n),
            ``obstacle_rel_pos``, ``obstacle_vel`` (..., k_o, 3) and ``obstacle_mask``
            (..., k_o).

        Raises:
            ValueError: the last axis is not ``size``.
        """
        a = np.asarray(obs)
        if a.ndim == 0 or a.shape[-1] != self.size:
            raise ValueError(f"obs: expected shape (..., {self.size}), got {a.shape}")
        if scale is not None:
            a = a * self._unscale(scale)
        lead = a.shape[:-1]
        out: dict[str, npt.NDArray[np.floating]] = {n: a[..., self.slices[n]] for n in _FIXED}
        out["goal_dist"] = a[..., self.slices["goal_dist"].start]
        anchor = a[..., self.slices["anchor"]]
        nb = a[..., self.slices["neighbours"]].reshape(*lead, self.k_neighbours, NEIGHBOUR_FEATURES)
        ob = a[..., self.slices["obstacles"]].reshape(*lead, self.k_obstacles, OBSTACLE_FEATURES)
        out["anchor"] = anchor
        out["neighbours"] = nb
        out["obstacles"] = ob
        out["obstacle_ranges"] = a[..., self.slices["obstacle_ranges"]]
        out["lidar"] = a[..., self.slices["lidar"]]
        out["fold"] = a[..., self.slices["fold"]]
        out["anchor_rel_pos"] = anchor[..., 0:3]
        out["anchor_rel_vel"] = anchor[..., 3:6]
        out["anchor_e_p"] = anchor[..., 6:9]
        out["anchor_mask"] = anchor[..., 9]
        out["neighbour_rel_pos"] = nb[..., 0:3]
        out["neighbour_rel_vel"] = nb[..., 3:6]
        out["neighbour_e_p"] = nb[..., 6:9]
        out["neighbour_mask"] = nb[..., 9]
        out["obstacle_rel_pos"] = ob[..., 0:3]
        out["obstacle_vel"] = ob[..., 3:6]
        out["obstacle_mask"] = ob[..., 6]
        return out

    def _unscale(self, scale: ObservationScale) -> FloatArray:
        """(size,) factors turning a normalised observation into SI units (masks, unit
        vectors and lidar fractions keep factor 1); built once per (layout, scale), read-only
        (a tenth of the controller's step: scripts/bench_controller.py)."""
        return _unscale_factors(self, scale)

    def _build_unscale(self, scale: ObservationScale) -> FloatArray:
        """:meth:`_unscale`, computed."""
        f = np.ones(self.size)
        sl = self.slices
        f[0:21] = _fixed_scales(scale.position, scale.velocity)
        f[sl["goal_dist"]] = scale.goal
        slot = np.append(_neighbour_scales(scale.comm_range, scale.velocity, scale.position), 1)
        f[sl["anchor"]] = slot
        f[sl["neighbours"]] = np.tile(slot, self.k_neighbours)
        ob = np.repeat([scale.sensing_radius, scale.obstacle_speed, 1.0], [3, 3, 1])
        f[sl["obstacles"]] = np.tile(ob, self.k_obstacles)
        f[sl["obstacle_ranges"]] = scale.sensing_radius
        f.flags.writeable = False
        return f


@functools.lru_cache(maxsize=64)
def _unscale_factors(layout: ObservationLayout, scale: ObservationScale) -> FloatArray:
    """:meth:`ObservationLayout._unscale`, cached (both are frozen and hashable)."""
    return layout._build_unscale(scale)


def _rows(x: npt.ArrayLike, name: str, n: int) -> FloatArray:
    a = np.asarray(x, dtype=np.float64)
    if a.shape == (3,):
        a = np.broadcast_to(a, (n, 3))
    if a.shape != (n, 3):
        raise ValueError(f"{name}: expected shape ({n}, 3) or (3,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or inf")
    return a


def nearest_neighbours(
    p: FloatArray,
    alive: BoolArray,
    k: int,
    comm_range: float,
    *,
    pairs: BoolArray | None = None,
) -> tuple[npt.NDArray[np.int64], BoolArray]:
    """Indices of the k nearest alive other UAVs within ``comm_range`` of each UAV.

    Args:
        p: (N, 3) positions, m (or (B, N, 3): B teams at once).
        alive: (N,) bool (or (B, N)).
        k: slots per UAV.
        comm_range: communication range, m.
        pairs: (N, N) bool, which UAVs j row i may report (default: every other UAV).

    Returns:
        ``(index, valid)``, each (N, k) (or (B, N, k)): neighbour indices within the team
        (nearest first; 0 where invalid) and whether the slot holds a neighbour.
    """
    n = p.shape[-2]
    lead = p.shape[:-2]
    diff = p[..., :, None, :] - p[..., None, :, :]
    d = np.sqrt(np.add.reduce(diff * diff, axis=-1))  # = np.linalg.norm(diff, axis=-1)
    ok = d <= comm_range
    ok &= ~np.eye(n, dtype=bool) if pairs is None else pairs
    ok &= alive[..., None, :]  # broadcast over rows
    kk = min(k, max(n - 1, 0))
    if kk == 0:
        return np.zeros((*lead, n, k), dtype=np.int64), np.zeros((*lead, n, k), dtype=bool)
    order = np.where(ok, d, np.inf).argsort(axis=-1, kind="stable")[..., :kk]
    # the finite (in-range) distances sort first, so slot j holds a neighbour iff
    # j < the row's number of neighbours in range
    valid = np.arange(kk) < ok.sum(axis=-1)[..., None]
    index = np.where(valid, order, 0)
    if kk < k:  # fewer other UAVs than slots: the rest are empty
        index_k = np.zeros((*lead, n, k), dtype=np.int64)
        valid_k = np.zeros((*lead, n, k), dtype=bool)
        index_k[..., :kk] = index
        valid_k[..., :kk] = valid
        return index_k, valid_k
    return index, valid


def neighbour_pairs(off_diagonal: BoolArray) -> BoolArray:
    """(N, N) pairs the neighbour slots may hold: every other UAV for U1, every other UAV
    but U1 for the others (U1 has its own ``anchor`` slot)."""
    pairs = off_diagonal.copy()
    pairs[:, ANCHOR] = False
    pairs[ANCHOR] = off_diagonal[ANCHOR]
    return pairs


def encode_observations(
    layout: ObservationLayout,
    p: npt.ArrayLike,
    v: npt.ArrayLike,
    e_p: npt.ArrayLike,
    e_v: npt.ArrayLike,
    leader_p: npt.ArrayLike,
    leader_v: npt.ArrayLike,
    local_target: npt.ArrayLike,
    path_point: npt.ArrayLike,
    goal: npt.ArrayLike,
    obs_points: npt.ArrayLike,
    obs_vel: npt.ArrayLike,
    obs_mask: npt.ArrayLike,
    alive: npt.ArrayLike,
    lidar: npt.ArrayLike | None,
    scale: ObservationScale,
    *,
    off_diagonal: BoolArray | None = None,
    check: bool = True,
) -> Float32Array:
    """Observations of all N UAVs (the layout of the module doc).

    Args:
        layout: the layout.
        p: (N, 3) positions, m, world frame.
        v: (N, 3) velocities, m/s.
        e_p: (N, 3) formation position errors, m.
        e_v: (N, 3) formation velocity errors, m/s.
        leader_p: (3,) leader position, m.
        leader_v: (3,) leader velocity, m/s.
        local_target: (3,) or (N, 3) local target, m.
        path_point: (3,) or (N, 3) each UAV's nearest path point, m.
        goal: (3,) mission goal, m.
        obs_points: (N, K, 3) sensed obstacle points, m (NaN where masked); the slots take
            the nearest ones (K ≥ the layout's obstacle and range slots fills them all).
        obs_vel: (N, K, 3) obstacle velocities, m/s.
        obs_mask: (N, K) bool, True where valid; points beyond ``scale.sensing_radius`` are
            masked out here too.
        alive: (N,) bool; dead UAVs are nobody's neighbour (nor anchor).
        lidar: (N, n_lidar) hit fractions in [0, 1], or None when ``layout.n_lidar == 0``.
        scale: normalisation (``scale.comm_range`` is the neighbour range).
        off_diagonal: the (N, N) ``~eye`` mask, if the caller keeps one.
        check: validate the inputs (and sort each UAV's obstacle points nearest first, valid
            ones before masked ones); ``False`` for float64 arrays of the documented shapes —
            or of B teams at once: every per-UAV array (B, N, ·), the per-team vectors
            ``leader_p``, ``leader_v``, ``goal`` (B, 1, 3), the result (B, N, size) — whose
            every value is finite — masked entries included — and whose obstacle points
            are already so sorted, as :meth:`uav_env.sim.world.World.nearby_obstacles`
            returns them (the env's step).

    Returns:
        (N, layout.size) float32, every entry within ``[layout.low, layout.high]``.

    Raises:
        ValueError: inconsistent shapes, non-finite values or missing lidar (named).
    """
    if check:
        p, v, e_p, e_v, leader_p, leader_v, local_target, path_point, goal, obs_points, \
            obs_vel, obs_mask, alive, lidar = _check_encode_inputs(
                layout, p, v, e_p, e_v, leader_p, leader_v, local_target, path_point, goal,
                obs_points, obs_vel, obs_mask, alive, lidar, scale,
            )  # fmt: skip
    pa, va, ep = np.asarray(p), np.asarray(v), np.asarray(e_p)
    pts, ovel, omask, al = (np.asarray(a) for a in (obs_points, obs_vel, obs_mask, alive))
    lead = pa.shape[:-2]  # () for one team, (B,) for a batch of teams
    n = pa.shape[-2]
    if off_diagonal is None:
        off_diagonal = ~np.eye(n, dtype=bool)
    obs = np.zeros((*lead, n, layout.size), dtype=np.float64)
    sl = layout.slices
    ps, vs = scale.position, scale.velocity

    # the seven fixed 3-vectors, each divided by its scale in one pass at the end
    obs[..., 0:3] = va
    obs[..., 3:6] = ep
    obs[..., 6:9] = e_v
    np.subtract(leader_p, pa, out=obs[..., 9:12])
    np.subtract(leader_v, va, out=obs[..., 12:15])
    np.subtract(local_target, pa, out=obs[..., 15:18])
    np.subtract(path_point, pa, out=obs[..., 18:21])
    fixed = obs[..., 0:21]
    np.divide(fixed, _fixed_scales(ps, vs), out=fixed)
    to_goal = np.asarray(goal) - pa
    goal_dist = np.sqrt(np.add.reduce(to_goal * to_goal, axis=-1))
    np.divide(to_goal, np.where(goal_dist > 0.0, goal_dist, 1.0)[..., None], out=obs[..., 21:24])
    obs[..., sl["goal_dist"].start] = goal_dist / scale.goal

    # The neighbour-like blocks are written through (..., n, k, features) views of ``obs``
    # (splitting its contiguous last axis never copies). Their features
    # [rel pos, rel vel, their e_p] = table[j] − own, with the own e_p part 0 (x − 0 = x).
    comm = scale.comm_range
    table = np.concatenate([pa, va, ep], axis=-1)  # (..., N, 9)
    own = table.copy()
    own[..., 6:9] = 0.0
    slot_scales = _neighbour_scales(comm, vs, ps)
    anchor = obs[..., sl["anchor"]]
    np.subtract(table[..., ANCHOR : ANCHOR + 1, :], own, out=anchor[..., 0:9])
    rel_anchor = anchor[..., 0:3]  # p_U1 − p_i, m (not yet scaled)
    seen = np.sqrt(np.add.reduce(rel_anchor * rel_anchor, axis=-1)) <= comm
    np.divide(anchor[..., 0:9], slot_scales, out=anchor[..., 0:9])
    anchor[..., 9] = 1.0
    # empty slots all zero (copyto with where: one pass, no boolean-index gather)
    visible = seen & off_diagonal[ANCHOR] & al[..., ANCHOR : ANCHOR + 1]
    np.copyto(anchor, 0.0, where=~visible[..., None])

    k_n = layout.k_neighbours
    if k_n > 0:
        idx, valid = nearest_neighbours(pa, al, k_n, comm, pairs=_neighbour_pairs_of(n))
        nb = obs[..., sl["neighbours"]].reshape(*lead, n, k_n, NEIGHBOUR_FEATURES)
        rel = nb[..., 0:9]
        # table[..., idx, :] of each team: (..., N, k_n, 9)
        if lead:
            gathered = np.take_along_axis(table[..., None, :, :], idx[..., None], axis=-2)
        else:
            gathered = table[idx]
        np.subtract(gathered, own[..., None, :], out=rel)
        np.divide(rel, slot_scales, out=rel)
        nb[..., 9] = 1.0
        np.copyto(nb, 0.0, where=~valid[..., None])

    k_o, k_r = layout.k_obstacles, layout.k_ranges
    kk = min(max(k_o, k_r), pts.shape[-2])  # the slots are the first kk points (nearest first)
    if k_r > 0:
        obs[..., sl["obstacle_ranges"]] = 1.0
    if kk > 0 and omask[..., :kk].any():  # else every slot stays empty
        r_u = scale.sensing_radius
        rel = pts[..., :kk, :] - pa[..., None, :]
        dist = np.sqrt(np.add.reduce(rel * rel, axis=-1))  # = np.linalg.norm(rel, axis=-1)
        ok = omask[..., :kk] & (dist <= r_u)
        if k_o > 0:
            ko = min(k_o, kk)
            ob = obs[..., sl["obstacles"]].reshape(*lead, n, k_o, OBSTACLE_FEATURES)[..., :ko, :]
            np.divide(rel[..., :ko, :], r_u, out=ob[..., 0:3])
            np.divide(ovel[..., :ko, :], scale.obstacle_speed, out=ob[..., 3:6])
            ob[..., 6] = 1.0
            np.copyto(ob, 0.0, where=~ok[..., :ko, None])
        if k_r > 0:
            kr = min(k_r, kk)
            ranges = obs[..., sl["obstacle_ranges"]]
            ranges[..., :kr] = np.where(ok[..., :kr], dist[..., :kr] / r_u, 1.0)

    if layout.n_lidar > 0:
        obs[..., sl["lidar"]] = lidar

    obs.clip(layout._low64, layout._high64, out=obs)
    return obs.astype(np.float32)


def _check_encode_inputs(
    layout: ObservationLayout,
    p: npt.ArrayLike,
    v: npt.ArrayLike,
    e_p: npt.ArrayLike,
    e_v: npt.ArrayLike,
    leader_p: npt.ArrayLike,
    leader_v: npt.ArrayLike,
    local_target: npt.ArrayLike,
    path_point: npt.ArrayLike,
    goal: npt.ArrayLike,
    obs_points: npt.ArrayLike,
    obs_vel: npt.ArrayLike,
    obs_mask: npt.ArrayLike,
    alive: npt.ArrayLike,
    lidar: npt.ArrayLike | None,
    scale: ObservationScale,
) -> tuple[Any, ...]:
    """The inputs of :func:`encode_observations` as checked float64 / bool arrays, with
    non-finite obstacle entries turned into masked, finite ones.

    Raises:
        ValueError: naming the first input that is wrong.
    """
    pa = np.asarray(p, dtype=np.float64)
    if pa.ndim != 2 or pa.shape[1] != 3:
        raise ValueError(f"p: expected shape (N, 3), got {pa.shape}")
    n = pa.shape[0]
    pa = _rows(pa, "p", n)
    va = _rows(v, "v", n)
    ep = _rows(e_p, "e_p", n)
    ev = _rows(e_v, "e_v", n)
    lp = _rows(leader_p, "leader_p", n)
    lv = _rows(leader_v, "leader_v", n)
    tgt = _rows(local_target, "local_target", n)
    pth = _rows(path_point, "path_point", n)
    g = np.asarray(goal, dtype=np.float64)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ValueError(f"goal: expected a finite (3,) vector, got shape {g.shape}")
    al = np.asarray(alive)
    if al.shape != (n,) or al.dtype != np.bool_:
        raise ValueError(f"alive: expected a ({n},) bool array, got {al.shape} {al.dtype}")
    pts = np.asarray(obs_points, dtype=np.float64)
    if pts.ndim != 3 or pts.shape[0] != n or pts.shape[2] != 3:
        raise ValueError(f"obs_points: expected shape ({n}, K, 3), got {pts.shape}")
    ovel = np.asarray(obs_vel, dtype=np.float64)
    if ovel.shape != pts.shape:
        raise ValueError(f"obs_vel: expected shape {pts.shape}, got {ovel.shape}")
    omask = np.asarray(obs_mask)
    if omask.shape != pts.shape[:2] or omask.dtype != np.bool_:
        raise ValueError(
            f"obs_mask: expected a {pts.shape[:2]} bool array, got {omask.shape} {omask.dtype}"
        )
    li: FloatArray | None = None
    if layout.n_lidar > 0:
        if lidar is None:
            raise ValueError(f"lidar: layout has n_lidar={layout.n_lidar} but lidar is None")
        li = np.asarray(lidar, dtype=np.float64)
        if li.shape != (n, layout.n_lidar):
            raise ValueError(f"lidar: expected shape ({n}, {layout.n_lidar}), got {li.shape}")
        if np.any(np.isnan(li)):
            raise ValueError("lidar: contains NaN")
    elif lidar is not None and np.size(lidar) != 0:
        raise ValueError("lidar: given but layout.n_lidar is 0")
    # non-finite obstacle entries are not sensed: zero relative position and velocity, masked
    finite = np.all(np.isfinite(pts), axis=2) & np.all(np.isfinite(ovel), axis=2)
    if not finite.all():
        pts = np.where(finite[..., None], pts, pa[:, None, :])  # rel = p − p = 0 exactly
        ovel = np.where(finite[..., None], ovel, 0.0)
        omask = omask & finite
    # nearest first, the valid points within the sensing radius before the others
    rel = pts - pa[:, None, :]
    dist = np.sqrt(np.add.reduce(rel * rel, axis=2))
    key = np.where(omask & (dist <= scale.sensing_radius), dist, np.inf)
    order = key.argsort(axis=1, kind="stable")
    rows = np.arange(n)[:, None]
    pts, ovel = pts[rows, order], ovel[rows, order]
    omask = omask[rows, order] & np.isfinite(key[rows, order])
    return pa, va, ep, ev, lp, lv, tgt, pth, g, pts, ovel, omask, al, li


@functools.lru_cache(maxsize=64)
def _neighbour_pairs_of(n: int) -> BoolArray:
    """(N, N) :func:`neighbour_pairs` of the ``~eye`` mask (read-only, cached per N)."""
    out = neighbour_pairs(~np.eye(n, dtype=bool))
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=64)
def _fixed_scales(ps: float, vs: float) -> FloatArray:
    """(21,) divisors of the fixed part, in layout order (read-only, cached per scale)."""
    out = np.repeat([vs, ps, vs, ps, 2.0 * vs, ps, ps], 3)
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=64)
def _neighbour_scales(r_comm: float, vs: float, ps: float) -> FloatArray:
    """(9,) divisors of a neighbour slot's rel pos, rel vel, e_p (read-only, cached)."""
    out = np.repeat([r_comm, 2.0 * vs, ps], 3)
    out.setflags(write=False)
    return out


__all__ = [
    "ANCHOR",
    "NAMES",
    "NEIGHBOUR_FEATURES",
    "OBSTACLE_FEATURES",
    "ObservationLayout",
    "ObservationScale",
    "encode_observations",
    "nearest_neighbours",
]
