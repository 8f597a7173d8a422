"""Sampling strategies of the RRT* family (pure functions of an injected generator).

* :func:`sample_box` — uniform in the map box (plain RRT*).
* :func:`sample_focus_sphere` / :func:`sample_hybrid_guided` — DASRRT* module B (SPEC §2,
  paper §3.1.1): with probability ``P_f`` a point in a focus sphere centred on the goal (prob.
  ``P_g``) or on the start–goal midpoint, of radius ``r = ρ ‖q_goal − q_start‖ ι^λ``,
  ``ι ~ U(0, 1)``; otherwise uniform in the box. Points are clamped to the box.
* :func:`sample_informed` — Informed RRT* (Gammell et al. 2014): uniform in the prolate
  hyperspheroid ``‖q − q_start‖ + ‖q − q_goal‖ ≤ c_best`` intersected with the box.

All positions are metres in the world frame; every function draws only from ``rng``, in a
fixed order, so one seed gives one sequence.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def sample_box(rng: np.random.Generator, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """(3,) point uniform in the axis-aligned box ``[lo, hi]``, m."""
    return np.asarray(lo + (hi - lo) * rng.random(3))


def unit_sphere_direction(theta: float, eta: float) -> FloatArray:
    """(3,) unit vector ``(sinφ cosθ, sinφ sinθ, cosφ)`` with ``φ = arccos(2η − 1)``.

    With ``θ ~ U[0, 2π)`` and ``η ~ U[0, 1]`` the direction is uniform on the sphere.
    """
    cos_phi = 2.0 * eta - 1.0
    sin_phi = math.sqrt(max(0.0, 1.0 - cos_phi * cos_phi))
    return np.array([sin_phi * math.cos(theta), sin_phi * math.sin(theta), cos_phi])


def sample_focus_sphere(
    rng: np.random.Generator,
    center: FloatArray,
    radius: float,
    lam: float,
    lo: FloatArray,
    hi: FloatArray,
) -> FloatArray:
    """One point of the focus sphere (paper eq. for ``q_rand``), clamped to the box.

    Args:
        rng: the random generator (draws ι, θ, η in this order).
        center: (3,) sphere centre ``q_c``, m.
        radius: full radius ``ρ ‖q_goal − q_start‖``, m (≥ 0).
        lam: shape λ of ``r = radius · ι^λ``: 1/3 is uniform in the ball, λ > 1/3
            concentrates near the centre.
        lo: (3,) lower corner of the map box, m.
        hi: (3,) upper corner of the map box, m.

    Returns:
        (3,) the sample, m, inside ``[lo, hi]``.
    """
    iota, theta_u, eta = rng.random(3)
    r = radius * iota**lam
    q = center + r * unit_sphere_direction(2.0 * math.pi * theta_u, eta)
    return np.asarray(np.minimum(np.maximum(q, lo), hi))


def sample_hybrid_guided(
    rng: np.random.Generator,
    start: FloatArray,
    goal: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    *,
    p_f: float,
    p_g: float,
    rho: float,
    lam: float,
) -> FloatArray:
    """DASRRT* module B: focus-sphere sample w.p. ``p_f``, else uniform in the box.

    Args:
        rng: the random generator.
        start: (3,) ``q_start``, m.
        goal: (3,) ``q_goal``, m.
        lo: (3,) lower corner of the map box, m.
        hi: (3,) upper corner of the map box, m.
        p_f: probability of sampling in the focus sphere (P_f).
        p_g: probability that the focus centre is the goal rather than the midpoint (P_g).
        rho: radius scale ρ.
        lam: radius shape λ.

    Returns:
        (3,) the sample, m, inside ``[lo, hi]``.
    """
    if rng.random() >= p_f:
        return sample_box(rng, lo, hi)
    center = goal if rng.random() < p_g else 0.5 * (start + goal)
    radius = rho * float(np.linalg.norm(goal - start))
    return sample_focus_sphere(rng, center, radius, lam, lo, hi)


def informed_frame(start: FloatArray, goal: FloatArray) -> FloatArray:
    """(3, 3) rotation whose first column is the unit start→goal direction.

    Raises:
        ValueError: start and goal coincide.
    """
    a = goal - start
    n = float(np.linalg.norm(a))
    if n == 0.0:
        raise ValueError("informed sampling: start and goal coincide")
    a1 = a / n
    # Gram–Schmidt against the coordinate axis least aligned with a1.
    e = np.zeros(3)
    e[int(np.argmin(np.abs(a1)))] = 1.0
    a2 = e - (e @ a1) * a1
    a2 /= np.linalg.norm(a2)
    a3 = np.cross(a1, a2)
    return np.stack([a1, a2, a3], axis=1)


def sample_informed(
    rng: np.random.Generator,
    start: FloatArray,
    goal: FloatArray,
    c_best: float,
    lo: FloatArray,
    hi: FloatArray,
    frame: FloatArray | None = None,
    max_tries: int = 100,
) -> FloatArray:
    """Uniform sample of the informed set ``{q : ‖q − s‖ + ‖q − g‖ ≤ c_best}`` within the box.

    Uses the transformation of Gammell et al. (2014): a unit-ball sample scaled by the
    semi-axes ``(c_best/2, √(c_best² − c_min²)/2, …)`` and rotated onto the start–goal axis.
    Samples outside the box are rejected; after ``max_tries`` rejections the last one is
    clamped to the box. With ``c_best = inf`` this is :func:`sample_box`.

    Args:
        rng: the random generator.
        start: (3,) ``q_start``, m.
        goal: (3,) ``q_goal``, m.
        c_best: current best path cost, m (≥ ‖goal − start‖, or inf).
        lo: (3,) lower corner of the map box, m.
        hi: (3,) upper corner of the map box, m.
        frame: the (3, 3) :func:`informed_frame` (computed when ``None``).
        max_tries: rejection attempts before clamping.

    Returns:
        (3,) the sample, m.
    """
    if not math.isfinite(c_best):
        return sample_box(rng, lo, hi)
    c_min = float(np.linalg.norm(goal - start))
    c = max(c_best, c_min)
    rot = informed_frame(start, goal) if frame is None else frame
    axes = np.array([0.5 * c, *(2 * [0.5 * math.sqrt(max(c * c - c_min * c_min, 0.0))])])
    centre = 0.5 * (start + goal)
    q = centre
    for _ in range(max_tries):
        u, theta_u, eta = rng.random(3)
        ball = u ** (1.0 / 3.0) * unit_sphere_direction(2.0 * math.pi * theta_u, eta)
        q = centre + rot @ (axes * ball)
        if np.all(q >= lo) and np.all(q <= hi):
            return np.asarray(q)
    return np.asarray(np.minimum(np.maximum(q, lo), hi))
