"""Scenes: data types, file format, shipped scenes, generators and importers.

Load a shipped scene by name or any scene file by path::

    from uav_env.scenario import get_scene, list_scenes, load_scene, save_scene

    list_scenes()                      # ['paper_urban', ...]
    scene = get_scene("paper_urban")   # or get_scene("my_scenes/block.yaml")

The file format is documented in ``docs/scene-format.md``.
"""

from __future__ import annotations

from uav_env.scenario.importers import boxes_from_csv, meshes_from_folder, scene_from_city_data
from uav_env.scenario.io import (
    DATA_DIR,
    FORMAT_VERSION,
    SceneChecks,
    get_scene,
    list_scenes,
    load_scene,
    save_scene,
    scene_from_dict,
    scene_to_dict,
    validate_scene,
)
from uav_env.scenario.scene import (
    Box,
    Cylinder,
    DynamicObstacle,
    Formation,
    Mesh,
    Scene,
)

__all__ = [
    "DATA_DIR",
    "FORMAT_VERSION",
    "Box",
    "Cylinder",
    "DynamicObstacle",
    "Formation",
    "Mesh",
    "Scene",
    "SceneChecks",
    "boxes_from_csv",
    "get_scene",
    "list_scenes",
    "load_scene",
    "meshes_from_folder",
    "save_scene",
    "scene_from_city_data",
    "scene_from_dict",
    "scene_to_dict",
    "validate_scene",
]
