"""The README's demo block is what ``scripts/update_readme.py`` makes of ``docs/demo/``."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from scripts.update_readme import BLOCK, DEMO, README, demo_block


def test_the_readme_shows_the_committed_demo_results() -> None:
    match = BLOCK.search(README.read_text(encoding="utf-8"))
    assert match is not None, "README.md lost its demo:start / demo:end markers"
    assert (DEMO / "trajectories_top.png").stat().st_size > 0
    assert match[2] == demo_block(), "run: python scripts/update_readme.py"


#: the longest intro paragraph the README may put between its title and the demo block
INTRO_CHARS = 700


def opening_problems(text: str) -> list[str]:
    """What keeps a README's text from opening with the demo block (issue #12 §4: the
    picture `make demo` draws and the table it prints): its title, at most one short
    paragraph of prose, then the block, which starts with the picture. Empty when fine."""
    match = BLOCK.search(text)
    if match is None:
        return ["no demo:start / demo:end markers"]
    title, _, intro = text[: match.start()].partition("\n")
    problems = []
    if not title.startswith("# "):
        problems.append(f"the first line is not the title: {title[:40]!r}")
    paragraphs = [p for p in intro.strip().split("\n\n") if p.strip()]
    if len(paragraphs) > 1:
        problems.append(f"{len(paragraphs)} paragraphs before the demo block (at most 1)")
    for p in paragraphs:
        if len(p) > INTRO_CHARS:
            problems.append(f"an intro of {len(p)} characters (at most {INTRO_CHARS})")
        if p.lstrip().startswith(("#", "!", "|", "```", "<", "-", "*")):
            problems.append(f"not a paragraph of prose before the block: {p[:40]!r}")
    if not match[2].startswith("![") or "\n| metric | value |\n" not in match[2]:
        problems.append("the block does not open with the picture and hold the table")
    return problems


def test_the_readme_opens_with_the_demo_block() -> None:
    assert opening_problems(README.read_text(encoding="utf-8")) == []


@pytest.mark.parametrize(
    ("edit", "problem"),
    [
        (lambda head: head + "## Install\n\nFirst install it.\n\n", "3 paragraphs"),
        (lambda head: head + "## Install\n\n", "not a paragraph of prose"),
        (lambda head: head.rstrip("\n") + " word" * 200 + "\n\n", "characters"),
        (lambda head: "Intro first.\n\n" + head, "the first line is not the title"),
    ],
)
def test_the_opening_check_refuses_a_readme_that_buries_the_demo(
    edit: Callable[[str], str], problem: str
) -> None:
    text = README.read_text(encoding="utf-8")
    start = text.index("<!-- demo:start")
    problems = opening_problems(edit(text[:start]) + text[start:])
    assert any(problem in p for p in problems), problems
