"""Monte Carlo planner experiments of paper Tables 2–4; results under ``runs/<name>/``.

    python -m scripts.experiment planners --scene paper_urban --seeds 50 --processes 2 --name cmp
    python -m scripts.experiment planners --planners rrt_star bit_star dasrrt_star --seeds 5
    python -m scripts.experiment ablation --scene paper_urban --seeds 50 --name ablation
    python -m scripts.experiment planners --planners rrt_star_apf --option rrt_star_apf.k_apf=2.0

``--config`` takes the YAML/JSON overrides of :class:`uav_env.config.Config` (its ``planner``
group: the common parameters, DASRRT*'s modules and reconstruction choices) and, under
``planner_options``, the comparison planners' own parameters by planner name
(:func:`uav_env.planning.experiments.load_run_config`); ``--option PLANNER.OPTION=VALUE``
sets one of those on the command line (Informed RRT*'s ``p_g``, RRT*-APF's ``k_apf``, BIT*'s
``batch_size``, OMPL's ``simplify`` ...), repeatable, over the file's.

``planners`` writes runs.csv, table2.md, table3.md (Welch p-values of DASRRT* vs each other
planner), config.yaml, experiment.yaml, paths.npz and path pictures; ``ablation`` writes
runs.csv, table4.md (the 12 module groups), config.yaml and ablation.png.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from tqdm import tqdm

from uav_env.planning import PLANNERS
from uav_env.planning.experiments import (
    ABLATION_GROUPS,
    resolve_run,
    run_ablation_experiment,
    run_planner_experiment,
)

DEFAULT_PLANNERS = (
    "rrt_star",
    "informed_rrt_star",
    "rrt_star_apf",
    "rrt_star_prime",
    "bit_star",
    "dasrrt_star",
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kind", choices=("planners", "ablation"), help="which experiment")
    ap.add_argument("--scene", default="paper_urban", help="shipped scene name or scene file")
    ap.add_argument("--config", default=None, help="YAML/JSON overrides of the defaults")
    ap.add_argument("--seeds", type=int, default=50, help="runs per planner / group")
    ap.add_argument("--processes", type=int, default=2, help="worker processes")
    ap.add_argument(
        "--planners",
        nargs="+",
        default=list(DEFAULT_PLANNERS),
        choices=sorted(PLANNERS),
        help="planners to compare (planners only)",
    )
    ap.add_argument(
        "--groups",
        nargs="+",
        default=list(ABLATION_GROUPS),
        choices=list(ABLATION_GROUPS),
        help="module groups (ablation only)",
    )
    ap.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="PLANNER.OPTION=VALUE",
        help="a comparison planner's own parameter, e.g. rrt_star_apf.k_apf=2.0 (planners only)",
    )
    ap.add_argument("--seconds", type=float, default=None, help="optional time cap per run, s")
    ap.add_argument("--name", default=None, help="run name (default: the experiment kind)")
    ap.add_argument("--runs-dir", default="runs", help="parent folder of the results")
    args = ap.parse_args(argv)

    if args.option and args.kind != "planners":
        ap.error("--option: only the planners experiment takes planner options")
    try:
        run = args.planners if args.kind == "planners" else []  # ablation: DASRRT* only
        config, options = resolve_run(args.config, run, args.option)
    except ValueError as exc:
        ap.error(str(exc))
    cfg = config.planner
    out = Path(args.runs_dir) / (args.name or args.kind)
    total = args.seeds * (len(args.planners) if args.kind == "planners" else len(args.groups))
    with tqdm(total=total, desc=args.kind, unit="run") as bar:

        def progress(done: int, _total: int) -> None:
            bar.update(done - bar.n)

        if args.kind == "planners":
            records = run_planner_experiment(
                args.scene, args.planners, args.seeds, cfg, args.processes, progress,
                out_dir=out, seconds=args.seconds, options=options,
            )  # fmt: skip
        else:
            records = run_ablation_experiment(
                args.scene, args.seeds, cfg, args.processes, progress,
                groups=args.groups, out_dir=out, seconds=args.seconds,
            )  # fmt: skip
    solved = sum(r.solved for r in records)
    print(f"{solved}/{len(records)} runs solved; results in {out}/")
    table = out / ("table2.md" if args.kind == "planners" else "table4.md")
    print(table.read_text(encoding="utf-8"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
