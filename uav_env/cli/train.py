"""Train a PPO policy (stable-baselines3) for the formation; the model and its record in ``--out``.

    uav-formation train --scenario paper_urban --num-uavs 5 --timesteps 1000000 --seed 0 \\
        --out runs/ppo [--set ppo.n_steps=512 ...] [--set env.init_noise=0.2 ...]

One network for every UAV (:mod:`agents.ppo`). ``--set ppo.FIELD=VALUE`` sets a training
setting (:class:`agents.ppo.PPOSettings`: ``n_steps``, ``batch_size``, ``learning_rate``,
``gamma``, ``net_arch=[128,128]``, …); every other ``--set`` item and ``--config`` set the env
as in every command. Writes ``model.zip``, ``training.yaml``, ``config.yaml``,
``progress.csv`` and ``training.png`` (the learning curve); fly or evaluate the result with
``--policy ppo:DIR``. Needs the ``clients`` extra.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import yaml

from uav_env.cli.checks import INSTALL, HelpFormatter
from uav_env.cli.common import add_config_arguments, number, resolve_config
from uav_env.cli.fly import check_scenario

PREFIX = "ppo."


def split_ppo_items(items: list[str]) -> tuple[dict[str, Any], list[str]]:
    """``--set`` items: the ``ppo.FIELD=VALUE`` ones as ``{FIELD: value}`` (values read as
    YAML, so ``net_arch=[64,64]`` is a list), and the rest as they were.

    Raises:
        ValueError: a ``ppo.`` item without ``=`` or with an unreadable value (named).
    """
    ppo: dict[str, Any] = {}
    rest: list[str] = []
    for item in items:
        if not item.startswith(PREFIX):
            rest.append(item)
            continue
        key, sep, raw = item[len(PREFIX) :].partition("=")
        if not sep or not key:
            raise ValueError(f"--set {item!r}: expected ppo.FIELD=VALUE")
        try:
            ppo[key.strip()] = yaml.safe_load(raw)
        except yaml.YAMLError:
            raise ValueError(f"--set {item!r}: unreadable value {raw!r}") from None
    return ppo, rest


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="uav-formation train",
        description=__doc__.splitlines()[0],
        formatter_class=HelpFormatter,
    )
    ap.add_argument(
        "--scenario", default="paper_urban",
        help="shipped scene, scene file, random_city, random_city:SEED or random_city:A-B",
    )  # fmt: skip
    ap.add_argument("--num-uavs", type=number(int, 1), default=5, help="follower UAVs")
    ap.add_argument("--formation", default=None, help="v, line, wedge or diamond")
    ap.add_argument("--max-cycles", type=number(int, 1), default=None,
                    help="env steps per episode (default: env.max_cycles)")  # fmt: skip
    ap.add_argument("--timesteps", type=number(int, 1), default=None,
                    help="samples to train on (default: ppo.total_timesteps)")  # fmt: skip
    ap.add_argument("--seed", type=number(int, 0), default=0, help="training seed")
    ap.add_argument("--out", default="runs/ppo", help="output folder")
    add_config_arguments(ap)
    args = ap.parse_args(argv)
    try:
        check_scenario(args.scenario)
        items, rest = split_ppo_items(args.sets)
        cfg = resolve_config(args.config, rest)
        try:
            from agents.ppo import PPOSettings, train_ppo
        except ImportError:
            raise ValueError(
                "train: needs the optional 'clients' extra (stable-baselines3, torch, "
                f"SuperSuit), which is not installed; in a checkout: "
                f"{INSTALL.format(extra='clients')}"
            ) from None
        if args.timesteps is not None:
            items.setdefault("total_timesteps", args.timesteps)
        items.setdefault("seed", args.seed)
        settings = PPOSettings.from_items(items)
    except ValueError as exc:
        ap.error(str(exc))
    from uav_env.env import UAVFormationEnv

    out = Path(args.out)
    env = UAVFormationEnv(
        args.scenario, args.num_uavs, formation=args.formation, max_cycles=args.max_cycles,
        config=cfg,
    )  # fmt: skip
    line = ["uav-formation", "train", *(argv if argv is not None else sys.argv[1:])]
    try:
        run = train_ppo(
            env, settings, out,
            describe={"scenario": args.scenario, "formation": args.formation, "command": line},
        )  # fmt: skip
    finally:
        env.close()
    print(
        f"trained PPO on {args.scenario}, {args.num_uavs} UAVs: {run.timesteps} samples in "
        f"{run.wall_time_s:.0f} s, last mean return {run.last_mean_return:.2f}"
    )
    print(f"wrote {out}/ (model.zip, training.yaml, config.yaml, progress.csv, training.png)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
