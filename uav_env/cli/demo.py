"""The main job on the shipped defaults: plan ``paper_urban`` with DASRRT* and fly its 5-UAV
formation with the paper's hierarchical controller.

    uav-formation demo [--scene paper_urban] [--policy hierarchical] [--config run.yaml]
                       [--set GROUP.FIELD=VALUE] [--seed 0] [--iterations N] [--seconds S]
                       [--out runs/demo]

Prints a summary of the scene, the global path and the flight's metrics, and writes to
``--out`` everything ``uav-formation fly`` writes (``summary.json``, ``summary.md``, the
trajectory, the pictures, ``flight.gif``, ``config.yaml``). Exits 1 when the mission fails.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from uav_env.cli.checks import HelpFormatter
from uav_env.cli.common import (
    add_budget_arguments,
    add_config_arguments,
    add_policy_argument,
    number,
    policy_config,
    resolve_mission_config,
)
from uav_env.cli.fly import check_scenario, fly_mission, metric_table
from uav_env.planning.metrics import path_metrics
from uav_env.scenario.io import get_scene
from uav_env.scenario.occupancy import free_fraction
from uav_env.sim.world import World


def main(argv: list[str] | None = None) -> int:
    from baselines import POLICIES

    ap = argparse.ArgumentParser(
        prog="uav-formation demo",
        description=__doc__.splitlines()[0],
        formatter_class=HelpFormatter,
    )
    ap.add_argument("--scene", default="paper_urban", help="shipped scene name or scene file")
    add_policy_argument(ap, POLICIES)
    ap.add_argument("--seed", type=number(int, 0), default=0, help="the episode's seed")
    add_budget_arguments(ap)
    ap.add_argument(
        "--gif-every", type=number(int, 0), default=10, help="a GIF frame every N steps (0: none)"
    )
    ap.add_argument("--out", default="runs/demo", help="output folder")
    add_config_arguments(ap)
    args = ap.parse_args(argv)
    try:
        check_scenario(args.scene)
    except ValueError as exc:  # the check names fly's flag
        ap.error(str(exc).replace("--scenario", "--scene", 1))
    try:
        cfg = policy_config(args.policy, resolve_mission_config(args))
        scene = get_scene(args.scene)
    except ValueError as exc:
        ap.error(str(exc))

    world = World(scene, cfg.world)
    start, goal = np.asarray(scene.start), np.asarray(scene.goal)
    straight = float(np.linalg.norm(goal - start))
    blocked = not world.segment_free(start, goal, cfg.planner.delta_safe)
    world.close()
    print(f"scene {scene.name}: {' x '.join(f'{e:g}' for e in scene.extent)} m")
    for kind, n in sorted(scene.counts().items()):
        print(f"  {kind:18s} {n:4d}")
    print(f"  free-space fraction (1 m grid): {free_fraction(scene, 1.0):.3f}")
    print(f"  straight start-goal line {straight:.1f} m, blocked: {blocked}")

    out = Path(args.out)
    n = scene.formation.num_uavs
    print(f"planning with {cfg.mission.planner} and flying {n} UAVs with {args.policy} ...")
    try:
        result = fly_mission(
            args.scene, n, args.policy, cfg, out, seed=args.seed, gif_every=args.gif_every
        )
    except RuntimeError as exc:  # no global path within the budget
        print(f"error: {exc}", file=sys.stderr)
        return 1
    path = np.loadtxt(out / "path.csv", delimiter=",", skiprows=1)
    m = path_metrics(path)
    print(
        f"{cfg.mission.planner}: path {m.length:.1f} m ({m.length / straight:.3f} x straight), "
        f"max turn {m.max_turn_deg_resampled:.1f} deg (1 m resampled)"
    )
    print(metric_table(result.summary))
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    summary["path_length_m"] = round(m.length, 2)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {out}/: summary.json, summary.md, trajectory.csv/.npz, pictures (*.png), "
          f"{'flight.gif, ' if args.gif_every else ''}config.yaml")  # fmt: skip
    return 0 if result.summary.get("success") else 1


if __name__ == "__main__":
    sys.exit(main())
