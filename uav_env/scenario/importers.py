"""Importers: obstacles from city data (a CSV of boxes, a folder of ``.obj`` meshes).

* :func:`boxes_from_csv` — one box per row of a CSV with the header ``x,y,z,hx,hy,hz`` (centre
  and **half**-sizes, m) and an optional ``yaw`` column (rad), the usual export of building
  footprints extruded to their heights.
* :func:`meshes_from_folder` — every ``.obj`` file of a folder, as static meshes.
* :func:`scene_from_city_data` — a validated :class:`~uav_env.scenario.scene.Scene` from the
  two, plus the mission (bounds, start, goal, formation).

Everything is metres in the world frame (x east, y north, z up). Errors are ``ValueError``
naming the file and, for CSV, the line and column.
"""

from __future__ import annotations

import csv
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import numpy.typing as npt

from uav_env.scenario.io import SceneChecks, validate_scene
from uav_env.scenario.scene import Box, Formation, Mesh, Scene, StaticShape, Vec3
from uav_env.sim.geometry import read_obj_vertices_faces

FloatArray = npt.NDArray[np.float64]

CSV_COLUMNS = ("x", "y", "z", "hx", "hy", "hz")
"""Columns of the default layout ``center_half``: box centre (x, y, z) and half edges, m."""
CSV_OPTIONAL_COLUMNS = ("yaw",)
"""Optional CSV column of the centre layouts: rotation about the up axis (rad, or degrees)."""

CsvLayout = Literal["center_half", "center_size", "corners"]
CSV_LAYOUTS: dict[str, tuple[str, ...]] = {
    "center_half": CSV_COLUMNS,
    "center_size": ("x", "y", "z", "sx", "sy", "sz"),
    "corners": ("xmin", "ymin", "zmin", "xmax", "ymax", "zmax"),
}
"""The box layouts a CSV may have, by their canonical column names: centre and **half**
edges (Unity's ``center`` / ``extents``), centre and **full** edges (``size``), or the min and
max corners (``bounds.min`` / ``bounds.max``)."""

#: what common exports call each canonical column, lower-cased with everything but letters
#: and digits removed (``halfSize_X`` -> ``halfsizex``)
CSV_ALIASES: dict[str, tuple[str, ...]] = {
    **{a: (a, f"pos{a}", f"position{a}", f"center{a}", f"centre{a}", f"c{a}") for a in "xyz"},
    **{f"h{a}": (f"h{a}", f"halfsize{a}", f"half{a}", f"extents{a}") for a in "xyz"},
    **{f"s{a}": (f"s{a}", f"size{a}", f"d{a}", f"dim{a}") for a in "xyz"},
    **{f"{a}min": (f"{a}min", f"min{a}", f"boundsmin{a}", f"lower{a}") for a in "xyz"},
    **{f"{a}max": (f"{a}max", f"max{a}", f"boundsmax{a}", f"upper{a}") for a in "xyz"},
    "yaw": ("yaw", "heading", "rotation", "angle"),
}  # fmt: skip

HEADER_SEARCH = 100
"""How many rows may precede the header (a preamble)."""

LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "km": 1000.0, "ft": 0.3048}
"""Length units a CSV may be in, as metres per unit."""

AXES_PRESETS = {"z-up": "x,y,z", "y-up": "x,z,y", "z-down": "y,x,-z"}
"""Named axis conventions: z-up (this project's: x east, y north, z up), y-up (Unity, glTF:
x right, y up, z forward; its z becomes our y) and z-down (NED: x north, y east, z down)."""

_ORIGIN = {
    "lat": re.compile(r"\b(?:lat|latitude)0?\b\s*[:=]?\s*([-+]?\d+(?:\.\d+)?)", re.IGNORECASE),
    "lon": re.compile(
        r"\b(?:lon|lng|long|longitude)0?\b\s*[:=]?\s*([-+]?\d+(?:\.\d+)?)", re.IGNORECASE
    ),
}


@dataclass(frozen=True)
class CityCsv:
    """What :func:`read_city_csv` found in a CSV of boxes.

    Attributes:
        boxes: one box per data row, in file order, in metres and this project's axes.
        layout: the box layout read.
        columns: canonical column name -> the file's header name, as read.
        ignored: header names that were not read.
        preamble: the lines before the header (stripped), as text.
        origin: ``(lat, lon)`` in degrees when the preamble gives one (``lat0 …, lon0 …``),
            else ``None``: where the file's local (x, y) = (0, 0) is on the Earth.
        units: metres per unit of the file's lengths.
        axes: the axis mapping applied (``"x,y,z"``: none).
    """

    boxes: tuple[Box, ...]
    layout: CsvLayout
    columns: dict[str, str]
    ignored: tuple[str, ...]
    preamble: tuple[str, ...]
    origin: tuple[float, float] | None
    units: float
    axes: str

    def metadata(self) -> dict[str, str | float]:
        """Scene metadata of the import: the origin (``origin_lat``, ``origin_lon``, deg),
        the layout, units and axes, so a scene file keeps where its data came from."""
        out: dict[str, str | float] = {"csv_layout": self.layout, "csv_axes": self.axes}
        out["csv_units_m"] = self.units
        if self.origin is not None:
            out["origin_lat"], out["origin_lon"] = self.origin
        return out


def boxes_from_csv(
    path: str | os.PathLike[str],
    *,
    columns: Mapping[str, str] | None = None,
    layout: CsvLayout | None = None,
    units: float | str = 1.0,
    axes: str = "x,y,z",
    yaw_degrees: bool = False,
) -> tuple[Box, ...]:
    """Read boxes from a CSV file, one box per data row (see :func:`read_city_csv`).

    With the defaults the header is ``x,y,z,hx,hy,hz[,yaw]`` (centre and **half** edges,
    m); the boxes returned carry full edge lengths ``size = 2 (hx, hy, hz)``.

    Raises:
        ValueError: as :func:`read_city_csv`.
    """
    return read_city_csv(
        path, columns=columns, layout=layout, units=units, axes=axes, yaw_degrees=yaw_degrees
    ).boxes


def read_city_csv(
    path: str | os.PathLike[str],
    *,
    columns: Mapping[str, str] | None = None,
    layout: CsvLayout | None = None,
    units: float | str = 1.0,
    axes: str = "x,y,z",
    yaw_degrees: bool = False,
) -> CityCsv:
    """Read a CSV of boxes as exported by games engines, GIS tools and spreadsheets.

    The header is the last line before the first all-numeric row; the lines before it are a
    *preamble*, kept as text, in which ``lat0 <deg>, lon0 <deg>`` (or ``lat=``, ``lon:``,
    ``latitude``, ``lng``) gives the data's origin. Its columns name one of three layouts
    (:data:`CSV_LAYOUTS`): centre + half edges, centre + full edges, or min + max corners,
    under any common name (:data:`CSV_ALIASES`: ``posX``, ``halfSizeX``, ``size_x``,
    ``min_x``, …, case and punctuation ignored); ``columns`` maps canonical names to the
    file's names when they are others (the file's other columns are then ignored).
    Columns may come in any order; spaces around cells, blank lines and a UTF-8
    byte-order mark are accepted.

    Conventions are stated, never guessed: ``units`` (metres per unit, or ``m``, ``cm``,
    ``mm``, ``km``, ``ft``) scales every length; ``axes`` says which of the file's axes
    becomes this project's x, y, z (x east, y north, z up), e.g. ``"x,z,y"`` for a y-up
    export (Unity), ``"y,x,-z"`` for z-down (NED), or a name of :data:`AXES_PRESETS`; the
    ``yaw`` column turns about the file's up axis, in radians (degrees with
    ``yaw_degrees``).

    Args:
        path: the CSV file.
        columns: canonical name (``x``, ``hx``, ``sx``, ``xmin``, ``yaw``, …) -> header name.
        layout: the layout to read (default: the one the header names).
        units: metres per unit of the file, or a unit name.
        axes: the axis mapping, ``"x,y,z"`` (none) or a permutation with signs.
        yaw_degrees: the ``yaw`` column is in degrees.

    Returns:
        The boxes and what was read (:class:`CityCsv`).

    Raises:
        ValueError: unreadable file, no header, missing / unknown / repeated column, a row
            with the wrong number of fields, a value that is not a finite number, an edge
            ≤ 0 (or max ≤ min), a bad ``units`` / ``axes`` / ``columns``, or no data rows;
            ``"<file>:<line>: column '<name>': <what is wrong>"``.
    """
    path = Path(path)
    scale = _units(units)
    perm, signs, axes_text = _axes(axes)
    try:
        with path.open(encoding="utf-8-sig", newline="") as fh:
            reader = csv.reader(fh, strict=True)
            rows: list[tuple[int, list[str]]] = []
            try:
                for row in reader:
                    if row and any(cell.strip() for cell in row):
                        rows.append((reader.line_num, row))
            except csv.Error as exc:
                raise ValueError(f"{path}:{reader.line_num}: malformed CSV: {exc}") from exc
    except OSError as exc:
        raise ValueError(f"{path}: cannot read file ({exc.strerror})") from exc
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text ({exc.reason})") from exc
    if not rows:
        raise ValueError(f"{path}: empty file; expected the header {','.join(CSV_COLUMNS)}")
    header_at = None
    for k, (line, row) in enumerate(rows[:HEADER_SEARCH]):
        if _numeric(row):
            break
        try:
            resolved = _resolve_header(path, line, [c.strip() for c in row], columns, layout)
        except ValueError:
            continue
        header_at = k
        break
    if header_at is None:  # report what is wrong with the likeliest header
        first_data = next((k for k, (_, row) in enumerate(rows) if _numeric(row)), len(rows))
        if first_data == 0:
            raise ValueError(
                f"{path}:{rows[0][0]}: a data row before any header; the header names the "
                f"columns, e.g. {','.join(CSV_COLUMNS)}"
            )
        line, row = rows[first_data - 1]
        _resolve_header(path, line, [c.strip() for c in row], columns, layout)  # raises
        raise AssertionError("unreachable")  # pragma: no cover
    first_data = header_at + 1
    header_row = rows[header_at][1]
    header = [cell.strip() for cell in header_row]
    preamble = tuple(",".join(row).strip() for _, row in rows[:header_at])
    kind, mapping, ignored = resolved
    index = {canon: header.index(name) for canon, name in mapping.items()}
    data = rows[first_data:]
    if not data:
        raise ValueError(f"{path}: no data rows after the header")
    values = np.empty((len(data), len(index)))
    names = list(index)
    for r, (line, row) in enumerate(data):
        if len(row) != len(header):
            raise ValueError(
                f"{path}:{line}: expected {len(header)} fields ({','.join(header)}), got {len(row)}"
            )
        for c, canon in enumerate(names):
            values[r, c] = _cell(path, line, mapping[canon], row[index[canon]])
    col = {canon: values[:, c] for c, canon in enumerate(names)}
    boxes = _boxes(path, data, kind, col, mapping, header, scale, perm, signs, yaw_degrees)
    origin = _origin(preamble)
    return CityCsv(
        boxes=boxes, layout=kind, columns=dict(mapping), ignored=tuple(ignored),
        preamble=preamble, origin=origin, units=scale, axes=axes_text,
    )  # fmt: skip


def _numeric(row: Sequence[str]) -> bool:
    cells = [c.strip() for c in row]
    if not any(cells):
        return False
    try:
        for c in cells:
            if c:
                float(c)
    except ValueError:
        return False
    return True


def _normal(name: str) -> str:
    return re.sub(r"[^a-z0-9]", "", name.lower())


def _resolve_header(
    path: Path,
    line: int,
    header: Sequence[str],
    columns: Mapping[str, str] | None,
    layout: CsvLayout | None,
) -> tuple[CsvLayout, dict[str, str], list[str]]:
    """(layout, canonical -> header name, ignored header names) of a header row."""
    seen: set[str] = set()
    for name in header:
        if name in seen:
            raise ValueError(f"{path}:{line}: column {name!r} appears twice")
        seen.add(name)
    if layout is not None and layout not in CSV_LAYOUTS:
        raise ValueError(f"layout: {layout!r} unknown; known: {', '.join(CSV_LAYOUTS)}")
    known = {c for cols in CSV_LAYOUTS.values() for c in cols} | set(CSV_OPTIONAL_COLUMNS)
    if columns:
        for canon, name in columns.items():
            if canon not in known:
                raise ValueError(
                    f"columns: {canon!r} is no column of a layout; known: "
                    f"{', '.join(sorted(known))}"
                )
            if name not in header:
                raise ValueError(
                    f"{path}:{line}: columns: {canon}={name}: no column {name!r} in the header "
                    f"({','.join(header)})"
                )
    # canonical name of each header cell: the explicit mapping first, then the aliases
    explicit = {name: canon for canon, name in (columns or {}).items()}
    canon_of: dict[str, str] = {}
    for name in header:
        if name in explicit:
            canon_of[name] = explicit[name]
            continue
        key = _normal(name)
        for canon, aliases in CSV_ALIASES.items():
            if key in aliases and canon not in explicit.values():
                canon_of[name] = canon
                break
    found: dict[str, str] = {}
    for name, canon in canon_of.items():
        if canon in found:
            raise ValueError(
                f"{path}:{line}: columns {found[canon]!r} and {name!r} both mean {canon!r}; "
                f"say which with columns={{'{canon}': ...}}"
            )
        found[canon] = name
    if layout is None:
        # the layout whose columns the header holds most of (the default one on a tie)
        names: tuple[CsvLayout, ...] = ("center_half", "center_size", "corners")
        kind: CsvLayout = max(names, key=lambda k: sum(c in found for c in CSV_LAYOUTS[k]))
    else:
        kind = layout
    wanted = (*CSV_LAYOUTS[kind], *(CSV_OPTIONAL_COLUMNS if kind != "corners" else ()))
    expect = ",".join(CSV_LAYOUTS[kind])
    optional = "" if kind == "corners" else f" (optionally {','.join(CSV_OPTIONAL_COLUMNS)})"
    ignored = [name for name in header if canon_of.get(name) not in wanted]
    if ignored and not columns:
        raise ValueError(
            f"{path}:{line}: unknown column {ignored[0]!r}; expected {expect}"
            + (f" and optionally {','.join(CSV_OPTIONAL_COLUMNS)}" if optional else "")
        )
    missing = [c for c in CSV_LAYOUTS[kind] if c not in found]
    if missing:
        raise ValueError(
            f"{path}:{line}: missing column(s) {','.join(missing)}; the header must name "
            f"{expect}{optional}"
        )
    mapping = {c: found[c] for c in wanted if c in found}
    return kind, mapping, ignored


def _units(units: float | str) -> float:
    if isinstance(units, str):
        if units not in LENGTH_UNITS:
            raise ValueError(f"units: {units!r} unknown; known: {', '.join(LENGTH_UNITS)}")
        return LENGTH_UNITS[units]
    if isinstance(units, bool) or not (math.isfinite(units) and units > 0):
        raise ValueError(f"units: expected metres per unit > 0 or a unit name, got {units!r}")
    return float(units)


def _axes(axes: str) -> tuple[tuple[int, int, int], tuple[float, float, float], str]:
    """(source axis of world x, y, z; their signs; the mapping as text) of an axes string."""
    text = AXES_PRESETS.get(axes, axes)
    parts = [p.strip().lower() for p in text.split(",")]
    ok = len(parts) == 3 and all(p.lstrip("+-") in ("x", "y", "z") for p in parts)
    src = [("xyz".index(p.lstrip("+-")) if ok else -1) for p in parts]
    if not ok or sorted(src) != [0, 1, 2]:
        raise ValueError(
            f"axes: {axes!r} is not a mapping of the file's axes to x,y,z such as x,y,z, "
            f"x,z,y or y,x,-z (or one of {', '.join(AXES_PRESETS)})"
        )
    signs = tuple(-1.0 if p.startswith("-") else 1.0 for p in parts)
    return (src[0], src[1], src[2]), (signs[0], signs[1], signs[2]), ",".join(parts)


def _boxes(
    path: Path,
    data: Sequence[tuple[int, list[str]]],
    kind: CsvLayout,
    col: Mapping[str, FloatArray],
    mapping: Mapping[str, str],
    header: Sequence[str],
    scale: float,
    perm: tuple[int, int, int],
    signs: tuple[float, float, float],
    yaw_degrees: bool,
) -> tuple[Box, ...]:
    """The boxes of the rows, in metres and this project's axes."""
    if kind == "corners":
        lo = np.column_stack([col[f"{a}min"] for a in "xyz"])
        hi = np.column_stack([col[f"{a}max"] for a in "xyz"])
        bad = np.argwhere(hi <= lo)
        if len(bad):
            r, k = (int(v) for v in bad[0])
            a = "xyz"[k]
            raise ValueError(
                f"{path}:{data[r][0]}: column {mapping[a + 'max']!r}: max must exceed min "
                f"({mapping[a + 'min']!r}), got {hi[r, k]:g} ≤ {lo[r, k]:g}"
            )
        centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    else:
        centre = np.column_stack([col[a] for a in "xyz"])
        names = ("hx", "hy", "hz") if kind == "center_half" else ("sx", "sy", "sz")
        half = np.column_stack([col[n] for n in names])
        what = "half-size" if kind == "center_half" else "size"
        bad = np.argwhere(half <= 0.0)
        if len(bad):
            r, k = (int(v) for v in bad[0])
            name = mapping[names[k]]
            cell = data[r][1][header.index(name)]
            raise ValueError(
                f"{path}:{data[r][0]}: column {name!r}: {what} must be > 0, got {cell.strip()}"
            )
        if kind == "center_size":
            half = 0.5 * half
    yaw = col.get("yaw", np.zeros(len(centre)))
    if yaw_degrees:
        yaw = np.radians(yaw)
    centre, half, yaw = _to_world(centre * scale, half * scale, yaw, perm, signs)
    return tuple(
        Box(
            center=(float(c[0]) + 0.0, float(c[1]) + 0.0, float(c[2]) + 0.0),
            size=(2.0 * float(h[0]), 2.0 * float(h[1]), 2.0 * float(h[2])),
            yaw=float(w) + 0.0,
        )
        for c, h, w in zip(centre, half, yaw, strict=True)
    )


def _to_world(
    centre: FloatArray,
    half: FloatArray,
    yaw: FloatArray,
    perm: tuple[int, int, int],
    signs: tuple[float, float, float],
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Boxes given in the file's axes (centre, half edges along its axes, yaw about the axis
    that becomes our z) in this project's axes: (N, 3) centres, (N, 3) half edges along the
    box's own axes, (N,) yaw about +z, rad."""
    sign = np.asarray(signs)
    world_centre = centre[:, list(perm)] * sign
    if perm == (0, 1, 2) and signs == (1.0, 1.0, 1.0):
        return world_centre, half, yaw
    up = perm[2]
    a, b = (up + 1) % 3, (up + 2) % 3  # the file's rotation about `up` turns a towards b
    d_a = np.zeros_like(centre)
    d_a[:, a], d_a[:, b] = np.cos(yaw), np.sin(yaw)
    world_a = d_a[:, list(perm)] * sign
    world_yaw = np.arctan2(world_a[:, 1], world_a[:, 0])
    world_half = half[:, [a, b, up]]
    # a box is the same turned by π: keep yaw in (-π/2, π/2], and 0 for a box along the axes
    world_yaw = np.where(world_yaw > 0.5 * np.pi + 1e-12, world_yaw - np.pi, world_yaw)
    world_yaw = np.where(world_yaw <= -0.5 * np.pi + 1e-12, world_yaw + np.pi, world_yaw)
    quarter = np.abs(world_yaw - 0.5 * np.pi) < 1e-12
    world_half[quarter] = world_half[quarter][:, [1, 0, 2]]
    world_yaw = np.where(quarter | (np.abs(world_yaw) < 1e-12), 0.0, world_yaw)
    return world_centre, world_half, world_yaw


def _origin(preamble: Sequence[str]) -> tuple[float, float] | None:
    """``(lat, lon)`` from preamble lines like ``lat0 40.7128, lon0 -74.0060``, or None."""
    text = "\n".join(preamble)
    lat, lon = _ORIGIN["lat"].search(text), _ORIGIN["lon"].search(text)
    if lat is None or lon is None:
        return None
    values = float(lat.group(1)), float(lon.group(1))
    if not (-90.0 <= values[0] <= 90.0 and -180.0 <= values[1] <= 360.0):
        return None
    return values


def _cell(path: Path, line: int, column: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(
            f"{path}:{line}: column {column!r}: expected a number, got {text.strip()!r}"
        ) from None
    if not math.isfinite(value):
        raise ValueError(
            f"{path}:{line}: column {column!r}: expected a finite number, got {text.strip()!r}"
        )
    return value


def meshes_from_folder(
    folder: str | os.PathLike[str], scale: Sequence[float] = (1.0, 1.0, 1.0)
) -> tuple[Mesh, ...]:
    """Every Wavefront ``.obj`` file in ``folder`` (not its subfolders), sorted by name.

    Each mesh is read once to check that it is usable. Vertex coordinates are taken as world
    coordinates (``position = 0``), multiplied by ``scale``.

    Args:
        folder: the directory.
        scale: (3,) scale applied to every mesh (e.g. 0.01 for centimetre models), > 0.

    Returns:
        One :class:`~uav_env.scenario.scene.Mesh` per file, with absolute paths.

    Raises:
        ValueError: the folder does not exist or holds no ``.obj`` file, a scale entry is
            not a finite number > 0, or a mesh is unreadable (naming the file and line).
    """
    folder = Path(folder)
    scale_vec = _scale(scale)
    if not folder.is_dir():
        raise ValueError(f"{folder}: not a directory")
    files = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() == ".obj")
    if not files:
        raise ValueError(f"{folder}: no .obj files in this folder")
    meshes = []
    for file in files:
        path = Path(os.path.abspath(file))
        read_obj_vertices_faces(str(path))  # raises ValueError naming the file and line
        meshes.append(Mesh(path=path, scale=scale_vec))
    return tuple(meshes)


def _scale(scale: Sequence[float]) -> Vec3:
    values = tuple(scale)
    if len(values) != 3 or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0
        for v in values
    ):
        raise ValueError(f"scale: expected 3 finite numbers > 0, got {list(values)!r}")
    return (float(values[0]), float(values[1]), float(values[2]))


def scene_from_city_data(
    name: str,
    bounds_min: Sequence[float],
    bounds_max: Sequence[float],
    start: Sequence[float],
    goal: Sequence[float],
    formation: Formation,
    boxes_csv: str | os.PathLike[str] | None = None,
    mesh_folder: str | os.PathLike[str] | None = None,
    *,
    mesh_scale: Sequence[float] = (1.0, 1.0, 1.0),
    checks: SceneChecks | None = None,
) -> Scene:
    """A validated static scene from city data: boxes from a CSV and/or meshes from a folder.

    Args:
        name: the scene's name.
        bounds_min: (3,) lower corner of the map box, m.
        bounds_max: (3,) upper corner of the map box, m.
        start: (3,) leader start, m.
        goal: (3,) leader goal, m.
        formation: the UAVs' initial positions and offsets.
        boxes_csv: CSV of boxes (:func:`boxes_from_csv`).
        mesh_folder: folder of ``.obj`` meshes (:func:`meshes_from_folder`).
        mesh_scale: (3,) scale of every mesh.
        checks: placement-check thresholds of the validation.

    Returns:
        The scene (boxes first, then meshes); pass it to
        :func:`~uav_env.scenario.io.save_scene` to get an editable scene file.

    Raises:
        ValueError: any importer error, or a validation error of
            :func:`~uav_env.scenario.io.scene_from_dict` (e.g. the start inside a building,
            reported as ``static[<i>]``: boxes are numbered first, then meshes).
    """
    static: list[StaticShape] = []
    if boxes_csv is not None:
        static.extend(boxes_from_csv(boxes_csv))
    if mesh_folder is not None:
        static.extend(meshes_from_folder(mesh_folder, mesh_scale))
    scene = Scene(
        name=name,
        bounds_min=_vec(bounds_min),
        bounds_max=_vec(bounds_max),
        start=_vec(start),
        goal=_vec(goal),
        formation=formation,
        static=tuple(static),
    )
    return validate_scene(scene, checks=checks)


def _vec(values: Sequence[float]) -> Vec3:
    """Pass-through to the validator, which reports wrong lengths and types by field name."""
    return tuple(values)  # type: ignore[return-value]


__all__ = [
    "CSV_COLUMNS",
    "CSV_OPTIONAL_COLUMNS",
    "boxes_from_csv",
    "meshes_from_folder",
    "scene_from_city_data",
]
