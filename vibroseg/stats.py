"""Every interval of the package: standard errors under autocorrelation, the Student-t
interval of a mean (and Welch's of a difference), the stratified percentile bootstrap,
and the fits' input checks."""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from vibroseg.errors import FitError
from vibroseg.storage import jsonable

Array = NDArray[np.float64]

BOOTSTRAP = "percentile bootstrap over runs, stratified by k"

BOOTSTRAP_RESCALED = BOOTSTRAP + ", deviations from each k's mean scaled by sqrt(n/(n-1))"


class ResultMixin:
    """Mixin giving the frozen results below a ``to_dict``."""

    __slots__ = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable copy: tuples become lists, NaN and infinities None."""
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}  # type: ignore[arg-type]


def _plain(value: Any) -> Any:
    if isinstance(value, pd.DataFrame):
        value = value.to_dict("records")
    return jsonable(value)


# ------------------------------------------------------- errors under autocorrelation
#: How :func:`long_run_se` estimates the standard error of a correlated series' mean.
LONG_RUN_SE = (
    "sqrt(tau s^2 / n): tau = 1 + 2 sum of the autocorrelations, summed in pairs while "
    "positive and non-increasing (Geyer's initial monotone sequence, 1992)"
)


def autocorrelation_time(x: ArrayLike) -> float:
    """Integrated autocorrelation time tau [samples] of the series ``x``, so that the
    variance of its mean is tau s^2 / n.

    Geyer's initial monotone sequence: the sums of adjacent autocorrelations
    Gamma_m = r(2m) + r(2m+1) are added while they are positive, each capped at
    the one before, and tau = -1 + 2 sum Gamma_m. An anti-correlated series (the
    bed lands once every three floor periods: r(1), r(2) < 0) gets tau < 1, an
    error smaller than the naive one, as it should. Series shorter than 4 give 1.
    """
    v = np.asarray(x, dtype=float).ravel()
    n = v.size
    if n < 4:
        return 1.0
    d = v - v.mean()
    f = np.fft.rfft(d, 2 * n)
    acov = np.fft.irfft(f * np.conj(f))[:n]
    if not acov[0] > 0:
        return 1.0
    r = acov / acov[0]
    tau, cap = -1.0, math.inf
    for m in range(n // 2):
        pair = r[2 * m] + (r[2 * m + 1] if 2 * m + 1 < n else 0.0)
        if pair <= 0:
            break
        cap = min(cap, pair)
        tau += 2.0 * cap
    return max(tau, 1.0 / n)


def long_run_se(x: ArrayLike) -> tuple[float, float, float]:
    """Mean, standard error valid under autocorrelation (:data:`LONG_RUN_SE`), and tau
    of the series ``x``; the error is NaN for fewer than 2 values."""
    v = np.asarray(x, dtype=float).ravel()
    if v.size < 2:
        return (float(v.mean()) if v.size else math.nan), math.nan, math.nan
    tau = autocorrelation_time(v)
    return float(v.mean()), math.sqrt(tau * float(v.var(ddof=1)) / v.size), tau


#: How an error of a control-variate mean accounts for coefficients fitted in the same
#: series (:func:`fitted_variates_factor`).
FITTED_VARIATES = (
    "x sqrt((n - 1)/(n - m - 1) x (n - 2)/(n - m - 2)) for the m coefficients fitted within "
    "the n cycles of the window (residual variance on n - m - 1 degrees of freedom, and the "
    "coefficients' own error; Lavenberg & Welch 1981)"
)


def fitted_variates_factor(n: int, m: int) -> float:
    """Variance factor of a control-variate mean whose m coefficients were fitted by
    least squares on the same n values (:data:`FITTED_VARIATES`).

    For n independent jointly Gaussian (y, c) the residuals' variance about their mean
    (n - 1 in the denominator) falls short of the unexplained variance by
    (n - m - 1)/(n - 1), and the fitted coefficients' error adds (n - 2)/(n - m - 2) to the
    variance of the mean (Lavenberg & Welch 1981, Management Science 27, 322). The product
    is the factor; 1 when m = 0. Needs n > m + 2.
    """
    if m == 0:
        return 1.0
    if n <= m + 2:
        raise ValueError(f"fitted_variates_factor needs n > m + 2; got n = {n}, m = {m}")
    return (n - 1) / (n - m - 1) * (n - 2) / (n - m - 2)


# ----------------------------------------------------------------- Student-t intervals
def t_quantile(confidence: float, dof: ArrayLike) -> Any:
    """The two-sided Student-t quantile at ``confidence`` for ``dof`` degrees of freedom."""
    from scipy import stats

    return stats.t.ppf(0.5 + confidence / 2.0, dof)


def ratio_of_means_ci(
    x: ArrayLike, y: ArrayLike, confidence: float = 0.95
) -> tuple[float, tuple[float, float]]:
    """mean(x) / mean(y) of paired samples and its Fieller interval (Student t, n - 1 dof).

    The interval is the set of R with |mean(x) - R mean(y)| <= t se(x - R y); it is
    unbounded ((-inf, inf)) when mean(y) is not significantly away from 0. Needs
    n >= 2 pairs."""
    xv, yv = np.asarray(x, dtype=float).ravel(), np.asarray(y, dtype=float).ravel()
    n = xv.size
    mx, my = float(xv.mean()), float(yv.mean())
    ratio = mx / my if my != 0 else math.nan
    if n < 2:
        return ratio, (math.nan, math.nan)
    cov = np.cov(xv, yv, ddof=1) / n
    t2 = float(t_quantile(confidence, n - 1)) ** 2
    qa = my * my - t2 * cov[1, 1]
    qb = -2.0 * (mx * my - t2 * cov[0, 1])
    qc = mx * mx - t2 * cov[0, 0]
    disc = qb * qb - 4.0 * qa * qc
    if -1e-12 * qb * qb < disc < 0:  # exactly proportional pairs, up to rounding
        disc = 0.0
    if qa <= 0 or disc < 0:
        return ratio, (-math.inf, math.inf)
    root = math.sqrt(disc)
    return ratio, ((-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa))


def t_half_width(sem: ArrayLike, n: ArrayLike, confidence: float) -> Any:
    """Half-width [units of ``sem``] of the Student-t interval at ``confidence`` of a
    mean of ``n`` values with standard error ``sem`` (``n - 1`` degrees of freedom,
    at least 1); broadcasts like numpy."""
    from scipy import stats

    return stats.t.ppf(0.5 + confidence / 2.0, np.maximum(np.asarray(n) - 1, 1)) * sem


def mean_ci(values: ArrayLike, confidence: float = 0.95) -> tuple[float, float, int]:
    """Mean, half-width of its Student-t interval, and count of the finite values
    (None and NaN dropped; half-width NaN with fewer than two)."""
    v = np.asarray([x for x in np.ravel(np.asarray(values, dtype=object)) if x is not None], float)
    v = v[np.isfinite(v)]
    n = int(v.size)
    if n == 0:
        return math.nan, math.nan, 0
    if n == 1:
        return float(v[0]), math.nan, 1
    return float(v.mean()), float(t_half_width(v.std(ddof=1) / math.sqrt(n), n, confidence)), n


def diff_ci(a: ArrayLike, b: ArrayLike, confidence: float = 0.95) -> tuple[float, float]:
    """Difference of means a - b and the half-width of its Welch interval."""
    from scipy import stats

    a = np.asarray(a, float)[np.isfinite(a)]
    b = np.asarray(b, float)[np.isfinite(b)]
    if a.size == 0 or b.size == 0:
        return float("nan"), float("nan")
    diff = float(a.mean() - b.mean())
    if a.size < 2 or b.size < 2:
        return diff, float("nan")
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    se = math.sqrt(va + vb)
    if se == 0:
        return diff, 0.0
    dof = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    return diff, float(stats.t.ppf(0.5 + confidence / 2, dof) * se)


def ratio_of_independent_means_ci(
    x: ArrayLike, y: ArrayLike, confidence: float = 0.95
) -> tuple[float, tuple[float, float]]:
    """mean(x) / mean(y) of two independent samples and its Fieller interval.

    The interval is the set of R with |mean(x) - R mean(y)| <= t sqrt(v_x + R^2 v_y)
    (v: squared standard errors of the means), t at the Welch-Satterthwaite degrees of
    freedom at the point estimate (Welch's test of mean(x) - mean(y) takes them at R = 1,
    so the two agree on whether R = 1 is excluded except at the margin). Unbounded ((-inf, inf)) when
    mean(y) is not significantly away from 0; NaN with fewer than 2 values in either."""
    xv = np.asarray(x, float)[np.isfinite(np.asarray(x, float))]
    yv = np.asarray(y, float)[np.isfinite(np.asarray(y, float))]
    if xv.size == 0 or yv.size == 0:
        return math.nan, (math.nan, math.nan)
    mx, my = float(xv.mean()), float(yv.mean())
    ratio = mx / my if my != 0 else math.nan
    if xv.size < 2 or yv.size < 2:
        return ratio, (math.nan, math.nan)
    vx, vy = xv.var(ddof=1) / xv.size, yv.var(ddof=1) / yv.size
    r2v = (ratio if math.isfinite(ratio) else 1.0) ** 2 * vy
    den = vx**2 / (xv.size - 1) + r2v**2 / (yv.size - 1)
    dof = (vx + r2v) ** 2 / den if den > 0 else float(xv.size + yv.size - 2)
    t2 = float(t_quantile(confidence, dof)) ** 2
    qa = my * my - t2 * vy
    qb = -2.0 * mx * my
    qc = mx * mx - t2 * vx
    disc = qb * qb - 4.0 * qa * qc
    if qa <= 0 or disc < 0:
        return ratio, (-math.inf, math.inf)
    root = math.sqrt(disc)
    return ratio, ((-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa))


PER_K_MEAN_COLUMNS = ("k", "n", "n_defined", "mean", "sem", "lo", "hi")


def per_k_mean(df: pd.DataFrame, column: str, confidence: float = 0.95) -> pd.DataFrame:
    """Mean of ``column`` over the runs at each k with its t interval: columns
    ``PER_K_MEAN_COLUMNS`` (sem, lo, hi NaN where fewer than 2 values)."""
    rows = []
    for k, g in df.groupby("k"):
        v = pd.to_numeric(g[column], errors="coerce").dropna().to_numpy()
        mean = float(v.mean()) if v.size else math.nan
        sem = float(v.std(ddof=1) / math.sqrt(v.size)) if v.size > 1 else math.nan
        half = t_half_width(sem, v.size, confidence) if v.size > 1 else math.nan
        rows.append(
            {
                "k": float(k),
                "n": len(g),
                "n_defined": int(v.size),
                "mean": mean,
                "sem": sem,
                "lo": mean - half,
                "hi": mean + half,
            }
        )
    return pd.DataFrame(rows, columns=list(PER_K_MEAN_COLUMNS))


def rescaled(y: Array, group: NDArray[np.int_]) -> Array:
    """``y`` with each group's deviations from its mean scaled by sqrt(n / (n - 1)).

    A bootstrap drawing n values from these gives the group mean a variance of
    s^2 / n (s^2 the unbiased sample variance) instead of (n - 1)/n of it.
    Groups of one run are kept as they are.
    """
    n = np.bincount(group).astype(float)
    mean = np.bincount(group, weights=y) / n
    scale = np.where(n > 1, np.sqrt(n / np.maximum(n - 1.0, 1.0)), 1.0)
    return mean[group] + scale[group] * (y - mean[group])


def stratified_indices(
    groups: NDArray[np.int_], n_boot: int, rng: np.random.Generator
) -> NDArray[np.int_]:
    """(n_boot, n) bootstrap indices: entry j is drawn among the rows in row j's group."""
    order = np.argsort(groups, kind="stable")
    ranked = groups[order]
    start = np.searchsorted(ranked, ranked, side="left")
    count = np.searchsorted(ranked, ranked, side="right") - start
    out = np.empty((n_boot, groups.size), dtype=np.intp)
    out[:, order] = order[start + rng.integers(0, count, size=(n_boot, groups.size))]
    return out


def percentile_interval(samples: Array, confidence: float) -> tuple[float, float]:
    """Percentile interval of the finite samples; (NaN, NaN) if there are none."""
    good = samples[np.isfinite(samples)]
    if good.size == 0:
        return (math.nan, math.nan)
    lo, hi = np.quantile(good, [0.5 - confidence / 2.0, 0.5 + confidence / 2.0])
    return (float(lo), float(hi))


def as_vector(name: str, values: ArrayLike, size: int | None = None) -> Array:
    """``values`` as a 1-D float array (of ``size`` entries if given)."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise FitError(f"{name} must be numbers, one per run") from None
    if arr.ndim != 1:
        raise FitError(f"{name} must be one-dimensional (one entry per run); got {arr.ndim}-D")
    if size is not None and arr.size != size:
        raise FitError(f"{name} must have one entry per run ({size}); got {arr.size}")
    return arr


def check_bootstrap(n_boot: int, confidence: float) -> None:
    if isinstance(n_boot, bool) or not isinstance(n_boot, (int, np.integer)) or n_boot < 0:
        raise FitError(f"n_boot must be an integer >= 0; got {n_boot!r}")
    if not 0.0 < confidence < 1.0:
        raise FitError(f"confidence must be in (0, 1); got {confidence}")


def check_unique_runs(k: Array, seeds: NDArray[Any]) -> None:
    if seeds.size != k.size:
        raise FitError(f"seed_ids must have one entry per run ({k.size}); got {seeds.size}")
    dup = pd.DataFrame({"k": k, "seed": seeds}).duplicated().to_numpy()
    if dup.any():
        i = np.flatnonzero(dup)[0]
        raise FitError(
            f"seed_ids: the run (k={k[i]:g}, seed={seeds[i]}) appears twice; one row per run"
        )
