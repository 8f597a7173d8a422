"""Scripted policies built on :mod:`uav_env` (imports only ``uav_env``).

:class:`HierarchicalController` is the paper's local cooperative layer — improved-APF
formation control over the §5.2 topology with dual-mode switching and adaptive weights — as a
policy of ``urban_formation_v1``; :class:`TraditionalAPF` and :class:`NoDualMode` are the
ablations of the paper's Table 7 and Fig. 25; :class:`PassageController` is ours, the
controller for passages narrower than the formation (docs/model.md §4.6). :data:`POLICIES`
maps the CLI names to them; :class:`BatchedController` flies any of them on every mission of
a batched vector env at once.
"""

from __future__ import annotations

from baselines.hierarchical import (
    BatchedController,
    HierarchicalController,
    NoDualMode,
    PassageController,
    TraditionalAPF,
)

#: CLI name -> policy class (each has ``for_env(env)``)
POLICIES: dict[str, type[HierarchicalController]] = {
    HierarchicalController.name: HierarchicalController,
    TraditionalAPF.name: TraditionalAPF,
    NoDualMode.name: NoDualMode,
    PassageController.name: PassageController,
}

__all__ = [
    "POLICIES",
    "BatchedController",
    "HierarchicalController",
    "NoDualMode",
    "PassageController",
    "TraditionalAPF",
]
