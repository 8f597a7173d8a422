"""Benchmark a large city end to end: write a CSV export, import, load, check, plan, draw.

Builds a city of ``--obstacles`` box colliders (a grid of blocks of 4–8 m towers, 5–50 m
tall, on a 14 m pitch, yawed up to ±20°) as a CSV export in a temporary folder, then times
each stage a user's first run goes through, and prints a table of the median over
``--repeats`` runs of each:

* ``write CSV`` — the export itself (the user's data; for scale);
* ``import`` — :func:`~uav_env.scenario.importers.read_city_csv`, crop to the map box
  (:func:`~uav_env.scenario.crop.crop_shapes`) and :func:`~uav_env.scenario.io.save_scene`
  (validated);
* ``load`` — :func:`~uav_env.scenario.io.load_scene` of that file;
* ``reachability`` — :func:`~uav_env.scenario.reachability.reachability` at δ_safe;
* ``world`` — the PyBullet world of the scene (:class:`~uav_env.sim.world.World`);
* ``plan`` — DASRRT* with the default configuration and iterations (``planner.n_max``);
* ``draw top view`` — :func:`~uav_env.scenario.plot.draw_scene_top` saved as a PNG (Agg).

    python scripts/bench_cities.py [--obstacles 5000] [--repeats 3] [--seed 0]
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from uav_env.cli.checks import HelpFormatter, run_script
from uav_env.cli.common import number
from uav_env.config import PlannerConfig
from uav_env.scenario.crop import crop_shapes
from uav_env.scenario.importers import read_city_csv
from uav_env.scenario.io import load_scene, save_scene
from uav_env.scenario.random_city import v_formation
from uav_env.scenario.reachability import reachability
from uav_env.scenario.scene import Scene

PITCH = 14.0  # m between block centres
HEIGHT = 60.0  # m, the map's height


def write_city_csv(path: Path, obstacles: int, seed: int) -> tuple[float, float]:
    """Write ``obstacles`` boxes (centre and half sizes, z up, yaw in degrees) on a grid of
    about 2:1; return the map's (x, y) extent, m."""
    rng = np.random.default_rng(seed)
    ny = max(1, round(math.sqrt(obstacles / 2)))
    nx = math.ceil(obstacles / ny)
    rows = ["lat0 47.6062, lon0 -122.3321", "posX,posY,posZ,halfSizeX,halfSizeY,halfSizeZ,yaw"]
    for k in range(obstacles):
        i, j = divmod(k, ny)
        hx, hy = rng.uniform(2.0, 4.0, 2)
        h = float(rng.uniform(5.0, 50.0))
        yaw = float(rng.uniform(-20.0, 20.0))
        x, y = PITCH * (i + 1), PITCH * (j + 1)
        rows.append(f"{x:.3f},{y:.3f},{h / 2:.3f},{hx:.3f},{hy:.3f},{h / 2:.3f},{yaw:.3f}")
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return PITCH * (nx + 1), PITCH * (ny + 1)


def import_city(csv: Path, out: Path, extent: tuple[float, float]) -> Scene:
    """The CSV as a validated scene file (what ``uav-formation import-city`` does, without
    its report): read, crop to the map box, start and goal at street crossings 20 m up
    (the start at the south-west corner, the goal about 224 m from it)."""
    data = read_city_csv(csv, yaw_degrees=True)
    lo, hi = (0.0, 0.0, 0.0), (extent[0], extent[1], HEIGHT)
    static = crop_shapes(data.boxes, lo, hi, mesh_dir=out.with_name(f"{out.stem}_meshes"))
    start = (0.5 * PITCH, 0.5 * PITCH, 20.0)
    # the goal: the street crossing about 200 m east and 100 m north (within DASRRT*'s reach
    # at its default iterations; a flight across the whole city needs more)
    goal = (min(0.5 * PITCH + 14 * PITCH, extent[0] - 0.5 * PITCH),
            min(0.5 * PITCH + 7 * PITCH, extent[1] - 0.5 * PITCH), 20.0)  # fmt: skip
    formation = v_formation(start, 5, 2.0)
    scene = Scene(
        name=out.stem, bounds_min=lo, bounds_max=hi, start=start, goal=goal,
        formation=formation, static=tuple(static),
        metadata=tuple(sorted(data.metadata().items())),
    )  # fmt: skip
    save_scene(scene, out)
    return scene


def run_once(folder: Path, obstacles: int, seed: int) -> dict[str, tuple[float, str]]:
    """Every stage once: stage -> (wall time, s; a note)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from uav_env.planning import Budget, PlanningProblem, make_planner
    from uav_env.scenario.plot import draw_scene_top
    from uav_env.sim.world import World

    cfg = PlannerConfig()
    csv, out = folder / "city.csv", folder / "city.yaml"
    times: dict[str, tuple[float, str]] = {}
    t0 = time.perf_counter()
    extent = write_city_csv(csv, obstacles, seed)
    times["write CSV"] = (time.perf_counter() - t0, f"{extent[0]:.0f} m × {extent[1]:.0f} m")
    t0 = time.perf_counter()
    import_city(csv, out, extent)
    times["import (read, crop, save)"] = (time.perf_counter() - t0, "")
    t0 = time.perf_counter()
    scene = load_scene(out)
    times["load"] = (time.perf_counter() - t0, f"{len(scene.static)} obstacles")
    t0 = time.perf_counter()
    report = reachability(scene, cfg.delta_safe)
    times["reachability"] = (time.perf_counter() - t0, report.status)
    t0 = time.perf_counter()
    world = World(scene)
    times["world (PyBullet)"] = (time.perf_counter() - t0, "")
    try:
        problem = PlanningProblem.from_world(
            world, goal_tolerance=cfg.eps_goal, margin=cfg.delta_safe
        )
        planner = make_planner("dasrrt_star", cfg)
        t0 = time.perf_counter()
        res = planner.solve(problem, Budget(cfg.n_max), np.random.default_rng(seed))
        note = f"solved, {res.cost:.0f} m" if res.solved else "not solved"
        times[f"plan (DASRRT*, {cfg.n_max} iterations)"] = (time.perf_counter() - t0, note)
    finally:
        world.close()
    t0 = time.perf_counter()
    fig, ax = plt.subplots(figsize=(10, 5))
    draw_scene_top(ax, scene)
    fig.savefig(folder / "city_top.png", dpi=100)
    plt.close(fig)
    times["draw top view (PNG)"] = (time.perf_counter() - t0, "")
    return times


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=HelpFormatter)
    ap.add_argument(
        "--obstacles", type=number(int, 1), default=5000, help="box colliders in the city"
    )
    ap.add_argument(
        "--repeats", type=number(int, 1), default=3, help="repeats; the median is reported"
    )
    ap.add_argument(
        "--seed", type=number(int, 0), default=0, help="seed of the city and of the planner"
    )
    args = ap.parse_args(argv)
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench_cities_") as tmp:
        for _ in range(args.repeats):
            runs.append(run_once(Path(tmp), args.obstacles, args.seed))
    print(f"city of {args.obstacles} boxes, {HEIGHT:.0f} m tall map; median of {args.repeats} runs")
    print(f"| {'stage':32s} | {'s':>7s} | {'note':20s} |")
    print(f"|{'-' * 34}|{'-' * 9}|{'-' * 22}|")
    total = 0.0
    for name, (_, note) in runs[-1].items():
        median = statistics.median(run[name][0] for run in runs)
        total += median
        print(f"| {name:32s} | {median:7.2f} | {note:20s} |")
    print(f"| {'total':32s} | {total:7.2f} | {'':20s} |")


if __name__ == "__main__":
    raise SystemExit(run_script(main))
