"""Global planners (RRT* family, DASRRT*, BIT*, OMPL adapters) and path metrics.

Planners are made by name with :func:`make_planner`; each module is imported only when its
planner is asked for, so the optional OMPL bindings are never needed to import this package.
"""

from __future__ import annotations

import importlib
from typing import Any

from uav_env.config import PlannerConfig, PlannerOptions
from uav_env.planning.base import Budget, Planner, PlanningProblem, PlanResult

# name -> (module, class). Each class takes (config: PlannerConfig, **options).
PLANNERS: dict[str, tuple[str, str]] = {
    "rrt_star": ("uav_env.planning.rrt_star", "RRTStar"),
    "dasrrt_star": ("uav_env.planning.dasrrt", "DASRRTStar"),
    "informed_rrt_star": ("uav_env.planning.variants", "InformedRRTStar"),
    "rrt_star_apf": ("uav_env.planning.variants", "RRTStarAPF"),
    "rrt_star_prime": ("uav_env.planning.variants", "RRTStarPRIME"),
    "bit_star": ("uav_env.planning.bit_star", "BITStar"),
    "ompl_rrt_star": ("uav_env.planning.ompl_adapter", "OMPLRRTStar"),
    "ompl_informed_rrt_star": ("uav_env.planning.ompl_adapter", "OMPLInformedRRTStar"),
    "ompl_bit_star": ("uav_env.planning.ompl_adapter", "OMPLBITStar"),
    "ompl_aorrtc": ("uav_env.planning.ompl_adapter", "OMPLAORRTC"),
}


# name -> (the PlannerOptions group of its own parameters, the keyword its class takes it by)
OPTION_GROUPS: dict[str, tuple[str, str]] = {
    "informed_rrt_star": ("informed_rrt_star", "params"),
    "rrt_star_apf": ("rrt_star_apf", "params"),
    "rrt_star_prime": ("rrt_star_prime", "params"),
    "bit_star": ("bit_star", "bit"),
    "ompl_rrt_star": ("ompl", "ompl"),
    "ompl_informed_rrt_star": ("ompl", "ompl"),
    "ompl_bit_star": ("ompl", "ompl"),
    "ompl_aorrtc": ("ompl", "ompl"),
}


def check_planner_name(name: str) -> str:
    """``name`` if it is a registered planner.

    Raises:
        ValueError: unknown planner name (the message lists the known ones).
    """
    if name not in PLANNERS:
        raise ValueError(f"planner {name!r}: unknown (known: {', '.join(sorted(PLANNERS))})")
    return name


def make_planner(
    name: str,
    config: PlannerConfig | None = None,
    *,
    options: PlannerOptions | None = None,
    **overrides: Any,
) -> Planner:
    """Build the planner registered as ``name``.

    Args:
        name: a key of :data:`PLANNERS`.
        config: the RRT*-family parameters (``planner`` group; default the paper's).
        options: the comparison planners' own parameters (``planner_options`` group); the
            planner takes its group of it (:data:`OPTION_GROUPS`).
        **overrides: keyword options of the planner's class (field overrides of its group,
            ``snapshots=``).

    Raises:
        ValueError: unknown planner name (the message lists the known ones), or an option
            the planner rejects.
        ImportError: the planner needs an optional dependency that is not installed.
    """
    module, cls = PLANNERS[check_planner_name(name)]
    planner_cls = getattr(importlib.import_module(module), cls)
    if options is not None and name in OPTION_GROUPS:
        group, keyword = OPTION_GROUPS[name]
        overrides = {keyword: getattr(options, group), **overrides}
    planner: Planner = planner_cls(config if config is not None else PlannerConfig(), **overrides)
    return planner


__all__ = [
    "OPTION_GROUPS",
    "PLANNERS",
    "Budget",
    "PlanResult",
    "Planner",
    "PlanningProblem",
    "check_planner_name",
    "make_planner",
]
