"""``uav-formation import-city`` (issue #12 §1): a CSV export and a GeoJSON file in one
command, cropped, then planned and flown; every usage error names its flag."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.scenario.test_city_data import L_SHAPE, ORIGIN, lonlat
from uav_env import urban_formation_v1
from uav_env.cli import import_city
from uav_env.scenario.io import load_scene
from uav_env.scenario.scene import Box, Mesh


def downtown(tmp_path: Path) -> Path:
    """A Unity export (y up) of 40 box colliders in a 4 x 10 street grid, with a preamble;
    half of it lies outside the map box the tests crop to."""
    rows = ["lat0 47.6062, lon0 -122.3321", "posX,posY,posZ,halfSizeX,halfSizeY,halfSizeZ"]
    for i in range(10):
        for j in range(4):
            rows.append(f"{-100 + 20 * i + 10},{6 + i % 3},{20 * j + 10},5,{6 + i % 3},5")
    path = tmp_path / "downtown.csv"
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def footprints(tmp_path: Path) -> Path:
    # an L-shaped tower 30 m north of the origin (the CSV's origin: they line up)
    shifted = [(x + 10, y + 85) for x, y in L_SHAPE]
    feature = {"type": "Feature", "properties": {"building:levels": 5},
               "geometry": {"type": "Polygon", "coordinates": [lonlat(shifted)]}}  # fmt: skip
    path = tmp_path / "towers.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [feature]}), "utf-8")
    return path


def test_a_csv_export_and_a_geojson_file_in_one_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "scenes" / "city.yaml"
    argv = [str(downtown(tmp_path)), str(footprints(tmp_path)), "--axes", "y-up",
            "--bounds", "-5", "-5", "0", "100", "110", "30", "--auto-endpoints",
            "--num-uavs", "3", "--out", str(out)]  # fmt: skip
    assert import_city.main(argv) == 0
    printed = capsys.readouterr().out
    assert "downtown.csv: 40 boxes (center_half, axes x,z,y" in printed
    assert "origin lat 47.6062, lon -122.3321" in printed
    assert "kept 21 of 41 obstacles (20 box, 1 mesh)" in printed
    assert "free-space fraction" in printed and "heights: min 12.0 m" in printed
    assert "start and goal are connected at margin 0.8 m" in printed
    scene = load_scene(out)
    assert scene.meta["origin_lat"] == ORIGIN[0] and scene.meta["csv_axes"] == "x,z,y"
    meshes = [s for s in scene.static if isinstance(s, Mesh)]
    assert len(meshes) == 1 and meshes[0].path.parent == tmp_path / "scenes" / "city_meshes"
    assert all(isinstance(s, Box) and s.center[0] > -5 for s in scene.static if s not in meshes)
    assert (tmp_path / "scenes" / "city_top.png").stat().st_size > 0
    # plan and step the env on it
    env = urban_formation_v1.parallel_env(scenario=str(out), num_uavs=3, max_cycles=5)
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"uav_0", "uav_1", "uav_2"}
    for _ in range(3):
        obs, *_ = env.step({a: np.zeros(3, dtype=np.float32) for a in env.agents})
    env.close()


def test_a_goal_the_obstacles_close_off_is_drawn_and_exit_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # x = 50..60 is a full-height wall across the map between start and goal
    csv = tmp_path / "wall.csv"
    csv.write_text("x,y,z,hx,hy,hz\n55,20,10,5,20,10\n", encoding="utf-8")
    out = tmp_path / "wall.yaml"
    argv = [str(csv), "--bounds", "0", "0", "0", "100", "40", "20", "--start", "5", "20", "5",
            "--goal", "95", "20", "5", "--num-uavs", "1", "--out", str(out)]  # fmt: skip
    assert import_city.main(argv) == 1
    err = capsys.readouterr().err
    assert "the goal cannot be reached from the start at margin 0.8 m" in err
    assert "x 49.6..60.4" in err or "x 50" in err or "x 5" in err
    assert (tmp_path / "wall_top.png").stat().st_size > 0


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ([], "--start and --goal: give both, or --auto-endpoints"),
        (["--auto-endpoints", "--start", "1", "2", "3"], "--auto-endpoints: chooses the start"),
        (["--auto-endpoints", "--columns", "x"], "--columns: expected NAME=COLUMN items"),
        (["--auto-endpoints", "--axes", "up"], "axes: 'up' is not a mapping"),
        (
            ["--auto-endpoints", "--bounds", "0", "0", "0", "0", "1", "1"],
            "--bounds: max must exceed",
        ),
        (
            ["--auto-endpoints", "--bounds", "0", "0", "0", "a", "1", "1"],
            "argument --bounds: invalid float",
        ),
        (["--auto-endpoints", "--num-uavs", "0"], "--num-uavs: must be ≥ 1"),
        (["--auto-endpoints", "--margin", "-1"], "--margin: must be ≥ 0"),
        (["--auto-endpoints", "--set", "planner.nope=1"], "nope"),
        (
            ["--start", "-90", "10", "5", "--goal", "85", "40", "5", "--num-uavs", "1"],
            "start: [-90, 10, 5] is inside",
        ),
    ],
)
def test_usage_errors_name_the_flag(
    tmp_path: Path, extra: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [str(downtown(tmp_path)), "--axes", "y-up", "--out", str(tmp_path / "c.yaml")]
    if "--axes" in extra:
        argv = argv[:1] + argv[3:]
    with pytest.raises(SystemExit) as exc:
        import_city.main([*argv, *extra])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "c.yaml").exists()


def test_unknown_inputs_and_out_suffix_are_usage_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "x.shp").write_text("")
    for argv, message in (
        ([str(tmp_path / "x.shp"), "--auto-endpoints", "--out", str(tmp_path / "a.yaml")],
         "unknown input kind"),
        ([str(downtown(tmp_path)), "--auto-endpoints", "--out", str(tmp_path / "a.txt")],
         "a scene file ends in .yaml"),
    ):  # fmt: skip
        with pytest.raises(SystemExit) as exc:
            import_city.main(argv)
        assert exc.value.code == 2 and message in capsys.readouterr().err


def test_a_yawed_box_across_the_bounds_becomes_a_clipped_prism(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # centre and half sizes, z up: a yawed box across x = 40 and one wholly inside
    csv = tmp_path / "yawed.csv"
    csv.write_text("x,y,z,hx,hy,hz,yaw\n40,10,5,4,2,5,0.6\n20,10,5,2,1,5,0.6\n", "utf-8")
    out = tmp_path / "city.yaml"
    argv = [str(csv), "--bounds", "0", "0", "0", "40", "20", "10", "--start", "5", "3", "5",
            "--goal", "35", "17", "5", "--num-uavs", "1", "--out", str(out)]  # fmt: skip
    assert import_city.main(argv) == 0
    assert "kept 2 of 2 obstacles (1 box, 1 mesh)" in capsys.readouterr().out
    scene = load_scene(out)
    mesh, box = scene.static  # in the CSV's order
    assert isinstance(box, Box) and box.yaw == pytest.approx(0.6)
    assert isinstance(mesh, Mesh) and mesh.path == tmp_path / "city_meshes" / "cropped_00000.obj"
    verts = np.asarray(
        [line.split()[1:] for line in mesh.path.read_text().splitlines() if line[:2] == "v "],
        dtype=float,
    )
    assert verts[:, 0].max() <= 40.0 + 1e-9 and verts[:, 0].min() < 40.0 - 3.0
