"""Benchmark memory over many cities: the resident memory of a batched env flying fresh cities.

``random_city`` with ``mission.pool_size = 0`` builds, plans and flies a new city at every
reset. ``--num-envs`` missions fly ``--steps`` steps each (zero actions) and start again on a
new city, until ``--cities`` cities have been flown; every ``--every`` cities the process's
resident memory is printed. The line at the end is the growth after the warm-up (the first
fifth of the cities): flat memory means the worlds, paths and caches of cities no longer
flown are released (issue 20's target: flat after warm-up over 10,000 cities).

    python scripts/bench_memory.py [--cities 2000] [--num-envs 4] [--num-uavs 3] [--steps 2]
        [--every 200] [--n-max 1500] [--set GROUP.FIELD=VALUE ...]

Planning dominates the wall time, and memory does not depend on the planner's iterations, so
the global paths are planned with ``--n-max`` DASRRT* iterations (7,000 in the paper); the
path cache is in memory only (``mission.cache_dir = ""``: its bounded LRU is part of what is
measured).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from uav_env.cli.checks import HelpFormatter, resident_mb, run_script
from uav_env.cli.common import add_config_arguments, resolve_config


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=HelpFormatter)
    ap.add_argument("--cities", type=int, default=2000, help="fresh cities to fly")
    ap.add_argument("--num-envs", type=int, default=4, help="missions flown at once")
    ap.add_argument("--num-uavs", type=int, default=3, help="UAVs per mission")
    ap.add_argument("--steps", type=int, default=2, help="steps of each city's episode")
    ap.add_argument("--every", type=int, default=200, help="cities between memory readings")
    ap.add_argument("--n-max", type=int, default=1500, help="DASRRT* iterations per plan")
    ap.add_argument("--seed", type=int, default=0, help="seed of the missions' generators")
    add_config_arguments(ap)
    args = ap.parse_args(argv)
    for flag, value in (("--cities", args.cities), ("--num-envs", args.num_envs),
                        ("--num-uavs", args.num_uavs), ("--steps", args.steps),
                        ("--every", args.every), ("--n-max", args.n_max)):  # fmt: skip
        if value < 1:
            ap.error(f"{flag}: must be ≥ 1, got {value}")
    sets = [
        "mission.pool_size=0", 'mission.cache_dir=""', f"planner.n_max={args.n_max}",
        *args.sets,
    ]  # fmt: skip
    try:
        cfg = resolve_config(args.config, sets)
    except ValueError as exc:
        ap.error(str(exc))
    from uav_env import make_vector_env

    b, n = args.num_envs, args.num_uavs
    venv = make_vector_env(b, "random_city", num_uavs=n, max_cycles=args.steps, config=cfg)
    t0 = time.perf_counter()
    venv.reset(seed=args.seed)
    cities = b
    readings: list[tuple[int, float]] = [(cities, resident_mb())]
    print(f"random_city, pool_size 0, {b} missions × {n} UAVs, {args.steps} steps a city, "
          f"DASRRT* n_max {args.n_max}")  # fmt: skip
    print(f"{'cities':>7} | {'RSS MB':>7} | {'wall s':>7}")
    print(f"{cities:>7} | {readings[0][1]:>7.1f} | {time.perf_counter() - t0:>7.1f}", flush=True)
    zeros = np.zeros((b, n, 3))
    next_reading = args.every
    while cities < args.cities:
        _, _, _, _, infos = venv.step(zeros)
        cities += int(infos["mission_done"].sum())
        if cities >= next_reading:
            readings.append((cities, resident_mb()))
            print(f"{cities:>7} | {readings[-1][1]:>7.1f} | {time.perf_counter() - t0:>7.1f}",
                  flush=True)  # fmt: skip
            next_reading += args.every
    venv.close()
    warm = [r for r in readings if r[0] >= args.cities // 5]
    if len(warm) >= 2:
        grown = warm[-1][1] - warm[0][1]
        per_city = 1e3 * grown / max(warm[-1][0] - warm[0][0], 1)
        print(f"after warm-up ({warm[0][0]} cities): {grown:+.1f} MB over "
              f"{warm[-1][0] - warm[0][0]} cities ({per_city:+.2f} KB a city)")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(run_script(main))
