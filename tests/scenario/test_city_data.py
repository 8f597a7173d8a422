"""City data in (issue #12 §1): CSV exports as users have them, GeoJSON and OSM footprints
extruded into prisms (concave outlines kept), cropping, endpoints, scene metadata."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import MultiPoint, Point, Polygon

from uav_env.scenario import occupancy as oc
from uav_env.scenario import reachability as rc
from uav_env.scenario.crop import (
    CYLINDER_SIDES,
    choose_endpoints,
    crop,
    crop_shapes,
    shape_footprint,
)
from uav_env.scenario.footprints import (
    clip_footprints,
    footprint_obstacles,
    footprints_from_geojson,
    footprints_from_osm,
    local_projection,
    parse_length,
)
from uav_env.scenario.importers import read_city_csv
from uav_env.scenario.io import load_scene, save_scene, scene_from_dict
from uav_env.scenario.scene import Box, Cylinder, Formation, Mesh, Scene, StaticShape

ORIGIN = (47.6062, -122.3321)


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


# --------------------------------------------------------------------------------------------
# CSV
# --------------------------------------------------------------------------------------------

UNITY = (
    "lat0 47.6062, lon0 -122.3321\n"
    "posX,posY,posZ,halfSizeX,halfSizeY,halfSizeZ\n"
    "10,5,20,2,5,3\n"
    "-4,2.5,7,1,2.5,1\n"
)


def test_a_unity_export_with_a_preamble_reads_with_its_origin(tmp_path: Path) -> None:
    got = read_city_csv(write(tmp_path / "d.csv", UNITY), axes="y-up")
    # y up: the file's y is our z, its z our y; half sizes doubled
    assert got.boxes == (
        Box(center=(10.0, 20.0, 5.0), size=(4.0, 6.0, 10.0)),
        Box(center=(-4.0, 7.0, 2.5), size=(2.0, 2.0, 5.0)),
    )
    assert got.origin == ORIGIN and got.preamble == ("lat0 47.6062, lon0 -122.3321",)
    assert got.layout == "center_half" and got.columns["hx"] == "halfSizeX"
    meta = got.metadata()
    assert (meta["origin_lat"], meta["origin_lon"]) == ORIGIN and meta["csv_axes"] == "x,z,y"


def test_the_default_axes_read_the_same_file_z_up(tmp_path: Path) -> None:
    got = read_city_csv(write(tmp_path / "d.csv", UNITY))
    assert got.boxes[0] == Box(center=(10.0, 5.0, 20.0), size=(4.0, 10.0, 6.0))


@pytest.mark.parametrize(
    ("header", "row", "layout", "box"),
    [
        ("x,y,z,size_x,size_y,size_z", "1,2,3,4,6,8", "center_size",
         Box(center=(1.0, 2.0, 3.0), size=(4.0, 6.0, 8.0))),
        ("min_x,min_y,min_z,max_x,max_y,max_z", "0,0,0,4,6,10", "corners",
         Box(center=(2.0, 3.0, 5.0), size=(4.0, 6.0, 10.0))),
        ("CenterX,CenterY,CenterZ,ExtentsX,ExtentsY,ExtentsZ", "1,2,3,1,1,1", "center_half",
         Box(center=(1.0, 2.0, 3.0), size=(2.0, 2.0, 2.0))),
    ],
)  # fmt: skip
def test_common_layouts_are_recognised_by_their_column_names(
    tmp_path: Path, header: str, row: str, layout: str, box: Box
) -> None:
    got = read_city_csv(write(tmp_path / "b.csv", f"{header}\n{row}\n"))
    assert got.layout == layout and got.boxes == (box,)


def test_columns_map_other_names_and_the_rest_is_ignored(tmp_path: Path) -> None:
    text = "id,name,east,north,up,w2,d2,h2\n7,tower,10,20,30,1,2,30\n"
    cols = {"x": "east", "y": "north", "z": "up", "hx": "w2", "hy": "d2", "hz": "h2"}
    got = read_city_csv(write(tmp_path / "b.csv", text), columns=cols)
    assert got.boxes == (Box(center=(10.0, 20.0, 30.0), size=(2.0, 4.0, 60.0)),)
    assert got.ignored == ("id", "name")


def test_units_and_z_down(tmp_path: Path) -> None:
    path = write(tmp_path / "b.csv", "x,y,z,hx,hy,hz\n100,200,-300,50,100,300\n")
    assert read_city_csv(path, units="cm").boxes == (
        Box(center=(1.0, 2.0, -3.0), size=(1.0, 2.0, 6.0)),
    )
    # NED: x north, y east, z down -> ours x east (= its y), y north (= its x), z up (= -z)
    assert read_city_csv(path, axes="z-down").boxes == (
        Box(center=(200.0, 100.0, 300.0), size=(200.0, 100.0, 600.0)),
    )


def test_a_yaw_about_the_files_up_axis_stays_the_same_box(tmp_path: Path) -> None:
    # y up (Unity): a yaw of 30 degrees about the file's y; the corners must agree
    path = write(tmp_path / "b.csv", "x,y,z,hx,hy,hz,yaw\n0,5,0,4,5,1,30\n")
    (box,) = read_city_csv(path, axes="y-up", yaw_degrees=True).boxes
    t = math.radians(30.0)
    # the file's local x axis (cos t, 0, -sin t) in its frame: rotation about +y
    corner_file = np.array(
        [4 * math.cos(t) + 1 * math.sin(t), 0.0, -4 * math.sin(t) + 1 * math.cos(t)]
    )
    corner_ours = np.array([corner_file[0], corner_file[2], 5.0])
    d = oc.clearance(Scene("s", (-9, -9, 0), (9, 9, 10), (8, 8, 9), (8, 8, 8),
                           Formation(((8, 8, 9),), ((0, 0, 0),)), static=(box,)),
                     [corner_ours])  # fmt: skip
    assert abs(d[0]) < 1e-9  # the corner lies on the box's surface


@pytest.mark.parametrize(
    ("text", "kwargs", "message"),
    [
        ("1,2,3,4,5,6\n", {}, ":1: a data row before any header"),
        ("lat0 1, lon0 2\n1,2,3,4,5,6\n", {}, ":1: unknown column 'lat0 1'"),
        ("x,y,z,hx,hy,hz\n1,2,3,4,5,6\n", {"axes": "x,x,z"}, "axes: 'x,x,z' is not a mapping"),
        ("x,y,z,hx,hy,hz\n1,2,3,4,5,6\n", {"units": "furlong"}, "units: 'furlong' unknown"),
        ("x,y,z,hx,hy,hz\n1,2,3,4,5,6\n", {"columns": {"q": "x"}}, "columns: 'q' is no column"),
        ("x,y,z,hx,hy,hz\n1,2,3,4,5,6\n", {"columns": {"x": "posX"}}, "no column 'posX'"),
        ("xmin,ymin,zmin,xmax,ymax,zmax\n0,0,5,1,1,5\n", {}, ":2: column 'zmax': max must exceed"),
        ("x,y,z,sx,sy,sz\n0,0,5,1,0,5\n", {}, ":2: column 'sy': size must be > 0, got 0"),
        ("posX,x,y,z,hx,hy,hz\n1,1,2,3,4,5,6\n", {}, "columns 'posX' and 'x' both mean 'x'"),
    ],
)
def test_csv_errors_name_what_is_wrong(
    tmp_path: Path, text: str, kwargs: dict[str, object], message: str
) -> None:
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        read_city_csv(write(tmp_path / "b.csv", text), **kwargs)  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------
# GeoJSON and OSM footprints
# --------------------------------------------------------------------------------------------


def lonlat(points: list[tuple[float, float]]) -> list[list[float]]:
    """Local metres around ORIGIN back to [lon, lat] (the inverse projection)."""
    inverse = local_projection(ORIGIN)
    lon, lat = inverse.transform(*np.asarray(points, float).T, direction="INVERSE")
    return [[float(a), float(b)] for a, b in zip(lon, lat, strict=True)]


L_SHAPE = [(0, 0), (20, 0), (20, 8), (8, 8), (8, 20), (0, 20), (0, 0)]
SQUARE = [(30, 0), (40, 0), (40, 10), (30, 10), (30, 0)]
RING = (
    [(50, 0), (70, 0), (70, 20), (50, 20), (50, 0)],
    [(55, 5), (55, 15), (65, 15), (65, 5), (55, 5)],
)


def geojson(tmp_path: Path) -> Path:
    features = [
        {"type": "Feature", "id": "L", "properties": {"height": "15 m"},
         "geometry": {"type": "Polygon", "coordinates": [lonlat(L_SHAPE)]}},
        {"type": "Feature", "properties": {"building:levels": 4},
         "geometry": {"type": "Polygon", "coordinates": [lonlat(SQUARE)]}},
        {"type": "Feature", "properties": {},
         "geometry": {"type": "Polygon", "coordinates": [lonlat(RING[0]), lonlat(RING[1])]}},
        {"type": "Feature", "properties": {}, "geometry": {"type": "Point", "coordinates": [0, 0]}},
    ]  # fmt: skip
    return write(
        tmp_path / "b.geojson", json.dumps({"type": "FeatureCollection", "features": features})
    )


def test_geojson_footprints_are_projected_and_extruded(tmp_path: Path) -> None:
    fps, origin = footprints_from_geojson(geojson(tmp_path), origin=ORIGIN)
    assert origin == ORIGIN and len(fps) == 3
    assert [(f.ident, f.height_from, f.top) for f in fps] == [
        ("L", "height", 15.0), ("1", "levels", 12.0), ("2", "default", 10.0)
    ]  # fmt: skip
    assert fps[0].polygon.area == pytest.approx(20 * 20 - 12 * 12, rel=1e-6)  # metres
    np.testing.assert_allclose(fps[0].polygon.bounds, (0, 0, 20, 20), atol=1e-6)


def test_concave_and_holed_footprints_stay_concave(tmp_path: Path) -> None:
    fps, _ = footprints_from_geojson(geojson(tmp_path), origin=ORIGIN)
    shapes = footprint_obstacles(fps, tmp_path / "meshes")
    assert (
        isinstance(shapes[0], Mesh) and isinstance(shapes[1], Box) and isinstance(shapes[2], Mesh)
    )
    scene = Scene("c", (-5, -5, 0), (75, 25, 20), (-4, -4, 1), (74, 24, 1),
                  Formation(((-4, -4, 1),), ((0, 0, 0),)), static=tuple(shapes))  # fmt: skip
    d = oc.clearance(scene, [[4, 4, 5], [14, 14, 5], [60, 10, 5], [60, 2, 5], [35, 5, 11]])
    assert d[0] < -3.9  # inside the L
    assert d[1] == pytest.approx(6.0, abs=1e-6)  # in the L's notch: 6 m from both arms
    assert d[2] == pytest.approx(5.0, abs=1e-6)  # the courtyard is free
    assert d[3] < 0 and d[4] < 0  # the ring's wall; the 4-storey box up to 12 m
    box = shapes[1]
    assert isinstance(box, Box)
    np.testing.assert_allclose(box.size, (10, 10, 12), atol=1e-5)


def test_osm_ways_and_multipolygons(tmp_path: Path) -> None:
    nodes, k = [], 0
    ids: dict[str, list[int]] = {}
    for name, pts in (("L", L_SHAPE), ("out", RING[0]), ("in", RING[1])):
        ids[name] = []
        for lon, lat in lonlat(pts[:-1]):
            k += 1
            nodes.append(f'<node id="{k}" lat="{lat!r}" lon="{lon!r}"/>')
            ids[name].append(k)

    def way(wid: int, refs: list[int], tags: str = "") -> str:
        nds = "".join(f'<nd ref="{r}"/>' for r in [*refs, refs[0]])
        return f'<way id="{wid}">{nds}{tags}</way>'

    xml = (
        '<?xml version="1.0"?><osm version="0.6">' + "".join(nodes)
        + way(100, ids["L"], '<tag k="building" v="yes"/><tag k="building:levels" v="5"/>')
        + way(101, ids["out"]) + way(102, ids["in"])
        + '<relation id="7"><member type="way" ref="101" role="outer"/>'
        '<member type="way" ref="102" role="inner"/><tag k="type" v="multipolygon"/>'
        '<tag k="building" v="yes"/><tag k="height" v="20"/></relation></osm>'
    )  # fmt: skip
    fps, _ = footprints_from_osm(write(tmp_path / "x.osm", xml), origin=ORIGIN)
    assert [(f.ident, f.top) for f in fps] == [("way/100", 15.0), ("relation/7", 20.0)]
    assert fps[1].polygon.area == pytest.approx(400 - 100, rel=1e-6)
    assert len(fps[1].polygon.interiors) == 1


@pytest.mark.parametrize(
    ("value", "metres"), [(12, 12.0), ("12", 12.0), ("12.5 m", 12.5), ("40 ft", 12.192), ("", None)]
)
def test_heights_in_their_units(value: object, metres: float | None) -> None:
    assert parse_length(value, "h") == (pytest.approx(metres) if metres is not None else None)


def test_footprint_errors_name_the_file_and_feature(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="not a GeoJSON"):
        footprints_from_geojson(write(tmp_path / "a.geojson", "{"))
    bad = {"type": "Feature", "properties": {"height": "tall"},
           "geometry": {"type": "Polygon", "coordinates": [lonlat(SQUARE)]}}  # fmt: skip
    with pytest.raises(ValueError, match=r"feature 0: height: expected a length"):
        footprints_from_geojson(write(tmp_path / "b.geojson", json.dumps(bad)))
    metres = {
        "type": "Polygon",
        "coordinates": [[[500000, 5000000], [500010, 5000000], [500010, 5000010]]],
    }
    with pytest.raises(ValueError, match="not longitude-latitude degrees"):
        footprints_from_geojson(write(tmp_path / "c.geojson", json.dumps(metres)))
    with pytest.raises(ValueError, match="no way or multipolygon relation tagged building"):
        footprints_from_osm(write(tmp_path / "d.osm", '<osm version="0.6"></osm>'))
    with pytest.raises(ValueError, match="not OSM XML"):
        footprints_from_osm(write(tmp_path / "e.osm", "<osm"))


# --------------------------------------------------------------------------------------------
# crop, endpoints, metadata
# --------------------------------------------------------------------------------------------


def test_clip_footprints_cuts_exactly(tmp_path: Path) -> None:
    fps, _ = footprints_from_geojson(geojson(tmp_path), origin=ORIGIN)
    kept = clip_footprints(fps, (-5, -5, 0), (10, 30, 12))
    assert [f.ident for f in kept] == ["L"] and kept[0].top == 12.0
    assert kept[0].polygon.area == pytest.approx(10 * 8 + 8 * 12, rel=1e-6)  # x ≤ 10 of the L


def test_crop_shapes_clips_boxes_and_drops_what_is_outside() -> None:
    shapes = [
        Box(center=(0, 0, 5), size=(10, 10, 10)),  # crosses x = 2 and z = 8
        Box(center=(50, 0, 5), size=(2, 2, 2)),  # outside
        Box(center=(0, 0, 5), size=(2, 2, 20), yaw=0.3),  # yawed, inside across: height only
        Cylinder(center=(1, 1, 5), radius=0.5, height=20),  # inside across: height only
    ]
    got = crop_shapes(shapes, (-10, -10, 0), (2, 10, 8))
    assert got[0] == Box(center=(-1.5, 0.0, 4.0), size=(7.0, 10.0, 8.0))
    assert got[1] == Box(center=(0.0, 0.0, 4.0), size=(2.0, 2.0, 8.0), yaw=0.3)
    assert got[2] == Cylinder(center=(1.0, 1.0, 4.0), radius=0.5, height=8.0)
    with pytest.raises(ValueError, match="bounds: max must exceed min"):
        crop_shapes(shapes, (0, 0, 0), (0, 1, 1))


def prism(mesh: StaticShape) -> tuple[Polygon, float, float, np.ndarray]:
    """The outline (the convex hull of the vertices seen from above), base, top and (V, 3)
    vertices of a convex prism mesh."""
    assert isinstance(mesh, Mesh)
    verts = oc.mesh_triangles(mesh).reshape(-1, 3)
    outline = MultiPoint([tuple(v) for v in verts[:, :2]]).convex_hull
    return outline, float(verts[:, 2].min()), float(verts[:, 2].max()), verts


def test_a_yawed_box_across_a_side_keeps_exactly_its_part_inside(tmp_path: Path) -> None:
    # a 4 m x 2 m box turned 45° about its centre on the edge x = 0: the edge halves it (the
    # rectangle is symmetric about its centre), so 4 m² stay inside, from z = 0 to 8
    shape = Box(center=(0.0, 0.0, 5.0), size=(4.0, 2.0, 20.0), yaw=math.pi / 4)
    (got,) = crop_shapes([shape], (-10, -10, 0), (0, 10, 8), mesh_dir=tmp_path / "m")
    outline, base, top, verts = prism(got)
    # the .obj keeps coordinates to 1 µm (write_obj): areas and volumes to about 1e-6
    assert outline.area == pytest.approx(4.0, rel=1e-6)
    assert (base, top) == pytest.approx((0.0, 8.0))
    assert verts[:, 0].max() <= 1e-9  # nothing outside the bounds
    # the part kept is the real box's: the corners inside, on the right side of x = 0
    c, s = math.cos(math.pi / 4), math.sin(math.pi / 4)
    for u, v in ((-2, -1), (-2, 1), (2, -1), (2, 1)):
        x, y = c * u - s * v, s * u + c * v
        if x < 0:
            assert outline.buffer(1e-6).contains(Point(x, y))
    assert got.path.parent == tmp_path / "m" and got.path.name == "cropped_00000.obj"
    # the mesh's volume is the outline's area times the height (closed, outward-facing)
    tris = oc.mesh_triangles(got)
    volume = np.einsum("ij,ij->i", tris[:, 0], np.cross(tris[:, 1], tris[:, 2])).sum() / 6
    assert volume == pytest.approx(4.0 * 8.0, rel=1e-6)


def test_a_cylinder_across_a_side_keeps_a_polygon_holding_the_real_half_disc(
    tmp_path: Path,
) -> None:
    shape = Cylinder(center=(0.0, 0.0, 5.0), radius=2.0, height=20.0)
    (got,) = crop_shapes([shape], (-10, -10, 0), (0, 10, 8), mesh_dir=tmp_path)
    outline, base, top, verts = prism(got)
    half_disc = math.pi * 2.0**2 / 2
    # conservative: never less than the true clipped disc, and at most the 32-gon's excess
    # (the cut x = 0 runs through two of its vertices: exactly half the 32-gon; 1 µm .obj)
    sides = CYLINDER_SIDES
    excess = sides * math.tan(math.pi / sides) / math.pi
    assert half_disc < outline.area == pytest.approx(half_disc * excess, rel=1e-6)
    angles = np.linspace(0.5 * math.pi, 1.5 * math.pi, 721)
    arc = [(2.0 * math.cos(a), 2.0 * math.sin(a)) for a in angles]
    assert outline.buffer(1e-6).contains(Polygon(arc))  # the real half-disc is inside (1 µm)
    assert verts[:, 0].max() <= 1e-9 and (base, top) == pytest.approx((0.0, 8.0))


def test_shapes_wholly_inside_across_stay_what_they_are(tmp_path: Path) -> None:
    shapes = [
        Box(center=(5.0, 5.0, 5.0), size=(4.0, 2.0, 4.0), yaw=0.7),
        Cylinder(center=(5.0, 5.0, 5.0), radius=2.0, height=4.0),
    ]
    assert crop_shapes(shapes, (0, 0, 0), (10, 10, 10), mesh_dir=tmp_path) == shapes
    assert list(tmp_path.iterdir()) == []  # no mesh written


def test_an_obstacle_cut_across_without_a_mesh_folder_is_an_error(tmp_path: Path) -> None:
    shapes = [
        Box(center=(5.0, 5.0, 5.0), size=(2.0, 2.0, 2.0), yaw=0.2),
        Cylinder(center=(10.0, 5.0, 5.0), radius=2.0, height=4.0),
    ]
    with pytest.raises(ValueError, match=r"crop: obstacle 1 \(a cylinder at \[10.0, 5.0, 5.0\]\) "
                       r"crosses a side .* give mesh_dir"):  # fmt: skip
        crop_shapes(shapes, (0, 0, 0), (10, 10, 10))
    scene = Scene("s", (0, 0, 0), (20, 10, 10), (1, 1, 1), (2, 2, 2),
                  Formation(((1, 1, 1),), ((0, 0, 0),)), static=tuple(shapes))  # fmt: skip
    with pytest.raises(ValueError, match="give mesh_dir"):
        crop(scene, (0, 0, 0), (10, 10, 10))
    assert list(tmp_path.iterdir()) == []
    cropped = crop(scene, (0, 0, 0), (10, 10, 10), mesh_dir=tmp_path / "m")
    assert cropped.static[0] == shapes[0] and isinstance(cropped.static[1], Mesh)
    with pytest.raises(ValueError, match="sides: must be ≥ 3"):
        shape_footprint(shapes[1], sides=2)


def test_crop_a_scene_keeps_or_moves_the_mission() -> None:
    scene = Scene("s", (0, 0, 0), (100, 20, 10), (2, 10, 5), (98, 10, 5),
                  Formation(((2, 10, 5), (0, 12, 5)), ((0, 0, 0), (-2, 2, 0))),
                  static=(Box(center=(50, 10, 5), size=(2, 30, 10)),))  # fmt: skip
    with pytest.raises(ValueError, match=r"crop: goal \[98.0, 10.0, 5.0\] is outside the box"):
        crop(scene, (0, 0, 0), (40, 20, 10))
    small = crop(scene, (0, 0, 0), (60, 20, 10), goal=(58, 10, 5))
    assert small.static == (Box(center=(50.0, 10.0, 5.0), size=(2.0, 20.0, 10.0)),)
    moved = crop(scene, (0, 0, 0), (60, 20, 10), start=(10, 10, 5), goal=(58, 10, 5))
    assert moved.formation.positions == ((10.0, 10.0, 5.0), (8.0, 12.0, 5.0))


def test_choose_endpoints_are_far_apart_connected_and_roomy() -> None:
    shapes = [Box(center=(20.0 * i + 10, 20.0 * j + 10, 10), size=(12, 12, 20))
              for i in range(5) for j in range(3)]  # fmt: skip
    start, goal, formation = choose_endpoints(
        shapes, (0, 0, 0), (100, 60, 20), 0.8, num_uavs=3, spacing=1.5
    )
    assert math.dist(start, goal) > 80.0 and start[2] == goal[2]
    scene = Scene("e", (0, 0, 0), (100, 60, 20), start, goal, formation, static=tuple(shapes))
    assert rc.reachability(scene, 0.8).status == "connected"
    assert oc.clearance(scene, formation.positions).min() >= 0.8
    with pytest.raises(ValueError, match="no free place at altitude 5 m"):
        choose_endpoints([Box(center=(5, 5, 5), size=(10, 10, 10))], (0, 0, 0), (10, 10, 10), 0.8)


def test_metadata_round_trips_and_is_checked(tmp_path: Path) -> None:
    scene = Scene("m", (0, 0, 0), (10, 10, 10), (1, 1, 1), (9, 9, 9),
                  Formation(((1, 1, 1),), ((0, 0, 0),)),
                  metadata=(("origin_lat", 47.6), ("origin_lon", -122.3),
                            ("sources", "a.csv")))  # fmt: skip
    again = load_scene(save_scene(scene, tmp_path / "m.yaml"))
    assert again == scene and again.meta["origin_lat"] == 47.6
    data = {"bounds": {"min": [0, 0, 0], "max": [1, 1, 1]}, "start": [0, 0, 0], "goal": [1, 1, 1],
            "formation": {"positions": [[0, 0, 0]], "offsets": [[0, 0, 0]]}}  # fmt: skip
    with pytest.raises(ValueError, match=r"metadata\.where: expected a string, a finite number"):
        scene_from_dict({**data, "metadata": {"where": [1, 2]}})
    with pytest.raises(ValueError, match="metadata: expected a mapping"):
        scene_from_dict({**data, "metadata": [1]})
