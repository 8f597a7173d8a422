"""The gymnasium range of ``pyproject.toml`` is the range the test suite runs on (issue #11 §1).

``make test`` runs the whole suite in ``.venv``, which takes the newest gymnasium the range
admits, and the tests that depend on the gymnasium release (the Makefile's
``GYMNASIUM_TESTS``: PettingZoo's API suites and the RL libraries) in ``.venv/rllib``, on the
release that ``ray[rllib]`` pins. The declared lower bound is that pin, so a claim below it
(untested) or a Ray release that moves its pin (the low end no longer tested) fails here, and
a test of an RL library outside ``GYMNASIUM_TESTS`` (never run at the low end) fails too.
"""

from __future__ import annotations

import ast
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
    """The Makefile's ``GYMNASIUM_TESTS``: paths relative to the repository root, or
    ``path::test_function``."""
    makefile = (REPO_ROOT / "Makefile").read_text(encoding="utf-8").replace("\\\n", " ")
    (value,) = re.findall(r"^GYMNASIUM_TESTS := (.+)$", makefile, re.M)
    return value.split()


# what makes a test depend on the gymnasium release or on RLlib: PettingZoo's suites, an RL
# library (or the client helpers that import one), the clients and rllib markers
GYMNASIUM_USES = re.compile(
    r"\b(?:pettingzoo\.test|supersuit|stable_baselines3|torchrl|ray\.rllib|clientkit)\b"
    r"|\b(?:import|from) ray\b|pytest\.mark\.(?:clients|rllib)\b"
)


def gymnasium_uses(source: str) -> tuple[bool, set[str]]:
    """Where a test module uses what :data:`GYMNASIUM_USES` finds: at module level (imports,
    ``pytestmark``, helpers), and in which top-level test functions (body or decorators)."""
    tree = ast.parse(source)
    lines = source.splitlines(keepends=True)
    module_level, functions = False, set()
    for node in tree.body:
        first = min([node.lineno, *(d.lineno for d in getattr(node, "decorator_list", []))])
        text = "".join(lines[first - 1 : node.end_lineno])
        if not GYMNASIUM_USES.search(text):
            continue
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.name.startswith(
            "test_"
        ):
            functions.add(node.name)
        else:
            module_level = True
    return module_level, functions


def test_the_low_end_runs_every_test_of_pettingzoos_suites_and_the_rl_libraries() -> None:
    entries = gymnasium_tests()
    listed: dict[str, set[str] | None] = {}  # file -> listed functions (None: all of it)
    for entry in entries:
        path, _, function = entry.partition("::")
        assert (REPO_ROOT / path).exists(), f"GYMNASIUM_TESTS names {path}, which is not there"
        if (REPO_ROOT / path).is_dir():
            for file in (REPO_ROOT / path).rglob("test_*.py"):
                listed[file.relative_to(REPO_ROOT).as_posix()] = None
        elif function:
            functions = listed.setdefault(path, set())
            if functions is not None:
                functions.add(function)
        else:
            listed[path] = None
    outside = []
    for file in sorted((REPO_ROOT / "tests").rglob("test_*.py")):
        rel = file.relative_to(REPO_ROOT).as_posix()
        covered = listed.get(rel, set())
        if covered is None:
            continue
        module_level, functions = gymnasium_uses(file.read_text(encoding="utf-8"))
        if module_level:
            outside.append(rel)
        outside += [f"{rel}::{f}" for f in sorted(functions - covered)]
    assert not outside, (
        f"{outside} run an RL library or PettingZoo's suites, but make test runs them only at "
        "the high end of the gymnasium range: add them to GYMNASIUM_TESTS in the Makefile"
    )


def test_the_check_finds_uses_at_module_level_and_in_test_functions() -> None:
    source = (
        "import numpy\n"
        "def test_plain():\n    pass\n"
        "@pytest.mark.clients\ndef test_marked():\n    pass\n"
        "def test_suite():\n    from pettingzoo.test import api_test\n"
    )
    assert gymnasium_uses(source) == (False, {"test_marked", "test_suite"})
    assert gymnasium_uses("import supersuit\ndef test_plain():\n    pass\n") == (True, set())
    assert gymnasium_uses("def helper():\n    return 'stable_baselines3'\n")[0]
    assert gymnasium_uses("# an array of rays\ndef test_rays():\n    pass\n") == (False, set())
