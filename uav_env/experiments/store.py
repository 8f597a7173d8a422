"""The runner's files: the table of record (an append-only CSV) and the run folder's manifest.

:class:`RecordTable` is the one file every finished run goes to at once (see
:mod:`uav_env.experiments.runner` for how the runner uses it); :func:`start_run` prepares a
run folder, storing the experiment's definition and :func:`code_version` in ``run.yaml`` and
checking them on resume. Nothing here starts a process.
"""

from __future__ import annotations

import base64
import contextlib
import csv
import datetime
import importlib.metadata
import io
import json
import os
import subprocess
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

Key = tuple[str, ...]


@dataclass(frozen=True)
class Row:
    """One run's result: a value per table column, and optional per-run arrays.

    Attributes:
        values: column → value (written with ``str()``; no line breaks).
        arrays: name → array, kept in the table's arrays log (not in the CSV).
    """

    values: Mapping[str, Any]
    arrays: Mapping[str, np.ndarray] = field(default_factory=dict)


# ---------------------------------------------------------------------------- table of record


class RecordTable:
    """An append-only CSV file with a fixed header, and an optional log of per-run arrays.

    Args:
        path: the CSV file.
        columns: the header, in order.
        key: the columns that identify a run (a task's key is these values as strings).
        arrays_path: the JSON-lines file of per-run arrays, one line per run with each
            numeric array's dtype, shape and bytes in base64 (``None``: rows carry none).

    Raises:
        ValueError: ``key`` names a column not in ``columns``.
    """

    def __init__(
        self,
        path: str | Path,
        columns: Sequence[str],
        key: Sequence[str],
        *,
        arrays_path: str | Path | None = None,
    ) -> None:
        self.path = Path(path)
        self.columns = tuple(columns)
        self.key = tuple(key)
        self.arrays_path = Path(arrays_path) if arrays_path is not None else None
        missing = [k for k in self.key if k not in self.columns]
        if missing:
            raise ValueError(f"{self.path}: key columns {missing} are not columns")

    def key_of(self, values: Mapping[str, Any]) -> Key:
        """The key of a row: its key columns' values as strings."""
        return tuple(str(values[k]) for k in self.key)

    def read(self) -> list[Row]:
        """Every complete row (values as strings) with its arrays; ``[]`` if there is no file.

        A last line without its line end (the writer was killed mid-line) is dropped; so is
        an arrays entry without a row (killed between the two).

        Raises:
            ValueError: the header is not :attr:`columns`, a row has the wrong number of
                fields, or a key appears twice (each names the file and the line).
        """
        rows: list[Row] = []
        index: dict[Key, int] = {}
        lines = _complete_lines(self.path)
        reader = csv.reader(io.StringIO("".join(lines), newline=""))
        header = next(reader, None)
        if header is None:
            return rows
        if tuple(header) != self.columns:
            raise ValueError(f"{self.path}: unexpected columns {header}")
        for n, fields in enumerate(reader, start=2):
            if len(fields) != len(self.columns):
                raise ValueError(
                    f"{self.path}: line {n}: expected {len(self.columns)} fields, got {len(fields)}"
                )
            values = dict(zip(self.columns, fields, strict=True))
            k = self.key_of(values)
            if k in index:
                raise ValueError(f"{self.path}: line {n}: run {k} appears twice")
            index[k] = len(rows)
            rows.append(Row(values))
        if self.arrays_path is not None:
            for n, line in enumerate(_complete_lines(self.arrays_path), start=1):
                try:
                    entry = json.loads(line)
                    k, arrays = tuple(entry["key"]), _decode_arrays(entry["arrays"])
                except (ValueError, KeyError, TypeError) as exc:  # binascii.Error too
                    raise ValueError(f"{self.arrays_path}: line {n}: {exc}") from None
                if k in index:  # the last entry of a key wins (a re-run after a kill)
                    i = index[k]
                    rows[i] = Row(rows[i].values, arrays)
        return rows

    @contextlib.contextmanager
    def appending(self) -> Iterator[Callable[[Row], Row]]:
        """Open the table for appending; yields ``append(row) -> row as stored``.

        A missing or empty file gets the header; a half-written last line is cut off first.
        Each row is flushed at once (its arrays before it).

        Raises:
            ValueError: (from ``append``) a row without exactly the table's columns, or a
                value with a line break.
        """
        self.path.parent.mkdir(parents=True, exist_ok=True)
        new = not _complete_lines(self.path)
        _cut_partial_line(self.path, remove=new)
        with contextlib.ExitStack() as stack:
            fh = stack.enter_context(self.path.open("a", newline="", encoding="utf-8"))
            if new:
                fh.write(_csv_line(self.columns))
                fh.flush()
            log = None
            if self.arrays_path is not None:
                _cut_partial_line(self.arrays_path, remove=new)
                log = stack.enter_context(self.arrays_path.open("a", encoding="utf-8"))

            def append(row: Row) -> Row:
                stored = self._stored(row)
                if log is not None and row.arrays:
                    arrays = {name: _encode_array(a) for name, a in stored.arrays.items()}
                    entry = {"key": self.key_of(stored.values), "arrays": arrays}
                    log.write(json.dumps(entry) + "\n")
                    log.flush()
                fh.write(_csv_line([stored.values[c] for c in self.columns]))
                fh.flush()
                return stored

            yield append

    def _stored(self, row: Row) -> Row:
        """``row`` as :meth:`read` will return it (values as strings)."""
        if set(row.values) != set(self.columns):
            extra = sorted(set(row.values) - set(self.columns))
            missing = [c for c in self.columns if c not in row.values]
            raise ValueError(f"{self.path}: row columns: missing {missing}, unexpected {extra}")
        values = {c: str(row.values[c]) for c in self.columns}
        for c, v in values.items():
            if "\n" in v or "\r" in v:
                raise ValueError(f"{self.path}: column {c!r}: line breaks are not allowed")
        arrays = {name: np.asarray(a) for name, a in row.arrays.items()}
        return Row(values, arrays)


def _complete_lines(path: Path) -> list[str]:
    """The file's lines up to its last line end (``[]`` if there is no file)."""
    if not path.is_file():
        return []
    raw = path.read_bytes()
    return raw[: raw.rfind(b"\n") + 1].decode("utf-8").splitlines(keepends=True)


def _cut_partial_line(path: Path, *, remove: bool) -> None:
    """Cut a half-written last line off ``path`` (or remove the file if ``remove``)."""
    if remove:
        path.unlink(missing_ok=True)
    elif path.is_file():
        raw = path.read_bytes()
        os.truncate(path, raw.rfind(b"\n") + 1)


def _csv_line(values: Iterable[Any]) -> str:
    buf = io.StringIO()
    csv.writer(buf).writerow(values)
    return buf.getvalue()


def _encode_array(a: np.ndarray) -> dict[str, Any]:
    """A numeric array as JSON: dtype, shape and its bytes in base64 (exact and compact)."""
    if a.dtype.kind not in "biufc":
        raise TypeError(f"cannot store {a.dtype} arrays in the arrays log (numbers only)")
    data = base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")
    return {"dtype": a.dtype.str, "shape": list(a.shape), "base64": data}


def _decode_arrays(raw: Mapping[str, Any]) -> dict[str, np.ndarray]:
    out = {}
    for name, a in raw.items():
        data = base64.b64decode(a["base64"], validate=True)
        array = np.frombuffer(data, dtype=np.dtype(a["dtype"])).reshape(a["shape"])
        out[str(name)] = array.copy()  # writable, like the array that was stored
    return out


# -------------------------------------------------------------------------------- run folder


def code_version() -> str:
    """The package version, plus ``+g<commit>`` (and ``.dirty``) in a git checkout of it."""
    try:
        version = importlib.metadata.version("uav-formation")
    except importlib.metadata.PackageNotFoundError:
        version = "unknown"
    root = Path(__file__).resolve().parents[2]

    def git(*args: str) -> str:
        done = subprocess.run(
            ["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10, check=True
        )
        return done.stdout.strip()

    try:
        if Path(git("rev-parse", "--show-toplevel")).resolve() != root:
            return version  # installed inside some other repository
        dirty = git("status", "--porcelain", "--untracked-files=no")
        return f"{version}+g{git('rev-parse', '--short=12', 'HEAD')}" + (".dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return version


def check_output_dir(path: str | Path) -> Path:
    """``path`` as a :class:`Path`, checked usable as an output folder (it may not exist yet).

    Raises:
        ValueError: ``path`` exists and is not a folder.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{out}: exists and is not a folder")
    return out


def prepare_output_dir(path: str | Path, outputs: Iterable[str]) -> Path:
    """Create the folder ``path`` and delete the files named in ``outputs`` from an earlier run.

    Only those files are touched: anything else in the folder stays.

    Raises:
        ValueError: ``path`` exists and is not a folder.
    """
    out = check_output_dir(path)
    out.mkdir(parents=True, exist_ok=True)
    for name in outputs:
        (out / name).unlink(missing_ok=True)
    return out


def _plain(data: Any) -> Any:
    """``data`` as it reads back from YAML (tuples as lists …), to compare with a stored one."""
    return yaml.safe_load(yaml.safe_dump(data, sort_keys=False))


def differing_keys(stored: Any, given: Any, prefix: str = "") -> list[str]:
    """Dotted keys where two nested mappings differ, each as ``key (stored A, given B)``."""
    if isinstance(stored, Mapping) and isinstance(given, Mapping):
        out = []
        for k in [*stored, *(k for k in given if k not in stored)]:
            where = f"{prefix}{k}"
            if k not in given or k not in stored:
                side = "stored only" if k in stored else "given only"
                out.append(f"{where} ({side})")
            else:
                out += differing_keys(stored[k], given[k], f"{where}.")
        return out
    if stored != given:
        return [f"{prefix.rstrip('.')} (stored {stored!r}, given {given!r})"]
    return []


def start_run(
    folder: str | Path,
    definition: Mapping[str, Any],
    *,
    resume: bool,
    outputs: Iterable[str],
    manifest: str = "run.yaml",
) -> Path:
    """Prepare a run folder and store the experiment's definition and the code version.

    Fresh (``resume=False``, or nothing to resume): the files of ``outputs`` (which should
    name the table, its arrays log and the manifest) are deleted, other files stay, and the
    manifest is written. ``resume=True`` with a manifest keeps everything and adds this
    session to the manifest.

    Args:
        folder: the run folder (created if missing).
        definition: everything that decides the runs' results (YAML-able).
        resume: keep the runs of an earlier session of the same definition.
        outputs: the experiment's files in the folder.
        manifest: the manifest's file name.

    Returns:
        The folder.

    Raises:
        ValueError: ``folder`` is a file; on resume, a stored definition that differs from
            ``definition`` (the message names every differing key), or outputs without a
            manifest (nothing says what they are).
    """
    out = check_output_dir(folder)
    path = out / manifest
    given = _plain(dict(definition))
    session = {"code_version": code_version(), "started": _now()}
    if resume and path.is_file():
        stored = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        diff = differing_keys(stored.get("definition", {}), given)
        if diff:
            raise ValueError(
                f"{path}: cannot resume with a different configuration: {'; '.join(diff)}"
            )
        stored.setdefault("sessions", []).append(session)
        _write_atomic(path, yaml.safe_dump(stored, sort_keys=False))
        return out
    outputs = list(outputs)
    if resume and any((out / name).exists() for name in outputs):
        raise ValueError(f"{out}: cannot resume: no {manifest} says what its files are")
    prepare_output_dir(out, [*outputs, manifest])
    data = {"code_version": session["code_version"], "definition": given, "sessions": [session]}
    _write_atomic(path, yaml.safe_dump(data, sort_keys=False))
    return out


def read_manifest(folder: str | Path, manifest: str = "run.yaml") -> dict[str, Any]:
    """The manifest :func:`start_run` wrote (``definition``, ``code_version``, ``sessions``).

    Raises:
        ValueError: no manifest in ``folder`` (not a run folder).
    """
    path = Path(folder) / manifest
    if not path.is_file():
        raise ValueError(f"{folder}: not a run folder (no {manifest})")
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    if not isinstance(data, dict) or not isinstance(data.get("definition"), dict):
        raise ValueError(f"{path}: expected a mapping with a definition")
    return data


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


__all__ = [
    "Key",
    "RecordTable",
    "Row",
    "check_output_dir",
    "code_version",
    "differing_keys",
    "prepare_output_dir",
    "read_manifest",
    "start_run",
]
