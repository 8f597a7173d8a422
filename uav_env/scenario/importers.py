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
from collections.abc import Sequence
from pathlib import Path

from uav_env.scenario.io import SceneChecks, validate_scene
from uav_env.scenario.scene import Box, Formation, Mesh, Scene, StaticShape, Vec3
from uav_env.sim.geometry import read_obj_vertices_faces

CSV_COLUMNS = ("x", "y", "z", "hx", "hy", "hz")
"""Required CSV columns: box centre (x, y, z) and half edge lengths (hx, hy, hz), m."""
CSV_OPTIONAL_COLUMNS = ("yaw",)
"""Optional CSV column: rotation about +z, rad (0 when absent)."""


def boxes_from_csv(path: str | os.PathLike[str]) -> tuple[Box, ...]:
    """Read boxes from a CSV file: header ``x,y,z,hx,hy,hz[,yaw]``, one box per row.

    Columns may come in any order; surrounding spaces are ignored, blank lines skipped and a
    UTF-8 byte-order mark (as spreadsheets write) accepted. ``hx, hy, hz`` are **half** edge
    lengths (m); the boxes returned carry full edge lengths ``size = 2 (hx, hy, hz)``.

    Args:
        path: the CSV file.

    Returns:
        One :class:`~uav_env.scenario.scene.Box` per data row, in file order.

    Raises:
        ValueError: unreadable file, missing / unknown / repeated column, a row with the
            wrong number of fields, a value that is not a finite number, a half-size ≤ 0, or
            no data rows; ``"<file>:<line>: column '<name>': <what is wrong>"``.
    """
    path = Path(path)
    try:
        with path.open(encoding="utf-8-sig", newline="") as fh:
            reader = csv.reader(fh, strict=True)
            try:
                return _read_boxes(path, reader)
            except csv.Error as exc:
                raise ValueError(f"{path}:{reader.line_num}: malformed CSV: {exc}") from exc
    except OSError as exc:
        raise ValueError(f"{path}: cannot read file ({exc.strerror})") from exc
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text ({exc.reason})") from exc


def _read_boxes(path: Path, reader: csv.Reader) -> tuple[Box, ...]:  # type: ignore[name-defined]
    header: list[str] | None = None
    boxes: list[Box] = []
    for row in reader:
        if not row or all(not cell.strip() for cell in row):
            continue
        line = reader.line_num
        if header is None:
            header = [cell.strip() for cell in row]
            _check_header(path, line, header)
            continue
        if len(row) != len(header):
            raise ValueError(
                f"{path}:{line}: expected {len(header)} fields ({','.join(header)}), got {len(row)}"
            )
        values = {
            name: _cell(path, line, name, cell) for name, cell in zip(header, row, strict=True)
        }
        for name in ("hx", "hy", "hz"):
            if values[name] <= 0.0:
                raise ValueError(
                    f"{path}:{line}: column {name!r}: half-size must be > 0, "
                    f"got {row[header.index(name)].strip()}"
                )
        boxes.append(
            Box(
                center=(values["x"], values["y"], values["z"]),
                size=(2.0 * values["hx"], 2.0 * values["hy"], 2.0 * values["hz"]),
                yaw=values.get("yaw", 0.0),
            )
        )
    if header is None:
        raise ValueError(f"{path}: empty file; expected the header {','.join(CSV_COLUMNS)}")
    if not boxes:
        raise ValueError(f"{path}: no data rows after the header")
    return tuple(boxes)


def _check_header(path: Path, line: int, header: Sequence[str]) -> None:
    allowed = (*CSV_COLUMNS, *CSV_OPTIONAL_COLUMNS)
    seen: set[str] = set()
    for name in header:
        if name not in allowed:
            raise ValueError(
                f"{path}:{line}: unknown column {name!r}; expected {','.join(CSV_COLUMNS)} "
                f"and optionally {','.join(CSV_OPTIONAL_COLUMNS)}"
            )
        if name in seen:
            raise ValueError(f"{path}:{line}: column {name!r} appears twice")
        seen.add(name)
    missing = [name for name in CSV_COLUMNS if name not in seen]
    if missing:
        raise ValueError(
            f"{path}:{line}: missing column(s) {','.join(missing)}; the header must name "
            f"{','.join(CSV_COLUMNS)} (optionally {','.join(CSV_OPTIONAL_COLUMNS)})"
        )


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
