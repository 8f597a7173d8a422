"""Importers: boxes from CSV, meshes from a folder, scenes from city data."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from uav_env.scenario.importers import boxes_from_csv, meshes_from_folder, scene_from_city_data
from uav_env.scenario.io import SceneChecks, load_scene, save_scene
from uav_env.scenario.scene import Box, Formation, Mesh
from uav_env.sim.geometry import box_aabb

DATA = Path(__file__).resolve().parent / "data"
CSV = DATA / "buildings.csv"
CUBE = DATA / "unit_cube.obj"
FORMATION = Formation(((2.0, 30.0, 5.0), (2.0, 32.0, 5.0)), ((0.0, 0.0, 0.0), (-2.0, 2.0, 0.0)))


def write(path: Path, text: str, encoding: str = "utf-8") -> Path:
    path.write_text(text, encoding=encoding)
    return path


# --------------------------------------------------------------------------------------------
# boxes_from_csv
# --------------------------------------------------------------------------------------------


def test_boxes_from_csv_reads_centres_and_doubles_half_sizes() -> None:
    boxes = boxes_from_csv(CSV)
    assert boxes == (
        Box(center=(10.0, 20.0, 5.0), size=(4.0, 6.0, 10.0), yaw=0.0),
        Box(center=(30.5, 40.0, 7.5), size=(3.0, 3.0, 15.0), yaw=math.pi / 4),
        Box(center=(50.0, 10.0, 2.0), size=(8.0, 2.0, 4.0), yaw=-0.5),
    )
    # the first box sits on the ground: z from 0 to 10
    np.testing.assert_allclose(box_aabb(boxes[0].center, boxes[0].size)[:, 2], [0.0, 10.0])


def test_csv_columns_in_any_order_spaces_bom_and_blank_lines(tmp_path: Path) -> None:
    text = "\ufeffhz, hy ,hx,z,y,x\n\n 5 ,3,2,5,20,10\n\n"
    boxes = boxes_from_csv(write(tmp_path / "b.csv", text))
    assert boxes == (Box(center=(10.0, 20.0, 5.0), size=(4.0, 6.0, 10.0), yaw=0.0),)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty file; expected the header x,y,z,hx,hy,hz"),
        ("x,y,z,hx,hy,hz\n", "no data rows after the header"),
        (
            "x,y,z,hx,hy\n1,2,3,4,5\n",
            ":1: missing column(s) hz; the header must name x,y,z,hx,hy,hz (optionally yaw)",
        ),
        (
            "x,y,z,hx,hy,hz,height\n",
            ":1: unknown column 'height'; expected x,y,z,hx,hy,hz and optionally yaw",
        ),
        ("x,y,z,hx,hy,hz,x\n", ":1: column 'x' appears twice"),
        (
            "x,y,z,hx,hy,hz\n1,2,3,4,5,6\n1,2,3,4,5\n",
            ":3: expected 6 fields (x,y,z,hx,hy,hz), got 5",
        ),
        (
            "x,y,z,hx,hy,hz\n1,2,3,4,5,6\n\n1,2,abc,4,5,6\n",
            ":4: column 'z': expected a number, got 'abc'",
        ),
        ("x,y,z,hx,hy,hz\n1,nan,3,4,5,6\n", ":2: column 'y': expected a finite number, got 'nan'"),
        ("x,y,z,hx,hy,hz\n1,2,3,4,-5,6\n", ":2: column 'hy': half-size must be > 0, got -5"),
        ("x,y,z,hx,hy,hz\n1,2,3,0,5,6\n", ":2: column 'hx': half-size must be > 0, got 0"),
        ("x,y,z,hx,hy,hz,yaw\n1,2,3,4,5,6,\n", ":2: column 'yaw': expected a number, got ''"),
    ],
)
def test_csv_errors_name_file_line_and_column(tmp_path: Path, text: str, message: str) -> None:
    path = write(tmp_path / "city.csv", text)
    with pytest.raises(ValueError) as info:
        boxes_from_csv(path)
    sep = "" if message.startswith(":") else ": "
    assert str(info.value) == f"{path}{sep}{message}"


def test_csv_unreadable_and_malformed(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"nope\.csv: cannot read file"):
        boxes_from_csv(tmp_path / "nope.csv")
    path = write(tmp_path / "q.csv", 'x,y,z,hx,hy,hz\n1,2,3,4,5,"6\n')  # unterminated quote
    with pytest.raises(ValueError, match=r"q\.csv:2: malformed CSV: unexpected end of data"):
        boxes_from_csv(path)
    path = tmp_path / "latin.csv"
    path.write_bytes(b"x,y,z,hx,hy,hz\n1,2,3,4,5,6\xe9\n")
    with pytest.raises(ValueError, match=r"latin\.csv: not UTF-8 text"):
        boxes_from_csv(path)


# --------------------------------------------------------------------------------------------
# meshes_from_folder
# --------------------------------------------------------------------------------------------


def test_meshes_from_folder_sorted_absolute_scaled(tmp_path: Path) -> None:
    for name in ("b.obj", "a.OBJ", "c.obj"):
        shutil.copy(CUBE, tmp_path / name)
    write(tmp_path / "notes.txt", "ignored")
    (tmp_path / "sub").mkdir()
    shutil.copy(CUBE, tmp_path / "sub" / "d.obj")  # subfolders are not searched
    meshes = meshes_from_folder(tmp_path, scale=(2, 2, 3))
    assert [m.path.name for m in meshes] == ["a.OBJ", "b.obj", "c.obj"]
    assert all(m.path.is_absolute() for m in meshes)
    assert meshes[0] == Mesh(path=tmp_path / "a.OBJ", scale=(2.0, 2.0, 3.0))


def test_meshes_from_folder_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"missing: not a directory"):
        meshes_from_folder(tmp_path / "missing")
    with pytest.raises(ValueError, match=r": no \.obj files in this folder"):
        meshes_from_folder(tmp_path)
    shutil.copy(CUBE, tmp_path / "a.obj")
    write(tmp_path / "b.obj", "v 0 0 0\nf 1 2 x\n")
    with pytest.raises(ValueError) as info:
        meshes_from_folder(tmp_path)
    assert str(info.value).startswith(f"{tmp_path / 'b.obj'}:2: malformed record")
    with pytest.raises(ValueError, match=r"scale: expected 3 finite numbers > 0, got \[1, 0, 1\]"):
        meshes_from_folder(tmp_path, scale=(1, 0, 1))
    with pytest.raises(ValueError, match=r"scale: expected 3 finite numbers > 0, got \[1, 1\]"):
        meshes_from_folder(tmp_path, scale=(1, 1))


# --------------------------------------------------------------------------------------------
# scene_from_city_data
# --------------------------------------------------------------------------------------------


def test_scene_from_city_data_builds_a_valid_scene(tmp_path: Path) -> None:
    folder = tmp_path / "meshes"
    folder.mkdir()
    shutil.copy(CUBE, folder / "kiosk.obj")
    scene = scene_from_city_data(
        "city",
        [0, 0, 0],
        [100, 60, 20],
        [2, 30, 5],
        [95, 30, 5],
        FORMATION,
        boxes_csv=CSV,
        mesh_folder=folder,
        mesh_scale=(2, 2, 2),
    )
    assert scene.name == "city"
    assert scene.counts() == {"box": 3, "mesh": 1}
    assert scene.static[:3] == boxes_from_csv(CSV)
    assert scene.static[3] == Mesh(path=folder / "kiosk.obj", scale=(2.0, 2.0, 2.0))
    assert scene.goal == (95.0, 30.0, 5.0) and all(type(x) is float for x in scene.goal)
    # an editable scene file, with the mesh path relative to it
    path = save_scene(scene, tmp_path / "city.yaml")
    assert "path: meshes/kiosk.obj" in path.read_text(encoding="utf-8")
    assert load_scene(path) == scene


def test_scene_from_city_data_rejects_a_start_inside_an_imported_box() -> None:
    # the first CSV box spans x 8..12, y 17..23, z 0..10
    with pytest.raises(ValueError) as info:
        scene_from_city_data("city", (0, 0, 0), (100, 60, 20), (10, 20, 5), (95, 30, 5), FORMATION,
                             boxes_csv=CSV)  # fmt: skip
    assert str(info.value) == (
        "scene 'city': start: [10, 20, 5] is inside static[0] (box): signed distance -2 m"
    )
    # 1 m from the box face y = 17: fine by default, too close with a 1.5 m clearance
    args = ("city", (0, 0, 0), (100, 60, 20), (10, 16, 5), (95, 30, 5), FORMATION)
    assert scene_from_city_data(*args, boxes_csv=CSV).start == (10.0, 16.0, 5.0)
    with pytest.raises(ValueError, match=r"closer than min_clearance = 1\.5 m"):
        scene_from_city_data(*args, boxes_csv=CSV, checks=SceneChecks(min_clearance=1.5))


def test_scene_from_city_data_reports_bad_mission_fields_by_name() -> None:
    with pytest.raises(ValueError) as info:
        scene_from_city_data("city", (0, 0, 0), (100, 60), (2, 30, 5), (95, 30, 5), FORMATION)
    assert (
        str(info.value)
        == "scene 'city': bounds.max: expected 3 numbers [x, y, z], got 2: [100, 60]"
    )
    with pytest.raises(ValueError, match=r"^scene 'city': goal: \[195, 30, 5\] is outside"):
        scene_from_city_data("city", (0, 0, 0), (100, 60, 20), (2, 30, 5), (195, 30, 5), FORMATION)
