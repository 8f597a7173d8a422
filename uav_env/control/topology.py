"""Communication topology of the formation consensus (paper §3.2.3 and §5.2).

The consensus law (:func:`uav_env.control.forces.consensus_force`) weighs each UAV's
neighbours by an adjacency ``A = [a_ij]`` and the virtual leader by ``H = diag(h_i)``. The
topology of the paper's experiments (§5.2) is a leader–follower chain: **U1 tracks the
virtual leader, U2…UN track U1**, and the followers also listen to each other within the
communication range ``r_comm``::

    h_1 = 1,  h_2…N = 0                                     (leader_weights)
    a_1j = 0 for every j           U1 listens to the virtual leader only
    a_i1 = 1 for i ≥ 2             U2…UN track U1 (a designed link: any distance)
    a_ij = 1 for i, j ≥ 2, i ≠ j, ‖p_i − p_j‖ ≤ r_comm   (include_neighbours=True)

U1 is index 0. Row i lists whom UAV i listens to, so ``A`` is directed (``a_i1 = 1`` but
``a_1i = 0``). **[reading]** §5.2 does not say whether U1 also listens to its neighbours;
that U1 "tracks the virtual leader" and the others "perceive U1's lag, move toward U1" reads
as it does not, so its row is empty. §2.1 says every UAV receives the leader's state; that
reading is ``leader_weights(n, all_followers=True)`` (``h_i = 1`` for all).

With the topology above, a UAV whose only link is U1 (say U3) gets
``F_3^f = −k1f (e_3^p − e_1^p) − k2f (e_3^v − e_1^v)``: a 1 m error of U3 with U1 on
station gives ``−k1f · 1 m``. A UAV evaluating the law from its own observation needs the
weights of its neighbour slots (:func:`slot_weights`), which requires knowing which slot,
if any, holds U1.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from uav_env.control.checks import (
    FloatArray,
    check_mask,
    check_positive,
    check_rows,
    check_weights,
)


class Topology(NamedTuple):
    """Weights of the consensus law."""

    adjacency: FloatArray
    """(N, N) ``a_ij``: row i lists whom UAV i listens to (diagonal 0)"""
    h: FloatArray
    """(N,) leader weights ``h_i`` (the diagonal of ``H``)"""


def leader_weights(n: int, *, all_followers: bool = False) -> FloatArray:
    """Leader weights ``h_i``: U1 (index 0) only (§5.2), or every UAV (§2.1).

    Args:
        n: number of UAVs, ≥ 1.
        all_followers: every UAV receives the leader's state (``h_i = 1`` for all) instead
            of U1 only.

    Returns:
        (N,) weights, 1 or 0.

    Raises:
        ValueError: ``n`` is not an integer ≥ 1.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: expected an integer ≥ 1, got {n!r}")
    h = np.ones(n) if all_followers else np.zeros(n)
    h[0] = 1.0
    return h


def adjacency(p: npt.ArrayLike, r_comm: float, *, include_neighbours: bool = True) -> FloatArray:
    """Adjacency of the §5.2 topology: U2…UN track U1, plus neighbours within ``r_comm``.

    Args:
        p: (N, 3) positions of U1…UN (U1 first), m.
        r_comm: communication range, m, > 0 (``safety.r_comm``); a pair at exactly
            ``r_comm`` is linked, as in the observation's neighbour slots.
        include_neighbours: also link every two followers U2…UN within ``r_comm`` of each
            other (False: the pure chain, each of U2…UN linked to U1 only).

    Returns:
        (N, N) weights ``a_ij`` ∈ {0, 1}, row i = whom UAV i listens to, diagonal 0.

    Raises:
        ValueError: bad positions or range (named).
    """
    pa = check_rows(p, "p")
    r_comm = check_positive(r_comm, "r_comm")
    n = pa.shape[0]
    a = np.zeros((n, n))
    if include_neighbours:
        diff = pa[:, None, :] - pa[None, :, :]
        d = np.sqrt(np.add.reduce(diff * diff, axis=2))  # as the observation computes it
        a[1:, 1:] = d[1:, 1:] <= r_comm
        np.fill_diagonal(a, 0.0)
    a[1:, 0] = 1.0
    return a


def paper_topology(
    p: npt.ArrayLike,
    r_comm: float,
    *,
    include_neighbours: bool = True,
    all_followers: bool = False,
) -> Topology:
    """:func:`adjacency` and :func:`leader_weights` of the §5.2 topology together.

    Args:
        p: (N, 3) positions of U1…UN (U1 first), m.
        r_comm: communication range, m, > 0.
        include_neighbours: see :func:`adjacency`.
        all_followers: see :func:`leader_weights`.

    Returns:
        :class:`Topology` ``(adjacency (N, N), h (N,))``.
    """
    a = adjacency(p, r_comm, include_neighbours=include_neighbours)
    return Topology(a, leader_weights(a.shape[0], all_followers=all_followers))


def slot_weights(
    adjacency: npt.ArrayLike, index: npt.ArrayLike, valid: npt.ArrayLike
) -> FloatArray:
    """Per-slot weights ``a_{i, index[i, k]}`` for the per-agent consensus law.

    Args:
        adjacency: (N, N) weights ``a_ij ≥ 0``.
        index: (N, K) integer index of the UAV in each of UAV i's slots (any value where
            ``valid`` is False), as :func:`uav_env.task.observation.nearest_neighbours`
            returns it.
        valid: (N, K) bool, True for a slot that holds a UAV.

    Returns:
        (N, K) weights, 0 for empty slots (the ``slot_weight`` of
        :func:`uav_env.control.forces.consensus_force_slots`).

    Raises:
        ValueError: bad shapes, weights, or an index out of range in a valid slot (named).
    """
    a = np.asarray(adjacency, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"adjacency: expected shape (N, N), got {a.shape}")
    a = check_weights(a, "adjacency", a.shape)
    n = a.shape[0]
    idx = np.asarray(index)
    if idx.ndim != 2 or idx.shape[0] != n or not np.issubdtype(idx.dtype, np.integer):
        raise ValueError(
            f"index: expected an integer array of shape ({n}, K), got {idx.dtype} {idx.shape}"
        )
    ok = check_mask(valid, "valid", idx.shape)
    if np.any(ok & ((idx < 0) | (idx >= n))):
        raise ValueError(
            f"index: valid slots must hold indices in [0, {n}), got {idx[ok].tolist()}"
        )
    safe = np.where(ok, idx, 0)
    rows = np.arange(n)[:, None]
    return np.asarray(np.where(ok, a[rows, safe], 0.0))


__all__ = ["Topology", "adjacency", "leader_weights", "paper_topology", "slot_weights"]
