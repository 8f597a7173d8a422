"""Monte Carlo planner experiments of paper Tables 2–4; results under ``runs/<name>/``.

    uav-formation experiment planners --scene paper_urban --seeds 50 --processes 2 --name cmp
    uav-formation experiment planners --planners rrt_star bit_star dasrrt_star --seeds 5
    uav-formation experiment ablation --scene paper_urban --seeds 50 --name ablation
    uav-formation experiment planners --planners rrt_star_apf --option rrt_star_apf.k_apf=2.0

``--config`` takes the YAML/JSON overrides of :class:`uav_env.config.Config` (its ``planner``
group: the common parameters, DASRRT*'s modules and reconstruction choices) and, under
``planner_options``, the comparison planners' own parameters by planner name
(:func:`uav_env.experiments.runfiles.load_run_config`); ``--option PLANNER.OPTION=VALUE``
sets one of those on the command line (Informed RRT*'s ``p_g``, RRT*-APF's ``k_apf``, BIT*'s
``batch_size``, OMPL's ``simplify`` ...), repeatable, over the file's.

Of the run file's groups the experiments use ``planner`` and ``world``; a note on stderr
names any other group it sets (they do not change a plan).

``planners`` writes runs.csv, table2.md, table3.md (Welch p-values of DASRRT* vs each other
planner), config.yaml, experiment.yaml, paths.npz and path pictures; ``ablation`` writes
runs.csv, table4.md (the 12 module groups), config.yaml, experiment.yaml, paths.npz and
ablation.png. Everything is checked before the first run (bad input is a usage error, exit
2); a re-run with the same name replaces all of these files.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from tqdm import tqdm

from uav_env.config import Config
from uav_env.experiments.planning import (
    ABLATION_GROUPS,
    check_run,
    run_ablation_experiment,
    run_planner_experiment,
)
from uav_env.experiments.runfiles import check_output_dir, check_unique, resolve_run
from uav_env.planning import PLANNERS

DEFAULT_PLANNERS = (
    "rrt_star",
    "informed_rrt_star",
    "rrt_star_apf",
    "rrt_star_prime",
    "bit_star",
    "dasrrt_star",
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("kind", choices=("planners", "ablation"), help="which experiment")
    ap.add_argument("--scene", default="paper_urban", help="shipped scene name or scene file")
    ap.add_argument("--config", default=None, help="YAML/JSON overrides of the defaults")
    ap.add_argument("--seeds", type=int, default=50, help="runs per planner / group")
    ap.add_argument(
        "--processes", type=int, default=2, help="worker processes (0 or 1: in this process)"
    )
    ap.add_argument(
        "--planners",
        nargs="+",
        default=None,
        metavar="PLANNER",
        help=f"planners to compare (planners only; default: {' '.join(DEFAULT_PLANNERS)}; "
        f"known: {' '.join(sorted(PLANNERS))})",
    )
    ap.add_argument(
        "--groups",
        nargs="+",
        default=None,
        choices=list(ABLATION_GROUPS),
        help="module groups (ablation only; default: all 12)",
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
    if args.planners is not None and args.kind != "planners":
        ap.error(
            "--planners: only the planners experiment takes planners (ablation runs dasrrt_star)"
        )
    if args.groups is not None and args.kind != "ablation":
        ap.error("--groups: only the ablation experiment takes module groups")
    args.planners = args.planners or list(DEFAULT_PLANNERS)
    args.groups = args.groups or list(ABLATION_GROUPS)
    out = Path(args.runs_dir) / (args.name or args.kind)
    try:
        check_unique("--planners", args.planners)
        check_unique("--groups", args.groups)
        check_output_dir(out)
        run = args.planners if args.kind == "planners" else []  # ablation: DASRRT* only
        config, options = resolve_run(args.config, run, args.option)
        scene = check_run(
            args.scene, config.planner, config.world,
            seeds=args.seeds, processes=args.processes, seconds=args.seconds,
        )  # fmt: skip
    except ValueError as exc:
        ap.error(str(exc))
    unused = [
        f.name
        for f in dataclasses.fields(Config)
        if f.name not in ("planner", "world")
        and getattr(config, f.name) != getattr(Config(), f.name)
    ]
    if unused:
        print(
            f"note: {args.config} sets {', '.join(unused)}, which planning does not use",
            file=sys.stderr,
        )
    cfg = config.planner
    total = args.seeds * (len(args.planners) if args.kind == "planners" else len(args.groups))
    with tqdm(total=total, desc=args.kind, unit="run") as bar:

        def progress(done: int, _total: int) -> None:
            bar.update(done - bar.n)

        if args.kind == "planners":
            records = run_planner_experiment(
                scene, args.planners, args.seeds, cfg, args.processes, progress,
                out_dir=out, seconds=args.seconds, options=options, world=config.world,
            )  # fmt: skip
        else:
            records = run_ablation_experiment(
                scene, args.seeds, cfg, args.processes, progress,
                groups=args.groups, out_dir=out, seconds=args.seconds, world=config.world,
            )  # fmt: skip
    solved = sum(r.solved for r in records)
    print(f"{solved}/{len(records)} runs solved; results in {out}/")
    table = out / ("table2.md" if args.kind == "planners" else "table4.md")
    print(table.read_text(encoding="utf-8"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
