"""The ``passage`` group: how the formation reference folds into a column where the nominal
formation does not fit between the obstacles along the path, and opens again after
(docs/model.md §4.6). An extension beyond the paper (ours), off by default: the paper's
tables fly the paper's law, ``hierarchical_passage`` flies with it on.
"""

from __future__ import annotations

from dataclasses import dataclass

from uav_env.config.schema import Validated, param


@dataclass(frozen=True)
class PassageConfig(Validated):
    """The column fold of the formation reference (docs/model.md §4.6; ours)."""

    enabled: bool = param(
        False,
        doc="fold the formation into a column along the path where it does not fit (ours; "
        "off: the paper's fixed offsets)",
    )
    spacing: float = param(
        3.5,
        doc="arc length between consecutive UAVs of the column; beyond controller.r_interact "
        "(3 m), so the inter-UAV barrier does not push the column apart",
        symbol="s_c",
        unit="m",
        lo=0.0,
        lo_open=True,
    )
    margin: float = param(
        0.5,
        doc="clearance a slot needs beyond safety.delta_safe for the formation to fit",
        unit="m",
        lo=0.0,
    )
    ahead: float = param(
        8.0,
        doc="how far ahead of the leader along the path a misfit folds the formation",
        unit="m",
        lo=0.0,
    )
    rate: float = param(
        0.5,
        doc="fastest change of the fold β per second (β = 0 the formation, 1 the column)",
        unit="1/s",
        lo=0.0,
        lo_open=True,
    )
    guard: float = param(
        0.1,
        doc="hierarchical_passage: within safety.delta_safe + guard of a sensed obstacle the "
        "static obstacles push the UAV in full again (so it never enters a gap narrower "
        "than 2 δ_safe)",
        unit="m",
        lo=0.0,
    )
    least: float = param(
        0.05,
        doc="least path clearance beyond safety.delta_safe a UAV needs to follow the path: "
        "the UAVs' path points stop before the first path point with less",
        unit="m",
        lo=0.0,
    )
    sample: float = param(
        0.5,
        doc="arc length between the path points where the fit is tested",
        unit="m",
        lo=0.0,
        lo_open=True,
    )


__all__ = ["PassageConfig"]
