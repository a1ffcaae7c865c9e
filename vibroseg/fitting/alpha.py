"""alpha(k), the paper's Eq. 12, from a campaign's runs.

Two steps (docs/analysis.md, "alpha per k and its fit"):

1. **Per k, a ratio of means.** Eq. 8 gives alpha = G / (F_p - |F_d|), a ratio.
   Averaging per-run ratios is biased (E[1/N] > 1/E[N]) and breaks down when a
   seed's net force N = F_p - |F_d| is near or below 0, so alpha at a k is
   sum G / sum N over its seeds, every seed whose intruder rose included, also
   those whose own N is not positive. G is the same for every seed of a k, so the
   interval follows exactly from the Student-t interval of the mean net force
   (Fieller's construction with a fixed numerator): [G / (N + t s), G / (N - t s)],
   unbounded above when N - t s <= 0.
2. **The fit, weighted by precision.** alpha = 1 + a min(k - k_break, 0) is fitted
   to the per-k values by weighted least squares with weights 1 / se(alpha_k)^2.
   Intervals re-run the whole procedure on replicate data: with at least
   :data:`SEED_BOOTSTRAP_MIN` seeds at every k, a bootstrap over the seeds within
   each k; with fewer, a percentile bootstrap over 3-6 seeds is meaningless (it
   cannot see tails it never drew, and its variance is short by (n-1)/n), so a
   parametric bootstrap draws each k's mean net force from N(mean, se^2) and its
   standard error from se^2 chi2_{n-1} / (n-1), recomputes the weights and refits.
   On synthetic campaigns with a known alpha(k) the 95 % intervals of a and
   k_break cover the truth 93-97 % of the time (tests/test_fitting_alpha.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from vibroseg.errors import FitError
from vibroseg.stats import (
    Array,
    ResultMixin,
    as_vector,
    check_bootstrap,
    check_unique_runs,
    percentile_interval,
    t_quantile,
)

__all__ = ["AlphaFit", "alpha_per_k", "fit_alpha", "predict_alpha"]

ALPHA_MODEL = (
    "continuous piecewise-linear weighted least squares over the per-k alpha: "
    "alpha = 1 + a (k - k_break) for k < k_break, 1 for k >= k_break (b = 1 - a k_break); "
    "weights 1 / se(alpha_k)^2"
)

PER_K_METHOD = (
    "ratio of means over the seeds that rose: alpha_k = sum G / sum (F_p - |F_d|), runs "
    "with F_p - |F_d| <= 0 included; interval: Fieller with a fixed numerator from the "
    "Student-t interval (n - 1 dof) of the mean net force"
)

SEED_BOOTSTRAP = (
    "bootstrap over the seeds within each k (deviations from the k's mean scaled by "
    "sqrt(n/(n-1))), weights recomputed and the model refitted per replicate"
)

PARAMETRIC_BOOTSTRAP = (
    "parametric bootstrap: each k's mean net force drawn from N(mean, se^2) and its "
    "standard error from se^2 chi2_(n-1)/(n-1), weights recomputed and the model refitted"
)

#: Fewest seeds at every k for the intervals to come from a bootstrap over seeds.
SEED_BOOTSTRAP_MIN = 10

PER_K_COLUMNS = (
    "k", "n", "n_defined", "n_net_nonpositive", "weight", "net_mean", "net_se",
    "alpha", "alpha_se", "alpha_lo", "alpha_hi",
)  # fmt: skip


@dataclass(frozen=True, slots=True, kw_only=True)
class AlphaFit(ResultMixin):
    """Fit of the reduction coefficient alpha(k) [-], the paper's Eq. 12.

    ``a`` is the slope, ``b = 1 - a k_break`` the intercept, ``k_break`` the size
    ratio where alpha reaches 1. Each ``*_ci`` is a (lo, hi) interval at
    ``confidence`` (NaN when ``n_boot`` is 0). ``chi2`` is the weighted residual sum
    of squares over ``n_k`` size ratios with ``dof`` degrees of freedom: about
    ``dof`` when the model and the errors hold. ``per_k`` is :func:`alpha_per_k`'s
    table (columns :data:`PER_K_COLUMNS`).
    """

    a: float
    b: float
    k_break: float
    a_ci: tuple[float, float]
    b_ci: tuple[float, float]
    k_break_ci: tuple[float, float]
    confidence: float
    chi2: float
    dof: int
    n_k: int
    n_runs: int
    n_undefined: int
    breakpoint_fixed: bool
    breakpoint_extrapolated: bool
    breakpoint_at_bound: bool
    k_min: float | None
    model: str
    per_k_method: str
    interval_method: str
    interval_note: str
    n_boot: int
    n_boot_failed: int
    rng_seed: int
    per_k: pd.DataFrame = field(compare=False, repr=False)

    def predict(self, k: ArrayLike) -> Array | float:
        """Alpha [-] at size ratio(s) ``k``; NaN below ``k_min`` (no rise) if it is set."""
        out = predict_alpha(k, self.a, self.k_break, self.k_min)
        return float(out) if out.ndim == 0 else out


def predict_alpha(k: ArrayLike, a: float, k_break: float, k_min: float | None = None) -> Array:
    """The fitted model's alpha [-] at ``k``: 1 + a min(k - k_break, 0), NaN below
    ``k_min`` when it is given (no rise)."""
    kk = np.asarray(k, dtype=float)
    out = 1.0 + a * np.minimum(kk - k_break, 0.0)
    return np.where(kk < k_min, np.nan, out) if k_min is not None else out


def alpha_interval(weight: float, net_mean: float, net_se: float, n: int, confidence: float):
    """(lo, hi) of alpha = weight / mu_N from the t interval of mu_N (Fieller, fixed
    numerator); hi is inf when the interval of mu_N reaches 0, both NaN when n < 2."""
    if n < 2 or not math.isfinite(net_se):
        return math.nan, math.nan
    half = t_quantile(confidence, n - 1) * net_se
    lo_n, hi_n = net_mean - half, net_mean + half
    if hi_n <= 0:
        return math.nan, math.nan
    return weight / hi_n, (weight / lo_n if lo_n > 0 else math.inf)


def alpha_per_k(
    k: ArrayLike, weight: ArrayLike, net: ArrayLike, *, confidence: float = 0.95
) -> pd.DataFrame:
    """alpha at each k as a ratio of means over its seeds (module docstring, step 1).

    Parameters
    ----------
    k : array_like
        Size ratio of each run [-].
    weight : array_like
        The intruder's weight m g of each run [N, per metre of depth in 2D], > 0.
    net : array_like
        F_p - |F_d| of each run [same unit]; NaN where undefined (the intruder did
        not rise, so U and F_d are undefined): such runs are counted, not used.
    confidence : float
        Level of the interval.

    Returns
    -------
    DataFrame with columns :data:`PER_K_COLUMNS`, one row per k: ``n`` runs,
    ``n_defined`` with a net force, ``n_net_nonpositive`` of those with N <= 0,
    the mean weight, the mean net force and its standard error over the seeds,
    alpha (NaN when the mean net force is not positive), its delta-method standard
    error and its Fieller interval.
    """
    kk = as_vector("k", k)
    w = as_vector("weight", weight, kk.size)
    nn = as_vector("net", net, kk.size)
    rows = []
    for kv in np.unique(kk):
        at = kk == kv
        ok = at & np.isfinite(nn) & np.isfinite(w)
        n = int(ok.sum())
        g = float(w[ok].mean()) if n else math.nan
        mean = float(nn[ok].mean()) if n else math.nan
        se = float(nn[ok].std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
        alpha = g / mean if n and mean > 0 else math.nan
        lo, hi = alpha_interval(g, mean, se, n, confidence) if mean > 0 else (math.nan, math.nan)
        rows.append(
            (
                float(kv), int(at.sum()), n, int((nn[ok] <= 0).sum()), g, mean, se,
                alpha, abs(alpha) * se / mean if mean > 0 else math.nan, lo, hi,
            )
        )  # fmt: skip
    return pd.DataFrame(rows, columns=list(PER_K_COLUMNS))


def fit_alpha(
    k: ArrayLike,
    weight: ArrayLike,
    net: ArrayLike,
    seed_ids: ArrayLike | None = None,
    *,
    breakpoint: float | None = None,
    k_break_max: float | None = None,
    k_min: float | None = None,
    n_boot: int = 1000,
    rng_seed: int = 0,
    confidence: float = 0.95,
) -> AlphaFit:
    """Fit alpha(k) = 1 + a (k - k_break) below k_break and 1 above it (Eq. 12).

    The model is continuous at k_break (the paper's numbers satisfy
    0.0504 * 7.77 + 0.6083 = 1 to four decimals). With ``breakpoint`` k_break is
    fixed (the paper's 7.77) and only ``a`` is fitted; otherwise k_break is free in
    [min k, k_break_max] and found exactly (:func:`_weighted_hinge`). Per-k values
    and intervals: module docstring.

    Parameters
    ----------
    k, weight, net : array_like
        Per run, as in :func:`alpha_per_k`.
    seed_ids : array_like, optional
        Seed of each run; a (k, seed) pair may then appear only once.
    breakpoint : float, optional
        Fixed k_break [-], above the smallest fitted k.
    k_break_max : float, optional
        Upper end of the k_break search [-]; default max k + (max k - min k).
    k_min : float, optional
        Rise threshold [-]: :meth:`AlphaFit.predict` gives NaN below it.
    n_boot : int
        Bootstrap replicates (0: no intervals).
    rng_seed : int
        Seed of the bootstrap's random generator.
    confidence : float
        Level of every interval, in (0, 1).

    Raises
    ------
    FitError
        If an input is malformed or fewer than 3 k values have an alpha with an
        error (a positive mean net force over at least 2 seeds).
    """
    kk = as_vector("k", k)
    w = as_vector("weight", weight, kk.size)
    nn = as_vector("net", net, kk.size)
    check_bootstrap(n_boot, confidence)
    if not np.all(np.isfinite(kk)):
        raise FitError("k must be finite for every run", parameter="k")
    if seed_ids is not None:
        check_unique_runs(kk, np.asarray(seed_ids).ravel())
    table = alpha_per_k(kk, w, nn, confidence=confidence)
    use = (table["net_mean"] > 0) & (table["n_defined"] >= 2) & (table["net_se"] > 0)
    fit_k = table[use]
    if len(fit_k) < 3:
        raise FitError(
            f"fit needs at least 3 k values with a positive mean net force over >= 2 seeds; "
            f"got {len(fit_k)}"
        )
    kf = fit_k["k"].to_numpy(float)
    G = fit_k["weight"].to_numpy(float)
    N = fit_k["net_mean"].to_numpy(float)
    S = fit_k["net_se"].to_numpy(float)
    n = fit_k["n_defined"].to_numpy(int)
    hi = 2.0 * kf[-1] - kf[0] if k_break_max is None else float(k_break_max)
    if breakpoint is not None and not kf[0] < breakpoint:
        raise FitError(
            f"breakpoint must exceed the smallest fitted k ({kf[0]:g}); got {breakpoint}",
            parameter="breakpoint",
        )
    if breakpoint is None and not hi >= kf[-1]:
        raise FitError(
            f"k_break_max must be at least the largest fitted k ({kf[-1]:g}); got {k_break_max}",
            parameter="k_break_max",
        )

    def fit(Nr: Array, Sr: Array) -> tuple[Array, Array, Array]:
        """a, k_break, chi2 for replicate rows of mean net forces and their errors."""
        Y = G / Nr - 1.0
        W = (Nr * Nr / (G * Sr)) ** 2  # 1 / var(alpha_k), delta method
        if breakpoint is None:
            return _weighted_hinge(kf, Y, W, hi)
        x = np.minimum(kf - breakpoint, 0.0)
        a = (W * Y) @ x / (W @ (x * x))
        chi2 = (W * (Y - a[:, None] * x) ** 2).sum(axis=1)
        return a, np.full(a.shape, float(breakpoint)), chi2

    (a,), (kb,), (chi2,) = fit(N[None, :], S[None, :])
    rng = np.random.default_rng(rng_seed)
    if n.min() >= SEED_BOOTSTRAP_MIN:
        Nr, Sr = _seed_replicates(kk, nn, kf, n_boot, rng)
        method = SEED_BOOTSTRAP
        note = f"at least {SEED_BOOTSTRAP_MIN} seeds at every k: bootstrap over seeds"
    else:
        Nr = N + S * rng.standard_normal((n_boot, kf.size))
        Sr = S * np.sqrt(rng.chisquare(n - 1, (n_boot, kf.size)) / (n - 1))
        method = PARAMETRIC_BOOTSTRAP
        note = (
            f"{n.min()} seeds at some k (fewer than {SEED_BOOTSTRAP_MIN}): a percentile "
            "bootstrap over so few seeds undercovers, so the interval is parametric"
        )
    ok = (Nr > 0).all(axis=1) & (Sr > 0).all(axis=1)
    a_b, kb_b, _ = fit(Nr[ok], Sr[ok]) if ok.any() else (np.zeros(0),) * 3
    return AlphaFit(
        a=float(a),
        b=float(1.0 - a * kb),
        k_break=float(kb),
        a_ci=percentile_interval(a_b, confidence),
        b_ci=percentile_interval(1.0 - a_b * kb_b, confidence),
        k_break_ci=percentile_interval(kb_b, confidence),
        confidence=confidence,
        chi2=float(chi2),
        dof=int(kf.size - (1 if breakpoint is not None else 2)),
        n_k=int(kf.size),
        n_runs=int(kk.size),
        n_undefined=int((~np.isfinite(nn)).sum()),
        breakpoint_fixed=breakpoint is not None,
        breakpoint_extrapolated=bool(kb > kf[-1]),
        breakpoint_at_bound=breakpoint is None and bool(np.isclose(kb, hi)),
        k_min=None if k_min is None else float(k_min),
        model=ALPHA_MODEL + (", k_break fixed" if breakpoint is not None else ""),
        per_k_method=PER_K_METHOD,
        interval_method=method,
        interval_note=note,
        n_boot=n_boot,
        n_boot_failed=int((~ok).sum()),
        rng_seed=rng_seed,
        per_k=table,
    )


def _seed_replicates(
    k: Array, net: Array, levels: Array, n_boot: int, rng: np.random.Generator
) -> tuple[Array, Array]:
    """(n_boot, K) mean net forces and standard errors of seeds redrawn within each k,
    deviations scaled by sqrt(n/(n-1)) so a replicate's mean has the right variance."""
    Nr = np.empty((n_boot, levels.size))
    Sr = np.empty((n_boot, levels.size))
    for j, kv in enumerate(levels):
        x = net[(k == kv) & np.isfinite(net)]
        m = x.size
        y = x.mean() + (x - x.mean()) * math.sqrt(m / (m - 1))
        draw = y[rng.integers(0, m, size=(n_boot, m))]
        Nr[:, j] = draw.mean(axis=1)
        Sr[:, j] = draw.std(axis=1, ddof=1) / math.sqrt(m)
    return Nr, Sr


def _weighted_hinge(k: Array, Y: Array, W: Array, hi: float) -> tuple[Array, Array, Array]:
    """Weighted least squares y = a min(k - c, 0), c in [k[0], hi], for each row of
    ``Y`` with the weights in the same row of ``W`` (both (r, K); ``k`` sorted).

    For c in (u_j, u_j+1] (u: the distinct k) the points below c are fixed and the
    weighted residual profile over c has one minimum, where their weighted
    straight-line fit crosses 0; the candidates are the u_j, ``hi`` and those
    crossings, all sums read off cumulative sums. Returns a, c, chi2: (r,).
    """
    shift = float(k.mean())  # centred k: less cancellation in the sums of squares
    k, hi = k - shift, hi - shift
    u = np.unique(k)

    def cum(v: Array) -> Array:
        return np.concatenate([np.zeros((v.shape[0], 1)), np.cumsum(v, axis=1)], axis=1)

    cw, ck, ckk, cy, cky = cum(W), cum(W * k), cum(W * k * k), cum(W * Y), cum(W * k * Y)
    ends = np.searchsorted(k, u, side="right")  # points with k <= u_j
    m = cw[:, ends]
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = (m * cky[:, ends] - ck[:, ends] * cy[:, ends]) / (
            m * ckk[:, ends] - ck[:, ends] ** 2
        )
        cross = (slope * ck[:, ends] - cy[:, ends]) / (m * slope)
    inside = (cross > u) & (cross < np.append(u[1:], hi))
    inside[:, 0] = False  # one k value below: the profile is flat there
    fixed = np.broadcast_to(np.append(u, hi), (Y.shape[0], u.size + 1))
    cand = np.concatenate([fixed, np.where(inside, cross, np.nan)], axis=1)
    below = np.searchsorted(k, np.nan_to_num(cand, nan=hi))  # points with k < c

    def at(c: Array) -> Array:
        return np.take_along_axis(c, below, axis=1)

    sxx = at(ckk) - 2.0 * cand * at(ck) + at(cw) * cand**2
    sxy = at(cky) - cand * at(cy)
    a = np.divide(sxy, sxx, out=np.zeros_like(sxy), where=sxx > 0)
    chi2 = np.where(np.isnan(cand), np.inf, (W * Y * Y).sum(axis=1, keepdims=True) - a * sxy)
    best = np.argmin(chi2, axis=1)[:, None]
    a, c, chi2 = (np.take_along_axis(v, best, 1)[:, 0] for v in (a, cand, chi2))
    return a, c + shift, chi2
