"""The table of record and the run folder: append, read back, half-written lines, resume checks."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.experiments.tiny import TOY_COLUMNS
from uav_env.experiments import store
from uav_env.experiments.store import (
    RecordTable,
    Row,
    code_version,
    differing_keys,
    read_manifest,
    start_run,
)


def _table(tmp_path: Path, arrays: bool = True) -> RecordTable:
    return RecordTable(
        tmp_path / "runs.csv",
        TOY_COLUMNS,
        ("name", "seed"),
        arrays_path=tmp_path / "arrays.jsonl" if arrays else None,
    )


def _row(seed: int, **arrays: np.ndarray) -> Row:
    return Row({"name": "a", "seed": seed, "value": seed / 3, "failure": ""}, arrays)


def test_rows_are_appended_and_read_back_exactly(tmp_path: Path) -> None:
    table = _table(tmp_path)
    assert table.read() == []
    x = np.arange(6, dtype=np.float64).reshape(2, 3) / 7
    with table.appending() as append:
        stored = append(_row(0, x=x))
        append(_row(1))
        # flushed at once: the file has both rows while it is still open
        assert (tmp_path / "runs.csv").read_text().count("\n") == 3
    assert stored.values == {"name": "a", "seed": "0", "value": "0.0", "failure": ""}
    back = table.read()
    assert [r.values for r in back] == [stored.values, _table(tmp_path)._stored(_row(1)).values]
    assert float(back[1].values["value"]) == 1 / 3  # floats exactly
    np.testing.assert_array_equal(back[0].arrays["x"], x)
    assert back[0].arrays["x"].dtype == np.float64 and back[1].arrays == {}
    with table.appending() as append:  # a second session appends, no second header
        append(_row(2))
    assert [r.values["seed"] for r in table.read()] == ["0", "1", "2"]
    assert (tmp_path / "runs.csv").read_text().splitlines()[0] == ",".join(TOY_COLUMNS)


def test_a_half_written_last_line_is_dropped_and_cut_before_the_next_row(tmp_path: Path) -> None:
    table = _table(tmp_path)
    with table.appending() as append:
        append(_row(0, x=np.zeros(2)))
    with (tmp_path / "runs.csv").open("a") as fh:
        fh.write("a,1,0.33")  # killed mid-line
    with (tmp_path / "arrays.jsonl").open("a") as fh:
        fh.write('{"key": ["a", "1"], "arr')
    assert [r.values["seed"] for r in table.read()] == ["0"]
    with table.appending() as append:
        append(_row(1, x=np.ones(2)))
    back = table.read()
    assert [r.values["seed"] for r in back] == ["0", "1"]
    np.testing.assert_array_equal(back[1].arrays["x"], np.ones(2))
    # killed between the arrays entry and its row: the entry is ignored, a re-run's wins
    with (tmp_path / "arrays.jsonl").open("a") as fh:
        fh.write('{"key": ["a", "2"], "arrays": {}}\n')
    assert len(table.read()) == 2
    # a header cut short is no table yet
    (tmp_path / "runs.csv").write_text("name,se")
    assert table.read() == []
    with table.appending() as append:
        append(_row(5))
    assert [r.values["seed"] for r in table.read()] == ["5"]


def test_malformed_tables_are_errors_naming_file_and_line(tmp_path: Path) -> None:
    table = _table(tmp_path, arrays=False)
    f = tmp_path / "runs.csv"
    for text, message in (
        ("planner,seed\nx,1\n", r"runs\.csv: unexpected columns \['planner', 'seed'\]"),
        ("name,seed,value,failure\na,1,2\na,2,4,\n", r"runs\.csv: line 2: expected 4 fields"),
        ("name,seed,value,failure\na,1,2,\na,1,2,\n", r"runs\.csv: line 3: run \('a', '1'\)"),
    ):
        f.write_text(text)
        with pytest.raises(ValueError, match=message):
            table.read()
    f.write_text("name,seed,value,failure\na,1,2,\n")
    (tmp_path / "arrays.jsonl").write_text("not json\n")
    with pytest.raises(ValueError, match=r"arrays\.jsonl: line 1"):
        _table(tmp_path).read()
    with pytest.raises(ValueError, match=r"key columns \['nope'\] are not columns"):
        RecordTable(f, TOY_COLUMNS, ("nope",))


def test_rows_must_fit_the_header(tmp_path: Path) -> None:
    table = _table(tmp_path)
    with table.appending() as append:
        with pytest.raises(ValueError, match=r"missing \['failure'\], unexpected \['extra'\]"):
            append(Row({"name": "a", "seed": 0, "value": 1, "extra": 2}))
        with pytest.raises(ValueError, match="column 'failure': line breaks are not allowed"):
            append(Row({"name": "a", "seed": 0, "value": 1, "failure": "two\nlines"}))
        with pytest.raises(TypeError, match="cannot store object arrays in the arrays log"):
            append(_row(0, x=np.array([object()])))
    assert table.read() == []  # nothing half-written


def test_differing_keys_are_dotted_paths() -> None:
    stored = {"seeds": 5, "config": {"planner": {"n_max": 150, "eta": 1.0}}, "old": 1}
    given = {"seeds": 5, "config": {"planner": {"n_max": 100, "eta": 1.0}}, "new": 2}
    assert differing_keys(stored, given) == [
        "config.planner.n_max (stored 150, given 100)",
        "old (stored only)",
        "new (given only)",
    ]
    assert differing_keys(stored, stored) == []


def test_a_fresh_start_replaces_the_outputs_and_stores_the_definition(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "runs.csv").write_text("old")
    (out / "notes.txt").write_text("mine")
    definition = {"seeds": 3, "planners": ("a", "b"), "config": {"n_max": 150}}
    assert start_run(out, definition, resume=False, outputs=["runs.csv"]) == out
    assert not (out / "runs.csv").exists() and (out / "notes.txt").read_text() == "mine"
    manifest = read_manifest(out)
    assert manifest["definition"] == {"seeds": 3, "planners": ["a", "b"], "config": {"n_max": 150}}
    assert manifest["code_version"] == code_version()
    assert [s["code_version"] for s in manifest["sessions"]] == [code_version()]
    (out / "runs.csv").write_text("kept")
    start_run(out, definition, resume=True, outputs=["runs.csv"])
    assert (out / "runs.csv").read_text() == "kept"
    assert len(read_manifest(out)["sessions"]) == 2
    with pytest.raises(ValueError, match=r"config\.n_max \(stored 150, given 100\)"):
        start_run(out, {**definition, "config": {"n_max": 100}}, resume=True, outputs=[])
    assert (out / "runs.csv").read_text() == "kept"  # refused: nothing touched
    start_run(out, {"seeds": 1}, resume=False, outputs=["runs.csv"])  # no resume: replace
    assert not (out / "runs.csv").exists() and read_manifest(out)["definition"] == {"seeds": 1}


def test_resume_without_a_manifest(tmp_path: Path) -> None:
    start_run(tmp_path / "new", {"seeds": 1}, resume=True, outputs=["runs.csv"])  # fresh
    assert read_manifest(tmp_path / "new")["definition"] == {"seeds": 1}
    old = tmp_path / "old"
    old.mkdir()
    (old / "runs.csv").write_text("from an older version")
    with pytest.raises(ValueError, match=r"old: cannot resume: no run\.yaml"):
        start_run(old, {"seeds": 1}, resume=True, outputs=["runs.csv"])
    with pytest.raises(ValueError, match=r"old: not a run folder \(no run\.yaml\)"):
        read_manifest(old)
    (old / "run.yaml").write_text(yaml.safe_dump([1, 2]))
    with pytest.raises(ValueError, match="expected a mapping with a definition"):
        read_manifest(old)
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="exists and is not a folder"):
        start_run(tmp_path / "file", {}, resume=False, outputs=[])


def test_code_version_names_the_commit_and_needs_no_git(monkeypatch: pytest.MonkeyPatch) -> None:
    version = code_version()
    root = Path(store.__file__).resolve().parents[2]
    if (root / ".git").exists():
        commit = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"],
            capture_output=True, text=True, check=True,
        ).stdout.strip()  # fmt: skip
        assert version.startswith(f"0.1.0+g{commit}")

    def no_git(*args: object, **kwargs: object) -> None:
        raise FileNotFoundError("git")

    monkeypatch.setattr(subprocess, "run", no_git)
    assert code_version() == "0.1.0"
