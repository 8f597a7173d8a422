"""The main job on the shipped defaults: load ``paper_urban``, summarise it, plan it, draw it.

    uav-formation demo [--scene paper_urban] [--config overrides.yaml] [--out runs/demo]

Writes ``scene_top.png``, ``scene_3d.png``, ``path.csv``, ``summary.json`` and the resolved
``config.yaml`` to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from uav_env.config import load_config, save_config
from uav_env.planning import Budget, PlanningProblem, make_planner
from uav_env.planning.metrics import path_metrics
from uav_env.scenario.io import get_scene
from uav_env.scenario.occupancy import free_fraction
from uav_env.scenario.plot import draw_scene_3d, draw_scene_top
from uav_env.sim.world import World


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="paper_urban", help="shipped scene name or scene file")
    ap.add_argument("--config", default=None, help="YAML/JSON overrides of the defaults")
    ap.add_argument("--planner", default="dasrrt_star", help="registered planner name")
    ap.add_argument("--seed", type=int, default=0, help="planner seed")
    ap.add_argument("--out", default="runs/demo", help="output folder")
    args = ap.parse_args(argv)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = load_config(args.config)
    save_config(cfg, out / "config.yaml")
    scene = get_scene(args.scene)
    world = World(scene, cfg.world)

    start, goal = np.asarray(scene.start), np.asarray(scene.goal)
    straight = float(np.linalg.norm(goal - start))
    blocked = not world.segment_free(start, goal, cfg.planner.delta_safe)
    summary: dict[str, object] = {
        "scene": scene.name,
        "bounds_m": [list(scene.bounds_min), list(scene.bounds_max)],
        "obstacles": scene.counts(),
        "free_space_fraction": round(free_fraction(scene, 1.0), 4),
        "straight_line_m": round(straight, 2),
        "straight_line_blocked": blocked,
        "num_uavs": scene.formation.num_uavs,
    }
    print(f"scene {scene.name}: {' x '.join(f'{e:g}' for e in scene.extent)} m")
    for kind, n in sorted(scene.counts().items()):
        print(f"  {kind:18s} {n:4d}")
    print(f"  free-space fraction (1 m grid): {summary['free_space_fraction']:.3f}")
    print(f"  straight start-goal line {straight:.1f} m, blocked: {blocked}")

    problem = PlanningProblem.from_world(
        world, goal_tolerance=cfg.planner.eps_goal, margin=cfg.planner.delta_safe
    )
    planner = make_planner(args.planner, cfg.planner)
    t0 = time.perf_counter()
    result = planner.solve(
        problem, Budget(iterations=cfg.planner.n_max), np.random.default_rng(args.seed)
    )
    wall = time.perf_counter() - t0
    path = result.path
    if result.solved:
        m = path_metrics(path)
        summary["plan"] = {
            "planner": args.planner,
            "seed": args.seed,
            "length_m": round(result.cost, 2),
            "length_ratio": round(result.cost / straight, 3),
            "nodes": result.num_nodes,
            "time_s": round(wall, 3),
            "time_first_solution_s": round(result.time_first_solution, 3),
            "max_turn_deg_resampled_1m": round(m.max_turn_deg_resampled, 2),
        }
        np.savetxt(out / "path.csv", path, delimiter=",", header="x,y,z", comments="")
        print(
            f"{args.planner}: path {result.cost:.1f} m ({result.cost / straight:.3f} x "
            f"straight), {result.num_nodes} nodes, {wall:.2f} s, max turn "
            f"{m.max_turn_deg_resampled:.1f} deg (1 m resampled)"
        )
    else:
        summary["plan"] = {"planner": args.planner, "seed": args.seed, "solved": False}
        (out / "path.csv").unlink(missing_ok=True)  # an earlier run's path is not this one
        print(f"{args.planner}: no path found within {cfg.planner.n_max} iterations")

    fig, ax = plt.subplots(figsize=(12, 5.5))
    draw_scene_top(ax, scene)
    if result.solved:
        ax.plot(path[:, 0], path[:, 1], "b-", lw=1.8, label=f"{args.planner} path")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"{scene.name}: top view (grey = height)")
    fig.tight_layout()
    fig.savefig(out / "scene_top.png", dpi=120)
    plt.close(fig)

    fig = plt.figure(figsize=(12, 6))
    ax3 = fig.add_subplot(projection="3d")
    draw_scene_3d(ax3, scene)
    if result.solved:
        ax3.plot(path[:, 0], path[:, 1], path[:, 2], "b-", lw=1.8)
    ax3.view_init(elev=35, azim=-65)
    ax3.set_title(f"{scene.name}: 3D view")
    fig.tight_layout()
    fig.savefig(out / "scene_3d.png", dpi=120)
    plt.close(fig)

    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    wrote = ["scene_top.png", "scene_3d.png", "summary.json", "config.yaml"]
    if result.solved:
        wrote.insert(2, "path.csv")
    print(f"wrote {out}/: {', '.join(wrote)}")
    world.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
