"""Experiment fixtures: the test planners in the planner registry."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.experiments.tiny import TEST_PLANNERS
from uav_env.planning import PLANNERS


@pytest.fixture
def registry(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The test planners of :data:`tests.experiments.tiny.TEST_PLANNERS` in the registry:
    ``straight`` (reports the straight line, solved), ``exploding`` (raises), ``sleepy``,
    ``crashing`` (kills its process on seed 1), ``hanging`` (never ends on seed 1)."""
    for name, entry in TEST_PLANNERS.items():
        monkeypatch.setitem(PLANNERS, name, entry)
    yield
