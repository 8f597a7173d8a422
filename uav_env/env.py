"""``UAVFormationEnv``: the PettingZoo parallel environment of ``urban_formation_v0``.

A thin shell: it wires the scene and its collision world (:mod:`uav_env.sim.world`), the
global path (:mod:`uav_env.guidance.mission`), the virtual leader
(:mod:`uav_env.guidance.leader`), the UAV dynamics (:mod:`uav_env.sim.dynamics`), sensing and
observations (:mod:`uav_env.task.observation`), rewards (:mod:`uav_env.task.rewards`) and
metrics (:mod:`uav_env.task.metrics`) into the PettingZoo ``ParallelEnv`` API. It owns no
physics and no force law of its own.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from uav_env.config import Config, load_config, override
from uav_env.control.formation import formation_offsets, initial_positions
from uav_env.guidance.leader import GlobalPath, VirtualLeader
from uav_env.guidance.mission import (
    RANDOM_CITY,
    FixedSceneSource,
    Mission,
    MissionSource,
    RandomCitySource,
)
from uav_env.render import HumanViewer, Renderer, display_available
from uav_env.scenario.scene import Scene
from uav_env.sim.dynamics import _integrate_unchecked, _saturate_unchecked
from uav_env.task.metrics import Trajectory, formation_summary, summary_kwargs
from uav_env.task.observation import (
    ObservationLayout,
    ObservationScale,
    _encode_unchecked,
    lidar_directions,
)
from uav_env.task.rewards import _reward_terms_unchecked, _total_unchecked

if TYPE_CHECKING:
    from uav_env.planning import Planner
    from uav_env.sim.world import World

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
ObsArray = npt.NDArray[np.float32]

AGENT_PREFIX = "uav_"


def _mean(x: FloatArray) -> float:
    """Mean of a non-empty 1-D array, as ``float(x.mean())`` (the same sum and division) without
    the method's dispatch overhead."""
    return float(np.add.reduce(x)) / len(x)


class UAVFormationEnv(ParallelEnv[str, ObsArray, ObsArray]):
    """A formation of N follower UAVs tracking a virtual leader along a global path through a city.

    The mission comes from the paper (Wang et al., Sensors 2026): a virtual leader flies the
    global path (planned by DASRRT* by default) and waits for lagging UAVs; each follower
    ``uav_i`` must hold its formation offset ``d_i`` from the leader while avoiding the static
    buildings and trees, the moving obstacles and each other. One agent per follower;
    ``uav_0`` is the paper's U1, whose offset is zero.

    ## Action Space

    ``Box(-1, 1, (3,), float32)`` per agent: the commanded acceleration in the world frame,
    divided by ``u_max`` (6 m/s² by default). Components outside [-1, 1] are clipped, the
    vector is scaled by ``u_max`` and its norm saturated to ``u_max``
    (``u = sat(clip(a, -1, 1) · u_max)``). NaN/inf, a wrong shape, a non-numeric dtype or an
    unknown agent id raise before any state changes; an action for an agent that has already
    finished is ignored.

    ## Observation Space

    ``Box(low, high, (size,), float32)``, the same size for every N, laid out by
    :class:`uav_env.task.observation.ObservationLayout` (defaults: 4 neighbours, 4 obstacles,
    no lidar; 89 entries). Everything is relative to the agent, in the world frame, and
    normalised: errors and leader/target/path offsets by ``env.obs_scale`` (10 m), velocities by
    v_max, neighbour positions by the communication range ``safety.r_comm``, obstacle points
    by r_u; every entry is clipped into the finite bounds ([-1, 1], masks and lidar [0, 1]).

    | Slice               | Size        | Content                                              |
    |---------------------|-------------|------------------------------------------------------|
    | velocity            | 3           | own velocity                                         |
    | e_p                 | 3           | formation position error p_i − (p_0 + d_i)           |
    | e_v                 | 3           | formation velocity error v_i − v_0                   |
    | leader_rel_pos      | 3           | p_0 − p_i                                            |
    | leader_rel_vel      | 3           | v_0 − v_i                                            |
    | local_target_rel    | 3           | leader's local target − p_i                          |
    | path_point_rel      | 3           | nearest global-path point − p_i                      |
    | neighbours          | k_n · 10    | k_n nearest alive UAVs in comm range: rel. position, |
    |                     |             | rel. velocity, their e_p, mask                       |
    | obstacles           | k_o · 7     | k_o nearest obstacle points within r_u: rel. position|
    |                     |             | obstacle velocity, mask                              |
    | lidar               | n_lidar     | normalised ray ranges (0 = touching, 1 = free)       |

    ``state()`` is the global state (``state_space``, float32): all UAV positions (N·3),
    velocities (N·3), alive flags (N), leader position (3), leader velocity (3) and the
    leader's local target (3); positions are clipped to the map box enlarged by
    ``env.lost_margin``.

    ## Rewards

    Per agent, :func:`uav_env.task.rewards.reward_terms` (weights in
    :class:`~uav_env.config.RewardConfig`): a formation-error penalty, the leader's progress
    along the path, an obstacle-proximity penalty inside r_u, a collision penalty, a control
    penalty on ‖u‖²/u_max² and a goal bonus when the mission ends at the goal. The last
    step's terms are in :attr:`reward_terms`.

    ## Starting State

    The leader starts at the scene's lead position; the followers at their formation slots
    (the scene's own positions when its formation has ``num_uavs`` UAVs and no shape is asked
    for, else ``formation_offsets(num_uavs, shape)`` around the lead position), plus optional
    Gaussian noise ``env.init_noise``; all velocities are zero. ``"random_city"`` draws a city
    from the mission pool with the reset generator. ``reset(options=...)`` takes
    ``{"positions": (N, 3)}`` (explicit initial positions, e.g. the paper's disturbed starts)
    and ``{"city": k}`` (pool city k).

    ## Episode End

    * Termination of one agent: it collides (obstacle clearance < δ_safe, or closer than r_s
      to another UAV) when ``env.terminate_on_collision`` (else it is penalised and flies
      on), or it leaves the map box by more than ``env.lost_margin``.
    * Termination of all agents (success): the leader is within ``planner.eps_goal`` of the
      goal and the mean formation error has stayed below ``metrics.settle_error`` for
      ``metrics.settle_steps`` steps.
    * Truncation: after ``max_cycles`` steps; ``infos[agent]["TimeLimit.truncated"]`` is True.

    Every step's ``infos[agent]`` has ``formation_error`` (m), ``min_obstacle_distance`` (m,
    capped at r_u), ``min_neighbour_distance`` (m, inf when alone) and ``collision``; the
    last step of an episode adds ``"episode"``, the :func:`uav_env.task.metrics.formation_summary`
    of the recorded trajectory.

    ## Arguments

    ```python
    from uav_env import urban_formation_v0
    env = urban_formation_v0.parallel_env(scenario="paper_urban", num_uavs=5,
                                          render_mode="rgb_array")
    ```

    * ``scenario``: a shipped scene name, a scene file path, a :class:`Scene`, or
      ``"random_city"`` (a seeded city per reset, from a pool: the ``mission`` group).
    * ``num_uavs``: number of follower UAVs N ≥ 1 (default 5).
    * ``formation``: ``"v"``, ``"line"``, ``"wedge"`` or ``"diamond"``; ``None`` keeps the
      scene's formation when its N matches, else ``"v"``. ``spacing``: slot spacing, m.
    * ``max_cycles``: steps before truncation (default ``EnvConfig.max_cycles``).
    * ``dt``: control step, s (default ``DynamicsConfig.dt`` = 0.05).
    * ``render_mode``: ``None``, ``"rgb_array"`` (uint8 H×W×3) or ``"human"`` (a window).
    * ``config``: a :class:`~uav_env.config.Config`, a YAML/JSON override file, or a mapping
      of overrides (``{"env": {"init_noise": 0.2}, "mission": {"pool_size": 3}}``): every
      parameter of the env, its mission, its planner and its rendering is in this one tree.
    * ``path``: an explicit (K, 3) global path (fixed scenes only; skips planning).
    * ``planner``: a planner instance used instead of ``mission.planner``.

    Unknown keyword arguments are an error (``TypeError``).

    ## Version History

    * v0: initial version.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012 - PettingZoo convention
        "name": "urban_formation_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 20,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scenario: str | os.PathLike[str] | Scene = "paper_urban",
        num_uavs: int = 5,
        *,
        formation: str | None = None,
        spacing: float = 2.0,
        max_cycles: int | None = None,
        dt: float | None = None,
        render_mode: str | None = None,
        config: Config | str | os.PathLike[str] | Mapping[str, Any] | None = None,
        path: npt.ArrayLike | None = None,
        planner: Planner | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            modes = ", ".join(self.metadata["render_modes"])
            raise ValueError(f"render_mode: {render_mode!r} is not one of None, {modes}")
        if isinstance(num_uavs, bool) or not isinstance(num_uavs, (int, np.integer)):
            raise ValueError(f"num_uavs: expected an integer, got {num_uavs!r}")
        if num_uavs < 1:
            raise ValueError(f"num_uavs: must be ≥ 1, got {num_uavs}")
        if isinstance(config, Config):
            cfg = config
        elif isinstance(config, Mapping):
            cfg = override(Config(), config, where="config: ")
        else:
            cfg = load_config(None if config is None else os.fspath(config))
        if dt is not None:
            cfg = override(cfg, {"dynamics": {"dt": dt}}, where="dt: ")
        if max_cycles is not None:
            if isinstance(max_cycles, bool) or not isinstance(max_cycles, (int, np.integer)):
                raise ValueError(f"max_cycles: expected an integer, got {max_cycles!r}")
            if max_cycles < 1:
                raise ValueError(f"max_cycles: must be ≥ 1, got {max_cycles}")
        self.config = cfg
        self.render_mode = render_mode
        self.max_cycles = int(max_cycles) if max_cycles is not None else cfg.env.max_cycles
        self.num_uavs = int(num_uavs)
        self._shape_arg = formation
        self._spacing = float(spacing)
        if formation is not None:
            formation_offsets(self.num_uavs, formation, self._spacing)  # validates early

        self._source: MissionSource = self._make_source(scenario, path, planner)

        n = self.num_uavs
        self.possible_agents = [f"{AGENT_PREFIX}{i}" for i in range(n)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._all_rows = list(range(n))
        ecfg = cfg.env
        self.layout = ObservationLayout(
            k_neighbours=ecfg.k_neighbours, k_obstacles=ecfg.k_obstacles, n_lidar=ecfg.n_lidar
        )
        low = np.asarray(self.layout.low, dtype=np.float32)
        high = np.asarray(self.layout.high, dtype=np.float32)
        self.observation_spaces = {
            a: spaces.Box(low, high, dtype=np.float32) for a in self.possible_agents
        }
        self.action_spaces = {
            a: spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32) for a in self.possible_agents
        }
        self._lidar_dirs = (
            lidar_directions(ecfg.n_lidar) * ecfg.lidar_range if ecfg.n_lidar > 0 else None
        )
        self._obs_scale = ObservationScale.from_config(cfg)
        self._state_space: spaces.Box | None = None
        self._state_box: tuple[FloatArray, FloatArray] | None = None

        # episode state
        self._rng: np.random.Generator | None = None
        self._mission: Mission | None = None
        self._leader: VirtualLeader | None = None
        self._leaders: dict[str, VirtualLeader] = {}
        self._offsets = np.zeros((n, 3))
        self._p = np.zeros((n, 3))
        self._v = np.zeros((n, 3))
        self._alive = np.zeros(n, dtype=bool)
        self._steps = 0
        self._settled = 0
        self._arc = 0.0
        self._done = True
        self._lost_box = (np.zeros(3), np.zeros(3))
        self._off_diagonal = ~np.eye(n, dtype=bool)
        self._renderer: Renderer | None = None
        self._renderer_key = ""
        self._viewer: HumanViewer | None = None
        self._warned_display = False
        self._traj: dict[str, list[Any]] = {}
        self._last_summary: dict[str, Any] | None = None
        self._terms: dict[str, FloatArray] = {}

    # ---------------------------------------------------------------------------------------
    # construction helpers
    # ---------------------------------------------------------------------------------------

    def _make_source(
        self,
        scenario: str | os.PathLike[str] | Scene,
        path: npt.ArrayLike | None,
        planner: Planner | None,
    ) -> MissionSource:
        if isinstance(scenario, str) and scenario == RANDOM_CITY:
            if path is not None:
                raise ValueError("path: an explicit path needs a fixed scene, not 'random_city'")
            return RandomCitySource(self.config, planner=planner)
        if isinstance(scenario, Scene):
            scene = scenario
        elif isinstance(scenario, (str, os.PathLike)):
            from uav_env.scenario.io import get_scene

            scene = get_scene(scenario)
        else:
            raise ValueError(
                f"scenario: expected a scene name, a file path, a Scene or 'random_city', "
                f"got {type(scenario).__name__}"
            )
        return FixedSceneSource(scene, self.config, path=path, planner=planner)

    def _formation_for(self, scene: Scene) -> tuple[FloatArray, FloatArray]:
        """(initial positions, offsets), each (N, 3), for ``scene`` and ``num_uavs``."""
        f = scene.formation
        if self._shape_arg is None and f.num_uavs == self.num_uavs:
            return (np.asarray(f.positions, dtype=np.float64),
                    np.asarray(f.offsets, dtype=np.float64))  # fmt: skip
        offsets = formation_offsets(self.num_uavs, self._shape_arg or "v", self._spacing)
        return initial_positions(np.asarray(f.positions[0], dtype=np.float64), offsets), offsets

    def _state_bounds(self, scene: Scene) -> tuple[FloatArray, FloatArray]:
        n = self.num_uavs
        m = self.config.env.lost_margin
        lo = np.asarray(scene.bounds_min, dtype=np.float64) - m
        hi = np.asarray(scene.bounds_max, dtype=np.float64) + m
        vmax = self.config.dynamics.v_max * 1.001
        low = np.concatenate([np.tile(lo, n), np.full(3 * n, -vmax), np.zeros(n),
                              lo, np.full(3, -vmax), lo])  # fmt: skip
        high = np.concatenate([np.tile(hi, n), np.full(3 * n, vmax), np.ones(n),
                               hi, np.full(3, vmax), hi])  # fmt: skip
        return low, high

    # ---------------------------------------------------------------------------------------
    # spaces
    # ---------------------------------------------------------------------------------------

    def observation_space(self, agent: str) -> spaces.Box:
        """The agent's observation space (the same object every call)."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        """The agent's action space (the same object every call)."""
        return self.action_spaces[agent]

    @property
    def state_space(self) -> spaces.Box:
        """Box of :meth:`state` (built on first use; its bounds follow the map box).

        For ``"random_city"`` all cities share the generator's map box, so the space is
        fixed for the life of the environment.
        """
        if self._state_space is None:
            scene = self._mission.scene if self._mission is not None else self._peek_scene()
            low, high = self._state_bounds(scene)
            self._state_box = (low, high)
            self._state_space = spaces.Box(
                low.astype(np.float32), high.astype(np.float32), dtype=np.float32
            )
        return self._state_space

    def _peek_scene(self) -> Scene:
        if isinstance(self._source, FixedSceneSource):
            return self._source.scene
        return self._source.sample(np.random.default_rng(0)).scene

    # ---------------------------------------------------------------------------------------
    # API
    # ---------------------------------------------------------------------------------------

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, ObsArray], dict[str, dict[str, Any]]]:
        """Start an episode.

        Args:
            seed: seeds the environment's generator (initial noise, city choice); ``None``
                continues the current generator (seeded from entropy on first use).
            options: ``{"positions": (N, 3) initial follower positions, m}`` (replaces the
                formation slots and ``init_noise``, e.g. for the paper's disturbed starts),
                ``{"city": k}`` (``random_city``: fly pool city ``k`` instead of a random
                one). Other keys are ignored with a warning.

        Returns:
            (observations, infos) for every agent.

        Raises:
            ValueError: a bad option value (nothing is changed then).
        """
        positions, city = self._check_options(options)
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
        rng = self._rng
        if city is not None:
            assert isinstance(self._source, RandomCitySource)
            mission = self._source.pool_mission(city)
        else:
            mission = self._source.sample(rng)
        self._mission = mission
        m = self.config.env.lost_margin
        self._lost_box = (
            np.asarray(mission.scene.bounds_min, dtype=np.float64) - m,
            np.asarray(mission.scene.bounds_max, dtype=np.float64) + m,
        )
        world = mission.world
        world.reset(0.0)
        p0, offsets = self._formation_for(mission.scene)
        self._offsets = offsets
        ecfg = self.config.env
        if positions is not None:
            p0 = positions
        elif ecfg.init_noise > 0:
            p0 = p0 + rng.normal(0.0, ecfg.init_noise, size=p0.shape)
        self._p = np.array(p0, dtype=np.float64)
        self._v = np.zeros_like(self._p)
        self._alive = np.ones(self.num_uavs, dtype=bool)
        leader = self._leaders.get(mission.key)
        if leader is None:
            leader = VirtualLeader(
                GlobalPath(mission.path),
                np.asarray(mission.scene.goal, dtype=np.float64),
                self.config.leader,
                self.config.dynamics,
                self.config.controller.rho_min,
            )
            self._leaders[mission.key] = leader
        leader.reset(np.asarray(mission.scene.formation.positions[0], dtype=np.float64))
        self._leader = leader
        self._arc = leader.arc_position
        self._steps = 0
        self._settled = 0
        self._done = False
        self._last_summary = None
        self._terms = {}
        self.agents = self.possible_agents[:]
        obs, info = self._sense_and_observe()
        self._traj = {k: [] for k in ("t", "p", "v", "e_p", "leader_p", "min_obs", "alive")}
        self._record(world.time, self._alive)
        if self.render_mode == "human":
            self.render()
        return (
            {a: obs[i] for i, a in enumerate(self.agents)},
            {a: info["infos"][i] for i, a in enumerate(self.agents)},
        )

    def _check_options(
        self, options: dict[str, Any] | None
    ) -> tuple[FloatArray | None, int | None]:
        """Validated ``(positions, city)`` of :meth:`reset`'s options."""
        if options is None:
            return None, None
        if not isinstance(options, dict):
            raise ValueError(f"options: expected a dict, got {type(options).__name__}")
        unknown = sorted(str(k) for k in options if k not in ("positions", "city"))
        if unknown:
            warnings.warn(
                f"reset(options): unknown keys {unknown} ignored (known: city, positions)",
                stacklevel=3,
            )
        positions = None
        if options.get("positions") is not None:
            positions = np.array(options["positions"], dtype=np.float64)
            if positions.shape != (self.num_uavs, 3):
                raise ValueError(
                    f"options['positions']: expected shape ({self.num_uavs}, 3), "
                    f"got {positions.shape}"
                )
            if not np.all(np.isfinite(positions)):
                bad = int(np.flatnonzero(~np.isfinite(positions).all(axis=1))[0])
                raise ValueError(f"options['positions'][{bad}]: not finite")
        city = options.get("city")
        if city is not None:
            if not isinstance(self._source, RandomCitySource):
                raise ValueError("options['city']: only for scenario='random_city'")
            size = self._source.config.mission.pool_size
            if isinstance(city, bool) or not isinstance(city, (int, np.integer)):
                raise ValueError(f"options['city']: expected an integer, got {city!r}")
            if not 0 <= city < size:
                raise ValueError(f"options['city']: {city} not in the pool 0..{size - 1}")
            city = int(city)
        return positions, city

    def _validate_actions(self, actions: dict[str, Any]) -> FloatArray:
        """(N, 3) accelerations, m/s², from the action dict (validated, clipped, saturated).

        Nothing is modified here, so a bad action leaves the environment untouched.
        """
        if not isinstance(actions, dict):
            raise ValueError(
                f"actions: expected a dict agent -> action, got {type(actions).__name__}"
            )
        index, alive = self._index, self._alive.tolist()
        rows: list[int] = []
        arrays: list[npt.NDArray[Any]] = []
        for agent, action in actions.items():
            i = index.get(agent)
            if i is None:
                raise KeyError(
                    f"actions: unknown agent {agent!r} (agents: {self.possible_agents[0]}.."
                    f"{self.possible_agents[-1]})"
                )
            if not alive[i]:
                continue  # finished agents' actions are ignored
            arr = action if isinstance(action, np.ndarray) else np.asarray(action)
            if arr.dtype.kind not in "fiu":
                raise ValueError(
                    f"actions[{agent!r}]: expected a real numeric array, got dtype {arr.dtype}"
                )
            if arr.shape != (3,):
                raise ValueError(f"actions[{agent!r}]: expected shape (3,), got {arr.shape}")
            rows.append(i)
            arrays.append(arr)
        if len(rows) != sum(alive):
            given = set(rows)
            missing = [a for a in self.agents if index[a] not in given]
            raise ValueError(f"actions: missing for live agents {missing}")
        if rows:
            stacked = np.array(arrays, dtype=np.float64)
            if not np.isfinite(stacked).all():
                k = int(np.argmin(np.isfinite(stacked).all(axis=1)))
                agent = self.possible_agents[rows[k]]
                raise ValueError(f"actions[{agent!r}]: not finite: {stacked[k].tolist()}")
        if rows == self._all_rows:  # every agent, in order: the stack is the action table
            a = stacked
        else:
            a = np.zeros((self.num_uavs, 3))
            if rows:
                a[rows] = stacked
        u_max = self.config.dynamics.u_max
        return _saturate_unchecked(a.clip(-1.0, 1.0) * u_max, u_max)

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[
        dict[str, ObsArray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        """Advance every UAV, the leader and the dynamic obstacles by one step ``dt``.

        Args:
            actions: {agent: (3,) action in [-1, 1]} for every live agent; actions of
                finished agents are ignored.

        Raises:
            RuntimeError: called before :meth:`reset` or after the episode ended.
            KeyError: an unknown agent id.
            ValueError: a missing action of a live agent, a NaN/inf, wrong-shape or
                non-numeric action (names the agent); nothing has changed then.
        """
        if self._mission is None or self._leader is None:
            raise RuntimeError("step() called before reset()")
        if self._done:
            raise RuntimeError("step() called after the episode ended; call reset()")
        # Validated once here; the pure modules below get checked arrays and run their
        # unchecked variants (same arithmetic, no per-call validation).
        u = self._validate_actions(actions)
        dyn = self.config.dynamics
        alive = self._alive
        live_agents = self.agents
        p_new, v_new = _integrate_unchecked(self._p, self._v, u, dyn)
        every = len(live_agents) == self.num_uavs
        if every:
            self._p, self._v = p_new, v_new
        else:  # finished UAVs stay where they ended, at rest
            self._p = np.where(alive[:, None], p_new, self._p)
            self._v = np.where(alive[:, None], v_new, 0.0)
        world = self._mission.world
        world.step(dyn.dt)
        self._steps += 1

        obs, info = self._sense_and_observe(step_leader=True)
        collided: BoolArray = info["collided"]
        lost: BoolArray = info["lost"]
        leader = self._leader
        arc = leader.arc_position
        progress = arc - self._arc
        self._arc = arc
        e_norm: FloatArray = info["e_norm"]
        mean_err = _mean(e_norm if every else e_norm[alive]) if live_agents else math.inf
        reached = bool(leader.reached_goal(self.config.planner.eps_goal))
        mcfg = self.config.metrics
        self._settled = self._settled + 1 if (reached and mean_err < mcfg.settle_error) else 0
        success = self._settled >= mcfg.settle_steps
        terms = _reward_terms_unchecked(
            e_norm,
            progress,
            info["min_obs"],
            collided,
            u,
            success,
            self.config.reward,
            self.config.safety,
            dyn.u_max,
        )
        reward = _total_unchecked(terms)
        self._terms = terms

        dies = lost | (collided if self.config.env.terminate_on_collision else False)
        dies = dies & alive
        term = dies | success
        trunc = self._steps >= self.max_cycles
        infos: list[dict[str, Any]] = info["infos"]

        # recorded as flying in the step they end in, so metrics see the collision itself
        self._record(world.time, alive)
        self._alive = alive & ~dies
        ended = success or trunc or not self._alive.any()
        if ended:
            self._done = True
            summary = self._summary()
            self._last_summary = summary
        index = self._index
        # per-agent values of the live agents, in their order (rows 0..N-1 while all fly)
        obs_l: list[ObsArray] = list(obs)
        rew_l, term_l = reward.tolist(), term.tolist()
        if not every:
            rows = [index[a] for a in live_agents]
            obs_l = [obs_l[i] for i in rows]
            rew_l, term_l = [rew_l[i] for i in rows], [term_l[i] for i in rows]
            infos = [infos[i] for i in rows]
        obs_d = dict(zip(live_agents, obs_l, strict=True))
        rew_d = dict(zip(live_agents, rew_l, strict=True))
        term_d = dict(zip(live_agents, term_l, strict=True))
        trunc_d = {a: trunc and not t for a, t in zip(live_agents, term_l, strict=True)}
        info_d = dict(zip(live_agents, infos, strict=True))
        if trunc or ended:
            for a in live_agents:
                if trunc_d[a]:
                    info_d[a]["TimeLimit.truncated"] = True
                if ended:
                    info_d[a]["episode"] = self._last_summary
        self.agents = [a for a in live_agents if not (term_d[a] or trunc_d[a])]
        if self.render_mode == "human":
            self.render()
        return obs_d, rew_d, term_d, trunc_d, info_d

    # ---------------------------------------------------------------------------------------
    # sensing
    # ---------------------------------------------------------------------------------------

    def _sense_and_observe(self, *, step_leader: bool = False) -> tuple[ObsArray, dict[str, Any]]:
        """Sense obstacles, (optionally) step the leader, check collisions, encode observations."""
        assert self._mission is not None and self._leader is not None
        mission, leader = self._mission, self._leader
        world: World = mission.world
        scfg = self.config.safety
        ecfg = self.config.env
        n = self.num_uavs
        k = max(ecfg.k_obstacles, 1)
        alive = self._alive
        every = bool(alive.all())
        p, v = self._p, self._v
        points = np.concatenate([p, leader.p[None, :]])
        hits = world.nearby_obstacles(points, scfg.r_u, k)
        dist = hits.distance
        mask = np.isfinite(dist)
        obs_pts = np.where(mask[..., None], hits.point, 0.0)  # finite: 0 where nothing sensed
        obs_vel = hits.velocity  # finite: 0 where nothing sensed
        if step_leader:
            leader._step_unchecked(
                p if every else p[alive], self._offsets if every else self._offsets[alive],
                obs_pts[n], obs_vel[n], mask[n], self.config.dynamics.dt,
            )  # fmt: skip
        lp, lv = leader.p, leader.v
        target = leader.local_target
        e_p = p - (lp + self._offsets)
        e_v = v - lv
        e_norm = np.sqrt(np.einsum("ij,ij->i", e_p, e_p))
        min_obs = np.minimum(dist[:n, 0], scfg.r_u)

        # inter-UAV distances among the UAVs still flying
        diff = p[:, None, :] - p[None, :, :]
        dmat = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
        pair_ok = self._off_diagonal if every else self._off_diagonal & alive & alive[:, None]
        min_nb = np.where(pair_ok, dmat, np.inf).min(axis=1)
        collided = alive & ((min_obs < scfg.delta_safe) | (min_nb < scfg.r_s))
        lo, hi = self._lost_box
        lost = alive & ((p < lo) | (p > hi)).any(axis=1)

        lidar = None
        if self._lidar_dirs is not None:
            nl = len(self._lidar_dirs)
            origins = np.repeat(p, nl, axis=0)
            ends = origins + np.tile(self._lidar_dirs, (n, 1))
            lidar = world.ray_cast(origins, ends).fraction.reshape(n, nl)
        path_point = leader.nearest_point
        obs = _encode_unchecked(
            self.layout,
            p, v, e_p, e_v, lp, lv, target, path_point,
            self.config.safety.r_comm,
            obs_pts[:n, : ecfg.k_obstacles], obs_vel[:n, : ecfg.k_obstacles],
            mask[:n, : ecfg.k_obstacles], alive, lidar, self._obs_scale, self._off_diagonal,
        )  # fmt: skip
        infos = [
            {
                "formation_error": e,
                "min_obstacle_distance": d,
                "min_neighbour_distance": nb,
                "collision": c,
            }
            for e, d, nb, c in zip(
                e_norm.tolist(),
                min_obs.tolist(),
                min_nb.tolist(),
                collided.tolist(),
                strict=True,
            )
        ]
        self._e_p = e_p
        self._min_obs = min_obs
        return obs, {
            "infos": infos, "collided": collided, "lost": lost, "e_norm": e_norm,
            "min_obs": min_obs,
        }  # fmt: skip

    # ---------------------------------------------------------------------------------------
    # recording and metrics
    # ---------------------------------------------------------------------------------------

    def _record(self, t: float, alive: BoolArray) -> None:
        """Append the current step; ``alive`` are the UAVs that flew during it."""
        tr = self._traj
        assert self._leader is not None
        tr["t"].append(t)
        tr["p"].append(self._p)
        tr["v"].append(self._v)
        tr["e_p"].append(self._e_p)
        tr["leader_p"].append(self._leader.p)  # .p is a copy
        tr["min_obs"].append(self._min_obs)
        tr["alive"].append(alive.copy())

    def trajectory(self) -> Trajectory:
        """The current episode so far as a :class:`uav_env.task.metrics.Trajectory` (copies).

        Raises:
            RuntimeError: before the first :meth:`reset`.
        """
        if self._mission is None:
            raise RuntimeError("trajectory() called before reset()")
        tr = self._traj
        return Trajectory(
            t=np.asarray(tr["t"], dtype=np.float64),
            p=np.stack(tr["p"]),
            v=np.stack(tr["v"]),
            e_p=np.stack(tr["e_p"]),
            leader_p=np.stack(tr["leader_p"]),
            min_obs_dist=np.stack(tr["min_obs"]),
            modes=None,
            alive=np.stack(tr["alive"]),
            goal=np.asarray(self._mission.scene.goal, dtype=np.float64),
        )

    def _summary(self) -> dict[str, Any]:
        """The metrics summary, NaN entries replaced by ``None`` (undefined; JSON-friendly,
        and equal to itself, so seeded runs compare equal)."""
        summary = formation_summary(self.trajectory(), **summary_kwargs(self.config))
        return {
            k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in summary.items()
        }

    @property
    def reward_terms(self) -> dict[str, FloatArray]:
        """The last step's reward terms, each (N,) over all followers (empty after reset)."""
        return {k: v.copy() for k, v in self._terms.items()}

    @property
    def episode_summary(self) -> dict[str, Any] | None:
        """The summary of the last finished episode (``None`` while one is running)."""
        return self._last_summary

    @property
    def mission(self) -> Mission:
        """The current mission (scene, world, global path).

        Raises:
            RuntimeError: before the first :meth:`reset`.
        """
        if self._mission is None:
            raise RuntimeError("mission is set by reset()")
        return self._mission

    @property
    def leader(self) -> VirtualLeader:
        """The virtual leader of the current episode.

        Raises:
            RuntimeError: before the first :meth:`reset`.
        """
        if self._leader is None:
            raise RuntimeError("leader is set by reset()")
        return self._leader

    @property
    def offsets(self) -> FloatArray:
        """(N, 3) formation offsets d_i relative to the leader, m (a copy)."""
        return self._offsets.copy()

    @property
    def positions(self) -> FloatArray:
        """(N, 3) follower positions, m (a copy)."""
        return self._p.copy()

    @property
    def velocities(self) -> FloatArray:
        """(N, 3) follower velocities, m/s (a copy)."""
        return self._v.copy()

    @property
    def alive(self) -> BoolArray:
        """(N,) which followers are still flying (a copy)."""
        return self._alive.copy()

    def state(self) -> ObsArray:
        """Global state (see ``state_space``): UAV p, v, alive; leader p, v; local target.

        Raises:
            RuntimeError: before :meth:`reset`.
        """
        if self._leader is None:
            raise RuntimeError("state() called before reset()")
        space = self.state_space
        assert self._state_box is not None
        leader = self._leader
        s = np.concatenate([
            self._p.ravel(), self._v.ravel(), self._alive.astype(np.float64),
            leader.p, leader.v, leader.local_target,
        ]).astype(np.float32)  # fmt: skip
        return np.clip(s, space.low, space.high)

    # ---------------------------------------------------------------------------------------
    # rendering
    # ---------------------------------------------------------------------------------------

    def _frame(self) -> npt.NDArray[np.uint8]:
        assert self._mission is not None and self._leader is not None
        mission = self._mission
        if self._renderer is None or self._renderer_key != mission.key:
            n_static = len(mission.scene.static)
            self._renderer = Renderer(
                mission.scene, mission.path, mission.world.obstacle_aabbs()[:n_static],
                self.config.render,
            )  # fmt: skip
            self._renderer_key = mission.key
        n_static = len(mission.scene.static)
        return self._renderer.frame(
            self._p, self._alive, self._leader.p, self._leader.local_target,
            mission.world.obstacle_aabbs()[n_static:],
        )  # fmt: skip

    def render(self) -> npt.NDArray[np.uint8] | None:
        """Render the current state.

        Returns:
            ``rgb_array``: a (H, W, 3) uint8 image (top view above a side view);
            ``human``: ``None`` (the frame is shown in a window; without a display a
            warning is issued once and nothing is shown); ``None`` render mode: a warning
            and ``None``.

        Raises:
            RuntimeError: before :meth:`reset`.
        """
        if self.render_mode is None:
            warnings.warn(
                "render() called with render_mode=None; pass render_mode='rgb_array' or "
                "'human' to the constructor",
                stacklevel=2,
            )
            return None
        if self._mission is None:
            raise RuntimeError("render() called before reset()")
        if self.render_mode == "rgb_array":
            return self._frame()
        if not display_available():
            if not self._warned_display:
                warnings.warn(
                    "render_mode='human' needs a display (DISPLAY is not set); nothing is "
                    "shown — use render_mode='rgb_array' headless",
                    stacklevel=2,
                )
                self._warned_display = True
            return None
        if self._viewer is None:
            self._viewer = HumanViewer()
        self._viewer.show(self._frame(), float(self.metadata["render_fps"]))
        return None

    def close(self) -> None:
        """Close the window and disconnect every PyBullet client (idempotent)."""
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
        self._source.close()

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_viewer"] = None
        return state


# --------------------------------------------------------------------------------------------
# Factories (re-exported by uav_env.urban_formation_v0, PettingZoo's pistonball_v6 pattern)
# --------------------------------------------------------------------------------------------

raw_env = UAVFormationEnv
"""The raw (unwrapped) environment class; it is natively parallel."""


def parallel_env(**kwargs: Any) -> UAVFormationEnv:
    """The parallel environment; keyword arguments as :class:`UAVFormationEnv`."""
    return UAVFormationEnv(**kwargs)


def env(**kwargs: Any) -> AECEnv[str, ObsArray, ObsArray | None]:
    """The AEC version: ``parallel_to_aec`` (order-enforcing) of :func:`parallel_env`."""
    return parallel_to_aec(UAVFormationEnv(**kwargs))


__all__ = ["AGENT_PREFIX", "UAVFormationEnv", "env", "parallel_env", "raw_env"]
