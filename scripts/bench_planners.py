"""Benchmark the RRT* family and DASRRT* on a scene: time, path length, nodes, success.

Each planner runs once per seed (seeds ``S..S+N−1``, iteration budget, each run on one
core), the rows' runs of one seed one after the other (so that a load that comes and goes
on a shared machine falls on every row alike), and the table shows the median over the
runs (path length, first-solution time and turning angles over the solved runs only).
``turn1m °`` is the maximum turning angle of the path resampled every 1 m (docs/model.md
§2.8: comparable across planners). ``Φ-box %`` is the share of the map box inside DASRRT*
module D's ellipsoid ``Φ ≤ c_best`` at the tree's final best cost
(:func:`uav_env.planning.metrics.ellipse_share`): what D can retire is the rest.
Target (issue 3): on ``paper_urban`` at 7000 iterations, DASRRT* median wall time ≤ 1.0 s
and RRT* ≤ 2.5 s.

    python scripts/bench_planners.py [--scene paper_urban] [--iterations 7000] [--seeds 5]
        [--seed-start 0] [--processes 1] [--planners rrt_star dasrrt_star ...]
        [--groups A AB ... ABCDE] [--city SEED | --cities A-B] [--config run.yaml]
        [--set planner.lambda_p=0.0016 ...]

``--groups`` adds DASRRT* ablation rows (paper Table 4), e.g. ``AB`` = modules A and B.
``--processes 2`` runs the seeds in two worker processes (each builds its own World; the
times are still single-core times per run). ``--city SEED`` benchmarks
``random_city(seed)`` instead of ``--scene``; ``--cities A-B`` every city of the range (the
rows pool the runs of all of them: cities × seeds per planner). ``--config`` is a
configuration file (:func:`uav_env.config.load_config`): its ``planner`` group and the
comparison planners' own parameters (``planner_options``) apply to every row; ``--set
GROUP.FIELD=VALUE`` overrides any field over the file's, as in every command (the group
rows keep their module switches). A cell of a planner that solved no run
is ``–``, not ``nan``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from uav_env.cli.checks import HelpFormatter, require_extras, run_script
from uav_env.cli.common import (
    add_budget_arguments,
    add_config_arguments,
    resolve_config,
    seed_range,
)
from uav_env.config import PlannerConfig, PlannerOptions, override
from uav_env.planning import PLANNERS, Budget, PlanningProblem, make_planner
from uav_env.planning.metrics import ellipse_share, max_turning_angle_deg, resample_path
from uav_env.scenario.io import get_scene
from uav_env.sim.world import World

DEFAULT_PLANNERS = [
    "rrt_star",
    "informed_rrt_star",
    "rrt_star_apf",
    "rrt_star_prime",
    "dasrrt_star",
]

#: one run's numbers: solved, wall s, cpu s, first-solution s, length m, nodes, max turn °,
#: max turn on the 1 m resampled path °, share of the box inside Φ ≤ the tree's best cost.
Run = tuple[bool, float, float, float, float, int, float, float, float]

_WORKER: dict[str, object] = {}


def group_config(group: str, base: PlannerConfig | None = None) -> PlannerConfig:
    """The DASRRT* configuration of an ablation group such as ``"ABD"`` (A is always on).

    Args:
        group: module letters.
        base: the configuration whose module switches are set (defaults when ``None``).
    """
    unknown = set(group.upper()) - set("ABCDE")
    if unknown or "A" not in group.upper():
        raise ValueError(f"group {group!r}: letters must be from ABCDE and include A")
    switches = {f"module_{m}": m.upper() in group.upper() for m in "bcde"}
    return override(base if base is not None else PlannerConfig(), switches)


def _median(xs: list[float]) -> float:
    return statistics.median(xs) if xs else math.nan


def _cell(value: float, width: int, digits: int) -> str:
    """``value`` right-aligned, or ``–`` when there is none (no solved run)."""
    return f"{'–':>{width}}" if math.isnan(value) else f"{value:>{width}.{digits}f}"


def _init(scene: str, city: int | None, cfg: PlannerConfig) -> None:
    """Worker set-up: the World and the problem (ε_goal and δ_safe from ``cfg``)."""
    if city is not None:
        from uav_env.scenario.random_city import random_city

        world = World(random_city(city))
    else:
        world = World(get_scene(scene))
    problem = PlanningProblem.from_world(world, goal_tolerance=cfg.eps_goal, margin=cfg.delta_safe)
    # a short plan first, so that no row's first run pays for the world's caches (its swept
    # shapes are made on first use)
    make_planner("rrt_star", cfg).solve(problem, Budget(iterations=500), np.random.default_rng(0))
    _WORKER["problem"] = problem
    _WORKER["world"] = world


def _one(job: tuple[str, PlannerConfig, PlannerOptions, int, int, float | None]) -> Run:
    name, config, options, seed, iterations, seconds = job
    problem = _WORKER["problem"]
    assert isinstance(problem, PlanningProblem)
    planner = make_planner(name, config, options=options)
    t0, c0 = time.perf_counter(), time.process_time()
    budget = Budget(iterations=iterations, seconds=seconds)
    res = planner.solve(problem, budget, np.random.default_rng(seed))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    turn = max_turning_angle_deg(res.path) if res.solved else math.nan
    turn1 = max_turning_angle_deg(resample_path(res.path, 1.0)) if res.solved else math.nan
    first = res.time_first_solution
    trace = res.best_cost_trace
    share = math.nan
    if res.solved and trace.size and math.isfinite(trace[-1]):
        p = problem
        share = ellipse_share(p.bounds_min, p.bounds_max, p.start, p.goal, float(trace[-1]))
    return (res.solved, wall, cpu, first, res.cost, res.num_nodes, turn, turn1, share)


def _row(label: str, runs: list[Run]) -> str:
    ok = [r for r in runs if r[0]]
    wall = _median([r[1] for r in runs])
    cpu = _median([r[2] for r in runs])
    first = _median([r[3] for r in ok])
    length = _median([r[4] for r in ok])
    nodes = _median([float(r[5]) for r in runs])
    turn = _median([r[6] for r in ok])
    turn1 = _median([r[7] for r in ok])
    share = _median([100.0 * r[8] for r in ok if not math.isnan(r[8])])
    return (
        f"{label:<22} {len(ok):>2}/{len(runs):<2} {wall:>7.3f} {cpu:>7.3f} {_cell(first, 7, 3)} "
        f"{_cell(length, 8, 2)} {nodes:>6.0f} {_cell(turn, 6, 1)} {_cell(turn1, 7, 1)} "
        f"{_cell(share, 6, 1)}"
    )


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=HelpFormatter)
    ap.add_argument("--scene", default="paper_urban", help="shipped scene name or file")
    where_ = ap.add_mutually_exclusive_group()
    where_.add_argument("--city", type=int, default=None, help="use random_city(SEED) instead")
    where_.add_argument(
        "--cities", type=seed_range, default=None, help="every random_city of A-B (or 0 … N-1)"
    )
    add_budget_arguments(ap, iterations=7000)
    ap.add_argument("--seeds", type=int, default=5, help="runs per planner")
    ap.add_argument("--seed-start", type=int, default=0, help="first seed")
    ap.add_argument("--processes", type=int, default=1, help="worker processes (≥ 1)")
    ap.add_argument(
        "--planners",
        nargs="*",
        default=DEFAULT_PLANNERS,
        metavar="PLANNER",
        help=f"registered names (known: {' '.join(sorted(PLANNERS))})",
    )
    ap.add_argument("--groups", nargs="*", default=[], help="DASRRT* ablation groups, e.g. AB")
    add_config_arguments(ap)
    args = ap.parse_args(argv)
    try:
        for flag, value, low in (
            ("--seeds", args.seeds, 1),
            ("--seed-start", args.seed_start, 0), ("--processes", args.processes, 1),
        ):  # fmt: skip
            if value < low:
                raise ValueError(f"{flag}: must be ≥ {low}, got {value}")
        if args.city is not None and args.city < 0:
            raise ValueError(f"--city: must be ≥ 0, got {args.city}")
        cfg = resolve_config(args.config, args.sets)
        base = cfg.planner
        options = cfg.planner_options
        for name in args.planners:  # an unknown name fails here, in make_planner
            make_planner(name, base, options=options)
        require_extras(args.planners)
        groups = {g: group_config(g, base) for g in args.groups}
        if args.city is None:
            get_scene(args.scene)
    except ValueError as exc:
        ap.error(str(exc))

    jobs: list[tuple[str, str, PlannerConfig]] = [(n, n, base) for n in args.planners]
    jobs += [(f"dasrrt_star[{g}]", "dasrrt_star", c) for g, c in groups.items()]
    seeds = range(args.seed_start, args.seed_start + args.seeds)

    cities: list[int | None] = list(args.cities) if args.cities is not None else [args.city]
    if args.cities is not None:
        where = f"random_city {args.cities.start}–{args.cities.stop - 1} ({len(args.cities)})"
    elif args.city is not None:
        where = f"random_city({args.city})"
    else:
        where = args.scene
    extra = f", config {args.config}" if args.config else ""
    extra += f", set {' '.join(args.sets)}" if args.sets else ""
    print(
        f"scene {where}, {args.iterations} iterations"
        + (f" or {args.seconds} s" if args.seconds is not None else "")
        + f", seeds {seeds.start}..{seeds.stop - 1}{extra}"
    )
    print(
        f"{'planner':<22} {'ok':>5} {'wall s':>7} {'cpu s':>7} {'first s':>7} "
        f"{'length m':>8} {'nodes':>6} {'turn °':>6} {'turn1m °':>7} {'Φ-box %':>6}"
    )
    runs: dict[str, list[Run]] = {label: [] for label, _, _ in jobs}
    for city in cities:  # one pool per scene: its workers build that scene's World
        init = (args.scene, city, base)
        # seed by seed, every row's run of a seed after the other's, so that the rows share
        # whatever else the machine is doing (a row after row order lets a load that comes
        # and goes favour one of them)
        work = [
            (label, (name, config, options, s, args.iterations, args.seconds))
            for s in seeds
            for label, name, config in jobs
        ]
        with ProcessPoolExecutor(args.processes, initializer=_init, initargs=init) as ex:
            for (label, _job), run in zip(work, ex.map(_one, [w for _, w in work]), strict=True):
                runs[label].append(run)
    for label, _, _ in jobs:
        print(_row(label, runs[label]), flush=True)


if __name__ == "__main__":
    raise SystemExit(run_script(main))
