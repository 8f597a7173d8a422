"""The groups of the configuration tree, each a frozen, validated dataclass, and
:class:`Config`, the tree itself.

Every field records the paper's symbol, unit, equation and admissible range (:func:`param`).
Defaults are the paper's printed values; the gains the paper does not print are ours,
chosen and documented here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from uav_env.config.learning import CurriculumConfig, TaskConfig
from uav_env.config.passage import PassageConfig
from uav_env.config.schema import Validated, param


@dataclass(frozen=True)
class WorldConfig(Validated):
    """Collision world (:class:`uav_env.sim.world.World`) settings."""

    probe_radius: float = param(
        1e-3,
        doc="radius of the tiny sphere used as a point probe; added back to distances",
        unit="m",
        lo=1e-6,
        hi=0.05,
    )
    segment_length_quantum: float = param(
        0.01,
        doc="capsule lengths for segment checks are rounded up to this (conservative)",
        unit="m",
        lo=1e-4,
        hi=0.1,
    )


@dataclass(frozen=True)
class DynamicsConfig(Validated):
    """Damped double integrator of every UAV (docs/model.md §1.1, paper §2.2)."""

    dt: float = param(
        0.05, doc="control step", symbol="Δt", unit="s", eq="eq. 3", lo=0.0, hi=1.0, lo_open=True
    )
    gamma: float = param(
        0.5, doc="air damping coefficient (ours)", symbol="γ", unit="1/s", eq="eq. 3", lo=0.0
    )
    u_max: float = param(
        6.0,
        doc="control-input norm bound",
        symbol="u_max",
        unit="m/s²",
        eq="Table 5",
        lo=0.0,
        lo_open=True,
    )
    v_max: float = param(
        3.5,
        doc="velocity norm bound",
        symbol="v_max",
        unit="m/s",
        eq="Table 5",
        lo=0.0,
        lo_open=True,
    )


@dataclass(frozen=True)
class SafetyConfig(Validated):
    """Safety distances and sensing (docs/model.md §1.2–§1.4)."""

    delta_safe: float = param(
        0.8,
        doc="obstacle safety margin of the flying UAVs; closer is a collision (the global "
        "planner's own margin is planner.delta_safe)",
        symbol="δ_safe",
        unit="m",
        eq="§5.1.1",
        lo=0.0,
    )
    r_s: float = param(
        0.3,
        doc="inter-UAV safety distance; closer is a collision (ours)",
        symbol="r_s",
        unit="m",
        eq="§2.2",
        lo=0.0,
    )
    r_u: float = param(
        5.0,
        doc="obstacle sensing radius",
        symbol="r_u",
        unit="m",
        eq="Table 5",
        lo=0.0,
        lo_open=True,
    )
    r_comm: float = param(
        10.0,
        doc="inter-UAV communication range (ours)",
        symbol="r_c",
        unit="m",
        eq="§2.1",
        lo=0.0,
        lo_open=True,
    )


#: module B: what happens to focus samples outside the map box (PlannerConfig.focus_out_of_box).
FOCUS_OUT_OF_BOX = ("clamp", "resample")
#: module D rules for an inefficient new node (PlannerConfig.prune_rule).
PRUNE_RULES = ("phi", "cost")
#: module C step modes (PlannerConfig.step_mode).
STEP_MODES = ("paper", "fallback", "graze")


@dataclass(frozen=True)
class PlannerConfig(Validated):
    """Common RRT*-family parameters and the DASRRT* modules (docs/model.md §2, paper Table 1)."""

    ordered = (("delta_min", "delta_max"),)

    n_max: int = param(7000, doc="iterations", symbol="N_max", eq="§5.1.1", lo=0)
    delta_max: float = param(
        2.0, doc="base extension step", symbol="δ_max", unit="m", eq="§5.1.1", lo=0.0, lo_open=True
    )
    r_rewire: float = param(
        10.0,
        doc="near-neighbour / rewire radius",
        symbol="r_rewire",
        unit="m",
        eq="§5.1.1",
        lo=0.0,
        lo_open=True,
    )
    eps_goal: float = param(
        3.0, doc="goal tolerance", symbol="ε_goal", unit="m", eq="§5.1.1", lo=0.0, lo_open=True
    )
    delta_safe: float = param(
        0.8,
        doc="obstacle clearance of every planned edge (the flying UAVs' collision margin is "
        "safety.delta_safe)",
        symbol="δ_safe",
        unit="m",
        eq="§5.1.1",
        lo=0.0,
    )
    module_b: bool = param(True, doc="hybrid guided sampling", eq="§3.1.1")
    module_c: bool = param(True, doc="perception-based adaptive step", eq="§3.1.2")
    module_d: bool = param(True, doc="inefficient-node pruning", eq="§3.1.3")
    module_e: bool = param(True, doc="path pruning and iterative smoothing", eq="§3.1.4")
    p_f: float = param(
        0.3, doc="probability of focus-sphere sampling", symbol="P_f", eq="Table 1", lo=0.0, hi=1.0
    )
    p_g: float = param(
        0.3,
        doc="probability that the focus centre is the goal",
        symbol="P_g",
        eq="Table 1",
        lo=0.0,
        hi=1.0,
    )
    rho: float = param(
        1.0, doc="focus radius scale", symbol="ρ", eq="Table 1", lo=0.0, lo_open=True
    )
    lam: float = param(
        1 / 3,
        doc="focus radius shape (1/3 = uniform in the ball)",
        symbol="λ",
        eq="Table 1",
        lo=0.0,
        lo_open=True,
    )
    beta: float = param(
        0.8,
        doc="adaptive-step sensitivity",
        symbol="β",
        unit="1/m",
        eq="Table 1",
        lo=0.0,
        lo_open=True,
    )
    delta_min: float = param(
        0.4,
        doc="adaptive-step lower limit",
        symbol="δ_min",
        unit="m",
        eq="Table 1",
        lo=0.0,
        lo_open=True,
    )
    ds_smooth: float = param(
        0.2,
        doc="smoothing resampling interval",
        symbol="Δs_smooth",
        unit="m",
        eq="Table 1",
        lo=0.0,
        lo_open=True,
    )
    lambda_s: float = param(
        1.0,
        doc="smoothness weight on the second differences divided by h² (h = ds_smooth) (ours)",
        symbol="λ_s",
        eq="§3.1.4",
        lo=0.0,
    )
    lambda_p: float = param(
        0.0016,
        doc="fidelity weight (ours). The smoother's length scale is (λ_s/λ_p)^(1/4) = 5 m, "
        "i.e. corners are rounded to radii of about 5-6 m, which keeps turns at ≤ 10° per "
        "metre of path",
        symbol="λ_p",
        eq="§3.1.4",
        lo=0.0,
        lo_open=True,
    )
    smooth_iters: int = param(
        60, doc="cap on smoothing re-weighting iterations (ours)", eq="§3.1.4", lo=1
    )
    smooth_weight_gain: float = param(
        2.0,
        doc="factor raising w of colliding points (ours). A gentle factor finds nearly the "
        "smallest weights that clear the obstacles, so the path is pinned to the pruned "
        "polyline only where it must be (how it was chosen: docs/results/dasrrt_notes.md)",
        eq="§3.1.4",
        lo=1.0,
        lo_open=True,
    )
    smooth_spread: int = param(
        2,
        doc="neighbours on each side of a colliding point whose weight w is raised too (ours)",
        eq="§3.1.4",
        lo=0,
    )
    # --- choices the paper leaves open (ours; reconstructions, see uav_env.planning.dasrrt)
    goal_connect_radius: float = param(
        10.0,
        doc="a new node this close to the goal with a free straight segment to it that would "
        "lower the best cost gets a goal extension (chain of nodes ending within ε_goal); "
        "0 = the paper's ε_goal rule alone; default = the paper's r_rewire. Whole RRT* family",
        symbol="r_goal",
        unit="m",
        eq="§3.1 (goal connection, reconstruction)",
        lo=0.0,
    )
    goal_bias: float = param(
        0.05,
        doc="probability that a sample is the goal itself, before the first solution only "
        "(the classic RRT goal bias; Informed RRT* (P_g) and RRT*-APF, which have their own "
        "goal-directed sampling, do not use it)",
        symbol="p_goal",
        eq="§3.1 (sampling, reconstruction)",
        lo=0.0,
        hi=1.0,
    )
    focus_out_of_box: str = param(
        "resample",
        doc="module B focus samples outside the map box: 'resample' (rejection into "
        "ball ∩ box) or 'clamp' (the paper's coordinate clamp)",
        eq="§3.1.1 (reconstruction)",
        choices=FOCUS_OUT_OF_BOX,
    )
    step_mode: str = param(
        "graze",
        doc="module C: 'paper' = every extension uses the adaptive step; 'fallback' = the "
        "full step δ_max first and, only if its edge collides, the adaptive step; 'graze' = "
        "as 'fallback', but no retry when the full step ends within δ_safe of an obstacle "
        "(a shorter step would only stop in front of it)",
        eq="§3.1.2 (reconstruction)",
        choices=STEP_MODES,
    )
    prune_edges: bool = param(
        True,
        doc="module D: once a path of cost c_best exists, choose-parent and rewire skip the "
        "edge checks whose cost-to-come plus the straight distance on to the goal reaches "
        "c_best (no path through them can be shorter); false = only the paper's node rule",
        eq="§3.1.3 (reconstruction)",
    )
    prune_rule: str = param(
        "phi",
        doc="module D: which new nodes are discarded once a path of cost c_best exists: "
        "'phi' = Φ(q) = ‖q − q_start‖ + ‖q − q_goal‖ > c_best (the paper's eq. 14); 'cost' = "
        "also those whose cost-to-come through the chosen parent plus ‖q − q_goal‖ exceeds "
        "c_best (branch and bound, ours)",
        eq="§3.1.3 (reconstruction)",
        choices=PRUNE_RULES,
    )
    clearance_beyond_margin: bool = param(
        False,
        doc="module C: d_obs is the clearance minus the safety margin δ_safe (the free room "
        "the node really has) instead of the raw distance to the closest obstacle",
        eq="§3.1.2 (reconstruction)",
    )


@dataclass(frozen=True)
class InformedParams(Validated):
    """Informed RRT* parameters (paper Table 1)."""

    p_g: float = param(
        0.3,
        doc="goal-bias probability before the first solution",
        symbol="P_g",
        eq="Table 1",
        lo=0.0,
        hi=1.0,
    )
    gamma_irrt: float = param(
        1.1,
        doc="factor on the RRT* lower-bound radius constant γ*",
        symbol="γ_IRRT",
        eq="Table 1",
        lo=0.0,
        lo_open=True,
    )


@dataclass(frozen=True)
class APFParams(Validated):
    """RRT*-APF parameters (paper Table 1)."""

    k_apf: float = param(1.5, doc="repulsive gain", symbol="k_APF", eq="Table 1", lo=0.0)
    r_u: float = param(
        8.0,
        doc="obstacle influence radius",
        symbol="r_u",
        unit="m",
        eq="Table 1",
        lo=0.0,
        lo_open=True,
    )
    alpha_apf: float = param(
        0.3, doc="sample correction step (fraction of r_u)", symbol="α_APF", eq="Table 1", lo=0.0
    )


@dataclass(frozen=True)
class PRIMEParams(Validated):
    """RRT*-PRIME parameters (paper Table 1; their roles are our reconstruction)."""

    w1: float = param(
        0.5,
        doc="candidate score weight: progress toward the goal",
        symbol="w1",
        eq="Table 1",
        lo=0.0,
    )
    w2: float = param(
        0.2, doc="candidate score weight: direction consistency", symbol="w2", eq="Table 1", lo=0.0
    )
    w3: float = param(
        0.3, doc="candidate score weight: obstacle clearance", symbol="w3", eq="Table 1", lo=0.0
    )
    p_tar: float = param(
        0.6,
        doc="probability of a heuristic (goal-cone) extension in open space",
        symbol="P_tar",
        eq="Table 1",
        lo=0.0,
        hi=1.0,
    )
    k_cand: int = param(
        10, doc="candidate directions per heuristic extension", symbol="K_cand", eq="Table 1", lo=1
    )
    theta_bias: float = param(
        math.pi / 3,
        doc="half-angle of the goal cone",
        symbol="θ_bias",
        unit="rad",
        eq="Table 1",
        lo=0.0,
        hi=math.pi,
    )
    w4: float = param(2.0, doc="path score weight: length", symbol="w4", eq="Table 1", lo=0.0)
    w5: float = param(
        3.0, doc="path score weight: obstacle safety", symbol="w5", eq="Table 1", lo=0.0
    )
    w6: float = param(1.0, doc="path score weight: smoothness", symbol="w6", eq="Table 1", lo=0.0)
    c_th: float = param(
        20.0,
        doc="cost-growth threshold above the straight line for heuristic extension",
        symbol="C_th",
        unit="m",
        eq="Table 1",
        lo=0.0,
    )
    e_th: int = param(
        60,
        doc="consecutive failed extensions that trigger the emergency mode",
        symbol="E_th",
        eq="Table 1",
        lo=1,
    )
    gamma1: float = param(
        0.6, doc="density weight of obstacle proximity", symbol="γ1", eq="Table 1", lo=0.0
    )
    gamma2: float = param(
        0.4, doc="density weight of the recent failure rate", symbol="γ2", eq="Table 1", lo=0.0
    )
    kappa: float = param(
        5.0,
        doc="length scale of the obstacle-density estimate",
        symbol="κ",
        unit="m",
        eq="Table 1",
        lo=0.0,
        lo_open=True,
    )


@dataclass(frozen=True)
class BITStarConfig(Validated):
    """BIT* parameters (paper Table 1) and our implementation limits."""

    ordered = (("r_min", "r_max"),)

    n_samples: int = param(
        7000,
        doc="total samples; a smaller iteration cap of the budget wins",
        symbol="N_s",
        eq="Table 1",
        lo=0,
    )
    batch_size: int = param(150, doc="samples per batch", symbol="N_b", eq="Table 1", lo=1)
    eta: float = param(1.3, doc="connection-radius factor", symbol="η_BIT", eq="Table 1", lo=1.0)
    r_min: float = param(
        2.0,
        doc="smallest connection radius",
        symbol="r_min",
        unit="m",
        eq="Table 1",
        lo=0.0,
        lo_open=True,
    )
    r_max: float = param(
        20.0,
        doc="largest connection radius",
        symbol="r_max",
        unit="m",
        eq="Table 1",
        lo=0.0,
        lo_open=True,
    )
    oversample: float = param(
        2.0, doc="candidates drawn per wanted sample in one rejection round (ours)", lo=1.0
    )
    check_batch: int = param(
        8,
        doc="edges checked per segments_free call: the popped edge plus promising ones from "
        "the top of the queue (ours; 1 = strictly lazy)",
        lo=1,
    )
    max_rejection_rounds: int = param(
        50, doc="rejection rounds per batch before the batch is accepted short (ours)", lo=1
    )


@dataclass(frozen=True)
class OMPLConfig(Validated):
    """OMPL adapter settings, shared by the ``ompl_*`` planners (ours; OMPL's own defaults
    otherwise)."""

    resolution_m: float = param(
        0.2, doc="distance between discrete motion-validity checks", unit="m", lo=0.0, lo_open=True
    )
    batch_size: int = param(150, doc="BIT* samples per batch", symbol="N_b", eq="Table 1", lo=1)
    eta: float = param(1.3, doc="BIT* rewire factor", symbol="η_BIT", eq="Table 1", lo=1.0)
    simplify: bool = param(False, doc="run OMPL's path simplifier (shortcut + B-spline)")
    connect_goal: bool = param(
        True, doc="append the exact goal when the last segment to it is collision-free"
    )
    snapshots: bool = param(True, doc="record the tree at 1/3 and 2/3 of the iterations")
    k_nearest: bool = param(
        True,
        doc="RRT*: k-nearest neighbourhoods (OMPL's default; "
        "an r-disc is capped by the range δ_max)",
    )
    fallback_seconds: float = param(
        10.0,
        doc="time budget for planners without an iteration "
        "counter when the budget gives no seconds",
        unit="s",
        lo=0.0,
        lo_open=True,
    )


@dataclass(frozen=True)
class PlannerOptions:
    """The comparison planners' own parameters (paper Table 1), one group per planner.

    The RRT*-family parameters they share with DASRRT* are the ``planner`` group. The four
    ``ompl_*`` planners share the ``ompl`` group.
    """

    informed_rrt_star: InformedParams = field(default_factory=InformedParams)
    rrt_star_apf: APFParams = field(default_factory=APFParams)
    rrt_star_prime: PRIMEParams = field(default_factory=PRIMEParams)
    bit_star: BITStarConfig = field(default_factory=BITStarConfig)
    ompl: OMPLConfig = field(default_factory=OMPLConfig)


@dataclass(frozen=True)
class LeaderConfig(Validated):
    """Virtual leader and local-target selection (docs/model.md §4.1–§4.2, paper §3.3)."""

    ordered = (("ds_min", "ds_max"),)

    gamma1: float = param(
        2.0,
        doc="velocity damping; with k_att and Δs_max it sets the cruise speed k_att Δs_max/γ1 "
        "(1.6 m/s) (ours, tuned)",
        symbol="γ1",
        unit="1/s",
        eq="§3.3.1",
        lo=0.0,
    )
    k_att: float = param(
        0.8, doc="attraction to the local target", symbol="k_att", unit="1/s²", eq="§3.3.1", lo=0.0
    )
    k_rep: float = param(
        100.0,
        doc="obstacle repulsion gain on the leader; it stops the leader about 2.7 m from a moving "
        "obstacle's surface, so the formation waits for it (ours, tuned)",
        symbol="k_rep",
        eq="§3.3.1",
        lo=0.0,
    )
    repel_static: bool = param(
        False,
        doc="the leader's repulsion F_rep acts on static obstacles too; by default only moving "
        "ones repel it (it waits for them), since the global path already keeps δ_safe from "
        "every static one and repelling the leader from them makes it fight its own path: with "
        "it on, the leader stops in front of paper_urban's window wall (reconstruction)",
        eq="§3.3.1 (reconstruction)",
    )
    k_form0: float = param(
        0.5,
        doc="baseline formation-centre regression gain; the leader stops when the followers' mean "
        "error reaches k_att Δs/k_form (about 6.4 m) (ours, tuned)",
        symbol="k_form0",
        unit="1/s²",
        eq="§3.3.1",
        lo=0.0,
    )
    gamma2: float = param(
        5.0, doc="attenuation of k_form near the goal", symbol="γ2", unit="m", eq="§3.3.1", lo=0.0
    )
    delta_goal: float = param(
        2.0,
        doc="distance to the goal below which k_form = 0",
        symbol="δ_goal",
        unit="m",
        eq="§3.3.1",
        lo=0.0,
    )
    ds_min: float = param(
        1.0,
        doc="shortest look-ahead step",
        symbol="Δs_min",
        unit="m",
        eq="§3.3.2",
        lo=0.0,
        lo_open=True,
    )
    ds_max: float = param(
        4.0,
        doc="longest look-ahead step",
        symbol="Δs_max",
        unit="m",
        eq="§3.3.2",
        lo=0.0,
        lo_open=True,
    )
    alpha: float = param(
        20.0, doc="steepness of the curvature sigmoid", symbol="α", unit="m", eq="§3.3.2", lo=0.0
    )
    kappa_th: float = param(
        0.2,
        doc="curvature threshold of the sigmoid",
        symbol="κ_th",
        unit="1/m",
        eq="§3.3.2",
        lo=0.0,
    )
    r_rep: float = param(
        5.0,
        doc="influence radius of the leader's obstacle repulsion F_rep",
        symbol="r_u",
        unit="m",
        eq="§3.3.1",
        lo=0.0,
        lo_open=True,
    )
    k3_rep: float = param(
        1.0,
        doc="obstacle-speed gain factor of the leader's repulsion (k3o of its APF)",
        symbol="k3o",
        eq="§3.2.2",
        lo=0.0,
    )
    n_rep: float = param(
        0.0,
        doc="goal-distance exponent of the leader's repulsion (n of its APF; 0: none)",
        symbol="n",
        eq="§3.2.2",
        lo=0.0,
    )
    search_window: float = param(
        10.0,
        doc="the nearest path point is searched within ± this arc length of the previous one, "
        "so the target cannot jump across a thin wall to a later part of the path",
        unit="m",
        eq="§3.3.2",
        lo=0.0,
        lo_open=True,
    )


@dataclass(frozen=True)
class ControllerConfig(Validated):
    """Improved-APF formation controller and dual-mode switching (docs/model.md §3, §4.3–§4.5)."""

    ordered = (("k1min", "k1max"),)

    k1c: float = param(0.1, doc="inter-UAV barrier gain", symbol="k1c", eq="§3.2.1", lo=0.0)
    k2c: float = param(
        0.5, doc="inter-UAV relative-velocity damping", symbol="k2c", eq="§3.2.1", lo=0.0
    )
    r_interact: float = param(
        3.0,
        doc="range of the inter-UAV barrier (ours)",
        unit="m",
        eq="§3.2.1",
        lo=0.0,
        lo_open=True,
    )
    barrier_cap: float = param(
        20.0, doc="cap on the barrier force norm", unit="m/s²", eq="§3.2.1", lo=0.0, lo_open=True
    )
    k2o: float = param(
        5.0,
        doc="base obstacle repulsion gain (ours, tuned with n)",
        symbol="k2o",
        eq="§3.2.2",
        lo=0.0,
    )
    k3o: float = param(1.0, doc="obstacle-speed gain factor", symbol="k3o", eq="§3.2.2", lo=0.0)
    k4o: float = param(
        0.2, doc="damping in the obstacle term (ours, tuned)", symbol="k4o", eq="§3.2.2", lo=0.0
    )
    n: float = param(
        0.15,
        doc="goal-distance exponent of U_o; ρ_g^n is 2.1 at 150 m from the goal, 1.4 at 10 m "
        "(ours, tuned with k2o)",
        symbol="n",
        eq="§3.2.2",
        lo=0.0,
    )
    k1f: float = param(
        1.5, doc="formation position gain (ours, tuned)", symbol="k1f", eq="§3.2.3", lo=0.0
    )
    k2f: float = param(
        2.0, doc="formation velocity gain (ours, tuned)", symbol="k2f", eq="§3.2.3", lo=0.0
    )
    a_i0: float = param(
        1.0,
        doc="weight h_i of the virtual leader for the UAVs that track it: U1 in the "
        "experiments' topology (§5.2), every UAV with leader_all",
        symbol="a_i0",
        eq="§2.1, §5.2",
        lo=0.0,
    )
    leader_all: bool = param(
        False,
        doc="every UAV tracks the virtual leader (H = a_i0 I, §2.1) instead of U1 alone "
        "(H = diag(a_i0, 0, …, 0), the topology of the paper's experiments, §5.2)",
        eq="§2.1, §5.2",
    )
    comm_neighbours: bool = param(
        True,
        doc="U2…UN also track their neighbours within the communication range, besides U1",
        eq="§5.2",
    )
    k_u3_form: str = param(
        "exp",
        doc="form of the obstacle weight k_u3: 'exp' = k3_0 exp((η/η1 − 1)/σ) or "
        "'power' = k3_0 (η/η1)^(1/σ) (both fit the garbled print; docs/model.md §4.4)",
        eq="§3.3.3 (reconstruction)",
        choices=("exp", "power"),
    )
    drag_ff: float = param(
        1.0,
        doc="fraction of the air drag at the leader's velocity, γ v_0 (dynamics.gamma; v_0 "
        "from the observation), added to the command in both modes, so that tracking a moving "
        "leader leaves no steady lag γ v_0 / k1f; 0 = the paper's law (ours, tuned)",
        eq="§3.2.3, eq. 1",
        lo=0.0,
        hi=1.0,
    )
    eta1: float = param(
        0.47,
        doc="complexity threshold for Mode 1 (ours, tuned)",
        symbol="η1",
        unit="1/m",
        eq="§3.3.3",
        lo=0.0,
        lo_open=True,
    )
    eta_hyst: float = param(
        0.0,
        doc="hysteresis band on η, a fraction of η1; 0 is the paper's rule, which its runs use "
        "and the reproductions keep (ours: 0.1 cuts the swarm's mode switches about fourfold, "
        "docs/results/controller_tuning.md)",
        eq="§3.3.3",
        lo=0.0,
        hi=1.0,
    )
    delta_f: float = param(
        6.5,
        doc="formation-error threshold for Mode 1; above the largest slot distance ‖d_i‖ of the "
        "5-UAV V (5.7 m), since Mode 2 pulls a UAV to the leader itself (ours, tuned)",
        symbol="δ_f",
        unit="m",
        eq="§3.3.3",
        lo=0.0,
        lo_open=True,
    )
    eps: float = param(
        0.1, doc="regulariser of η", symbol="ε", unit="m", eq="§3.3.3", lo=0.0, lo_open=True
    )
    k1max: float = param(1.0, doc="largest formation weight", symbol="k1max", eq="§3.3.3", lo=0.0)
    k1min: float = param(
        0.4, doc="smallest formation weight (ours, tuned)", symbol="k1min", eq="§3.3.3", lo=0.0
    )
    k2_0: float = param(1.0, doc="base inter-UAV weight", symbol="k2_0", eq="§3.3.3", lo=0.0)
    k3_0: float = param(
        2.0, doc="base obstacle weight (ours, tuned)", symbol="k3_0", eq="§3.3.3", lo=0.0
    )
    sigma: float = param(
        0.3, doc="sharpness of k_u3", symbol="σ", eq="§3.3.3", lo=0.0, lo_open=True
    )
    k_att1: float = param(
        0.9,
        doc="Mode 2 attraction to the leader (ours, tuned)",
        symbol="k_att1",
        eq="§3.3.3",
        lo=0.0,
    )
    k_att2: float = param(
        4.5,
        doc="Mode 2 attraction to the nearest path point; 5 k_att1, so that a UAV behind a wall is "
        "funnelled along the path through a window rather than pulled at the leader beyond it "
        "(ours, tuned)",
        symbol="k_att2",
        eq="§3.3.3",
        lo=0.0,
    )
    rho_min: float = param(
        0.05,
        doc="obstacle distances below this are clamped to it so −∇U_o stays finite (every APF: "
        "the followers' and the virtual leader's)",
        symbol="ρ_min",
        unit="m",
        eq="§3.2.2",
        lo=0.0,
        lo_open=True,
    )


@dataclass(frozen=True)
class RewardConfig(Validated):
    """Weights of the per-agent reward terms (:mod:`uav_env.task.rewards`)."""

    w_formation: float = param(0.1, doc="penalty per metre of formation error", lo=0.0)
    w_progress: float = param(1.0, doc="reward per metre of leader progress along the path", lo=0.0)
    w_proximity: float = param(0.5, doc="penalty for obstacle proximity inside r_u", lo=0.0)
    w_collision: float = param(10.0, doc="penalty on collision", lo=0.0)
    w_control: float = param(0.01, doc="penalty on ‖u‖² / u_max²", lo=0.0)
    w_goal: float = param(10.0, doc="bonus when the mission ends at the goal", lo=0.0)


@dataclass(frozen=True)
class EnvConfig(Validated):
    """Episode and observation settings of ``urban_formation_v1``.

    The goal tolerance is ``planner.eps_goal`` (one ε_goal for the plan and the flight, and
    the rule that ends an arrived mission, docs/model.md §6.1); the trap rule is the
    ``metrics`` group's.
    """

    max_cycles: int = param(
        6000,
        doc="steps before truncation: 300 s at the default Δt, room for the paper's 158 s mission "
        "with the waits for slower moving obstacles (ours)",
        lo=1,
    )
    k_neighbours: int = param(4, doc="neighbours in each observation", lo=0)
    k_obstacles: int = param(4, doc="obstacle points in each observation", lo=0)
    k_ranges: int = param(
        16,
        doc="obstacle distances in each observation: the k nearest obstacles within r_u, "
        "from which a policy computes the paper's environmental complexity η",
        eq="§3.3.3",
        lo=0,
    )
    n_lidar: int = param(0, doc="lidar rays per UAV (0 disables)", lo=0)
    lidar_range: float = param(10.0, doc="length of each lidar ray", unit="m", lo=0.0, lo_open=True)
    obs_scale: float = param(
        10.0,
        doc="length that normalises formation errors and relative positions to the leader, "
        "the local target and the path in observations",
        unit="m",
        lo=0.0,
        lo_open=True,
    )
    path_window: float = param(
        20.0,
        doc="each UAV's path point (path_point_rel, the p_nearest of the Mode 2 attraction) "
        "is the path point nearest to it on the stretch from this far behind the leader's "
        "nearest point to its local target: the 'nearest reachable path point' of the part "
        "of the path the formation is flying (reconstruction)",
        unit="m",
        eq="§3.3.3",
        lo=0.0,
    )
    goal_scale: float = param(
        250.0,
        doc="length that normalises the goal distance in observations (farther reads 1)",
        unit="m",
        lo=0.0,
        lo_open=True,
    )
    sensing: str = param(
        "bullet",
        doc="how the UAVs and the leader find the obstacles near them: 'bullet' = PyBullet's "
        "closest points, mission by mission; 'analytic' = boxes and cylinders by their exact "
        "distance, all missions of a batch at once, meshes by PyBullet (ours; faster for "
        "batches, sensed points differ from 'bullet' by < 2 mm; docs/model.md §7.8)",
        choices=("bullet", "analytic"),
    )
    terminate_on_collision: bool = param(True, doc="a colliding UAV leaves the episode")
    end_trapped: bool = param(
        True,
        doc="a mission found trapped (metrics.trap_window without metrics.trap_progress, "
        "docs/model.md §6.1) ends there, truncated, instead of flying on to max_cycles (ours)",
    )
    init_noise: float = param(
        0.0, doc="std of Gaussian noise added to the initial positions", unit="m", lo=0.0
    )
    lost_margin: float = param(
        20.0,
        doc="a UAV farther than this outside the map box is lost (terminated)",
        unit="m",
        lo=0.0,
        lo_open=True,
    )


@dataclass(frozen=True)
class MetricsConfig(Validated):
    """Thresholds of the formation metrics (paper Tables 7–8) and of the env's trap rule."""

    settle_error: float = param(
        1.0,
        doc="mean formation error counted as settled (the recovery time)",
        unit="m",
        eq="Table 8",
        lo=0.0,
        lo_open=True,
    )
    settle_steps: int = param(
        20, doc="consecutive steps the mean error must stay below settle_error", lo=1
    )
    trap_window: float = param(
        20.0,
        doc="window without progress that counts as trapped: the leader moved less than "
        "trap_progress and the UAVs' mean distance to their goal slots fell by less (the env "
        "ends the mission there when env.end_trapped; docs/model.md §6.1)",
        unit="s",
        eq="Table 7",
        lo=0.0,
        lo_open=True,
    )
    trap_progress: float = param(
        1.0,
        doc="least progress within trap_window: of the leader's position, and of the UAVs' "
        "mean distance to their goal slots",
        unit="m",
        eq="Table 7",
        lo=0.0,
    )
    oscillation_window: float = param(
        1.0,
        doc="window of the moving average that max_oscillation measures the error about: "
        "slower excursions than this are not oscillation",
        unit="s",
        eq="Table 7",
        lo=0.0,
        lo_open=True,
    )


@dataclass(frozen=True)
class MissionConfig(Validated):
    """How the environment obtains its global path (paper §3.1) and, for random cities, scenes.

    The planner's parameters, iteration budget ``n_max`` included, are the ``planner`` group
    (and ``planner_options`` for the comparison planners); these fields say which planner
    runs, with which seed and wall-time cap, and where results are cached.
    """

    planner: str = param("dasrrt_star", doc="registered planner name (uav_env.planning)")
    plan_seconds: float = param(
        0.0, doc="wall-time budget of one plan; 0 = no cap", unit="s", lo=0.0
    )
    plan_seed: int = param(
        0, doc="seed of the planner's generator; -1 draws one from the reset generator", lo=-1
    )
    plan_attempts: int = param(
        3, doc="plans tried (seeds plan_seed, plan_seed+1, ...) before a scene is given up", lo=1
    )
    cache_dir: str = param(
        "auto",
        doc="directory of the on-disk path cache, shared by every process (a hit is re-checked "
        "against the world); auto = $UAV_FORMATION_CACHE/paths, else "
        "$XDG_CACHE_HOME/uav-formation/paths, else ~/.cache/uav-formation/paths; empty keeps "
        "paths in memory only, per process",
    )
    pool_size: int = param(
        8, doc="random_city: cities in the pool; 0 generates a new city every reset", lo=0
    )
    pool_seed: int = param(0, doc="random_city: generator seed of the first pooled city", lo=0)


@dataclass(frozen=True)
class RenderConfig(Validated):
    """Size and content of the env's rendered image."""

    width: int = param(720, doc="image width", unit="px", lo=64, hi=4096)
    side_view: bool = param(True, doc="add an x–z side view under the top view")
    uav_radius: float = param(
        0.8, doc="drawn radius of a UAV marker", unit="m", lo=0.0, lo_open=True
    )
    min_marker_px: int = param(3, doc="smallest marker radius", unit="px", lo=1)
    path_px: int = param(1, doc="half-width of the drawn global path", unit="px", lo=0)


@dataclass(frozen=True)
class Config:
    """Every parameter group; the unit of overrides and of saved run configurations."""

    world: WorldConfig = field(default_factory=WorldConfig)
    dynamics: DynamicsConfig = field(default_factory=DynamicsConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    planner_options: PlannerOptions = field(default_factory=PlannerOptions)
    leader: LeaderConfig = field(default_factory=LeaderConfig)
    passage: PassageConfig = field(default_factory=PassageConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    mission: MissionConfig = field(default_factory=MissionConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    render: RenderConfig = field(default_factory=RenderConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)


__all__ = [
    "FOCUS_OUT_OF_BOX",
    "PRUNE_RULES",
    "STEP_MODES",
    "APFParams",
    "BITStarConfig",
    "Config",
    "ControllerConfig",
    "DynamicsConfig",
    "EnvConfig",
    "InformedParams",
    "LeaderConfig",
    "MetricsConfig",
    "MissionConfig",
    "OMPLConfig",
    "PRIMEParams",
    "PlannerConfig",
    "PlannerOptions",
    "RenderConfig",
    "RewardConfig",
    "SafetyConfig",
    "WorldConfig",
]
