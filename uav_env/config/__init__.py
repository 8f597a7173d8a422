"""The one configuration tree: typed, frozen, validated groups with YAML/JSON overrides.

Each field is declared with :func:`param`, which records the paper's symbol, the unit, the
equation or table it comes from and the admissible range. Defaults are the paper's printed
values; the gains the paper does not print are ours, chosen and documented in the field.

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

Layout: :mod:`uav_env.config.schema` (``param``, ``Validated``, ``override``, ``describe``),
:mod:`uav_env.config.groups` (the groups and :class:`Config`), :mod:`uav_env.config.files`
(reading and writing files).
"""

from __future__ import annotations

from uav_env.config.files import load_config, read_mapping, save_config, to_dict
from uav_env.config.groups import (
    FOCUS_OUT_OF_BOX,
    STEP_MODES,
    APFParams,
    BITStarConfig,
    Config,
    ControllerConfig,
    DynamicsConfig,
    EnvConfig,
    InformedParams,
    LeaderConfig,
    MetricsConfig,
    MissionConfig,
    OMPLConfig,
    PlannerConfig,
    PlannerOptions,
    PRIMEParams,
    RenderConfig,
    RewardConfig,
    SafetyConfig,
    WorldConfig,
)
from uav_env.config.learning import COLLISION_MODES, CurriculumConfig, TaskConfig
from uav_env.config.passage import PassageConfig
from uav_env.config.schema import (
    Validated,
    check_fields,
    describe,
    dump_config,
    override,
    param,
    parse_set_items,
)

__all__ = [
    "COLLISION_MODES",
    "FOCUS_OUT_OF_BOX",
    "STEP_MODES",
    "APFParams",
    "BITStarConfig",
    "Config",
    "ControllerConfig",
    "CurriculumConfig",
    "DynamicsConfig",
    "EnvConfig",
    "InformedParams",
    "LeaderConfig",
    "MetricsConfig",
    "MissionConfig",
    "OMPLConfig",
    "PRIMEParams",
    "PassageConfig",
    "PlannerConfig",
    "PlannerOptions",
    "RenderConfig",
    "RewardConfig",
    "SafetyConfig",
    "TaskConfig",
    "Validated",
    "WorldConfig",
    "check_fields",
    "describe",
    "dump_config",
    "load_config",
    "override",
    "param",
    "parse_set_items",
    "read_mapping",
    "save_config",
    "to_dict",
]
