"""The gymnasium range of ``pyproject.toml`` is the range the test suite runs on (issue #11 §1).

``make test`` runs the suite at both ends: ``.venv`` takes the newest gymnasium the range
admits, ``.venv/rllib`` the release that ``ray[rllib]`` pins. The declared lower bound is that
pin, so a claim below it (untested) or a Ray release that moves its pin (the low end no longer
tested) fails here.
"""

from __future__ import annotations

import importlib.metadata
import tomllib

import pytest
from packaging.requirements import Requirement
from packaging.version import Version

from .clientkit import REPO_ROOT, client


def declared_gymnasium() -> Requirement:
    """The gymnasium requirement of ``[project] dependencies`` in ``pyproject.toml``."""
    with open(REPO_ROOT / "pyproject.toml", "rb") as f:
        deps = tomllib.load(f)["project"]["dependencies"]
    (req,) = [r for r in map(Requirement, deps) if r.name == "gymnasium"]
    return req


def lower_bound(req: Requirement) -> Version:
    """The version of the requirement's ``>=`` clause."""
    (low,) = [Version(s.version) for s in req.specifier if s.operator == ">="]
    return low


def test_installed_gymnasium_is_in_the_declared_range() -> None:
    req = declared_gymnasium()
    installed = importlib.metadata.version("gymnasium")
    assert req.specifier.contains(installed), f"gymnasium {installed} not in {req}"


@pytest.mark.clients
@pytest.mark.rllib
def test_declared_lower_bound_is_the_gymnasium_rllib_pins() -> None:
    client("ray.rllib", "rllib")
    pins = [
        Requirement(r)
        for r in importlib.metadata.requires("ray") or []
        if r.startswith("gymnasium") and 'extra == "rllib"' in r
    ]
    assert len(pins) == 1, pins
    (pin,) = [Version(s.version) for s in pins[0].specifier if s.operator == "=="]
    req = declared_gymnasium()
    assert lower_bound(req) == pin, (
        f"ray[rllib] {importlib.metadata.version('ray')} pins gymnasium=={pin}, the low end "
        f"the suite runs on, but pyproject.toml declares {req}"
    )
    assert Version(importlib.metadata.version("gymnasium")) == pin
