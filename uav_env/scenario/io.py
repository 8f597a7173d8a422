"""Scene files: the YAML/JSON format, its validator, the writer and the shipped scenes.

A scene file is a mapping (YAML or JSON, same structure)::

    name: paper_urban
    bounds: {min: [0, 0, 0], max: [150, 60, 20]}
    start: [2, 30, 5]
    goal: [145, 30, 5]
    formation:
      positions: [[2, 30, 5], [2, 32, 5], [2, 28, 5]]
      offsets: [[0, 0, 0], [-2, 2, 0], [-2, -2, 0]]
    static:
      - {type: box, center: [20, 30, 10], size: [8, 8, 20], yaw: 0.3}
      - {type: cylinder, center: [40, 20, 3], radius: 0.4, height: 6}
      - {type: mesh, path: meshes/block.obj, scale: [1, 1, 1], position: [60, 10, 0]}
    dynamic:
      - {type: cylinder, center: [82.8, 65, 10], radius: 3, height: 20, velocity: [0, -0.325, 0]}

The complete reference (every field, unit, default and error message) is
``docs/scene-format.md``. The validator is :func:`scene_from_dict` (in
:mod:`uav_env.scenario.parse`; writing is :mod:`uav_env.scenario.write`): anything it accepts is
a well-formed :class:`~uav_env.scenario.scene.Scene` whose start, goal and formation positions
are inside the map bounds and clear of every obstacle at t = 0. Every error is a
``ValueError`` whose message starts with the file, then the section, obstacle index and field,
e.g. ``scenes/x.yaml: static[3].size: all entries must be > 0, got [2, -1, 4]``.

Files are read with :func:`uav_env.config.read_mapping` (a safe YAML loader or ``json.loads``:
no object construction).
All coordinates are metres in the world frame (x east, y north, z up); angles are radians.
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import numpy.typing as npt

from uav_env.config import read_mapping
from uav_env.scenario.parse import FORMAT_VERSION, SceneChecks, build_scene, scene_from_dict
from uav_env.scenario.scene import Scene
from uav_env.scenario.write import scene_text, scene_to_dict

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

DATA_DIR = Path(__file__).resolve().parent / "data"
"""Directory of the shipped scenes (``<name>.yaml``)."""

SCENE_SUFFIXES = (".yaml", ".yml", ".json")


def load_scene(path: str | os.PathLike[str], *, checks: SceneChecks | None = None) -> Scene:
    """Read and validate a scene file (YAML by ``.yaml``/``.yml``, JSON by ``.json``).

    Mesh paths in the file are relative to the file's directory. The scene's ``name``
    defaults to the file stem and its ``source`` is the file's absolute path.

    Args:
        path: the scene file.
        checks: placement-check thresholds (default :class:`SceneChecks`).

    Returns:
        The validated scene.

    Raises:
        ValueError: the file is missing or unreadable, has bad syntax, a duplicate key, a top
            level that is not a mapping, or fails validation; the message names the file,
            then the section, index and field.
    """
    path = Path(path)
    data = read_mapping(path)
    return build_scene(
        data,
        label=str(path),
        source=Path(os.path.abspath(path)),
        base_dir=Path(os.path.abspath(path.parent)),
        checks=checks or SceneChecks(),
    )


def validate_scene(
    scene: Scene,
    *,
    checks: SceneChecks | None = None,
    meshes: Mapping[Path, tuple[FloatArray, IntArray]] | None = None,
) -> Scene:
    """Run the checks of :func:`scene_from_dict` on a Scene built in code.

    The same rules and messages as a scene file: call it wherever a Scene enters (a
    generator's output, a Scene handed to the env). Mesh files are read again (so a mesh
    edited since is checked as it is now); with ``checks.confine_meshes`` they must lie in
    the folder of ``scene.source`` (else of the current directory).

    Args:
        scene: the scene.
        checks: the checks (default :class:`SceneChecks`).
        meshes: meshes the caller has read already and will use
            (:func:`~uav_env.sim.geometry.read_obj_vertices_faces`), by absolute path: they
            are checked as given instead of being read again.

    Returns:
        An equal scene (numbers as floats, mesh paths absolute).

    Raises:
        ValueError: as :func:`scene_from_dict`, naming ``scene.source`` or ``scene <name>``.
    """
    label = str(scene.source) if scene.source is not None else f"scene {scene.name!r}"
    return build_scene(
        scene_to_dict(scene),
        label=label,
        source=scene.source,
        base_dir=Path(os.path.abspath(scene.source.parent if scene.source else Path.cwd())),
        checks=checks or SceneChecks(),
        meshes=meshes,
    )


def list_scenes() -> list[str]:
    """Names of the shipped scenes (the ``.yaml`` files in :data:`DATA_DIR`), sorted."""
    if not DATA_DIR.is_dir():
        return []
    return sorted(p.stem for p in DATA_DIR.glob("*.yaml") if p.is_file())


def get_scene(name_or_path: str | os.PathLike[str], *, checks: SceneChecks | None = None) -> Scene:
    """A shipped scene by name (``"paper_urban"``) or any scene file by path.

    A :class:`~pathlib.Path`, or a string with a directory separator or a ``.yaml``,
    ``.yml`` or ``.json`` suffix, is a path; any other string is a shipped scene's name.

    Raises:
        ValueError: unknown name (the message lists the shipped scenes) or any error of
            :func:`load_scene`.
    """
    text = os.fspath(name_or_path)
    is_path = (
        not isinstance(name_or_path, str)
        or "/" in text
        or os.sep in text
        or Path(text).suffix.lower() in SCENE_SUFFIXES
    )
    if is_path:
        return load_scene(text, checks=checks)
    names = list_scenes()
    if text not in names:
        close = difflib.get_close_matches(text, names, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        shipped = ", ".join(names) if names else "none"
        raise ValueError(f"unknown scene {text!r}{hint}; shipped scenes: {shipped}")
    return load_scene(DATA_DIR / f"{text}.yaml", checks=checks)


def save_scene(
    scene: Scene, path: str | os.PathLike[str], *, checks: SceneChecks | None = None
) -> Path:
    """Validate ``scene`` and write it to a YAML (``.yaml``/``.yml``) or JSON (``.json``) file.

    Only what :func:`load_scene` reads back is written: the scene is checked first
    (:func:`validate_scene`) and nothing, not even the folder, is created when it fails.
    Mesh paths are written relative to the file's directory when possible, so a scene
    folder can be moved as a whole. ``load_scene(save_scene(s, p)) == s``.

    Args:
        scene: the scene.
        path: the file to write (its folder is created if missing).
        checks: the checks it must pass (default :class:`SceneChecks`).

    Returns:
        The path written.

    Raises:
        ValueError: unknown extension, or the scene fails :func:`validate_scene`.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SCENE_SUFFIXES:
        raise ValueError(f"{path}: unknown extension {suffix!r} (use .yaml, .yml or .json)")
    valid = validate_scene(scene, checks=checks)
    text = scene_text(valid, as_json=suffix == ".json", base_dir=Path(os.path.abspath(path.parent)))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


__all__ = [
    "DATA_DIR",
    "FORMAT_VERSION",
    "SCENE_SUFFIXES",
    "SceneChecks",
    "get_scene",
    "list_scenes",
    "load_scene",
    "save_scene",
    "scene_from_dict",
    "scene_to_dict",
    "validate_scene",
]
