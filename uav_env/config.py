"""Typed, frozen configuration of every parameter group, with YAML/JSON overrides.

Each field is declared with :func:`param`, which records the paper's symbol, the unit, the
equation or table it comes from and the admissible range. Defaults are the paper's printed
values (``../shared/SPEC.md``); the gains the paper does not print are ours, chosen and
documented here.

Overrides come from a YAML or JSON mapping whose top-level keys are the group names of
:class:`Config` (``world``, ``planner``, ...)::

    planner:
      n_max: 3000
      module_d: false
    dynamics:
      dt: 0.02

An unknown key, a wrong type or an out-of-range value raises ``ValueError`` naming the key and
the file. Use :func:`load_config` to read a file and :func:`save_config` to write the resolved
configuration next to a run's results.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")


def param(
    default: Any,
    *,
    doc: str,
    symbol: str = "",
    unit: str = "",
    eq: str = "",
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """Declare a configuration field with its documentation and admissible range.

    Args:
        default: default value (the paper's where printed).
        doc: what the parameter does.
        symbol: the paper's symbol, e.g. ``"δ_max"``.
        unit: SI unit, ``""`` for dimensionless.
        eq: the equation / table / section it belongs to.
        lo: lower bound (inclusive unless ``lo_open``).
        hi: upper bound (inclusive).
        lo_open: whether ``lo`` itself is excluded.
        choices: the admissible values of a string field.
    """
    meta: dict[str, Any] = {"doc": doc, "symbol": symbol, "unit": unit, "eq": eq}
    meta.update(lo=lo, hi=hi, lo_open=lo_open, choices=choices)
    if isinstance(default, (list, dict)):
        raise TypeError("mutable defaults are not allowed; use a tuple")
    if choices is not None and not isinstance(default, str):
        raise TypeError("choices apply to string fields only")
    return field(default=default, metadata=meta)


class Validated:
    """Mixin for frozen config dataclasses: every field is checked on construction.

    A value of the wrong type, a non-finite number or one outside the field's declared range
    raises ``ValueError`` naming ``ClassName.field``; ints given for float fields become
    floats. Subclasses with constraints between fields extend :meth:`__post_init__`.
    """

    def __post_init__(self) -> None:
        check_fields(self, where=f"{type(self).__name__}.")


# --------------------------------------------------------------------------------------------
# Groups
# --------------------------------------------------------------------------------------------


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
    """Damped double integrator of every UAV (SPEC §1, paper eq. 3)."""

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
    """Safety distances and sensing (SPEC §1)."""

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
#: module C step modes (PlannerConfig.step_mode).
STEP_MODES = ("paper", "fallback")


@dataclass(frozen=True)
class PlannerConfig(Validated):
    """Common RRT*-family parameters and the DASRRT* modules (SPEC §2, paper Table 1)."""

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
        "polyline only where it must be: against 10 (with 20 iterations) it lowered the mean "
        "max turn on the 1 m path from 10.2 to 8.6 deg on held-out seeds 150-199 "
        "(paper_urban; tuned on seeds 100-129)",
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
        "fallback",
        doc="module C: 'paper' = every extension uses the adaptive step; 'fallback' = the "
        "full step δ_max first and, only if its edge collides, the adaptive step",
        eq="§3.1.2 (reconstruction)",
        choices=STEP_MODES,
    )
    clearance_beyond_margin: bool = param(
        False,
        doc="module C: d_obs is the clearance minus the safety margin δ_safe (the free room "
        "the node really has) instead of the raw distance to the closest obstacle",
        eq="§3.1.2 (reconstruction)",
    )


@dataclass(frozen=True)
class LeaderConfig(Validated):
    """Virtual leader and local-target selection (SPEC §4, paper §3.3)."""

    gamma1: float = param(1.2, doc="velocity damping", symbol="γ1", unit="1/s", eq="§3.3.1", lo=0.0)
    k_att: float = param(
        0.8, doc="attraction to the local target", symbol="k_att", unit="1/s²", eq="§3.3.1", lo=0.0
    )
    k_rep: float = param(
        4.0, doc="obstacle repulsion gain on the leader (ours)", symbol="k_rep", eq="§3.3.1", lo=0.0
    )
    k_form0: float = param(
        0.6,
        doc="baseline formation-centre regression gain",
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


@dataclass(frozen=True)
class ControllerConfig(Validated):
    """Improved-APF formation controller and dual-mode switching (SPEC §3–§4)."""

    k1c: float = param(0.02, doc="inter-UAV barrier gain", symbol="k1c", eq="§3.2.1", lo=0.0)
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
    k2o: float = param(2.0, doc="base obstacle repulsion gain", symbol="k2o", eq="§3.2.2", lo=0.0)
    k3o: float = param(1.0, doc="obstacle-speed gain factor", symbol="k3o", eq="§3.2.2", lo=0.0)
    k4o: float = param(0.3, doc="damping in the obstacle term", symbol="k4o", eq="§3.2.2", lo=0.0)
    n: float = param(1.0, doc="goal-distance exponent of U_o", symbol="n", eq="§3.2.2", lo=0.0)
    k1f: float = param(1.0, doc="formation position gain", symbol="k1f", eq="§3.2.3", lo=0.0)
    k2f: float = param(1.5, doc="formation velocity gain", symbol="k2f", eq="§3.2.3", lo=0.0)
    a_i0: float = param(
        1.0, doc="every follower's weight on the leader", symbol="a_i0", eq="§2.1", lo=0.0
    )
    eta1: float = param(
        0.5,
        doc="complexity threshold for Mode 1",
        symbol="η1",
        unit="1/m",
        eq="§3.3.3",
        lo=0.0,
        lo_open=True,
    )
    eta_hyst: float = param(
        0.1, doc="hysteresis band on η (fraction of η1)", eq="§3.3.3", lo=0.0, hi=1.0
    )
    delta_f: float = param(
        3.0,
        doc="formation-error threshold for Mode 1",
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
    k1min: float = param(0.2, doc="smallest formation weight", symbol="k1min", eq="§3.3.3", lo=0.0)
    k2_0: float = param(1.0, doc="base inter-UAV weight", symbol="k2_0", eq="§3.3.3", lo=0.0)
    k3_0: float = param(1.0, doc="base obstacle weight", symbol="k3_0", eq="§3.3.3", lo=0.0)
    sigma: float = param(
        0.3, doc="sharpness of k_u3", symbol="σ", eq="§3.3.3", lo=0.0, lo_open=True
    )
    k_att1: float = param(
        0.6, doc="Mode 2 attraction to the leader", symbol="k_att1", eq="§3.3.3", lo=0.0
    )
    k_att2: float = param(
        0.4, doc="Mode 2 attraction to the nearest path point", symbol="k_att2", eq="§3.3.3", lo=0.0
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
    """Episode settings of ``urban_formation_v0``."""

    max_cycles: int = param(4000, doc="steps before truncation", lo=1)
    k_neighbours: int = param(4, doc="neighbours in each observation", lo=0)
    k_obstacles: int = param(4, doc="obstacle points in each observation", lo=0)
    n_lidar: int = param(0, doc="lidar rays per UAV (0 disables)", lo=0)
    terminate_on_collision: bool = param(True, doc="a colliding UAV leaves the episode")
    settle_error: float = param(
        1.0, doc="mean formation error counted as settled", unit="m", lo=0.0, lo_open=True
    )


@dataclass(frozen=True)
class Config:
    """Every parameter group; the unit of overrides and of saved run configurations."""

    world: WorldConfig = field(default_factory=WorldConfig)
    dynamics: DynamicsConfig = field(default_factory=DynamicsConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    leader: LeaderConfig = field(default_factory=LeaderConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    env: EnvConfig = field(default_factory=EnvConfig)


# --------------------------------------------------------------------------------------------
# Overrides
# --------------------------------------------------------------------------------------------


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    """The resolved field types of a config class (cached: resolving them is slow)."""
    return typing.get_type_hints(cls)


def _check_value(cls: type, f: dataclasses.Field[Any], value: Any, where: str) -> Any:
    """Return ``value`` converted to the field's type, or raise ``ValueError``."""
    hint = _hints(cls)[f.name]
    key = f"{where}{f.name}"
    if hint is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{key}: expected a boolean, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{key}: expected an integer, got {value!r}")
    elif hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{key}: expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"{key}: expected a finite number, got {value!r}")
    elif hint is str:
        if not isinstance(value, str):
            raise ValueError(f"{key}: expected a string, got {value!r}")
        choices = f.metadata.get("choices")
        if choices is not None and value not in choices:
            raise ValueError(f"{key}: {value!r} is not one of {', '.join(choices)}")
        return value
    else:  # pragma: no cover - every field is bool/int/float/str
        raise ValueError(f"{key}: unsupported field type {hint}")
    lo, hi, lo_open = f.metadata.get("lo"), f.metadata.get("hi"), f.metadata.get("lo_open")
    if lo is not None and (value < lo or (lo_open and value == lo)):
        op = ">" if lo_open else "≥"
        raise ValueError(f"{key}: {value!r} out of range, must be {op} {lo}")
    if hi is not None and value > hi:
        raise ValueError(f"{key}: {value!r} out of range, must be ≤ {hi}")
    return value


def override(obj: T, values: Mapping[str, Any], *, where: str = "") -> T:
    """Return a copy of the dataclass ``obj`` with ``values`` applied, validated.

    Nested dataclass fields take nested mappings. ``where`` prefixes key names in errors
    (e.g. ``"run.yaml: planner."``).

    Raises:
        ValueError: unknown key, wrong type or out-of-range value, naming the key.
    """
    if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        raise TypeError("override() needs a dataclass instance")
    if not isinstance(values, Mapping):
        raise ValueError(f"{where or 'config'}: expected a mapping, got {type(values).__name__}")
    fields = {f.name: f for f in dataclasses.fields(obj)}
    changes: dict[str, Any] = {}
    for key, value in values.items():
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise ValueError(f"{where}{key}: unknown key (known: {known})")
        current = getattr(obj, key)
        if dataclasses.is_dataclass(current):
            if value is None:  # an empty group (``planner:`` alone) changes nothing
                continue
            if not isinstance(value, Mapping):
                raise ValueError(
                    f"{where}{key}: expected a mapping of its fields, got {type(value).__name__}"
                )
            changes[key] = override(current, value, where=f"{where}{key}.")
        else:
            changes[key] = _check_value(type(obj), fields[key], value, where)
    merged = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)} | changes
    _cross_check(type(obj), merged, where)
    return dataclasses.replace(obj, **changes)


def check_fields(obj: Any, where: str = "") -> None:
    """Raise ``ValueError`` unless every scalar field of ``obj`` has its type and range.

    Nested config groups are checked when they are built; ints in float fields are
    converted in place (the dataclass is frozen, so through ``object.__setattr__``).
    """
    values = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            continue
        checked = _check_value(type(obj), f, value, where)
        if checked is not value:
            object.__setattr__(obj, f.name, checked)
        values[f.name] = checked
    _cross_check(type(obj), values, where)


def _cross_check(cls: type, v: Mapping[str, Any], where: str) -> None:
    """Constraints between fields of one group (``v``: field values by name)."""
    pairs = {
        LeaderConfig: ("ds_min", "ds_max"),
        PlannerConfig: ("delta_min", "delta_max"),
        ControllerConfig: ("k1min", "k1max"),
    }
    if cls in pairs:
        small, large = pairs[cls]
        if v[small] > v[large]:
            raise ValueError(f"{where}{small}: {v[small]} exceeds {large} {v[large]}")


def _check_yaml_duplicate_keys(path: Path, text: str) -> None:
    """Reject duplicate mapping keys, which a YAML load silently collapses (last one wins).

    Runs the (C, when available) composer only: no Python objects are constructed.

    Raises:
        ValueError: ``"<file>:<line>: duplicate key '<key>'"``.
    """
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    root = yaml.compose(text, Loader=loader)
    stack: list[yaml.Node] = [root] if root is not None else []
    visited: set[int] = set()  # aliases make the node graph a DAG, or even cyclic
    while stack:
        node = stack.pop()
        if id(node) in visited:
            continue
        visited.add(id(node))
        if isinstance(node, yaml.MappingNode):
            seen: set[str] = set()
            for key, value in node.value:
                if isinstance(key, yaml.ScalarNode):
                    if key.value in seen:
                        line = key.start_mark.line + 1
                        raise ValueError(f"{path}:{line}: duplicate key {key.value!r}")
                    seen.add(key.value)
                stack.extend((key, value))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend(node.value)


def _json_pairs_without_duplicates(path: Path) -> Any:
    """A ``json.loads`` ``object_pairs_hook`` rejecting duplicate keys (JSON keeps the last).

    Raises:
        ValueError: ``"<file>: duplicate key '<key>'"``.
    """

    def pairs(items: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, value in items:
            if key in out:
                raise ValueError(f"{path}: duplicate key {key!r}")
            out[key] = value
        return out

    return pairs


def read_mapping(path: str | Path) -> dict[str, Any]:
    """Read a YAML (``.yaml``/``.yml``) or JSON (``.json``) file holding a mapping.

    Raises:
        ValueError: unreadable file, bad syntax, a duplicate key (plain parsers silently keep
            the last one), unknown extension or not a mapping; the message names the file
            (and the line of a duplicate YAML key).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{path}: cannot read file ({exc.strerror})") from exc
    suffix = path.suffix.lower()
    try:
        if suffix in (".yaml", ".yml"):
            # a safe loader only: the C one when PyYAML has it, else the pure-Python one
            data = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
            _check_yaml_duplicate_keys(path, text)
        elif suffix == ".json":
            data = json.loads(text, object_pairs_hook=_json_pairs_without_duplicates(path))
        else:
            raise ValueError(f"{path}: unknown extension {suffix!r} (use .yaml, .yml or .json)")
    except (yaml.YAMLError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: cannot parse: {exc}") from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: top level must be a mapping, got {type(data).__name__}")
    return data


def load_config(path: str | Path | None = None, base: Config | None = None) -> Config:
    """Load overrides from a YAML/JSON file on top of ``base`` (default: the paper's values).

    Raises:
        ValueError: naming the file and the offending key.
    """
    cfg = base if base is not None else Config()
    if path is None:
        return cfg
    return override(cfg, read_mapping(path), where=f"{path}: ")


def to_dict(obj: Any) -> dict[str, Any]:
    """The configuration as a plain nested mapping (YAML/JSON serialisable)."""
    return dataclasses.asdict(obj)


def save_config(cfg: Any, path: str | Path) -> Path:
    """Write the resolved configuration to ``path`` (YAML or JSON by extension)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = to_dict(cfg)
    if path.suffix.lower() == ".json":
        path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    else:
        path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def describe(cls: type) -> list[dict[str, Any]]:
    """One row per field of the config class ``cls``: name, default, symbol, unit, eq, doc."""
    rows = []
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else None
        rows.append({"name": f.name, "default": default, **dict(f.metadata)})
    return rows


__all__ = [
    "Config",
    "ControllerConfig",
    "DynamicsConfig",
    "EnvConfig",
    "LeaderConfig",
    "PlannerConfig",
    "RewardConfig",
    "SafetyConfig",
    "Validated",
    "WorldConfig",
    "check_fields",
    "describe",
    "load_config",
    "override",
    "param",
    "read_mapping",
    "save_config",
    "to_dict",
]
