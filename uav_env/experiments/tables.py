"""Markdown tables of the planner experiments: paper Tables 2 (statistics), 3 (p-values), 4."""

from __future__ import annotations

import math
from collections.abc import Sequence

from uav_env.experiments.records import METRICS, RunRecord
from uav_env.experiments.stats import summarize, welch_p_value

#: the planner Table 3's p-values compare every other planner against
REFERENCE_PLANNER = "dasrrt_star"


def _by_label(records: Sequence[RunRecord]) -> dict[str, list[RunRecord]]:
    out: dict[str, list[RunRecord]] = {}
    for r in records:
        out.setdefault(r.label, []).append(r)
    return out


def _solved(runs: Sequence[RunRecord]) -> str:
    """``solved/runs``, and ``(k failed)`` when k runs have no result."""
    failed = sum(r.failed for r in runs)
    return f"{sum(r.solved for r in runs)}/{len(runs)}" + (f" ({failed} failed)" if failed else "")


def _values(records: Sequence[RunRecord], metric: str) -> list[float]:
    return [float(getattr(r, metric)) for r in records if r.solved]


def _fmt(x: float) -> str:
    """Four significant-ish digits with a fixed number of decimals per magnitude."""
    if not math.isfinite(x):
        return "–"
    a = abs(x)
    if a == 0:
        return "0"
    if a < 1e-2 or a >= 1e5:
        return f"{x:.3g}"
    return f"{x:.3f}" if a < 10 else f"{x:.2f}" if a < 1000 else f"{x:.1f}"


def _fmt_p(p: float) -> str:
    if not math.isfinite(p):
        return "–"
    return f"{p:.3g}" if p >= 1e-3 else f"{p:.2e}"


def _heading(metric: str) -> str:
    name, unit = METRICS[metric]
    return f"{name} ({unit})" if unit else name


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def table2_markdown(records: Sequence[RunRecord], labels: Sequence[str] | None = None) -> str:
    """Paper Table 2: per metric (rows) and planner (columns) ``mean ± std [95 % CI]``.

    Statistics are over solved runs; the first row counts them (and the failed runs, those
    without a result, when there are any).
    """
    groups = _by_label(records)
    labels = list(labels) if labels is not None else list(groups)
    rows = [["solved runs", *(_solved(groups.get(lb, [])) for lb in labels)]]
    for metric in METRICS:
        row = [_heading(metric)]
        for lb in labels:
            s = summarize(_values(groups.get(lb, []), metric), lower=0.0)
            row.append(f"{_fmt(s.mean)} ± {_fmt(s.std)} [{_fmt(s.ci_low)}, {_fmt(s.ci_high)}]")
        rows.append(row)
    title = "Mean ± std [95 % confidence interval] over solved runs (paper Table 2).\n\n"
    return title + _md_table(["metric", *labels], rows)


def table3_markdown(
    records: Sequence[RunRecord],
    reference: str = REFERENCE_PLANNER,
    labels: Sequence[str] | None = None,
) -> str:
    """Paper Table 3: Welch t-test p-values of ``reference`` vs every other label, per metric.

    Raises:
        ValueError: ``reference`` has no run in ``records``.
    """
    groups = _by_label(records)
    if reference not in groups:
        raise ValueError(f"reference planner {reference!r}: no runs (have {', '.join(groups)})")
    labels = [lb for lb in (labels if labels is not None else groups) if lb != reference]
    ref = groups[reference]
    rows = []
    for lb in labels:
        rows.append(
            [lb]
            + [
                _fmt_p(welch_p_value(_values(ref, m), _values(groups.get(lb, []), m)))
                for m in METRICS
            ]
        )
    title = f"Welch t-test p-values, {reference} vs each planner (paper Table 3).\n\n"
    return title + _md_table(["planner", *(_heading(m) for m in METRICS)], rows)


def table4_markdown(records: Sequence[RunRecord], groups: Sequence[str] | None = None) -> str:
    """Paper Table 4: per ablation group (rows) and metric (columns) ``mean ± std``.

    The ``solved`` column counts solved runs (and failed ones, as in :func:`table2_markdown`).
    """
    by = _by_label(records)
    groups = list(groups) if groups is not None else list(by)
    rows = []
    for i, g in enumerate(groups, start=1):
        runs = by.get(g, [])
        row = [str(i), g, _solved(runs)]
        for metric in METRICS:
            s = summarize(_values(runs, metric))
            row.append(f"{_fmt(s.mean)} ± {_fmt(s.std)}")
        rows.append(row)
    title = "Ablation: mean ± std over solved runs (paper Table 4).\n\n"
    return title + _md_table(["group", "modules", "solved", *(_heading(m) for m in METRICS)], rows)


__all__ = ["REFERENCE_PLANNER", "table2_markdown", "table3_markdown", "table4_markdown"]
