"""The Wavefront .obj reader: what it accepts, and errors that name file and line only."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from tests.config.blocking import returns_promptly
from uav_env.sim.geometry import (
    box_primitive,
    cylinder_primitive,
    primitive_signed_distance,
    primitives_signed_distance,
    read_obj_vertices_faces,
)

CUBE = Path(__file__).resolve().parents[1] / "scenario" / "data" / "unit_cube.obj"


def _write(tmp_path: Path, text: str, name: str = "m.obj") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _error(path: Path) -> str:
    with pytest.raises(ValueError) as info:
        read_obj_vertices_faces(str(path))
    return str(info.value)


@pytest.mark.parametrize("token", ["inf", "-inf", "nan", "NaN", "1e999", "-Infinity"])
def test_a_non_finite_vertex_is_refused_with_file_and_line(tmp_path: Path, token: str) -> None:
    first = "v -0.5 -0.5 -0.5"
    path = _write(tmp_path, CUBE.read_text().replace(first, f"v {token} -0.5 -0.5", 1))
    line = CUBE.read_text().splitlines().index(first) + 1
    assert _error(path) == f"{path}:{line}: malformed record: vertex coordinates must be finite"


@pytest.mark.parametrize(
    ("record", "message"),
    [
        ("v 1 SECRET 3", "vertex coordinates must be numbers"),
        ("v 1 2", "vertex needs 3 coordinates"),
        ("f 1 SECRET 3", "face indices must be integers"),
        ("f 1 2/SECRET", "face needs 3 vertices"),
        ("f 1 2 SECRET/1", "face indices must be integers"),
    ],
)
def test_parse_errors_name_the_line_and_echo_nothing_of_the_file(
    tmp_path: Path, record: str, message: str
) -> None:
    path = _write(tmp_path, f"v 0 0 0\nv 1 0 0\nv 0 1 0\n{record}\n")
    text = _error(path)
    assert text == f"{path}:4: malformed record: {message}"
    assert "SECRET" not in text


def test_an_out_of_range_face_index_names_its_line(tmp_path: Path) -> None:
    path = _write(tmp_path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n")
    assert _error(path) == f"{path}:5: face index out of range (mesh has 3 vertices)"
    path = _write(tmp_path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n")
    assert _error(path) == f"{path}:4: face index out of range (mesh has 3 vertices)"


def test_a_mesh_whose_faces_are_all_degenerate_is_refused(tmp_path: Path) -> None:
    collinear = _write(tmp_path, "v 0 0 0\nv 1 1 1\nv 2 2 2\nv 3 3 3\nf 1 2 3\nf 2 3 4\n")
    assert _error(collinear) == (
        f"{collinear}: mesh has no face of non-zero area (all 2 triangles are degenerate)"
    )
    decimals = _write(tmp_path, "v 0 0 0\nv 0.1 0.2 0.3\nv 0.3 0.6 0.9\nf 1 2 3\n", "d.obj")
    assert "no face of non-zero area" in _error(decimals)


def test_degenerate_faces_are_dropped(tmp_path: Path) -> None:
    # the unit cube plus a needle (a zero-area triangle) sticking out of it
    text = CUBE.read_text() + "v 3 3 3\nv 4 4 4\nf 7 9 10\n"  # (0.5, 0.5, 0.5) is v 7
    v, f = read_obj_vertices_faces(str(_write(tmp_path, text)))
    cube_v, cube_f = read_obj_vertices_faces(str(CUBE))
    assert len(v) == len(cube_v) + 2
    np.testing.assert_array_equal(f, cube_f)


def test_the_unit_cube_reads(tmp_path: Path) -> None:
    v, f = read_obj_vertices_faces(str(CUBE))
    assert v.shape == (8, 3) and f.shape == (12, 3)
    # CRLF line ends, comments, other records and bytes that are not UTF-8 outside v/f
    raw = CUBE.read_bytes().replace(b"\n", b"\r\n")
    path = tmp_path / "crlf.obj"
    path.write_bytes(b"# caf\xe9\r\no block\r\n" + raw)
    v2, f2 = read_obj_vertices_faces(str(path))
    np.testing.assert_array_equal(v2, v)
    np.testing.assert_array_equal(f2, f)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs POSIX FIFOs")
def test_a_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "x.obj"
    os.mkfifo(fifo)
    error = returns_promptly(lambda: read_obj_vertices_faces(str(fifo)), fifo)
    assert isinstance(error, ValueError)
    assert str(error) == f"{fifo}: cannot read mesh: not a regular file (a FIFO)"


def test_a_missing_mesh(tmp_path: Path) -> None:
    missing = tmp_path / "nope.obj"
    assert _error(missing) == f"{missing}: cannot read mesh (No such file or directory)"


def test_the_batch_primitive_distance_is_the_scalar_one() -> None:
    rng = np.random.default_rng(8)
    prims = [
        box_primitive((1.0, 2.0, 3.0), (4.0, 2.0, 6.0), 0.7),
        box_primitive((-3.0, 0.0, 1.0), (1.0, 1.0, 1.0)),
        cylinder_primitive((2.0, -2.0, 0.0), 1.5, 4.0),
    ]
    which = [prims[k] for k in rng.integers(0, 3, 600)]
    pts = np.array([pr[1:4] for pr in which]) + rng.uniform(-3.5, 3.5, (600, 3))
    want = np.array([primitive_signed_distance(pr, q) for pr, q in zip(which, pts, strict=True)])
    got = primitives_signed_distance(which, pts)
    assert (want < 0).sum() > 20 and (want > 0).sum() > 300
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-12)
    assert primitives_signed_distance([], np.zeros((0, 3))).shape == (0,)
    with pytest.raises(ValueError, match=r"^points: 2 rows for 1 primitives"):
        primitives_signed_distance(prims[:1], pts[:2])
