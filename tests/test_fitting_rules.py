"""The statistics of vibroseg.fitting at the edges of their rules: the bootstrap's
rescaling, the intervals, the alpha fit, lambda's calibration and the rise threshold,
each checked against its definition (docs/analysis.md, "Error bars")."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from vibroseg import paper
from vibroseg.errors import FitError
from vibroseg.fitting import alpha_per_k, fit_alpha, predict_alpha
from vibroseg.fitting import paper_reading as pr
from vibroseg.fitting.alpha import (
    ALPHA_MODEL,
    PARAMETRIC_BOOTSTRAP,
    PER_K_METHOD,
    SEED_BOOTSTRAP,
    _seed_replicates,
)
from vibroseg.fitting.calibration import LAMBDA_METHOD, calibrate_lambda, default_k_large
from vibroseg.fitting.threshold import rise_threshold
from vibroseg.stats import (
    autocorrelation_time,
    check_unique_runs,
    diff_ci,
    long_run_se,
    mean_ci,
    per_k_mean,
    ratio_of_independent_means_ci,
    ratio_of_means_ci,
    rescaled,
    stratified_indices,
    t_quantile,
)


def test_rescaled_gives_each_group_its_unbiased_variance() -> None:
    rng = np.random.default_rng(3)
    group = np.array([0, 0, 0, 1, 1, 2, 0, 1])
    y = rng.normal(size=group.size)
    out = rescaled(y, group)
    for g in (0, 1):
        at = group == g
        # same mean; the variance of the values (ddof 0) is the sample variance (ddof 1)
        assert out[at].mean() == pytest.approx(y[at].mean(), abs=1e-12)
        assert out[at].var(ddof=0) == pytest.approx(y[at].var(ddof=1), rel=1e-12)
    # a group of one run is kept as it is
    assert out[group == 2] == pytest.approx(y[group == 2], rel=1e-15)
    # each value moves away from its group mean by sqrt(n / (n - 1)), on its own side
    two = rescaled(np.array([1.0, 3.0, 10.0]), np.array([0, 0, 1]))
    assert two == pytest.approx([2.0 - math.sqrt(2), 2.0 + math.sqrt(2), 10.0], rel=1e-12)


# ----------------------------------------------------------------------- the alpha fit
def _eq12_runs(levels, seeds, a=0.05, k_break=7.0, cv=0.05, seed=0):
    """Per-run k, weight G and net force N ~ G / alpha(k) (1 + cv z), alpha from Eq. 12's
    form with slope ``a`` and break ``k_break``."""
    rng = np.random.default_rng(seed)
    k = np.repeat(np.asarray(levels, float), seeds)
    g = 2.0 * k**2
    alpha = predict_alpha(k, a, k_break)
    return k, g, g / alpha * (1 + cv * rng.standard_normal(k.size))


def test_fit_alpha_records_what_it_fitted() -> None:
    levels = [4.0, 5.0, 6.0, 7.0, 8.0, 9.0]
    k, g, net = _eq12_runs(levels, 4, cv=0.01)
    k = np.append(k, [4.0, 5.0])  # two runs that did not rise: counted, not used
    g, net = np.append(g, [32.0, 50.0]), np.append(net, [np.nan, np.nan])
    fit = fit_alpha(k, g, net, n_boot=400, rng_seed=5, confidence=0.9, k_min=3.5)
    assert (fit.n_k, fit.n_runs, fit.n_undefined, fit.dof) == (6, 26, 2, 4)
    assert (fit.n_boot, fit.rng_seed, fit.confidence, fit.k_min) == (400, 5, 0.9, 3.5)
    assert fit.breakpoint_fixed is False and fit.model == ALPHA_MODEL
    assert fit.per_k_method == PER_K_METHOD and fit.interval_method == PARAMETRIC_BOOTSTRAP
    assert fit.interval_note.startswith("4 seeds at some k (fewer than 10)")
    assert fit.n_boot_failed == 0
    # the model: continuous at k_break, b = 1 - a k_break
    assert fit.b == pytest.approx(1.0 - fit.a * fit.k_break, rel=1e-12)
    # recovered within the 1 % scatter of 4 seeds (alpha per k to ~0.5 %): a to 20 %,
    # k_break to half a step
    assert fit.a == pytest.approx(0.05, rel=0.2)
    assert fit.k_break == pytest.approx(7.0, abs=0.5)
    assert fit.breakpoint_extrapolated is False and fit.breakpoint_at_bound is False
    for value, (lo, hi) in ((fit.a, fit.a_ci), (fit.b, fit.b_ci), (fit.k_break, fit.k_break_ci)):
        assert lo < value < hi
    # the b interval is the interval of 1 - a k_break, not of 1 + a k_break
    assert fit.b_ci[0] > 0 and fit.b_ci[1] < 1
    assert fit.chi2 >= 0
    # predict: NaN below k_min, 1 above k_break, a float for a scalar
    assert math.isnan(fit.predict(3.0)) and fit.predict(12.0) == 1.0
    assert isinstance(fit.predict(5.0), float)
    assert fit.predict(np.array([5.0])).shape == (1,)
    assert fit.predict(5.0) == pytest.approx(1 + fit.a * (5.0 - fit.k_break), rel=1e-12)


def test_a_fixed_breakpoint_fits_only_the_slope() -> None:
    k, g, net = _eq12_runs([4.0, 5.0, 6.0, 7.0, 8.0], 4, cv=0.0)
    net = net * (1 + 0.01 * np.tile([-1.0, 1.0, -1.0, 1.0], 5))  # a known scatter
    fit = fit_alpha(k, g, net, breakpoint=7.0, n_boot=200)
    assert fit.breakpoint_fixed is True and fit.k_break == 7.0 and fit.dof == 4
    assert fit.model == ALPHA_MODEL + ", k_break fixed"
    assert fit.k_break_ci == (7.0, 7.0) and fit.breakpoint_at_bound is False
    # alpha per k is exact (the scatter cancels in the means): a is exact too
    assert fit.a == pytest.approx(0.05, rel=1e-9) and fit.chi2 == pytest.approx(0, abs=1e-12)
    # a breakpoint at or below the smallest fitted k is refused
    for bad in (4.0, 3.0):
        with pytest.raises(FitError, match="breakpoint must exceed the smallest fitted k") as e:
            fit_alpha(k, g, net, breakpoint=bad, n_boot=0)
        assert e.value.parameter == "breakpoint"


def test_k_break_search_range_and_its_bound() -> None:
    # alpha still rising at the largest k: the break sits at the end of the search range,
    # by default max k + (max k - min k)
    k, g, net = _eq12_runs([4.0, 5.0, 6.0, 7.0], 3, k_break=20.0, cv=0.0)
    net = net * (1 + 0.01 * np.tile([-1.0, 0.0, 1.0], 4))
    fit = fit_alpha(k, g, net, n_boot=0)
    assert fit.k_break == pytest.approx(10.0, rel=1e-9)
    assert fit.breakpoint_at_bound is True and fit.breakpoint_extrapolated is True
    fit = fit_alpha(k, g, net, n_boot=0, k_break_max=8.5)
    assert fit.k_break == pytest.approx(8.5, rel=1e-9) and fit.breakpoint_at_bound is True
    # the range must reach the largest fitted k; exactly there is allowed
    at = fit_alpha(k, g, net, n_boot=0, k_break_max=7.0)
    # a break at the largest fitted k is no extrapolation
    assert at.k_break == pytest.approx(7.0) and at.breakpoint_extrapolated is False
    with pytest.raises(
        FitError, match=r"k_break_max must be at least the largest fitted k \(7\)"
    ) as e:
        fit_alpha(k, g, net, n_boot=0, k_break_max=6.9)
    assert e.value.parameter == "k_break_max"


def test_which_k_values_enter_the_fit() -> None:
    k, g, net = _eq12_runs([4.0, 5.0, 6.0], 3, cv=0.0)
    net = net * (1 + 0.01 * np.tile([-1.0, 0.0, 1.0], 3))
    assert fit_alpha(k, g, net, n_boot=0).n_k == 3  # exactly three: enough
    # a fourth k with a mean net force <= 0, one with one defined seed, one whose seeds
    # agree exactly (no error): none enters
    k2 = np.concatenate([k, [7.0] * 3, [8.0] * 3, [9.0] * 3])
    g2 = np.concatenate([g, [98.0] * 3, [128.0] * 3, [162.0] * 3])
    net2 = np.concatenate([net, [-1.0, 0.5, 0.5], [np.nan, np.nan, 130.0], [170.0] * 3])
    fit = fit_alpha(k2, g2, net2, n_boot=0)
    assert fit.n_k == 3 and fit.n_runs == 18 and fit.n_undefined == 2
    with pytest.raises(FitError, match="at least 3 k values .* got 2"):
        fit_alpha(k[:6], g[:6], net[:6], n_boot=0)
    with pytest.raises(FitError, match="k must be finite for every run") as e:
        fit_alpha(np.append(k, np.nan), np.append(g, 1.0), np.append(net, 1.0), n_boot=0)
    assert e.value.parameter == "k"


def test_seed_replicates_give_the_mean_its_sample_variance() -> None:
    # a skewed set of 5 seeds at one k: the replicates' means have variance s^2 / m
    # (s^2 with ddof 1: the rescaling), mean the sample mean, and the skew of the seeds
    x = np.array([1.0, 1.2, 1.1, 3.0, 0.9])
    m, n_boot = x.size, 40000
    k = np.full(m, 6.0)
    Nr, Sr = _seed_replicates(k, x, np.array([6.0]), n_boot, np.random.default_rng(1))
    # the variance of a variance estimate from n draws is ~ 2 var^2 / n (+ kurtosis):
    # 5 % is over 5 of its standard errors here
    assert Nr[:, 0].mean() == pytest.approx(x.mean(), abs=4 * x.std(ddof=1) / math.sqrt(m * n_boot))
    assert Nr[:, 0].var() == pytest.approx(x.var(ddof=1) / m, rel=0.05)
    skew = ((Nr[:, 0] - Nr[:, 0].mean()) ** 3).mean()
    assert skew > 0
    # Sr: the standard error of each replicate, s*/sqrt(m) with s* its sample sd (ddof 1):
    # draws from the rescaled seeds, whose population variance is var(x, ddof=1), so
    # E[s*^2] = var(x, ddof=1) and E[Sr^2] = var(x, ddof=1) / m
    assert (Sr[:, 0] ** 2).mean() == pytest.approx(x.var(ddof=1) / m, rel=0.05)
    # every seed is drawn, the first one too
    one_hot = np.array([10.0, 0.0, 0.0, 0.0, 0.0])
    Nr1, _ = _seed_replicates(k, one_hot, np.array([6.0]), 2000, np.random.default_rng(2))
    assert Nr1.mean() == pytest.approx(2.0, rel=0.05)


# ------------------------------------------------------------------- the rise threshold
def test_threshold_of_all_none_and_separated_runs_records_the_runs() -> None:
    k = np.array([3.0, 3.0, 4.0, 5.0, 6.0])
    every = rise_threshold(k, [True] * 5, rng_seed=3, confidence=0.9)
    assert every.method == "all-rose" and math.isnan(every.threshold)
    assert every.ci == (-math.inf, 3.0) and math.isnan(every.slope)
    assert (every.k_rose_min, every.k_stayed_max) == (3.0, None)
    assert (every.n_runs, every.n_rose, every.n_boot, every.n_boot_failed) == (5, 5, 0, 0)
    assert (every.rng_seed, every.confidence) == (3, 0.9)
    none = rise_threshold(k, [0, 0, 0, 0, 0])
    assert none.method == "none-rose" and none.ci == (6.0, math.inf)
    assert (none.k_rose_min, none.k_stayed_max, none.n_rose) == (None, 6.0, 0)
    sep = rise_threshold(k, [False, False, False, True, True])
    assert sep.method == "separated" and sep.ci == (4.0, 5.0) and sep.threshold == 4.5
    assert sep.slope == math.inf and (sep.k_rose_min, sep.k_stayed_max) == (5.0, 4.0)
    assert (sep.n_boot, sep.n_boot_failed) == (0, 0)
    # a k where one seed stayed and one rose, every smaller k stayed, every larger rose:
    # still separated, the gap shrinks to that k
    tie = rise_threshold([3.0, 4.0, 4.0, 5.0], [False, False, True, True])
    assert tie.method == "separated" and tie.ci == (4.0, 4.0) and tie.threshold == 4.0


def test_threshold_refuses_malformed_runs() -> None:
    with pytest.raises(FitError, match=r"rose must have one entry per run \(2\); got 3"):
        rise_threshold([3.0, 4.0], [True, False, True])
    for bad in ([0, 2], [1, -1], [0.5, 1.0]):
        with pytest.raises(FitError, match="rose must be booleans"):
            rise_threshold([3.0, 4.0], bad)
    assert rise_threshold([3.0, 4.0], [0, 1]).method == "separated"  # 0/1 is fine
    assert rise_threshold([3.0, 4.0], np.array([0.0, 1.0])).method == "separated"
    for k in ([], [3.0, np.nan], [np.inf]):
        with pytest.raises(FitError, match="k must be finite, with at least one run"):
            rise_threshold(k, [True] * len(k))
    assert rise_threshold([4.0], [True]).method == "all-rose"  # one run is enough


def test_logistic_threshold_is_the_maximum_likelihood_k50() -> None:
    # overlapping outcomes: stays and rises mixed between k = 4 and 6
    k = np.repeat([3.0, 4.0, 5.0, 6.0, 7.0], 4)
    rose = np.array([0, 0, 0, 0, 0, 0, 1, 0, 0, 1, 1, 0, 1, 1, 0, 1, 1, 1, 1, 1], bool)
    r = rise_threshold(k, rose, n_boot=300, rng_seed=4)
    assert r.method.startswith("logistic ML")
    # the likelihood's gradient vanishes at the fit: sum(p - y) = 0 and sum((p - y) k) = 0
    p = 1.0 / (1.0 + np.exp(-r.slope * (k - r.threshold)))
    assert np.sum(p - rose) == pytest.approx(0.0, abs=1e-5)
    assert np.sum((p - rose) * k) == pytest.approx(0.0, abs=1e-4)
    assert 4.0 < r.threshold < 6.0 and r.slope > 0
    assert r.ci[0] < r.threshold < r.ci[1]
    assert (r.n_boot, r.k_rose_min, r.k_stayed_max) == (300, 4.0, 6.0)
    assert 0 <= r.n_boot_failed < 300
    # the interval depends on the bootstrap's seed only through its draws
    again = rise_threshold(k, rose, n_boot=300, rng_seed=4)
    assert again.ci == r.ci
    assert rise_threshold(k, rose, n_boot=300, rng_seed=5).ci != r.ci


# ---------------------------------------------------------------------- the intervals
def _geyer_tau(x: np.ndarray) -> float:
    """Geyer's initial monotone sequence from direct sums (no FFT): the definition."""
    n, d = x.size, x - x.mean()
    r = np.array([d[: n - m] @ d[m:] for m in range(n)]) / (d @ d)
    tau, cap = -1.0, math.inf
    for m in range(n // 2):
        pair = r[2 * m] + (r[2 * m + 1] if 2 * m + 1 < n else 0.0)
        if pair <= 0:
            break
        cap = min(cap, pair)
        tau += 2.0 * cap
    return max(tau, 1.0 / n)


@pytest.mark.parametrize("phi", [0.0, 0.6, 0.9, -0.5])
def test_autocorrelation_time_is_geyers_estimate(phi) -> None:
    # AR(1) series: tau -> (1 + phi) / (1 - phi); the estimate is Geyer's, sum for sum
    rng = np.random.default_rng(11)
    x = np.empty(400)
    x[0] = rng.standard_normal()
    for i in range(1, x.size):
        x[i] = phi * x[i - 1] + rng.standard_normal()
    tau = autocorrelation_time(x)
    assert tau == pytest.approx(_geyer_tau(x), rel=1e-9)
    if phi in (0.0, 0.6):
        # within the estimator's scatter at n = 400 (a third of the value; at phi = 0.9
        # the truncated sum is biased low at this length, so it is not checked)
        assert tau == pytest.approx((1 + phi) / (1 - phi), rel=0.35)


def test_autocorrelation_time_of_short_and_flat_series() -> None:
    assert autocorrelation_time([1.0, 2.0, 0.5]) == 1.0  # fewer than 4: 1
    x4 = np.array([1.0, 2.0, 1.5, 3.0])
    assert autocorrelation_time(x4) == pytest.approx(_geyer_tau(x4), rel=1e-12)
    x5 = np.array([1.0, 2.0, 1.5, 3.0, 2.5])  # odd length: the last pair is r(n-1) alone
    assert autocorrelation_time(x5) == pytest.approx(_geyer_tau(x5), rel=1e-12)
    assert autocorrelation_time(np.full(10, 2.5)) == 1.0  # no variance: 1
    # strongly alternating: tau floors at 1/n
    alt = np.tile([1.0, -1.0], 8)
    assert autocorrelation_time(alt) == pytest.approx(_geyer_tau(alt), rel=1e-12)


def test_long_run_se_is_sqrt_tau_s2_over_n() -> None:
    x = np.array([1.0, 3.0, 2.0, 5.0, 4.0, 4.5])
    mean, se, tau = long_run_se(x)
    assert tau == autocorrelation_time(x)
    assert mean == pytest.approx(x.mean(), rel=1e-15)
    assert se == pytest.approx(math.sqrt(tau * x.var(ddof=1) / x.size), rel=1e-12)
    m2, se2, tau2 = long_run_se([1.0, 2.0])  # two values: an error (tau 1)
    assert (m2, tau2) == (1.5, 1.0) and se2 == pytest.approx(0.5, rel=1e-12)
    m1, se1, tau1 = long_run_se([4.0])
    assert m1 == 4.0 and math.isnan(se1) and math.isnan(tau1)
    assert all(math.isnan(v) for v in long_run_se([]))


def test_diff_ci_edge_cases_and_welch_dof() -> None:
    assert all(math.isnan(v) for v in diff_ci([], [1.0, 2.0]))
    assert all(math.isnan(v) for v in diff_ci([1.0, 2.0], [np.nan]))
    d, half = diff_ci([5.0], [1.0, 2.0, 3.0])
    assert d == 3.0 and math.isnan(half)
    d, half = diff_ci([1.0, 2.0, 3.0], [5.0])
    assert d == -3.0 and math.isnan(half)
    d, half = diff_ci([2.0, 2.0], [1.0, 1.0, 1.0])  # no scatter: exact
    assert (d, half) == (1.0, 0.0)
    # two values each: an interval (dof from Welch-Satterthwaite)
    a, b = np.array([1.0, 4.0]), np.array([2.0, 2.5])
    va, vb = a.var(ddof=1) / 2, b.var(ddof=1) / 2
    dof = (va + vb) ** 2 / (va**2 + vb**2)
    d, half = diff_ci(a, b, confidence=0.9)
    assert d == pytest.approx(0.25) and half == pytest.approx(
        stats.t.ppf(0.95, dof) * math.sqrt(va + vb), rel=1e-12
    )


def test_mean_ci_and_per_k_mean_with_one_value() -> None:
    assert mean_ci([7.0, None]) == (7.0, pytest.approx(math.nan, nan_ok=True), 1)
    assert mean_ci([7.0])[2] == 1 and math.isnan(mean_ci([7.0])[1])
    df = pd.DataFrame({"k": [4.0, 4.0, 5.0, 6.0, 6.0, 6.0], "x": [1.0, 3.0, 2.0, "n/a", 4.0, 6.0]})
    t = per_k_mean(df, "x", confidence=0.9)
    assert list(t.columns) == ["k", "n", "n_defined", "mean", "sem", "lo", "hi"]
    two = t.iloc[0]
    assert (two["n"], two["n_defined"], two["mean"]) == (2, 2, 2.0)
    assert two["sem"] == pytest.approx(1.0, rel=1e-12)
    half = stats.t.ppf(0.95, 1) * 1.0
    assert (two["lo"], two["hi"]) == (pytest.approx(2 - half), pytest.approx(2 + half))
    one = t.iloc[1]
    assert one["n_defined"] == 1 and one["mean"] == 2.0
    assert math.isnan(one["sem"]) and math.isnan(one["lo"]) and math.isnan(one["hi"])
    text = t.iloc[2]  # a value that is not a number is dropped, not an error
    assert (text["n"], text["n_defined"], text["mean"]) == (3, 2, 5.0)


def test_ratio_of_means_ci_edges() -> None:
    x, y = np.array([2.0, 4.0]), np.array([1.0, 1.5])
    r, (lo, hi) = ratio_of_means_ci(x, y)
    assert r == pytest.approx(3.0 / 1.25) and lo < r < hi
    # the default level is 0.95
    assert ratio_of_means_ci(x, y) == ratio_of_means_ci(x, y, 0.95)
    # one pair: the ratio, no interval
    r1, ci1 = ratio_of_means_ci([2.0], [4.0])
    assert r1 == 0.5 and all(math.isnan(v) for v in ci1)
    assert math.isnan(ratio_of_means_ci([1.0, 2.0], [1.0, -1.0])[0])  # mean(y) = 0
    # exactly proportional pairs: the interval shrinks to the ratio
    r, (lo, hi) = ratio_of_means_ci([20.0, 22.0, 24.0], [10.0, 11.0, 12.0])
    assert r == 2.0 and lo == pytest.approx(2.0, rel=1e-9) and hi == pytest.approx(2.0, rel=1e-9)
    # mean(y) not significantly away from 0: unbounded both ways
    r, ci = ratio_of_means_ci([1.0, 2.0, 1.5], [1.0, -0.9, 0.1])
    assert ci == (-math.inf, math.inf)
    # a clear case: the Fieller set |mean x - R mean y| <= t se(x - R y) at its ends
    rng = np.random.default_rng(8)
    y = 5.0 + rng.standard_normal(12)
    x = 2.0 * y + rng.standard_normal(12)
    r, (lo, hi) = ratio_of_means_ci(x, y, 0.9)
    assert math.isfinite(lo) and math.isfinite(hi)
    t = stats.t.ppf(0.95, 11)
    for end in (lo, hi):
        dev = x - end * y
        assert abs(x.mean() - end * y.mean()) == pytest.approx(
            t * dev.std(ddof=1) / math.sqrt(12), rel=1e-9
        )
    assert lo < r < hi


def test_check_unique_runs_names_the_first_repeat() -> None:
    k = np.array([4.0, 5.0, 4.0, 5.0])
    with pytest.raises(FitError, match=r"the run \(k=4, seed=1\) appears twice"):
        check_unique_runs(k, np.array([1, 2, 1, 2]))
    with pytest.raises(FitError, match=r"seed_ids must have one entry per run \(4\); got 3"):
        check_unique_runs(k, np.array([1, 2, 3]))
    check_unique_runs(k, np.array([1, 1, 2, 2]))  # k and seed together are unique


def test_stratified_indices_draw_within_each_group_and_every_row() -> None:
    groups = np.array([1, 0, 1, 2, 0, 1])
    idx = stratified_indices(groups, 3000, np.random.default_rng(6))
    assert idx.shape == (3000, 6)
    assert (groups[idx] == groups[None, :]).all()  # entry j drawn within row j's group
    for j, g in enumerate(groups):
        members = np.flatnonzero(groups == g)
        counts = np.bincount(idx[:, j], minlength=6)[members]
        # every member drawn, uniformly: 3000 / size each, within 5 binomial sds
        p = 1 / members.size
        assert (np.abs(counts - 3000 * p) <= 5 * math.sqrt(3000 * p * (1 - p))).all()


# ---------------------------------------------------------------- lambda's calibration
def _large_k_runs():
    """Five runs at k = 8 and 9 (above the paper's k_break 7.77), excess F_p - G
    and drag at lambda = 0 chosen so sum(excess) / sum(drag) = 10^0.2."""
    k = np.array([6.0, 8.0, 8.0, 9.0, 9.0, 9.0])
    w = np.array([50.0, 60.0, 60.0, 70.0, 70.0, 70.0])
    drag = np.array([1.0, 2.0, 2.5, 3.0, 3.5, 4.0])
    ratio = 10**0.2
    excess = ratio * drag * np.array([1.0, 1.05, 0.95, 1.02, 0.98, 1.0])
    return k, w, w + excess, drag


def test_calibrated_lambda_is_the_closed_form_over_the_large_k_runs() -> None:
    k, w, fp, drag = _large_k_runs()
    cal = calibrate_lambda(k, w, fp, drag, confidence=0.9)
    use = k >= 8.0
    lam = math.log10((fp[use] - w[use]).sum() / drag[use].sum())
    assert cal.lam == pytest.approx(lam, rel=1e-12)
    assert (cal.k_large, cal.n_runs, cal.n_excluded, cal.confidence) == (8.0, 5, 0, 0.9)
    assert cal.k_large_rule == "k >= the paper's k_break 7.77" and cal.method == LAMBDA_METHOD
    # the interval: log10 of the ratio's Fieller interval
    r, (lo, hi) = ratio_of_means_ci(fp[use] - w[use], drag[use], 0.9)
    assert cal.ci == (pytest.approx(math.log10(lo)), pytest.approx(math.log10(hi)))
    assert cal.ci[0] < cal.lam < cal.ci[1]
    # the default level is 0.95
    assert calibrate_lambda(k, w, fp, drag).confidence == 0.95
    # a given k_large, and a run without a drag there (did not rise): left out, counted
    drag2 = drag.copy()
    drag2[-1] = np.nan
    cal2 = calibrate_lambda(k, w, fp, drag2, k_large=9.0)
    assert (cal2.k_large, cal2.k_large_rule, cal2.n_runs, cal2.n_excluded) == (9.0, "given", 2, 1)


def test_calibration_intervals_reaching_zero_or_unbounded() -> None:
    # drags that scatter wildly: the ratio's interval is unbounded, lambda's too
    k = np.array([8.0, 8.0, 8.0])
    w = np.array([10.0, 10.0, 10.0])
    fp = w + np.array([1.0, 1.1, 0.9])
    drag = np.array([0.5, -0.45, 0.05])
    cal = calibrate_lambda(k, w, fp, drag)
    assert cal.ci == (-math.inf, math.inf)


def test_calibration_refusals_name_what_is_wrong() -> None:
    k, w, fp, drag = _large_k_runs()
    with pytest.raises(FitError, match=r"at least 2 runs with a rise at k >= 9\.5; got 0") as e:
        calibrate_lambda(k, w, fp, drag, k_large=9.5)
    assert e.value.parameter == "k_large"
    with pytest.raises(FitError, match="the buoyancy alone is short of the weight"):
        calibrate_lambda(k, w, w - 0.1, drag)
    with pytest.raises(FitError, match="short of the weight"):
        calibrate_lambda(k, w, w, drag)  # exactly the weight: alpha is 1 only at no drag
    with pytest.raises(FitError, match="needs runs with finite inputs; got none"):
        calibrate_lambda(k, w, fp, np.full(k.size, np.nan))
    for name, args in (
        ("weight", (k, w[:-1], fp, drag)),
        ("buoyancy", (k, w, fp[:-1], drag)),
        ("drag0", (k, w, fp, drag[:-1])),
    ):
        with pytest.raises(FitError, match=rf"^{name} must have one entry per run \(6\); got 5"):
            calibrate_lambda(*args)
    with pytest.raises(FitError, match="^k must be numbers"):
        calibrate_lambda(["x"] * 6, w, fp, drag)


def test_default_k_large_rules() -> None:
    # runs at or beyond the paper's k_break: the smallest of them, 7.77 itself included
    assert default_k_large(np.array([6.0, 7.77, 9.0]))[0] == 7.77
    assert default_k_large(np.array([6.0, 8.0, 9.0]))[0] == 8.0
    # none reach it: the smallest of the top quarter (at least one k)
    levels = np.arange(1.0, 9.0) * 0.5  # 8 levels, 0.5 ... 4
    k, rule = default_k_large(levels)
    assert k == 3.5 and rule.startswith("top quarter")
    assert default_k_large(np.arange(1.0, 11.0) * 0.5)[0] == 4.0  # 10 levels: top 3
    assert default_k_large(np.array([3.0]))[0] == 3.0


# -------------------------------------------------------- the paper's Table 2 inverted
@pytest.mark.parametrize("reading", pr.READINGS, ids=lambda r: r.name)
def test_table2_inversion_solves_the_normal_equations(reading) -> None:
    t = paper.table2()
    k, v, ar = (t[c].to_numpy(float) for c in ("k", "v_m_per_s", "alpha_r"))
    D = k * pr.D_SMALL
    # the reading's weight: disc rho g pi D^2 / 4 or sphere rho g pi D^3 / 6
    disc = "disc" in reading.name
    weight = pr.RHO_LARGE * 9.81 * (np.pi * D**2 / 4 if disc else np.pi * D**3 / 6)
    assert reading.weight(D) == pytest.approx(weight, rel=1e-12)
    span = D + pr.D_SMALL if "D + d" in reading.name else D
    fr = v / np.sqrt(9.81 * span)
    h = 0.5 * 10**paper.LAMBDA * fr**paper.CD_FROUDE_EXPONENT * v**2 * span
    A = np.column_stack([np.pi * D**2 / 4, -h])
    inv = pr.invert_table2(reading)
    x = np.array([inv.dpdy, inv.c])
    # least squares: the residual is orthogonal to both columns
    resid = A @ x - weight / ar
    scale = np.abs(A.T) @ np.abs(weight / ar)
    assert (np.abs(A.T @ resid) <= 1e-9 * scale).all()
    assert inv.reading == reading.name
    assert inv.nu_max_L == pytest.approx(inv.c / pr.RHO_SMALL, rel=1e-12)
    assert inv.dpdy_over_rho_s_g == pytest.approx(inv.dpdy / (pr.RHO_SMALL * 9.81), rel=1e-12)
    back = weight / (A @ x)
    assert inv.rows["k"].tolist() == k.tolist() and inv.rows["alpha_r"].tolist() == ar.tolist()
    assert inv.rows["alpha_back"].to_numpy() == pytest.approx(back, rel=1e-12)
    assert inv.max_rel_misfit == pytest.approx(np.max(np.abs(back / ar - 1)), rel=1e-12)


def test_alpha_paper_reading_reproduces_table2_and_refuses_no_net_force() -> None:
    inv = pr.invert_table2()
    t = paper.table2()
    a = pr.alpha_paper_reading(t["k"].to_numpy(), t["v_m_per_s"].to_numpy(), inv)
    assert a == pytest.approx(inv.rows["alpha_back"].to_numpy(), rel=1e-12)
    # integer k, a scalar U broadcast against it
    assert pr.alpha_paper_reading([4, 5], 0.01, inv).shape == (2,)
    assert pr.alpha_paper_reading([4, 5], 0.01, inv) == pytest.approx(
        pr.alpha_paper_reading([4.0, 5.0], [0.01, 0.01], inv), rel=1e-15
    )
    # a speed so high the drag exceeds the buoyancy: no alpha
    assert np.isnan(pr.alpha_paper_reading(4.0, 5.0, inv))
    # no speed: C_D is infinite (Fr = 0), no alpha either, and no warning about it
    assert np.isnan(pr.alpha_paper_reading(4.0, 0.0, inv))
    # the default inversion is the first reading's
    assert pr.alpha_paper_reading(4.0, 0.01) == pr.alpha_paper_reading(4.0, 0.01, inv)


def test_paper_reading_markdown_states_half_the_gradient() -> None:
    inv = pr.invert_table2()
    md = pr.paper_reading_markdown(inv, pr.readings_table())
    assert f"Half of it, {inv.dpdy / 2:.4g} Pa/m," in md
    assert f"P' = dp/dy = {inv.dpdy:.4g} Pa/m = {inv.dpdy_over_rho_s_g:.3f} rho_s g," in md
    assert md.count("\n| ") == 7 + 4 + 2


def test_seed_replicates_per_k_and_per_replicate() -> None:
    # two k values with different nets: each k's replicates draw from its own seeds only,
    # and each replicate has its own standard error (they scatter)
    k = np.array([4.0, 4.0, 4.0, 6.0, 6.0, 6.0, 6.0])
    net = np.array([1.0, 2.0, 3.0, 10.0, 20.0, 30.0, np.nan])
    Nr, Sr = _seed_replicates(k, net, np.array([4.0, 6.0]), 4000, np.random.default_rng(3))
    # (the seeds are spread about their mean by sqrt(3/2) before they are drawn)
    c = math.sqrt(1.5)
    assert Nr[:, 0].min() >= 2 - c - 1e-12 and Nr[:, 0].max() <= 2 + c + 1e-12
    assert Nr[:, 1].min() >= 20 - 10 * c - 1e-9 and Nr[:, 1].max() <= 20 + 10 * c + 1e-9
    assert Nr[:, 1].mean() == pytest.approx(20.0, rel=0.02)
    assert Sr[:, 0].std() > 0.1 * Sr[:, 0].mean()


def test_autocorrelation_time_of_small_variances_and_long_correlations() -> None:
    # the estimate does not depend on the scale of the series
    x = np.array([1.0, 3.0, 2.0, 5.0, 4.0, 4.5, 3.5, 6.0])
    assert autocorrelation_time(1e-3 * x) == pytest.approx(autocorrelation_time(x), rel=1e-9)
    assert autocorrelation_time(1e-3 * x) == pytest.approx(_geyer_tau(x), rel=1e-9)
    # a slow trend: positive pairs run on past a third of the lags
    trend = np.arange(12.0)
    assert autocorrelation_time(trend) == pytest.approx(_geyer_tau(trend), rel=1e-12)


def test_t_quantile_is_the_upper_two_sided_quantile() -> None:
    assert float(t_quantile(0.95, 10)) == pytest.approx(stats.t.ppf(0.975, 10), rel=1e-12)
    assert float(t_quantile(0.9, 3)) > 0


def test_fieller_interval_of_independent_means() -> None:
    rng = np.random.default_rng(12)
    x = 6.0 + rng.standard_normal(9)
    y = np.append(3.0 + 0.5 * rng.standard_normal(7), np.nan)  # a NaN is dropped
    r, (lo, hi) = ratio_of_independent_means_ci(x, y, 0.9)
    yv = y[np.isfinite(y)]
    assert r == pytest.approx(x.mean() / yv.mean(), rel=1e-12)
    vx, vy = x.var(ddof=1) / x.size, yv.var(ddof=1) / yv.size
    r2v = r * r * vy
    dof = (vx + r2v) ** 2 / (vx**2 / (x.size - 1) + r2v**2 / (yv.size - 1))
    t = stats.t.ppf(0.95, dof)
    # the ends: |mean x - R mean y| = t sqrt(v_x + R^2 v_y), Welch's dof at the estimate
    # (mean y is 12 standard errors from 0 here: a bounded interval)
    assert math.isfinite(lo) and math.isfinite(hi)
    for end in (lo, hi):
        assert abs(x.mean() - end * yv.mean()) == pytest.approx(
            t * math.sqrt(vx + end * end * vy), rel=1e-9
        )
    assert lo < r < hi
    assert ratio_of_independent_means_ci(x, y) == ratio_of_independent_means_ci(x, y, 0.95)


def test_fieller_independent_edges() -> None:
    r, ci = ratio_of_independent_means_ci([], [1.0, 2.0])
    assert math.isnan(r) and all(math.isnan(v) for v in ci)
    r, ci = ratio_of_independent_means_ci([1.0, 2.0], [np.nan])
    assert math.isnan(r) and all(math.isnan(v) for v in ci)
    r, ci = ratio_of_independent_means_ci([3.0], [1.0, 2.0])
    assert r == 2.0 and all(math.isnan(v) for v in ci)
    r, ci = ratio_of_independent_means_ci([1.0, 2.0], [1.0, 2.0, 3.0, 6.0][:1])
    assert r == 1.5 and all(math.isnan(v) for v in ci)
    # mean(y) = 0: no ratio; not significantly away from 0: unbounded both ways
    assert math.isnan(ratio_of_independent_means_ci([1.0, 2.0], [1.0, -1.0])[0])
    assert ratio_of_independent_means_ci([1.0, 2.0, 1.5], [1.0, -0.9, 0.2])[1] == (
        -math.inf,
        math.inf,
    )
    # no scatter at all: the interval is the ratio itself (dof from the sizes)
    r, (lo, hi) = ratio_of_independent_means_ci([4.0, 4.0, 4.0], [2.0, 2.0])
    assert r == 2.0 and lo == pytest.approx(2.0) and hi == pytest.approx(2.0)


def test_fixed_break_slope_is_the_precision_weighted_least_squares() -> None:
    # noisy per-k alphas with unequal errors: a = sum W Y x / sum W x^2, W = 1 / var(alpha)
    # by the delta method (G S / N^2)^-2, Y = G / N - 1, x = min(k - k_break, 0)
    rng = np.random.default_rng(9)
    k = np.repeat([4.0, 5.0, 6.0, 7.0, 8.0], 5)
    g = 2.0 * k**2
    cv = np.repeat([0.02, 0.08, 0.03, 0.1, 0.05], 5)
    net = g / predict_alpha(k, 0.05, 7.5) * (1 + cv * rng.standard_normal(k.size))
    fit = fit_alpha(k, g, net, breakpoint=7.5, n_boot=0, confidence=0.9)
    t = alpha_per_k(k, g, net, confidence=0.9)
    G, N, S = t["weight"].to_numpy(), t["net_mean"].to_numpy(), t["net_se"].to_numpy()
    W = (N * N / (G * S)) ** 2
    Y, x = G / N - 1, np.minimum(t["k"].to_numpy() - 7.5, 0.0)
    a = (W * Y) @ x / (W @ (x * x))
    assert fit.a == pytest.approx(a, rel=1e-12)
    assert fit.chi2 == pytest.approx(float((W * (Y - a * x) ** 2).sum()), rel=1e-12)
    # the per-k table is alpha_per_k's at the fit's level
    assert fit.per_k["alpha_lo"].to_numpy() == pytest.approx(t["alpha_lo"].to_numpy())


def test_ten_seeds_everywhere_bootstrap_the_seeds() -> None:
    k, g, net = _eq12_runs([4.0, 5.0, 6.0, 7.0, 8.0], 10, cv=0.05, seed=2)
    fit = fit_alpha(k, g, net, n_boot=300, rng_seed=1)
    assert fit.interval_method == SEED_BOOTSTRAP
    assert fit.interval_note == "at least 10 seeds at every k: bootstrap over seeds"
    assert fit.a_ci[0] < fit.a < fit.a_ci[1] and fit.n_boot_failed == 0
    # the seed bootstrap's spread of a: near the delta-method error of the weighted fit
    # (within a factor 2: 300 replicates of 10 seeds)
    width = fit.a_ci[1] - fit.a_ci[0]
    assert 0.005 < width < 0.2
    nine = fit_alpha(
        k[k != 8.0].tolist() + [8.0] * 9,
        *(np.append(g[k != 8.0], g[k == 8.0][:9]), np.append(net[k != 8.0], net[k == 8.0][:9])),
        n_boot=50,
    )
    assert nine.interval_method == PARAMETRIC_BOOTSTRAP


def test_small_net_forces_are_forces_all_the_same() -> None:
    # forces of order 0.1 N/m (a light intruder): every replicate is usable
    k, g, net = _eq12_runs([4.0, 5.0, 6.0, 7.0], 4, cv=0.02)
    s = 1e-3
    fit = fit_alpha(k, g * s, net * s, n_boot=200)
    assert fit.n_k == 4 and fit.n_boot_failed == 0
    assert fit.a == pytest.approx(fit_alpha(k, g, net, n_boot=0).a, rel=1e-9)
    assert np.isfinite(fit.a_ci).all()


def test_fieller_intervals_of_small_numbers_are_bounded() -> None:
    # the same ratio in units a hundred times smaller: the interval scales, it does not
    # become unbounded (mean y is still 12 standard errors from 0)
    rng = np.random.default_rng(5)
    y = 5.0 + 0.4 * rng.standard_normal(12)
    x = 2.0 * y + 0.3 * rng.standard_normal(12)
    for ci in (ratio_of_means_ci, ratio_of_independent_means_ci):
        r, (lo, hi) = ci(x, y, 0.9)
        r_s, (lo_s, hi_s) = ci(0.01 * x, 0.01 * y, 0.9)
        assert math.isfinite(lo_s) and math.isfinite(hi_s)
        assert (r_s, lo_s, hi_s) == (pytest.approx(r), pytest.approx(lo), pytest.approx(hi))
