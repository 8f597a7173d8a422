"""Sampling strategies of the RRT* family (pure functions of an injected generator).

* :func:`sample_box` — uniform in the map box (plain RRT*).
* :func:`sample_focus_sphere` / :func:`sample_hybrid_guided` — DASRRT* module B (docs/model.md §2.3,
  paper §3.1.1): with probability ``P_f`` a point in a focus sphere centred on the goal (prob.
  ``P_g``) or on the start–goal midpoint, of radius ``r = ρ ‖q_goal − q_start‖ ι^λ``,
  ``ι ~ U(0, 1)``; otherwise uniform in the box. Focus points outside the box are clamped
  to it (the paper) or redrawn (rejection into ball ∩ box, a reconstruction).
* :func:`sample_informed` — Informed RRT* (Gammell et al. 2014): uniform in the prolate
  hyperspheroid ``‖q − q_start‖ + ‖q − q_goal‖ ≤ c_best`` intersected with the box.

All positions are metres in the world frame; every function draws only from ``rng``, in a
fixed order, so one seed gives one sequence.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from uav_env.config import FOCUS_OUT_OF_BOX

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


#: proposals per vectorised draw of the λ ≤ 1/3 uniform-proposal focus sampler.
UNIFORM_PROPOSAL_BATCH = 8


def sample_focus_sphere(
    rng: np.random.Generator,
    center: FloatArray,
    radius: float,
    lam: float,
    lo: FloatArray,
    hi: FloatArray,
    *,
    out_of_box: str = "clamp",
    batch: int = 256,
    max_batches: int = 8,
) -> FloatArray:
    """One point of the focus sphere (paper eq. for ``q_rand``), kept inside the box.

    The point is ``q_c + r (sinφ cosθ, sinφ sinθ, cosφ)`` with ``r = radius · ι^λ``. Points
    outside ``[lo, hi]`` are handled by ``out_of_box``:

    * ``"clamp"`` — the paper's literal rule: clamp each coordinate to the box. When the ball
      is much larger than the box this piles the samples on the box faces and edges
      (on ``paper_urban``, ρ = 1: 98 % of them).
    * ``"resample"`` **[reconstruction]** — rejection: draw again until the point is inside
      the box, i.e. sample the paper's radial law restricted to ``ball ∩ box`` (the density
      shape inside the box is unchanged). For λ ≤ 1/3 (bounded density) this is done
      exactly by rejection from a uniform proposal in ``box ∩ AABB(ball)`` (high
      acceptance when the ball dwarfs the box); for λ > 1/3 by drawing the paper's formula,
      with ι only up to the radius of the farthest box corner (exact), until a point is in
      the box. Draws are made ``batch`` at a time (vectorised) and the first accepted point
      is returned; after ``max_batches`` batches without one (a ball that barely touches the
      box) the point is clamped.

    Args:
        rng: the random generator. ``"clamp"``: three uniforms ι, θ, η. ``"resample"``
            with λ > 1/3: per batch a (3, ``batch``) array of uniforms (ι, θ, η rows);
            with λ ≤ 1/3: the uniform proposals of
            :func:`_focus_in_box_uniform_proposal`.
        center: (3,) sphere centre ``q_c``, m.
        radius: full radius ``ρ ‖q_goal − q_start‖``, m (≥ 0).
        lam: shape λ of ``r = radius · ι^λ``: 1/3 is uniform in the ball, λ > 1/3
            concentrates near the centre.
        lo: (3,) lower corner of the map box, m.
        hi: (3,) upper corner of the map box, m.
        out_of_box: ``"clamp"`` or ``"resample"``.
        batch: candidates per vectorised draw in ``"resample"`` mode (≥ 1).
        max_batches: draws before falling back to clamping (≥ 1).

    Returns:
        (3,) the sample, m, inside ``[lo, hi]``.

    Raises:
        ValueError: unknown ``out_of_box`` or ``batch`` / ``max_batches`` < 1.
    """
    if out_of_box == "clamp":
        iota, theta_u, eta = rng.random(3)
        r = radius * iota**lam
        q = center + r * unit_sphere_direction(2.0 * math.pi * theta_u, eta)
        return np.asarray(np.minimum(np.maximum(q, lo), hi))
    if out_of_box != "resample":
        raise ValueError(
            f"focus sampling: out_of_box must be one of {FOCUS_OUT_OF_BOX}, got {out_of_box!r}"
        )
    if batch < 1 or max_batches < 1:
        raise ValueError(
            f"focus sampling: batch and max_batches must be ≥ 1, got {batch}, {max_batches}"
        )
    if lam <= 1.0 / 3.0:
        return _focus_in_box_uniform_proposal(rng, center, radius, lam, lo, hi, batch, max_batches)
    q = np.asarray(center, dtype=np.float64)
    # radii beyond the farthest box corner can never land inside: draw ι only where
    # r = radius ι^λ ≤ r_far (exact: the paper's law conditioned on r ≤ r_far)
    r_far = float(np.linalg.norm(np.maximum(np.abs(lo - center), np.abs(hi - center))))
    iota_max = 1.0 if radius <= r_far else (r_far / radius) ** (1.0 / lam)
    for _ in range(max_batches):
        iota, theta_u, eta = rng.random((3, batch))
        r = radius * (iota_max * iota) ** lam
        cos_phi = 2.0 * eta - 1.0
        sin_phi = np.sqrt(np.maximum(0.0, 1.0 - cos_phi * cos_phi))
        theta = 2.0 * math.pi * theta_u
        pts = center[:, None] + r * np.stack(
            [sin_phi * np.cos(theta), sin_phi * np.sin(theta), cos_phi]
        )
        inside = np.all((pts >= lo[:, None]) & (pts <= hi[:, None]), axis=0)
        if np.any(inside):
            return np.asarray(pts[:, int(np.argmax(inside))])
        q = pts[:, -1]
    return np.asarray(np.minimum(np.maximum(q, lo), hi))


def _focus_in_box_uniform_proposal(
    rng: np.random.Generator,
    center: FloatArray,
    radius: float,
    lam: float,
    lo: FloatArray,
    hi: FloatArray,
    batch: int,
    max_batches: int,
) -> FloatArray:
    """``"resample"`` focus sampling for λ ≤ 1/3 by rejection from a uniform proposal.

    For λ ≤ 1/3 the paper's law has the bounded density ``∝ (r / radius)^{1/λ − 3}`` in the
    ball (uniform for λ = 1/3), so its restriction to ``ball ∩ box`` is drawn exactly by
    proposing uniformly in ``box ∩ AABB(ball)`` and accepting with probability
    ``(r / radius)^{1/λ − 3}`` when ``r ≤ radius``. Same law as drawing in the ball and
    rejecting outside the box, but the acceptance is ``vol(ball ∩ box) / vol(box ∩ AABB)``
    instead of ``vol(ball ∩ box) / vol(ball)`` (97 % against 1.4 % on ``paper_urban``).
    Falls back to the clamped centre-side point when nothing is accepted (a ball that
    misses the box).
    """
    # plain floats throughout: numpy's per-call overhead on 3-vectors is most of the cost
    cx, cy, cz = np.asarray(center, dtype=np.float64).tolist()
    (lox, loy, loz), (hix, hiy, hiz) = lo.tolist(), hi.tolist()
    lx, ly, lz = max(lox, cx - radius), max(loy, cy - radius), max(loz, cz - radius)
    ux_, uy_, uz_ = min(hix, cx + radius), min(hiy, cy + radius), min(hiz, cz + radius)
    if lx > ux_ or ly > uy_ or lz > uz_ or radius <= 0.0:
        return np.array([min(max(cx, lox), hix), min(max(cy, loy), hiy), min(max(cz, loz), hiz)])
    wx, wy, wz = ux_ - lx, uy_ - ly, uz_ - lz
    expo = 1.0 / lam - 3.0
    if expo == 0.0:
        # uniform in the ball: when the proposal box lies inside the ball every proposal is
        # accepted, so the first one is the sample (the same law, without the test; on
        # paper_urban with ρ = 1 the midpoint ball holds the whole map box)
        fx, fy, fz = max(cx - lx, ux_ - cx), max(cy - ly, uy_ - cy), max(cz - lz, uz_ - cz)
        if fx * fx + fy * fy + fz * fz <= radius * radius:
            ux, uy, uz = rng.random(3).tolist()
            return np.array([lx + wx * ux, ly + wy * uy, lz + wz * uz])
    # the acceptance is usually high: propose in small batches, same total number of tries;
    # the few proposals are tested in plain floats (faster than numpy on 8 rows)
    small = min(batch, UNIFORM_PROPOSAL_BATCH)
    for _ in range(max_batches * math.ceil(batch / small)):
        for ux, uy, uz, ua in rng.random((small, 4)).tolist():
            x, y, z = lx + wx * ux, ly + wy * uy, lz + wz * uz
            r = math.sqrt((x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2) / radius
            if r <= 1.0 and (expo <= 0.0 or ua < r**expo):
                return np.array([x, y, z])
    return np.array([min(max(cx, lox), hix), min(max(cy, loy), hiy), min(max(cz, loz), hiz)])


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
    out_of_box: str = "clamp",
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
        out_of_box: focus samples outside the box: ``"clamp"`` (paper) or ``"resample"``
            (see :func:`sample_focus_sphere`).

    Returns:
        (3,) the sample, m, inside ``[lo, hi]``.
    """
    if rng.random() >= p_f:
        return sample_box(rng, lo, hi)
    center = goal if rng.random() < p_g else 0.5 * (start + goal)
    radius = rho * math.dist(goal, start)
    return sample_focus_sphere(rng, center, radius, lam, lo, hi, out_of_box=out_of_box)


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
