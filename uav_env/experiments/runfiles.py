"""What a command-line run reads: its configuration file and the command line's overrides.

A run file is a configuration file (:func:`uav_env.config.load_config`): the groups of
:class:`~uav_env.config.Config`, the comparison planners' own parameters among them, in the
``planner_options`` group (one group per planner, the four ``ompl_*`` planners sharing
``ompl``; the tree checks every key of the file)::

    planner: {n_max: 5000}
    planner_options:
      rrt_star_apf: {k_apf: 2.0}
      ompl: {simplify: true}

On the command line, ``--set GROUP.FIELD=VALUE`` overrides any field of the tree and
``--option PLANNER.OPTION=VALUE`` one of a planner's own parameters: the field
``planner_options.<group>.OPTION`` of the planner's group
(:data:`uav_env.planning.OPTION_GROUPS`), so ``ompl_bit_star.simplify=true`` sets
``planner_options.ompl.simplify``. ``rrt_star`` and ``dasrrt_star`` have no group of their
own: their parameters are the ``planner`` group, set with ``--set planner.FIELD=VALUE``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from uav_env.config import Config, load_config, override, parse_set_items
from uav_env.planning import OPTION_GROUPS, check_planner_name


def parse_option_items(items: Sequence[str], planners: Sequence[str]) -> dict[str, Any]:
    """``--option`` items as an override of the ``planner_options`` group.

    ``["ompl_bit_star.simplify=true", "rrt_star_apf.k_apf=2"]`` →
    ``{"ompl": {"simplify": True}, "rrt_star_apf": {"k_apf": 2}}``. Values are read as
    :func:`uav_env.config.parse_set_items` reads them (YAML scalars, ``1e3`` a number); the
    fields are checked when the override is applied, by the tree.

    Args:
        items: ``PLANNER.OPTION=VALUE`` items.
        planners: the planners of the run.

    Raises:
        ValueError: an item not of the form ``PLANNER.OPTION=VALUE``, a value that cannot
            be read, a planner not in ``planners``, a planner without a group of its own
            (the message says which ``--set`` to use), or one field given twice (also
            through two planners that share a group); the message names the item.
    """
    out: dict[str, dict[str, Any]] = {}
    given: dict[tuple[str, str], str] = {}
    for item in items:
        key, eq, raw = item.partition("=")
        name, dot, option = key.strip().partition(".")
        if not (eq and dot and name and option) or "." in option:
            raise ValueError(f"--option {item!r}: expected PLANNER.OPTION=VALUE")
        if name not in planners:
            raise ValueError(f"--option: planner {name!r} is not in this run ({list(planners)})")
        if name not in OPTION_GROUPS:
            raise ValueError(
                f"--option {item!r}: {name} has no planner_options group (its parameters are "
                f"the planner group): use --set planner.{option}={raw}"
            )
        group = OPTION_GROUPS[name][0]
        if (group, option) in given:
            raise ValueError(
                f"--option {item!r}: planner_options.{group}.{option} is given twice "
                f"(also by {given[group, option]!r})"
            )
        given[group, option] = item
        value = parse_set_items([f"{group}.{option}={raw}"], flag="--option")
        out.setdefault(group, {})[option] = value[group][option]
    return out


def _paths(mapping: Mapping[str, Any], prefix: str = "") -> set[str]:
    """The dotted keys of the leaves of a nested mapping."""
    out: set[str] = set()
    for key, value in mapping.items():
        if isinstance(value, Mapping):
            out |= _paths(value, f"{prefix}{key}.")
        else:
            out.add(f"{prefix}{key}")
    return out


def resolve_run(
    path: str | Path | None,
    planners: Sequence[str],
    *,
    sets: Sequence[str] = (),
    options: Sequence[str] = (),
) -> Config:
    """The configuration of a command-line run: the defaults, the run file, the ``--set``
    items, then the ``--option`` items (:func:`parse_option_items`).

    Args:
        path: the run file, or ``None``.
        planners: the planners of the run (registry names).
        sets: ``GROUP.FIELD=VALUE`` items.
        options: ``PLANNER.OPTION=VALUE`` items, for planners of ``planners``.

    Raises:
        ValueError: an unknown planner, anything the tree rejects in the file (naming the
            file and the key) or in an item (naming the flag and the key), anything
            :func:`parse_option_items` rejects, or a field set by both ``--set`` and
            ``--option``.
    """
    for name in planners:
        check_planner_name(name)
    cfg = load_config(path)
    set_values = parse_set_items(sets)
    option_values = parse_option_items(options, planners)
    both = _paths(set_values) & _paths({"planner_options": option_values})
    if both:
        raise ValueError(f"--option: {', '.join(sorted(both))} is also given by --set")
    cfg = override(cfg, set_values, where="--set: ")
    return override(cfg, {"planner_options": option_values}, where="--option: ")


def check_unique(what: str, names: Sequence[str]) -> None:
    """Raise ``ValueError`` naming ``what`` if ``names`` repeats one."""
    if len(set(names)) != len(names):
        raise ValueError(f"{what}: repeated names in {' '.join(names)}")


__all__ = ["check_unique", "parse_option_items", "resolve_run"]
