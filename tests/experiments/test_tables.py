"""The markdown tables of paper Tables 2 and 3."""

from __future__ import annotations

import pytest
from scipy import stats

from tests.experiments.tiny import record
from uav_env.experiments.records import METRICS
from uav_env.experiments.tables import table2_markdown, table3_markdown


def test_tables_layout() -> None:
    recs = [record("dasrrt_star", s, 160.0 + s) for s in range(3)]
    recs += [record("rrt_star", s, 170.0 + 2 * s) for s in range(3)] + [
        record("rrt_star", 3, 0.0, solved=False)
    ]
    t2 = table2_markdown(recs)
    lines = t2.strip().splitlines()
    assert lines[2] == "| metric | dasrrt_star | rrt_star |"
    assert "| solved runs | 3/3 | 3/4 |" in t2
    assert "| path length (m) | 161.00 ± 1.000 [" in t2
    assert len(lines) == 4 + 1 + len(METRICS)
    t3 = table3_markdown(recs)
    p = stats.ttest_ind([160, 161, 162], [170, 172, 174], equal_var=False).pvalue
    row = next(ln for ln in t3.splitlines() if ln.startswith("| rrt_star |"))
    assert row.split("|")[2].strip() == (f"{p:.3g}" if p >= 1e-3 else f"{p:.2e}")
    with pytest.raises(ValueError, match="reference planner 'dasrrt_star': no runs"):
        table3_markdown([record("rrt_star", 0, 170.0)])
