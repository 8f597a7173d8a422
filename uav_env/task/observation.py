"""Observation layout (encode / decode) and neighbour / obstacle sensing (SPEC §1).

Every agent observes a fixed-size float32 vector, the same size for every N. All entries are
normalised and clipped, so the Box bounds are finite: relative positions and velocities lie in
[−1, 1], masks and lidar ranges in [0, 1]. Layout (fixed order; ``k_n`` neighbours,
``k_o`` obstacle points, ``n_l`` lidar rays; "rel" = other − own, world frame)::

    name              size          content (÷ scale)
    velocity          3             own v / v_scale
    e_p               3             formation position error p_i − (p_0 + d_i) / pos_scale
    e_v               3             formation velocity error v_i − v_0 / v_scale
    leader_rel_pos    3             p_0 − p_i / pos_scale
    leader_rel_vel    3             v_0 − v_i / (2 v_scale)
    local_target_rel  3             s_local − p_i / pos_scale
    path_point_rel    3             nearest global-path point − p_i / pos_scale
    neighbours        k_n × 10      per slot: rel pos / r_comm (3), rel vel / (2 v_scale) (3),
                                    their e_p / pos_scale (3), mask (1)
    obstacles         k_o × 7       per slot: rel pos / r_u (3), obstacle velocity
                                    / obstacle_speed (3), mask (1)
    lidar             n_l           ray hit fraction (1 = nothing within range)

Neighbour slots hold the k nearest *alive* other UAVs within the communication range, nearest
first; obstacle slots the k nearest valid points within ``r_u``, nearest first. Empty slots
are all zero (mask 0). Whatever a UAV cannot perceive is not in its observation.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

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
)
NAMES: tuple[str, ...] = (*_FIXED, "neighbours", "obstacles", "lidar")


@dataclass(frozen=True)
class ObservationScale:
    """Normalisation of the observation entries, derived from the run's configuration.

    Attributes:
        position: scale of errors and relative positions to leader, target and path, m
            (``env.obs_scale``).
        velocity: velocity scale, m/s (``dynamics.v_max``).
        sensing_radius: scale of obstacle positions, m (``safety.r_u``).
        obstacle_speed: scale of obstacle velocities, m/s (``dynamics.v_max``).
    """

    position: float = 10.0
    velocity: float = 3.5
    sensing_radius: float = 5.0
    obstacle_speed: float = 3.5

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "sensing_radius", "obstacle_speed"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(
                    f"ObservationScale.{name}: must be a finite number > 0, got {value!r}"
                )

    @classmethod
    def from_config(cls, cfg: Config) -> ObservationScale:
        """The scales of ``cfg``: ``env.obs_scale``, ``dynamics.v_max``, ``safety.r_u``."""
        v_max = cfg.dynamics.v_max
        return cls(
            position=cfg.env.obs_scale,
            velocity=v_max,
            sensing_radius=cfg.safety.r_u,
            obstacle_speed=v_max,
        )


@dataclass(frozen=True)
class ObservationLayout:
    """Fixed layout of one agent's observation vector.

    Args:
        k_neighbours: neighbour slots, ≥ 0.
        k_obstacles: obstacle slots, ≥ 0.
        n_lidar: lidar rays, ≥ 0.
    """

    k_neighbours: int
    k_obstacles: int
    n_lidar: int = 0
    slices: dict[str, slice] = field(init=False, repr=False, compare=False)
    size: int = field(init=False, repr=False, compare=False)
    # float64 copies of low / high for clipping (built once: the properties return new arrays)
    _low64: FloatArray = field(init=False, repr=False, compare=False)
    _high64: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("k_neighbours", "k_obstacles", "n_lidar"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise ValueError(f"{name}: expected an integer ≥ 0, got {value!r}")
        sizes = dict.fromkeys(_FIXED, 3)
        sizes["neighbours"] = self.k_neighbours * NEIGHBOUR_FEATURES
        sizes["obstacles"] = self.k_obstacles * OBSTACLE_FEATURES
        sizes["lidar"] = self.n_lidar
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
        """(size,) lower bounds of the Box: −1, except 0 for masks and lidar."""
        low = -np.ones(self.size, dtype=np.float32)
        low[self.slices["lidar"]] = 0.0
        low[self._mask_indices()] = 0.0
        return low

    @property
    def high(self) -> Float32Array:
        """(size,) upper bounds of the Box: 1 everywhere."""
        return np.ones(self.size, dtype=np.float32)

    def _mask_indices(self) -> npt.NDArray[np.int64]:
        nb = self.slices["neighbours"].start + NEIGHBOUR_FEATURES * np.arange(self.k_neighbours)
        ob = self.slices["obstacles"].start + OBSTACLE_FEATURES * np.arange(self.k_obstacles)
        return np.concatenate([nb + 9, ob + 6]).astype(np.int64)

    def decode(self, obs: npt.ArrayLike) -> dict[str, npt.NDArray[np.floating]]:
        """Split observations into named parts (still normalised).

        Args:
            obs: (..., size) observations.

        Returns:
            The names of :data:`NAMES`, each (..., 3) for the fixed parts, ``neighbours``
            (..., k_n, 10), ``obstacles`` (..., k_o, 7), ``lidar`` (..., n_l); plus views
            ``neighbour_rel_pos``, ``neighbour_rel_vel``, ``neighbour_e_p`` (..., k_n, 3),
            ``neighbour_mask`` (..., k_n), ``obstacle_rel_pos``, ``obstacle_vel``
            (..., k_o, 3) and ``obstacle_mask`` (..., k_o).

        Raises:
            ValueError: the last axis is not ``size``.
        """
        a = np.asarray(obs)
        if a.ndim == 0 or a.shape[-1] != self.size:
            raise ValueError(f"obs: expected shape (..., {self.size}), got {a.shape}")
        lead = a.shape[:-1]
        out: dict[str, npt.NDArray[np.floating]] = {n: a[..., self.slices[n]] for n in _FIXED}
        nb = a[..., self.slices["neighbours"]].reshape(*lead, self.k_neighbours, NEIGHBOUR_FEATURES)
        ob = a[..., self.slices["obstacles"]].reshape(*lead, self.k_obstacles, OBSTACLE_FEATURES)
        out["neighbours"] = nb
        out["obstacles"] = ob
        out["lidar"] = a[..., self.slices["lidar"]]
        out["neighbour_rel_pos"] = nb[..., 0:3]
        out["neighbour_rel_vel"] = nb[..., 3:6]
        out["neighbour_e_p"] = nb[..., 6:9]
        out["neighbour_mask"] = nb[..., 9]
        out["obstacle_rel_pos"] = ob[..., 0:3]
        out["obstacle_vel"] = ob[..., 3:6]
        out["obstacle_mask"] = ob[..., 6]
        return out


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
    p: FloatArray, alive: BoolArray, k: int, comm_range: float
) -> tuple[npt.NDArray[np.int64], BoolArray]:
    """Indices of the k nearest alive other UAVs within ``comm_range`` of each UAV.

    Args:
        p: (N, 3) positions, m.
        alive: (N,) bool.
        k: slots per UAV.
        comm_range: communication range, m.

    Returns:
        ``(index, valid)``, each (N, k): neighbour indices (nearest first; 0 where invalid)
        and whether the slot holds a neighbour.
    """
    n = p.shape[0]
    return _nearest_neighbours(p, alive, k, comm_range, ~np.eye(n, dtype=bool))


def _nearest_neighbours(
    p: FloatArray, alive: BoolArray, k: int, comm_range: float, off_diagonal: BoolArray
) -> tuple[npt.NDArray[np.int64], BoolArray]:
    """:func:`nearest_neighbours` with the (N, N) ``~eye`` mask given (the env caches it)."""
    n = p.shape[0]
    diff = p[:, None, :] - p[None, :, :]
    d = np.sqrt(np.add.reduce(diff * diff, axis=2))  # = np.linalg.norm(diff, axis=2)
    ok = d <= comm_range
    ok &= off_diagonal
    ok &= alive  # broadcast over rows: alive[None, :]
    kk = min(k, max(n - 1, 0))
    if kk == 0:
        return np.zeros((n, k), dtype=np.int64), np.zeros((n, k), dtype=bool)
    order = np.where(ok, d, np.inf).argsort(axis=1, kind="stable")[:, :kk]
    # the finite (in-range) distances sort first, so slot j holds a neighbour iff
    # j < the row's number of neighbours in range
    valid = np.arange(kk) < ok.sum(axis=1)[:, None]
    index = np.where(valid, order, 0)
    if kk < k:  # fewer other UAVs than slots: the rest are empty
        index_k = np.zeros((n, k), dtype=np.int64)
        valid_k = np.zeros((n, k), dtype=bool)
        index_k[:, :kk] = index
        valid_k[:, :kk] = valid
        return index_k, valid_k
    return index, valid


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
    neighbour_range: float,
    obs_points: npt.ArrayLike,
    obs_vel: npt.ArrayLike,
    obs_mask: npt.ArrayLike,
    alive: npt.ArrayLike,
    lidar: npt.ArrayLike | None,
    scale: ObservationScale,
) -> Float32Array:
    """Observations of all N UAVs.

    Args:
        layout: the layout.
        p: (N, 3) positions, m, world frame.
        v: (N, 3) velocities, m/s.
        e_p: (N, 3) formation position errors, m.
        e_v: (N, 3) formation velocity errors, m/s.
        leader_p: (3,) leader position, m.
        leader_v: (3,) leader velocity, m/s.
        local_target: (3,) or (N, 3) local target, m.
        path_point: (3,) or (N, 3) nearest global-path point, m.
        neighbour_range: communication range, m, > 0.
        obs_points: (N, K, 3) sensed obstacle points, m (NaN where masked).
        obs_vel: (N, K, 3) obstacle velocities, m/s.
        obs_mask: (N, K) bool, True where valid; points beyond ``scale.sensing_radius`` are
            masked out here too.
        alive: (N,) bool; dead UAVs are nobody's neighbour.
        lidar: (N, n_lidar) hit fractions in [0, 1], or None when ``layout.n_lidar == 0``.
        scale: normalisation.

    Returns:
        (N, layout.size) float32, every entry within ``[layout.low, layout.high]``.

    Raises:
        ValueError: inconsistent shapes, non-finite values or missing lidar (named).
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
    if not (math.isfinite(neighbour_range) and neighbour_range > 0.0):
        raise ValueError(f"neighbour_range: must be a finite number > 0, got {neighbour_range!r}")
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
    return _encode_unchecked(
        layout, pa, va, ep, ev, lp, lv, tgt, pth, neighbour_range, pts, ovel, omask, al,
        None if layout.n_lidar == 0 else np.asarray(lidar, dtype=np.float64), scale,
        ~np.eye(n, dtype=bool),
    )  # fmt: skip


def _encode_unchecked(
    layout: ObservationLayout,
    p: FloatArray,
    v: FloatArray,
    e_p: FloatArray,
    e_v: FloatArray,
    leader_p: FloatArray,
    leader_v: FloatArray,
    local_target: FloatArray,
    path_point: FloatArray,
    neighbour_range: float,
    obs_points: FloatArray,
    obs_vel: FloatArray,
    obs_mask: BoolArray,
    alive: BoolArray,
    lidar: FloatArray | None,
    scale: ObservationScale,
    off_diagonal: BoolArray,
) -> Float32Array:
    """:func:`encode_observations` for inputs the caller has checked (the env's step).

    The arguments are float64 arrays of the shapes :func:`encode_observations` documents
    (``leader_p``, ``leader_v``, ``local_target``, ``path_point`` (3,) or (N, 3)), every
    value finite — obstacle points and velocities too, masked ones included — plus the
    (N, N) ``~eye`` mask. The arithmetic is that of the validated path, so the output is the
    same; it only skips the checks and groups the writes.
    """
    n = p.shape[0]
    obs = np.zeros((n, layout.size), dtype=np.float64)
    sl = layout.slices
    ps, vs = scale.position, scale.velocity

    # the seven fixed 3-vectors, each divided by its scale in one pass at the end
    obs[:, 0:3] = v
    obs[:, 3:6] = e_p
    obs[:, 6:9] = e_v
    np.subtract(leader_p, p, out=obs[:, 9:12])
    np.subtract(leader_v, v, out=obs[:, 12:15])
    np.subtract(local_target, p, out=obs[:, 15:18])
    np.subtract(path_point, p, out=obs[:, 18:21])
    fixed = obs[:, 0:21]
    np.divide(fixed, _fixed_scales(ps, vs), out=fixed)

    # The neighbour and obstacle blocks are written through (n, k, features) views of
    # ``obs`` (splitting its contiguous last axis never copies).
    k_n = layout.k_neighbours
    if k_n > 0:
        idx, valid = _nearest_neighbours(p, alive, k_n, neighbour_range, off_diagonal)
        nb = obs[:, sl["neighbours"]].reshape(n, k_n, NEIGHBOUR_FEATURES)
        # [rel pos, rel vel, their e_p] = table[idx] − own, with own e_p part 0 (x − 0 = x)
        table = np.concatenate([p, v, e_p], axis=1)  # (N, 9)
        own = table.copy()
        own[:, 6:9] = 0.0
        rel = nb[..., 0:9]
        np.subtract(table[idx], own[:, None, :], out=rel)
        np.divide(rel, _neighbour_scales(neighbour_range, vs, ps), out=rel)
        nb[..., 9] = 1.0
        nb[~valid] = 0.0

    k_o = layout.k_obstacles
    n_pts = obs_points.shape[1]
    if k_o > 0 and n_pts > 0 and obs_mask.any():  # else every slot stays zero
        r_u = scale.sensing_radius
        rel = obs_points - p[:, None, :]
        dist = np.sqrt(np.add.reduce(rel * rel, axis=2))  # = np.linalg.norm(rel, axis=2)
        ok = obs_mask & (dist <= r_u)
        kk = min(k_o, n_pts)
        order = np.where(ok, dist, np.inf).argsort(axis=1, kind="stable")[:, :kk]
        # the features of every sensed point, then the kk nearest gathered in one go
        feat = np.empty((n, n_pts, OBSTACLE_FEATURES))
        np.divide(rel, r_u, out=feat[..., 0:3])
        np.divide(obs_vel, scale.obstacle_speed, out=feat[..., 3:6])
        feat[..., 6] = 1.0
        feat[~ok] = 0.0
        ob = obs[:, sl["obstacles"]].reshape(n, k_o, OBSTACLE_FEATURES)
        ob[:, :kk] = feat[np.arange(n)[:, None], order]

    if layout.n_lidar > 0:
        obs[:, sl["lidar"]] = lidar

    obs.clip(layout._low64, layout._high64, out=obs)
    return obs.astype(np.float32)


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


def lidar_directions(n: int) -> FloatArray:
    """``n`` unit ray directions spread evenly over the sphere (Fibonacci lattice).

    Args:
        n: number of rays, ≥ 0.

    Returns:
        (n, 3) unit vectors, world frame.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n: expected an integer ≥ 0, got {n!r}")
    i = np.arange(n, dtype=np.float64) + 0.5
    z = 1.0 - 2.0 * i / max(n, 1)
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i  # golden angle
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


__all__ = [
    "NAMES",
    "NEIGHBOUR_FEATURES",
    "OBSTACLE_FEATURES",
    "ObservationLayout",
    "ObservationScale",
    "encode_observations",
    "lidar_directions",
    "nearest_neighbours",
]
