"""The paper's formation experiments; results under ``--out``.

    uav-formation experiment formation table7 --seeds 5 --out runs/table7
    uav-formation experiment formation table8 --seeds 5-9 --processes 2 --out runs/table8
    uav-formation experiment formation generalisation --cities 0-99 --out runs/generalisation
    uav-formation experiment formation table8 --policy hierarchical --policy ppo:runs/ppo

``table7``: the traditional APF against the improved controller on ``paper_urban`` (5 UAVs),
one episode per seed of ``--seeds`` (``N``: 0 … N−1; or ``A-B``; seed k resets the env with k
and plans the global path with planner seed k) each, and every other ``--policy`` beside
them (``table7.md``: a column per policy). ``table8``: groups A–H (standard; initial y ±5 m;
obstacle speed ×0.7 / ×1.3; 3, 7, 9 UAVs) with each ``--policy`` (``table8.md``: a row per
group and policy). ``generalisation``: one episode on every ``random_city`` of ``--cities
A-B`` with each ``--policy`` (``generalisation.md``: success rate with its Wilson interval
per policy, every failure classified). ``--policy`` is repeatable (table8 and
generalisation default to ``hierarchical``): a learned policy flies beside this project's
controller with ``--policy hierarchical --policy ppo:DIR``. Each table stands beside the
paper's printed numbers and counts the UAVs that left the map (``lost``) beside the
collisions. Every run writes one ``episodes.csv`` (a ``policy`` column) and ``summary.md``,
streams its episodes, resumes with ``--resume`` (the same policies, or it is refused) and
stops cleanly on Ctrl-C (exit 130).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uav_env.cli.checks import HelpFormatter
from uav_env.cli.common import (
    ProgressBar,
    add_budget_arguments,
    add_config_arguments,
    add_policy_argument,
    number,
    policy_config,
    policy_factory,
    policy_list,
    resolve_mission_config,
    run_stoppable,
    seed_range,
)
from uav_env.experiments import formation
from uav_env.guidance.mission import parse_random_city

SUITES = ("table7", "table8", "generalisation")


def main(argv: list[str] | None = None) -> int:
    from baselines import POLICIES

    ap = argparse.ArgumentParser(
        prog="uav-formation experiment formation",
        description=__doc__.splitlines()[0],
        formatter_class=HelpFormatter,
    )
    ap.add_argument("suite", choices=SUITES, help="which experiment")
    ap.add_argument(
        "--seeds", type=seed_range, default=range(3),
        help="table7/table8: the episode seeds of each group, N (0 … N-1) or A-B (default 3)",
    )  # fmt: skip
    ap.add_argument("--cities", default="0-99", help="generalisation: random_city seeds A-B")
    add_policy_argument(
        ap, POLICIES, "table7: beside traditional_apf and hierarchical; table8/generalisation "
        "(default hierarchical): ", learned=True, repeat=True,
    )  # fmt: skip
    ap.add_argument("--processes", type=number(int, 0), default=2, help="worker processes")
    ap.add_argument(
        "--run-timeout", type=number(float, 0, strict=True), default=None,
        help="an episode's limit, s",
    )  # fmt: skip
    ap.add_argument("--resume", action="store_true", help="fly only the missing episodes")
    ap.add_argument("--out", default=None, help="output folder (default runs/<suite>)")
    add_budget_arguments(ap)
    add_config_arguments(ap)
    args = ap.parse_args(argv)
    try:
        seeds = parse_random_city(f"random_city:{args.cities}")
        assert seeds is not None
        cfg = resolve_mission_config(args)
        names = policy_list(args.policy)
        if args.suite == "table7":  # the paper's two columns, then every other one
            extra = [n for n in names if n not in formation.TABLE7_POLICIES]
            names = [*formation.TABLE7_POLICIES, *extra]
        factories = {name: policy_factory(name, cfg) for name in names}
        configs = {name: policy_config(name, cfg) for name in names}
    except ValueError as exc:
        ap.error(str(exc).replace("scenario 'random_city:", "--cities '"))
    out = Path(args.out or f"runs/{args.suite}")
    common = {
        "config": cfg, "policy_configs": configs, "processes": args.processes,
        "resume": args.resume, "run_timeout": args.run_timeout,
    }  # fmt: skip

    def job() -> object:
        if args.suite == "table7":
            return formation.table7(factories, args.seeds, out, progress=bar, **common)
        if args.suite == "table8":
            return formation.table8(factories, args.seeds, out, progress=bar, **common)
        cities = range(seeds[0], seeds[1] + 1)
        return formation.generalisation(factories, cities, out, progress=bar, **common)

    episodes = {
        "table7": len(args.seeds),
        "table8": 8 * len(args.seeds),
        "generalisation": seeds[1] - seeds[0] + 1,
    }
    bar = ProgressBar(episodes[args.suite] * len(names), args.suite)
    name = f"{args.suite}.md"
    try:
        result, status = run_stoppable(job, bar, out)
    except ValueError as exc:  # a refused resume, checked before any episode
        ap.error(str(exc))
    if result is None:
        return status
    print((out / name).read_text(encoding="utf-8"))
    print(f"wrote {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
