"""Benchmark the World queries on a scene: closest obstacles, segment checks, rays, clearance.

Prints a table of per-query costs (median over repeats). Targets (issue 2): a closest-obstacle
query ≤ 30 µs per point within 5 m (batches of 5 points, the formation), a 2 m edge check
≤ 20 µs.

    python scripts/bench_world.py [--scene paper_urban] [--repeats 7]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from uav_env.cli.checks import HelpFormatter, run_script
from uav_env.scenario.io import get_scene
from uav_env.sim.world import World


def _median_us(fn: Callable[[], object], calls: int, per: int, repeats: int) -> float:
    """Median over ``repeats`` of the time per item (µs) of ``calls`` calls of ``per`` items."""
    fn()  # warm up (connects the client, fills caches)
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        samples.append((time.perf_counter() - t0) / (calls * per) * 1e6)
    return statistics.median(samples)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=HelpFormatter)
    ap.add_argument("--scene", default="paper_urban", help="shipped scene name or file")
    ap.add_argument("--repeats", type=int, default=7, help="repeats; the median is reported")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error(f"--repeats: must be ≥ 1, got {args.repeats}")
    try:
        scene = get_scene(args.scene)
    except ValueError as exc:
        ap.error(str(exc))
    world = World(scene)
    rng = np.random.default_rng(0)
    lo, hi = np.asarray(scene.bounds_min), np.asarray(scene.bounds_max)
    pts = rng.uniform(lo, hi, (4096, 3))
    free = pts[world.is_free(pts, 0.8)]
    dirs = rng.normal(size=(len(free), 3))
    ends = free + 2.0 * dirs / np.linalg.norm(dirs, axis=1)[:, None]
    batch5 = [free[i : i + 5] for i in range(0, 500, 5)]
    it = iter(range(10**9))

    def closest5() -> object:
        return world.closest_obstacles(batch5[next(it) % len(batch5)], 5.0)

    def nearby5() -> object:
        return world.nearby_obstacles(batch5[next(it) % len(batch5)], 5.0, 4)

    def edge1() -> object:
        i = next(it) % len(free)
        return world.segments_free(free[i : i + 1], ends[i : i + 1], 0.8)

    def edge1_single() -> object:
        i = next(it) % len(free)
        return world.segment_free(free[i], ends[i], 0.8)

    def edges64() -> object:
        i = next(it) % (len(free) - 64)
        return world.segments_free(free[i : i + 64], ends[i : i + 64], 0.8)

    lidar_o = np.repeat(free[:5], 64, axis=0)
    lidar_d = rng.normal(size=(len(lidar_o), 3))
    lidar_e = lidar_o + 5.0 * lidar_d / np.linalg.norm(lidar_d, axis=1)[:, None]

    def rays() -> object:
        return world.ray_cast(lidar_o, lidar_e)

    # a path across the map resampled every 0.2 m (DASRRT* module E's point checks)
    path = np.linspace(np.asarray(scene.start), np.asarray(scene.goal), 800)

    def clearance_path() -> object:
        return world.clearance(path, radius=0.8)

    def clearance1() -> object:  # DASRRT* module C's d_obs of one node
        return world.clearance(free[next(it) % len(free)][None, :], radius=6.25)

    r = args.repeats
    rows = [
        (
            "closest_obstacles, 5 points, r = 5 m",
            "per point",
            _median_us(closest5, 400, 5, r),
            30.0,
        ),
        (
            "nearby_obstacles k=4, 5 points, r = 5 m",
            "per point",
            _median_us(nearby5, 400, 5, r),
            None,
        ),
        ("segments_free, one 2 m edge", "per edge", _median_us(edge1, 2000, 1, r), 20.0),
        (
            "segment_free (single-edge path), one 2 m edge",
            "per edge",
            _median_us(edge1_single, 2000, 1, r),
            20.0,
        ),
        ("segments_free, batch of 64 2 m edges", "per edge", _median_us(edges64, 100, 64, r), 20.0),
        ("ray_cast, batch of 320 rays of 5 m", "per ray", _median_us(rays, 50, 320, r), None),
        ("clearance, 1 point, r = 6.25 m", "per point", _median_us(clearance1, 400, 1, r), None),
        (
            "clearance, 800 path points, r = 0.8 m",
            "per point",
            _median_us(clearance_path, 20, 800, r),
            None,
        ),
    ]
    counts = ", ".join(f"{k}: {v}" for k, v in sorted(scene.counts().items()))
    print(f"scene {scene.name} ({counts}); median of {r} repeats")
    print(f"| {'query':46s} | {'unit':9s} | {'µs':>7s} | {'target µs':>9s} |")
    print(f"|{'-' * 48}|{'-' * 11}|{'-' * 9}|{'-' * 11}|")
    for name, unit, us, target in rows:
        tgt = f"≤ {target:.0f}" if target else "—"
        print(f"| {name:46s} | {unit:9s} | {us:7.2f} | {tgt:>9s} |")
    world.close()


if __name__ == "__main__":
    raise SystemExit(run_script(main))
