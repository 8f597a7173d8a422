"""Import city data into a validated scene file: boxes (CSV), footprints (GeoJSON, .osm),
meshes (a folder of .obj), cropped to a map box, with a start and a goal.

    uav-formation import-city downtown.csv --axes y-up --bounds -150 -150 0 150 150 40 \\
        --auto-endpoints --out scenes/downtown.yaml
    uav-formation import-city blocks.csv footprints.geojson --bounds -100 -100 0 100 100 40 \\
        --start -90 0 5 --goal 90 0 5 --out scenes/centre.yaml
    uav-formation import-city extract.osm --storey-height 3.2 --auto-endpoints --out city.yaml

Inputs by suffix: ``.csv`` (boxes: centre + half edges, centre + size or min/max corners,
columns recognised by their usual names or mapped with ``--columns x=posX,hx=halfSizeX,...``;
a preamble such as ``lat0 47.6, lon0 -122.3`` is skipped and its origin kept), ``.geojson``
/ ``.json`` and ``.osm`` (building footprints extruded to ``height`` or ``building:levels`` x
``--storey-height``; concave outlines become triangulated prism meshes), or a folder of
``.obj`` meshes. GeoJSON and OSM are projected to metres around ``--origin`` (default: the
CSV's origin, else the data's centre), so a CSV and a footprint file of the same place line
up. Everything is cropped to ``--bounds`` (default: the data's box, up to 5 m above the
tallest building) and clipped to it.

Writes ``--out`` (the scene, checked as ``load_scene`` checks it, the start, goal and formation
keeping ``--margin`` from every obstacle), the prism meshes in ``<out>_meshes/`` and the top
view ``<out>_top.png``; prints what it kept (counts, heights, free-space fraction, origin)
and whether the goal can be reached from the start at the margin. Bad input is a usage error
(exit 2) naming the flag; a goal the obstacles close off is exit 1, with the region drawn.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from uav_env.cli.common import add_config_arguments, resolve_config
from uav_env.scenario.crop import choose_endpoints, crop_shapes, v_formation_towards
from uav_env.scenario.footprints import (
    DEFAULT_HEIGHT,
    STOREY_HEIGHT,
    Footprint,
    clip_footprints,
    footprint_obstacles,
    footprints_from_geojson,
    footprints_from_osm,
)
from uav_env.scenario.importers import (
    AXES_PRESETS,
    CSV_LAYOUTS,
    LENGTH_UNITS,
    meshes_from_folder,
    read_city_csv,
)
from uav_env.scenario.io import SceneChecks, save_scene
from uav_env.scenario.occupancy import free_fraction, shape_aabb
from uav_env.scenario.reachability import reachability
from uav_env.scenario.scene import Scene, StaticShape, Vec3

HEADROOM = 5.0  # m above the tallest building of the default bounds
FRACTION_CELLS = 400_000  # cells of the free-space estimate


def _floats(text: str, n: int, flag: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{flag}: expected {n} numbers, got {text!r}")
    return values


def _columns(text: str | None) -> dict[str, str] | None:
    if not text:
        return None
    out: dict[str, str] = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise ValueError(f"--columns: expected NAME=COLUMN items such as x=posX, got {item!r}")
        out[key.strip()] = value.strip()
    return out


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="uav-formation import-city",
        description=__doc__.splitlines()[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="\n".join(__doc__.splitlines()[2:]),
    )
    ap.add_argument(
        "inputs", nargs="+", metavar="INPUT", help=".csv, .geojson, .osm or a folder of .obj"
    )
    ap.add_argument("--out", required=True, help="the scene file to write (.yaml or .json)")
    ap.add_argument(
        "--bounds",
        nargs=6,
        type=float,
        metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
        help="the map box, m (default: the data's)",
    )
    ap.add_argument("--name", help="scene name (default: the --out file's stem)")
    g = ap.add_argument_group("CSV")
    g.add_argument(
        "--columns",
        metavar="NAME=COLUMN,...",
        help="map the file's columns, e.g. x=posX,hx=halfSizeX",
    )
    g.add_argument(
        "--layout", choices=list(CSV_LAYOUTS), help="box layout (default: the one the header names)"
    )
    g.add_argument(
        "--units",
        default="m",
        help=f"length unit or metres per unit ({', '.join(LENGTH_UNITS)}; default m)",
    )
    g.add_argument(
        "--axes",
        default="z-up",
        help=f"the file's axes as our x,y,z, e.g. x,z,y, or {', '.join(AXES_PRESETS)} "
        "(default z-up)",
    )
    g.add_argument("--yaw-degrees", action="store_true", help="the yaw column is in degrees")
    g = ap.add_argument_group("GeoJSON / OSM")
    g.add_argument(
        "--origin",
        nargs=2,
        type=float,
        metavar=("LAT", "LON"),
        help="local (0, 0), deg (default: the CSV's, else the data's centre)",
    )
    g.add_argument(
        "--storey-height",
        type=float,
        default=STOREY_HEIGHT,
        help=f"m per building:levels (default {STOREY_HEIGHT:g})",
    )
    g.add_argument(
        "--default-height",
        type=float,
        default=DEFAULT_HEIGHT,
        help=f"m, buildings without height or levels (default {DEFAULT_HEIGHT:g})",
    )
    g = ap.add_argument_group("mission")
    g.add_argument("--start", nargs=3, type=float, metavar=("X", "Y", "Z"), help="leader start, m")
    g.add_argument("--goal", nargs=3, type=float, metavar=("X", "Y", "Z"), help="leader goal, m")
    g.add_argument(
        "--auto-endpoints",
        action="store_true",
        help="choose a start and a goal far apart that the free space joins",
    )
    g.add_argument(
        "--altitude",
        type=float,
        default=None,
        help="flight height of --auto-endpoints, m (default 5)",
    )
    g.add_argument("--num-uavs", type=int, default=5, help="UAVs of the V formation (default 5)")
    g.add_argument("--spacing", type=float, default=2.0, help="the V's spacing, m (default 2)")
    g.add_argument(
        "--margin",
        type=float,
        default=None,
        help="clearance start, goal and formation keep, m (default: planner.delta_safe)",
    )
    add_config_arguments(ap)
    return ap  # fmt: skip


def _read(
    args: argparse.Namespace,
) -> tuple[list[StaticShape], list[Footprint], dict[str, str | float], list[str]]:
    """(boxes and meshes, footprints, metadata, one line per input) of the inputs."""
    shapes: list[StaticShape] = []
    footprints: list[Footprint] = []
    meta: dict[str, str | float] = {}
    notes: list[str] = []
    origin: tuple[float, float] | None = None
    if args.origin:
        origin = (float(args.origin[0]), float(args.origin[1]))
    paths = [Path(p) for p in args.inputs]
    csvs = [p for p in paths if p.suffix.lower() == ".csv"]
    for path in csvs:
        units: float | str = (
            args.units if args.units in LENGTH_UNITS else _floats(args.units, 1, "--units")[0]
        )
        got = read_city_csv(
            path, columns=_columns(args.columns), layout=args.layout, units=units,
            axes=args.axes, yaw_degrees=args.yaw_degrees,
        )  # fmt: skip
        shapes.extend(got.boxes)
        meta.update(got.metadata())
        if origin is None and got.origin is not None:
            origin = got.origin
        extra = f", ignored {','.join(got.ignored)}" if got.ignored else ""
        notes.append(
            f"{path}: {len(got.boxes)} boxes ({got.layout}, axes {got.axes}, "
            f"{got.units:g} m/unit{extra})"
            + (f"; origin lat {got.origin[0]!r}, lon {got.origin[1]!r}" if got.origin else "")
        )
    for path in paths:
        suffix = path.suffix.lower()
        if suffix == ".csv":
            continue
        if path.is_dir():
            meshes = meshes_from_folder(path)
            shapes.extend(meshes)
            notes.append(f"{path}: {len(meshes)} meshes")
        elif suffix in (".geojson", ".json", ".osm"):
            read = footprints_from_osm if suffix == ".osm" else footprints_from_geojson
            got_fp, used = read(
                path, origin=origin, storey_height=args.storey_height,
                default_height=args.default_height,
            )  # fmt: skip
            origin = used
            footprints.extend(got_fp)
            default = sum(f.height_from == "default" for f in got_fp)
            notes.append(
                f"{path}: {len(got_fp)} footprints ({default} without height or levels: "
                f"{args.default_height:g} m)"
            )
        else:
            raise ValueError(
                f"{path}: unknown input kind (.csv, .geojson, .json, .osm or a folder of .obj)"
            )
    if origin is not None:
        meta["origin_lat"], meta["origin_lon"] = float(origin[0]), float(origin[1])
    meta["sources"] = " ".join(p.name for p in paths)
    return shapes, footprints, meta, notes


def _data_bounds(
    shapes: list[StaticShape], footprints: list[Footprint]
) -> tuple[np.ndarray, np.ndarray]:
    boxes = [shape_aabb(s) for s in shapes]
    boxes += [
        np.array([[*f.polygon.bounds[:2], f.base], [*f.polygon.bounds[2:], f.top]])
        for f in footprints
    ]
    if not boxes:
        raise ValueError("the inputs hold no obstacle")
    stack = np.stack(boxes)
    lo, hi = stack[:, 0].min(axis=0), stack[:, 1].max(axis=0)
    lo[2] = min(lo[2], 0.0)
    hi[2] = hi[2] + HEADROOM
    return lo, hi


def main(argv: list[str] | None = None) -> int:
    ap = _parser()
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    out = Path(args.out)
    try:
        if out.suffix.lower() not in (".yaml", ".yml", ".json"):
            raise ValueError(f"--out {out}: a scene file ends in .yaml, .yml or .json")
        if args.auto_endpoints and (args.start or args.goal):
            raise ValueError(
                "--auto-endpoints: chooses the start and the goal; drop --start/--goal"
            )
        if not args.auto_endpoints and not (args.start and args.goal):
            raise ValueError("--start and --goal: give both, or --auto-endpoints")
        if args.num_uavs < 1:
            raise ValueError(f"--num-uavs: must be ≥ 1, got {args.num_uavs}")
        if not (math.isfinite(args.spacing) and args.spacing > 0):
            raise ValueError(f"--spacing: must be > 0, got {args.spacing}")
        cfg = resolve_config(args.config, args.sets)
        margin = cfg.planner.delta_safe if args.margin is None else args.margin
        if not (math.isfinite(margin) and margin >= 0):
            raise ValueError(f"--margin: must be ≥ 0, got {margin}")
        shapes, footprints, meta, notes = _read(args)
        if args.bounds:
            b = [float(v) for v in args.bounds]
            lo, hi = np.array(b[:3]), np.array(b[3:])
            if np.any(hi <= lo):
                raise ValueError(f"--bounds: max must exceed min on every axis, got {b}")
        else:
            lo, hi = _data_bounds(shapes, footprints)
    except ValueError as exc:
        ap.error(str(exc))
    given = len(shapes) + len(footprints)
    kept_fp = clip_footprints(footprints, lo, hi)
    mesh_dir = out.with_name(f"{out.stem}_meshes")
    static = crop_shapes(shapes, lo, hi, mesh_dir=mesh_dir) + footprint_obstacles(kept_fp, mesh_dir)
    name = args.name or out.stem
    try:
        if args.auto_endpoints:
            start, goal, formation = choose_endpoints(
                static, lo, hi, margin, altitude=args.altitude, num_uavs=args.num_uavs,
                spacing=args.spacing,
            )  # fmt: skip
        else:
            start = (float(args.start[0]), float(args.start[1]), float(args.start[2]))
            goal = (float(args.goal[0]), float(args.goal[1]), float(args.goal[2]))
            formation = v_formation_towards(start, goal, args.num_uavs, args.spacing)
        scene = Scene(
            name=name, bounds_min=_vec(lo), bounds_max=_vec(hi), start=start, goal=goal,
            formation=formation, static=tuple(static), metadata=tuple(sorted(meta.items())),
        )  # fmt: skip
        save_scene(scene, out, checks=SceneChecks(min_clearance=margin))
    except ValueError as exc:
        ap.error(str(exc))
    elapsed = time.perf_counter() - t0
    for line in notes:
        print(line)
    _report(scene, given, margin, elapsed)
    report = reachability(scene, margin)
    print(f"  {report.describe('reachability')}")
    picture = out.with_name(f"{out.stem}_top.png")
    _draw(scene, report, picture)
    print(f"wrote {out}" + (f", {mesh_dir}/" if mesh_dir.is_dir() else "") + f", {picture}")
    if report.status == "disconnected":
        print(f"error: {report.describe(str(out))}", file=sys.stderr)
        return 1
    return 0


def _vec(a: np.ndarray) -> Vec3:
    return (float(a[0]), float(a[1]), float(a[2]))


def _report(scene: Scene, given: int, margin: float, elapsed: float) -> None:
    counts = scene.counts()
    kept = sum(counts.values())
    print(
        f"scene {scene.name}: {' x '.join(f'{e:g}' for e in scene.extent)} m, kept {kept} of "
        f"{given} obstacles ({', '.join(f'{n} {k}' for k, n in sorted(counts.items()))}) "
        f"in {elapsed:.2f} s"
    )
    tops = np.array([shape_aabb(s)[1, 2] for s in scene.static]) if scene.static else np.zeros(1)
    print(
        f"  heights: min {tops.min():.1f} m, median {np.median(tops):.1f} m, max {tops.max():.1f} m"
    )
    h = (float(np.prod(scene.extent)) / FRACTION_CELLS) ** (1.0 / 3.0)
    print(f"  free-space fraction ({h:.2g} m grid): {free_fraction(scene, h):.3f}")
    meta = scene.meta
    if "origin_lat" in meta:
        print(f"  origin: lat {meta['origin_lat']}, lon {meta['origin_lon']} (kept in metadata)")
    print(
        f"  start {list(scene.start)}, goal {list(scene.goal)}, "
        f"{scene.formation.num_uavs} UAVs, margin {margin:g} m"
    )


def _draw(scene: Scene, report: object, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from uav_env.scenario.plot import draw_reachability, draw_scene_top
    from uav_env.scenario.reachability import Reachability

    ext = scene.extent
    fig, ax = plt.subplots(figsize=(9.0, max(3.0, min(9.0, 9.0 * ext[1] / ext[0]))))
    draw_scene_top(ax, scene)
    if isinstance(report, Reachability):
        draw_reachability(ax, report)
    if not ax.get_title():
        ax.set_title(f"{scene.name}: {sum(scene.counts().values())} obstacles")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
