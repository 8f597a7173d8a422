"""docs/model.md §8 lists every unprinted parameter with its default: the list is the code's."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

from uav_env.config import Config

MODEL = Path(__file__).resolve().parents[1] / "docs" / "model.md"
FIELD = re.compile(r"`([a-z_]+)\.([a-z_0-9]+)`")


def _section8_rows() -> list[tuple[str, str]]:
    """(config-field cell, value cell) of each row of the §8 table."""
    text = MODEL.read_text(encoding="utf-8")
    section = text.split("## 8. Parameters the paper does not print", 1)[1]
    rows = []
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and len(cells) >= 3 and FIELD.search(cells[1]):
            rows.append((cells[1], cells[2]))
    return rows


def _value(text: str) -> object:
    text = text.strip().strip("`")
    if text in ("true", "false"):
        return text == "true"
    if text.startswith('"'):
        return text.strip('"')
    return float(text)


def _fields(cell: str) -> list[tuple[str, str]]:
    """The `group.field` names of a cell; a bare `field` after one inherits its group."""
    names = FIELD.findall(cell)
    group = names[0][0]
    rest = re.findall(r"`([a-z_0-9]+)`", FIELD.sub("", cell))
    return names + [(group, name) for name in rest]


ROWS = _section8_rows()


def test_section8_has_its_table() -> None:
    assert len(ROWS) > 40


@pytest.mark.parametrize(("cell", "values"), ROWS, ids=[r[0] for r in ROWS])
def test_section8_default_is_the_config_default(cell: str, values: str) -> None:
    config = Config()
    fields = _fields(cell)
    printed = [_value(v) for v in values.split(",")]
    assert len(printed) == len(fields), f"{cell}: {len(fields)} fields, {len(printed)} values"
    for (group, name), want in zip(fields, printed, strict=True):
        have = getattr(getattr(config, group), name)
        if isinstance(want, float):
            assert float(have) == pytest.approx(want, rel=1e-9), f"{group}.{name}"
        else:
            assert have == want, f"{group}.{name}"


@pytest.mark.parametrize(
    "group", ["leader", "controller", "metrics", "env", "world", "task", "curriculum", "passage"]
)
def test_every_field_of_the_controller_groups_is_documented(group: str) -> None:
    text = MODEL.read_text(encoding="utf-8")
    missing = [
        f.name
        for f in dataclasses.fields(getattr(Config(), group))
        if f"`{group}.{f.name}`" not in text
    ]
    assert not missing, f"docs/model.md does not name {group}.{missing}"
