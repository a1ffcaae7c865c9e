"""The rise threshold: the size ratio above which the intruder rises, from per-run outcomes."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vibroseg.errors import FitError
from vibroseg.stats import (
    BOOTSTRAP,
    Array,
    ResultMixin,
    as_vector,
    check_bootstrap,
    percentile_interval,
    stratified_indices,
)


@dataclass(frozen=True, slots=True, kw_only=True)
class RiseThreshold(ResultMixin):
    """The size ratio above which the intruder rises.

    ``threshold`` [-] is the k where P(rise | k) = 0.5, ``ci`` its (lo, hi)
    interval and ``method`` how both were found (see :func:`rise_threshold`);
    ``slope`` [1/unit k] is the logistic slope. ``k_rose_min`` is the smallest k
    where some run rose, ``k_stayed_max`` the largest where some run did not.
    """

    threshold: float
    ci: tuple[float, float]
    confidence: float
    method: str
    slope: float
    k_rose_min: float | None
    k_stayed_max: float | None
    n_runs: int
    n_rose: int
    n_boot: int
    n_boot_failed: int
    rng_seed: int


def rise_threshold(
    k: ArrayLike,
    rose: ArrayLike,
    *,
    n_boot: int = 1000,
    rng_seed: int = 0,
    confidence: float = 0.95,
) -> RiseThreshold:
    """Estimate the size ratio above which the intruder rises.

    A logistic curve P(rise | k) = 1 / (1 + exp(-s (k - k50))) is fitted to the
    runs by maximum likelihood; the threshold is k50 (P = 0.5), its interval a
    percentile bootstrap over runs stratified by k. Data without a
    maximum-likelihood fit are reported by ``method``:

    - ``"separated"``: no run that stayed has a larger k than a run that rose.
      The interval is the gap [largest k that stayed, smallest k that rose], a
      bracket set by the k values tested rather than a confidence interval; the
      threshold is its midpoint.
    - ``"all-rose"``: threshold NaN, interval (-inf, min k).
    - ``"none-rose"``: threshold NaN, interval (max k, inf).
    - a logistic k50 outside the sampled k (a few stays scattered among rises):
      threshold NaN, interval (-inf, min k) or (max k, inf), the k50 in ``method``.

    A separated bootstrap replicate counts with its gap's midpoint; replicates
    with no threshold (all or none rose, or a slope not positive) are left out
    and counted in ``n_boot_failed``.

    Parameters
    ----------
    k : array_like
        Size ratio of each run [-].
    rose : array_like of bool
        Whether the intruder rose in each run.
    n_boot : int, optional
        Bootstrap replicates (0: no interval for a logistic fit).
    rng_seed : int, optional
        Seed of the bootstrap's random generator.
    confidence : float, optional
        Confidence level of the interval, in (0, 1).

    Returns
    -------
    RiseThreshold

    Raises
    ------
    FitError
        If an input is malformed or the fitted P(rise) does not increase with k.
    """
    kk = as_vector("k", k)
    flags = np.asarray(rose).ravel()
    if flags.size != kk.size:
        raise FitError(f"rose must have one entry per run ({kk.size}); got {flags.size}")
    if flags.dtype != bool and not np.all(np.isin(flags, (0, 1))):
        raise FitError("rose must be booleans (or 0/1), one per run")
    if kk.size == 0 or not np.all(np.isfinite(kk)):
        raise FitError("k must be finite, with at least one run")
    check_bootstrap(n_boot, confidence)
    yy = flags.astype(bool)
    found = RiseThreshold(
        threshold=math.nan,
        ci=(math.nan, math.nan),
        confidence=confidence,
        method="",
        slope=math.nan,
        k_rose_min=float(kk[yy].min()) if yy.any() else None,
        k_stayed_max=float(kk[~yy].max()) if not yy.all() else None,
        n_runs=int(kk.size),
        n_rose=int(yy.sum()),
        n_boot=0,
        n_boot_failed=0,
        rng_seed=rng_seed,
    )
    gap = _separation_gap(kk, yy[None, :])[0]
    if yy.all():
        return replace(found, ci=(-math.inf, float(kk.min())), method="all-rose")
    if not yy.any():
        return replace(found, ci=(float(kk.max()), math.inf), method="none-rose")
    if np.isfinite(gap[0]):
        lo, hi = float(gap[0]), float(gap[1])
        return replace(
            found, threshold=(lo + hi) / 2, ci=(lo, hi), slope=math.inf, method="separated"
        )
    k50, slope, beta = _logistic_fit(kk, yy.astype(float))
    if not slope > 0:
        raise FitError(
            "rose: the fitted rise probability does not increase with k "
            f"(slope {slope:.3g} per unit k); no threshold"
        )
    if not kk.min() <= k50 <= kk.max():
        # P(rise) = 0.5 is extrapolated: the data do not bracket a threshold (most runs
        # rose everywhere, a few stayed scattered), so say where it is not, not a number
        below = k50 < kk.min()
        return replace(
            found,
            ci=(-math.inf, float(kk.min())) if below else (float(kk.max()), math.inf),
            slope=slope,
            method=f"logistic k50 = {k50:.3g} outside the k sampled: no threshold within "
            + ("them (below the smallest)" if below else "them (above the largest)"),
        )
    rng = np.random.default_rng(rng_seed)
    boot = yy[stratified_indices(np.unique(kk, return_inverse=True)[1], n_boot, rng)]
    k50_boot = _separation_gap(kk, boot).mean(axis=1)
    for i in np.flatnonzero(np.isnan(k50_boot) & boot.any(axis=1) & ~boot.all(axis=1)):
        t, s, _ = _logistic_fit(kk, boot[i].astype(float), beta)
        k50_boot[i] = t if s > 0 else math.nan
    return replace(
        found,
        threshold=k50,
        ci=percentile_interval(k50_boot, confidence),
        slope=slope,
        method="logistic ML; " + BOOTSTRAP,
        n_boot=n_boot,
        n_boot_failed=int(np.isnan(k50_boot).sum()),
    )


def _logistic_fit(k: Array, y: Array, start: Array | None = None) -> tuple[float, float, Array]:
    """Maximum-likelihood logistic fit of P(y = 1 | k).

    Returns the k where P = 0.5, the slope [1/unit k] and the coefficients in
    standardised k (a warm ``start`` for another fit at the same k).
    """
    from scipy import optimize, special

    mu, sd = k.mean(), k.std()
    Z = np.stack([np.ones_like(k), (k - mu) / sd], axis=1)

    def nll(beta: Array) -> tuple[float, Array]:
        eta = Z @ beta
        return float(np.sum(np.logaddexp(0.0, eta) - y * eta)), Z.T @ (special.expit(eta) - y)

    def hess(beta: Array) -> Array:
        p = special.expit(Z @ beta)
        return (Z.T * (p * (1.0 - p))) @ Z

    x0 = np.zeros(2) if start is None else start
    beta = optimize.minimize(nll, x0, jac=True, hess=hess, method="trust-exact").x
    b0, b1 = beta
    return (float(mu - sd * b0 / b1) if b1 != 0 else math.nan), float(b1 / sd), beta


def _separation_gap(k: Array, rose: NDArray[np.bool_]) -> Array:
    """(largest k that stayed, smallest k that rose) per row of ``rose`` (r, n)
    where both exist and do not overlap; NaN rows elsewhere."""
    stayed = np.where(rose, -np.inf, k).max(axis=1)
    risen = np.where(rose, k, np.inf).min(axis=1)
    ok = np.isfinite(stayed) & np.isfinite(risen) & (stayed <= risen)
    return np.where(ok[:, None], np.stack([stayed, risen], axis=1), np.nan)
