"""Do the per-run standard errors describe the scatter between independent seeds?

Ten seeds of one small bed (64 discs and a k = 3 intruder, 5 s, about 20 CPU-s in all on one
core) are analysed, and for each reported quantity x with error se the ratio

    R = sum_i (x_i - xbar)^2 / se_i^2 / (n - 1)

must be consistent with 1: for n independent Gaussian runs whose errors are right,
(n - 1) R follows chi2 with n - 1 degrees of freedom. We accept R inside the two-sided
99 % range of chi2_9 / 9, [0.193, 2.62]: five quantities are checked, so 99 % each keeps
the family-wise false-alarm rate at about 5 % (Bonferroni), and the errors are estimated
from 20-50 cycles each, which gives R a heavier tail than chi2 (another reason not to
use 95 %). The 16-seed check of the paper's bed is docs/results/errorbars/.

Not checked for consistency, by design (docs/analysis.md, "Averaging and errors"):
- dp/dy_hydrostatic: its scatter between seeds follows the intruder's height in the
  window (the gradient of g m_above/W depends on height), which a per-run error cannot
  see; R is 3-8 here and at k = 6.
- F_d and the net force: first-order errors through U^(2 - 1.882) with U_err/U of 0.5-1
  overstate the scatter; only R below the upper bound is asserted.
"""

from __future__ import annotations

import numpy as np
import pytest

from vibroseg.analysis import analyze
from vibroseg.run.execute import run_scene
from vibroseg.scene.model import Scene

pytestmark = [pytest.mark.slow, pytest.mark.engine]

SEEDS = range(1, 11)
#: chi2_9 quantiles / 9 at 0.5 % and 99.5 % (scipy.stats.chi2.ppf([0.005, 0.995], 9) / 9)
LO, HI = 0.193, 2.621
CONSISTENT = (
    ("U", "U_err"),
    ("dpdy_pressure", "dpdy_pressure_err"),
    ("dpdy_control_variate", "dpdy_control_variate_err"),
    ("F_p", "F_p_err"),
    ("nu_max", "nu_max_err"),
)
CONSERVATIVE = (("F_d", "F_d_err"), ("net_force", "net_force_err"))


@pytest.fixture(scope="module")
def seeds(tmp_path_factory):
    base = Scene.preset("tiny").with_overrides(
        {"particles.n_small": 64, "geometry.height": 0.25, "numerics.duration": 5.0}
    )
    root = tmp_path_factory.mktemp("seeds")
    out = []
    for s in SEEDS:
        run = run_scene(base.with_overrides({"numerics.seed": s}), root / f"s{s}", progress=False)
        out.append(analyze(run).forces.to_json())
    return out


def _ratio(forces, q: str, e: str) -> tuple[float, int]:
    x = np.array([np.nan if f[q] is None else f[q] for f in forces], float)
    se = np.array([np.nan if f[e] is None else f[e] for f in forces], float)
    ok = np.isfinite(x) & np.isfinite(se) & (se > 0)
    n = int(ok.sum())
    return float((((x[ok] - x[ok].mean()) / se[ok]) ** 2).sum() / (n - 1)), n


def test_quantities_defined_in_every_seed(seeds):
    for q, e in CONSISTENT + CONSERVATIVE:
        assert _ratio(seeds, q, e)[1] == len(SEEDS), q
    assert all(f["errors"]["tau"]["dpdy_pressure"] > 0 for f in seeds)


@pytest.mark.parametrize(("q", "e"), CONSISTENT)
def test_errors_describe_the_scatter_between_seeds(seeds, q, e):
    ratio, n = _ratio(seeds, q, e)
    assert LO <= ratio <= HI, f"{q}: sum((x - xbar)^2 / se^2) / (n - 1) = {ratio:.2f}"


@pytest.mark.parametrize(("q", "e"), CONSERVATIVE)
def test_propagated_errors_do_not_understate_the_scatter(seeds, q, e):
    ratio, _ = _ratio(seeds, q, e)
    assert ratio <= HI, f"{q}: {ratio:.2f}"


def test_control_variate_is_more_precise_between_seeds(seeds):
    plain = np.std([f["dpdy_pressure"] for f in seeds], ddof=1)
    cv = np.std([f["dpdy_control_variate"] for f in seeds], ddof=1)
    assert cv < plain
