"""Damped double integrator of every UAV, with norm saturation (docs/model.md §1.1, paper §2.2).

Continuous model ``ṗ = v``, ``v̇ = u − γ v``; discrete step (semi-implicit Euler, eq. 3)::

    u  ← sat(u, u_max)
    v' = sat((1 − γ Δt) v + u Δt, v_max)
    p' = p + v' Δt

``sat(x, L)`` scales a vector down to norm ``L`` when it is longer and keeps its direction.
Everything is vectorised over UAVs: arrays have shape ``(N, 3)``, world frame, SI units.
"""

from __future__ import annotations

import math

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


def saturate_norm(x: npt.ArrayLike, limit: float, *, check: bool = True) -> FloatArray:
    """Clip the Euclidean norm of every row to ``limit``, keeping its direction.

    Args:
        x: (N, 3) vectors (any leading shape ``(..., 3)`` works, e.g. a single ``(3,)``).
        limit: largest admissible norm, ≥ 0, in the unit of ``x``.
        check: validate the inputs; ``False`` is for callers whose ``x`` is already a finite
            float64 (..., 3) array and ``limit`` a finite number ≥ 0 (the env's step).

    Returns:
        Array of the shape of ``x``; rows with norm ≤ ``limit`` are unchanged, longer rows are
        scaled to norm ``limit``; a zero row stays zero.

    Raises:
        ValueError: ``limit`` negative or not finite, ``x`` not (..., 3) or not finite.
    """
    if check:
        _check_limit(limit, "limit")
        x = _as_vectors(x, "x")
    a = np.asarray(x)
    if limit == 0.0:
        return np.asarray(a * 0.0)  # every row to norm 0
    # ‖x‖ as np.linalg.norm computes it (sqrt of the add-reduced squares), without its
    # per-call dispatch overhead; the result is bit-identical.
    norm = np.sqrt(np.add.reduce(a * a, axis=-1, keepdims=True))
    # scale = min(1, limit / ‖x‖) (1 on a zero row) as limit / max(‖x‖, limit): the same
    # numbers (limit / limit = 1), in two operations instead of four
    return np.asarray(a * (limit / np.maximum(norm, limit)))


def _check_limit(value: float, name: str) -> None:
    if not (math.isfinite(value) and value >= 0.0):
        raise ValueError(f"{name}: must be a finite number ≥ 0, got {value!r}")


def step_double_integrator(
    p: npt.ArrayLike,
    v: npt.ArrayLike,
    u: npt.ArrayLike,
    *,
    dt: float,
    gamma: float,
    u_max: float,
    v_max: float,
    check: bool = True,
) -> tuple[FloatArray, FloatArray]:
    """One step of eq. 3 with explicit parameters (used for the UAVs and the virtual leader)::

        v⁺ = sat_vmax((1 − γΔt) v + sat_umax(u) Δt),   p⁺ = p + v⁺ Δt

    Args:
        p: (N, 3) positions, m, world frame (or (3,) for one body).
        v: (N, 3) velocities, m/s.
        u: (N, 3) commanded accelerations, m/s²; saturated to ``u_max`` first.
        dt: step Δt, s, > 0.
        gamma: damping γ, 1/s, ≥ 0.
        u_max: acceleration norm bound, m/s².
        v_max: velocity norm bound, m/s.
        check: validate the inputs; ``False`` for finite float64 arrays of one shape and
            valid parameters (the env, after validating its actions once per step).

    Returns:
        ``(p_new, v_new)``, shapes of ``p`` and ``v``.

    Raises:
        ValueError: shapes differ, non-finite input or invalid parameter (named).
    """
    if check:
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt: must be a finite number > 0, got {dt!r}")
        if not (math.isfinite(gamma) and gamma >= 0.0):
            raise ValueError(f"gamma: must be a finite number ≥ 0, got {gamma!r}")
        p, v, u = _as_vectors(p, "p"), _as_vectors(v, "v"), _as_vectors(u, "u")
        if not (p.shape == v.shape == u.shape):
            raise ValueError(f"p, v, u: shapes differ: p {p.shape}, v {v.shape}, u {u.shape}")
        _check_limit(u_max, "u_max")
        _check_limit(v_max, "v_max")
    pa, va = np.asarray(p), np.asarray(v)
    u_sat = saturate_norm(u, u_max, check=False)
    v_new = saturate_norm((1.0 - gamma * dt) * va + u_sat * dt, v_max, check=False)
    return pa + v_new * dt, v_new


def integrate(
    p: npt.ArrayLike,
    v: npt.ArrayLike,
    u: npt.ArrayLike,
    cfg: DynamicsConfig,
    *,
    check: bool = True,
) -> tuple[FloatArray, FloatArray]:
    """Advance every UAV by one control step ``cfg.dt`` (eq. 3 with saturation).

    Args:
        p: (N, 3) positions, m, world frame.
        v: (N, 3) velocities, m/s, world frame.
        u: (N, 3) commanded accelerations, m/s²; their norm is clipped to ``cfg.u_max``.
        cfg: Δt, γ, u_max, v_max.
        check: as :func:`step_double_integrator`.

    Returns:
        ``(p_new, v_new)``, each (N, 3); ``‖v_new‖ ≤ cfg.v_max``.

    Raises:
        ValueError: shapes differ or an input is not finite.
    """
    return step_double_integrator(
        p, v, u, dt=cfg.dt, gamma=cfg.gamma, u_max=cfg.u_max, v_max=cfg.v_max, check=check
    )


__all__ = ["integrate", "saturate_norm", "step_double_integrator"]
