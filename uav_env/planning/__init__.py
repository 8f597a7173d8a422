"""Global planners (RRT* family, DASRRT*, BIT*, OMPL adapters) and path metrics.

Planners are made by name with :func:`make_planner`; each module is imported only when its
planner is asked for, so the optional OMPL bindings are never needed to import this package.
"""

from __future__ import annotations

import importlib
from typing import Any

from uav_env.config import PlannerConfig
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


def make_planner(name: str, config: PlannerConfig | None = None, **options: Any) -> Planner:
    """Build the planner registered as ``name``.

    Raises:
        ValueError: unknown planner name (the message lists the known ones).
        ImportError: the planner needs an optional dependency that is not installed.
    """
    if name not in PLANNERS:
        raise ValueError(f"planner {name!r}: unknown (known: {', '.join(sorted(PLANNERS))})")
    module, cls = PLANNERS[name]
    planner_cls = getattr(importlib.import_module(module), cls)
    planner: Planner = planner_cls(config if config is not None else PlannerConfig(), **options)
    return planner


__all__ = ["PLANNERS", "Budget", "PlanResult", "Planner", "PlanningProblem", "make_planner"]
