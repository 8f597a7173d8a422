"""Experiment fixtures: the test planners in the planner registry."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from uav_env.planning import PLANNERS


@pytest.fixture
def registry(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """``straight`` (reports the straight line, solved) and ``exploding`` (raises)."""
    monkeypatch.setitem(PLANNERS, "straight", ("tests.experiments.tiny", "StraightLine"))
    monkeypatch.setitem(PLANNERS, "exploding", ("tests.experiments.tiny", "Exploding"))
    yield
