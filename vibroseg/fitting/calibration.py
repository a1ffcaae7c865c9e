"""Recovering lambda (the Eq. 11 intercept) from a campaign, the way the paper chose it:
so that alpha is 1 at large k.

The drag of Eq. 9-11 is proportional to 10^lambda: F_d(lambda) = 10^lambda q with
q = |F_d(lambda = 0)|. With alpha per k a ratio of means (:mod:`vibroseg.fitting.alpha`),
alpha = 1 over the runs at large k means sum G = sum (F_p - 10^lambda q), so

    10^lambda = sum (F_p - G) / sum q,

a ratio of means in closed form: no root bracket that can close as seeds are added,
and an exact Fieller interval (:func:`vibroseg.stats.ratio_of_means_ci`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from vibroseg import paper
from vibroseg.errors import FitError
from vibroseg.stats import ResultMixin, as_vector, ratio_of_means_ci

LAMBDA_METHOD = (
    "closed form 10^lambda = sum(F_p - G) / sum |F_d(lambda = 0)| over the runs at "
    "k >= k_large (alpha = 1 there as a ratio of means); Fieller interval of that ratio "
    "of means (Student t), mapped through log10"
)


@dataclass(frozen=True, slots=True, kw_only=True)
class LambdaCalibration(ResultMixin):
    """The intercept lambda [-] of Eq. 11 that makes alpha 1 at large k.

    ``ci`` is its (lo, hi) interval at ``confidence`` (an end is -inf/inf when the
    ratio's interval reaches 0 or is unbounded); ``k_large`` the smallest k of the
    ``n_runs`` runs used and ``k_large_rule`` how it was chosen; ``n_excluded`` runs
    there had a non-finite input.
    """

    lam: float
    ci: tuple[float, float]
    confidence: float
    k_large: float
    k_large_rule: str
    n_runs: int
    n_excluded: int
    method: str


def default_k_large(levels: np.ndarray) -> tuple[float, str]:
    """The paper's own k_break when runs reach it (Eq. 12: alpha = 1 for k >= 7.77),
    else the smallest of the top quarter of the k values (at least one)."""
    kb = paper.EQ12["k_break"]
    if levels.size and levels.max() >= kb:
        return float(levels[levels >= kb].min()), f"k >= the paper's k_break {kb:g}"
    return (
        float(levels[-math.ceil(levels.size / 4)]),
        "top quarter of the k values (no run reaches the paper's k_break)",
    )


def calibrate_lambda(
    k: ArrayLike,
    weight: ArrayLike,
    buoyancy: ArrayLike,
    drag0: ArrayLike,
    *,
    k_large: float | None = None,
    confidence: float = 0.95,
) -> LambdaCalibration:
    """lambda such that alpha = 1 over the runs with k >= ``k_large`` (module docstring).

    Parameters
    ----------
    k : array_like
        Size ratio of each run [-].
    weight : array_like
        Intruder weight m g [N; N per metre of depth in 2D].
    buoyancy : array_like
        Buoyancy F_p, Eq. 6 [same unit].
    drag0 : array_like
        |F_d| at lambda = 0 (Eq. 9-11) [same unit]; runs with a non-finite entry
        (no rise) are left out and counted.
    k_large : float, optional
        Default :func:`default_k_large`.
    confidence : float
        Level of the interval.

    Raises
    ------
    FitError
        If an input is malformed, fewer than 2 runs are usable, or the buoyancy
        alone is short of the weight there (no lambda makes alpha 1).
    """
    kk = as_vector("k", k)
    w = as_vector("weight", weight, kk.size)
    fp = as_vector("buoyancy", buoyancy, kk.size)
    q = as_vector("drag0", drag0, kk.size)
    finite = np.isfinite(np.stack([kk, w, fp, q])).all(axis=0)
    levels = np.unique(kk[finite])
    if levels.size == 0:
        raise FitError("calibrating lambda needs runs with finite inputs; got none")
    if k_large is None:
        k_large, rule = default_k_large(levels)
    else:
        rule = "given"
    use = finite & (kk >= k_large)
    if use.sum() < 2:
        raise FitError(
            f"calibrating lambda needs at least 2 runs with a rise at k >= {k_large:g}; "
            f"got {int(use.sum())}",
            parameter="k_large",
        )
    excess, drag = fp[use] - w[use], q[use]
    if not excess.mean() > 0:
        raise FitError(
            f"at k >= {k_large:g} the buoyancy alone is short of the weight "
            f"(mean F_p - G = {excess.mean():.4g}): no lambda makes alpha 1"
        )
    ratio, (lo, hi) = ratio_of_means_ci(excess, drag, confidence)

    def log10(v: float) -> float:
        return math.log10(v) if v > 0 else -math.inf

    return LambdaCalibration(
        lam=math.log10(ratio),
        ci=(log10(lo), log10(hi) if math.isfinite(hi) else math.inf),
        confidence=confidence,
        k_large=float(k_large),
        k_large_rule=rule,
        n_runs=int(use.sum()),
        n_excluded=int((~finite & (kk >= k_large)).sum()),
        method=LAMBDA_METHOD,
    )
