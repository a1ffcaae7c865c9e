"""compare-engines' summary, table and figure on runs written inline: the engines and
their titles come from the registry, the columns keep their names (compare.csv)."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from vibroseg.stats import mean_ci
from vibroseg.studies.engines import (
    QUANTITIES,
    engine_pair,
    markdown_table,
    summarise,
)
from vibroseg.viz import figures


def _runs() -> pd.DataFrame:
    """Three seeds of k = 4 on each engine: the rise speeds differ by 0.1 mm/s."""
    rows = []
    for engine, speeds in (("lammps", [1.0e-3, 1.2e-3, 1.1e-3]), ("liggghts", [1.1e-3, 1.3e-3, 1.2e-3])):  # fmt: skip
        for seed, u in enumerate(speeds, start=1):
            rows.append(
                {"k": 4.0, "seed": seed, "engine": engine, "rise_speed": u, "h_end": 0.1,
                 "dpdy": None, "alpha": None}
            )  # fmt: skip
    return pd.DataFrame(rows)


def test_the_pair_is_the_default_engine_then_the_other():
    assert engine_pair() == ("lammps", "liggghts")


def test_summary_columns_and_difference_other_minus_reference():
    summary = summarise(_runs())
    assert list(summary.columns) == [
        "k", "quantity", "lammps_mean", "lammps_ci95", "lammps_n", "liggghts_mean",
        "liggghts_ci95", "liggghts_n", "difference", "agree",
    ]  # fmt: skip
    assert list(summary["quantity"]) == list(QUANTITIES)
    speed = summary.set_index("quantity").loc["rise_speed"]
    m, h, n = mean_ci([1.1e-3, 1.3e-3, 1.2e-3])
    assert (speed["liggghts_mean"], speed["liggghts_ci95"], speed["liggghts_n"]) == (m, h, n)
    assert speed["difference"] == pytest.approx(1.0e-4, rel=1e-9)
    # both intervals are +- 0.25 mm/s (t = 4.30 with s = 0.1 mm/s, n = 3): they agree
    assert speed["agree"] is True
    dpdy = summary.set_index("quantity").loc["dpdy"]
    assert dpdy["lammps_n"] == 0 and math.isnan(dpdy["difference"]) and dpdy["agree"] is None


def test_markdown_table_heads_the_columns_with_the_engines_titles():
    lines = markdown_table(summarise(_runs())).splitlines()
    assert lines[0] == "| k | quantity | LAMMPS | LIGGGHTS | difference | agree |"
    assert len(lines) == 2 + len(QUANTITIES)
    assert lines[2].startswith("| 4 | rise_speed | 0.0011 ± ") and lines[2].endswith(" | yes |")
    assert lines[4] == "| 4 | dpdy | n/a | n/a | n/a | n/a |"


def test_engines_figure_draws_each_engine_beside_the_other():
    fig = figures.engines_figure(summarise(_runs()), QUANTITIES, engine_pair())
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == list(engine_pair())
    # one error-bar series per engine, at k -+ 0.05
    xs = [float(bars.lines[0].get_xdata()[0]) for bars in ax.containers]
    assert xs == pytest.approx([3.95, 4.05])
    assert [bars.lines[0].get_marker() for bars in ax.containers] == ["o", "s"]
