"""The planner registry and the optional OMPL dependency (runs with or without OMPL)."""

from __future__ import annotations

import sys
import types

import numpy as np
import pytest

from uav_env.planning import PLANNERS, make_planner
from uav_env.planning.base import Budget, PlanningProblem


def test_an_unknown_planner_is_a_value_error_listing_the_known_ones() -> None:
    with pytest.raises(ValueError, match=r"planner 'nope': unknown \(known: .*dasrrt_star"):
        make_planner("nope")
    assert {"rrt_star", "dasrrt_star", "bit_star", "ompl_rrt_star"} <= set(PLANNERS)


def test_without_ompl_its_planners_raise_an_import_error_with_the_fix(
    monkeypatch: pytest.MonkeyPatch, wall_problem: PlanningProblem
) -> None:
    from uav_env.planning import ompl_adapter

    for name in ("ompl", "ompl.base", "ompl.geometric", "ompl.util"):
        monkeypatch.setitem(sys.modules, name, None)  # import now fails as if not installed
    assert not ompl_adapter.ompl_available()
    planner = make_planner("ompl_rrt_star")  # building needs no OMPL; solving does
    with pytest.raises(ImportError, match=r"pip install 'uav-formation\[ompl\]'"):
        planner.solve(wall_problem, Budget(iterations=10), np.random.default_rng(0))


def test_an_ompl_build_without_the_planner_class_is_an_import_error(
    monkeypatch: pytest.MonkeyPatch, wall_problem: PlanningProblem
) -> None:
    from uav_env.planning import ompl_adapter

    fake = (types.SimpleNamespace(), types.SimpleNamespace(), types.SimpleNamespace())
    monkeypatch.setattr(ompl_adapter, "_import_ompl", lambda: fake)
    with pytest.raises(ImportError, match=r"ompl_aorrtc: this OMPL build has no geometric\.AORRTC"):
        make_planner("ompl_aorrtc").solve(
            wall_problem, Budget(iterations=10), np.random.default_rng(0)
        )
