"""Benchmark the RRT* family and DASRRT* on a scene: time, path length, nodes, success.

Each planner runs once per seed (seeds 0..N−1, one core, iteration budget) and the table shows
the median over the runs (path length and first-solution time over the solved runs only).
Target (issue 3): on ``paper_urban`` at 7000 iterations, DASRRT* median wall time ≤ 1.0 s and
RRT* ≤ 2.5 s.

    python scripts/bench_planners.py [--scene paper_urban] [--iterations 7000] [--seeds 5]
        [--planners rrt_star dasrrt_star ...] [--groups A AB ... ABCDE]

``--groups`` adds DASRRT* ablation rows (paper Table 4), e.g. ``AB`` = modules A and B.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from uav_env.config import PlannerConfig
from uav_env.planning import Budget, PlanningProblem, PlanResult, make_planner
from uav_env.planning.metrics import max_turning_angle_deg
from uav_env.scenario.io import get_scene
from uav_env.world import World

DEFAULT_PLANNERS = [
    "rrt_star",
    "informed_rrt_star",
    "rrt_star_apf",
    "rrt_star_prime",
    "dasrrt_star",
]


def group_config(group: str) -> PlannerConfig:
    """The DASRRT* configuration of an ablation group such as ``"ABD"`` (A is always on)."""
    unknown = set(group.upper()) - set("ABCDE")
    if unknown or "A" not in group.upper():
        raise ValueError(f"group {group!r}: letters must be from ABCDE and include A")
    return PlannerConfig(**{f"module_{m}": m.upper() in group.upper() for m in "bcde"})


def _median(xs: list[float]) -> float:
    return statistics.median(xs) if xs else math.nan


def _row(label: str, runs: list[tuple[PlanResult, float, float]]) -> str:
    solved = [r for r, _, _ in runs if r.solved]
    wall = _median([w for _, w, _ in runs])
    cpu = _median([c for _, _, c in runs])
    length = _median([r.cost for r in solved])
    first = _median([r.time_first_solution for r in solved])
    nodes = _median([float(r.num_nodes) for r, _, _ in runs])
    turn = _median([max_turning_angle_deg(r.path) for r in solved])
    return (
        f"{label:<22} {len(solved):>2}/{len(runs):<2} {wall:>8.3f} {cpu:>8.3f} {first:>8.3f} "
        f"{length:>9.2f} {nodes:>7.0f} {turn:>7.1f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="paper_urban", help="shipped scene name or file")
    ap.add_argument("--iterations", type=int, default=7000, help="iteration budget per run")
    ap.add_argument("--seeds", type=int, default=5, help="runs per planner (seeds 0..N-1)")
    ap.add_argument("--planners", nargs="*", default=DEFAULT_PLANNERS, help="registry names")
    ap.add_argument("--groups", nargs="*", default=[], help="DASRRT* ablation groups, e.g. AB")
    args = ap.parse_args()

    world = World(get_scene(args.scene))
    cfg = PlannerConfig()
    problem = PlanningProblem.from_world(world, goal_tolerance=cfg.eps_goal, margin=cfg.delta_safe)
    budget = Budget(iterations=args.iterations)
    jobs: list[tuple[str, str, PlannerConfig | None]] = [(n, n, None) for n in args.planners]
    jobs += [(f"dasrrt_star[{g}]", "dasrrt_star", group_config(g)) for g in args.groups]

    print(f"scene {args.scene}, {args.iterations} iterations, seeds 0..{args.seeds - 1}")
    print(
        f"{'planner':<22} {'ok':>5} {'wall s':>8} {'cpu s':>8} {'first s':>8} "
        f"{'length m':>9} {'nodes':>7} {'turn °':>7}"
    )
    for label, name, config in jobs:
        runs = []
        for seed in range(args.seeds):
            planner = make_planner(name, config)
            t0, c0 = time.perf_counter(), time.process_time()
            res = planner.solve(problem, budget, np.random.default_rng(seed))
            runs.append((res, time.perf_counter() - t0, time.process_time() - c0))
        print(_row(label, runs), flush=True)
    world.close()


if __name__ == "__main__":
    main()
