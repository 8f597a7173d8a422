"""Analytic geometry of the scene primitives: signed distances, bounding boxes.

Pure numpy, independent of PyBullet. Used to validate scenes (is the start inside a
building?), to rasterise coarse occupancy grids, and in the tests as the ground truth that
PyBullet's answers are checked against. :func:`read_obj_vertices_faces` is the one reader of
``.obj`` meshes: the scene validator, the world, the occupancy grids and the plots all see the
triangles it returns.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from uav_env.config.files import read_bytes

FloatArray = npt.NDArray[np.float64]

_BLOCK = 2_000_000  # largest (points x triangles) block evaluated at once in mesh distances
_WINDING_INSIDE = 0.5  # generalised winding number above which a point is inside a mesh
_DEGENERATE = 1e-12  # a triangle with |(b - a) x (c - a)| <= this x (mesh extent)^2 has no area


def yaw_matrix(yaw: float) -> FloatArray:
    """(3, 3) rotation about +z by ``yaw`` rad (body → world)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def box_signed_distance(
    points: npt.ArrayLike, center: npt.ArrayLike, size: npt.ArrayLike, yaw: float = 0.0
) -> FloatArray:
    """Signed distance from points to a yawed box surface (negative inside).

    Args:
        points: (M, 3) query points, m, world frame.
        center: (3,) box centre, m.
        size: (3,) full edge lengths, m.
        yaw: rotation about +z, rad.

    Returns:
        (M,) signed distance, m.
    """
    p = np.atleast_2d(np.asarray(points, dtype=np.float64))
    local = (p - np.asarray(center, dtype=np.float64)) @ yaw_matrix(yaw)  # R^T (p - c)
    q = np.abs(local) - 0.5 * np.asarray(size, dtype=np.float64)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    inside = np.minimum(q.max(axis=1), 0.0)
    return np.asarray(outside + inside)


def cylinder_signed_distance(
    points: npt.ArrayLike, center: npt.ArrayLike, radius: float, height: float
) -> FloatArray:
    """Signed distance from points to a vertical cylinder's surface (negative inside).

    Args:
        points: (M, 3) query points, m.
        center: (3,) cylinder centre (half-way up), m.
        radius: m.
        height: full height, m.

    Returns:
        (M,) signed distance, m.
    """
    p = np.atleast_2d(np.asarray(points, dtype=np.float64)) - np.asarray(center, dtype=float)
    d = np.stack([np.hypot(p[:, 0], p[:, 1]) - radius, np.abs(p[:, 2]) - 0.5 * height], axis=1)
    outside = np.linalg.norm(np.maximum(d, 0.0), axis=1)
    inside = np.minimum(d.max(axis=1), 0.0)
    return np.asarray(outside + inside)


#: a box or cylinder for :func:`primitive_signed_distance`, in plain floats:
#: box ``(0, cx, cy, cz, hx, hy, hz, cos yaw, sin yaw)``, cylinder ``(1, cx, cy, cz, r, h/2)``.
Primitive = tuple[float, ...]


def box_primitive(center: npt.ArrayLike, size: npt.ArrayLike, yaw: float = 0.0) -> Primitive:
    """The :data:`Primitive` of a yawed box (centre and full edge lengths, m; yaw, rad)."""
    cx, cy, cz = np.asarray(center, dtype=np.float64).tolist()
    hx, hy, hz = (0.5 * np.asarray(size, dtype=np.float64)).tolist()
    return (0.0, cx, cy, cz, hx, hy, hz, float(np.cos(yaw)), float(np.sin(yaw)))


def cylinder_primitive(center: npt.ArrayLike, radius: float, height: float) -> Primitive:
    """The :data:`Primitive` of a vertical cylinder (centre half-way up, m)."""
    cx, cy, cz = np.asarray(center, dtype=np.float64).tolist()
    return (1.0, cx, cy, cz, float(radius), 0.5 * float(height))


def primitive_signed_distance(prim: Primitive, q: Sequence[float]) -> float:
    """Signed distance from one point ``q`` (3,) m to a :data:`Primitive` (negative inside).

    The scalar twin of :func:`box_signed_distance` / :func:`cylinder_signed_distance`, in
    plain floats: about a microsecond, for the world's per-edge certificates.
    """
    dx, dy, dz = q[0] - prim[1], q[1] - prim[2], q[2] - prim[3]
    if prim[0] == 0.0:
        c, s = prim[7], prim[8]
        ex = abs(c * dx + s * dy) - prim[4]
        ey = abs(c * dy - s * dx) - prim[5]
        ez = abs(dz) - prim[6]
        outside = math.sqrt(max(ex, 0.0) ** 2 + max(ey, 0.0) ** 2 + max(ez, 0.0) ** 2)
        return outside + min(max(ex, ey, ez), 0.0)
    er = math.sqrt(dx * dx + dy * dy) - prim[4]
    ez = abs(dz) - prim[5]
    return math.sqrt(max(er, 0.0) ** 2 + max(ez, 0.0) ** 2) + min(max(er, ez), 0.0)


def certificate_distances(rows: FloatArray, points: FloatArray) -> FloatArray:
    """:func:`primitive_signed_distance` of every (``rows[i]``, ``points[i]``) pair at once,
    with its very float operations (a cylinder's radial distance as ``sqrt(dx² + dy²)``, not
    ``hypot``), so that the world's vectorised edge certificates decide as its scalar ones.

    Args:
        rows: (P, 9) primitives (:func:`primitive_rows`; rows of NaN give NaN).
        points: (P, 3) query points, m.

    Returns:
        (P,) signed distance, m.
    """
    d = points - rows[:, 1:4]
    dx, dy, dz = d[:, 0], d[:, 1], d[:, 2]
    c, s = rows[:, 7], rows[:, 8]
    ex = np.abs(c * dx + s * dy) - rows[:, 4]
    ey = np.abs(c * dy - s * dx) - rows[:, 5]
    ez = np.abs(dz) - rows[:, 6]
    zero = 0.0
    box = np.sqrt(
        np.maximum(ex, zero) ** 2 + np.maximum(ey, zero) ** 2 + np.maximum(ez, zero) ** 2
    ) + np.minimum(np.maximum(np.maximum(ex, ey), ez), zero)
    er = np.sqrt(dx * dx + dy * dy) - rows[:, 4]
    ezc = np.abs(dz) - rows[:, 5]
    cyl = np.sqrt(np.maximum(er, zero) ** 2 + np.maximum(ezc, zero) ** 2) + np.minimum(
        np.maximum(er, ezc), zero
    )
    return np.asarray(np.where(rows[:, 0] == 0.0, box, cyl))


def primitives_signed_distance(prims: Sequence[Primitive], points: npt.ArrayLike) -> FloatArray:
    """Signed distance from ``points[i]`` to ``prims[i]``, vectorised (negative inside).

    The batch twin of :func:`primitive_signed_distance`, for many (point, primitive) pairs
    at once (the world's clearance queries).

    Args:
        prims: P :data:`Primitive` tuples (boxes and cylinders mixed).
        points: (P, 3) query points, m.

    Returns:
        (P,) signed distance, m.
    """
    q = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    rows = primitive_rows(prims)
    if rows.shape[0] != q.shape[0]:
        raise ValueError(f"points: {q.shape[0]} rows for {rows.shape[0]} primitives")
    return signed_distance_rows(rows, q)


def signed_distance_rows(rows: FloatArray, q: FloatArray) -> FloatArray:
    """(P,) signed distance from ``q[i]`` (P, 3) to ``rows[i]`` (P, 9), m."""
    d = q - rows[:, 1:4]
    box = rows[:, 0] == 0.0
    c, s = rows[:, 7], rows[:, 8]
    ex = np.where(box, np.abs(c * d[:, 0] + s * d[:, 1]), np.hypot(d[:, 0], d[:, 1])) - rows[:, 4]
    ey = np.where(box, np.abs(c * d[:, 1] - s * d[:, 0]) - rows[:, 5], -np.inf)
    ez = np.abs(d[:, 2]) - np.where(box, rows[:, 6], rows[:, 5])
    outside = np.sqrt(
        np.maximum(ex, 0.0) ** 2 + np.maximum(ey, 0.0) ** 2 + np.maximum(ez, 0.0) ** 2
    )
    return np.asarray(outside + np.minimum(np.maximum(np.maximum(ex, ey), ez), 0.0))


def primitive_rows(prims: Sequence[Primitive]) -> FloatArray:
    """(P, 9) the :data:`Primitive` tuples as one array, cylinders padded with zeros."""
    return np.array([(*pr, 0.0, 0.0, 0.0)[:9] for pr in prims], dtype=np.float64).reshape(-1, 9)


def primitives_closest_points(
    rows: FloatArray, points: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Closest surface point of ``rows[i]`` to ``points[i]``, for many pairs at once.

    Exact for yawed boxes and vertical cylinders: the point is the query clamped to the
    shape outside it, and moved to the nearest face (the side or a cap of a cylinder)
    inside it. The distance is :func:`primitives_signed_distance`'s.

    Args:
        rows: (P, 9) primitives (:func:`primitive_rows`).
        points: (P, 3) query points, m.

    Returns:
        ``(distance, point, normal)``: (P,) signed distance, m (negative inside); (P, 3)
        the closest surface point, m; (P, 3) the unit outward surface normal there.
    """
    q = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    centre = rows[:, 1:4]
    d = q - centre
    box = rows[:, 0] == 0.0
    c = np.where(box, rows[:, 7], 1.0)
    s = np.where(box, rows[:, 8], 0.0)
    # local frame: boxes unyawed; cylinders use (x, y) as they are
    lx = c * d[:, 0] + s * d[:, 1]
    ly = c * d[:, 1] - s * d[:, 0]
    lz = d[:, 2]
    half = np.stack(
        [rows[:, 4], np.where(box, rows[:, 5], 0.0), np.where(box, rows[:, 6], rows[:, 5])], axis=1
    )
    local = np.stack([lx, ly, lz], axis=1)
    # boxes: clamp outside, move the least-penetrated coordinate onto its face inside
    ex = np.abs(local) - half
    out_box = (ex > 0.0).any(axis=1)
    clamped = np.clip(local, -half, half)
    axis = np.argmax(ex, axis=1)
    sign = np.where(np.take_along_axis(local, axis[:, None], 1)[:, 0] < 0.0, -1.0, 1.0)
    onto = local.copy()
    np.put_along_axis(onto, axis[:, None], (sign * half[np.arange(len(q)), axis])[:, None], 1)
    box_pt = np.where(out_box[:, None], clamped, onto)
    normal_in = np.zeros_like(local)
    np.put_along_axis(normal_in, axis[:, None], sign[:, None], 1)
    # cylinders: the radial part clamped to the radius, the height to the caps
    rho = np.hypot(lx, ly)
    radius, hz = rows[:, 4], rows[:, 5]
    er, ez = rho - radius, np.abs(lz) - hz
    safe = np.where(rho > 0.0, rho, 1.0)
    ux, uy = np.where(rho > 0.0, lx / safe, 1.0), np.where(rho > 0.0, ly / safe, 0.0)
    out_cyl = (er > 0.0) | (ez > 0.0)
    to_side = ~out_cyl & (er >= ez)  # inside, nearer the side than a cap
    scale = np.where(out_cyl, np.minimum(rho, radius), np.where(to_side, radius, rho))
    zsign = np.where(lz < 0.0, -1.0, 1.0)
    cz = np.where(out_cyl, np.clip(lz, -hz, hz), np.where(to_side, lz, zsign * hz))
    cyl_pt = np.stack([ux * scale, uy * scale, cz], axis=1)
    cyl_normal_in = np.where(
        to_side[:, None], np.stack([ux, uy, np.zeros_like(ux)], axis=1),
        np.stack([np.zeros_like(ux), np.zeros_like(ux), zsign], axis=1),
    )  # fmt: skip
    pt_local = np.where(box[:, None], box_pt, cyl_pt)
    inside_normal = np.where(box[:, None], normal_in, cyl_normal_in)
    outside = np.where(box, out_box, out_cyl)
    gap = local - pt_local
    gap_norm = np.sqrt(np.einsum("ij,ij->i", gap, gap))
    n_local = np.where(
        outside[:, None], gap / np.where(gap_norm > 0.0, gap_norm, 1.0)[:, None], inside_normal
    )
    # back to the world frame: rotate by +yaw
    point = np.stack(
        [c * pt_local[:, 0] - s * pt_local[:, 1], s * pt_local[:, 0] + c * pt_local[:, 1],
         pt_local[:, 2]], axis=1,
    ) + centre  # fmt: skip
    normal = np.stack(
        [c * n_local[:, 0] - s * n_local[:, 1], s * n_local[:, 0] + c * n_local[:, 1],
         n_local[:, 2]], axis=1,
    )  # fmt: skip
    return signed_distance_rows(rows, q), point, normal


def box_aabb(center: npt.ArrayLike, size: npt.ArrayLike, yaw: float = 0.0) -> FloatArray:
    """(2, 3) axis-aligned bounds [min, max] of a yawed box, m."""
    half = 0.5 * np.asarray(size, dtype=np.float64)
    r = np.abs(yaw_matrix(yaw)) @ half
    c = np.asarray(center, dtype=np.float64)
    return np.stack([c - r, c + r])


def cylinder_aabb(center: npt.ArrayLike, radius: float, height: float) -> FloatArray:
    """(2, 3) axis-aligned bounds [min, max] of a vertical cylinder, m."""
    r = np.array([radius, radius, 0.5 * height])
    c = np.asarray(center, dtype=np.float64)
    return np.stack([c - r, c + r])


def read_obj_vertices_faces(path: str) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """Read the vertices and (triangulated) faces of a Wavefront ``.obj`` file.

    Only ``v`` and ``f`` records are used; polygons are fanned into triangles; negative
    (relative) indices are supported. Triangles of zero area (collinear corners) are dropped:
    they have no surface, and PyBullet's point queries skip them while its swept shapes hit
    them, so keeping them would make a segment blocked where every point is clear.

    Returns:
        ((V, 3) vertices, (F, 3) zero-based vertex indices of the triangles of non-zero
        area).

    Raises:
        ValueError: the path is not a readable regular file, a record is malformed, a
            coordinate is not finite, an index is out of range or no triangle has an area;
            the message names the file and line, never the file's contents.
    """
    text = read_bytes(path, "mesh").decode("utf-8", errors="replace")
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    verts: list[list[float]] = []
    faces: list[list[int]] = []
    face_lines: list[int] = []  # the line of each triangle
    for lineno, line in enumerate(lines, start=1):
        parts = line.split()
        if not parts or parts[0] not in ("v", "f"):
            continue
        problem = (
            _vertex_problem(parts, verts) if parts[0] == "v" else _face_problem(parts, verts, faces)
        )
        if problem:
            raise ValueError(f"{path}:{lineno}: malformed record: {problem}")
        face_lines.extend([lineno] * (len(faces) - len(face_lines)))
    if not faces:
        raise ValueError(f"{path}: mesh has no faces")
    v = np.asarray(verts, dtype=np.float64).reshape(-1, 3)
    f = np.asarray(faces, dtype=np.int64)
    bad = np.flatnonzero(np.any((f < 0) | (f >= len(v)), axis=1))
    if bad.size:
        raise ValueError(
            f"{path}:{face_lines[bad[0]]}: face index out of range (mesh has {len(v)} vertices)"
        )
    tri = v[f]
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    extent = float(np.ptp(tri.reshape(-1, 3), axis=0).max())
    keep = area2 > _DEGENERATE * extent * extent
    if not keep.any():
        raise ValueError(
            f"{path}: mesh has no face of non-zero area (all {len(f)} triangles are degenerate)"
        )
    return v, f[keep]


def _vertex_problem(parts: list[str], verts: list[list[float]]) -> str:
    """Append the vertex of a ``v`` record to ``verts``; what is wrong with it, or ``""``."""
    coords = parts[1:4]
    if len(coords) != 3:
        return "vertex needs 3 coordinates"
    try:
        xyz = [float(c) for c in coords]
    except ValueError:
        return "vertex coordinates must be numbers"
    if not all(math.isfinite(c) for c in xyz):
        return "vertex coordinates must be finite"
    verts.append(xyz)
    return ""


def _face_problem(parts: list[str], verts: list[list[float]], faces: list[list[int]]) -> str:
    """Append the triangles of an ``f`` record to ``faces``; what is wrong, or ``""``."""
    idx = []
    for tok in parts[1:]:
        try:
            i = int(tok.split("/")[0])
        except ValueError:
            return "face indices must be integers"
        idx.append(i - 1 if i > 0 else len(verts) + i)
    if len(idx) < 3:
        return "face needs 3 vertices"
    faces.extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
    return ""


def winding_number(points: npt.ArrayLike, triangles: FloatArray) -> FloatArray:
    """Generalised winding number of a closed triangle mesh at each point.

    ≈ 1 inside a closed, outward-oriented mesh, ≈ 0 outside (Jacobson et al. 2013; the
    solid angle of each triangle by Van Oosterom & Strackee 1983).

    Args:
        points: (M, 3) query points, m.
        triangles: (F, 3, 3) triangle vertices, m.

    Returns:
        (M,) winding numbers.
    """
    p = np.atleast_2d(np.asarray(points, dtype=np.float64))
    a = triangles[None, :, 0, :] - p[:, None, :]
    b = triangles[None, :, 1, :] - p[:, None, :]
    c = triangles[None, :, 2, :] - p[:, None, :]
    la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
    det = np.einsum("mfi,mfi->mf", a, np.cross(b, c))
    dots = (
        la * lb * lc
        + np.einsum("mfi,mfi->mf", a, b) * lc
        + np.einsum("mfi,mfi->mf", b, c) * la
        + np.einsum("mfi,mfi->mf", c, a) * lb
    )
    omega = 2.0 * np.arctan2(det, dots)
    return np.asarray(omega.sum(axis=1) / (4.0 * np.pi))


def _segment_distance(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """(M, F) distance from points p (M, 1, 3) to segments a–b (1, F, 3)."""
    ab = b - a
    length2 = np.einsum("...i,...i->...", ab, ab)
    t = np.einsum("mfi,mfi->mf", p - a, np.broadcast_to(ab, (p.shape[0], *ab.shape[1:])))
    t = np.clip(t / np.where(length2 > 0.0, length2, 1.0), 0.0, 1.0)
    return np.asarray(np.linalg.norm(p - (a + t[..., None] * ab), axis=-1))


def point_triangle_distances(points: npt.ArrayLike, triangles: FloatArray) -> FloatArray:
    """Euclidean distance from every point to every (filled) triangle.

    The nearest point of a triangle is the point's projection on its plane when that falls
    inside the triangle, else the nearest point of one of its three edges.

    Args:
        points: (M, 3) query points, m.
        triangles: (F, 3, 3) triangle vertices, m (degenerate triangles are allowed).

    Returns:
        (M, F) distances, m.
    """
    p = np.atleast_2d(np.asarray(points, dtype=np.float64))[:, None, :]  # (M, 1, 3)
    a, b, c = (triangles[None, :, i, :] for i in range(3))  # (1, F, 3)
    edge_dist = np.minimum(
        np.minimum(_segment_distance(p, a, b), _segment_distance(p, b, c)),
        _segment_distance(p, c, a),
    )
    n = np.cross(b - a, c - a)
    n_norm = np.linalg.norm(n, axis=-1)
    safe = np.where(n_norm > 0.0, n_norm, 1.0)[..., None]
    unit = n / safe
    height = np.einsum("mfi,mfi->mf", p - a, np.broadcast_to(unit, (p.shape[0], *unit.shape[1:])))
    q = p - height[..., None] * unit  # projection on the plane
    inside = n_norm > 0.0
    for u, v in ((a, b), (b, c), (c, a)):
        inside = inside & (
            np.einsum("mfi,mfi->mf", np.cross(v - u, q - u), np.broadcast_to(n, q.shape)) >= 0.0
        )
    return np.where(inside, np.abs(height), edge_dist)


def _blocks(m: int, f: int) -> tuple[int, int]:
    """Point and triangle block sizes whose product stays within ``_BLOCK``."""
    tri_step = max(1, min(f, _BLOCK))
    return max(1, _BLOCK // tri_step), tri_step


def triangle_distance(points: npt.ArrayLike, triangles: FloatArray) -> FloatArray:
    """Unsigned distance from each point to the nearest of a set of triangles.

    Args:
        points: (M, 3) query points, m.
        triangles: (F, 3, 3) triangle vertices, m.

    Returns:
        (M,) distance, m (``inf`` when there is no triangle).
    """
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    out = np.full(len(pts), np.inf)
    pt_step, tri_step = _blocks(len(pts), len(triangles))
    for i in range(0, len(pts), pt_step):
        for k in range(0, len(triangles), tri_step):
            d = point_triangle_distances(pts[i : i + pt_step], triangles[k : k + tri_step])
            out[i : i + pt_step] = np.minimum(out[i : i + pt_step], d.min(axis=1))
    return out


def mesh_signed_distance(points: npt.ArrayLike, triangles: FloatArray) -> FloatArray:
    """Signed distance from points to a closed triangle mesh (negative inside).

    The magnitude is the exact distance to the nearest triangle; the sign comes from the
    generalised winding number (inside when > 1/2), so it is meaningful for closed meshes.

    Args:
        points: (M, 3) query points, m.
        triangles: (F, 3, 3) triangle vertices, m.

    Returns:
        (M,) signed distance, m.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    dist = triangle_distance(pts, triangles)
    wind = np.zeros(len(pts))
    pt_step, tri_step = _blocks(len(pts), len(triangles))
    for i in range(0, len(pts), pt_step):
        for k in range(0, len(triangles), tri_step):
            wind[i : i + pt_step] += winding_number(
                pts[i : i + pt_step], triangles[k : k + tri_step]
            )
    return np.where(wind > _WINDING_INSIDE, -dist, dist)
