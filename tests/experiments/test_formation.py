"""The formation suites: their episodes, scene variations and tables."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.env.envkit import SMALL_SCENE
from tests.experiments.policies import Climb, Hover
from uav_env.config import Config, override
from uav_env.experiments.formation import (
    PAPER_TABLE8,
    classify_failure,
    draw_failures,
    generalisation_markdown,
    picture_name,
    scaled_obstacle_speed,
    shifted_start,
    table7,
    table7_markdown,
    table8_episodes,
    table8_markdown,
)
from uav_env.scenario.io import get_scene, save_scene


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


ROW = {"label": "A", "policy": "hierarchical", "scenario": "paper_urban", "seed": "0",
       "success": "True", "collisions": "0", "lost": "0", "min_uav_distance": "0.8",
       "min_obstacle_distance": "1.5", "mean_formation_error": "2.5", "recovery_time": "1.0",
       "mode_switches": "4", "flight_time": "150.0", "order_parameter": "0.95",
       "failure": ""}  # fmt: skip


def test_tables_put_ours_beside_the_paper() -> None:
    second = {"seed": "1", "mean_formation_error": "3.5", "success": "False",
              "order_parameter": "0.75"}  # fmt: skip
    rows = [ROW, {**ROW, **second}]
    t8 = table8_markdown(rows)
    # mean [95 % t interval]; the error's interval 3 ± 6.35 is clipped at 0
    assert (
        "| A | standard | hierarchical | 1/2 | 0 [0, 0] | 0 [0, 0] | 0.8 [0.8, 0.8] "
        "| 1.5 [1.5, 1.5] | 3 [0, 9.35] |"
    ) in t8
    # the order parameter's 0.85 ± 1.27 at 0 and at its bound 1
    assert "| 0.85 [0, 1] |" in t8
    assert "| A | 0.5976 | 1.8961 | 4.15 | 3.3 | 4 |" in t8  # the paper's print
    t7 = table7_markdown({"hierarchical": rows})
    assert "| success | 1/2 | – | – |" in t7
    assert "| mean_formation_error | 3 [0, 9.35] | 6.9879 | 4.1844 |" in t7
    assert "| collisions | 0 [0, 0] | 0 | 0 |\n| lost | 0 [0, 0] | – | – |" in t7


def test_a_learned_policy_stands_beside_the_controller_with_its_lost_uavs() -> None:
    ppo = {"policy": "ppo:runs/ppo", "success": "False", "lost": "5", "collisions": "0"}
    rows = [ROW, {**ROW, "seed": "1"}, {**ROW, **ppo}, {**ROW, **ppo, "seed": "1"}]
    t8 = table8_markdown(rows)
    assert "| A | standard | hierarchical | 2/2 | 0 [0, 0] | 0 [0, 0] |" in t8
    assert "| A | standard | ppo:runs/ppo | 0/2 | 0 [0, 0] | 5 [5, 5] |" in t8
    # no episodes of group B: a row per policy all the same, none failed
    assert "| B | initial y +5 m | ppo:runs/ppo | 0/0 | – |" in t8
    t7 = table7_markdown({"hierarchical": rows[:2], "ppo:runs/ppo": rows[2:]})
    assert "| metric | hierarchical | ppo:runs/ppo | paper: traditional APF |" in t7
    assert "| success | 2/2 | 0/2 | – | – |" in t7
    assert "| lost | 0 [0, 0] | 5 [5, 5] | – | – |" in t7
    assert "| failed runs | 0 | 0 | – | – |" in t7


@pytest.mark.parametrize(
    ("change", "why"),
    [
        ({"failure": "worker died (signal 11)"}, "run failed: worker died (signal 11)"),
        ({"success": "False", "uav_collisions": "1"}, "collision between UAVs"),
        ({"success": "False", "obstacle_collisions": "2"}, "collision with an obstacle"),
        ({"success": "False", "trapped": "True"}, "trapped (no progress toward the goal)"),
        ({"success": "False"}, "time limit (not at the goal in max_cycles)"),
        ({"success": "False", "lost": "1", "trapped": "True"}, "1 UAV lost (left the map)"),
        ({"success": "False", "target_reached": "True", "lost": "2"}, "2 UAVs lost (left the map)"),
        (
            {"success": "False", "obstacle_collisions": "1", "lost": "4"},
            "collision with an obstacle; 4 UAVs lost (left the map)",
        ),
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
    lost = {**ROW, **trapped, "policy": "ppo:runs/ppo", "trapped": "False", "lost": "5"}
    pictures = {
        ("ppo:runs/ppo", "random_city:3", "0"): Path("ppo_runs_ppo_random_city_3_seed0.png")
    }
    text = generalisation_markdown([ROW, {**ROW, **trapped}, lost], pictures)
    assert text.startswith("- success of hierarchical: **1/2** = 50 % (Wilson 95 % [")
    assert (
        "- success of ppo:runs/ppo: **0/1** = 0 % (Wilson 95 % [0, 79.3] %); a UAV lost in 1/1"
        in text
    )
    assert (
        "| hierarchical | random_city:3 | 0 | trapped (no progress toward the goal) | 0 | 0 "
        "| 1.25 | 300 | – |"
    ) in text
    assert (
        "| ppo:runs/ppo | random_city:3 | 0 | 5 UAVs lost (left the map) | 0 | 5 | 1.25 | 300 "
        "| [top view](failures/ppo_runs_ppo_random_city_3_seed0.png) |"
    ) in text


def test_failure_pictures_are_named_without_path_characters() -> None:
    assert (
        picture_name("ppo:runs/a b", "random_city:3", "7") == "ppo_runs_a_b_random_city_3_seed7.png"
    )
    assert (
        picture_name("hierarchical", "random_city:3", "3") == "hierarchical_random_city_3_seed3.png"
    )


def test_table7_flies_every_policy_into_one_folder_and_refuses_another_list_on_resume(
    tmp_path: Path,
) -> None:
    scene = str(save_scene(SMALL_SCENE, tmp_path / "small.yaml"))
    cfg = override(Config(), {"env": {"max_cycles": 50, "lost_margin": 1.0},
                              "mission": {"planner": "rrt_star"},
                              "planner": {"n_max": 400}})  # fmt: skip
    out = tmp_path / "t7"
    policies = {"hover": Hover.for_env, "climb": Climb.for_env}
    rows = table7(policies, [0, 1], out, config=cfg, processes=1, scene_name=scene)
    assert list(rows) == ["hover", "climb"]
    assert [r["lost"] for r in rows["climb"]] == ["1", "1"]
    text = (out / "table7.md").read_text()
    assert "| metric | hover | climb | paper: traditional APF | paper: improved APF |" in text
    assert (
        "| collisions | 0 [0, 0] | 0 [0, 0] | 0 | 0 |\n| lost | 0 [0, 0] | 1 [1, 1] | – | – |"
        in text
    )
    episodes = (out / "episodes.csv").read_text().splitlines()
    assert len(episodes) == 5 and (out / "summary.md").is_file()
    again = table7(policies, [0, 1], out, config=cfg, processes=1, scene_name=scene, resume=True)
    assert again == rows
    with pytest.raises(
        ValueError, match=r"policies \(stored \['hover', 'climb'\], given \['climb'\]\)"
    ):
        table7({"climb": Climb.for_env}, [0, 1], out, config=cfg, processes=1, scene_name=scene,
               resume=True)  # fmt: skip


def test_every_failure_is_drawn_with_the_policy_that_flew_it(tmp_path: Path) -> None:
    scene = str(save_scene(SMALL_SCENE, tmp_path / "small.yaml"))
    cfg = override(Config(), {"env": {"max_cycles": 50, "lost_margin": 1.0},
                              "mission": {"planner": "rrt_star"},
                              "planner": {"n_max": 400}})  # fmt: skip
    row = {"scenario": scene, "seed": "0", "success": "False", "failure": ""}
    rows = [
        {**row, "policy": "climb"},
        {**row, "policy": "hover", "success": "True"},  # a success: not drawn
        {**row, "policy": "hover", "seed": "1", "failure": "worker died"},  # not flown again
    ]
    policies = {"hover": Hover.for_env, "climb": Climb.for_env}
    drawn = draw_failures(rows, policies, tmp_path / "failures", num_uavs=3, config=cfg)
    assert list(drawn) == [("climb", scene, "0")]
    picture = drawn[("climb", scene, "0")]
    assert picture.name == picture_name("climb", scene, "0") and picture.stat().st_size > 0
    with pytest.raises(KeyError, match="climb"):
        draw_failures(rows, {"hover": Hover.for_env}, tmp_path / "f2", num_uavs=3, config=cfg)
