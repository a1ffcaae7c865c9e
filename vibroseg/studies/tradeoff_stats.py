"""The statistics of a tradeoff study: a metric as a mean over seeds, alpha at a fixed
lambda as a ratio of means, the Pareto front (docs/tradeoff.md).

With ``lambda`` set in a study's ``[tradeoff]`` table, the metric ``alpha`` of a setting
is not a mean of per-run alphas but, as in ``fit-alpha`` (:mod:`vibroseg.fitting.alpha`),
a ratio of means over its seeds, alpha = sum W / sum N with W = m g and
N = F_p - |F_d(lambda)| = F_p - 10^lambda |F_d(lambda = 0)|, every seed whose intruder
rose included (also those whose own N is not positive), with its Fieller interval
(:func:`vibroseg.fitting.alpha.alpha_per_k`).

A setting s is compared with the reference r through the ratio
alpha_s / alpha_r = (W_s / W_r) (mean N_r / mean N_s), whose Fieller interval for two
independent samples (:func:`vibroseg.stats.ratio_of_independent_means_ci`)
gives the relative error and its (asymmetric) interval; the difference
alpha_s - alpha_r is the reference's alpha times the relative error, and its interval
the reference's alpha times the relative error's (the reference alpha's own
uncertainty enters through N_r). The relative error is significant when its interval
excludes 0, which is, but for the degrees of freedom, Welch's test of mean N_s - mean N_r.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vibroseg.fitting.alpha import alpha_per_k
from vibroseg.records import Forces
from vibroseg.stats import diff_ci, mean_ci, ratio_of_independent_means_ci

#: Per-run columns derived from forces.json (runs.csv).
FORCE_COLUMNS = ("W", "F_p", "F_d0", "G", "net", "alpha_run")


def run_forces(forces: Forces | None, lam: float | None) -> dict[str, float | None]:
    """Per run, from its analysis record (None: not analysed): ``W`` = m g [N/m],
    ``F_p``, ``F_d0`` = |F_d(lambda = 0)| (F_d is proportional to 10^lambda), ``G`` =
    m g as a magnitude, ``net`` = F_p - 10^lam F_d0 and the run's own ``alpha_run`` =
    W / net (None when net <= 0, or without ``lam``). None where the record has no value."""

    def num(v: float | None) -> float | None:
        return float(v) if isinstance(v, int | float) and math.isfinite(v) else None

    t = forces.forces if forces is not None else None
    g, fp, fd, lam0 = (
        (num(t.G), num(t.F_p), num(t.F_d), num(t.lam)) if t else (None, None, None, None)
    )
    w = abs(g) if g is not None else None
    fd0 = abs(fd) * 10.0 ** (-lam0) if fd is not None and lam0 is not None else None
    net = fp - 10.0**lam * fd0 if fp is not None and fd0 is not None and lam is not None else None
    alpha = w / net if w is not None and net is not None and net > 0 else None
    return {"W": w, "F_p": fp, "F_d0": fd0, "G": w, "net": net, "alpha_run": alpha}


def _column(rows: list[dict[str, Any]], key: str) -> np.ndarray:
    return np.array([np.nan if r.get(key) is None else float(r[key]) for r in rows])


def alpha_estimate(rows: list[dict[str, Any]], confidence: float) -> dict[str, float]:
    """alpha of one setting from its per-run ``W`` and ``net``: ``alpha``, its Fieller
    interval ``lo``, ``hi`` (hi inf when the net force's interval reaches 0), ``n``
    (runs with a net force), the mean net force and its standard error."""
    w, net = _column(rows, "W"), _column(rows, "net")
    if not np.isfinite(net).any():
        nan = math.nan
        return {"alpha": nan, "lo": nan, "hi": nan, "n": 0, "net_mean": nan, "net_se": nan}
    t = alpha_per_k(np.zeros(w.size), w, net, confidence=confidence).iloc[0]
    return {
        "alpha": float(t["alpha"]), "lo": float(t["alpha_lo"]), "hi": float(t["alpha_hi"]),
        "n": int(t["n_defined"]), "net_mean": float(t["net_mean"]), "net_se": float(t["net_se"]),
    }  # fmt: skip


def alpha_comparison(
    mine: list[dict[str, Any]], ref: list[dict[str, Any]], confidence: float, tolerance: float
) -> dict[str, Any]:
    """The tradeoff-table fields of metric ``alpha`` for a setting's runs ``mine``
    against the reference's ``ref`` (module docstring)."""
    a, b = alpha_estimate(mine, confidence), alpha_estimate(ref, confidence)
    net_a, net_b = _column(mine, "net"), _column(ref, "net")
    ratio, (r_lo, r_hi) = ratio_of_independent_means_ci(net_b, net_a, confidence)
    w_a, w_b = np.nanmean(_column(mine, "W")), np.nanmean(_column(ref, "W"))
    scale = float(w_a / w_b) if np.isfinite(w_a) and np.isfinite(w_b) and w_b else math.nan
    if not (a["net_mean"] > 0 and b["net_mean"] > 0):
        ratio = r_lo = r_hi = math.nan  # no alpha on one side
    rel, rel_lo, rel_hi = scale * ratio - 1.0, scale * r_lo - 1.0, scale * r_hi - 1.0
    half = (rel_hi - rel_lo) / 2.0
    sd = float(np.nanstd(net_b, ddof=1)) if np.isfinite(net_b).sum() >= 2 else math.nan
    need = 2 * (1.96 * sd / (tolerance * abs(b["net_mean"]))) ** 2 if b["net_mean"] else math.nan
    within_ref = bool(
        np.isfinite(a["alpha"]) and np.isfinite(b["lo"]) and b["lo"] <= a["alpha"] <= b["hi"]
    )
    ci = (a["hi"] - a["lo"]) / 2.0
    ref_ci = (b["hi"] - b["lo"]) / 2.0
    ra = b["alpha"]
    return {
        "n": a["n"], "n_ref": b["n"], "mean": a["alpha"], "ci": ci, "lo": a["lo"],
        "hi": a["hi"], "ref_mean": ra, "ref_ci": ref_ci, "ref_lo": b["lo"], "ref_hi": b["hi"],
        "diff": ra * rel, "diff_ci": ra * half, "rel_error": rel, "rel_error_ci": half,
        "rel_lo": rel_lo, "rel_hi": rel_hi,
        "significant": bool(np.isfinite(rel_lo) and (rel_lo > 0 or rel_hi < 0)),
        "within_tolerance": bool(np.isfinite(rel) and abs(rel) <= tolerance),
        "within_ref_ci": within_ref,
        "seeds_needed": math.ceil(need) if np.isfinite(need) else None,
    }  # fmt: skip


def mean_comparison(a: np.ndarray, b: np.ndarray, tolerance: float) -> dict[str, Any]:
    """The tradeoff-table fields of a metric compared as a mean over seeds: Student-t
    intervals, Welch's of the difference; ``seeds_needed`` = 2 (1.96 sd / (tol |mean|))^2
    from the reference's spread."""
    m, ci, n = mean_ci(a)
    rm, rci, rn = mean_ci(b)
    d, dci = diff_ci(a, b)
    scale = abs(rm) if rm else float("nan")
    sd = float(np.nanstd(b, ddof=1)) if rn >= 2 else float("nan")
    need = 2 * (1.96 * sd / (tolerance * scale)) ** 2
    rel, rel_ci = d / scale, dci / scale
    return {
        "n": n, "n_ref": rn, "mean": m, "ci": ci, "lo": m - ci, "hi": m + ci, "ref_mean": rm,
        "ref_ci": rci, "ref_lo": rm - rci, "ref_hi": rm + rci, "diff": d, "diff_ci": dci,
        "rel_error": rel, "rel_error_ci": rel_ci, "rel_lo": rel - rel_ci,
        "rel_hi": rel + rel_ci, "significant": bool(np.isfinite(dci) and abs(d) > dci),
        "within_tolerance": bool(np.isfinite(rel) and abs(rel) <= tolerance),
        "within_ref_ci": bool(np.isfinite(rci) and abs(m - rm) <= rci),
        "seeds_needed": math.ceil(need) if np.isfinite(need) else None,
    }  # fmt: skip


def pareto_front(cost: np.ndarray, error: np.ndarray) -> np.ndarray:
    """Boolean mask of the points no other point beats on both cost and error
    (lower is better; NaN points are never on the front)."""
    cost, error = np.asarray(cost, float), np.asarray(error, float)
    ok = np.isfinite(cost) & np.isfinite(error)
    front = np.zeros(cost.size, dtype=bool)
    for i in np.flatnonzero(ok):
        dominated = (
            ok & (cost <= cost[i]) & (error <= error[i]) & ((cost < cost[i]) | (error < error[i]))
        )
        front[i] = not dominated.any()
    return front
