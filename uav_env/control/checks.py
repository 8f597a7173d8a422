"""Array checks shared by the control laws (one copy each), and the package's array aliases.

Every law of :mod:`uav_env.control` checks its inputs at the boundary with these helpers
(``check=True``, the default) and then runs on plain float64 arrays. Each helper returns the
input as a NumPy array and raises :class:`ValueError` whose message starts with the
argument's name, e.g. ``e_p: expected shape (N, 3), got (4,)``.

Slot arrays are the per-agent form of an observation: K fixed-size slots per UAV, shaped
(N, K, 3), with an (N, K) bool mask or weight saying which slots hold something. Entries of
empty slots are ignored and may be anything, NaN included; the helpers replace them by 0 so
the laws can run unguarded arithmetic on them.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]


def _first_bad(finite: BoolArray) -> tuple[int, ...]:
    """Index of the first False entry of ``finite`` (which has at least one)."""
    flat = int(np.flatnonzero(~finite.ravel())[0])
    return tuple(int(i) for i in np.unravel_index(flat, finite.shape))


def check_positive(value: float, name: str) -> float:
    """``value`` as a float if it is a finite number > 0.

    Raises:
        ValueError: otherwise (named).
    """
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Real)
        or not (math.isfinite(value) and value > 0.0)
    ):
        raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
    return float(value)


def check_rows(x: npt.ArrayLike, name: str, n: int | None = None) -> FloatArray:
    """(N, 3) finite float64 rows, e.g. positions or errors of the N UAVs.

    Args:
        x: the array.
        name: argument name for the message.
        n: required number of rows, or None for any.

    Raises:
        ValueError: wrong shape, wrong row count or a NaN / inf entry (with its index).
    """
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name}: expected shape (N, 3), got {a.shape}")
    if n is not None and a.shape[0] != n:
        raise ValueError(f"{name}: expected {n} rows, got {a.shape[0]}")
    finite = np.isfinite(a)
    if not finite.all():
        raise ValueError(f"{name}: contains NaN or inf (first at index {_first_bad(finite)})")
    return a


def check_values(
    x: npt.ArrayLike, name: str, shape: tuple[int, ...], *, lo: float | None = None
) -> FloatArray:
    """Finite float64 array of exactly ``shape``, each entry ≥ ``lo`` when given.

    Raises:
        ValueError: wrong shape, a NaN / inf entry or an entry below ``lo`` (named).
    """
    a = np.asarray(x, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
    finite = np.isfinite(a)
    if not finite.all():
        raise ValueError(f"{name}: contains NaN or inf (first at index {_first_bad(finite)})")
    if lo is not None and np.any(a < lo):
        raise ValueError(f"{name}: entries must be ≥ {lo}, got {float(a.min())!r}")
    return a


def check_mask(x: npt.ArrayLike, name: str, shape: tuple[int, ...]) -> BoolArray:
    """Bool array of exactly ``shape`` (no casting: a float mask is a mistake).

    Raises:
        ValueError: wrong shape or not of dtype bool (named).
    """
    m = np.asarray(x)
    if m.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {m.shape}")
    if m.dtype != np.bool_:
        raise ValueError(f"{name}: expected a bool array, got dtype {m.dtype}")
    return m


def check_weights(x: npt.ArrayLike, name: str, shape: tuple[int, ...]) -> FloatArray:
    """Finite float64 weights ≥ 0 of exactly ``shape`` (adjacency, slot or leader weights).

    Raises:
        ValueError: wrong shape, or a weight that is negative or not finite (named).
    """
    a = np.asarray(x, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)) or np.any(a < 0.0):
        raise ValueError(f"{name}: weights must be finite and ≥ 0")
    return a


def check_slots(x: npt.ArrayLike, name: str, n: int, k: int | None = None) -> FloatArray:
    """(N, K, 3) float64 slot array with N = ``n`` (and K = ``k`` when given); not yet
    checked for finiteness (see :func:`valid_slots`).

    Raises:
        ValueError: wrong shape (named).
    """
    a = np.asarray(x, dtype=np.float64)
    kk = "K" if k is None else str(k)
    if a.ndim != 3 or a.shape[0] != n or a.shape[2] != 3 or (k is not None and a.shape[1] != k):
        raise ValueError(f"{name}: expected shape ({n}, {kk}, 3), got {a.shape}")
    return a


def valid_slots(
    used: BoolArray, slots: tuple[FloatArray, ...], names: tuple[str, ...], *, strict: bool
) -> tuple[BoolArray, tuple[FloatArray, ...]]:
    """The slots that are used and finite, and the slot arrays with every other entry 0.

    Args:
        used: (N, K) bool, True for a slot that holds something (mask, or weight > 0).
        slots: (N, K, 3) arrays of the same shape.
        names: their argument names, for the message.
        strict: a used slot with a NaN / inf entry raises (True) or is dropped, i.e. treated
            as empty (False).

    Returns:
        ``(valid, cleaned)``: (N, K) ``used`` and finite in every array, and copies of the
        arrays with the entries of invalid slots set to 0 (the inputs themselves when
        nothing needs replacing).

    Raises:
        ValueError: ``strict`` and a used slot is not finite (named, with the slot index).
    """
    finite = [np.isfinite(s).all(axis=2) for s in slots]
    valid = used.copy()
    for name, f in zip(names, finite, strict=True):
        bad = used & ~f
        if bad.any():
            if strict:
                i, j = (int(t) for t in np.argwhere(bad)[0])
                raise ValueError(f"{name}: slot [{i}, {j}] is in use but contains NaN or inf")
            valid &= f
    if valid.all():
        return valid, slots
    keep = valid[..., None]
    return valid, tuple(np.where(keep, s, 0.0) for s in slots)


def check_obstacle_slots(
    p: npt.ArrayLike,
    obs_points: npt.ArrayLike,
    obs_vel: npt.ArrayLike,
    obs_mask: npt.ArrayLike,
    goal: npt.ArrayLike,
) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray, FloatArray]:
    """Positions, obstacle slots and goal of the obstacle force, checked and cleaned.

    Args:
        p: (N, 3) positions, m.
        obs_points: (N, K, 3) obstacle points, m; may be NaN where ``obs_mask`` is False.
        obs_vel: (N, K, 3) obstacle velocities, m/s; may be NaN where masked.
        obs_mask: (N, K) bool, True for a valid point.
        goal: (3,) goal shared by all UAVs, or (N, 3) one per UAV, m.

    Returns:
        ``(p, points, velocities, mask, goal)`` as float64 / bool arrays. A slot whose point
        or velocity is not finite is treated as empty (dropped from the mask), and the
        entries of empty slots are 0, so every returned array is finite.

    Raises:
        ValueError: a shape is inconsistent, the mask is not bool, or ``p`` or ``goal`` is
            not finite (named).
    """
    pa = check_rows(p, "p")
    n_uav = pa.shape[0]
    pts = np.asarray(obs_points, dtype=np.float64)
    vel = np.asarray(obs_vel, dtype=np.float64)
    if pts.ndim != 3 or pts.shape[0] != n_uav or pts.shape[2] != 3:
        raise ValueError(f"obs_points: expected shape ({n_uav}, K, 3), got {pts.shape}")
    if vel.shape != pts.shape:
        raise ValueError(f"obs_vel: expected shape {pts.shape}, got {vel.shape}")
    mask = check_mask(obs_mask, "obs_mask", pts.shape[:2])
    g = np.asarray(goal, dtype=np.float64)
    if g.shape not in ((3,), (n_uav, 3)) or not np.all(np.isfinite(g)):
        raise ValueError(f"goal: expected a finite (3,) or ({n_uav}, 3) array, got shape {g.shape}")
    valid = mask & np.isfinite(pts).all(axis=2) & np.isfinite(vel).all(axis=2)
    if not valid.all():
        keep = valid[..., None]
        pts = np.where(keep, pts, 0.0)
        vel = np.where(keep, vel, 0.0)
    return pa, pts, vel, valid, g


__all__ = [
    "BoolArray",
    "FloatArray",
    "IntArray",
    "check_mask",
    "check_obstacle_slots",
    "check_positive",
    "check_rows",
    "check_slots",
    "check_values",
    "check_weights",
    "valid_slots",
]
