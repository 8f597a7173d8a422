"""Every Python block of the README runs as pasted (issue #12 §4), in a fresh namespace and
an empty folder, with the shipped files only.

A block preceded by the line ``<!-- readme: skip (reason) -->`` is collected and skipped with
that reason: the marker is for blocks that fly a whole episode (minutes) and for the RL
training recipes, which ``tests/clients`` runs on a small scene and budget; nothing else.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
FENCE = re.compile(
    r"(?:<!-- readme: skip \((?P<why>[^)]*)\) -->\n)?```python\n(?P<code>.*?)```", re.S
)


def blocks() -> list[tuple[int, str, str | None]]:
    """(line, code, skip reason) of every ```python block of the README."""
    text = README.read_text(encoding="utf-8")
    return [
        (text.count("\n", 0, m.start("code")), m["code"], m["why"]) for m in FENCE.finditer(text)
    ]


def test_the_readme_has_python_blocks() -> None:
    found = blocks()
    assert len(found) >= 5
    skipped = [why for _, _, why in found if why is not None]
    kinds = ("a whole episode", "a whole flight", "trains for minutes; tests/clients runs")
    assert all(why.startswith(kinds) for why in skipped), skipped
    assert sum(why.startswith(kinds[:2]) for why in skipped) <= 2  # only the two whole flights


@pytest.mark.parametrize(("line", "code", "why"), blocks(), ids=lambda v: str(v))
def test_readme_block_runs_as_pasted(
    line: int, code: str, why: str | None, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    if why is not None:
        pytest.skip(f"README.md:{line}: {why}")
    monkeypatch.chdir(tmp_path)
    exec(compile(code, f"README.md:{line}", "exec"), {"__name__": "readme"})


def test_the_readme_scene_example_is_a_shipped_scene_that_loads() -> None:
    # the README's YAML example names a mesh; the example and its mesh are shipped together
    from uav_env.scenario.io import load_scene
    from uav_env.sim.world import World

    text = README.read_text(encoding="utf-8")
    block = re.search(r"```yaml\n(name: two_towers\n.*?)```", text, re.S)
    assert block is not None, "README.md lost its two_towers example"
    example = README.parent / "docs" / "examples" / "two_towers.yaml"
    assert block[1] == example.read_text(encoding="utf-8")
    scene = load_scene(example)
    world = World(scene)
    try:  # the mesh is there and solid: the middle of the block is 3 m inside it
        assert float(world.clearance([[45.0, 5.0, 6.0]])[0]) == pytest.approx(-3.0, abs=1e-6)
    finally:
        world.close()
