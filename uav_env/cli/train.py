"""Train a learned formation policy (PPO or residual PPO) on ``urban_formation_v2``.

    uav-formation train --policy residual --scenario paper_urban --timesteps 2000000 \\
        --out runs/residual [--set ppo.lanes=4 ...] [--set task.w_collision=20 ...]
    uav-formation train --policy ppo --curriculum --timesteps 4000000 --out runs/ppo_cur
    uav-formation train --policy ppo --out runs/ppo_cur --resume      # continue a run

One network for every UAV (:mod:`agents.training`), trained on the native vector env of
:mod:`agents.vec_env` (one row per UAV; finished UAVs masked). ``--policy ppo`` learns the
env's actions from scratch; ``--policy residual`` learns a correction of the hierarchical
controller's action bounded by ``ppo.residual_scale`` (its output layer starts at zero: the
untrained policy flies the controller). ``--curriculum`` trains through the ``curriculum``
group's stages (random cities of graded size and density with 3 to 9 UAVs, then
``paper_urban``) instead of one ``--scenario``. ``--set ppo.FIELD=VALUE`` sets a training
setting (:class:`agents.training.TrainSettings`); every other ``--set`` item and
``--config`` set the env as in every command. Writes ``model.zip``, ``training.yaml``,
``config.yaml``, ``progress.csv``, ``checkpoints/`` and ``training.png``; fly or evaluate
the result with ``--policy ppo:DIR`` or ``--policy residual:DIR``. ``--resume`` continues
the run in ``--out`` from its latest checkpoint (or a given one) with the same settings
and configuration. Needs the ``clients`` extra.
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
from uav_env.config import Config, load_config, save_config, to_dict

PREFIX = "ppo."


def split_ppo_items(items: list[str]) -> tuple[dict[str, Any], list[str]]:
    """``--set`` items: the ``ppo.FIELD=VALUE`` ones as ``{FIELD: value}`` (values read as
    YAML), and the others.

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
        if not sep or not key.strip():
            raise ValueError(f"--set {item!r}: expected ppo.FIELD=VALUE")
        try:
            ppo[key.strip()] = yaml.safe_load(raw)
        except yaml.YAMLError:
            raise ValueError(f"--set {item!r}: unreadable value {raw!r}") from None
    return ppo, rest


def latest_checkpoint(out: Path) -> Path:
    """The newest checkpoint of the run in ``out`` (its final model when it finished).

    Raises:
        ValueError: ``out`` holds no run of ``uav-formation train``.
    """
    from agents.training import CHECKPOINTS, STATE_FILE

    folders = sorted((out / CHECKPOINTS).glob("*/" + STATE_FILE)) if out.is_dir() else []
    finished = out / STATE_FILE
    if finished.is_file():
        return out
    if folders:
        return folders[-1].parent
    raise ValueError(f"--resume: {out} holds no checkpoint of uav-formation train")


def _check_same_run(out: Path, checkpoint: Path, kind: str, cfg: Config, settings: Any) -> None:
    """A resume must train what the run in ``out`` trained (the budget aside): the
    configuration of ``out``, the kind and settings of ``checkpoint``.

    Raises:
        ValueError: another policy kind, configuration or setting (the keys named).
    """
    from agents.ppo import read_training

    record = checkpoint if (checkpoint / "training.yaml").is_file() else out
    meta = read_training(record) if (record / "training.yaml").is_file() else None
    saved = out / "config.yaml"
    if not saved.is_file():
        raise ValueError(f"--resume: {out} has no config.yaml: not a run of uav-formation train")
    before = to_dict(load_config(saved))
    now = to_dict(cfg)
    differ = sorted(
        f"{g}.{k}"
        for g in now
        for k in now[g]
        if not isinstance(now[g][k], dict) and before.get(g, {}).get(k) != now[g][k]
    )
    if differ:
        raise ValueError(f"--resume: the configuration differs from {saved}: {', '.join(differ)}")
    if meta is not None:
        if meta["kind"] != kind:
            raise ValueError(f"--resume: {out} trained {meta['kind']}, not --policy {kind}")
        old = dict(meta["settings"])
        new = {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(settings).items()}
        changed = sorted(k for k in new if k != "total_timesteps" and old.get(k) != new[k])
        if changed:
            raise ValueError(f"--resume: settings differ from {out}: {', '.join(changed)}")


class TrainingBar:
    """A tqdm bar over flying samples, with the running team success rate and the stage."""

    def __init__(self, desc: str) -> None:
        self.desc = desc
        self._bar: Any = None

    def __call__(self, p: Any) -> None:
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(total=p.total, desc=self.desc, unit="sample", unit_scale=True)
        self._bar.update(min(p.samples, p.total) - self._bar.n)
        rate = "–" if p.success_rate != p.success_rate else f"{100 * p.success_rate:.0f}%"
        self._bar.set_postfix_str(f"success {rate} of {p.team_episodes} teams, stage {p.stage}")

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="uav-formation train",
        description=__doc__.splitlines()[0],
        formatter_class=HelpFormatter,
    )
    ap.add_argument(
        "--policy", choices=("ppo", "residual"), default="ppo",
        help="what to learn: the actions (ppo) or a correction of the controller's (residual)",
    )  # fmt: skip
    ap.add_argument(
        "--scenario", default="paper_urban",
        help="shipped scene, scene file, random_city, random_city:SEED or random_city:A-B",
    )  # fmt: skip
    ap.add_argument(
        "--curriculum", action="store_true",
        help="train through the curriculum group's stages instead of --scenario",
    )  # fmt: skip
    ap.add_argument("--num-uavs", type=number(int, 1), default=5, help="follower UAVs")
    ap.add_argument("--formation", default=None, help="v, line, wedge or diamond")
    ap.add_argument("--max-cycles", type=number(int, 1), default=None,
                    help="env steps per episode (default: env.max_cycles)")  # fmt: skip
    ap.add_argument("--timesteps", type=number(int, 1), default=None,
                    help="flying samples to train on (default: ppo.total_timesteps)")  # fmt: skip
    ap.add_argument("--seed", type=number(int, 0), default=0, help="training seed")
    ap.add_argument("--out", default="runs/ppo", help="output folder")
    ap.add_argument(
        "--resume", nargs="?", const="latest", default=None, metavar="CHECKPOINT",
        help="continue the run in --out (from its latest checkpoint, or this one)",
    )  # fmt: skip
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    add_config_arguments(ap)
    args = ap.parse_args(argv)
    out = Path(args.out)
    try:
        if not args.curriculum:
            check_scenario(args.scenario)
        items, rest = split_ppo_items(args.sets)
        cfg = resolve_config(args.config, rest)
        try:
            from agents.curriculum import Curriculum
            from agents.training import TrainSettings, train
            from agents.vec_env import EnvMaker, FixedScenario
        except ImportError:
            raise ValueError(
                "train: needs the optional 'clients' extra (stable-baselines3, torch), which "
                f"is not installed; in a checkout: {INSTALL.format(extra='clients')}"
            ) from None
        if args.timesteps is not None:
            items.setdefault("total_timesteps", args.timesteps)
        items.setdefault("seed", args.seed)
        settings = TrainSettings.from_items(items)
        if args.policy == "residual":
            _check_controller_reads(cfg)
        resume: Path | None = None
        if args.resume is not None:
            from agents.training import read_state

            resume = latest_checkpoint(out) if args.resume == "latest" else Path(args.resume)
            read_state(resume, args.policy)
            _check_same_run(out, resume, args.policy, cfg, settings)
        elif (out / "model.zip").exists() or (out / "checkpoints").exists():
            raise ValueError(
                f"--out {out}: holds a training run already; continue it with --resume or "
                "choose another --out (nothing was overwritten)"
            )
    except ValueError as exc:
        ap.error(str(exc))
    if args.curriculum:
        scenarios: Any = Curriculum(cfg.curriculum)
        capacity = max(cfg.curriculum.n_max, cfg.curriculum.final_num_uavs)
        name = "curriculum"
    else:
        scenarios = FixedScenario(args.scenario, args.num_uavs)
        capacity = args.num_uavs
        name = args.scenario
    maker = EnvMaker(cfg, version=2, max_cycles=args.max_cycles, formation=args.formation)
    out.mkdir(parents=True, exist_ok=True)
    save_config(cfg, out / "config.yaml")
    line = ["uav-formation", "train", *(argv if argv is not None else sys.argv[1:])]
    bar = TrainingBar(f"train {args.policy}") if not args.quiet else None
    try:
        run = train(
            args.policy, maker, scenarios, settings, out, capacity=capacity, resume=resume,
            progress=bar, describe={"scenario": name, "formation": args.formation,
                                    "command": line},
        )  # fmt: skip
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        print(f"stopped: the checkpoints in {out}/checkpoints are kept; continue with --resume")
        return 130
    except ValueError as exc:
        if bar is not None:
            bar.close()
        ap.error(str(exc))
    if bar is not None:
        bar.close()
    rate = run.success_rate
    shown = "–" if rate != rate else f"{100 * rate:.0f} %"
    print(
        f"trained {args.policy} on {name}: {run.samples} samples in {run.wall_time_s:.0f} s "
        f"({run.samples / max(run.wall_time_s, 1e-9):.0f} samples/s), {run.team_episodes} "
        f"team episodes, success {shown} of the last 100"
    )
    print(f"wrote {out}/ (model.zip, training.yaml, config.yaml, progress.csv, training.png)")
    return 0


def _check_controller_reads(cfg: Config) -> None:
    """A residual trains on the controller's actions: its observation must be readable.

    Raises:
        ValueError: the controller cannot read this configuration's observation.
    """
    from baselines import HierarchicalController
    from uav_env.task.observation import ObservationLayout, ObservationScale

    try:
        HierarchicalController(
            ["uav_0"], ObservationLayout.from_config(cfg), ObservationScale.from_config(cfg), cfg
        )
    except ValueError as exc:
        raise ValueError(f"--policy residual: the controller cannot fly this env: {exc}") from None


if __name__ == "__main__":
    sys.exit(main())
