"""read_mapping: every bad input is a ``ValueError`` that starts with the file."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from tests.config.blocking import returns_promptly
from uav_env.config import load_config, read_mapping
from uav_env.config.files import read_bytes


def test_yaml_exponents_without_a_sign_or_a_point_are_numbers(tmp_path: Path) -> None:
    path = tmp_path / "run.yaml"
    path.write_text("a: 1e3\nb: 1.0e3\nc: 4e-1\nd: -2.5E+2\ne: .5e1\nf: 1.0e+3\ng: '1e3'\n")
    assert read_mapping(path) == {
        "a": 1000.0,
        "b": 1000.0,
        "c": 0.4,
        "d": -250.0,
        "e": 5.0,
        "f": 1000.0,
        "g": "1e3",  # quoted: a string, as written
    }
    # ints, plain words and YAML 1.1 floats are read as before
    path.write_text("a: 12\nb: e3\nc: 1.5\nd: 1_000\ne: 0x1f\nf: 2e\n")
    assert read_mapping(path) == {"a": 12, "b": "e3", "c": 1.5, "d": 1000, "e": 31, "f": "2e"}


def test_a_config_file_accepts_exponents(tmp_path: Path) -> None:
    path = tmp_path / "run.yaml"
    path.write_text("dynamics:\n  dt: 1e-2\n")
    assert load_config(path).dynamics.dt == 0.01


def _utf8_error(path: Path, data: bytes) -> str:
    path.write_bytes(data)
    with pytest.raises(ValueError) as info:
        read_mapping(path)
    return str(info.value)


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_non_utf8_text_names_file_line_and_byte(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"run{suffix}"
    text = '{"a": 1,\n "name": "caf\xe9"}\n' if suffix == ".json" else "a: 1\nname: caf\xe9\n"
    message = _utf8_error(path, text.encode("latin-1"))
    assert message == (
        f"{path}:2: not UTF-8 text (byte 0xe9 at column {text.splitlines()[1].index('é') + 1}); "
        "save the file as UTF-8"
    )


def test_an_integer_of_more_digits_than_python_reads(tmp_path: Path) -> None:
    digits = "7" * 5000
    limit = sys.get_int_max_str_digits()
    json_path = tmp_path / "run.json"
    json_path.write_text('{"a": ' + digits + "}")
    with pytest.raises(ValueError) as info:
        read_mapping(json_path)
    assert str(info.value) == (
        f"{json_path}: cannot parse: an integer of 5000 digits (at most {limit} are read)"
    )
    yaml_path = tmp_path / "run.yaml"
    yaml_path.write_text("a: 1\nb: " + digits + "\n")
    with pytest.raises(ValueError) as info:
        read_mapping(yaml_path)
    assert str(info.value).startswith(
        f"{yaml_path}: cannot parse: an integer of 5000 digits (at most {limit} are read)\n"
        '  in "<unicode string>", line 2, column 4'
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("a: 1\nb: !!int abc\n", "invalid literal for int() with base 10: 'abc'\n  in "),
        ("a: !!float abc\n", "could not convert string to float: 'abc'"),
        ("a: !!timestamp 2001-13-01\n", "month must be in 1..12"),
    ],
)
def test_a_value_its_tag_cannot_construct(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "run.yaml"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        read_mapping(path)
    assert str(info.value).startswith(f"{path}: cannot parse: {message}")


@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("deep.json", '{"a": ' + "[" * 100_000 + "]" * 100_000 + "}"),
        ("deep.json", '{"a": ' + '{"b": ' * 100_000 + "1" + "}" * 100_000 + "}"),
        ("deep.yaml", "a: " + "[" * 100_000 + "]" * 100_000 + "\n"),
    ],
)
def test_deep_nesting_is_a_parse_error(tmp_path: Path, name: str, text: str) -> None:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        read_mapping(path)
    assert str(info.value).startswith(f"{path}: cannot parse: ")
    assert "nest" in str(info.value)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs POSIX FIFOs")
@pytest.mark.parametrize("name", ["run.yaml", "run.json"])
def test_a_fifo_is_refused_without_blocking(tmp_path: Path, name: str) -> None:
    fifo = tmp_path / name
    os.mkfifo(fifo)
    error = returns_promptly(lambda: read_mapping(fifo), fifo)
    assert isinstance(error, ValueError)
    assert str(error) == f"{fifo}: cannot read file: not a regular file (a FIFO)"


def test_a_directory_or_a_device_is_refused(tmp_path: Path) -> None:
    folder = tmp_path / "run.yaml"
    folder.mkdir()
    with pytest.raises(ValueError) as info:
        read_mapping(folder)
    assert str(info.value) == f"{folder}: cannot read file: not a regular file (a directory)"
    if os.name == "posix":
        with pytest.raises(ValueError) as info:
            read_bytes(os.devnull)
        assert str(info.value) == (
            f"{os.devnull}: cannot read file: not a regular file (a character device)"
        )


def test_read_bytes_names_what_it_reads(tmp_path: Path) -> None:
    path = tmp_path / "m.obj"
    path.write_bytes(b"v 0 0 0\n")
    assert read_bytes(path, "mesh") == b"v 0 0 0\n"
    with pytest.raises(ValueError) as info:
        read_bytes(tmp_path / "nope.obj", "mesh")
    assert (
        str(info.value) == f"{tmp_path / 'nope.obj'}: cannot read mesh (No such file or directory)"
    )
