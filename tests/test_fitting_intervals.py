"""The package's one Student-t interval and Welch's interval of a difference
(vibroseg.stats), against scipy and hand values."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from vibroseg.stats import diff_ci, mean_ci, per_k_mean


def test_mean_ci_matches_student_t() -> None:
    m, ci, n = mean_ci(np.array([1.0, 2.0, 3.0, np.nan]))
    assert (m, n) == (2.0, 3)
    assert ci == pytest.approx(4.302653 * 1.0 / math.sqrt(3), rel=1e-6)  # t(0.975, 2) s / sqrt n
    assert math.isnan(mean_ci(np.array([5.0]))[1])
    assert mean_ci(np.array([]))[2] == 0


def test_diff_ci_is_welch() -> None:
    a, b = np.array([1.0, 2.0, 3.0]), np.array([2.0, 4.0, 6.0, 8.0])
    d, half = diff_ci(a, b)
    assert d == pytest.approx(-3.0)
    va, vb = 1.0 / 3, (20 / 3) / 4
    dof = (va + vb) ** 2 / (va**2 / 2 + vb**2 / 3)
    assert half == pytest.approx(stats.t.ppf(0.975, dof) * math.sqrt(va + vb))


def test_mean_ci_drops_none_like_the_engine_comparison() -> None:
    m, ci, n = mean_ci(np.array([1.0, None, 3.0], dtype=object))
    assert (m, n) == (2.0, 2)
    assert ci == pytest.approx(stats.t.ppf(0.975, 1) * math.sqrt(2) / math.sqrt(2))


def test_per_k_mean_is_mean_ci_per_k() -> None:
    df = pd.DataFrame({"k": [4, 4, 4, 5], "x": [1.0, 2.0, 3.0, 7.0]})
    t = per_k_mean(df, "x").set_index("k")
    m, half, n = mean_ci(np.array([1.0, 2.0, 3.0]))
    assert t.loc[4, "mean"] == m and t.loc[4, "n_defined"] == n
    assert t.loc[4, "hi"] - t.loc[4, "mean"] == pytest.approx(half, rel=1e-15)
    assert t.loc[5, "n"] == 1 and math.isnan(t.loc[5, "lo"])
