"""The formation suites: their episodes, scene variations and tables."""

from __future__ import annotations

import numpy as np
import pytest

from uav_env.experiments.formation import (
    PAPER_TABLE8,
    classify_failure,
    generalisation_markdown,
    scaled_obstacle_speed,
    shifted_start,
    table7_markdown,
    table8_episodes,
    table8_markdown,
)
from uav_env.scenario.io import get_scene


def test_table8_has_the_papers_groups() -> None:
    eps, scenes = table8_episodes(range(2))
    assert len(eps) == 16 and sorted({e.label for e in eps}) == list(PAPER_TABLE8)
    by = {e.label: e for e in eps if e.seed == 1}
    assert (by["F"].num_uavs, by["G"].num_uavs, by["H"].num_uavs) == (3, 7, 9)
    assert by["A"].options == () and by["D"].scenario in scenes
    b = np.asarray(dict(by["B"].options)["positions"])
    c = np.asarray(dict(by["C"].options)["positions"])
    base = np.asarray(get_scene("paper_urban").formation.positions)
    np.testing.assert_allclose(b - base, [[0, 5, 0]] * 5)
    np.testing.assert_allclose(c - base, [[0, -5, 0]] * 5)


def test_scaled_obstacle_speed() -> None:
    scene = get_scene("paper_urban")
    fast = scaled_obstacle_speed(scene, 1.3)
    for d0, d1 in zip(scene.dynamic, fast.dynamic, strict=True):
        np.testing.assert_allclose(np.asarray(d1.velocity), 1.3 * np.asarray(d0.velocity))
        assert d1.shape == d0.shape
    assert fast.static == scene.static and fast.name == "paper_urban×1.3"
    with pytest.raises(ValueError, match="has 5 UAVs, not 3"):
        shifted_start(scene, 3, 5.0)


ROW = {"label": "A", "scenario": "paper_urban", "seed": "0", "success": "True",
       "collisions": "0", "min_uav_distance": "0.8", "min_obstacle_distance": "1.5",
       "mean_formation_error": "2.5", "recovery_time": "1.0", "mode_switches": "4",
       "flight_time": "150.0", "order_parameter": "0.95", "failure": ""}  # fmt: skip


def test_tables_put_ours_beside_the_paper() -> None:
    second = {"seed": "1", "mean_formation_error": "3.5", "success": "False",
              "order_parameter": "0.75"}  # fmt: skip
    rows = [ROW, {**ROW, **second}]
    t8 = table8_markdown(rows)
    # mean [95 % t interval]; the error's interval 3 ± 6.35 is clipped at 0
    assert "| A | standard | 1/2 | 0 [0, 0] | 0.8 [0.8, 0.8] | 1.5 [1.5, 1.5] | 3 [0, 9.35] |" in t8
    # the order parameter's 0.85 ± 1.27 at 0 and at its bound 1
    assert "| 0.85 [0, 1] |" in t8
    assert "| A | 0.5976 | 1.8961 | 4.15 | 3.3 | 4 |" in t8  # the paper's print
    t7 = table7_markdown({"hierarchical": rows})
    assert "| success | 1/2 | – | – |" in t7
    assert "| mean_formation_error | 3 [0, 9.35] | 6.9879 | 4.1844 |" in t7


@pytest.mark.parametrize(
    ("change", "why"),
    [
        ({"failure": "worker died (signal 11)"}, "run failed: worker died (signal 11)"),
        ({"success": "False", "uav_collisions": "1"}, "collision between UAVs"),
        ({"success": "False", "obstacle_collisions": "2"}, "collision with an obstacle"),
        ({"success": "False", "trapped": "True"}, "trapped (no progress toward the goal)"),
        ({"success": "False"}, "time limit (not at the goal in max_cycles)"),
        ({}, "success"),
    ],
)
def test_failures_are_classified(change: dict[str, str], why: str) -> None:
    assert classify_failure({**ROW, **change}) == why


def test_generalisation_lists_every_failure() -> None:
    trapped = {
        "scenario": "random_city:3",
        "success": "False",
        "trapped": "True",
        "min_obstacle_distance": "1.2499729517345375",
        "flight_time": "300.00000000003",
    }
    text = generalisation_markdown([ROW, {**ROW, **trapped}])
    assert text.startswith("success: **1/2** = 50.0 %")
    assert (
        "| random_city:3 | 0 | trapped (no progress toward the goal) | 0 | 1.25 | 300 | – |" in text
    )
