"""Plan one mission with one or more planners and draw the result.

    uav-formation plan --scene paper_urban --planner dasrrt_star --seed 0 --out runs/plan
    uav-formation plan --planner bit_star --planner ompl_bit_star --config overrides.yaml
    uav-formation plan --planner rrt_star_apf --option rrt_star_apf.k_apf=2.0
    uav-formation plan --planner dasrrt_star --set planner.step_mode=paper

``--config`` is a configuration file (:func:`uav_env.config.load_config`; the comparison
planners' own parameters are its ``planner_options`` group); ``--set GROUP.FIELD=VALUE``
overrides any field, ``--option PLANNER.OPTION=VALUE`` one of a planner's own parameters
(the field of its ``planner_options`` group: :mod:`uav_env.experiments.runfiles`).

Writes to ``--out``: ``<planner>_path.csv`` (x, y, z in m), ``metrics.json`` (Table 2 metrics
and the settings each planner used), ``paths_top.png``, ``paths_3d.png``,
``tree_growth.png`` (one row per planner: its tree at 1/3, 2/3, 3/3 of the iterations) and
the resolved ``config.yaml``. The scene, the budget, the seed and the problem (start and goal
in bounds and clear of obstacles) are checked before anything is written (bad input is a
usage error, exit 2), and so is a goal the obstacles close off at δ_safe
(:func:`uav_env.scenario.reachability.reachability`: ``unreachable.png`` draws where, and no
planner runs); the files are written once every planner has run, and a re-run into
the same folder replaces all of them (a planner that no longer solves leaves no stale
path file). Exit status 1 when no planner solved.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from tqdm import tqdm

from uav_env.cli.checks import HelpFormatter, require_extras
from uav_env.cli.common import add_config_arguments
from uav_env.config import save_config
from uav_env.experiments.plots import plot_paths_3d, plot_paths_top, plot_tree_growth
from uav_env.experiments.runfiles import check_unique, resolve_run
from uav_env.experiments.store import check_output_dir, prepare_output_dir
from uav_env.planning import PLANNERS, Budget, PlanningProblem, PlanResult, make_planner
from uav_env.planning.metrics import check_path, path_metrics
from uav_env.scenario.io import get_scene
from uav_env.scenario.reachability import Reachability, reachability
from uav_env.sim.world import World


def _jsonable(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return str(value)


#: the files this script writes (the path files of every registered planner, so a re-run
#: removes those of planners that no longer solve or are no longer asked for).
PLAN_OUTPUTS = (
    *(f"{name}_path.csv" for name in sorted(PLANNERS)),
    "metrics.json",
    "config.yaml",
    "paths_top.png",
    "paths_3d.png",
    "tree_growth.png",
)


def plot_unreachable(scene: object, report: Reachability, path: Path) -> None:
    """The scene's top view with the closed-off region of ``report`` (a PNG at ``path``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from uav_env.scenario.plot import draw_reachability, draw_scene_top
    from uav_env.scenario.scene import Scene

    assert isinstance(scene, Scene)
    ext = scene.extent
    fig, ax = plt.subplots(figsize=(9.0, max(3.0, min(9.0, 9.0 * ext[1] / ext[0]))))
    draw_scene_top(ax, scene)
    draw_reachability(ax, report)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=HelpFormatter)
    ap.add_argument("--scene", default="paper_urban", help="shipped scene name or scene file")
    add_config_arguments(ap)
    ap.add_argument(
        "--planner",
        action="append",
        metavar="PLANNER",
        help="registered planner name (repeat for several; default dasrrt_star; "
        f"known: {' '.join(sorted(PLANNERS))})",
    )
    ap.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="PLANNER.OPTION=VALUE",
        help="a comparison planner's own parameter, e.g. rrt_star_apf.k_apf=2.0: the field "
        "of its planner_options group (repeatable), applied after --set",
    )
    ap.add_argument("--seed", type=int, default=0, help="planner seed")
    ap.add_argument(
        "--iterations", type=int, default=None, help="iteration budget (default: planner.n_max)"
    )
    ap.add_argument("--seconds", type=float, default=None, help="optional wall-time cap, s")
    ap.add_argument("--out", default="runs/plan", help="output folder")
    args = ap.parse_args(argv)
    planners = args.planner or ["dasrrt_star"]
    out = Path(args.out)
    try:
        check_unique("--planner", planners)
        if args.seed < 0:
            raise ValueError(f"--seed: must be ≥ 0, got {args.seed}")
        if args.iterations is not None and args.iterations < 1:
            raise ValueError(f"--iterations: must be ≥ 1, got {args.iterations}")
        check_output_dir(out)
        cfg = resolve_run(args.config, planners, sets=args.sets, options=args.option)
        made = {
            name: make_planner(name, cfg.planner, options=cfg.planner_options) for name in planners
        }
        require_extras(planners)
        iterations = args.iterations if args.iterations is not None else cfg.planner.n_max
        try:
            budget = Budget(iterations=iterations, seconds=args.seconds)
        except ValueError as exc:
            raise ValueError(f"--seconds: {exc}") from None
        scene = get_scene(args.scene)
    except ValueError as exc:
        ap.error(str(exc))

    plans: dict[str, object] = {}
    report: dict[str, object] = {"scene": scene.name, "seed": args.seed, "plans": plans}
    paths: dict[str, np.ndarray] = {}
    results: dict[str, PlanResult] = {}
    with World(scene, cfg.world) as world:
        problem = PlanningProblem.from_world(
            world, goal_tolerance=cfg.planner.eps_goal, margin=cfg.planner.delta_safe
        )
        try:
            problem.validate()
        except ValueError as exc:
            ap.error(f"{scene.name}: {exc}")
        reach = reachability(scene, cfg.planner.delta_safe)
        if reach.status == "disconnected":  # no planner spends its budget on it
            out.mkdir(parents=True, exist_ok=True)
            picture = out / "unreachable.png"
            plot_unreachable(scene, reach, picture)
            ap.error(f"--scene {args.scene}: {reach.describe(scene.name)}; drawn in {picture}")
        for name in tqdm(planners, desc="planning", unit="planner"):
            result = made[name].solve(problem, budget, np.random.default_rng(args.seed))
            free = result.solved and check_path(world, result.path, problem.margin)
            m = path_metrics(result)
            plans[name] = {
                "solved": bool(result.solved and free),
                "collision_free": bool(free),
                "iterations": result.iterations,
                "total_time_s": result.total_time,
                "time_first_solution_s": result.time_first_solution,
                **m._asdict(),
                "settings": result.settings,
            }
            if result.solved and free:
                paths[name] = result.path
            results[name] = result
            tqdm.write(
                f"{name}: solved={result.solved and free} length={m.length:.2f} m "
                f"nodes={result.num_nodes} time={result.total_time:.2f} s"
            )
    prepare_output_dir(out, PLAN_OUTPUTS)
    save_config(cfg, out / "config.yaml")
    for name, path in paths.items():
        np.savetxt(
            out / f"{name}_path.csv", path, delimiter=",", header="x,y,z", comments="", fmt="%.4f"
        )
    (out / "metrics.json").write_text(json.dumps(_jsonable(report), indent=2) + "\n", "utf-8")
    plot_paths_top(scene, paths, out / "paths_top.png", title=f"{scene.name}, seed {args.seed}")
    plot_paths_3d(scene, paths, out / "paths_3d.png")
    plot_tree_growth(scene, results, out / "tree_growth.png")
    print(f"wrote {out}/")
    return 0 if paths else 1


if __name__ == "__main__":
    raise SystemExit(main())
