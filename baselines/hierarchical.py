"""The paper's hierarchical controller as a policy of ``urban_formation_v1`` (docs/model.md §3–§4).

The env's virtual leader flies the global path (the planning and guidance layers); this
policy is the local cooperative layer: every UAV, from its own observation only, computes

* the environmental complexity η_i of the obstacles it senses and, from it, its mode
  (formation / emergency) and the adaptive weights k_u1, k_u2, k_u3
  (:mod:`uav_env.control.switching`);
* the formation consensus force over the §5.2 topology — U1 tracks the virtual leader,
  U2…UN track U1 (their ``anchor`` slot) and their neighbours in communication range
  (:func:`uav_env.control.forces.consensus_force_slots`);
* the inter-UAV barrier over the UAVs it sees (:func:`~uav_env.control.forces.barrier_force_slots`);
* the improved-APF obstacle force over the obstacles it senses
  (:func:`~uav_env.control.forces.obstacle_force`), and in Mode 2 the emergency attraction;

and commands ``u = F_i + drag_ff · γ v_0`` saturated to ``u_max``. The second term is ours
(``controller.drag_ff``; 0 is the paper's law): the air drag the UAV meets at the leader's
velocity, fed forward so that consensus tracking of a moving leader leaves no steady lag
``γ v_0 / k1f`` (measured in docs/results/controller_tuning.md). It reads the observation
through the env's documented layout
(:meth:`~uav_env.task.observation.ObservationLayout.decode`) and nothing else, so it is a fair
opponent for learned policies.

Two ablations of the paper's comparisons are the same class with switches off:
:class:`TraditionalAPF` (Table 7: classic repulsion without goal factor or speed coupling,
one fixed weight per term, no dual mode) and :class:`NoDualMode` (Fig. 25: the cooperative
law alone, improved APF, fixed weights, no mode switching).

If U1 is not in a follower's anchor slot (dead, or out of communication range), that
follower tracks the virtual leader itself (``h_i = a_i0``), as §2.1 allows (every UAV
receives the leader's state) **[ours]**: without it the follower would have no tie to the
formation at all.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from uav_env.config import Config
from uav_env.control.forces import barrier_force_slots, consensus_force_slots, obstacle_force
from uav_env.control.switching import (
    MODE_FORMATION,
    ModeWeights,
    adaptive_weights,
    combine,
    complexity,
    emergency_attraction,
    select_mode,
)
from uav_env.env import UAVFormationEnv
from uav_env.sim.dynamics import saturate_norm
from uav_env.task.observation import ANCHOR, ObservationLayout, ObservationScale

FloatArray = npt.NDArray[np.float64]
ActArray = npt.NDArray[np.float32]

#: what :meth:`HierarchicalController.diagnostics` records, per step and UAV
DIAGNOSTICS = ("mode", "eta", "k_u1", "k_u2", "k_u3")


class HierarchicalController:
    """The improved-APF formation controller with dual-mode switching (paper §3.2–§3.3).

    Args:
        agents: the env's ``possible_agents`` (``agents[ANCHOR]`` is U1).
        layout: the env's observation layout.
        scale: the env's observation scale (to read the observation in SI units).
        config: the run's configuration: the ``controller`` group, ``safety.r_s`` and
            ``r_u``, ``dynamics.u_max`` and ``dynamics.gamma`` (the drag feed-forward).
        dual_mode: switch to Mode 2 by the paper's rule (else always Mode 1).
        adaptive: weigh the terms by η (else ``k_u1 = k_u2 = k_u3 = 1``).
        improved_apf: the goal factor and the speed-adaptive gain of the improved APF (else
            the classic repulsion ``U = ½ k2o (1/ρ − 1/r_u)²``).

    Raises:
        ValueError: the layout has no neighbour or obstacle slots the controller needs, or
            no obstacle ranges (η) while ``dual_mode`` or ``adaptive`` is on.
    """

    name = "hierarchical"
    #: the env configuration this policy needs (the CLI and the harness apply it)
    env_overrides: ClassVar[dict[str, dict[str, Any]]] = {}

    def __init__(
        self,
        agents: list[str],
        layout: ObservationLayout,
        scale: ObservationScale,
        config: Config,
        *,
        dual_mode: bool = True,
        adaptive: bool = True,
        improved_apf: bool = True,
        passage: bool = False,
    ) -> None:
        if not agents:
            raise ValueError("agents: at least one agent is needed")
        if (dual_mode or adaptive) and layout.k_ranges == 0:
            raise ValueError(
                "layout: k_ranges = 0, but the complexity η (dual mode, adaptive weights) "
                "needs the obstacle ranges (env.k_ranges > 0)"
            )
        self.agents = list(agents)
        self.layout = layout
        self.scale = scale
        self.config = config
        cfg = config.controller
        # the traditional APF: no goal factor (n = 0), no speed coupling (k3o = 0)
        self.cfg = cfg if improved_apf else dataclasses.replace(cfg, n=0.0, k3o=0.0)
        self.dual_mode = dual_mode
        self.adaptive = adaptive
        self.improved_apf = improved_apf
        self.passage = passage
        self._index = {a: i for i, a in enumerate(self.agents)}
        self._modes = np.full(len(self.agents), MODE_FORMATION, dtype=np.int64)
        self._history: dict[str, list[FloatArray]] = {k: [] for k in DIAGNOSTICS}

    @classmethod
    def for_env(cls, env: UAVFormationEnv, **switches: bool) -> HierarchicalController:
        """The controller of ``env``: its agents, observation layout, scale and config."""
        return cls(env.possible_agents, env.layout, env.observation_scale, env.config, **switches)

    # ------------------------------------------------------------------------- policy API

    def reset(self, seed: int | None = None) -> None:
        """Forget the previous episode (modes, diagnostics). The controller is deterministic:
        ``seed`` is accepted for the policy protocol and not used."""
        del seed
        self._modes[:] = MODE_FORMATION
        self._history = {k: [] for k in DIAGNOSTICS}

    def __call__(self, observations: Mapping[str, npt.ArrayLike]) -> dict[str, ActArray]:
        """Actions of the agents in ``observations`` (the env's ``Box(-1, 1, (3,))``).

        Raises:
            KeyError: an agent the controller does not know.
            ValueError: an observation of the wrong size.
            RuntimeError: the control law gave a non-finite action (names the agent).
        """
        names = list(observations)
        rows = []
        for a in names:
            if a not in self._index:
                raise KeyError(f"observations: unknown agent {a!r} (agents: {self.agents})")
            rows.append(self._index[a])
        if not names:
            self._record(np.zeros(0, dtype=np.int64), None, None)
            return {}
        obs = np.array([observations[a] for a in names], dtype=np.float64)
        if obs.shape[1:] != (self.layout.size,):
            raise ValueError(
                f"observations: expected shape ({self.layout.size},) per agent (the layout of "
                f"the env this controller was built for), got {obs.shape[1:]}"
            )
        idx = np.asarray(rows, dtype=np.int64)
        u, eta, weights, modes = self.control(obs, idx)
        self._modes[idx] = modes
        self._record(idx, eta, weights)
        bad = ~np.all(np.isfinite(u), axis=1)
        if bad.any():
            agent = names[int(bad.argmax())]
            raise RuntimeError(f"{self.name}: non-finite action for agent {agent!r}")
        u_max = self.config.dynamics.u_max
        act = (saturate_norm(u, u_max, check=False) / u_max).astype(np.float32)
        return dict(zip(names, act, strict=True))

    def diagnostics(self) -> dict[str, FloatArray]:
        """What the controller decided at every call so far, each (T, N) over the env's
        ``possible_agents`` (NaN, and mode 0, for an agent absent from a call): ``mode``
        (1 formation, 2 emergency), ``eta`` (1/m), ``k_u1``, ``k_u2``, ``k_u3``."""
        n = len(self.agents)
        return {k: np.stack(v) if v else np.zeros((0, n)) for k, v in self._history.items()}

    # ------------------------------------------------------------------------- the law

    def control(
        self,
        obs: FloatArray,
        index: npt.NDArray[np.int64],
        previous: npt.NDArray[np.int64] | None = None,
    ) -> tuple[FloatArray, FloatArray, ModeWeights, npt.NDArray[np.int64]]:
        """The control law on (M, size) observations of the agents ``index`` (M,), whose
        modes at the last step were ``previous`` (M,) (default: this controller's own).

        Returns:
            ``(u, eta, weights, modes)``: (M, 3) commanded accelerations, m/s² (the mode's law
            plus the drag feed-forward ``drag_ff · γ v_0``, before saturation); (M,)
            complexity, 1/m; the (M,) weights; (M,) modes.
        """
        cfg, r_u = self.cfg, self.scale.sensing_radius
        d = self.layout.decode(obs, scale=self.scale)
        m = obs.shape[0]
        e_p, e_v = d["e_p"], d["e_v"]

        # complexity, weights and modes
        ranges = d["obstacle_ranges"]
        in_range = ranges < r_u * (1.0 - 1e-6)  # a range of r_u reads "nothing sensed"
        eta = complexity(ranges, in_range, cfg.eps, check=False) if ranges.shape[1] else np.zeros(m)
        if self.adaptive:
            weights = adaptive_weights(eta, cfg, k_u3_form=cfg.k_u3_form, check=False)  # type: ignore[arg-type]
        else:
            ones = np.ones(m)
            weights = ModeWeights(ones, ones, ones)
        e_norm = np.sqrt(np.einsum("ij,ij->i", e_p, e_p))
        if self.dual_mode:
            last = self._modes[index] if previous is None else previous
            modes = select_mode(eta, e_norm, last, cfg, check=False)
        else:
            modes = np.full(m, MODE_FORMATION, dtype=np.int64)

        # the UAVs this one sees: U1 in the anchor slot (followers), then the neighbours
        anchor = d["anchor_mask"] > 0.5
        rel_p = np.concatenate([d["anchor_rel_pos"][:, None], d["neighbour_rel_pos"]], axis=1)
        rel_v = np.concatenate([d["anchor_rel_vel"][:, None], d["neighbour_rel_vel"]], axis=1)
        slot_ep = np.concatenate([d["anchor_e_p"][:, None], d["neighbour_e_p"]], axis=1)
        seen = np.concatenate([anchor[:, None], d["neighbour_mask"] > 0.5], axis=1)

        # consensus (§5.2): U1 tracks the leader; the others U1 and, optionally, neighbours
        is_u1 = index == ANCHOR
        track_leader = is_u1 | ~anchor | cfg.leader_all
        h = np.where(track_leader, cfg.a_i0, 0.0)
        weight = seen.astype(np.float64)
        weight[is_u1] = 0.0  # U1 listens to the virtual leader only
        if not cfg.comm_neighbours:
            weight[:, 1:] = 0.0
        slot_ev = e_v[:, None, :] + rel_v  # e_j^v = e_i^v + (v_j − v_i)
        f_form = consensus_force_slots(e_p, e_v, slot_ep, slot_ev, weight, h, cfg, check=False)

        r_s = self.config.safety.r_s
        f_bar = barrier_force_slots(rel_p, rel_v, seen, cfg, r_s, check=False)
        goal_rel = d["goal_dir"] * d["goal_dist"][:, None]
        sensed = d["obstacle_mask"] > 0.5
        # the passage law where the formation is folded (docs/model.md §4.6)
        folded = d["fold"][:, 0] > 0.0 if self.passage else np.zeros(m, dtype=bool)
        if folded.any():  # the static obstacles' push never holds a UAV off its path point
            moving = np.any(d["obstacle_vel"] != 0.0, axis=2)
            f_static = self._obstacles(d, sensed & ~moving, goal_rel)
            guard = self.config.safety.delta_safe + self.config.passage.guard
            clear = ranges[:, 0] > guard if ranges.shape[1] else np.ones(m, dtype=bool)
            free = folded & clear
            f_static[free] = along_path(f_static[free], d["path_point_rel"][free])
            f_obs = self._obstacles(d, sensed & moving, goal_rel) + f_static
        else:
            f_obs = self._obstacles(d, sensed, goal_rel)
        # Mode 2 pulls toward the leader (the paper), or toward the UAV's own slot p_0 + d_i
        # with the passage fold, whose slots (the column) may lie far behind the leader
        toward = np.where(folded[:, None], -e_p, d["leader_rel_pos"])
        f_att = emergency_attraction(toward, d["path_point_rel"], cfg, check=False)
        u = combine(modes, weights, f_form, f_att, f_bar, f_obs, check=False)
        if cfg.drag_ff > 0.0:  # the drag γ v_0 the UAV meets at the leader's velocity
            v0 = d["velocity"] + d["leader_rel_vel"]
            u = u + cfg.drag_ff * self.config.dynamics.gamma * v0
        return u, eta, weights, modes

    def _obstacles(
        self,
        d: Mapping[str, npt.NDArray[np.floating[Any]]],
        mask: npt.NDArray[np.bool_],
        goal_rel: npt.NDArray[np.floating[Any]],
    ) -> FloatArray:
        """(M, 3) the improved-APF force of the sensed obstacles ``mask`` (M, K)."""
        origin = np.zeros((len(mask), 3))
        rel, vel, r_u = d["obstacle_rel_pos"], d["obstacle_vel"], self.scale.sensing_radius
        force = obstacle_force(
            origin, d["velocity"], rel, vel, mask, goal_rel, self.cfg, r_u, check=False
        )
        return np.asarray(force, dtype=np.float64)

    def _record(
        self, index: npt.NDArray[np.int64], eta: FloatArray | None, weights: ModeWeights | None
    ) -> None:
        n = len(self.agents)
        row = {k: np.full(n, np.nan) for k in DIAGNOSTICS}
        row["mode"] = np.zeros(n)
        if eta is not None and weights is not None:
            row["mode"][index] = self._modes[index]
            row["eta"][index] = eta
            row["k_u1"][index], row["k_u2"][index], row["k_u3"][index] = weights
        for k, v in row.items():
            self._history[k].append(v)


class BatchedController:
    """A controller flying every mission of a :class:`~uav_env.vector.FormationVectorEnv` at
    once: one :meth:`HierarchicalController.control` call on all B·N rows, each mission's
    modes its own. Mission b gets the actions a controller of its own would give it
    (tests/baselines/test_batched_controller.py, to the bit).

    Args:
        controller: the law (its switches, layout, scale and config); its own state unused.
        num_envs: B.

    Example:
        >>> venv = make_vector_env(num_envs=8, num_uavs=5)
        >>> ctrl = BatchedController.for_vector_env(venv)
        >>> obs, infos = venv.reset(seed=0)
        >>> obs, rew, term, trunc, infos = venv.step(ctrl(obs, infos["active"]))
        >>> ctrl.reset(infos["mission_done"])  # the missions that started again
    """

    def __init__(self, controller: HierarchicalController, num_envs: int) -> None:
        self.controller = controller
        self.num_envs = int(num_envs)
        self.num_agents = len(controller.agents)
        #: (B, N) each UAV's mode at the last step
        self.modes = np.full((self.num_envs, self.num_agents), MODE_FORMATION, dtype=np.int64)

    @classmethod
    def for_vector_env(
        cls, venv: Any, policy: type[HierarchicalController] | None = None, **switches: bool
    ) -> BatchedController:
        """The batched ``policy`` (default :class:`HierarchicalController`) of ``venv``."""
        kind = HierarchicalController if policy is None else policy
        law = kind(venv.possible_agents, venv.layout, venv.observation_scale, venv.config,
                   **switches)  # fmt: skip
        return cls(law, venv.num_envs)

    def reset(self, missions: npt.ArrayLike | None = None) -> None:
        """Forget the modes of ``missions`` ((B,) bool mask or indices; default: all)."""
        if missions is None:
            self.modes[:] = MODE_FORMATION
        else:
            self.modes[np.asarray(missions)] = MODE_FORMATION

    def __call__(self, obs: npt.ArrayLike, active: npt.ArrayLike) -> ActArray:
        """(B, N, 3) actions in [-1, 1] for the (B, N, size) observations; rows not
        ``active`` ((B, N) bool: finished UAVs) get 0.

        Raises:
            ValueError: observations or mask of the wrong shape.
            RuntimeError: the law gave a non-finite action (names the mission and UAV).
        """
        ctrl = self.controller
        b, n, size = self.num_envs, self.num_agents, ctrl.layout.size
        o = np.asarray(obs, dtype=np.float64)
        mask = np.asarray(active, dtype=bool)
        if o.shape != (b, n, size):
            raise ValueError(f"obs: expected shape {(b, n, size)}, got {o.shape}")
        if mask.shape != (b, n):
            raise ValueError(f"active: expected shape {(b, n)}, got {mask.shape}")
        act = np.zeros((b, n, 3), dtype=np.float32)
        rows, slots = np.nonzero(mask)
        if not len(rows):
            return act
        u, _, _, modes = ctrl.control(o[rows, slots], slots, self.modes[rows, slots])
        bad = ~np.all(np.isfinite(u), axis=1)
        if bad.any():  # raised before any mode changes
            k, i = int(rows[bad.argmax()]), int(slots[bad.argmax()])
            raise RuntimeError(f"{ctrl.name}: non-finite action for mission {k}, uav_{i}")
        self.modes[rows, slots] = modes
        u_max = ctrl.config.dynamics.u_max
        act[rows, slots] = (saturate_norm(u, u_max, check=False) / u_max).astype(np.float32)
        return act


def along_path(force: FloatArray, toward: npt.NDArray[np.floating[Any]]) -> FloatArray:
    """(M, 3) ``force`` without its component against ``toward`` (M, 3): ``F − min(0, F·t̂) t̂``
    with ``t̂ = toward/‖toward‖`` (``force`` unchanged where ``toward`` is 0)."""
    norm = np.sqrt(np.einsum("ij,ij->i", toward, toward))
    t = toward / np.where(norm > 0.0, norm, 1.0)[:, None]
    against = np.minimum(np.einsum("ij,ij->i", force, t), 0.0)
    return np.asarray(force - against[:, None] * t)


class PassageController(HierarchicalController):
    """The hierarchical controller for passages narrower than the formation (docs/model.md
    §4.6; ours): flown in an env whose formation reference folds into a column
    (``passage.enabled``, the fold β in the observation), for a UAV whose formation is folded
    (β > 0) the Mode 2 attraction pulls toward its own slot instead of the leader, and the
    static obstacles' repulsion loses its component against the direction to its path point
    (the path keeps ``planner.delta_safe`` from them; the component across it, and every
    moving obstacle's push, stay), except within ``safety.delta_safe + passage.guard`` of a
    sensed obstacle. With β = 0 it is the paper's law."""

    name = "hierarchical_passage"
    env_overrides: ClassVar[dict[str, dict[str, Any]]] = {"passage": {"enabled": True}}

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.update(passage=True)
        super().__init__(*args, **kwargs)
        if not (self.config.passage.enabled and self.layout.fold):
            raise ValueError(
                f"{self.name}: needs the env's passage.enabled = true (the column fold, "
                "docs/model.md §4.6); fly it with --set passage.enabled=true"
            )


class TraditionalAPF(HierarchicalController):
    """Paper Table 7's traditional APF: classic repulsion (no goal factor, no speed coupling),
    no dual mode, no adaptive weights; the same consensus and barrier."""

    name = "traditional_apf"

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.update(dual_mode=False, adaptive=False, improved_apf=False)
        super().__init__(*args, **kwargs)


class NoDualMode(HierarchicalController):
    """Paper Fig. 25's cooperative law alone: improved APF, fixed weights, no switching."""

    name = "no_dual_mode"

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.update(dual_mode=False, adaptive=False, improved_apf=True)
        super().__init__(*args, **kwargs)


__all__ = [
    "DIAGNOSTICS",
    "BatchedController",
    "HierarchicalController",
    "NoDualMode",
    "TraditionalAPF",
]
