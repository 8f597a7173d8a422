"""Building footprints (GeoJSON, OpenStreetMap ``.osm``) extruded into prisms.

* :func:`footprints_from_geojson` — every ``Polygon`` / ``MultiPolygon`` feature of a GeoJSON
  file (RFC 7946: longitude, latitude in degrees, WGS 84).
* :func:`footprints_from_osm` — every way or multipolygon relation tagged ``building`` (or
  ``building:part``) of an OpenStreetMap XML extract, inner rings kept as courtyards.
* :func:`clip_footprints` — the footprints cut exactly to a map box (polygons by shapely).
* :func:`footprint_obstacles` — each footprint as an obstacle: a rectangle becomes a (yawed)
  :class:`~uav_env.scenario.scene.Box`; any other outline, concave or with holes, a closed
  triangulated prism (a constrained Delaunay triangulation of the polygon for the roof and
  the floor, a quad per outline edge for the walls) written as a Wavefront ``.obj`` and used
  as a static :class:`~uav_env.scenario.scene.Mesh` (a concave PyBullet triangle mesh):
  footprints are never replaced by their bounding boxes.

Heights (m): ``height`` (a number, or text such as ``"12 m"`` or ``"40 ft"``), else
``building:levels`` (also ``levels``) × ``storey_height`` (:data:`STOREY_HEIGHT`, 3 m by
default), else ``default_height`` (:data:`DEFAULT_HEIGHT`); the base is ``min_height``, else
``building:min_level`` × ``storey_height``, else 0. Roof shapes are not modelled.

Longitude and latitude are projected to local metres (x east, y north) by a transverse
Mercator projection centred on the ``origin`` (pyproj; default: the centre of the data's
longitude-latitude box), which keeps lengths within 0.01 % for 10 km around it. Everything is
read from the files given; nothing is downloaded.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import shapely
from pyproj import Transformer
from shapely.geometry import Polygon, box
from shapely.geometry.polygon import orient
from shapely.ops import polygonize, unary_union

from uav_env.scenario.scene import Box, Mesh, StaticShape

FloatArray = npt.NDArray[np.float64]

STOREY_HEIGHT = 3.0
"""Default height of one storey, m (``building:levels`` × this when no ``height`` is given)."""
DEFAULT_HEIGHT = 10.0
"""Default height of a building with neither ``height`` nor ``building:levels``, m."""
MIN_AREA = 0.1
"""Footprints smaller than this (m²) are dropped (slivers of a clip, broken outlines)."""

_UNITS = {"": 1.0, "m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0,
          "ft": 0.3048, "feet": 0.3048, "'": 0.3048}  # fmt: skip
_NUMBER = re.compile(r"^\s*([-+]?\d+(?:[.,]\d+)?)\s*([a-z']*)\s*$", re.IGNORECASE)


@dataclass(frozen=True)
class Footprint:
    """One building (or building part) as a prism.

    Attributes:
        polygon: the outline in local metres (x east, y north), holes as interiors.
        base: height of the floor, m.
        top: height of the roof, m (> base).
        ident: the feature's id (GeoJSON ``id`` or its index; OSM ``way/123``).
        height_from: where ``top`` came from: ``height``, ``levels`` or ``default``.
    """

    polygon: Polygon
    base: float
    top: float
    ident: str
    height_from: str


def local_projection(origin: tuple[float, float]) -> Transformer:
    """Longitude, latitude (deg, WGS 84) -> local metres (x east, y north) around ``origin``.

    Args:
        origin: ``(lat, lon)`` of the local (0, 0), deg.

    Raises:
        ValueError: an origin off the globe.
    """
    lat, lon = origin
    if not (math.isfinite(lat) and math.isfinite(lon) and -90 < lat < 90 and -180 <= lon <= 360):
        raise ValueError(f"origin: expected (lat, lon) in degrees, got {origin!r}")
    local = f"+proj=tmerc +lat_0={lat!r} +lon_0={lon!r} +k=1 +x_0=0 +y_0=0 +ellps=WGS84 +units=m"
    return Transformer.from_crs("+proj=longlat +datum=WGS84 +no_defs", local, always_xy=True)


def parse_length(value: Any, where: str) -> float | None:
    """A length in m from a number or a text like ``"12"``, ``"12.5 m"``, ``"40 ft"``.

    Returns:
        The length, or ``None`` for a missing or empty value.

    Raises:
        ValueError: a value that is not a length, naming ``where``.
    """
    if value is None or (isinstance(value, str) and not value.strip()):
        return None
    if isinstance(value, bool):
        raise ValueError(f"{where}: expected a length, got {value!r}")
    if isinstance(value, (int, float)):
        out = float(value)
    else:
        match = _NUMBER.match(str(value))
        unit = match.group(2).lower() if match else None
        if match is None or unit not in _UNITS:
            raise ValueError(
                f"{where}: expected a length such as 12, '12 m' or '40 ft', got {value!r}"
            )
        out = float(match.group(1).replace(",", ".")) * _UNITS[unit]
    if not (math.isfinite(out) and out >= 0):
        raise ValueError(f"{where}: expected a length ≥ 0, got {value!r}")
    return out


def _heights(
    tags: Mapping[str, Any], where: str, storey_height: float, default_height: float
) -> tuple[float, float, str]:
    """(base, top, where the top came from) of a building's tags."""
    levels = tags.get("building:levels", tags.get("levels"))
    height = parse_length(tags.get("height"), f"{where}: height")
    base = parse_length(tags.get("min_height"), f"{where}: min_height")
    if base is None:
        min_level = parse_length(tags.get("building:min_level"), f"{where}: building:min_level")
        base = (min_level or 0.0) * storey_height
    if height is not None:
        top, source = height, "height"
    elif (n := parse_length(levels, f"{where}: building:levels")) is not None and n > 0:
        top, source = n * storey_height, "levels"
    else:
        top, source = default_height, "default"
    if top <= base:
        raise ValueError(f"{where}: the roof ({top:g} m) is not above the base ({base:g} m)")
    return base, top, source


def _parts(geometry: Any) -> list[Polygon]:
    """The polygons of a (possibly invalid) shapely geometry, repaired."""
    if not geometry.is_valid:
        geometry = shapely.make_valid(geometry)
    if isinstance(geometry, Polygon):
        return [geometry] if geometry.area >= MIN_AREA else []
    parts = getattr(geometry, "geoms", [])
    return [p for g in parts for p in _parts(g)]


def _check_heights(storey_height: float, default_height: float) -> None:
    for name, value in (("storey_height", storey_height), ("default_height", default_height)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")


def _centre(lonlat: FloatArray) -> tuple[float, float]:
    lo, hi = lonlat.min(axis=0), lonlat.max(axis=0)
    return float(0.5 * (lo[1] + hi[1])), float(0.5 * (lo[0] + hi[0]))


def footprints_from_geojson(
    path: str | os.PathLike[str],
    *,
    origin: tuple[float, float] | None = None,
    storey_height: float = STOREY_HEIGHT,
    default_height: float = DEFAULT_HEIGHT,
) -> tuple[list[Footprint], tuple[float, float]]:
    """The building footprints of a GeoJSON file (a ``FeatureCollection``, a ``Feature`` or
    a bare geometry), projected to local metres.

    Args:
        path: the file.
        origin: ``(lat, lon)`` of the local (0, 0), deg (default: the data's centre).
        storey_height: height of one storey, m.
        default_height: height of a building without ``height`` or levels, m.

    Returns:
        (the footprints, in file order; the origin used).

    Raises:
        ValueError: unreadable file, not GeoJSON, no polygon, a coordinate that is not a
            longitude-latitude pair, or a bad height (naming the file and the feature).
    """
    path = Path(path)
    _check_heights(storey_height, default_height)
    try:
        data = json.loads(path.read_text(encoding="utf-8-sig"))
    except OSError as exc:
        raise ValueError(f"{path}: cannot read file ({exc.strerror})") from exc
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a GeoJSON (JSON) file ({exc})") from exc
    if not isinstance(data, dict) or "type" not in data:
        raise ValueError(f"{path}: not GeoJSON: expected an object with a 'type'")
    if data["type"] == "FeatureCollection":
        features = data.get("features")
        if not isinstance(features, list):
            raise ValueError(f"{path}: features: expected a list")
    elif data["type"] == "Feature":
        features = [data]
    else:
        features = [{"type": "Feature", "geometry": data, "properties": {}}]
    raw: list[tuple[str, list[list[list[float]]], Mapping[str, Any]]] = []
    for k, feature in enumerate(features):
        where = f"{path}: features[{k}]"
        if not isinstance(feature, dict):
            raise ValueError(f"{where}: expected an object")
        geom = feature.get("geometry") or {}
        props = feature.get("properties") or {}
        ident = str(feature.get("id", props.get("id", k)))
        kind = geom.get("type")
        coords = geom.get("coordinates")
        if kind == "Polygon":
            polygons = [coords]
        elif kind == "MultiPolygon":
            polygons = list(coords or [])
        else:
            continue  # points, lines: not buildings
        for rings in polygons:
            if not isinstance(rings, list) or not rings:
                raise ValueError(f"{where}: geometry: a polygon needs at least one ring")
            raw.append((ident, rings, props))
    if not raw:
        raise ValueError(f"{path}: no Polygon or MultiPolygon feature")
    try:
        every = np.asarray(
            [pt[:2] for _, rings, _ in raw for ring in rings for pt in ring], dtype=np.float64
        )
    except (TypeError, ValueError, IndexError) as exc:
        raise ValueError(
            f"{path}: coordinates: expected [longitude, latitude] pairs ({exc})"
        ) from exc
    if every.ndim != 2 or every.shape[1] != 2 or not np.all(np.isfinite(every)):
        raise ValueError(f"{path}: coordinates: expected finite [longitude, latitude] pairs")
    if np.any(np.abs(every[:, 1]) > 90) or np.any(np.abs(every[:, 0]) > 360):
        raise ValueError(
            f"{path}: coordinates are not longitude-latitude degrees (GeoJSON is WGS 84, "
            "RFC 7946); reproject the file first"
        )
    origin = origin if origin is not None else _centre(every)
    project = local_projection(origin)
    out: list[Footprint] = []
    for ident, rings, props in raw:
        where = f"{path}: feature {ident}"
        xy = [np.column_stack(project.transform(*np.asarray(r, float)[:, :2].T)) for r in rings]
        base, top, source = _heights(props, where, storey_height, default_height)
        for poly in _parts(Polygon(xy[0], xy[1:])):
            out.append(Footprint(poly, base, top, ident, source))
    return out, origin


def footprints_from_osm(
    path: str | os.PathLike[str],
    *,
    origin: tuple[float, float] | None = None,
    storey_height: float = STOREY_HEIGHT,
    default_height: float = DEFAULT_HEIGHT,
) -> tuple[list[Footprint], tuple[float, float]]:
    """The buildings of an OpenStreetMap XML extract (``.osm``), projected to local metres.

    Closed ways tagged ``building`` or ``building:part`` are footprints; so are
    ``type=multipolygon`` relations with those tags, whose ``outer`` member ways are joined
    into rings (in any order and direction) and whose ``inner`` rings are holes.

    Args:
        path: the ``.osm`` file.
        origin: ``(lat, lon)`` of the local (0, 0), deg (default: the data's centre, or the
            centre of the file's ``<bounds>``).
        storey_height: height of one storey, m.
        default_height: height of a building without ``height`` or levels, m.

    Returns:
        (the footprints: ways in file order, then relations; the origin used).

    Raises:
        ValueError: unreadable or malformed XML, a way naming a missing node, no building,
            or a bad height (naming the file and the way or relation).
    """
    path = Path(path)
    _check_heights(storey_height, default_height)
    try:
        root = ET.parse(path).getroot()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read file ({exc.strerror})") from exc
    except ET.ParseError as exc:
        raise ValueError(f"{path}: not OSM XML ({exc})") from exc
    nodes: dict[str, tuple[float, float]] = {}
    for node in root.iter("node"):
        try:
            nodes[node.attrib["id"]] = (float(node.attrib["lon"]), float(node.attrib["lat"]))
        except (KeyError, ValueError) as exc:
            raise ValueError(
                f"{path}: node {node.attrib.get('id', '?')}: bad lat/lon ({exc})"
            ) from exc
    ways: dict[str, tuple[list[str], dict[str, str]]] = {}
    for way in root.iter("way"):
        refs = [nd.attrib["ref"] for nd in way.iter("nd")]
        tags = {t.attrib["k"]: t.attrib.get("v", "") for t in way.iter("tag")}
        ways[way.attrib["id"]] = (refs, tags)

    def is_building(tags: Mapping[str, str]) -> bool:
        return tags.get("building", "no") != "no" or "building:part" in tags

    def lonlat(way_id: str, where: str) -> FloatArray:
        refs = ways[way_id][0]
        missing = [r for r in refs if r not in nodes]
        if missing:
            raise ValueError(
                f"{where}: way {way_id} names node {missing[0]}, which is not in the file"
            )
        return np.asarray([nodes[r] for r in refs], dtype=np.float64)

    raw: list[tuple[str, Any, Mapping[str, str]]] = []  # (ident, lon-lat geometry, tags)
    for way_id, (refs, tags) in ways.items():
        if is_building(tags) and len(refs) >= 4 and refs[0] == refs[-1]:
            raw.append((f"way/{way_id}", Polygon(lonlat(way_id, f"{path}: way/{way_id}")), tags))
    for rel in root.iter("relation"):
        rel_tags = {t.attrib["k"]: t.attrib.get("v", "") for t in rel.iter("tag")}
        if rel_tags.get("type") != "multipolygon" or not is_building(rel_tags):
            continue
        where = f"{path}: relation/{rel.attrib['id']}"
        lines: dict[str, list[Any]] = {"outer": [], "inner": []}
        for member in rel.iter("member"):
            ref, role = member.attrib.get("ref", ""), member.attrib.get("role", "outer") or "outer"
            if member.attrib.get("type") == "way" and ref in ways and role in lines:
                lines[role].append(shapely.LineString(lonlat(ref, where)))
        outer = unary_union(list(polygonize(lines["outer"])))
        inner = unary_union(list(polygonize(lines["inner"])))
        if not outer.is_empty:
            raw.append((f"relation/{rel.attrib['id']}", outer.difference(inner), rel_tags))
    if not raw:
        raise ValueError(f"{path}: no way or multipolygon relation tagged building")
    if origin is None:
        bounds = root.find("bounds")
        if bounds is not None:
            b = {k: float(bounds.attrib[k]) for k in ("minlat", "minlon", "maxlat", "maxlon")}
            origin = (0.5 * (b["minlat"] + b["maxlat"]), 0.5 * (b["minlon"] + b["maxlon"]))
        else:
            every = np.vstack([np.asarray(g.envelope.exterior.coords) for _, g, _ in raw])
            origin = _centre(every)
    project = local_projection(origin)
    out: list[Footprint] = []
    for ident, geom, building in raw:
        base, top, source = _heights(building, f"{path}: {ident}", storey_height, default_height)
        local = shapely.transform(
            geom, lambda c: np.column_stack(project.transform(c[:, 0], c[:, 1]))
        )
        for poly in _parts(local):
            out.append(Footprint(poly, base, top, ident, source))
    return out, origin


def clip_footprints(
    footprints: Iterable[Footprint], bounds_min: npt.ArrayLike, bounds_max: npt.ArrayLike
) -> list[Footprint]:
    """The footprints cut to the box ``[bounds_min, bounds_max]``: outlines intersected
    exactly with its rectangle, base and roof cut to its height; what does not meet it (or
    leaves less than :data:`MIN_AREA`) is dropped; a building the cut splits gives several.

    Args:
        footprints: the footprints.
        bounds_min: (3,) lower corner, m.
        bounds_max: (3,) upper corner, m.
    """
    lo, hi = np.asarray(bounds_min, dtype=float), np.asarray(bounds_max, dtype=float)
    rect = box(lo[0], lo[1], hi[0], hi[1])
    out: list[Footprint] = []
    for fp in footprints:
        base, top = max(fp.base, float(lo[2])), min(fp.top, float(hi[2]))
        if top <= base or not fp.polygon.intersects(rect):
            continue
        for poly in _parts(fp.polygon.intersection(rect)):
            out.append(Footprint(poly, base, top, fp.ident, fp.height_from))
    return out


def _rectangle(poly: Polygon) -> Box | None:
    """The polygon as a yawed box outline when it is a rectangle (to 1e-6 of its area)."""
    if poly.interiors:
        return None
    rect = poly.minimum_rotated_rectangle
    if not isinstance(rect, Polygon) or abs(rect.area - poly.area) > 1e-6 * max(poly.area, 1.0):
        return None
    c = np.asarray(rect.exterior.coords)[:4]
    e1, e2 = c[1] - c[0], c[2] - c[1]
    yaw = math.atan2(e1[1], e1[0])
    if yaw > 0.5 * math.pi + 1e-12:
        yaw -= math.pi
    elif yaw <= -0.5 * math.pi + 1e-12:
        yaw += math.pi
    sx, sy = float(np.linalg.norm(e1)), float(np.linalg.norm(e2))
    if abs(yaw - 0.5 * math.pi) < 1e-9:
        yaw, sx, sy = 0.0, sy, sx
    if abs(yaw) < 1e-9:
        yaw = 0.0
    centre = c.mean(axis=0)
    return Box(center=(float(centre[0]), float(centre[1]), 0.0), size=(sx, sy, 1.0), yaw=yaw)


def prism_triangles(poly: Polygon, base: float, top: float) -> FloatArray:
    """(F, 3, 3) triangles of the closed prism over ``poly`` from ``base`` to ``top``, m,
    outward-facing: roof and floor from a constrained Delaunay triangulation of the polygon
    (concave outlines and holes kept), two triangles per outline edge for the walls."""
    poly = orient(poly, sign=1.0)  # exterior counter-clockwise, holes clockwise
    tris = []
    for tri in shapely.constrained_delaunay_triangles(poly).geoms:
        t = np.asarray(tri.exterior.coords)[:3]
        cross = (t[1, 0] - t[0, 0]) * (t[2, 1] - t[0, 1]) - (t[1, 1] - t[0, 1]) * (
            t[2, 0] - t[0, 0]
        )
        if cross < 0:
            t = t[::-1]
        tris.append(np.column_stack([t, np.full(3, top)]))  # roof, facing up
        tris.append(np.column_stack([t[::-1], np.full(3, base)]))  # floor, facing down
    for ring in (poly.exterior, *poly.interiors):
        pts = np.asarray(ring.coords)
        for p, q in itertools.pairwise(pts):
            pb, qb, qt, pt = (*p, base), (*q, base), (*q, top), (*p, top)
            tris.append(np.array([pb, qb, qt]))
            tris.append(np.array([pb, qt, pt]))
    return np.asarray(tris, dtype=np.float64)


def write_obj(path: Path, triangles: FloatArray) -> None:
    """Write (F, 3, 3) triangles as a Wavefront ``.obj`` (shared vertices, 1-based faces)."""
    flat = np.round(triangles.reshape(-1, 3), 6)
    verts, inverse = np.unique(flat, axis=0, return_inverse=True)
    faces = inverse.reshape(-1, 3) + 1
    with path.open("w", encoding="ascii") as fh:
        fh.writelines(f"v {x!r} {y!r} {z!r}\n" for x, y, z in verts.tolist())
        fh.writelines(f"f {a} {b} {c}\n" for a, b, c in faces.tolist())


def footprint_obstacles(
    footprints: Sequence[Footprint], mesh_dir: str | os.PathLike[str], *, prefix: str = "building"
) -> list[StaticShape]:
    """Each footprint as an obstacle: a rectangle as a (yawed) box, any other outline as a
    triangulated prism mesh written to ``mesh_dir/<prefix>_<k>.obj`` (the folder is made
    when a mesh is needed).

    Args:
        footprints: the footprints (local metres).
        mesh_dir: folder of the prism meshes.
        prefix: file-name prefix of the meshes.

    Returns:
        One obstacle per footprint, in order; meshes with absolute paths, in world
        coordinates (``position = 0``).
    """
    folder = Path(os.path.abspath(mesh_dir))
    out: list[StaticShape] = []
    for k, fp in enumerate(footprints):
        rect = _rectangle(fp.polygon)
        height = fp.top - fp.base
        if rect is not None:
            out.append(
                Box(
                    center=(rect.center[0], rect.center[1], fp.base + 0.5 * height),
                    size=(rect.size[0], rect.size[1], height),
                    yaw=rect.yaw,
                )
            )
            continue
        folder.mkdir(parents=True, exist_ok=True)
        file = folder / f"{prefix}_{k:05d}.obj"
        write_obj(file, prism_triangles(fp.polygon, fp.base, fp.top))
        out.append(Mesh(path=file))
    return out


__all__ = [
    "DEFAULT_HEIGHT",
    "MIN_AREA",
    "STOREY_HEIGHT",
    "Footprint",
    "clip_footprints",
    "footprint_obstacles",
    "footprints_from_geojson",
    "footprints_from_osm",
    "local_projection",
    "parse_length",
    "prism_triangles",
    "write_obj",
]
