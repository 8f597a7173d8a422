"""Scene inputs that must never be silently wrong: files, meshes, Scenes built in code."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
from pathlib import Path

import pytest
import yaml

from tests.config.blocking import returns_promptly
from tests.scenario.test_io import CUBE, base, write_yaml
from uav_env.scenario.io import SceneChecks, load_scene, save_scene, scene_from_dict
from uav_env.scenario.scene import Mesh

# --------------------------------------------------------------------------------------------
# Scene files are read like run files (uav_env.config.files.read_mapping)
# --------------------------------------------------------------------------------------------


def test_a_scene_file_that_is_not_utf8(tmp_path: Path) -> None:
    path = write_yaml(tmp_path / "s.yaml", base())
    path.write_bytes(path.read_bytes().replace(b"name: demo", b"name: d\xe9mo"))
    with pytest.raises(ValueError) as info:
        load_scene(path)
    assert str(info.value) == (
        f"{path}:1: not UTF-8 text (byte 0xe9 at column 8); save the file as UTF-8"
    )


def test_a_json_scene_with_a_huge_integer_or_deep_nesting(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    text = json.dumps(base())
    path.write_text(text.replace('"radius": 3', '"radius": ' + "3" * 5000), encoding="utf-8")
    with pytest.raises(ValueError, match=r"s\.json: cannot parse: an integer of 5000 digits"):
        load_scene(path)
    path.write_text(text.replace('"radius": 3', '"radius": ' + "[" * 100_000 + "]" * 100_000))
    with pytest.raises(ValueError, match=r"s\.json: cannot parse: nested too deeply"):
        load_scene(path)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs POSIX FIFOs")
def test_a_fifo_scene_or_mesh_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "x.obj"
    os.mkfifo(fifo)
    data = base()
    data["static"][2]["path"] = "x.obj"
    path = write_yaml(tmp_path / "s.yaml", data)
    error = returns_promptly(lambda: load_scene(path), fifo)
    assert str(error) == (
        f"{path}: static[2].path: cannot use mesh 'x.obj': {fifo}: cannot read mesh: not a "
        "regular file (a FIFO)"
    )
    scene_fifo = tmp_path / "t.yaml"
    os.mkfifo(scene_fifo)
    error = returns_promptly(lambda: load_scene(scene_fifo), scene_fifo)
    assert str(error) == f"{scene_fifo}: cannot read file: not a regular file (a FIFO)"


# --------------------------------------------------------------------------------------------
# Meshes
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("token", ["inf", "nan"])
def test_a_non_finite_mesh_vertex_names_file_and_line(tmp_path: Path, token: str) -> None:
    mesh = tmp_path / "m.obj"
    mesh.write_text(CUBE.read_text().replace("v 0.5 0.5 0.5", f"v {token} 0.5 0.5"))
    data = base()
    data["static"][2]["path"] = "m.obj"
    path = write_yaml(tmp_path / "s.yaml", data)
    with pytest.raises(ValueError) as info:
        load_scene(path)
    assert str(info.value) == (
        f"{path}: static[2].path: cannot use mesh 'm.obj': {mesh}:8: malformed record: vertex "
        "coordinates must be finite"
    )


def test_a_mesh_parse_error_shows_no_contents_of_the_file(tmp_path: Path) -> None:
    secret = tmp_path / "elsewhere" / "secret.obj"
    secret.parent.mkdir()
    secret.write_text("password hunter2\nv 1 hunter2 3\n")
    folder = tmp_path / "scene"
    folder.mkdir()
    data = base()
    data["static"][2]["path"] = "../elsewhere/secret.obj"
    path = write_yaml(folder / "s.yaml", data)
    with pytest.raises(ValueError) as info:
        load_scene(path)
    assert "hunter2" not in str(info.value)
    assert str(info.value).endswith(
        f"{secret}:2: malformed record: vertex coordinates must be numbers"
    )


def _scene_folder(tmp_path: Path, mesh_path: str) -> Path:
    folder = tmp_path / "scene"
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    data = base()
    data["static"][2]["path"] = mesh_path
    return write_yaml(folder / "s.yaml", data)


def test_mesh_paths_may_leave_the_scene_folder_unless_confined(tmp_path: Path) -> None:
    shared = tmp_path / "library" / "cube.obj"
    shared.parent.mkdir()
    shutil.copy(CUBE, shared)
    strict = SceneChecks(confine_meshes=True)
    for text in ("../library/cube.obj", str(shared)):
        path = _scene_folder(tmp_path, text)
        assert load_scene(path).static[2] == Mesh(shared, (2.0, 2.0, 2.0), (60.0, 10.0, 1.0))
        with pytest.raises(ValueError) as info:
            load_scene(path, checks=strict)
        assert str(info.value) == (
            f"{path}: static[2].path: mesh {text!r} is outside the scene's folder "
            f"{path.parent} (SceneChecks.confine_meshes)"
        )
    # inside the folder (also through '..' that stays inside) is fine when confined
    shutil.copy(CUBE, tmp_path / "scene" / "meshes" / "cube.obj")
    for text in ("meshes/cube.obj", "meshes/../meshes/cube.obj", "./meshes/cube.obj"):
        load_scene(_scene_folder(tmp_path, text), checks=strict)


@pytest.mark.skipif(not hasattr(os, "symlink"), reason="needs symlinks")
def test_a_confined_mesh_may_not_escape_through_a_symlink(tmp_path: Path) -> None:
    shared = tmp_path / "library" / "cube.obj"
    shared.parent.mkdir()
    shutil.copy(CUBE, shared)
    path = _scene_folder(tmp_path, "meshes/link.obj")
    (path.parent / "meshes" / "link.obj").symlink_to(shared)
    load_scene(path)
    with pytest.raises(ValueError, match=r"static\[2\]\.path: mesh 'meshes/link\.obj' is outside"):
        load_scene(path, checks=SceneChecks(confine_meshes=True))


# --------------------------------------------------------------------------------------------
# Scenes built in code
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_save_scene_refuses_an_invalid_scene_before_writing(tmp_path: Path, suffix: str) -> None:
    scene = dataclasses.replace(
        scene_from_dict(base()), name="bad", goal=(145.0, float("nan"), 5.0)
    )
    out = tmp_path / "new" / f"s{suffix}"
    with pytest.raises(ValueError) as info:
        save_scene(scene, out)
    assert str(info.value) == "scene 'bad': goal[1]: expected a finite number, got nan"
    assert not out.parent.exists()


def test_save_scene_writes_only_what_load_scene_reads(tmp_path: Path) -> None:
    scene = scene_from_dict(base())
    inside = dataclasses.replace(scene, start=(20.0, 30.0, 10.0))  # in static[0]
    with pytest.raises(ValueError, match=r"^scene 'demo': start: \[20, 30, 10\] is inside"):
        save_scene(inside, tmp_path / "s.yaml")
    assert not (tmp_path / "s.yaml").exists()
    saved = save_scene(scene, tmp_path / "s.yaml")
    assert load_scene(saved) == scene
    assert yaml.safe_load(saved.read_text(encoding="utf-8"))["name"] == "demo"


def test_a_scale_that_overflows_the_mesh_coordinates() -> None:
    data = base()
    data["static"][2].update(scale=[1e308, 1, 1], position=[1.7e308, 1, 1])
    with pytest.raises(ValueError) as info:
        scene_from_dict(data)
    assert str(info.value) == (
        "scene: static[2]: scale and position put mesh vertices beyond the floating-point range"
    )
