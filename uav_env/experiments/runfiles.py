"""What a run reads: run files and planner options.

A run file is a YAML/JSON mapping of the :class:`~uav_env.config.Config` groups plus an
optional ``planner_options`` (keyword options of :func:`~uav_env.planning.make_planner` by
planner name: the comparison planners' own parameters); ``--option PLANNER.OPTION=VALUE``
items of the command line override them key by key. Every planner of a run is built once
with its options before anything runs, so an unknown planner (the registry's own check in
:func:`~uav_env.planning.make_planner`) or a bad option fails first.
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from uav_env.config import Config, PlannerConfig, override, read_mapping
from uav_env.planning import make_planner


def check_planner_options(name: str, config: PlannerConfig, options: Mapping[str, Any]) -> None:
    """Build planner ``name`` once with ``options``: ``ValueError`` if it rejects them.

    Raises:
        ValueError: an unknown planner, an option the planner does not have or a bad value
            (the message names the option).
    """
    if "config" in options:
        raise ValueError(f"{name}: config: not an option (the run file's planner: group sets it)")
    try:
        make_planner(name, config, **options)
    except TypeError as exc:  # e.g. a positional parameter given twice
        raise ValueError(f"{name}: {exc}") from None


def load_run_config(path: str | Path | None) -> tuple[Config, dict[str, dict[str, Any]]]:
    """A run's YAML/JSON file: the :class:`Config` groups and an optional ``planner_options``.

    ``planner_options`` maps a planner name to keyword options of :func:`make_planner` (the
    comparison planners' own parameters)::

        planner: {n_max: 5000}
        planner_options:
          rrt_star_apf: {k_apf: 2.0}
          bit_star: {batch_size: 100}

    Args:
        path: the file, or ``None`` for the defaults and no options.

    Returns:
        (the configuration, the options by planner name).

    Raises:
        ValueError: anything :func:`uav_env.config.load_config` rejects, a ``planner_options``
            that is not a mapping of mappings, an unknown planner or an option it rejects;
            the message names the file and the key.
    """
    if path is None:
        return Config(), {}
    data = read_mapping(path)
    raw = data.pop("planner_options", None)
    raw = {} if raw is None else raw
    if not isinstance(raw, Mapping) or not all(isinstance(v, Mapping) for v in raw.values()):
        raise ValueError(f"{path}: planner_options: expected planner name -> mapping of options")
    cfg = override(Config(), data, where=f"{path}: ")
    options = {str(name): dict(opts) for name, opts in raw.items()}
    for name, opts in options.items():
        try:
            check_planner_options(name, cfg.planner, opts)
        except ValueError as exc:
            message = str(exc).removeprefix(f"{name}: ")  # the planner is named already
            raise ValueError(f"{path}: planner_options.{name}: {message}") from None
    return cfg, options


def merge_planner_options(
    *layers: Mapping[str, Mapping[str, Any]],
) -> dict[str, dict[str, Any]]:
    """Options by planner name, later layers winning key by key (file, then command line)."""
    out: dict[str, dict[str, Any]] = {}
    for layer in layers:
        for name, opts in layer.items():
            out.setdefault(name, {}).update(opts)
    return out


def resolve_run(
    path: str | Path | None, planners: Sequence[str], option_items: Sequence[str]
) -> tuple[Config, dict[str, dict[str, Any]]]:
    """The configuration and per-planner options of a command-line run.

    The run file's ``planner_options`` for the planners in ``planners`` (a shared file may
    hold others), overridden key by key by ``PLANNER.OPTION=VALUE`` items; every planner of
    ``planners`` is built once with its set (:func:`check_planner_options`).

    Raises:
        ValueError: a bad run file or item, an item for a planner not in ``planners``, an
            unknown planner, or an option a planner rejects.
    """
    cfg, file_options = load_run_config(path)
    cli = parse_planner_options(option_items)
    for name in cli:
        if name not in planners:
            raise ValueError(f"--option: planner {name!r} is not in this run ({list(planners)})")
    used = {name: opts for name, opts in file_options.items() if name in planners}
    options = merge_planner_options(used, cli)
    for name in planners:
        check_planner_options(name, cfg.planner, options.get(name, {}))
    return cfg, options


def parse_planner_options(items: Sequence[str]) -> dict[str, dict[str, Any]]:
    """``["rrt_star_apf.k_apf=2.0", ...]`` → ``{"rrt_star_apf": {"k_apf": 2.0}}``.

    Values are read as YAML scalars (``2.0``, ``true``, ``resample``; ``1e3`` as a number). The
    planner and the option are checked by :func:`check_planner_options`, not here.

    Raises:
        ValueError: an item not of the form ``PLANNER.OPTION=VALUE``, or a repeated option;
            the message names the item.
    """
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, eq, raw = item.partition("=")
        name, dot, option = key.strip().partition(".")
        if not (eq and dot and name and option):
            raise ValueError(f"planner option {item!r}: expected PLANNER.OPTION=VALUE")
        if option in out.get(name, {}):
            raise ValueError(f"planner option {item!r}: {name}.{option} given twice")
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError as exc:
            raise ValueError(f"planner option {item!r}: cannot read the value ({exc})") from exc
        if isinstance(value, str):  # YAML 1.1 reads 1e3 as a string
            with contextlib.suppress(ValueError):
                value = float(value)
        out.setdefault(name, {})[option] = value
    return out


def check_unique(what: str, names: Sequence[str]) -> None:
    """Raise ``ValueError`` naming ``what`` if ``names`` repeats one."""
    if len(set(names)) != len(names):
        raise ValueError(f"{what}: repeated names in {' '.join(names)}")


__all__ = [
    "check_planner_options",
    "check_unique",
    "load_run_config",
    "merge_planner_options",
    "parse_planner_options",
    "resolve_run",
]
