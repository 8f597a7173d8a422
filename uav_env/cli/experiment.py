"""Monte Carlo planner experiments of paper Tables 2–4; results in the run folder ``--out``.

    uav-formation experiment planners --scene paper_urban --seeds 50 --processes 2 --out runs/cmp
    uav-formation experiment planners --planners rrt_star bit_star dasrrt_star --seeds 5
    uav-formation experiment ablation --scene paper_urban --seeds 50 --out runs/ablation
    uav-formation experiment planners --planners rrt_star_apf --option rrt_star_apf.k_apf=2.0
    uav-formation experiment ablation --seeds 20 --set planner.n_max=3000
    uav-formation experiment planners --seeds 200 --out runs/cmp --resume --run-timeout 120
    uav-formation experiment report runs/cmp

``--out DIR`` is the run folder, as for every command (default ``runs/<kind>``: ``runs/planners``
or ``runs/ablation``); the older ``--runs-dir PARENT --name NAME`` (the folder
``PARENT/NAME``) still works, but not together with ``--out``.

``--config`` takes a configuration file (:func:`uav_env.config.load_config`): its
``planner`` group (the common parameters, DASRRT*'s modules and reconstruction choices) and
its ``planner_options`` group (the comparison planners' own parameters, one group per
planner, the ``ompl_*`` planners sharing ``ompl``). ``--set GROUP.FIELD=VALUE`` overrides
any field over the file's; ``--option PLANNER.OPTION=VALUE`` (planners only) one of a
planner's own parameters, the field of its group (Informed RRT*'s ``p_g``, RRT*-APF's
``k_apf``, BIT*'s ``batch_size``, ``ompl_bit_star.simplify`` = ``planner_options.ompl.simplify``
...); both repeatable (:mod:`uav_env.experiments.runfiles`).

Of the configuration the experiments use ``planner``, ``world`` and (planners only) the
``planner_options`` groups of the planners that run; a note on stderr names anything else
the file or ``--set`` changes (it does not change a plan).

``planners`` writes runs.csv, table2.md, table3.md (Welch p-values of DASRRT* vs each other
planner), config.yaml, experiment.yaml, paths.npz and path pictures; ``ablation`` writes
runs.csv, table4.md (the 12 module groups), config.yaml, experiment.yaml, paths.npz and
ablation.png; both keep run.yaml (what the experiment is, the code version), scene.yaml and
paths.jsonl. Everything is checked before the first run (bad input is a usage error, exit
2); a re-run with the same name replaces all of these files.

Every finished run is appended to ``runs.csv`` at once. ``--resume`` runs only the runs
missing from it (a changed configuration is refused, naming the keys); ``report`` rebuilds
the tables and pictures of a folder from its ``runs.csv``, finished or not. Ctrl-C or SIGTERM
stops the runs, keeps every finished one and exits with status 130; a run that kills its
worker process or exceeds ``--run-timeout`` is one failed row, and the others go on. A run
that raises is an error (exit 1) with the finished runs kept.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tqdm import tqdm

from uav_env.cli.checks import HelpFormatter, require_extras
from uav_env.cli.common import (
    STOPPED,
    add_budget_arguments,
    add_config_arguments,
    sigterm_as_interrupt,
)
from uav_env.config import Config, PlannerOptions
from uav_env.experiments.planning import (
    ABLATION_GROUPS,
    check_run,
    option_groups,
    run_ablation_experiment,
    run_planner_experiment,
)
from uav_env.experiments.records import RunRecord, read_runs_csv
from uav_env.experiments.report import write_report
from uav_env.experiments.runfiles import check_unique, resolve_run
from uav_env.experiments.runner import Interrupted
from uav_env.experiments.store import check_output_dir, read_manifest
from uav_env.planning import PLANNERS

DEFAULT_PLANNERS = (
    "rrt_star",
    "informed_rrt_star",
    "rrt_star_apf",
    "rrt_star_prime",
    "bit_star",
    "dasrrt_star",
)


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=HelpFormatter)
    ap.add_argument(
        "kind",
        choices=("planners", "ablation", "report"),
        help="which experiment, or report: rebuild the tables and pictures of a run folder",
    )
    ap.add_argument("folder", nargs="?", default=None, help="report only: the run folder")
    ap.add_argument("--scene", default="paper_urban", help="shipped scene name or scene file")
    add_config_arguments(ap)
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
        help="a comparison planner's own parameter, e.g. rrt_star_apf.k_apf=2.0: the field "
        "of its planner_options group (planners only; repeatable), applied after --set",
    )
    add_budget_arguments(ap, seconds=False)  # --seconds is the per-run time cap below
    ap.add_argument("--seconds", type=float, default=None, help="optional time cap per run, s")
    ap.add_argument(
        "--run-timeout",
        type=float,
        default=None,
        metavar="S",
        help="kill a run after S seconds and record it as failed (runs in worker processes)",
    )
    ap.add_argument(
        "--resume",
        action="store_true",
        help="run only the runs missing from the folder's runs.csv (same configuration)",
    )
    ap.add_argument(
        "--out", default=None, metavar="DIR", help="the run folder (default: runs/KIND)"
    )
    ap.add_argument(
        "--name", default=None, help="the run folder is RUNS_DIR/NAME (instead of --out)"
    )
    ap.add_argument(
        "--runs-dir", default=None, help="parent folder of --name (instead of --out; default runs)"
    )
    return ap


def _unused(config: Config, groups: Sequence[str]) -> list[str]:
    """The groups of ``config`` that differ from the defaults and planning does not use:
    all but ``planner``, ``world`` and the ``planner_options`` groups ``groups``."""
    default = Config()
    out = [
        f.name
        for f in dataclasses.fields(Config)
        if f.name not in ("planner", "world", "planner_options")
        and getattr(config, f.name) != getattr(default, f.name)
    ]
    return out + [
        f"planner_options.{f.name}"
        for f in dataclasses.fields(PlannerOptions)
        if f.name not in groups
        and getattr(config.planner_options, f.name) != getattr(default.planner_options, f.name)
    ]


def _summary(records: list[RunRecord], out: Path, table: str) -> None:
    solved = sum(r.solved for r in records)
    failed = sum(r.failed for r in records)
    print(f"{solved}/{len(records)} runs solved, {failed} failed; results in {out}/")
    path = out / table
    if path.is_file():
        print(path.read_text(encoding="utf-8"))


def _kept(out: Path) -> int:
    """Rows in the folder's runs.csv (0 if it has none or cannot be read)."""
    try:
        return len(read_runs_csv(out / "runs.csv")) if (out / "runs.csv").is_file() else 0
    except ValueError:
        return 0


def _report(ap: argparse.ArgumentParser, folder: str | None) -> int:
    if folder is None:
        ap.error("report: give the run folder, e.g. runs/planners")
    out = Path(folder)
    try:
        records = write_report(out)
        kind = read_manifest(out)["definition"]["kind"]
    except ValueError as exc:
        ap.error(str(exc))
    _summary(records, out, "table2.md" if kind == "planners" else "table4.md")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = _parser()
    args = ap.parse_args(argv)
    if args.kind == "report":
        return _report(ap, args.folder)
    if args.folder is not None:
        ap.error(f"{args.folder}: only report takes a folder (the results go to --out)")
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
    if args.out is not None and (args.name is not None or args.runs_dir is not None):
        ap.error("--out: the run folder, given once: --out DIR, or --runs-dir and --name")
    if args.out is not None:
        out = Path(args.out)
    else:
        out = Path(args.runs_dir or "runs") / (args.name or args.kind)
    try:
        check_unique("--planners", args.planners)
        check_unique("--groups", args.groups)
        check_output_dir(out)
        run = args.planners if args.kind == "planners" else []  # ablation: DASRRT* only
        require_extras(run)
        sets = [*args.sets] + ([f"planner.n_max={args.iterations}"] if args.iterations else [])
        config = resolve_run(args.config, run, sets=sets, options=args.option)
        scene = check_run(
            args.scene, config.planner, config.world, seeds=args.seeds,
            processes=args.processes, seconds=args.seconds, run_timeout=args.run_timeout,
        )  # fmt: skip
    except ValueError as exc:
        ap.error(str(exc))
    unused = _unused(config, option_groups(run))
    if unused:
        given = " and ".join(x for x in (args.config, "--set" if args.sets else "") if x)
        print(
            f"note: {given} sets {', '.join(unused)}, which planning does not use", file=sys.stderr
        )
    cfg = config.planner
    total = args.seeds * (len(args.planners) if args.kind == "planners" else len(args.groups))
    bar: Any = None

    def progress(done: int, _total: int) -> None:
        nonlocal bar
        if bar is None:  # made at the first row: a refused resume shows no bar
            bar = tqdm(total=total, initial=done, desc=args.kind, unit="run")
        bar.update(done - bar.n)

    common: dict[str, Any] = {
        "out_dir": out, "seconds": args.seconds, "world": config.world, "resume": args.resume,
        "run_timeout": args.run_timeout,
    }  # fmt: skip
    try:
        with sigterm_as_interrupt():
            if args.kind == "planners":
                records = run_planner_experiment(
                    scene, args.planners, args.seeds, cfg, args.processes, progress,
                    options=config.planner_options, **common,
                )  # fmt: skip
            else:
                records = run_ablation_experiment(
                    scene, args.seeds, cfg, args.processes, progress, groups=args.groups,
                    **common,
                )  # fmt: skip
    except ValueError as exc:  # a refused resume: checked before any run
        ap.error(str(exc))
    except Interrupted as stop:
        _close(bar)
        print(f"stopped: {stop.kept}/{stop.total} runs kept in {out}; resume with --resume")
        return STOPPED
    except KeyboardInterrupt:  # before the first run started, or while writing the tables
        _close(bar)
        print(f"stopped: {_kept(out)}/{total} runs kept in {out}; resume with --resume")
        return STOPPED
    except RuntimeError as exc:
        _close(bar)
        for note in getattr(exc, "__notes__", []):
            print(note, file=sys.stderr, end="" if note.endswith("\n") else "\n")
        print(f"error: {exc}", file=sys.stderr)
        print(f"{_kept(out)}/{total} runs kept in {out}; fix the cause and resume with --resume")
        return 1
    _close(bar)
    _summary(records, out, "table2.md" if args.kind == "planners" else "table4.md")
    return 0


def _close(bar: Any) -> None:
    if bar is not None:
        bar.close()


if __name__ == "__main__":
    raise SystemExit(main())
