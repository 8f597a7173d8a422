"""Formation metrics of docs/model.md §6 (paper Tables 7–8), per step and per episode.

One module for the env (per-step ``infos`` and the end-of-episode summary) and for offline use
on recorded trajectories (:class:`Trajectory`). Dead UAVs (``alive`` False) are excluded from
every statistic from the step they die.

Definitions (``me(t)`` = mean over alive UAVs of ``‖e_i^p(t)‖``; a UAV's *slot* at the goal is
``goal + d_i``, its distance to it is ``‖e_i^p + p_0 − goal‖``):

* *arrived* — the rule that ends a mission in the env (:func:`uav_env.task.outcome.arrived`,
  docs/model.md §6.1): the leader is within ``goal_tolerance`` of the goal and every flying
  UAV within ``goal_tolerance`` of its slot, at a step after the start (row 0, the reset,
  ends nothing). ``flight_time`` is the time of the first such step from ``t[0]`` (the
  whole duration when it never arrived).
* ``target_reached`` — it arrived, and at that step *every* UAV flies (a UAV that crashed or
  was lost never arrives).
* ``success`` — ``target_reached`` with no collision at all and no UAV lost (the mission as
  the paper counts it: every UAV at its slot at the goal, none lost, none touched). An env
  episode whose summary says ``success`` ended at the step it arrived.
* ``lost`` — the number of UAVs that left the map: a UAV is lost at a step where it flies
  outside the trajectory's ``lost_box`` (the scene's bounds enlarged by ``env.lost_margin``
  on every side, :func:`lost_box_of`), the test the env's sensing makes on the same positions
  (its ``lost`` info; the env ends that UAV's episode there, so each counts once). ``None``
  when the trajectory has no ``lost_box`` (then ``success`` cannot rule a lost UAV out).
* ``collisions`` — number of collision onsets: a UAV's obstacle distance dropping below
  ``delta_safe`` (``obstacle_collisions``) plus a pair's distance dropping below ``r_s``
  (``uav_collisions``); a contact lasting several steps counts once.
* ``min_uav_distance``, ``min_obstacle_distance`` — minima over time and alive UAVs (``inf``
  when undefined).
* ``mean_formation_error`` — mean over time and alive UAVs of ``‖e_i^p‖``.
* modes (when given; 1 = formation mode, anything else = emergency mode): the swarm is in
  emergency mode when any alive UAV is. ``mode_switches`` counts the swarm's mode changes,
  ``uav_mode_switches`` the sum of every UAV's own changes. ``recovery_time`` is the mean, over
  every swarm switch emergency → formation at step k, of ``t[j] − t[k]`` with j ≥ k the first
  step from which ``me`` stays below ``settle_threshold`` for ``settle_steps`` steps;
  switches never followed by such a run are counted in ``unrecovered`` and left out of the
  mean (NaN when there is none). All four are ``None`` without modes.
* ``trapped`` — before arriving, at some step k ≥ K = ``round(trap_window / Δt)`` (Δt =
  ``t[1] − t[0]``, the steps being uniform), the leader moved less than ``trap_progress`` m
  since step k − K and the flying UAVs' mean distance to their slots fell by less, and the
  leader sensed no moving obstacle after step k − K (``leader_held``: it waits for them)
  (:func:`uav_env.task.outcome.trapped`, the env's rule: it ends the episode there when
  ``env.end_trapped``). ``trapped_time`` (s from ``t[0]``) and ``trapped_at`` (the leader's
  position, m) say where: the first such step; ``None`` when not trapped.
* ``max_oscillation`` — the largest amplitude of the *oscillation* of a UAV's formation error:
  ``max |‖e_i^p(t)‖ − m_i(t)|`` over time and flying UAVs, where ``m_i`` is the centred moving
  average of ``‖e_i^p‖`` over ``oscillation_window`` s. A slow excursion (a 2 m swerve around
  a building over several seconds) moves ``m_i`` with it and reads as almost nothing; jitter
  about the slot (what the paper's 0.033 m against a 4.18 m mean error measures) reads as its
  amplitude. NaN when the episode is shorter than the window.
* ``order_parameter`` — mean over time of ``Φ = ‖Σ v_i‖ / Σ ‖v_i‖`` (steps where every alive UAV
  hovers are skipped; NaN if all are).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from uav_env.config import Config
from uav_env.task.outcome import (
    arrived,
    distances,
    flying_mean,
    norm3,
    since_held,
    slot_distances,
    trap_steps,
    trapped,
)

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def lost_box_of(bounds_min: npt.ArrayLike, bounds_max: npt.ArrayLike, margin: float) -> FloatArray:
    """The box a UAV must stay inside not to be lost: the map box enlarged by ``margin``.

    The same arithmetic as the env's own box (``bounds_min − margin``, ``bounds_max +
    margin`` in float64), so a trajectory's :meth:`Trajectory.lost_flags` are exactly the
    env's per-step ``lost`` infos.

    Args:
        bounds_min: (3,) the scene's lower map corner, m.
        bounds_max: (3,) its upper corner, m.
        margin: ``env.lost_margin``, m, ≥ 0.

    Returns:
        (2, 3): the lower corner, then the upper one, m.

    Raises:
        ValueError: a corner not (3,) and finite, or a bad margin.
    """
    if not (math.isfinite(margin) and margin >= 0.0):
        raise ValueError(f"margin: must be a finite number ≥ 0, got {margin!r}")
    lo = np.asarray(bounds_min, dtype=np.float64) - margin
    hi = np.asarray(bounds_max, dtype=np.float64) + margin
    if (
        lo.shape != (3,)
        or hi.shape != (3,)
        or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)))
    ):
        raise ValueError(
            f"lost_box_of: the bounds must be two finite (3,) corners, got {lo.tolist()} and "
            f"{hi.tolist()}"
        )
    return np.stack([lo, hi])


def summary_kwargs(cfg: Config) -> dict[str, Any]:
    """Keyword arguments of :func:`formation_summary` from the run's configuration: the
    goal tolerance ``planner.eps_goal``, the safety distances and the ``metrics`` group."""
    m = cfg.metrics
    return {
        "goal_tolerance": cfg.planner.eps_goal,
        "r_s": cfg.safety.r_s,
        "delta_safe": cfg.safety.delta_safe,
        "settle_threshold": m.settle_error,
        "settle_steps": m.settle_steps,
        "trap_window": m.trap_window,
        "trap_progress": m.trap_progress,
        "oscillation_window": m.oscillation_window,
    }


@dataclass(frozen=True)
class Trajectory:
    """A recorded episode (T steps, N UAVs), world frame, SI units.

    Attributes:
        t: (T,) increasing times, s.
        p: (T, N, 3) positions, m.
        v: (T, N, 3) velocities, m/s.
        e_p: (T, N, 3) formation position errors ``p_i − (p_0 + d_i)``, m.
        leader_p: (T, 3) virtual-leader positions, m.
        min_obs_dist: (T, N) distance to the nearest obstacle surface, m (``inf`` if none).
        modes: (T, N) int controller modes (1 = formation), or None.
        alive: (T, N) bool.
        goal: (3,) goal, m.
        lost_box: optional (2, 3) lower and upper corner of the box a flying UAV must stay
            inside (:func:`lost_box_of`: the map box enlarged by ``env.lost_margin``), m; what
            ``lost`` of :func:`formation_summary` is counted against (``None``: unknown).
        leader_held: optional (T,) bool: the leader sensed a moving obstacle (the formation
            waits for it; no step of such a wait counts toward ``trapped``; ``None``:
            unknown, every step counts).
    """

    t: FloatArray
    p: FloatArray
    v: FloatArray
    e_p: FloatArray
    leader_p: FloatArray
    min_obs_dist: FloatArray
    modes: npt.NDArray[np.int64] | None
    alive: BoolArray
    goal: FloatArray
    lost_box: FloatArray | None = None
    leader_held: BoolArray | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=np.float64)
        if t.ndim != 1 or t.size < 1:
            raise ValueError(f"trajectory.t: expected shape (T ≥ 1,), got {t.shape}")
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0.0):
            raise ValueError("trajectory.t: must be finite and strictly increasing")
        p = np.asarray(self.p, dtype=np.float64)
        if p.ndim != 3 or p.shape[0] != t.size or p.shape[2] != 3:
            raise ValueError(f"trajectory.p: expected shape ({t.size}, N, 3), got {p.shape}")
        shape = p.shape
        conv: dict[str, Any] = {"t": t, "p": p}
        for name, want in (
            ("v", shape),
            ("e_p", shape),
            ("leader_p", (shape[0], 3)),
            ("min_obs_dist", shape[:2]),
            ("goal", (3,)),
        ):
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if a.shape != want:
                raise ValueError(f"trajectory.{name}: expected shape {want}, got {a.shape}")
            conv[name] = a
        for name in ("p", "v", "e_p", "leader_p", "goal"):
            if not np.all(np.isfinite(conv[name])):
                raise ValueError(f"trajectory.{name}: contains NaN or inf")
        if np.any(np.isnan(conv["min_obs_dist"])):
            raise ValueError("trajectory.min_obs_dist: contains NaN")
        alive = np.asarray(self.alive)
        if alive.shape != shape[:2] or alive.dtype != np.bool_:
            raise ValueError(
                f"trajectory.alive: expected a {shape[:2]} bool array, got "
                f"{alive.shape} {alive.dtype}"
            )
        conv["alive"] = alive
        if self.modes is not None:
            modes = np.asarray(self.modes)
            if modes.shape != shape[:2] or not np.issubdtype(modes.dtype, np.integer):
                raise ValueError(
                    f"trajectory.modes: expected a {shape[:2]} int array, got "
                    f"{modes.shape} {modes.dtype}"
                )
            conv["modes"] = modes.astype(np.int64)
        if self.lost_box is not None:
            box = np.asarray(self.lost_box, dtype=np.float64)
            if box.shape != (2, 3) or not np.all(np.isfinite(box)):
                raise ValueError(f"trajectory.lost_box: expected a finite (2, 3) array, got {box}")
            if np.any(box[0] > box[1]):
                raise ValueError(
                    f"trajectory.lost_box: lower corner {box[0].tolist()} above the upper "
                    f"{box[1].tolist()}"
                )
            conv["lost_box"] = box
        if self.leader_held is not None:
            held = np.asarray(self.leader_held)
            if held.shape != (t.size,) or held.dtype != np.bool_:
                raise ValueError(
                    f"trajectory.leader_held: expected a ({t.size},) bool array, got "
                    f"{held.shape} {held.dtype}"
                )
            conv["leader_held"] = held
        for name, value in conv.items():
            object.__setattr__(self, name, value)

    @property
    def num_steps(self) -> int:
        """T."""
        return int(self.t.size)

    @property
    def num_uavs(self) -> int:
        """N."""
        return int(self.p.shape[1])

    def lost_flags(self) -> BoolArray | None:
        """(T, N) whether each UAV is lost at each step: flying and outside :attr:`lost_box`
        (``p < lo`` or ``p > hi`` on some axis, as the env's sensing tests it); ``None``
        without a box."""
        if self.lost_box is None:
            return None
        lo, hi = self.lost_box
        outside = ((self.p < lo) | (self.p > hi)).any(axis=2)
        return np.asarray(self.alive & outside)


# ------------------------------------------------------------------------------ per step


def order_parameter(v: npt.ArrayLike) -> float:
    """``Φ = ‖Σ v_i‖ / Σ ‖v_i‖`` of (N, 3) velocities: 1 when all are parallel; NaN if all 0."""
    va = np.asarray(v, dtype=np.float64)
    if va.ndim != 2 or va.shape[1] != 3:
        raise ValueError(f"v: expected shape (N, 3), got {va.shape}")
    den = float(np.linalg.norm(va, axis=1).sum())
    if den <= 0.0:
        return math.nan
    return float(np.linalg.norm(va.sum(axis=0)) / den)


def pairwise_distances(p: npt.ArrayLike) -> FloatArray:
    """(N, N) distances between (N, 3) positions, m; ``inf`` on the diagonal."""
    pa = np.asarray(p, dtype=np.float64)
    if pa.ndim != 2 or pa.shape[1] != 3:
        raise ValueError(f"p: expected shape (N, 3), got {pa.shape}")
    d = np.linalg.norm(pa[:, None, :] - pa[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    return np.asarray(d)


def min_pairwise_distance(p: npt.ArrayLike) -> float:
    """Smallest distance between two of the (N, 3) positions, m; ``inf`` when N < 2."""
    d = pairwise_distances(p)
    return float(d.min()) if d.size else math.inf


def nearest_neighbour_distance(p: npt.ArrayLike, alive: npt.ArrayLike | None = None) -> FloatArray:
    """(N,) distance of each UAV to its nearest alive other UAV, m (``inf`` if none)."""
    d = pairwise_distances(p)
    n = d.shape[0]
    if alive is not None:
        al = np.asarray(alive)
        if al.shape != (n,) or al.dtype != np.bool_:
            raise ValueError(f"alive: expected a ({n},) bool array, got {al.shape} {al.dtype}")
        d = np.where(al[None, :], d, np.inf)
    return np.asarray(d.min(axis=1)) if n else np.zeros(0)


def step_metrics(
    p: npt.ArrayLike,
    e_p: npt.ArrayLike,
    min_obs_dist: npt.ArrayLike,
    alive: npt.ArrayLike,
    *,
    r_s: float,
    delta_safe: float,
) -> dict[str, FloatArray | BoolArray]:
    """Per-step, per-agent metrics for ``infos``.

    Args:
        p: (N, 3) positions, m.
        e_p: (N, 3) formation errors, m.
        min_obs_dist: (N,) obstacle distances, m.
        alive: (N,) bool.
        r_s: inter-UAV safety distance, m.
        delta_safe: obstacle safety distance, m.

    Returns:
        ``formation_error`` (N,) m, ``min_obstacle_distance`` (N,) m,
        ``min_neighbour_distance`` (N,) m, ``collided`` (N,) bool (obstacle closer than
        ``delta_safe`` or an alive UAV closer than ``r_s``).
    """
    pa = np.asarray(p, dtype=np.float64)
    ep = np.asarray(e_p, dtype=np.float64)
    if ep.shape != pa.shape:
        raise ValueError(f"e_p: expected shape {pa.shape}, got {ep.shape}")
    d_obs = np.asarray(min_obs_dist, dtype=np.float64)
    if d_obs.shape != pa.shape[:1]:
        raise ValueError(f"min_obs_dist: expected shape {pa.shape[:1]}, got {d_obs.shape}")
    d_nb = nearest_neighbour_distance(pa, alive)
    return {
        "formation_error": np.linalg.norm(ep, axis=1),
        "min_obstacle_distance": d_obs.copy(),
        "min_neighbour_distance": d_nb,
        "collided": (d_obs < delta_safe) | (d_nb < r_s),
    }


# ------------------------------------------------------------------------------ episode


def _onsets(flags: BoolArray) -> int:
    """Number of False → True transitions along axis 0 (a True first row counts)."""
    if flags.shape[0] == 0:
        return 0
    first = flags[0].sum()
    rises = (flags[1:] & ~flags[:-1]).sum()
    return int(first + rises)


def _settled_runs(me: FloatArray, threshold: float, steps: int) -> BoolArray:
    """(T,) whether ``me[j : j + steps]`` are all finite and below ``threshold``."""
    below = (np.isfinite(me) & (me < threshold)).astype(np.int64)
    cs = np.concatenate([[0], np.cumsum(below)])
    ok = np.zeros(me.shape[0], dtype=bool)
    if me.shape[0] >= steps:
        ok[: me.shape[0] - steps + 1] = (cs[steps:] - cs[:-steps]) == steps
    return ok


def _first_from(flags: BoolArray, start: int) -> int | None:
    """First index j ≥ ``start`` with ``flags[j]``, else None."""
    hits = np.flatnonzero(flags[start:])
    return int(start + hits[0]) if hits.size else None


def _max_oscillation(t: FloatArray, err: FloatArray, alive: BoolArray, window: float) -> float:
    """``max |err − moving average of err|`` over flying UAVs and the steps whose centred
    window of ``window`` s lies wholly inside the episode and the UAV's flight (module doc).

    Args:
        t: (T,) times, s. err: (T, N) error norms, m. alive: (T, N). window: s.
    """
    if t[-1] - t[0] < window:
        return math.nan
    dt = float(np.median(np.diff(t))) if t.size > 1 else window
    half = max(round(window / dt / 2), 1)
    width = 2 * half + 1
    if err.shape[0] < width:
        return math.nan
    flying = np.where(alive, err, 0.0)
    cs = np.concatenate([np.zeros((1, err.shape[1])), np.cumsum(flying, axis=0)])
    mean = (cs[width:] - cs[:-width]) / width  # centred at rows half .. T−half−1
    ca = np.concatenate([np.zeros((1, err.shape[1]), dtype=np.int64), np.cumsum(alive, axis=0)])
    whole = (ca[width:] - ca[:-width]) == width  # the UAV flew through the whole window
    dev = np.abs(err[half : err.shape[0] - half] - mean)
    dev = np.where(whole, dev, -np.inf)
    best = float(dev.max()) if dev.size else -math.inf
    return best if math.isfinite(best) else math.nan


def formation_summary(
    traj: Trajectory,
    *,
    goal_tolerance: float,
    r_s: float,
    delta_safe: float,
    settle_threshold: float,
    settle_steps: int,
    trap_window: float,
    trap_progress: float,
    oscillation_window: float = 1.0,
) -> dict[str, Any]:
    """Every formation metric of docs/model.md §6 for one episode (definitions in the module doc).

    Args:
        traj: the episode.
        goal_tolerance: m. r_s: inter-UAV safety distance, m. delta_safe: obstacle safety
            distance, m. settle_threshold: m. settle_steps: ≥ 1. trap_window: s.
            trap_progress: m. oscillation_window: s, > 0.

    Returns:
        A JSON-friendly mapping with the keys ``target_reached``, ``success``, ``collisions``,
        ``lost`` (``None`` without the trajectory's ``lost_box``), ``obstacle_collisions``,
        ``uav_collisions``, ``min_uav_distance``, ``min_obstacle_distance``,
        ``mean_formation_error``, ``recovery_time``, ``recovery_times``, ``unrecovered``,
        ``mode_switches``, ``uav_mode_switches``, ``trapped``, ``trapped_time``,
        ``trapped_at``, ``max_oscillation``,
        ``order_parameter``, ``flight_time``, ``num_steps``.

    Raises:
        ValueError: a threshold out of range (named).
    """
    for name, value in (
        ("goal_tolerance", goal_tolerance),
        ("trap_window", trap_window),
        ("settle_threshold", settle_threshold),
        ("oscillation_window", oscillation_window),
    ):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
    for name, value in (("r_s", r_s), ("delta_safe", delta_safe), ("trap_progress", trap_progress)):
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name}: must be a finite number ≥ 0, got {value!r}")
    if isinstance(settle_steps, bool) or not isinstance(settle_steps, int) or settle_steps < 1:
        raise ValueError(f"settle_steps: must be an integer ≥ 1, got {settle_steps!r}")

    t, alive = traj.t, traj.alive
    n_steps, n = alive.shape
    any_alive = alive.any(axis=1)
    err = np.linalg.norm(traj.e_p, axis=2)  # (T, N)
    with np.errstate(invalid="ignore"):
        me = np.where(
            any_alive,
            np.where(alive, err, 0.0).sum(axis=1) / np.maximum(alive.sum(axis=1), 1),
            np.nan,
        )

    settled = _settled_runs(me, settle_threshold, settle_steps)

    # arrived (the env's end), target reached, flight time: docs/model.md §6.1
    goal = np.asarray(traj.goal, dtype=np.float64)
    slot = slot_distances(traj.e_p, traj.leader_p, goal)  # (T, N)
    here = arrived(distances(traj.leader_p, goal), slot, alive, goal_tolerance)
    arrivals = np.flatnonzero(here[1:]) + 1  # a step: the start (row 0) ends nothing
    arrival = int(arrivals[0]) if arrivals.size else None
    target_reached = arrival is not None and bool(alive[arrival].all())
    t_end = t[arrival] if arrival is not None else t[-1]
    flight_time = float(t_end - t[0])

    # collisions and distances
    obs_coll = alive & (traj.min_obs_dist < delta_safe)
    # distances of the P = N(N−1)/2 pairs i < j only (the same per-pair norms as the full
    # (T, N, N) matrix, half the work)
    iu, ju = np.triu_indices(n, k=1)
    x, y, z = (traj.p[..., c] for c in range(3))  # (T, N) each
    dist = norm3(x[:, iu] - x[:, ju], y[:, iu] - y[:, ju], z[:, iu] - z[:, ju])  # (T, P)
    pair_d = np.where(alive[:, iu] & alive[:, ju], dist, np.inf)  # (T, P)
    uav_coll = pair_d < r_s
    obstacle_collisions = _onsets(obs_coll)
    uav_collisions = _onsets(uav_coll)
    min_uav = float(pair_d.min()) if pair_d.size else math.inf
    obs_alive = np.where(alive, traj.min_obs_dist, np.inf)
    min_obs = float(obs_alive.min()) if obs_alive.size else math.inf
    mean_err = float(err[alive].mean()) if alive.any() else math.nan
    lost_flags = traj.lost_flags()
    lost = None if lost_flags is None else int(lost_flags.any(axis=0).sum())

    # modes and recovery
    mode_switches: int | None = None
    uav_mode_switches: int | None = None
    recovery_time: float | None = None
    recovery_times: list[float] | None = None
    unrecovered: int | None = None
    if traj.modes is not None:
        emergency = alive & (traj.modes != 1)
        swarm = emergency.any(axis=1)
        changes = swarm[1:] != swarm[:-1]
        mode_switches = int(changes.sum())
        both_alive = alive[1:] & alive[:-1]
        uav_mode_switches = int(((traj.modes[1:] != traj.modes[:-1]) & both_alive).sum())
        recover_at = np.flatnonzero(swarm[:-1] & ~swarm[1:]) + 1
        recovery_times = []
        unrecovered = 0
        for k in recover_at:
            j = _first_from(settled, int(k))
            if j is None:
                unrecovered += 1
            else:
                recovery_times.append(float(t[j] - t[k]))
        recovery_time = float(np.mean(recovery_times)) if recovery_times else math.nan

    # trapped: the first step before arriving without progress over the window (§6.1)
    trapped_step: int | None = None
    if n_steps > 1:
        window = trap_steps(trap_window, float(t[1] - t[0]))
        if n_steps > window:
            mean_slot, lead, w = flying_mean(slot, alive), traj.leader_p, window
            stuck = trapped(mean_slot[:-w], mean_slot[w:], lead[:-w], lead[w:], trap_progress)
            if traj.leader_held is not None:  # no wait for a moving obstacle in the window
                stuck &= since_held(traj.leader_held)[w:] >= w
            first = np.flatnonzero(stuck & ~here[w:])
            if first.size and (arrival is None or int(first[0]) + w < arrival):
                trapped_step = int(first[0]) + w

    max_osc = _max_oscillation(t, err, alive, oscillation_window)

    # order parameter
    speeds = np.where(alive, np.linalg.norm(traj.v, axis=2), 0.0).sum(axis=1)
    vsum = np.linalg.norm(np.where(alive[..., None], traj.v, 0.0).sum(axis=1), axis=1)
    moving = speeds > 0.0
    order = float(np.mean(vsum[moving] / speeds[moving])) if moving.any() else math.nan

    return {
        "target_reached": target_reached,
        "success": target_reached and obstacle_collisions + uav_collisions == 0 and not lost,
        "collisions": obstacle_collisions + uav_collisions,
        "lost": lost,
        "obstacle_collisions": obstacle_collisions,
        "uav_collisions": uav_collisions,
        "min_uav_distance": min_uav,
        "min_obstacle_distance": min_obs,
        "mean_formation_error": mean_err,
        "recovery_time": recovery_time,
        "recovery_times": recovery_times,
        "unrecovered": unrecovered,
        "mode_switches": mode_switches,
        "uav_mode_switches": uav_mode_switches,
        "trapped": trapped_step is not None,
        "trapped_time": None if trapped_step is None else float(t[trapped_step] - t[0]),
        "trapped_at": None if trapped_step is None else traj.leader_p[trapped_step].tolist(),
        "max_oscillation": max_osc,
        "order_parameter": order,
        "flight_time": flight_time,
        "num_steps": int(n_steps),
    }


__all__ = [
    "Trajectory",
    "formation_summary",
    "lost_box_of",
    "min_pairwise_distance",
    "nearest_neighbour_distance",
    "order_parameter",
    "pairwise_distances",
    "step_metrics",
    "summary_kwargs",
]
