"""Fixtures of the environment tests (helpers live in ``envkit``)."""

from __future__ import annotations

import warnings
from collections.abc import Iterator

import pytest

from uav_env.env import UAVFormationEnv

from .envkit import make_small_env


@pytest.fixture
def small_env() -> Iterator[UAVFormationEnv]:
    """A 3-UAV env on the small scene, closed afterwards."""
    env = make_small_env()
    yield env
    env.close()


@pytest.fixture
def quiet() -> Iterator[None]:
    """Silence warnings raised by PettingZoo's test helpers about optional features."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield
