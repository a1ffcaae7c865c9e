"""fit-alpha: the alpha(k) fit (Eq. 12) of a campaign's sweep runs, with the rise
threshold and, optionally, lambda (Eq. 11) recovered from the runs.

The fits themselves are in :mod:`vibroseg.fitting`; this module gathers their inputs
from the campaign directory and writes ``alpha_fit.json`` (and Fig. 6).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibroseg import paper
from vibroseg.campaign.directory import Campaign
from vibroseg.campaign.spec import ROLE_SWEEP
from vibroseg.errors import FitError
from vibroseg.fitting import alpha_per_k, calibrate_lambda, fit_alpha, rise_threshold
from vibroseg.fitting.alpha import PER_K_METHOD
from vibroseg.records import FitStatus, RiseStatus
from vibroseg.viz import figures as plot

#: Fewer k values with a fitted alpha than this cannot be fitted.
MIN_FIT_K = 3


def climbed(df: pd.DataFrame) -> pd.Series:
    """Runs whose intruder climbed: the rise rule found a climb of at least one small
    diameter with a positive speed, significant or not. With errors that describe the
    scatter between seeds, a single run's speed is often within 2 standard errors of 0
    (``rise_not_significant``); whether intruders rise at a k is a question for its
    seeds together, so the rise threshold counts every climb with U > 0."""
    speed = pd.to_numeric(df["U"], errors="coerce")
    climb = df["rise_status"].map(lambda s: isinstance(s, str) and RiseStatus(s).climbed)
    return climb.astype(bool) & (speed > 0)


def complete_runs(camp: Campaign, role: str) -> pd.DataFrame:
    """The summary rows of the complete runs with ``role``."""
    return camp.complete_runs(role=role).copy()


def run_forces(camp: Campaign, df: pd.DataFrame) -> pd.DataFrame:
    """Per run: the weight ``W`` = m g, ``F_p``, ``F_d``, the lambda ``lam0`` its F_d
    was computed with, and ``drag0`` = |F_d| at lambda = 0 (F_d is proportional to
    10^lambda), from each run's forces.json."""
    rows = []
    for _, row in df.iterrows():
        rec = camp.run(row).forces
        terms, lam0 = rec.forces, _num(rec.forces.lam)
        fd = _num(terms.F_d)
        rows.append(
            {
                "W": -_num(terms.G),
                "F_p": _num(terms.F_p),
                "F_d": fd,
                "lam0": lam0,
                "drag0": abs(fd) * 10.0 ** (-lam0),
                "U": _num(rec.rise.U),
                "nu_max": _num(terms.nu_max),
            }
        )
    return pd.DataFrame(rows, index=df.index)


def net_force(f: pd.DataFrame, lam: float) -> pd.Series:
    """F_p - |F_d| of every run with the drag of Eq. 9-11 at ``lam`` [N/m]; NaN where
    the intruder did not rise (no U, so no drag) or no gradient was measured."""
    return f["F_p"] - f["drag0"] * 10.0**lam


def lambda_record(
    camp: Campaign, df: pd.DataFrame, f: pd.DataFrame, calibrate: bool, confidence: float
) -> dict[str, Any]:
    """The lambda a fit uses: the paper's, or recovered from the runs in closed form."""
    if not calibrate:
        return {"value": paper.LAMBDA, "source": "paper"}
    if f.empty or not np.isfinite(f["drag0"]).any():
        raise FitError(
            f"calibrate_lambda=True needs runs that rose (a drag in forces.json) in {camp.path}",
            parameter="calibrate_lambda",
        )
    cal = calibrate_lambda(df["k"], f["W"], f["F_p"], f["drag0"], confidence=confidence)
    return {"value": cal.lam, "source": "calibrated", **cal.to_dict()}


def fit_campaign(
    directory: str | Path | Campaign,
    *,
    breakpoint: float | None = None,
    calibrate_lambda: bool = False,
    n_boot: int = 1000,
    rng_seed: int = 0,
    confidence: float = 0.95,
    figure: bool = True,
) -> dict[str, Any]:
    """Fit alpha(k) over a campaign's sweep runs; write ``alpha_fit.json`` (and Fig. 6).

    alpha per k is a ratio of means over the seeds with a Fieller interval; the fit
    weighs each k by its precision (:mod:`vibroseg.fitting.alpha`). ``breakpoint``
    fixes k_break (the paper's is 7.77); ``calibrate_lambda`` recovers lambda in
    closed form so that alpha is 1 at large k (:mod:`vibroseg.fitting.calibration`),
    instead of the paper's (:data:`vibroseg.paper.LAMBDA`). The per-run alpha is
    recorded too (``runs``), but never averaged.

    Returns the record written. Raises FitError (after writing it, with status
    and reason) when fewer than ``MIN_FIT_K`` k values can be fitted. A campaign
    with axes besides k is fitted once per group of axis values (:func:`fit_groups`);
    ``directory`` may be a group's handle (:meth:`Campaign.group`).
    """
    camp = directory if isinstance(directory, Campaign) else Campaign(directory)
    if camp.axes and not camp.where:
        return fit_groups(
            camp,
            breakpoint=breakpoint,
            calibrate_lambda=calibrate_lambda,
            n_boot=n_boot,
            rng_seed=rng_seed,
            confidence=confidence,
            figure=figure,
        )
    eq12 = dict(paper.EQ12)
    df = complete_runs(camp, ROLE_SWEEP)
    record: dict[str, Any] = {
        "status": FitStatus.OK,
        "reason": None,
        "n_runs": int(len(df)),
        "paper": {"eq12": eq12, "source": paper.EQ12_SOURCE},
        "options": {
            "breakpoint": breakpoint,
            "calibrate_lambda": calibrate_lambda,
            "n_boot": n_boot,
            "rng_seed": rng_seed,
            "confidence": confidence,
        },
        "lambda": {"value": eq12["lambda"], "source": "paper"},
        "per_k_method": PER_K_METHOD,
    }
    try:
        rt = rise_threshold(
            df["k"],
            climbed(df),
            n_boot=n_boot,
            rng_seed=rng_seed,
            confidence=confidence,
        )
        record["rise_threshold"] = rt.to_dict()
    except FitError as exc:
        record["rise_threshold"] = {"status": FitStatus.UNDEFINED, "reason": str(exc)}
    try:
        f = run_forces(camp, df)
        record["lambda"] = lambda_record(camp, df, f, calibrate_lambda, confidence)
        net = net_force(f, record["lambda"]["value"]) if not f.empty else pd.Series(dtype=float)
        record["runs"] = _run_table(df, f, net)
        table = alpha_per_k(df["k"], f["W"], net, confidence=confidence)
        table["alpha_eq12"] = paper.eq12(table["k"], eq12)
        record["per_k"] = table.to_dict(orient="records")
        n_k = int(((table["net_mean"] > 0) & (table["n_defined"] >= 2)).sum())
        if n_k < MIN_FIT_K:
            raise FitError(
                f"fit-alpha needs alpha at >= {MIN_FIT_K} k values (a positive mean net force "
                f"over >= 2 seeds that rose); got {n_k} ({int(net.notna().sum())} of "
                f"{len(df)} complete runs rose with a measured gradient)"
            )
        k_min = record["rise_threshold"].get("threshold")
        res = fit_alpha(
            df["k"],
            f["W"],
            net,
            df["seed"],
            breakpoint=breakpoint,
            k_min=k_min if k_min is not None and math.isfinite(k_min) else None,
            n_boot=n_boot,
            rng_seed=rng_seed,
            confidence=confidence,
        )
        record["fit"] = res.to_dict()
        table["alpha_fit"] = res.predict(table["k"])
        record["per_k"] = table.to_dict(orient="records")
    except FitError as exc:
        record.update(status=FitStatus.INSUFFICIENT, reason=str(exc))
    path = camp.write_alpha_fit(record)
    if figure:
        fig = camp.path / camp.file_name(Campaign.FIG_ALPHA)  # tagged in a group
        plot.save(plot.alpha_figure(record), fig, tight=True)
    if record["status"] != FitStatus.OK:
        raise FitError(f"{path}: {record['reason']}")
    return record


def _run_table(df: pd.DataFrame, f: pd.DataFrame, net: pd.Series) -> list[dict[str, Any]]:
    """Per run: k, seed, run id, net force and its own alpha (NaN when net <= 0)."""
    alpha = (f["W"] / net).where(net > 0)
    return [
        {"k": k, "seed": s, "run_id": r, "net_force": n, "alpha_run": a}
        for k, s, r, n, a in zip(df["k"], df["seed"], df["run_id"], net, alpha, strict=True)
    ]


def fit_groups(camp: Campaign, **options: Any) -> dict[str, Any]:
    """One :func:`fit_campaign` per group of axis values (``camp.groups()``), each
    written to its group's tagged ``alpha_fit-<values>.json`` (and figure); then
    ``alpha_fit.json`` lists the groups with their status, fit and rise threshold.
    Raises FitError (after writing) when no group could be fitted."""
    groups = []
    for values in camp.groups():
        view = camp.group(values)
        try:
            rec = fit_campaign(view, **options)
        except FitError:
            rec = view.alpha_fit or {"status": FitStatus.INSUFFICIENT, "reason": "no record"}
        groups.append(
            {
                "values": values,
                "file": view.file_name(Campaign.ALPHA_FIT_FILE),
                **{key: rec.get(key) for key in ("status", "reason", "n_runs", "fit")},
                "rise_threshold": rec.get("rise_threshold"),
                "lambda": rec.get("lambda"),
            }
        )
    n_ok = sum(g["status"] == FitStatus.OK for g in groups)
    record = {
        "status": FitStatus.OK if n_ok else FitStatus.INSUFFICIENT,
        "reason": None if n_ok else "no group of axis values could be fitted (see groups)",
        "axes": camp.axes,
        "groups": groups,
        "paper": {"eq12": dict(paper.EQ12), "source": paper.EQ12_SOURCE},
        "options": options,
    }
    path = camp.write_alpha_fit(record)
    if not n_ok:
        raise FitError(f"{path}: {record['reason']}")
    return record


def fit_record(camp: Campaign) -> dict[str, Any] | None:
    """``alpha_fit.json`` when it holds a fit, else None."""
    rec = camp.alpha_fit
    return rec if rec and rec.get("status") == FitStatus.OK and rec.get("fit") else None


def _num(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan
