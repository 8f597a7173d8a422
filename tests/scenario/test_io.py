"""Scene files: parsing, validation errors (one test per kind), writing and shipped scenes."""

from __future__ import annotations

import copy
import json
import math
import re
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from uav_env.scenario import io
from uav_env.scenario.io import (
    SceneChecks,
    get_scene,
    list_scenes,
    load_scene,
    save_scene,
    scene_from_dict,
    scene_to_dict,
    validate_scene,
)
from uav_env.scenario.scene import Box, Cylinder, DynamicObstacle, Formation, Mesh, Scene
from uav_env.sim.geometry import mesh_signed_distance, point_triangle_distances

DATA = Path(__file__).resolve().parent / "data"
CUBE = DATA / "unit_cube.obj"
SRC = Path("scenes/x.yaml")  # the label errors must start with


def base() -> dict[str, Any]:
    """A valid scene mapping with one obstacle of every kind and motion."""
    return {
        "name": "demo",
        "bounds": {"min": [0, 0, 0], "max": [150, 60, 20]},
        "start": [2, 30, 5],
        "goal": [145, 30, 5],
        "formation": {
            "positions": [[2, 30, 5], [2, 32, 5], [2, 28, 5]],
            "offsets": [[0, 0, 0], [-2, 2, 0], [-2, -2, 0]],
        },
        "static": [
            {"type": "box", "center": [20, 30, 10], "size": [8, 8, 20], "yaw": 0.3},
            {"type": "cylinder", "center": [40, 20, 3], "radius": 0.4, "height": 6},
            {"type": "mesh", "path": str(CUBE), "scale": [2, 2, 2], "position": [60, 10, 1]},
        ],
        "dynamic": [
            {
                "type": "cylinder",
                "center": [82.8, 65, 10],
                "radius": 3,
                "height": 20,
                "velocity": [0, -0.325, 0],
            },
            {
                "type": "box",
                "center": [50, 10, 5],
                "size": [1, 1, 1],
                "velocity": [1, 0, 0],
                "motion": "bounce",
            },
            {
                "type": "cylinder",
                "center": [60, 40, 5],
                "radius": 1,
                "height": 4,
                "velocity": [1, 0, 0],
                "motion": "waypoints",
                "waypoints": [[70, 40, 5], [70, 50, 5]],
            },
        ],
    }


def fails(data: Any, message: str, **kwargs: Any) -> None:
    """scene_from_dict(data) raises ValueError with exactly ``scenes/x.yaml: <message>``."""
    with pytest.raises(ValueError) as info:
        scene_from_dict(data, source=SRC, **kwargs)
    assert str(info.value) == f"{SRC}: {message}"


def edited(edit: Callable[[dict[str, Any]], Any]) -> dict[str, Any]:
    data = copy.deepcopy(base())
    edit(data)
    return data


def write_yaml(path: Path, data: Any) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


# --------------------------------------------------------------------------------------------
# Reading valid scenes
# --------------------------------------------------------------------------------------------


def test_scene_from_dict_maps_every_field() -> None:
    scene = scene_from_dict(base(), source=SRC)
    assert scene.name == "demo"
    assert scene.bounds_min == (0.0, 0.0, 0.0) and scene.bounds_max == (150.0, 60.0, 20.0)
    assert scene.start == (2.0, 30.0, 5.0) and scene.goal == (145.0, 30.0, 5.0)
    assert all(type(x) is float for x in scene.start)
    assert scene.formation.num_uavs == 3
    assert scene.formation.offsets[2] == (-2.0, -2.0, 0.0)
    box, cyl, mesh = scene.static
    assert box == Box(center=(20.0, 30.0, 10.0), size=(8.0, 8.0, 20.0), yaw=0.3)
    assert cyl == Cylinder(center=(40.0, 20.0, 3.0), radius=0.4, height=6.0)
    assert mesh == Mesh(path=CUBE.resolve(), scale=(2.0, 2.0, 2.0), position=(60.0, 10.0, 1.0))
    linear, bounce, loop = scene.dynamic
    assert linear == DynamicObstacle(Cylinder((82.8, 65.0, 10.0), 3.0, 20.0), (0.0, -0.325, 0.0))
    assert bounce.motion == "bounce" and bounce.shape == Box((50.0, 10.0, 5.0), (1.0, 1.0, 1.0))
    assert loop.motion == "waypoints" and loop.waypoints == ((70.0, 40.0, 5.0), (70.0, 50.0, 5.0))
    assert scene.counts() == {"box": 1, "cylinder": 1, "mesh": 1, "dynamic_cylinder": 2,
                              "dynamic_box": 1}  # fmt: skip
    assert scene.source == SRC


def test_optional_fields_take_their_defaults() -> None:
    data = base()
    del data["name"]
    del data["dynamic"]
    data["static"] = [
        {"type": "box", "center": [20, 30, 10], "size": [8, 8, 20]},
        {"type": "mesh", "path": str(CUBE)},
    ]
    scene = scene_from_dict(data, source=SRC)
    assert scene.name == "x"  # the file stem
    assert scene.static[0] == Box((20.0, 30.0, 10.0), (8.0, 8.0, 20.0), yaw=0.0)
    assert scene.static[1] == Mesh(CUBE.resolve(), (1.0, 1.0, 1.0), (0.0, 0.0, 0.0))
    assert scene.dynamic == ()
    data["static"] = None  # ``static:`` with nothing under it
    assert scene_from_dict(data).static == ()
    assert scene_from_dict(data).name == "unnamed"
    data["dynamic"] = [
        {"type": "box", "center": [5, 5, 5], "size": [1, 1, 1], "velocity": [0, 0, 0]}
    ]
    assert scene_from_dict(data).dynamic[0].motion == "linear"


def test_load_scene_resolves_mesh_paths_against_the_file(tmp_path: Path) -> None:
    (tmp_path / "meshes").mkdir()
    shutil.copy(CUBE, tmp_path / "meshes" / "block.obj")
    data = base()
    data["static"][2]["path"] = "meshes/block.obj"
    del data["name"]
    path = write_yaml(tmp_path / "city.yaml", data)
    scene = load_scene(path)
    assert scene.static[2].path == tmp_path / "meshes" / "block.obj"  # type: ignore[union-attr]
    assert scene.static[2].path.is_absolute()  # type: ignore[union-attr]
    assert scene.name == "city"
    assert scene.source == path.absolute()
    # the same mapping given to scene_from_dict resolves against base_dir
    assert scene_from_dict(data, base_dir=tmp_path).static == scene.static


def test_json_reads_like_yaml(tmp_path: Path) -> None:
    data = base()
    (tmp_path / "a.json").write_text(json.dumps(data), encoding="utf-8")
    write_yaml(tmp_path / "a.yml", data)
    assert load_scene(tmp_path / "a.json") == load_scene(tmp_path / "a.yml")


def test_numpy_values_are_accepted_from_code() -> None:
    data = base()
    data["start"] = np.array([2.0, 30.0, 5.0])
    data["static"][1]["radius"] = np.float32(0.5)
    data["static"][1]["height"] = np.int64(6)
    scene = scene_from_dict(data)
    assert scene.start == (2.0, 30.0, 5.0)
    assert scene.static[1] == Cylinder((40.0, 20.0, 3.0), 0.5, 6.0)


# --------------------------------------------------------------------------------------------
# Validation errors: one test per kind
# --------------------------------------------------------------------------------------------


def test_missing_required_field() -> None:
    fails(edited(lambda d: d.pop("goal")), "goal: missing required field")
    fails(edited(lambda d: d["bounds"].pop("max")), "bounds.max: missing required field")
    fails(edited(lambda d: d["static"][0].pop("size")), "static[0].size: missing required field")
    fails(
        edited(lambda d: d["dynamic"][1].pop("velocity")),
        "dynamic[1].velocity: missing required field",
    )
    fails(
        edited(lambda d: d["static"][1].pop("type")),
        "static[1].type: missing required field (one of box, cylinder, mesh)",
    )


def test_unknown_field_suggests_the_intended_one() -> None:
    fails(
        edited(lambda d: d.update(statc=d.pop("static"))),
        "statc: unknown field (did you mean 'static'?); allowed fields: bounds, start, goal, "
        "formation, version, name, static, dynamic, metadata",
    )
    fails(
        edited(lambda d: d["static"][1].update(raduis=d["static"][1].pop("radius"))),
        "static[1].raduis: unknown field (did you mean 'radius'?); allowed fields: type, center, "
        "radius, height",
    )
    # a field of another shape is unknown too
    fails(
        edited(lambda d: d["static"][1].update(yaw=0.5)),
        "static[1].yaw: unknown field; allowed fields: type, center, radius, height",
    )


def test_motion_fields_on_a_static_obstacle_say_where_to_put_it() -> None:
    fails(
        edited(lambda d: d["static"][0].update(velocity=[1, 0, 0])),
        "static[0].velocity: static obstacles do not move; put this obstacle under 'dynamic'",
    )


def test_wrong_type() -> None:
    fails(
        edited(lambda d: d["static"][1].update(radius="abc")),
        "static[1].radius: expected a number, got a string 'abc'",
    )
    fails(
        edited(lambda d: d["static"][0].update(yaw=True)),
        "static[0].yaw: expected a number, got a boolean true",
    )
    fails(
        edited(lambda d: d.update(start="2, 30, 5")),
        "start: expected a list of 3 numbers [x, y, z], got a string '2, 30, 5'",
    )
    fails(
        edited(lambda d: d.update(formation=[[2, 30, 5]])),
        "formation: expected a mapping with fields positions, offsets, got a list [[2, 30, 5]]",
    )
    fails(
        edited(lambda d: d.update(static={"type": "box"})),
        "static: expected a list of obstacles, got a mapping {type: 'box'}",
    )
    fails(
        edited(lambda d: d["static"].__setitem__(0, [1, 2, 3])),
        "static[0]: expected a mapping with a 'type' field, got a list [1, 2, 3]",
    )
    fails(
        edited(lambda d: d["static"][2].update(path=3)),
        "static[2].path: expected a file path string, got a number 3",
    )
    fails(edited(lambda d: d.update(name=7)), "name: expected a non-empty string, got a number 7")


def test_yaml_exponents_are_numbers_as_written(tmp_path: Path) -> None:
    path = write_yaml(tmp_path / "e.yaml", base())
    text = path.read_text(encoding="utf-8")
    text = text.replace("radius: 0.4", "radius: 4e-1").replace("height: 6", "height: 6.0e0")
    path.write_text(text, encoding="utf-8")
    scene = load_scene(path)
    assert scene.static[1] == scene_from_dict(base()).static[1]


def test_a_quoted_number_gets_a_hint(tmp_path: Path) -> None:
    path = write_yaml(tmp_path / "e.yaml", base())
    text = path.read_text(encoding="utf-8").replace("radius: 0.4", "radius: '4e-1'")
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ValueError) as info:
        load_scene(path)
    assert str(info.value) == (
        f"{path}: static[1].radius: expected a number, got a string '4e-1' (write numbers "
        "without quotes)"
    )


def test_vector_of_wrong_length() -> None:
    fails(
        edited(lambda d: d["static"][0].update(center=[1, 2])),
        "static[0].center: expected 3 numbers [x, y, z], got 2: [1, 2]",
    )
    fails(
        edited(lambda d: d["formation"]["offsets"].__setitem__(1, [0, 0, 0, 0])),
        "formation.offsets[1]: expected 3 numbers [x, y, z], got 4: [0, 0, 0, 0]",
    )


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 10**400])
def test_non_finite_numbers(bad: float) -> None:
    text = "1" + "0" * 76 + "..." if isinstance(bad, int) else repr(bad)  # shortened to 80
    fails(
        edited(lambda d: d["goal"].__setitem__(1, bad)),
        f"goal[1]: expected a finite number, got {text}",
    )


def test_non_finite_numbers_from_files(tmp_path: Path) -> None:
    path = tmp_path / "n.yaml"
    write_yaml(path, base())
    path.write_text(path.read_text().replace("height: 6", "height: .nan"), encoding="utf-8")
    with pytest.raises(ValueError, match=r"static\[1\]\.height: expected a finite number, got nan"):
        load_scene(path)
    path = tmp_path / "n.json"
    path.write_text(json.dumps(base()).replace('"yaw": 0.3', '"yaw": Infinity'), encoding="utf-8")
    with pytest.raises(ValueError, match=r"n\.json: static\[0\]\.yaw: expected a finite number"):
        load_scene(path)


def test_non_positive_sizes() -> None:
    fails(
        edited(lambda d: d["static"][0].update(size=[2, -1, 4])),
        "static[0].size: all entries must be > 0, got [2, -1, 4]",
    )
    fails(
        edited(lambda d: d["static"][1].update(radius=0)),
        "static[1].radius: must be > 0, got 0",
    )
    fails(
        edited(lambda d: d["dynamic"][0].update(height=-20.0)),
        "dynamic[0].height: must be > 0, got -20",
    )
    fails(
        edited(lambda d: d["static"][2].update(scale=[1, 0, 1])),
        "static[2].scale: all entries must be > 0, got [1, 0, 1]",
    )


def test_unknown_obstacle_type() -> None:
    fails(
        edited(lambda d: d["static"][0].update(type="Box")),
        "static[0].type: unknown obstacle type 'Box' (did you mean 'box'?); one of box, "
        "cylinder, mesh",
    )
    fails(
        edited(lambda d: d["static"][0].update(type="sphere")),
        "static[0].type: unknown obstacle type 'sphere'; one of box, cylinder, mesh",
    )
    fails(
        edited(lambda d: d["dynamic"][0].update(type="mesh")),
        "dynamic[0].type: a mesh cannot move; dynamic obstacles are box or cylinder",
    )


def test_unknown_motion() -> None:
    fails(
        edited(lambda d: d["dynamic"][0].update(motion="circle")),
        "dynamic[0].motion: unknown motion 'circle'; one of linear, bounce, waypoints",
    )


def test_waypoint_motion_needs_two_waypoints_and_a_speed() -> None:
    fails(
        edited(lambda d: d["dynamic"][2].update(waypoints=[[70, 40, 5]])),
        "dynamic[2].waypoints: needs at least 2 waypoints, got 1",
    )
    fails(
        edited(lambda d: d["dynamic"][2].pop("waypoints")),
        "dynamic[2].waypoints: missing required field (motion is 'waypoints')",
    )
    fails(
        edited(lambda d: d["dynamic"][2].update(velocity=[0, 0, 0])),
        "dynamic[2].velocity: is [0, 0, 0], but motion 'waypoints' moves at the speed ‖velocity‖",
    )
    fails(
        edited(lambda d: d["dynamic"][2].update(waypoints=[[60, 40, 5], [60, 40, 5]])),
        "dynamic[2].waypoints: every waypoint equals the centre: the loop centre → waypoints → "
        "centre has zero length",
    )
    fails(
        edited(lambda d: d["dynamic"][0].update(waypoints=[[1, 2, 3], [4, 5, 6]])),
        "dynamic[0].waypoints: only used with motion 'waypoints' (motion is 'linear')",
    )


def test_bounce_obstacle_must_start_inside_the_bounds() -> None:
    fails(
        edited(lambda d: d["dynamic"][1].update(center=[50, 70, 5])),
        "dynamic[1].center: [50, 70, 5] is outside the bounds [0, 0, 0] – [150, 60, 20] "
        "(y = 70 not in [0, 60]); a 'bounce' obstacle must start with its centre inside the "
        "bounds",
    )


def test_bounds_max_must_exceed_min() -> None:
    fails(
        edited(lambda d: d["bounds"].update(max=[150, 0, 20])),
        "bounds: max must exceed min on every axis, got min [0, 0, 0], max [150, 0, 20] (axis y)",
    )


def test_start_goal_and_formation_outside_the_bounds() -> None:
    fails(
        edited(lambda d: d.update(start=[-1, 30, 5])),
        "start: [-1, 30, 5] is outside the bounds [0, 0, 0] – [150, 60, 20] (x = -1 not in "
        "[0, 150])",
    )
    fails(
        edited(lambda d: d.update(goal=[145, 30, 20.5])),
        "goal: [145, 30, 20.5] is outside the bounds [0, 0, 0] – [150, 60, 20] (z = 20.5 not "
        "in [0, 20])",
    )
    fails(
        edited(lambda d: d["formation"]["positions"].__setitem__(2, [2, 61, 5])),
        "formation.positions[2]: [2, 61, 5] is outside the bounds [0, 0, 0] – [150, 60, 20] "
        "(y = 61 not in [0, 60])",
    )
    # the bounds are closed: a point on the boundary is inside
    assert scene_from_dict(edited(lambda d: d.update(goal=[150, 60, 20]))).goal[0] == 150.0


def test_points_inside_or_touching_static_obstacles() -> None:
    # box centre (20, 30, 10), size (8, 8, 20), yaw 0.3: its centre is 4 m deep
    fails(
        edited(lambda d: d.update(start=[20, 30, 10])),
        "start: [20, 30, 10] is inside static[0] (box): signed distance -4 m",
    )
    # the goal on the axis of the cylinder (40, 20, 3), r 0.4, h 6: 0.4 m deep
    fails(
        edited(lambda d: d.update(goal=[40, 20, 2])),
        "goal: [40, 20, 2] is inside static[1] (cylinder): signed distance -0.4 m",
    )
    # on the cylinder's top face: touching
    fails(
        edited(lambda d: d["formation"]["positions"].__setitem__(1, [40, 20, 6])),
        "formation.positions[1]: [40, 20, 6] touches static[1] (cylinder): distance 0 m",
    )


def test_yaw_is_used_by_the_containment_check() -> None:
    # a 10 × 1 × 20 slab at (20, 30, 10) yawed 90°: it spans y 25..35 and x 19.5..20.5
    slab = {"type": "box", "center": [20, 30, 10], "size": [10, 1, 20], "yaw": math.pi / 2}
    fails(
        edited(lambda d: d.update(static=[slab], start=[20, 34, 5])),
        "start: [20, 34, 5] is inside static[0] (box): signed distance -0.5 m",
    )
    # the unrotated slab would contain (24, 30, 5) instead; the rotated one does not
    moved = scene_from_dict(edited(lambda d: d.update(static=[slab], start=[24, 30, 5])))
    assert moved.start == (24.0, 30.0, 5.0)


def test_points_inside_or_touching_a_mesh() -> None:
    # mesh: the unit cube scaled ×2 at (60, 10, 1): it spans x 59..61, y 9..11, z 0..2
    fails(
        edited(lambda d: d.update(goal=[60.5, 10, 1])),
        "goal: [60.5, 10, 1] is inside static[2] (mesh): signed distance -0.5 m",
    )
    fails(
        edited(lambda d: d.update(goal=[61, 10.5, 1])),
        "goal: [61, 10.5, 1] touches static[2] (mesh): distance 0 m",
    )
    assert scene_from_dict(edited(lambda d: d.update(goal=[61.01, 10, 1]))).goal[0] == 61.01


def test_points_inside_a_dynamic_obstacle_at_time_zero() -> None:
    # the bouncing box (50, 10, 5) of edge 1 m
    fails(
        edited(lambda d: d.update(goal=[50.2, 10, 5])),
        "goal: [50.2, 10, 5] is inside dynamic[1] (box at t = 0): signed distance -0.3 m",
    )


def test_min_clearance_demands_a_margin() -> None:
    # the start 0.5 m from the face x = 16.5 of a box spanning x 16.5..23.5
    box = {"type": "box", "center": [20, 30, 10], "size": [7, 8, 20]}
    data = edited(lambda d: d.update(start=[16, 30, 5], static=[box]))
    assert scene_from_dict(data).start == (16.0, 30.0, 5.0)
    fails(
        data,
        "start: [16, 30, 5] is 0.5 m from static[0] (box), closer than min_clearance = 0.8 m",
        checks=SceneChecks(min_clearance=0.8),
    )
    with pytest.raises(
        ValueError, match=r"SceneChecks\.min_clearance: -1.0 out of range, must be ≥ 0"
    ):
        SceneChecks(min_clearance=-1.0)
    with pytest.raises(ValueError, match=r"SceneChecks\.min_clearance: expected a finite number"):
        SceneChecks(min_clearance=float("inf"))


def test_formation_shape_errors() -> None:
    fails(
        edited(lambda d: d["formation"]["offsets"].pop()),
        "formation.offsets: has 2 entries but formation.positions has 3 (one offset per UAV)",
    )
    fails(
        edited(lambda d: d["formation"]["offsets"].__setitem__(0, [1, 0, 0])),
        "formation.offsets[0]: the lead UAV U1's offset must be [0, 0, 0], got [1, 0, 0]",
    )
    fails(
        edited(lambda d: d["formation"].update(positions=[], offsets=[])),
        "formation.positions: needs at least 1 UAV, got 0",
    )
    fails(
        edited(lambda d: d["formation"]["positions"].__setitem__(2, [2, 32, 5])),
        "formation.positions[2]: [2, 32, 5] coincides with formation.positions[1] (two UAVs at "
        "one point)",
    )
    fails(
        edited(lambda d: d["formation"]["offsets"].__setitem__(2, [-2, 2, 0])),
        "formation.offsets[2]: [-2, 2, 0] coincides with formation.offsets[1] (two UAVs at one "
        "point)",
    )


def test_unreadable_meshes(tmp_path: Path) -> None:
    missing = tmp_path / "nope.obj"
    with pytest.raises(ValueError) as info:
        scene_from_dict(edited(lambda d: d["static"][2].update(path=str(missing))), source=SRC)
    assert str(info.value).startswith(f"{SRC}: static[2].path: cannot use mesh '{missing}': ")
    assert "cannot read mesh" in str(info.value)

    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1\nf 1 2 3\n", encoding="utf-8")
    fails(
        edited(lambda d: d["static"][2].update(path=str(bad))),
        f"static[2].path: cannot use mesh '{bad}': {bad}:3: malformed record: vertex needs 3 "
        "coordinates",
    )
    # relative paths are resolved against the scene file's folder and shown as written
    (tmp_path / "s.yaml").write_text(
        yaml.safe_dump(edited(lambda d: d["static"][2].update(path="bad.obj"))), encoding="utf-8"
    )
    with pytest.raises(ValueError, match=r"s\.yaml: static\[2\]\.path: cannot use mesh 'bad\.obj'"):
        load_scene(tmp_path / "s.yaml")
    fails(
        edited(lambda d: d["static"][2].update(path="block.stl")),
        "static[2].path: only Wavefront .obj meshes are supported, got 'block.stl'",
    )


def test_file_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"missing\.yaml: cannot read file"):
        load_scene(tmp_path / "missing.yaml")
    bad_yaml = tmp_path / "bad.yaml"
    bad_yaml.write_text("bounds: {min: [0, 0, 0]\nstart: [1, 2, 3]\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"bad\.yaml: cannot parse"):
        load_scene(bad_yaml)
    bad_json = tmp_path / "bad.json"
    bad_json.write_text('{"bounds": {"min": [0, 0, 0]},}', encoding="utf-8")
    with pytest.raises(ValueError, match=r"bad\.json: cannot parse"):
        load_scene(bad_json)
    listed = tmp_path / "list.yaml"
    listed.write_text("- {type: box}\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"list\.yaml: top level must be a mapping, got list"):
        load_scene(listed)
    fails([1, 2], "top level must be a mapping, got a list")
    wrong = tmp_path / "scene.txt"
    wrong.write_text("{}", encoding="utf-8")
    with pytest.raises(ValueError, match=r"scene\.txt: unknown extension '\.txt'"):
        load_scene(wrong)


def test_duplicate_yaml_keys_are_rejected_with_the_line(tmp_path: Path) -> None:
    path = write_yaml(tmp_path / "dup.yaml", base())
    text = path.read_text().replace("  yaw: 0.3\n", "  yaw: 0.3\n  size: [1, 1, 1]\n", 1)
    path.write_text(text, encoding="utf-8")
    line = text.splitlines().index("  size: [1, 1, 1]") + 1
    with pytest.raises(ValueError) as info:
        load_scene(path)
    assert str(info.value) == f"{path}:{line}: duplicate key 'size'"


def test_unsupported_version() -> None:
    assert scene_from_dict(edited(lambda d: d.update(version=1))).name == "demo"
    fails(
        edited(lambda d: d.update(version=2)),
        "version: unsupported scene format version 2 (this release reads version 1)",
    )


def test_errors_without_a_source_say_scene() -> None:
    with pytest.raises(ValueError, match=r"^scene: goal: missing required field$"):
        scene_from_dict(edited(lambda d: d.pop("goal")))


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".yaml", ".yml", ".json"])
def test_round_trip(tmp_path: Path, suffix: str) -> None:
    scene = scene_from_dict(base())
    path = save_scene(scene, tmp_path / "out" / f"s{suffix}")
    again = load_scene(path)
    assert again == scene
    assert again.static[2].path == CUBE.resolve()  # type: ignore[union-attr]


def test_saved_yaml_reads_like_a_hand_written_file(tmp_path: Path) -> None:
    folder = tmp_path / "a"
    (folder / "meshes").mkdir(parents=True)
    shutil.copy(CUBE, folder / "meshes" / "block.obj")
    data = base()
    data["static"][2]["path"] = str(folder / "meshes" / "block.obj")
    scene = scene_from_dict(data)
    path = save_scene(scene, folder / "city.yaml")
    text = path.read_text(encoding="utf-8")
    assert "start: [2.0, 30.0, 5.0]\n" in text
    assert "- {type: box, center: [20.0, 30.0, 10.0], size: [8.0, 8.0, 20.0], yaw: 0.3}\n" in text
    assert "path: meshes/block.obj" in text  # relative to the file: the folder can move
    assert text.startswith("version: 1\nname: demo\n")
    # defaults are left out
    assert "motion: linear" not in text and "yaw: 0.0" not in text
    moved = tmp_path / "b"
    shutil.copytree(folder, moved)
    again = load_scene(moved / "city.yaml")
    assert again.static[2].path == moved / "meshes" / "block.obj"  # type: ignore[union-attr]


def test_scene_to_dict_is_plain_data() -> None:
    scene = scene_from_dict(base())
    data = scene_to_dict(scene)
    assert json.loads(json.dumps(data)) == data  # only lists, floats, strings
    assert data["static"][2]["path"] == CUBE.resolve().as_posix()
    assert data["dynamic"][1] == {"type": "box", "center": [50.0, 10.0, 5.0],
                                  "size": [1.0, 1.0, 1.0], "velocity": [1.0, 0.0, 0.0],
                                  "motion": "bounce"}  # fmt: skip
    rel = scene_to_dict(scene, base_dir=DATA.parent)
    assert rel["static"][2]["path"] == "data/unit_cube.obj"


finite = st.floats(allow_nan=False, allow_infinity=False)
coordinate = st.floats(-1e6, 1e6)  # any bits, but far from the corners where the UAVs are
vec = st.tuples(coordinate, coordinate, coordinate)


@settings(max_examples=60, deadline=None)
@given(
    center=vec,
    size=st.tuples(*[st.floats(1e-300, 1e3)] * 3),
    yaw=finite,
    velocity=st.tuples(finite, finite, finite),
)
def test_round_trip_keeps_floats_exactly(
    tmp_path_factory: pytest.TempPathFactory,
    center: tuple[float, float, float],
    size: tuple[float, float, float],
    yaw: float,
    velocity: tuple[float, float, float],
) -> None:
    tmp = tmp_path_factory.mktemp("rt")
    corner = (-1e7, -1e7, -1e7)
    scene = Scene(
        name="rt",
        bounds_min=corner,
        bounds_max=(1e7, 1e7, 1e7),
        start=corner,
        goal=(1e7, 1e7, 1e7),
        formation=Formation((corner,), ((0.0, 0.0, 0.0),)),
        static=(Cylinder(center, size[0], size[1]),),
        dynamic=(DynamicObstacle(Box(center, size, yaw), velocity=velocity),),
    )
    for suffix in (".yaml", ".json"):
        assert load_scene(save_scene(scene, tmp / f"s{suffix}")) == scene


def test_save_scene_rejects_unknown_extensions(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"s\.toml: unknown extension '\.toml'"):
        save_scene(scene_from_dict(base()), tmp_path / "s.toml")


def test_validate_scene_checks_scenes_built_in_code() -> None:
    scene = scene_from_dict(base())
    assert validate_scene(scene) == scene
    bad = Scene(
        name="gen",
        bounds_min=(0.0, 0.0, 0.0),
        bounds_max=(10.0, 10.0, 10.0),
        start=(5.0, 5.0, 5.0),
        goal=(9.0, 9.0, 9.0),
        formation=Formation(((1.0, 1.0, 1.0),), ((0.0, 0.0, 0.0),)),
        static=(Cylinder((5.0, 5.0, 5.0), 1.0, 2.0),),
    )
    with pytest.raises(ValueError) as info:
        validate_scene(bad)
    assert str(info.value) == (
        "scene 'gen': start: [5, 5, 5] is inside static[0] (cylinder): signed distance -1 m"
    )


# --------------------------------------------------------------------------------------------
# Mesh distances (hand-computed on the unit cube)
# --------------------------------------------------------------------------------------------


def test_mesh_signed_distance_on_the_unit_cube() -> None:
    from uav_env.sim.geometry import read_obj_vertices_faces

    v, f = read_obj_vertices_faces(str(CUBE))
    tri = v[f]
    points = np.array(
        [
            [0.0, 0.0, 0.0],  # centre: 0.5 deep
            [0.3, 0.0, 0.1],  # 0.2 from the +x face
            [0.0, 0.0, 2.0],  # 1.5 above the top face
            [1.5, 1.5, 0.0],  # nearest the vertical edge x = y = 0.5: √2
            [1.5, 1.5, 1.5],  # nearest the corner: √3
            [0.5, 0.2, 0.1],  # on a face
        ]
    )
    expected = [-0.5, -0.2, 1.5, math.sqrt(2.0), math.sqrt(3.0), 0.0]
    np.testing.assert_allclose(mesh_signed_distance(points, tri), expected, atol=1e-12)


def test_point_triangle_distance_regions() -> None:
    tri = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    points = np.array(
        [
            [0.2, 0.2, 3.0],  # above the interior: the height
            [-1.0, -1.0, 0.0],  # beyond vertex a
            [0.5, -2.0, 0.0],  # beyond edge a–b
            [1.0, 1.0, 1.0],  # beyond the hypotenuse: to (0.5, 0.5, 0)
        ]
    )
    expected = [3.0, math.sqrt(2.0), 2.0, math.sqrt(0.5 + 1.0)]
    np.testing.assert_allclose(point_triangle_distances(points, tri)[:, 0], expected, atol=1e-12)
    degenerate = np.array([[[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 0.0, 0.0]]])
    np.testing.assert_allclose(point_triangle_distances([[1.0, 1.0, 0.0]], degenerate), [[1.0]])


# --------------------------------------------------------------------------------------------
# Shipped scenes
# --------------------------------------------------------------------------------------------


def test_list_and_get_scene(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(io, "DATA_DIR", tmp_path)
    assert list_scenes() == []
    write_yaml(tmp_path / "beta.yaml", base())
    write_yaml(tmp_path / "alpha.yaml", edited(lambda d: d.pop("name")))
    (tmp_path / "notes.txt").write_text("not a scene", encoding="utf-8")
    assert list_scenes() == ["alpha", "beta"]
    assert get_scene("alpha").name == "alpha"
    assert get_scene("beta") == scene_from_dict(base())
    with pytest.raises(ValueError) as info:
        get_scene("alpah")
    assert str(info.value) == (
        "unknown scene 'alpah' (did you mean 'alpha'?); shipped scenes: alpha, beta"
    )
    # paths: a Path, a string with a separator or a scene suffix
    assert get_scene(tmp_path / "beta.yaml").name == "demo"
    assert get_scene(str(tmp_path / "beta.yaml")).name == "demo"
    with pytest.raises(ValueError, match=r"other\.json: cannot read file"):
        get_scene("other.json")
    monkeypatch.setattr(io, "DATA_DIR", tmp_path / "gone")
    assert list_scenes() == []


@pytest.mark.parametrize("name", list_scenes())
def test_every_shipped_scene_loads_and_round_trips(name: str, tmp_path: Path) -> None:
    scene = get_scene(name)
    assert scene.name == name  # a shipped scene is called by its file name
    assert scene.source == io.DATA_DIR / f"{name}.yaml"
    assert load_scene(save_scene(scene, tmp_path / f"{name}.yaml")) == scene


def test_the_documented_example_loads(tmp_path: Path) -> None:
    doc = Path(__file__).resolve().parents[2] / "docs" / "scene-format.md"
    example = re.findall(r"```yaml\n(.*?)```", doc.read_text(encoding="utf-8"), re.S)[0]
    (tmp_path / "meshes").mkdir()
    shutil.copy(CUBE, tmp_path / "meshes" / "block.obj")
    scene = load_scene(write_text(tmp_path / "demo.yaml", example))
    assert scene.name == "demo" and scene.formation.num_uavs == 5
    assert scene.counts() == {"box": 2, "cylinder": 1, "mesh": 1, "dynamic_cylinder": 2,
                              "dynamic_box": 1}  # fmt: skip
    assert scene.static[1] == Box((132.0, 9.0, 9.0), (10.0, 8.0, 18.0), yaw=0.35)
    assert scene.dynamic[2].waypoints == ((130.0, 50.0, 2.0), (130.0, 56.0, 2.0))


def write_text(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_duplicate_json_keys_are_rejected(tmp_path: Path) -> None:
    path = write_text(
        tmp_path / "dup.json", json.dumps(base()).replace('"yaw": 0.3', '"yaw": 0.3, "yaw": 1')
    )
    with pytest.raises(ValueError) as info:
        load_scene(path)
    assert str(info.value) == f"{path}: duplicate key 'yaw'"


def test_cyclic_yaml_aliases_give_an_error_not_a_hang(tmp_path: Path) -> None:
    path = write_yaml(tmp_path / "cyc.yaml", base())
    text = path.read_text().replace("start:\n- 2\n- 30\n- 5\n", "start: &s [*s, 30, 5]\n")
    assert "&s" in text
    with pytest.raises(ValueError) as info:
        load_scene(write_text(path, text))
    assert (
        str(info.value)
        == f"{path}: start[0]: expected a number, got a list [[[[...], 30, 5], 30, 5], 30, 5]"
    )


def test_less_common_shape_errors() -> None:
    fails(
        edited(lambda d: d["static"][0].update({1: 2})),
        "static[0]: field names must be strings, got 1",
    )
    fails(
        edited(lambda d: d["formation"].update(positions="U1")),
        "formation.positions: expected a list of [x, y, z] vectors, got a string 'U1'",
    )
    fails(
        edited(lambda d: d["static"][0].update(type=3)),
        "static[0].type: unknown obstacle type 3; one of box, cylinder, mesh",
    )
    fails(
        edited(lambda d: d.update(version=True)),
        "version: unsupported scene format version true (this release reads version 1)",
    )
    fails(
        edited(lambda d: d.update(name=" ")), "name: expected a non-empty string, got a string ' '"
    )


def test_get_scene_without_shipped_scenes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(io, "DATA_DIR", tmp_path)
    with pytest.raises(ValueError, match=r"^unknown scene 'paper_urban'; shipped scenes: none$"):
        get_scene("paper_urban")


def test_mesh_paths_stay_absolute_across_drives(monkeypatch: pytest.MonkeyPatch) -> None:
    def other_drive(path: str, start: str) -> str:
        raise ValueError("path is on mount 'D:', start on mount 'C:'")

    scene = scene_from_dict(base())
    monkeypatch.setattr(io.os.path, "relpath", other_drive)
    assert scene_to_dict(scene, base_dir=DATA)["static"][2]["path"] == CUBE.as_posix()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("v 0 0 0\nv 1 0 0\nf 1 2\n", r"bad\.obj:3: malformed record: face needs 3 vertices"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", r"bad\.obj: mesh has no faces"),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
            r"bad\.obj:4: face index out of range \(mesh has 3",
        ),
        ("v 0 0\n", r"bad\.obj:1: malformed record: vertex needs 3 coordinates"),
    ],
)
def test_a_malformed_obj_file_is_an_error_naming_file_and_line(
    tmp_path: Path, text: str, message: str
) -> None:
    from uav_env.sim.geometry import read_obj_vertices_faces

    path = tmp_path / "bad.obj"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        read_obj_vertices_faces(str(path))
