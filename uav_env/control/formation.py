"""Formation shapes: desired offsets ``d_i`` of the followers (paper §5.2, Table 5).

Offsets are given in the formation frame (``+x`` = direction of flight, ``+y`` = left,
``+z`` = up), in metres, relative to the lead UAV U1 (``uav_0``), which tracks the virtual
leader; row 0 is therefore always zero. The paper flies along ``+x`` with the formation frame
equal to the world frame; :func:`rotate_offsets` turns a shape to another heading.

Shapes (``s`` = spacing; ``r`` = rank behind U1):

* ``"v"`` — chevron with both arms trailing: UAV ``k ≥ 1`` sits at ``(−r s, ±r s, 0)``,
  ``r = ⌈k/2⌉``, odd ``k`` on the left (+y). For N = 5 and s = 2 this is Table 5:
  (0,0,0), (−2,2,0), (−2,−2,0), (−4,4,0), (−4,−4,0).
* ``"line"`` — line abreast: ``(0, ±r s, 0)``, alternating left/right.
* ``"wedge"`` — filled triangle: row ``r`` (at ``x = −r s``) holds ``r + 1`` UAVs spaced ``s``
  apart in ``y``, centred; the last row may be partial.
* ``"diamond"`` — rows of widths 1, 2, …, m, …, 2, 1 (``x`` spacing ``s``, ``y`` spacing ``s``),
  ``m`` the smallest with ``m² ≥ N``; the last row may be partial.

Every shape keeps any two UAVs at least ``s`` apart. Partial rows are filled from the centre
symmetrically about the centre line whenever the count allows it.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

FORMATION_SHAPES: tuple[str, ...] = ("v", "line", "wedge", "diamond")


def _alternating(num_uavs: int, spacing: float) -> tuple[FloatArray, FloatArray]:
    """Rank ``r = ⌈k/2⌉`` and side (+1 left for odd k, −1 right for even k) of UAV k."""
    k = np.arange(num_uavs)
    rank = ((k + 1) // 2).astype(np.float64)
    side = np.where(k % 2 == 1, 1.0, -1.0)
    side[0] = 0.0
    return np.asarray(rank * spacing, dtype=np.float64), np.asarray(side, dtype=np.float64)


def _row_slots(width: int, count: int) -> list[float]:
    """``y`` indices (units of spacing, left positive) of ``count`` of a row's ``width`` slots.

    Symmetric about the centre whenever possible: the ``count`` middle slots when ``width`` and
    ``count`` have the same parity; the innermost pairs around an empty centre slot when
    ``count`` is even and ``width`` odd; otherwise (``count`` odd, ``width`` even, no
    symmetric choice) the middle ``count + 1`` slots without the rightmost.
    """
    ys = [(width - 1) / 2.0 - j for j in range(width)]  # left to right
    if (width - count) % 2 == 0:
        first = (width - count) // 2
        return ys[first : first + count]
    if count % 2 == 0:
        pairs = sorted((y for y in ys if y != 0.0), key=lambda y: (abs(y), -y))[:count]
        return sorted(pairs, reverse=True)
    first = (width - count - 1) // 2
    return ys[first : first + count]


def _rows_to_offsets(widths: list[int], num_uavs: int, spacing: float) -> FloatArray:
    out = np.zeros((num_uavs, 3))
    i = 0
    for row, width in enumerate(widths):
        if i >= num_uavs:
            break
        count = min(width, num_uavs - i)
        for y in _row_slots(width, count):
            out[i] = (-row * spacing, y * spacing, 0.0)
            i += 1
    return out


def formation_offsets(num_uavs: int, shape: str = "v", spacing: float = 2.0) -> FloatArray:
    """Desired offsets of ``num_uavs`` followers relative to the lead UAV U1.

    Args:
        num_uavs: N ≥ 1.
        shape: one of :data:`FORMATION_SHAPES`.
        spacing: s > 0, m.

    Returns:
        (N, 3) offsets, m, formation frame; row 0 is zero.

    Raises:
        ValueError: ``num_uavs < 1``, unknown ``shape`` or ``spacing`` not > 0.
    """
    if isinstance(num_uavs, bool) or not isinstance(num_uavs, (int, np.integer)):
        raise ValueError(f"num_uavs: expected an integer, got {num_uavs!r}")
    if num_uavs < 1:
        raise ValueError(f"num_uavs: must be ≥ 1, got {num_uavs}")
    if shape not in FORMATION_SHAPES:
        raise ValueError(
            f"shape: unknown formation {shape!r} (known: {', '.join(FORMATION_SHAPES)})"
        )
    if not (math.isfinite(spacing) and spacing > 0.0):
        raise ValueError(f"spacing: must be a finite number > 0, got {spacing!r}")
    n = int(num_uavs)
    if shape == "v":
        dist, side = _alternating(n, spacing)
        return np.stack([-dist, side * dist, np.zeros(n)], axis=1) + 0.0  # no −0.0
    if shape == "line":
        dist, side = _alternating(n, spacing)
        return np.stack([np.zeros(n), side * dist, np.zeros(n)], axis=1)
    if shape == "wedge":
        rows = 1
        while rows * (rows + 1) // 2 < n:  # 1 + 2 + … + rows ≥ n
            rows += 1
        return _rows_to_offsets(list(range(1, rows + 1)), n, spacing)
    # diamond
    m = math.isqrt(n - 1) + 1  # smallest m with m² ≥ n
    widths = list(range(1, m + 1)) + list(range(m - 1, 0, -1))
    return _rows_to_offsets(widths, n, spacing)


def rotate_offsets(offsets: npt.ArrayLike, yaw: float) -> FloatArray:
    """Rotate formation-frame offsets about +z by ``yaw`` rad into the world frame.

    Args:
        offsets: (N, 3) offsets, m, formation frame.
        yaw: heading of the formation's +x axis, rad, counter-clockwise from world +x.

    Returns:
        (N, 3) offsets, m, world frame.
    """
    d = _offsets(offsets)
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(d @ rot.T)


def initial_positions(lead_position: npt.ArrayLike, offsets: npt.ArrayLike) -> FloatArray:
    """Positions of the followers when U1 is at ``lead_position`` and the shape is perfect.

    Args:
        lead_position: (3,) position of U1, m, world frame.
        offsets: (N, 3) offsets, m, world frame.

    Returns:
        (N, 3) positions ``lead_position + offsets``, m.

    Raises:
        ValueError: wrong shapes or non-finite values.
    """
    lead = np.asarray(lead_position, dtype=np.float64)
    if lead.shape != (3,) or not np.all(np.isfinite(lead)):
        raise ValueError(f"lead_position: expected a finite (3,) vector, got shape {lead.shape}")
    return np.asarray(lead + _offsets(offsets))


def _offsets(offsets: npt.ArrayLike) -> FloatArray:
    d = np.asarray(offsets, dtype=np.float64)
    if d.ndim != 2 or d.shape[1] != 3:
        raise ValueError(f"offsets: expected shape (N, 3), got {d.shape}")
    if not np.all(np.isfinite(d)):
        raise ValueError("offsets: contains NaN or inf")
    return d


__all__ = ["FORMATION_SHAPES", "formation_offsets", "initial_positions", "rotate_offsets"]
