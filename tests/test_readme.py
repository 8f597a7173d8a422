"""The README's demo block is what ``scripts/update_readme.py`` makes of ``docs/demo/``."""

from __future__ import annotations

from scripts.update_readme import BLOCK, DEMO, README, demo_block


def test_the_readme_shows_the_committed_demo_results() -> None:
    match = BLOCK.search(README.read_text(encoding="utf-8"))
    assert match is not None, "README.md lost its demo:start / demo:end markers"
    assert (DEMO / "trajectories_top.png").stat().st_size > 0
    assert match[2] == demo_block(), "run: python scripts/update_readme.py"
