"""Benchmark the reachability check (issue #12 §2) on large maps: time and answer.

Prints a table of the wall time of :func:`uav_env.scenario.reachability.reachability` at the
planners' margin (median over repeats) with its answer, the cell edges of the grids it tried
and how many cells it refined locally. Scenes: a 400 m × 400 m × 40 m map with ``--boxes``
random boxes, the same with a full-height, full-width wall 1 m thick across it (and 0.2 m
thick on an otherwise empty map: the walls thinner than the finest whole grid's cells), and
``paper_urban``.

    python scripts/bench_reachability.py [--boxes 300] [--repeats 3] [--margin 0.8]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from uav_env.cli.checks import HelpFormatter, run_script
from uav_env.cli.common import number
from uav_env.scenario.io import get_scene
from uav_env.scenario.reachability import Reachability, reachability
from uav_env.scenario.scene import Box, Formation, Scene

SIDE, HEIGHT = 400.0, 40.0


def big_map(name: str, static: list[Box]) -> Scene:
    """The 400 m × 400 m × 40 m map from (5, 5, 5) to (395, 395, 5) with ``static``."""
    start, goal = (5.0, 5.0, 5.0), (SIDE - 5.0, SIDE - 5.0, 5.0)
    return Scene(
        name=name,
        bounds_min=(0.0, 0.0, 0.0),
        bounds_max=(SIDE, SIDE, HEIGHT),
        start=start,
        goal=goal,
        formation=Formation((start,), ((0.0, 0.0, 0.0),)),
        static=tuple(static),
    )


def random_boxes(count: int, seed: int = 0) -> list[Box]:
    """``count`` yawed boxes standing on the ground: footprints 4–20 m, heights 5–40 m,
    centres 20–380 m (the start and goal corners stay free)."""
    rng = np.random.default_rng(seed)
    boxes = []
    for _ in range(count):
        x, y = rng.uniform(20.0, SIDE - 20.0, 2)
        sx, sy = rng.uniform(4.0, 20.0, 2)
        h = float(rng.uniform(5.0, HEIGHT))
        yaw = float(rng.uniform(0.0, np.pi))
        boxes.append(
            Box(center=(float(x), float(y), h / 2), size=(float(sx), float(sy), h), yaw=yaw)
        )
    return boxes


def wall(thickness: float) -> Box:
    """A full-height wall across the map at x = 200 m."""
    return Box(center=(SIDE / 2, SIDE / 2, HEIGHT / 2), size=(thickness, SIDE, HEIGHT))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=HelpFormatter)
    ap.add_argument(
        "--boxes", type=number(int, 0), default=300, help="random boxes on the 400 m map"
    )
    ap.add_argument(
        "--repeats", type=number(int, 1), default=3, help="repeats; the median is reported"
    )
    ap.add_argument("--margin", type=number(float, 0), default=0.8, help="clearance checked, m")
    args = ap.parse_args(argv)
    boxes = random_boxes(args.boxes)
    scenes = [
        (f"400 m, {args.boxes} boxes", big_map("boxes", boxes)),
        (f"400 m, {args.boxes} boxes + 1 m wall", big_map("boxes_wall", [*boxes, wall(1.0)])),
        ("400 m, 1 m wall", big_map("wall_1", [wall(1.0)])),
        ("400 m, 0.2 m wall", big_map("wall_02", [wall(0.2)])),
        ("paper_urban", get_scene("paper_urban")),
    ]
    print(f"reachability at margin {args.margin:g} m; median of {args.repeats} runs")
    print(f"| {'scene':34s} | {'answer':12s} | {'grids, m':22s} | {'refined':>8s} | {'s':>6s} |")
    print(f"|{'-' * 36}|{'-' * 14}|{'-' * 24}|{'-' * 10}|{'-' * 8}|")
    for label, scene in scenes:
        times = []
        report: Reachability | None = None
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            report = reachability(scene, args.margin)
            times.append(time.perf_counter() - t0)
        assert report is not None
        grids = " ".join(f"{h:.2f}" for h in report.resolutions)
        refined = (
            f"{report.refined_cells}×{report.refined_factor}³" if report.refined_cells else "—"
        )
        print(
            f"| {label:34s} | {report.status:12s} | {grids:22s} | {refined:>8s} | "
            f"{statistics.median(times):6.2f} |"
        )


if __name__ == "__main__":
    raise SystemExit(run_script(main))
