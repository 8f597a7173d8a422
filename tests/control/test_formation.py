"""Formation shapes (paper §5.2, Table 5)."""

from __future__ import annotations

import numpy as np
import pytest

from uav_env.control.formation import (
    FORMATION_SHAPES,
    formation_offsets,
    initial_positions,
    rotate_offsets,
)


def test_v_for_five_uavs_is_table_5() -> None:
    expected = [[0, 0, 0], [-2, 2, 0], [-2, -2, 0], [-4, 4, 0], [-4, -4, 0]]
    np.testing.assert_array_equal(formation_offsets(5), expected)
    np.testing.assert_array_equal(formation_offsets(5, "v", 2.0), expected)


@pytest.mark.parametrize("n", [3, 7, 9])
def test_odd_v_is_symmetric_chevron(n: int) -> None:
    d = formation_offsets(n, "v", spacing=1.5)
    np.testing.assert_array_equal(d[0], 0.0)
    for k in range(1, n, 2):  # left arm k, right arm k+1 mirror each other
        rank = (k + 1) // 2
        np.testing.assert_allclose(d[k], [-1.5 * rank, 1.5 * rank, 0.0])
        np.testing.assert_allclose(d[k + 1], d[k] * [1, -1, 1])
    np.testing.assert_allclose(d[:, 1].sum(), 0.0)  # centred on the flight line


def test_line_is_abreast_and_table_5_start_positions() -> None:
    d = formation_offsets(5, "line")
    # The paper's start positions (Table 5) are a line abreast around U1 at (2, 30, 5).
    expected = [[2, 30, 5], [2, 32, 5], [2, 28, 5], [2, 34, 5], [2, 26, 5]]
    np.testing.assert_array_equal(initial_positions(np.array([2.0, 30.0, 5.0]), d), expected)


def test_wedge_rows() -> None:
    d = formation_offsets(6, "wedge", spacing=2.0)
    np.testing.assert_allclose(
        d, [[0, 0, 0], [-2, 1, 0], [-2, -1, 0], [-4, 2, 0], [-4, 0, 0], [-4, -2, 0]]
    )
    # partial last row, even count in an odd row: symmetric pair
    np.testing.assert_allclose(formation_offsets(5, "wedge")[3:], [[-4, 2, 0], [-4, -2, 0]])


def test_diamond_shapes() -> None:
    np.testing.assert_allclose(
        formation_offsets(4, "diamond", 1.0),
        np.array([[0, 0, 0], [-1, 0.5, 0], [-1, -0.5, 0], [-2, 0, 0]]),
    )
    d9 = formation_offsets(9, "diamond", 1.0)
    rows = [int(np.sum(np.isclose(d9[:, 0], -r))) for r in range(5)]
    assert rows == [1, 2, 3, 2, 1]
    np.testing.assert_allclose(d9[:, 1].sum(), 0.0)  # symmetric about the flight line


@pytest.mark.parametrize("shape", FORMATION_SHAPES)
@pytest.mark.parametrize("n", list(range(1, 13)))
def test_every_shape_keeps_spacing(shape: str, n: int) -> None:
    d = formation_offsets(n, shape, spacing=2.0)
    assert d.shape == (n, 3)
    np.testing.assert_array_equal(d[0], 0.0)
    assert np.all(d[:, 0] <= 0.0)  # nobody ahead of U1
    if n > 1:
        dist = np.linalg.norm(d[:, None] - d[None], axis=2)
        assert dist[~np.eye(n, dtype=bool)].min() >= 2.0 - 1e-12
    assert len({tuple(r) for r in d.tolist()}) == n


def test_rotate_offsets_quarter_turn() -> None:
    d = formation_offsets(3)
    np.testing.assert_allclose(
        rotate_offsets(d, np.pi / 2), [[0, 0, 0], [-2, -2, 0], [2, -2, 0]], atol=1e-12
    )
    np.testing.assert_allclose(rotate_offsets(d, 0.0), d)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((0,), "num_uavs"),
        ((-3,), "num_uavs"),
        ((2.5,), "num_uavs"),
        ((True,), "num_uavs"),
        ((5, "circle"), "shape: unknown formation 'circle'"),
        ((5, "v", 0.0), "spacing"),
        ((5, "v", float("nan")), "spacing"),
    ],
)
def test_formation_offsets_rejects_bad_input(args: tuple[object, ...], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        formation_offsets(*args)  # type: ignore[arg-type]


def test_initial_positions_and_rotate_reject_bad_shapes() -> None:
    with pytest.raises(ValueError, match="lead_position"):
        initial_positions(np.zeros(2), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="offsets"):
        initial_positions(np.zeros(3), np.zeros((1, 2)))
    with pytest.raises(ValueError, match="offsets: contains NaN"):
        rotate_offsets(np.full((1, 3), np.nan), 0.0)
