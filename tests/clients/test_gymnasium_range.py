"""The gymnasium range of ``pyproject.toml`` is the range the test suite runs on (issue #11 §1).

``make test`` runs the whole suite in ``.venv``, which takes the newest gymnasium the range
admits, and the tests that depend on the gymnasium release (the Makefile's
``GYMNASIUM_TESTS``: PettingZoo's API suites and the RL libraries) in ``.venv/rllib``, on the
release that ``ray[rllib]`` pins. The declared lower bound is that pin, so a claim below it
(untested) or a Ray release that moves its pin (the low end no longer tested) fails here, and
a test of an RL library outside ``GYMNASIUM_TESTS`` (never run at the low end) fails too.
"""

from __future__ import annotations

import importlib.metadata
import re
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


def gymnasium_tests() -> list[str]:
    """The paths of the Makefile's ``GYMNASIUM_TESTS``, relative to the repository root."""
    makefile = (REPO_ROOT / "Makefile").read_text(encoding="utf-8")
    (value,) = re.findall(r"^GYMNASIUM_TESTS := (.+)$", makefile, re.M)
    return value.split()


# what marks a test module as depending on the gymnasium release or on RLlib
GYMNASIUM_USES = re.compile(
    r"pytest\.mark\.(?:clients|rllib)\b|clientkit|pettingzoo\.test\b|import (?:supersuit|"
    r"stable_baselines3|torchrl|ray)\b|from (?:supersuit|stable_baselines3|torchrl|ray)\b"
)


def test_the_low_end_runs_every_test_of_pettingzoos_suites_and_the_rl_libraries() -> None:
    paths = gymnasium_tests()
    for p in paths:
        assert (REPO_ROOT / p).exists(), f"GYMNASIUM_TESTS names {p}, which is not there"
    outside = []
    for file in sorted((REPO_ROOT / "tests").rglob("test_*.py")):
        rel = file.relative_to(REPO_ROOT).as_posix()
        if any(rel == p or rel.startswith(p.rstrip("/") + "/") for p in paths):
            continue
        if GYMNASIUM_USES.search(file.read_text(encoding="utf-8")):
            outside.append(rel)
    assert not outside, (
        f"{outside} run an RL library or PettingZoo's suites, but make test runs them only at "
        "the high end of the gymnasium range: add them to GYMNASIUM_TESTS in the Makefile"
    )
