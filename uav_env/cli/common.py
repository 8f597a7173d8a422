"""What the commands share: ``--config`` / ``--set``, SIGTERM as Ctrl-C, a progress bar, one
line and status 130 on a stop, and the run folder's count of kept runs."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Callable, Collection, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import Any, TypeVar

from uav_env.cli.checks import INSTALL
from uav_env.config import Config, load_config, override, parse_set_items
from uav_env.experiments.evaluation import PolicyFactory
from uav_env.experiments.runner import Interrupted

T = TypeVar("T")

#: exit status of a run stopped by SIGINT or SIGTERM (128 + SIGINT, as a shell reports it)
STOPPED = 130


def add_config_arguments(ap: argparse.ArgumentParser) -> None:
    """``--config FILE`` and repeatable ``--set GROUP.FIELD=VALUE``, the same in every
    command."""
    ap.add_argument("--config", default=None, help="YAML/JSON overrides of the defaults")
    ap.add_argument(
        "--set", dest="sets", action="append", default=[], metavar="GROUP.FIELD=VALUE",
        help="override one field, e.g. planner.n_max=3000 (repeatable), applied after --config",
    )  # fmt: skip


def add_budget_arguments(
    ap: argparse.ArgumentParser, *, iterations: int | None = None, seconds: bool = True
) -> None:
    """``--iterations N`` and ``--seconds S``: a planner's budget, the same wherever a planner
    runs. For the commands that fly a mission they are shorthands of ``--set
    planner.n_max=N`` and ``mission.plan_seconds=S``, applied after the ``--set`` items
    (:func:`budget_sets`); a benchmark gives its own default ``iterations``; ``seconds=False``
    leaves ``--seconds`` to a command whose time cap means something else."""
    ap.add_argument(
        "--iterations", type=number(int, 1), default=iterations,
        help="planner iterations" + (" (default planner.n_max)" if iterations is None else ""),
    )  # fmt: skip
    if seconds:
        ap.add_argument(
            "--seconds", type=number(float, 0, strict=True), default=None,
            help="planner wall-time cap, s (default: none)",
        )  # fmt: skip


def resolve_mission_config(args: argparse.Namespace) -> Config:
    """The configuration of a command that flies a mission: :func:`resolve_config` of
    ``--config`` and the ``--set`` items with :func:`budget_sets`, its planner's optional
    extra checked (:func:`~uav_env.cli.checks.require_extras`).

    Raises:
        ValueError: a bad file or item, or the planner's extra not installed (named).
    """
    from uav_env.cli.checks import require_extras

    cfg = resolve_config(args.config, budget_sets(args))
    require_extras([cfg.mission.planner])
    return cfg


def budget_sets(args: argparse.Namespace) -> list[str]:
    """The ``--set`` items of the parsed ``args`` followed by those of ``--iterations`` and
    ``--seconds`` (:func:`add_budget_arguments`)."""
    sets = list(args.sets)
    if args.iterations is not None:
        sets.append(f"planner.n_max={args.iterations}")
    if args.seconds is not None:
        sets.append(f"mission.plan_seconds={args.seconds}")
    return sets


def number(
    kind: Callable[[str], float], low: float, *, strict: bool = False
) -> Callable[[str], Any]:
    """An argparse ``type``: a ``kind`` (``int`` or ``float``) ≥ ``low`` (> ``low`` if
    ``strict``); argparse names the flag in the error, e.g. ``argument --seed: must be ≥ 0,
    got -1``."""

    def parse(text: str) -> float:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not (value > low if strict else value >= low):  # NaN fails both
            raise argparse.ArgumentTypeError(f"must be {'>' if strict else '≥'} {low}, got {value}")
        return value

    return parse


def seed_range(text: str) -> range:
    """An argparse ``type``: ``N`` (the seeds 0 … N−1, N ≥ 1) or ``A-B`` (A … B, 0 ≤ A ≤ B)."""
    head, sep, tail = text.partition("-")
    try:
        low, high = (int(head), int(tail)) if sep else (0, int(text) - 1)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not N or A-B: {text!r}") from None
    if not sep and high < 0:
        raise argparse.ArgumentTypeError(f"must be ≥ 1, got {text}")
    if sep and not 0 <= low <= high:
        raise argparse.ArgumentTypeError(f"need 0 ≤ A ≤ B, got {text}")
    return range(low, high + 1)


#: ``--policy ppo:DIR`` / ``residual:DIR``: a model ``uav-formation train`` wrote into ``DIR``
LEARNED_KINDS = ("ppo", "residual")


def learned_spec(text: str) -> tuple[str, str] | None:
    """``(kind, folder)`` of a ``ppo:DIR`` or ``residual:DIR`` policy, else ``None``."""
    kind, sep, folder = text.partition(":")
    return (kind, folder) if sep and kind in LEARNED_KINDS else None


def add_policy_argument(
    ap: argparse.ArgumentParser,
    names: Collection[str],
    help: str = "",
    *,
    learned: bool = False,
    repeat: bool = False,
) -> None:
    """``--policy NAME`` (default ``hierarchical``), one of ``names``; with ``learned`` also
    ``ppo:DIR``, a folder that holds a trained model. With ``repeat`` the flag may be given
    more than once: ``args.policy`` is then the list of the given values, ``None`` without
    any (:func:`policy_list` checks it)."""

    def parse(text: str) -> str:
        spec = learned_spec(text) if learned else None
        if spec is not None:
            folder = Path(spec[1])
            if not (folder / "model.zip").is_file():
                raise argparse.ArgumentTypeError(
                    f"{text!r}: {folder} holds no model.zip (train one with "
                    f"uav-formation train --out {folder})"
                )
            return text
        if text not in names:
            more = ", or ppo:DIR, residual:DIR" if learned else ""
            raise argparse.ArgumentTypeError(f"{text!r}: unknown (known: {', '.join(names)}{more})")
        return text

    more = ", or ppo:DIR, residual:DIR (a model of uav-formation train)" if learned else ""
    ap.add_argument(
        "--policy", type=parse, action="append" if repeat else "store",
        default=None if repeat else "hierarchical",
        help=f"{help}one of {', '.join(names)}{more}" + ("; repeatable" if repeat else ""),
    )  # fmt: skip


def policy_list(
    given: Sequence[str] | None, default: Sequence[str] = ("hierarchical",)
) -> list[str]:
    """The policies of a repeatable ``--policy`` (:func:`add_policy_argument` with
    ``repeat``): the given ones in order, ``default`` when none was given.

    Raises:
        ValueError: a policy given twice (named).
    """
    policies = list(given) if given else list(default)
    twice = sorted({p for p in policies if policies.count(p) > 1})
    if twice:
        raise ValueError(f"--policy: {', '.join(twice)} given more than once")
    return policies


def policy_config(spec: str, config: Config) -> Config:
    """The configuration ``spec``'s episodes fly with: ``config`` and the env settings the
    policy needs (a scripted policy's ``env_overrides``: ``hierarchical_passage`` turns on
    ``passage.enabled``, docs/model.md §4.6); learned policies add none."""
    if learned_spec(spec) is not None:
        return config
    from baselines import POLICIES

    needs = POLICIES[spec].env_overrides
    return override(config, needs, where=f"--policy {spec}: ") if needs else config


def policy_factory(spec: str, config: Config | None = None) -> PolicyFactory:
    """The ``env -> policy`` of a ``--policy`` value: a scripted policy of
    :data:`baselines.POLICIES`, or ``ppo:DIR`` / ``residual:DIR``
    (:class:`agents.ppo.LearnedFactory`, picklable).

    With ``config``, a learned policy's observation size is checked against the one that
    configuration gives (before any episode flies).

    Raises:
        ValueError: the ``clients`` extra is missing (with its install command), the folder
            is not a trained model of that kind, or the model's observation size is not the
            config's.
    """
    learned = learned_spec(spec)
    if learned is None:
        from baselines import POLICIES

        return POLICIES[spec].for_env
    try:
        from agents.ppo import LearnedFactory, read_training
    except ImportError:
        raise ValueError(
            f"--policy {spec}: needs the optional 'clients' extra (stable-baselines3, torch), "
            f"which is not installed; in a checkout: {INSTALL.format(extra='clients')}"
        ) from None
    kind, folder = learned
    try:
        meta = read_training(folder, kind)
    except ValueError as exc:
        raise ValueError(f"--policy {spec}: {exc}") from None
    if config is not None:
        from uav_env.task.observation import ObservationLayout

        size = ObservationLayout.from_config(config).size
        trained = int(meta["env_observation_size"])
        if trained != size:
            raise ValueError(
                f"--policy {spec}: the model observes {trained} numbers per UAV, this "
                f"configuration gives {size} (fly it with its own config: "
                f"--config {folder}/config.yaml)"
            )
    return LearnedFactory(folder, kind)


def resolve_config(path: str | None, sets: Sequence[str]) -> Config:
    """The run's configuration: the defaults, then the file ``path``, then the ``--set``
    items.

    Raises:
        ValueError: a bad file or item (named).
    """
    return override(load_config(path), parse_set_items(sets), where="--set: ")


def _stop(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises ``KeyboardInterrupt`` (as Ctrl-C does) while the block runs."""
    if threading.current_thread() is not threading.main_thread():  # signals: main thread only
        yield
        return
    old: Any = signal.signal(signal.SIGTERM, _stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


class ProgressBar:
    """A tqdm bar made at the first report (a refused resume shows none)."""

    def __init__(self, total: int, desc: str) -> None:
        self.total, self.desc = total, desc
        self._bar: Any = None

    def __call__(self, done: int, total: int) -> None:
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=done, desc=self.desc, unit="run")
        self._bar.update(done - self._bar.n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def count_rows(table: Path) -> int:
    """Complete data rows of a CSV table of record (0 when it does not exist)."""
    if not table.is_file():
        return 0
    lines = table.read_text(encoding="utf-8").splitlines()
    return max(len(lines) - 1, 0)


def run_stoppable(
    job: Callable[[], T], bar: ProgressBar, out: Path, table: str = "episodes.csv"
) -> tuple[T | None, int]:
    """Run ``job``; on Ctrl-C / SIGTERM print one line and give status 130, on a run that
    raised print the error and give 1, else ``(result, 0)``."""
    try:
        with sigterm_as_interrupt():
            result = job()
    except Interrupted as stop:
        bar.close()
        print(f"stopped: {stop.kept}/{stop.total} runs kept in {out}; resume with --resume")
        return None, STOPPED
    except KeyboardInterrupt:
        bar.close()
        kept = count_rows(out / table)
        print(f"stopped: {kept}/{bar.total} runs kept in {out}; resume with --resume")
        return None, STOPPED
    except RuntimeError as exc:
        bar.close()
        for note in getattr(exc, "__notes__", []):
            print(note, file=sys.stderr, end="" if note.endswith("\n") else "\n")
        print(f"error: {exc}", file=sys.stderr)
        kept = count_rows(out / table)
        print(f"{kept}/{bar.total} runs kept in {out}; fix the cause and resume with --resume")
        return None, 1
    bar.close()
    return result, 0


__all__ = [
    "STOPPED",
    "ProgressBar",
    "add_config_arguments",
    "count_rows",
    "resolve_config",
    "run_stoppable",
    "sigterm_as_interrupt",
]
