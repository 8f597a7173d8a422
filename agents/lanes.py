"""The lanes of :class:`agents.vec_env.FormationVecEnv`: one team env each and its rows.

Apart from the vector env (no stable-baselines3 or torch here), so that the worker processes
that step lanes start without importing them. :class:`TeamSpec` says what a team episode
flies, a :class:`ScenarioSource` draws them (:class:`FixedScenario`, or
:class:`agents.curriculum.Curriculum`), :class:`EnvMaker` builds their envs and a
:class:`Lane` steps one team in ``capacity`` rows (the vector env's docstring has the rules).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from uav_env.config import Config
from uav_env.env import UAVFormationEnv
from uav_env.planning import Planner
from uav_env.scenario.scene import Scene

FloatArray = npt.NDArray[np.float64]
ObsArray = npt.NDArray[np.float32]
BoolArray = npt.NDArray[np.bool_]

#: the lanes' env caches hold at most this many envs (scenario × N) each: each env holds a
#: PyBullet world and its last episode's trajectory (a 4-lane curriculum training with 24 a
#: lane reached 4.3 GB of memory in its first hour), and rebuilding one costs far less than
#: the team episode it flies
ENV_CACHE = 8


@dataclass(frozen=True)
class TeamSpec:
    """What one team episode flies.

    Attributes:
        scenario: a scenario of :class:`uav_env.env.UAVFormationEnv` (a shipped name, a
            ``random_city`` spec or a :class:`Scene`).
        num_uavs: N, at most the vector env's capacity.
        key: identifies (scenario, N) in a lane's env cache.
        stage: the curriculum stage it belongs to (0 without a curriculum).
    """

    scenario: str | Scene
    num_uavs: int
    key: str
    stage: int = 0


class ScenarioSource(Protocol):
    """Where lanes get their next team episode: a fixed spec or a curriculum."""

    def sample(self, rng: np.random.Generator) -> TeamSpec: ...

    def record(self, spec: TeamSpec, success: bool) -> None: ...

    def reject(self, spec: TeamSpec, reason: str) -> None:
        """``spec`` cannot be flown (its env could not be built or reset)."""


@dataclass
class FixedScenario:
    """Every team episode flies one scenario with one N."""

    scenario: str | Scene
    num_uavs: int

    def sample(self, rng: np.random.Generator) -> TeamSpec:
        del rng
        name = self.scenario if isinstance(self.scenario, str) else self.scenario.name
        return TeamSpec(self.scenario, self.num_uavs, f"{name}/{self.num_uavs}")

    def record(self, spec: TeamSpec, success: bool) -> None:
        del spec, success

    def reject(self, spec: TeamSpec, reason: str) -> None:
        raise ValueError(f"{spec.key}: cannot be flown: {reason}")


@dataclass(frozen=True)
class EnvMaker:
    """Builds the env of a :class:`TeamSpec` (picklable, so worker processes build their
    own).

    Attributes:
        config: the env's configuration.
        version: ``urban_formation_v1`` or ``v2`` (the task a learner can win; only v2's
            infos say ``success``, so only v2 rows report ``is_success``).
        max_cycles: the episode limit (``None``: ``env.max_cycles``).
        formation: the formation shape (``None``: the scene's own).
        planner: a planner instance instead of ``mission.planner`` (picklable).
    """

    config: Config
    version: int = 2
    max_cycles: int | None = None
    formation: str | None = None
    planner: Planner | None = None

    def __call__(self, spec: TeamSpec) -> UAVFormationEnv:
        from uav_env.env_v2 import UAVFormationEnvV2

        cls: type[UAVFormationEnv]
        if self.version == 2:
            cls = UAVFormationEnvV2
        elif self.version == 1:
            cls = UAVFormationEnv
        else:
            raise ValueError(f"version: expected 1 or 2, got {self.version!r}")
        return cls(
            spec.scenario, spec.num_uavs, formation=self.formation,
            max_cycles=self.max_cycles, config=self.config, planner=self.planner,
        )  # fmt: skip


@dataclass(frozen=True)
class TeamEnd:
    """A finished team episode (what a curriculum advances on).

    Attributes:
        lane: the lane that flew it.
        spec: what it flew.
        success: the mission succeeded.
        steps: env steps of the episode.
        returns: (N,) each UAV's undiscounted return.
        crashed: (N,) which UAVs collided or left the map during the episode.
    """

    lane: int
    spec: TeamSpec
    success: bool
    steps: int
    returns: FloatArray
    crashed: BoolArray


@dataclass
class LaneStep:
    """What one lane returns from a step: arrays of its ``capacity`` rows."""

    obs: ObsArray
    rewards: npt.NDArray[np.float32]
    dones: BoolArray
    infos: list[dict[str, Any]]
    active: BoolArray
    team_end: TeamEnd | None = None


@dataclass
class _Team:
    """The episode state of a lane's current team."""

    spec: TeamSpec
    env: UAVFormationEnv
    controller: Any
    returns: FloatArray
    lengths: npt.NDArray[np.int64]
    base: ObsArray  # (C, 3) the controller's actions on the last observations
    crashed: BoolArray  # (N,) collided or left the map at some step
    steps: int = 0
    started: float = field(default_factory=time.monotonic)


class Lane:
    """One team env of the vector env and its ``capacity`` rows.

    Args:
        index: the lane's index in the vector env.
        maker: builds the env of a team spec.
        capacity: rows of the lane (the largest N it flies).
        obs_size: the env's observation size.
        residual_scale: > 0: run the controller and take corrections of its action.
    """

    def __init__(
        self, index: int, maker: EnvMaker, capacity: int, obs_size: int, residual_scale: float
    ) -> None:
        self.index = index
        self.maker = maker
        self.capacity = capacity
        self.obs_size = obs_size
        self.residual_scale = residual_scale
        self._envs: OrderedDict[str, UAVFormationEnv] = OrderedDict()
        self._team: _Team | None = None
        self._row_size = obs_size + (3 if residual_scale > 0 else 0)

    # ------------------------------------------------------------------ env cache
    def _env(self, spec: TeamSpec) -> UAVFormationEnv:
        env = self._envs.pop(spec.key, None)
        if env is None:
            if spec.num_uavs > self.capacity:
                raise ValueError(
                    f"lane {self.index}: {spec.key} has {spec.num_uavs} UAVs, the vector env "
                    f"{self.capacity} rows per lane"
                )
            env = self.maker(spec)
            size = env.observation_space(env.possible_agents[0]).shape[0]
            if size != self.obs_size:
                env.close()
                raise ValueError(
                    f"lane {self.index}: {spec.key} observes {size} numbers, the vector env "
                    f"{self.obs_size}"
                )
            while len(self._envs) >= ENV_CACHE:
                _, old = self._envs.popitem(last=False)
                old.close()
        self._envs[spec.key] = env  # most recently used last
        return env

    # ------------------------------------------------------------------ rows
    def _rows(self, env: UAVFormationEnv, obs: dict[str, ObsArray]) -> ObsArray:
        """(C, row size) observations of the agents in ``obs``; the other rows zero."""
        out = np.zeros((self.capacity, self._row_size), dtype=np.float32)
        index = _agent_index(env)
        team = self._team
        for a, o in obs.items():
            i = index[a]
            out[i, : self.obs_size] = o
            if team is not None and self.residual_scale > 0:
                out[i, self.obs_size :] = team.base[i]
        return out

    def _control(self, obs: dict[str, ObsArray]) -> None:
        """The controller's actions on ``obs`` into the team's ``base``."""
        team = self._team
        if team is None or team.controller is None or not obs:
            return
        index = _agent_index(team.env)
        for a, act in team.controller(obs).items():
            team.base[index[a]] = act

    def reset(self, spec: TeamSpec, seed: int) -> tuple[ObsArray, BoolArray] | str:
        """Start a team episode of ``spec`` with env seed ``seed``: (C, row size)
        observations and the (C,) active rows, or why ``spec`` cannot be flown (its env
        could not be built or reset: no free formation slots, no plannable path)."""
        try:
            env = self._env(spec)
            obs, _ = env.reset(seed=seed)
        except (ValueError, RuntimeError) as exc:
            failed = self._envs.pop(spec.key, None)
            if failed is not None:
                failed.close()
            return f"{type(exc).__name__}: {exc}"
        controller = None
        if self.residual_scale > 0:
            from baselines import HierarchicalController

            controller = HierarchicalController.for_env(env)
            controller.reset(seed=seed)
        n = env.num_uavs
        self._team = _Team(
            spec, env, controller, np.zeros(n), np.zeros(n, dtype=np.int64),
            np.zeros((self.capacity, 3), dtype=np.float32), np.zeros(n, dtype=bool),
        )  # fmt: skip
        self._control(obs)
        active = np.zeros(self.capacity, dtype=bool)
        active[:n] = True
        return self._rows(env, obs), active

    def step(self, actions: npt.NDArray[np.float32]) -> LaneStep:
        """Step the team with the (C, 3) row actions (rows of finished UAVs ignored)."""
        team = self._team
        assert team is not None, "reset() first"
        env, index = team.env, _agent_index(team.env)
        live = list(env.agents)
        act: dict[str, FloatArray] = {}
        for a in live:
            i = index[a]
            if self.residual_scale > 0:
                a_i = team.base[i] + self.residual_scale * np.clip(actions[i], -1.0, 1.0)
                act[a] = np.clip(a_i, -1.0, 1.0)
            else:
                act[a] = actions[i]
        obs, rew, term, trunc, info = env.step(act)
        team.steps += 1
        self._control(obs)  # every agent that acted: the ended ones' terminal observations too
        rows = self._rows(env, obs)
        c = self.capacity
        out_obs = np.zeros_like(rows)
        rewards = np.zeros(c, dtype=np.float32)
        dones = np.ones(c, dtype=bool)
        infos: list[dict[str, Any]] = [{} for _ in range(c)]
        active = np.zeros(c, dtype=bool)
        elapsed = round(time.monotonic() - team.started, 6)
        for a in live:
            i = index[a]
            r = float(rew[a])
            team.returns[i] += r
            team.lengths[i] += 1
            team.crashed[i] |= bool(info[a]["collision"] or info[a]["lost"])
            rewards[i] = r
            if term[a] or trunc[a]:
                infos[i] = {
                    "terminal_observation": rows[i],
                    "TimeLimit.truncated": bool(trunc[a] and not term[a]),
                    "episode": {
                        "r": float(team.returns[i]),
                        "l": int(team.lengths[i]),
                        "t": elapsed,
                    },
                    "is_success": bool(info[a].get("success", False)),
                }
            else:
                dones[i] = False
                out_obs[i] = rows[i]
                active[i] = True
        end = None
        if not env.agents:
            success = any(bool(info[a].get("success", False)) for a in live)
            end = TeamEnd(
                self.index, team.spec, success, team.steps, team.returns.copy(),
                team.crashed.copy(),
            )  # fmt: skip
        return LaneStep(out_obs, rewards, dones, infos, active, end)

    def close(self) -> None:
        for env in self._envs.values():
            env.close()
        self._envs.clear()


def _agent_index(env: UAVFormationEnv) -> dict[str, int]:
    return {a: i for i, a in enumerate(env.possible_agents)}


# --------------------------------------------------------------------------------------------
# worker processes
# --------------------------------------------------------------------------------------------


def serve_lanes(remote: Connection, lanes: list[Lane]) -> None:
    """Serve the commands of :class:`FormationVecEnv` for ``lanes`` (by local index)."""
    try:
        while True:
            cmd, data = remote.recv()
            if cmd == "step":
                remote.send([lane.step(a) for lane, a in zip(lanes, data, strict=True)])
            elif cmd == "reset":
                remote.send([lanes[k].reset(spec, seed) for k, spec, seed in data])
            elif cmd == "close":
                for lane in lanes:
                    lane.close()
                remote.send(None)
                return
            else:  # pragma: no cover - a programming error
                raise RuntimeError(f"unknown command {cmd!r}")
    except (KeyboardInterrupt, EOFError):
        for lane in lanes:
            lane.close()
    except BaseException as exc:  # report it to the parent, then stop
        remote.send(RuntimeError(f"{type(exc).__name__}: {exc}"))
        raise


__all__ = [
    "ENV_CACHE",
    "EnvMaker",
    "FixedScenario",
    "Lane",
    "LaneStep",
    "ScenarioSource",
    "TeamEnd",
    "TeamSpec",
    "serve_lanes",
]
