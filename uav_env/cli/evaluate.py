"""Evaluate one or more policies over scenarios and seeds; results streamed to ``--out``.

    uav-formation evaluate --policy hierarchical --scenario paper_urban \\
        --scenario random_city:0-99 --episodes 1 --processes 2 --out runs/eval
    uav-formation evaluate --policy hierarchical --policy ppo:runs/ppo --episodes 10

``--episodes K`` flies seeds 0 … K−1 of every scenario (``random_city:A-B`` is every city of
the range); seed k resets the env with k and plans the global path with planner seed k.
``--policy`` is repeatable (default ``hierarchical``): every policy flies every episode.
Writes ``episodes.csv`` (one row per episode and policy, as it finishes; its ``policy``
column), ``summary.md`` (per scenario, a column per policy: success rate with its Wilson
95 % interval, the episodes in which a UAV left the map, mean and 95 % interval of every
metric), ``run.yaml`` and the resolved ``config.yaml``. ``--resume`` flies only the episodes
missing from ``episodes.csv`` (with the same policies, in the same order, and the same
configuration; anything else is refused, naming it); Ctrl-C keeps every finished one
(exit 130).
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
)
from uav_env.cli.fly import check_scenario
from uav_env.experiments.evaluation import EpisodeSpec, evaluate_policies, evaluation_table
from uav_env.guidance.mission import expand_scenarios


def main(argv: list[str] | None = None) -> int:
    from baselines import POLICIES

    ap = argparse.ArgumentParser(
        prog="uav-formation evaluate",
        description=__doc__.splitlines()[0],
        formatter_class=HelpFormatter,
    )
    add_policy_argument(ap, POLICIES, learned=True, repeat=True)
    ap.add_argument("--scenario", action="append", default=[], help="scenario (repeatable): "
                    "shipped scene, scene file, random_city:SEED, random_city:A-B")  # fmt: skip
    ap.add_argument(
        "--episodes", type=number(int, 1), default=1, help="seeds per scenario (0 … K−1)"
    )
    ap.add_argument("--num-uavs", type=number(int, 1), default=5, help="follower UAVs")
    ap.add_argument("--formation", default=None, help="v, line, wedge or diamond")
    ap.add_argument("--processes", type=number(int, 0), default=2, help="worker processes")
    ap.add_argument(
        "--run-timeout", type=number(float, 0, strict=True), default=None,
        help="an episode's limit, s",
    )  # fmt: skip
    ap.add_argument("--resume", action="store_true", help="fly only the missing episodes")
    ap.add_argument("--out", default="runs/eval", help="output folder")
    add_budget_arguments(ap)
    add_config_arguments(ap)
    args = ap.parse_args(argv)
    try:
        scenarios = expand_scenarios(args.scenario or ["paper_urban"])
        for s in scenarios:
            check_scenario(s)
        cfg = resolve_mission_config(args)
        names = policy_list(args.policy)
        factories = {name: policy_factory(name, cfg) for name in names}
        configs = {name: policy_config(name, cfg) for name in names}
    except ValueError as exc:
        ap.error(str(exc))
    episodes = [
        EpisodeSpec(s, k, args.num_uavs, formation=args.formation, label=s, plan_seed=k)
        for s in scenarios
        for k in range(args.episodes)
    ]
    out = Path(args.out)
    bar = ProgressBar(len(episodes) * len(names), f"evaluate {' '.join(names)}")

    def job() -> list[dict[str, str]]:
        return evaluate_policies(
            factories, episodes, config=cfg, policy_configs=configs, processes=args.processes,
            out_dir=out, resume=args.resume, run_timeout=args.run_timeout, progress=bar,
        )  # fmt: skip

    try:
        rows, status = run_stoppable(job, bar, out)
    except ValueError as exc:  # a refused resume, checked before any episode
        ap.error(str(exc))
    if rows is None:
        return status
    # one block of all episodes, a column per policy (summary.md has one block per scenario)
    print(evaluation_table([{**r, "label": ""} for r in rows]))
    print(f"wrote {out}/ (summary.md per scenario)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
