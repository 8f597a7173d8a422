"""A native stable-baselines3 ``VecEnv`` over B formation envs: one row per UAV.

SB3 trains one policy on the rows of a vector env, auto-resets each row when its episode
ends, and bootstraps a row's return at a time limit from ``infos[row]["terminal_observation"]``
when ``infos[row]["TimeLimit.truncated"]`` is set. :class:`FormationVecEnv` gives it exactly
that for a team of UAVs, where each UAV's episode can end on its own:

* **Lanes and rows.** The vector env holds B *lanes*, each flying one team (a PettingZoo
  parallel env of :mod:`uav_env`) in ``capacity`` rows: row ``b · capacity + i`` is UAV
  ``uav_i`` of lane b. A team of N < capacity UAVs (a curriculum stage with fewer UAVs)
  leaves rows N … capacity − 1 of its lane *inactive*.
* **A UAV's episode end is a row's end.** When a UAV collides, leaves the map or is
  truncated, its row reports ``done`` with the final observation in
  ``terminal_observation``, ``TimeLimit.truncated`` (truncated and not terminated), SB3's
  episode record ``episode = {"r", "l", "t"}`` and ``is_success`` (the mission succeeded).
* **Finished UAVs are masked.** The row of a UAV whose episode ended while its team flies
  on is inactive until the team's episode ends: zero observation, reward 0, ``done`` every
  step (so no return is chained through it), and :attr:`acted_mask` False. SB3's PPO would
  still learn from such rows; :class:`agents.training.MaskedPPO` drops them from its
  rollout buffer, so a crash is an episode end and never a stream of zeros.
* **Auto-reset per lane.** When the last UAV of a lane's team is done, the lane starts a new
  team episode at once, with a scenario and N from :attr:`scenarios` (a fixed one, or a
  :class:`agents.curriculum.Curriculum`) and a seed from the vector env's generator. A
  scenario whose reset fails with the config's fixed planner seed can never be flown and is
  rejected (:meth:`ScenarioSource.reject`); with ``mission.plan_seed = -1`` each reset draws
  its own planner seeds, so a failed reset is only that draw's (kept in
  :attr:`FormationVecEnv.reset_failures`) and the scenario stays in play. Either way a lane
  gives up after :data:`RESET_ATTEMPTS` failed draws in a row.
* **In-process or subprocess.** ``processes = 0`` steps every lane in this process;
  ``processes = P ≥ 1`` spreads the lanes over P worker processes (each stepping its lanes
  one after the other). Both give the same rows for the same seed.
* **Residual.** With ``residual_scale > 0`` every lane runs the hierarchical controller on
  its team's observations: a row's observation is the env's with the controller's action
  appended (size + 3), and the action a row takes is a correction: the env is stepped with
  ``clip(a_controller + residual_scale · clip(a, −1, 1), −1, 1)``.
"""

from __future__ import annotations

import multiprocessing as mp
from collections import deque
from collections.abc import Sequence
from multiprocessing.connection import Connection
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from agents.lanes import (
    ENV_CACHE,
    BoolArray,
    EnvMaker,
    FixedScenario,
    Lane,
    LaneStep,
    ObsArray,
    ScenarioSource,
    TeamEnd,
    TeamSpec,
    serve_lanes,
)

#: draws of a scenario for a lane before the vector env gives up
RESET_ATTEMPTS = 20
#: the finished team episodes :attr:`FormationVecEnv.team_ends` keeps (the most recent)
TEAM_ENDS_KEPT = 1000


class RowVecEnv(VecEnv):
    """What SB3's ``VecEnv`` asks of a vector env whose rows are UAVs, not gymnasium envs:
    no attributes or methods to forward, no wrappers (``render_mode`` is ``None``)."""

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """``render_mode`` is ``None`` for every row; other attributes are not forwarded."""
        if attr_name == "render_mode":
            return [None for _ in self._get_indices(indices)]
        raise AttributeError(f"{type(self).__name__} rows have no attribute {attr_name!r}")

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"{type(self).__name__}: rows' attributes cannot be set ({attr_name!r})"
        )

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        raise AttributeError(f"{type(self).__name__}: rows have no methods ({method_name!r})")

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


class FormationVecEnv(RowVecEnv):
    """B formation envs as one SB3 ``VecEnv`` of ``B · capacity`` rows (module docstring).

    Args:
        maker: builds the env of a team spec (its config, version, episode limit).
        num_lanes: B, the teams flown at once.
        scenarios: where each new team episode's scenario and N come from.
        capacity: rows per lane (default: the N of the first spec drawn); every N drawn
            must fit.
        processes: 0 steps the lanes here; P ≥ 1 in P worker processes.
        residual_scale: > 0 makes the rows corrections of the controller's action (in
            units of u_max; the residual policy's bound).
        seed: seeds the generator of the team episodes' env seeds and scenario draws.
        start_method: multiprocessing start method of the workers (default ``forkserver``
            where available, else ``spawn``; both re-import the calling script, so guard its
            entry point with ``if __name__ == "__main__":``).

    Attributes:
        team_ends: the last :data:`TEAM_ENDS_KEPT` finished team episodes, oldest first.
        team_episodes: every finished team episode so far.
        reset_failures: ``(spec key, reason)`` of the last :data:`TEAM_ENDS_KEPT` failed
            resets of a scenario kept in play (random planner seeds).
        active: (rows,) which rows fly (their observation is a UAV's).
        acted_mask: (rows,) which rows flew when the last actions were taken.

    Raises:
        ValueError: a bad count, or an env whose observation size differs from the first.
    """

    def __init__(
        self,
        maker: EnvMaker,
        num_lanes: int,
        scenarios: ScenarioSource,
        *,
        capacity: int | None = None,
        processes: int = 0,
        residual_scale: float = 0.0,
        seed: int = 0,
        start_method: str | None = None,
    ) -> None:
        if isinstance(num_lanes, bool) or not isinstance(num_lanes, int) or num_lanes < 1:
            raise ValueError(f"num_lanes: expected an integer ≥ 1, got {num_lanes!r}")
        if isinstance(processes, bool) or not isinstance(processes, int) or processes < 0:
            raise ValueError(f"processes: expected an integer ≥ 0, got {processes!r}")
        if not (np.isfinite(residual_scale) and 0.0 <= residual_scale <= 2.0):
            raise ValueError(f"residual_scale: expected a number in [0, 2], got {residual_scale}")
        self.maker = maker
        self.scenarios = scenarios
        self.num_lanes = num_lanes
        self.residual_scale = float(residual_scale)
        self._rng = np.random.default_rng(seed)
        first = scenarios.sample(np.random.default_rng(seed))  # the spaces' probe only
        self.capacity = int(capacity if capacity is not None else first.num_uavs)
        probe = maker(first)
        agent = probe.possible_agents[0]
        obs_space = probe.observation_space(agent)
        probe.close()
        self.obs_size = int(obs_space.shape[0])
        extra = 3 if self.residual_scale > 0 else 0
        low = np.concatenate([obs_space.low, -np.ones(extra, dtype=np.float32)])
        high = np.concatenate([obs_space.high, np.ones(extra, dtype=np.float32)])
        self.team_ends: deque[TeamEnd] = deque(maxlen=TEAM_ENDS_KEPT)
        self.team_episodes = 0
        self.reset_failures: deque[tuple[str, str]] = deque(maxlen=TEAM_ENDS_KEPT)
        self._random_plans = maker.config.mission.plan_seed < 0
        self.acted_mask = np.zeros(num_lanes * self.capacity, dtype=bool)
        self.active = np.zeros(num_lanes * self.capacity, dtype=bool)
        self._actions: npt.NDArray[np.float32] | None = None
        self._closed = False
        lanes = [
            Lane(b, maker, self.capacity, self.obs_size, self.residual_scale)
            for b in range(num_lanes)
        ]
        self._lanes: list[Lane] = []
        self._remotes: list[Connection] = []
        self._procs: list[Any] = []
        self._owner: list[tuple[int, int]] = []  # lane -> (worker, local index)
        if processes == 0:
            self._lanes = lanes
        else:
            method = start_method or (
                "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
            )
            ctx: Any = mp.get_context(method)
            groups = [list(range(num_lanes))[w::processes] for w in range(processes)]
            groups = [g for g in groups if g]
            self._owner = [(0, 0)] * num_lanes
            for w, group in enumerate(groups):
                parent, child = ctx.Pipe()
                proc = ctx.Process(
                    target=serve_lanes, args=(child, [lanes[b] for b in group]), daemon=True
                )
                proc.start()
                child.close()
                self._remotes.append(parent)
                self._procs.append(proc)
                for k, b in enumerate(group):
                    self._owner[b] = (w, k)
        super().__init__(
            num_lanes * self.capacity,
            spaces.Box(low, high, dtype=np.float32),
            spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32),
        )

    # ------------------------------------------------------------------ lanes
    def _rows_of(self, lane: int) -> slice:
        return slice(lane * self.capacity, (lane + 1) * self.capacity)

    def _draw(self) -> tuple[TeamSpec, int]:
        spec = self.scenarios.sample(self._rng)
        return spec, int(self._rng.integers(0, 2**31 - 1))

    def _reset_lanes(self, lanes: Sequence[int]) -> list[tuple[ObsArray, BoolArray]]:
        """Start a team episode in each of ``lanes``; after a failed reset another spec is
        drawn, up to :data:`RESET_ATTEMPTS` times, the failed one rejected
        (:meth:`ScenarioSource.reject`) unless its planner seeds were drawn at random."""
        done: dict[int, tuple[ObsArray, BoolArray]] = {}
        todo = list(lanes)
        for _ in range(RESET_ATTEMPTS):
            jobs = [(b, *self._draw()) for b in todo]
            results = self._reset_jobs(jobs)
            todo = []
            for (b, spec, _seed), result in zip(jobs, results, strict=True):
                if isinstance(result, str):
                    if self._random_plans:
                        self.reset_failures.append((spec.key, result))
                    else:
                        self.scenarios.reject(spec, result)
                    todo.append(b)
                else:
                    done[b] = result
            if not todo:
                return [done[b] for b in lanes]
        raise RuntimeError(f"lanes {todo}: no flyable scenario in {RESET_ATTEMPTS} draws")

    def _reset_jobs(
        self, jobs: list[tuple[int, TeamSpec, int]]
    ) -> list[tuple[ObsArray, BoolArray] | str]:
        if not self._remotes:
            return [self._lanes[b].reset(spec, seed) for b, spec, seed in jobs]
        by_worker: dict[int, list[tuple[int, TeamSpec, int]]] = {}
        for b, spec, seed in jobs:
            w, k = self._owner[b]
            by_worker.setdefault(w, []).append((k, spec, seed))
        for w, items in by_worker.items():
            self._remotes[w].send(("reset", items))
        results: dict[int, list[tuple[ObsArray, BoolArray] | str]] = {
            w: _receive(self._remotes[w]) for w in by_worker
        }
        out = []
        cursor = dict.fromkeys(by_worker, 0)
        for b, _spec, _seed in jobs:
            w, _ = self._owner[b]
            out.append(results[w][cursor[w]])
            cursor[w] += 1
        return out

    def _step_lanes(self, actions: npt.NDArray[np.float32]) -> list[LaneStep]:
        per_lane = [actions[self._rows_of(b)] for b in range(self.num_lanes)]
        if not self._remotes:
            return [lane.step(a) for lane, a in zip(self._lanes, per_lane, strict=True)]
        groups: list[list[npt.NDArray[np.float32]]] = [[] for _ in self._remotes]
        for b, a in enumerate(per_lane):
            groups[self._owner[b][0]].append(a)
        for remote, group in zip(self._remotes, groups, strict=True):
            remote.send(("step", group))
        results = [_receive(remote) for remote in self._remotes]
        return [results[w][k] for w, k in self._owner]

    # ------------------------------------------------------------------ VecEnv API
    def reset(self) -> VecEnvObs:
        """Start a new team episode in every lane; (rows, obs size) observations."""
        if self._seeds[0] is not None:
            self._rng = np.random.default_rng(self._seeds[0])
        self._reset_seeds()
        results = self._reset_lanes(range(self.num_lanes))
        obs = np.concatenate([o for o, _ in results])
        self.active = np.concatenate([m for _, m in results])
        self.acted_mask = self.active.copy()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions, dtype=np.float32)
        if a.shape != (self.num_envs, 3):
            raise ValueError(f"actions: expected shape ({self.num_envs}, 3), got {a.shape}")
        if not np.isfinite(a[self.active]).all():
            row = int(np.flatnonzero(~np.isfinite(a).all(axis=1) & self.active)[0])
            raise ValueError(f"actions[{row}]: not finite (lane {row // self.capacity})")
        self._actions = a

    def step_wait(self) -> VecEnvStepReturn:
        assert self._actions is not None, "step_async() first"
        steps = self._step_lanes(self._actions)
        self._actions = None
        ended = [b for b, s in enumerate(steps) if s.team_end is not None]
        for b in ended:
            end = steps[b].team_end
            assert end is not None
            self.team_ends.append(end)
            self.team_episodes += 1
            self.scenarios.record(end.spec, end.success)
        if ended:
            for b, (o, m) in zip(ended, self._reset_lanes(ended), strict=True):
                steps[b].obs, steps[b].active = o, m
        self.acted_mask = self.active
        self.active = np.concatenate([s.active for s in steps])
        obs = np.concatenate([s.obs for s in steps])
        rewards = np.concatenate([s.rewards for s in steps])
        dones = np.concatenate([s.dones for s in steps])
        infos = [info for s in steps for info in s.infos]
        return obs, rewards, dones, infos

    def close(self) -> None:
        """Close every lane's envs and stop the workers (idempotent)."""
        if self._closed:
            return
        self._closed = True
        for lane in self._lanes:
            lane.close()
        for remote in self._remotes:
            try:
                remote.send(("close", None))
                remote.recv()
            except (BrokenPipeError, EOFError, OSError):
                pass
        for proc in self._procs:
            proc.join(timeout=10)
            if proc.is_alive():  # pragma: no cover - a hung worker
                proc.terminate()


def _receive(remote: Connection) -> Any:
    out = remote.recv()
    if isinstance(out, BaseException):
        raise out
    return out


__all__ = [
    "ENV_CACHE",
    "RESET_ATTEMPTS",
    "TEAM_ENDS_KEPT",
    "EnvMaker",
    "FixedScenario",
    "FormationVecEnv",
    "Lane",
    "LaneStep",
    "RowVecEnv",
    "ScenarioSource",
    "TeamEnd",
    "TeamSpec",
]
