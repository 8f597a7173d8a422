"""The groups of the learning task: ``task`` (the reward and episode ends of
``urban_formation_v2``) and ``curriculum`` (the scenario distribution a training advances
through). Neither changes ``urban_formation_v1``, whose reward is the ``reward`` group.

The reward and why its ordering holds: docs/model.md §5.2; the curriculum: §5.3.
"""

from __future__ import annotations

from dataclasses import dataclass

from uav_env.config.schema import Validated, param

#: what a collision does in ``urban_formation_v2`` (``task.collision``)
COLLISION_MODES = ("end_uav", "end_team", "continue")


@dataclass(frozen=True)
class TaskConfig(Validated):
    """Reward and episode ends of ``urban_formation_v2`` (docs/model.md §5.2).

    Per live UAV and step: ``w_progress · Δs_i`` (its own progress along the path, a
    telescoping potential difference) + ``alive`` − the three bounded penalties (formation,
    proximity, control, each in ``[0, w]``) − ``w_collision`` on a collision or on leaving
    the map; when the mission succeeds every live UAV gets ``w_goal`` plus the alive reward
    of the steps it saves, ``alive · (max_cycles − t)``. ``alive`` is the sum of the three
    penalty weights, so a live UAV's per-step reward before progress and collisions lies in
    ``[0, alive]``: flying on is never worse than ending the episode.
    """

    w_progress: float = param(
        1.0, doc="reward per metre of the UAV's own progress along the global path", lo=0.0
    )
    w_formation: float = param(
        0.01,
        doc="penalty per step at a formation error of formation_scale or more (linear below)",
        lo=0.0,
    )
    formation_scale: float = param(
        10.0,
        doc="formation error at which the formation penalty saturates",
        unit="m",
        lo=0.0,
        lo_open=True,
    )
    w_proximity: float = param(
        0.01,
        doc="penalty per step at δ_safe from an obstacle (a ramp from 0 at r_u)",
        lo=0.0,
    )
    w_control: float = param(0.002, doc="penalty per step on ‖u‖² / u_max²", lo=0.0)
    w_collision: float = param(
        10.0,
        doc="penalty of a collision (obstacle closer than δ_safe, a UAV closer than r_s) or "
        "of leaving the map; per step in contact with collision = continue",
        lo=0.0,
    )
    w_goal: float = param(
        10.0, doc="bonus of every live UAV when the mission ends at the goal", lo=0.0
    )
    collision: str = param(
        "end_uav",
        doc="what a collision does: end_uav (the UAV's episode ends, the others fly on), "
        "end_team (every UAV's episode ends), continue (penalised every step in contact, "
        "flies on); leaving the map always ends the UAV's episode",
        choices=COLLISION_MODES,
    )
    ahead_max: float = param(
        5.0,
        doc="a UAV's progress counts up to this far ahead of the virtual leader along the path "
        "(racing ahead of the formation earns nothing)",
        unit="m",
        lo=0.0,
    )
    progress_step: float = param(
        0.5,
        doc="largest change of a UAV's path position in one step (bounds the progress term; "
        "a projection that jumps across a corner is followed at this rate)",
        unit="m",
        lo=0.0,
        lo_open=True,
    )

    @property
    def alive(self) -> float:
        """The alive reward per step: the sum of the bounded penalties' weights."""
        return self.w_formation + self.w_proximity + self.w_control


@dataclass(frozen=True)
class CurriculumConfig(Validated):
    """The scenario distribution of a curriculum training (docs/model.md §5.3).

    ``stages`` random-city stages graded from small and sparse to the size and density of
    ``random_city``'s defaults, then the final stage ``final_scenario`` with
    ``final_num_uavs`` UAVs. Stage k of the cities draws N uniformly from
    ``n_min … n_min + round((n_max − n_min)(k + 1)/stages)`` and its cities from
    ``cities_per_stage`` seeds starting at ``city_seed + 1000 k``. A training advances to
    the next stage once the success rate of the last ``window`` team episodes of the stage
    reaches ``advance_at``.
    """

    stages: int = param(3, doc="random-city stages before the final scenario", lo=1, hi=10)
    n_min: int = param(3, doc="fewest UAVs of a city stage", symbol="N", lo=1)
    n_max: int = param(9, doc="most UAVs of the last city stage", symbol="N", lo=1)
    size_min: float = param(
        0.4,
        doc="map size of the first stage, as a fraction of random_city's default 150 m × 60 m",
        lo=0.2,
        hi=1.0,
    )
    fill_min: float = param(
        0.3,
        doc="building fill of the first stage (random_city's building_fill; default 0.85 last)",
        lo=0.0,
        hi=0.85,
    )
    cities_per_stage: int = param(16, doc="cities of each city stage", lo=1)
    city_seed: int = param(
        200_000,
        doc="first city seed of the training cities (far from the evaluation's 0–99 and the "
        "tuning's 1000–1029)",
        lo=0,
    )
    final_scenario: str = param("paper_urban", doc="the last stage's scenario")
    final_num_uavs: int = param(5, doc="UAVs of the last stage", symbol="N", lo=1)
    advance_at: float = param(
        0.5, doc="success rate over the last window episodes that advances a stage", lo=0.0, hi=1.0
    )
    window: int = param(20, doc="team episodes the running success rate is taken over", lo=1)

    ordered = (("n_min", "n_max"),)


__all__ = ["COLLISION_MODES", "CurriculumConfig", "TaskConfig"]
