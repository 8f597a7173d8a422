"""A curriculum of scenarios for training: random cities of graded size and density with a
growing number of UAVs, then the final scenario (``paper_urban`` by default), advanced on
the running success rate (the ``curriculum`` group; docs/model.md §7.6).

Stage k of the K = ``curriculum.stages`` city stages scales random_city's defaults by
``f = size_min + (1 − size_min) · k/(K − 1)`` (map length and width), fills lots with
probability ``fill_min + (0.85 − fill_min) · k/(K − 1)``, and grows walls with windows,
tree clusters and moving obstacles from none (one cluster) to the defaults; its team
episodes draw a city from ``cities_per_stage`` seeds and N uniformly from
``n_min … n_min + round((n_max − n_min)(k + 1)/K)``. Stage K is ``final_scenario`` with
``final_num_uavs``. Every draw comes from the generator the caller passes, so a seeded
training draws the same cities in the same order.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from typing import Any

import numpy as np

from agents.lanes import TeamSpec
from uav_env.config import CurriculumConfig
from uav_env.scenario.random_city import RandomCityConfig, random_city
from uav_env.scenario.scene import Scene

#: random_city's default lot fill, the last city stage's
FULL_FILL = 0.85


def stage_city_config(cfg: CurriculumConfig, stage: int) -> RandomCityConfig:
    """The random-city generator settings of city stage ``stage`` (0 … stages − 1).

    Raises:
        ValueError: ``stage`` is not a city stage.
    """
    if not 0 <= stage < cfg.stages:
        raise ValueError(f"stage: {stage} is not a city stage (0..{cfg.stages - 1})")
    base = RandomCityConfig()
    t = stage / (cfg.stages - 1) if cfg.stages > 1 else 1.0
    size = cfg.size_min + (1.0 - cfg.size_min) * t
    return dataclasses.replace(
        base,
        size_x=base.size_x * size,
        size_y=base.size_y * size,
        building_fill=cfg.fill_min + (FULL_FILL - cfg.fill_min) * t,
        walls_with_windows=round(base.walls_with_windows * t),
        tree_clusters=1 + round((base.tree_clusters - 1) * t),
        num_dynamic=round(base.num_dynamic * t),
    )


def stage_sizes(cfg: CurriculumConfig, stage: int) -> range:
    """The N a team episode of stage ``stage`` draws from."""
    if stage >= cfg.stages:
        return range(cfg.final_num_uavs, cfg.final_num_uavs + 1)
    top = cfg.n_min + round((cfg.n_max - cfg.n_min) * (stage + 1) / cfg.stages)
    return range(cfg.n_min, top + 1)


class Curriculum:
    """The scenario source of a curriculum training (a
    :class:`agents.vec_env.ScenarioSource`).

    Args:
        cfg: the ``curriculum`` group.

    Attributes:
        stage: the current stage (0 … ``cfg.stages``; the last is the final scenario).
        history: ``(team episodes so far, stage)`` at the start and at every advance.
        rejected: ``(spec key, reason)`` of every city that could not be flown.
    """

    def __init__(self, cfg: CurriculumConfig) -> None:
        self.cfg = cfg
        self.stage = 0
        self.episodes = 0
        self.history: list[tuple[int, int]] = [(0, 0)]
        self.rejected: list[tuple[str, str]] = []
        self._recent: deque[bool] = deque(maxlen=cfg.window)
        self._cities: dict[tuple[int, int], Scene] = {}
        self._bad: set[str] = set()

    @property
    def final(self) -> bool:
        """Whether the final scenario is being flown."""
        return self.stage >= self.cfg.stages

    @property
    def success_rate(self) -> float:
        """Success rate of the current stage's last ``window`` team episodes (NaN if none)."""
        return float(np.mean(self._recent)) if self._recent else float("nan")

    def city(self, stage: int, seed: int) -> Scene:
        """The random city ``seed`` of city stage ``stage`` (memoised)."""
        scene = self._cities.get((stage, seed))
        if scene is None:
            scene = random_city(seed, config=stage_city_config(self.cfg, stage))
            scene = dataclasses.replace(scene, name=f"curriculum_s{stage}_{seed}")
            self._cities[(stage, seed)] = scene
        return scene

    def sample(self, rng: np.random.Generator) -> TeamSpec:
        """The next team episode's scenario and N at the current stage."""
        cfg, k = self.cfg, self.stage
        sizes = stage_sizes(cfg, k)
        if self.final:
            n = sizes[0]
            return TeamSpec(cfg.final_scenario, n, f"final/{cfg.final_scenario}/{n}", k)
        for _ in range(4 * cfg.cities_per_stage):
            seed = cfg.city_seed + 1000 * k + int(rng.integers(cfg.cities_per_stage))
            n = int(rng.integers(sizes.start, sizes.stop))
            key = f"s{k}/city{seed}/{n}"
            if key not in self._bad:
                return TeamSpec(self.city(k, seed), n, key, k)
        raise RuntimeError(f"curriculum stage {k}: every city was rejected ({self.rejected[-3:]})")

    def record(self, spec: TeamSpec, success: bool) -> None:
        """Count a finished team episode; advance once the stage's running success rate
        over a full window reaches ``advance_at`` (episodes of an earlier stage, still
        flying when the stage advanced, do not count)."""
        self.episodes += 1
        if spec.stage != self.stage or self.final:
            return
        self._recent.append(bool(success))
        if len(self._recent) == self.cfg.window and self.success_rate >= self.cfg.advance_at:
            self.stage += 1
            self._recent.clear()
            self.history.append((self.episodes, self.stage))

    def reject(self, spec: TeamSpec, reason: str) -> None:
        """Never draw ``spec`` again (a city whose formation or path cannot be placed)."""
        if spec.stage >= self.cfg.stages:
            raise ValueError(f"curriculum: the final scenario {spec.key} cannot be flown: {reason}")
        self._bad.add(spec.key)
        self.rejected.append((spec.key, reason))

    def state_dict(self) -> dict[str, Any]:
        """What :meth:`load_state_dict` restores (for ``--resume``)."""
        return {
            "stage": self.stage,
            "episodes": self.episodes,
            "history": [list(h) for h in self.history],
            "recent": [bool(x) for x in self._recent],
            "bad": sorted(self._bad),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`state_dict`.

        Raises:
            ValueError: a stage outside this curriculum (another configuration's state).
        """
        stage = int(state["stage"])
        if not 0 <= stage <= self.cfg.stages:
            raise ValueError(f"curriculum state: stage {stage} not in 0..{self.cfg.stages}")
        self.stage = stage
        self.episodes = int(state["episodes"])
        self.history = [(int(a), int(b)) for a, b in state["history"]]
        self._recent = deque((bool(x) for x in state["recent"]), maxlen=self.cfg.window)
        self._bad = set(state["bad"])


__all__ = ["FULL_FILL", "Curriculum", "stage_city_config", "stage_sizes"]
