"""Damped double integrator of every UAV, with norm saturation (SPEC §1, paper eq. 3).

Continuous model ``ṗ = v``, ``v̇ = u − γ v``; discrete step (semi-implicit Euler, eq. 3)::

    u  ← sat(u, u_max)
    v' = sat((1 − γ Δt) v + u Δt, v_max)
    p' = p + v' Δt

``sat(x, L)`` scales a vector down to norm ``L`` when it is longer and keeps its direction.
Everything is vectorised over UAVs: arrays have shape ``(N, 3)``, world frame, SI units.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from uav_env.config import DynamicsConfig

FloatArray = npt.NDArray[np.float64]


def _as_vectors(x: npt.ArrayLike, name: str) -> FloatArray:
    """``x`` as a float64 array whose last axis has length 3, finite; else ``ValueError``."""
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ValueError(f"{name}: expected shape (..., 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or inf")
    return a


def saturate_norm(x: npt.ArrayLike, limit: float) -> FloatArray:
    """Clip the Euclidean norm of every row to ``limit``, keeping its direction.

    Args:
        x: (N, 3) vectors (any leading shape ``(..., 3)`` works, e.g. a single ``(3,)``).
        limit: largest admissible norm, ≥ 0, in the unit of ``x``.

    Returns:
        Array of the shape of ``x``; rows with norm ≤ ``limit`` are unchanged, longer rows are
        scaled to norm ``limit``; a zero row stays zero.

    Raises:
        ValueError: ``limit`` negative or not finite, ``x`` not (..., 3) or not finite.
    """
    if not (math.isfinite(limit) and limit >= 0.0):
        raise ValueError(f"limit: must be a finite number ≥ 0, got {limit!r}")
    return _saturate_unchecked(_as_vectors(x, "x"), limit)


def _saturate_unchecked(a: FloatArray, limit: float) -> FloatArray:
    """:func:`saturate_norm` without input checks, for callers whose ``a`` is a finite
    float64 (..., 3) array and ``limit`` a finite number ≥ 0 (the env's hot loop)."""
    # ‖x‖ as np.linalg.norm computes it (sqrt of the add-reduced squares), without its
    # per-call dispatch overhead; the result is bit-identical.
    norm = np.sqrt(np.add.reduce(a * a, axis=-1, keepdims=True))
    # scale = min(1, limit / ‖x‖); rows with ‖x‖ = 0 keep scale 1.
    scale = np.minimum(1.0, limit / np.where(norm > 0.0, norm, 1.0))
    return np.asarray(a * scale)


def step_double_integrator(
    p: npt.ArrayLike,
    v: npt.ArrayLike,
    u: npt.ArrayLike,
    *,
    dt: float,
    gamma: float,
    u_max: float,
    v_max: float,
) -> tuple[FloatArray, FloatArray]:
    """One step of eq. 3 with explicit parameters (used for the UAVs and the virtual leader).

    Args:
        p: (N, 3) positions, m, world frame (or (3,) for one body).
        v: (N, 3) velocities, m/s.
        u: (N, 3) commanded accelerations, m/s²; saturated to ``u_max`` first.
        dt: step Δt, s, > 0.
        gamma: damping γ, 1/s, ≥ 0.
        u_max: acceleration norm bound, m/s².
        v_max: velocity norm bound, m/s.

    Returns:
        ``(p_new, v_new)``, shapes of ``p`` and ``v``.

    Raises:
        ValueError: shapes differ, non-finite input or invalid parameter (named).
    """
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt: must be a finite number > 0, got {dt!r}")
    if not (math.isfinite(gamma) and gamma >= 0.0):
        raise ValueError(f"gamma: must be a finite number ≥ 0, got {gamma!r}")
    p_a, v_a, u_a = _as_vectors(p, "p"), _as_vectors(v, "v"), _as_vectors(u, "u")
    if not (p_a.shape == v_a.shape == u_a.shape):
        raise ValueError(f"p, v, u: shapes differ: p {p_a.shape}, v {v_a.shape}, u {u_a.shape}")
    if not (math.isfinite(u_max) and u_max >= 0.0):
        raise ValueError(f"limit: must be a finite number ≥ 0, got {u_max!r}")
    if not (math.isfinite(v_max) and v_max >= 0.0):
        raise ValueError(f"limit: must be a finite number ≥ 0, got {v_max!r}")
    return _step_unchecked(p_a, v_a, u_a, dt, gamma, u_max, v_max)


def _step_unchecked(
    p: FloatArray,
    v: FloatArray,
    u: FloatArray,
    dt: float,
    gamma: float,
    u_max: float,
    v_max: float,
) -> tuple[FloatArray, FloatArray]:
    """:func:`step_double_integrator` without input checks: ``p``, ``v``, ``u`` finite float64
    arrays of one shape (..., 3) and valid parameters, as the env guarantees after validating
    its actions once per step."""
    u_sat = _saturate_unchecked(u, u_max)
    v_new = _saturate_unchecked((1.0 - gamma * dt) * v + u_sat * dt, v_max)
    p_new = p + v_new * dt
    return p_new, v_new


def _step_one(
    p: FloatArray,
    v: FloatArray,
    u: FloatArray | Sequence[float],
    dt: float,
    gamma: float,
    u_max: float,
    v_max: float,
) -> tuple[FloatArray, FloatArray]:
    """:func:`_step_unchecked` of one body, (3,) arrays (the virtual leader), in Python floats
    (``u`` may also be three floats).

    For three components NumPy's per-call overhead dominates, so the same operations run on
    floats: the norm ``sqrt((x² + y²) + z²)`` is the order in which NumPy's reduction adds
    three squares, ``min`` equals ``np.minimum`` on non-NaN values, and + − × ÷ and sqrt are
    correctly rounded either way, so the result equals the array version (tested).
    """
    ux, uy, uz = u.tolist() if isinstance(u, np.ndarray) else u
    norm = math.sqrt(ux * ux + uy * uy + uz * uz)
    scale = min(1.0, u_max / (norm if norm > 0.0 else 1.0))
    ux, uy, uz = ux * scale, uy * scale, uz * scale
    keep = 1.0 - gamma * dt
    vx, vy, vz = v.tolist()
    vx, vy, vz = keep * vx + ux * dt, keep * vy + uy * dt, keep * vz + uz * dt
    norm = math.sqrt(vx * vx + vy * vy + vz * vz)
    scale = min(1.0, v_max / (norm if norm > 0.0 else 1.0))
    vx, vy, vz = vx * scale, vy * scale, vz * scale
    px, py, pz = p.tolist()
    return np.array([px + vx * dt, py + vy * dt, pz + vz * dt]), np.array([vx, vy, vz])


def integrate(
    p: npt.ArrayLike, v: npt.ArrayLike, u: npt.ArrayLike, cfg: DynamicsConfig
) -> tuple[FloatArray, FloatArray]:
    """Advance every UAV by one control step ``cfg.dt`` (eq. 3 with saturation).

    Args:
        p: (N, 3) positions, m, world frame.
        v: (N, 3) velocities, m/s, world frame.
        u: (N, 3) commanded accelerations, m/s²; their norm is clipped to ``cfg.u_max``.
        cfg: Δt, γ, u_max, v_max.

    Returns:
        ``(p_new, v_new)``, each (N, 3); ``‖v_new‖ ≤ cfg.v_max``.

    Raises:
        ValueError: shapes differ or an input is not finite.
    """
    return step_double_integrator(
        p, v, u, dt=cfg.dt, gamma=cfg.gamma, u_max=cfg.u_max, v_max=cfg.v_max
    )


def _integrate_unchecked(
    p: FloatArray, v: FloatArray, u: FloatArray, cfg: DynamicsConfig
) -> tuple[FloatArray, FloatArray]:
    """:func:`integrate` for already-validated finite (N, 3) float64 arrays (the env's step)."""
    return _step_unchecked(p, v, u, cfg.dt, cfg.gamma, cfg.u_max, cfg.v_max)


__all__ = ["integrate", "saturate_norm", "step_double_integrator"]
