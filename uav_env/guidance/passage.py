"""Passages narrower than the formation: the reference folds into a column (docs/model.md §4.6).

An extension beyond the paper (ours; ``passage.enabled``). The paper's formation keeps fixed
offsets ``d_i`` from the virtual leader, so where the global path threads a gap narrower than
the formation, the outer slots lie inside or behind buildings and the formation stalls (the
leader waits for followers the obstacles hold back). With the extension the offsets become

    d_i(t) = (1 − β) d_i + β (γ(s_0 − k_i s_c) − p_0),

a blend of the nominal formation and a **column on the path**: UAV i of column rank ``k_i``
(the nominal offsets ordered by ``‖d_i‖``, U1 first) at arc length ``k_i s_c`` behind the
leader's nearest path point ``s_0`` (``γ`` the path, ``s_c`` = ``passage.spacing``). The
global path keeps ``planner.delta_safe`` from every obstacle, so the column passes wherever
the leader does.

The fold β follows a target β* ∈ {0, 1} at ``passage.rate`` per second: β* = 1 while a
*misfit* lies on the stretch of path from the column's tail (``(N − 1) s_c`` behind, or the
formation's reach ``max ‖d_i‖`` if longer) to ``passage.ahead`` ahead of the leader. A misfit
is a path point (every ``passage.sample`` m) where the nominal formation placed around it does
not fit: a slot with less than ``safety.delta_safe + passage.margin`` clearance, or an
obstacle within ``safety.delta_safe`` of the segment from the path point to the slot (a wing
on the far side of a wall). The fit is tested once per mission, on the scene as the planner
sees it (its obstacles at t = 0).

A path may pass closer than ``safety.delta_safe + passage.least`` to an obstacle (a gap no
UAV flies through without touching δ_safe: the planner keeps exactly ``planner.delta_safe``,
so a gap of 2 δ_safe has a path with no margin at all, and a path given by hand may be worse):
the UAVs' path points then stop ``δ_safe + passage.margin`` before the first such point
(:func:`stop_arc`), so the Mode 2 attraction
does not pull them into the wall. The slots go on with the leader, whose ``F_form`` holds it
back for the followers that cannot come, and the formation is found trapped there.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
import numpy.typing as npt

from uav_env.config import PassageConfig
from uav_env.guidance.leader import GlobalPath, SegmentChecker

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


class FitChecker(SegmentChecker, Protocol):
    """What :func:`misfit_arcs` asks of the collision world (:class:`uav_env.sim.world.World`):
    segment queries and point clearances."""

    def clearance(self, points: npt.ArrayLike, radius: float = math.inf) -> FloatArray:
        """(M,) signed clearance of each point, m, capped at ``radius``."""
        ...


def column_ranks(offsets: FloatArray) -> IntArray:
    """(N,) each UAV's place in the column: 0 for the slot nearest the leader (U1's, ``d = 0``
    in the generated formations), then by ``‖d_i‖``, ties by index."""
    norms = np.sqrt(np.einsum("ij,ij->i", offsets, offsets))
    ranks = np.empty(len(offsets), dtype=np.int64)
    ranks[np.argsort(norms, kind="stable")] = np.arange(len(offsets))
    return ranks


def column_reach(offsets: FloatArray, spacing: float) -> float:
    """How far behind the leader, along the path, the formation or its column reaches, m:
    ``max((N − 1) s_c, max ‖d_i‖)``."""
    reach = float(np.sqrt(np.einsum("ij,ij->i", offsets, offsets)).max(initial=0.0))
    return max((len(offsets) - 1) * spacing, reach)


def sample_arcs(path: GlobalPath, step: float) -> FloatArray:
    """(J,) arc lengths from 0 to the path's length at most ``step`` m apart, m."""
    return np.linspace(0.0, path.length, max(2, math.ceil(path.length / step) + 1))


def misfit_arcs(
    path: GlobalPath,
    offsets: FloatArray,
    world: FitChecker,
    delta_safe: float,
    cfg: PassageConfig,
) -> FloatArray:
    """The sorted arc lengths (m) of the path points where the nominal formation does not fit
    (module doc).

    Args:
        path: the global path.
        offsets: (N, 3) the nominal offsets ``d_i``, m.
        world: the collision world, at the time the fit is tested.
        delta_safe: ``safety.delta_safe``, m.
        cfg: ``passage.margin`` and ``passage.sample``.

    Returns:
        (M,) arc lengths, m, ascending (empty: the formation fits everywhere).
    """
    s = sample_arcs(path, cfg.sample)
    q = path.points_at(s)  # (J, 3)
    slots = q[:, None, :] + offsets[None, :, :]  # (J, N, 3)
    flat_q = np.repeat(q, len(offsets), axis=0)
    flat_slots = slots.reshape(-1, 3)
    need = delta_safe + cfg.margin
    tight = world.clearance(flat_slots, radius=need) < need
    apart = np.linalg.norm(offsets, axis=1) > 0.0
    crossed = np.zeros(len(flat_slots), dtype=bool)
    wing = np.tile(apart, len(q)) & ~tight  # a segment only where the slot itself is clear
    if wing.any():
        crossed[wing] = ~world.segments_free(flat_q[wing], flat_slots[wing], delta_safe)
    bad = (tight | crossed).reshape(len(q), len(offsets)).any(axis=1)
    return np.asarray(s[bad])


def stop_arc(path: GlobalPath, world: FitChecker, delta_safe: float, cfg: PassageConfig) -> float:
    """The arc length (m) past which no UAV can follow the path: ``δ_safe + passage.margin``
    before its first *squeeze* (``inf``: none). The UAVs' path points stop there (module doc).

    A squeeze is a path point ``q`` with clearance ``c(q) < δ_safe + passage.least`` that
    stepping away from its nearest obstacle does not relieve: with ``n`` the direction of
    the clearance's gradient (central differences of 2 cm), ``c(q + least · n) − c(q) <
    least / 2`` (a wall on the other side; beside one obstacle alone the clearance grows
    by ``least``). A path that only grazes a corner at δ_safe has none.
    """
    s = sample_arcs(path, cfg.sample)
    need = delta_safe + cfg.least
    q = path.points_at(s)
    c = world.clearance(q, radius=need + 1.0)
    close = np.flatnonzero(c < need)
    if not close.size:
        return math.inf
    h = 0.02
    qc = q[close]
    steps = np.concatenate([np.eye(3), -np.eye(3)]) * h  # (6, 3)
    probes = (qc[:, None, :] + steps[None]).reshape(-1, 3)
    cd = world.clearance(probes, radius=need + 1.0).reshape(len(close), 6)
    grad = (cd[:, :3] - cd[:, 3:]) / (2 * h)  # (M, 3)
    norm = np.linalg.norm(grad, axis=1)
    away = grad / np.maximum(norm, 1e-9)[:, None]
    gain = world.clearance(qc + cfg.least * away, radius=need + 1.0) - c[close]
    squeeze = (norm < 1e-6) | (gain < 0.5 * cfg.least)
    blocked = np.zeros(len(s), dtype=bool)
    blocked[close[squeeze]] = True
    if not blocked.any():
        return math.inf
    return float(s[int(np.argmax(blocked))]) - (delta_safe + cfg.margin)


def fold_target(misfits: FloatArray, s: float, behind: float, ahead: float) -> float:
    """β* at the leader's arc length ``s`` (m): 1.0 when a misfit lies in
    ``[s − behind, s + ahead]``, else 0.0."""
    if not len(misfits):
        return 0.0
    j = int(np.searchsorted(misfits, s - behind, side="left"))
    return 1.0 if j < len(misfits) and misfits[j] <= s + ahead else 0.0


def column_offsets(
    path: GlobalPath, s: float, p0: FloatArray, ranks: IntArray, spacing: float
) -> FloatArray:
    """(N, 3) the column's offsets from the leader at ``p0`` (m): ``γ(s − k_i s_c) − p_0``."""
    return path.points_at(s - ranks * spacing) - p0


def folded_offsets(nominal: FloatArray, column: FloatArray, beta: float) -> FloatArray:
    """(N, 3) ``(1 − β) d_i + β c_i``, m; exactly ``nominal`` at β = 0."""
    if beta <= 0.0:
        return nominal.copy()
    return (1.0 - beta) * nominal + beta * column


def step_fold(beta: float, target: float, rate: float, dt: float) -> float:
    """β after one step of ``dt`` s toward ``target`` at ``rate`` per second."""
    return float(min(1.0, max(0.0, beta + max(-rate * dt, min(rate * dt, target - beta)))))


__all__ = [
    "FitChecker",
    "column_offsets",
    "column_ranks",
    "column_reach",
    "fold_target",
    "folded_offsets",
    "misfit_arcs",
    "sample_arcs",
    "step_fold",
    "stop_arc",
]
