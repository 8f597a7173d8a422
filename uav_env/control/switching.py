"""Dual-mode switching of the formation controller (paper §3.3.3; ``docs/model.md``).

Each UAV decides on its own, from what it senses, between

* **Mode 1, formation maintenance** (:data:`MODE_FORMATION`):
  ``F_i = k_u1 F_i^f + k_u2 Σ_j F_ji^c + k_u3 Σ_o F_io^o``, and
* **Mode 2, emergency avoidance** (:data:`MODE_EMERGENCY`): the formation term ``F_i^f`` is
  replaced by the attraction ``F_i^att = k_att1 (p_0 − p_i) + k_att2 (p_nearest − p_i)``.

The pieces, each a pure vectorised function over the N UAVs:

* :func:`complexity` — environmental complexity ``η_i = (1/N_obs) Σ_{o∈O_i} 1/(d_io + ε)``;
* :func:`adaptive_weights` — the weights ``k_u1, k_u2, k_u3`` of η;
* :func:`select_mode` — the mode rule, with an optional hysteresis band on η;
* :func:`emergency_attraction` — ``F_i^att``;
* :func:`combine` — the total control force of either mode.

The force terms themselves are in :mod:`uav_env.control.forces`. Every function takes the
per-agent quantities a UAV has in its own observation (relative vectors, its own sensed
distances), so the same code serves a centralised loop over all UAVs and a per-agent policy.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np
import numpy.typing as npt

from uav_env.config import ControllerConfig
from uav_env.control.checks import (
    FloatArray,
    IntArray,
    check_mask,
    check_positive,
    check_rows,
    check_values,
)

#: Mode 1, formation maintenance.
MODE_FORMATION = 1
#: Mode 2, emergency avoidance.
MODE_EMERGENCY = 2
#: the forms of k_u3 that :func:`adaptive_weights` offers (its ``k_u3_form``).
K_U3_FORMS = ("exp", "power")


class ModeWeights(NamedTuple):
    """The adaptive weights of the three force terms, each (N,), dimensionless."""

    k_u1: FloatArray
    """formation (Mode 1) or attraction (Mode 2) weight"""
    k_u2: FloatArray
    """inter-UAV barrier weight"""
    k_u3: FloatArray
    """obstacle-avoidance weight"""


def complexity(
    dist: npt.ArrayLike, mask: npt.ArrayLike, eps: float, *, check: bool = True
) -> FloatArray:
    """Environmental complexity of every UAV (paper §3.3.3)::

        η_i = (1/N_obs) Σ_{o∈O_i} 1/(d_io + ε),   η_i = 0 when O_i is empty,

    ``N_obs = |O_i|``, the mean inverse distance over every valid obstacle point in the
    slots. ``O_i`` is the set of obstacles within the sensing radius ``r_u``: the caller
    masks out points beyond it. With K slots that hold the K nearest obstacles, η is the
    mean over those K; it equals the paper's mean over every obstacle within ``r_u`` only
    when K is at least the number of obstacles in range.

    Args:
        dist: (N, K) distances ``d_io = ‖p_i − p_o‖`` from UAV i to the obstacle point in
            each slot, m; anything (inf, NaN) where ``mask`` is False.
        mask: (N, K) bool, True for a valid point of ``O_i``.
        eps: regulariser ``ε`` > 0, m (``cfg.eps``).
        check: validate the inputs.

    Returns:
        (N,) η, 1/m, ≥ 0 and ≤ 1/ε.

    Raises:
        ValueError: bad shapes, a non-bool mask, a valid distance that is negative or not
            finite, or ``eps`` not > 0 (named).
    """
    if check:
        d = np.asarray(dist, dtype=np.float64)
        if d.ndim != 2:
            raise ValueError(f"dist: expected shape (N, K), got {d.shape}")
        m = check_mask(mask, "mask", d.shape)
        eps = check_positive(eps, "eps")
        bad = m & ~(np.isfinite(d) & (d >= 0.0))
        if bad.any():
            i, j = (int(t) for t in np.argwhere(bad)[0])
            raise ValueError(
                f"dist: slot [{i}, {j}] is valid but is {float(d[i, j])!r} (need finite, ≥ 0)"
            )
    else:
        d, m = np.asarray(dist), np.asarray(mask)
    inv = np.where(m, 1.0 / (np.where(m, d, 0.0) + eps), 0.0)  # (N, K)
    count = np.add.reduce(m, axis=1, dtype=np.int64)
    return np.asarray(inv.sum(axis=1) / np.maximum(count, 1))


def adaptive_weights(
    eta: npt.ArrayLike,
    cfg: ControllerConfig,
    *,
    k_u3_form: Literal["exp", "power"] = "exp",
    check: bool = True,
) -> ModeWeights:
    """The weights of the formation, barrier and obstacle terms as functions of η::

        k_u1 = max(k1max (1 − η/η1), k1min)       (inverse proportional, saturated)
        k_u2 = k2_0 (1 + η/η1)                    (linear)
        k_u3 = k3_0 exp((η/η1 − 1)/σ)             (k_u3_form = "exp", the default)
        k_u3 = k3_0 (η/η1)^(1/σ)                  (k_u3_form = "power")

    **[reconstruction]** The print of ``k_u3`` is garbled. The paper says it "increases
    exponentially", stays small in open space, and for small σ (0.3) "rises sharply once η1
    is exceeded" while σ = 1 varies smoothly. The exponential form does all three: it is
    ``k3_0 e^(−1/σ)`` at η = 0, ``k3_0`` at η1, and its slope there, ``k3_0/(σ η1)``, grows as
    σ shrinks. The power form ``k3_0 (η/η1)^(1/σ)`` fits the same text (0 at η = 0,
    ``k3_0`` at η1, steeper beyond for smaller σ) and is offered as ``k_u3_form="power"``.

    Args:
        eta: (N,) complexity η ≥ 0, 1/m (:func:`complexity`).
        cfg: k1max, k1min, k2_0, k3_0, η1, σ.
        k_u3_form: which form of ``k_u3`` (:data:`K_U3_FORMS`).
        check: validate the inputs.

    Returns:
        :class:`ModeWeights` of (N,) arrays.

    Raises:
        ValueError: ``eta`` not a finite (N,) array ≥ 0, or an unknown ``k_u3_form``.
    """
    if k_u3_form not in K_U3_FORMS:
        raise ValueError(f"k_u3_form: expected one of {K_U3_FORMS}, got {k_u3_form!r}")
    if check:
        e = np.asarray(eta, dtype=np.float64)
        if e.ndim != 1:
            raise ValueError(f"eta: expected shape (N,), got {e.shape}")
        e = check_values(e, "eta", e.shape, lo=0.0)
    else:
        e = np.asarray(eta)
    r = e / cfg.eta1
    k_u1 = np.maximum(cfg.k1max * (1.0 - r), cfg.k1min)
    k_u2 = cfg.k2_0 * (1.0 + r)
    if k_u3_form == "exp":
        k_u3 = cfg.k3_0 * np.exp((r - 1.0) / cfg.sigma)
    else:
        k_u3 = cfg.k3_0 * r ** (1.0 / cfg.sigma)
    return ModeWeights(np.asarray(k_u1), np.asarray(k_u2), np.asarray(k_u3))


def select_mode(
    eta: npt.ArrayLike,
    e_norm: npt.ArrayLike,
    previous: npt.ArrayLike | None,
    cfg: ControllerConfig,
    *,
    check: bool = True,
) -> IntArray:
    """The mode of every UAV: Mode 1 iff ``η ≤ η1`` and ``‖e_p‖ ≤ δ_f`` (paper §3.3.3), with
    an optional hysteresis band on η.

    With ``h = cfg.eta_hyst`` (a fraction of η1) and the mode of the previous step::

        previous   next is Mode 1 iff              so Mode 2 when
        --------   -----------------------------   ------------------------------
        None       η ≤ η1        and e ≤ δ_f       η > η1        or e > δ_f
        1          η ≤ η1 (1+h)  and e ≤ δ_f       η > η1 (1+h)  or e > δ_f
        2          η ≤ η1 (1−h)  and e ≤ δ_f       η > η1 (1−h)  or e > δ_f

    so a UAV in Mode 1 leaves it only once η exceeds the upper edge of the band, and a UAV in
    Mode 2 returns only once η is below the lower edge. ``h = 0`` (or ``previous=None``, no
    history) is the paper's rule exactly; the paper's runs switch without hysteresis and it
    proposes the band for deployments with sensor noise. The error threshold ``δ_f`` has no
    band. **[naming]** The paper writes ``δ_f`` as δ_safe ("the safety threshold for formation
    distance"); it is not the obstacle margin δ_safe.

    Args:
        eta: (N,) complexity η ≥ 0, 1/m.
        e_norm: (N,) formation error norms ``‖e_i^p‖ ≥ 0``, m.
        previous: (N,) modes of the previous step (each :data:`MODE_FORMATION` or
            :data:`MODE_EMERGENCY`), or None for no history.
        cfg: η1, eta_hyst, δ_f.
        check: validate the inputs.

    Returns:
        (N,) int64 modes, each 1 or 2.

    Raises:
        ValueError: bad shapes, negative or non-finite values, or a previous mode that is not
            1 or 2 (named).
    """
    if check:
        e = np.asarray(eta, dtype=np.float64)
        if e.ndim != 1:
            raise ValueError(f"eta: expected shape (N,), got {e.shape}")
        e = check_values(e, "eta", e.shape, lo=0.0)
        en = check_values(e_norm, "e_norm", e.shape, lo=0.0)
        prev = None
        if previous is not None:
            prev = np.asarray(previous)
            if prev.shape != e.shape:
                raise ValueError(f"previous: expected shape {e.shape}, got {prev.shape}")
            if not np.all((prev == MODE_FORMATION) | (prev == MODE_EMERGENCY)):
                raise ValueError(
                    f"previous: modes must be {MODE_FORMATION} or {MODE_EMERGENCY}, "
                    f"got {np.unique(prev).tolist()}"
                )
    else:
        e, en = np.asarray(eta), np.asarray(e_norm)
        prev = None if previous is None else np.asarray(previous)
    if prev is None:
        threshold: float | FloatArray = cfg.eta1
    else:
        h = cfg.eta_hyst
        threshold = np.where(prev == MODE_FORMATION, cfg.eta1 * (1.0 + h), cfg.eta1 * (1.0 - h))
    formation = (e <= threshold) & (en <= cfg.delta_f)
    return np.where(formation, MODE_FORMATION, MODE_EMERGENCY).astype(np.int64)


def emergency_attraction(
    p_rel_leader: npt.ArrayLike,
    p_rel_nearest: npt.ArrayLike,
    cfg: ControllerConfig,
    *,
    check: bool = True,
) -> FloatArray:
    """Mode 2 attraction ``F_i^att = k_att1 (p_0 − p_i) + k_att2 (p_nearest − p_i)``.

    The first term pulls UAV i toward the virtual leader (formation coherence), the second
    toward the global path (path guidance).

    Args:
        p_rel_leader: (N, 3) ``p_0 − p_i``, leader minus own position, m (the observation's
            ``leader_rel_pos``).
        p_rel_nearest: (N, 3) ``p_nearest − p_i``, the global-path point nearest to UAV i
            minus its position, m (the observation's ``path_point_rel``).
        cfg: k_att1, k_att2.
        check: validate the inputs.

    Returns:
        (N, 3) force, m/s².

    Raises:
        ValueError: bad shapes or non-finite entries (named).
    """
    if check:
        rl = check_rows(p_rel_leader, "p_rel_leader")
        rn = check_rows(p_rel_nearest, "p_rel_nearest", rl.shape[0])
    else:
        rl, rn = np.asarray(p_rel_leader), np.asarray(p_rel_nearest)
    return np.asarray(cfg.k_att1 * rl + cfg.k_att2 * rn)


def combine(
    mode: npt.ArrayLike,
    weights: ModeWeights,
    f_formation: npt.ArrayLike,
    f_attraction: npt.ArrayLike,
    f_barrier: npt.ArrayLike,
    f_obstacle: npt.ArrayLike,
    *,
    check: bool = True,
) -> FloatArray:
    """Total control force of every UAV in its mode::

        Mode 1:  F_i = k_u1 F_i^f   + k_u2 F_i^c + k_u3 F_i^o
        Mode 2:  F_i = k_u1 F_i^att + k_u2 F_i^c + k_u3 F_i^o

    with ``F_i^c = Σ_j F_ji^c`` and ``F_i^o = Σ_o F_io^o`` already summed. As the paper's
    equations say, the Mode 2 attraction is scaled by ``k_u1`` too; since Mode 2 usually
    means ``η > η1``, where ``k_u1 = k1min``, the attraction then acts at the smallest
    formation weight (choose ``k_att1``, ``k_att2`` with that in mind).

    Args:
        mode: (N,) modes, each :data:`MODE_FORMATION` or :data:`MODE_EMERGENCY`.
        weights: (N,) ``k_u1, k_u2, k_u3`` (:func:`adaptive_weights`).
        f_formation: (N, 3) consensus force ``F_i^f``, m/s² (used in Mode 1).
        f_attraction: (N, 3) attraction ``F_i^att``, m/s² (used in Mode 2).
        f_barrier: (N, 3) inter-UAV barrier ``F_i^c``, m/s².
        f_obstacle: (N, 3) obstacle force ``F_i^o``, m/s².
        check: validate the inputs.

    Returns:
        (N, 3) control force, m/s² (before saturation to ``u_max``).

    Raises:
        ValueError: bad shapes, non-finite entries or a mode that is not 1 or 2 (named).
    """
    if check:
        ff = check_rows(f_formation, "f_formation")
        n = ff.shape[0]
        fa = check_rows(f_attraction, "f_attraction", n)
        fc = check_rows(f_barrier, "f_barrier", n)
        fo = check_rows(f_obstacle, "f_obstacle", n)
        md = np.asarray(mode)
        if md.shape != (n,):
            raise ValueError(f"mode: expected shape ({n},), got {md.shape}")
        if not np.all((md == MODE_FORMATION) | (md == MODE_EMERGENCY)):
            raise ValueError(
                f"mode: modes must be {MODE_FORMATION} or {MODE_EMERGENCY}, "
                f"got {np.unique(md).tolist()}"
            )
        if not isinstance(weights, tuple) or len(weights) != 3:
            raise ValueError("weights: expected a ModeWeights (k_u1, k_u2, k_u3)")
        k1, k2, k3 = (
            check_values(w, f"weights.{name}", (n,))
            for w, name in zip(weights, ModeWeights._fields, strict=True)
        )
    else:
        md = np.asarray(mode)
        ff, fa, fc, fo = (np.asarray(f) for f in (f_formation, f_attraction, f_barrier, f_obstacle))
        k1, k2, k3 = (np.asarray(w) for w in weights)
    lead = np.where((md == MODE_FORMATION)[:, None], ff, fa)
    return np.asarray(k1[:, None] * lead + k2[:, None] * fc + k3[:, None] * fo)


__all__ = [
    "K_U3_FORMS",
    "MODE_EMERGENCY",
    "MODE_FORMATION",
    "ModeWeights",
    "adaptive_weights",
    "combine",
    "complexity",
    "emergency_attraction",
    "select_mode",
]
