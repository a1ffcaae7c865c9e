"""Error bars at 16 snapshots per cycle: the paper campaign pooled over k, and the
candidate causes of a short error at k = 6 (issue 10, section 1).

    python scripts/errorbars_paper.py PAPER_CAMPAIGN K6_16 K6_8

PAPER_CAMPAIGN: the paper campaign (``vibroseg sweep --campaign paper``: 16 snapshots per
cycle, 10 s, fast preset); K6_16: 16 seeds at k = 6, 16 snapshots per cycle (the
engine-average study's docs/results/precision-k6/k6avg_e10.toml, whose trajectories equal
those of the same scene without the average); K6_8: 16 seeds at k = 6, 8 snapshots per
cycle (docs/results/precision-k6/k6x16.toml). Nothing is re-simulated: every run is
analysed afresh with today's vibroseg.analysis. Writes paper.md, paper.json,
paper_chi2.csv, paper_runs.csv and candidates.csv into docs/results/errorbars/.

Part 1, the campaign: the first six seeds of every k (seeds 7-12 were being added while
this was written; a run enters only when complete). For each quantity
R = sum_i (x_i - xbar_k)^2 / se_i^2 / (n_k - 1), xbar per k, per k and pooled over k
(sum of the sums over the sum of the degrees of freedom), with the chi2_dof / dof 95 %
range. Runs enter by rule (``SELECTIONS``); the alpha column is the net force
F_p - |F_d| at the campaign's calibrated lambda (alpha per k = G / its mean over seeds).

Part 2, the causes, on the two 16-seed sets at k = 6: the control-variate dp/dy error
recomputed from each run's per-cycle series by each candidate estimator
(``candidates``), the same seeds' estimates at a band fixed at the seeds' mean height,
and with a linear trend in the intruder's height removed; and a synthetic replica
(AR(1) series of each run's length and autocorrelation time) of what the check itself
gives when the estimator's only fault is its small-sample behaviour.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd

import vibroseg
from vibroseg.analysis import analyze
from vibroseg.analysis import balance as bz
from vibroseg.analysis.forces import band_mask, band_slopes
from vibroseg.analysis.profile import per_cycle_means
from vibroseg.analysis.steady import cycle_of_samples
from vibroseg.rundir import RunDir
from vibroseg.stats import fitted_variates_factor, long_run_se

HERE = Path(__file__).resolve().parents[1] / "docs" / "results" / "errorbars"
SEEDS = range(1, 7)
MIN_CYCLES = 20
QUANTITIES = (
    ("dpdy", "dpdy_err"),
    ("dpdy_pressure", "dpdy_pressure_err"),
    ("dpdy_hydrostatic", "dpdy_hydrostatic_err"),
    ("F_p", "F_p_err"),
    ("F_d", "F_d_err"),
    ("nu_max", "nu_max_err"),
    ("U", "U_err"),
    ("net_force_cal", "net_force_cal_err"),
)
#: slug -> rule by which a run enters (slugs name the entries of paper.json)
SELECTIONS = {
    "climbed": "the force window is the rise window (the intruder climbed at least d)",
    "long_above_floor": "climbed, and the window holds >= 20 cycles and the dp/dy band lies "
    "above the floor's reach (both control variates used)",
}


def chi2_range(dof: int) -> tuple[float, float]:
    from scipy import stats

    if dof < 1:
        return math.nan, math.nan
    lo, hi = stats.chi2.ppf([0.025, 0.975], dof) / dof
    return float(lo), float(hi)


def complete_runs(root: Path, seeds=None) -> list[RunDir]:
    out = []
    for p in sorted((root / "runs").iterdir()):
        r = RunDir(p, require_complete=False)
        if not (p / "meta.json").is_file() or not r.is_complete:
            continue  # a run still being made is not touched further
        if seeds is None or r.scene.numerics.seed in seeds:
            out.append(r)
    return sorted(out, key=lambda r: (r.scene.particles.size_ratio, r.scene.numerics.seed))


# ------------------------------------------------------------------ part 1: campaign
def campaign_rows(root: Path) -> tuple[pd.DataFrame, float]:
    lam = json.loads((root / "alpha_fit.json").read_text())["lambda"]["value"]
    rows = []
    for r in complete_runs(root, SEEDS):
        f = analyze(r).forces.to_json()
        pub = r.forces.to_json()  # as published by the campaign
        fw = f["force_window"] or {}
        mb = f["momentum_balance"] or {}
        row = {
            "k": f["k"],
            "seed": r.scene.numerics.seed,
            "run": r.path.name,
            "rise_status": f["rise_status"],
            "window": fw.get("source"),
            "n_cycles": fw.get("n_cycles"),
            "intruder_height": f["intruder_height"],
            "variates": "+".join(mb.get("control_variates") or []),
            "dpdy_err_published": pub.get("dpdy_err"),
        }
        for q, e in QUANTITIES[:-1]:
            row[q], row[e] = f.get(q), f.get(e)
        scale = 10.0 ** (lam - f["lambda"])  # F_d is proportional to 10^lambda
        if f.get("F_p") is not None and f.get("F_d") is not None:
            row["net_force_cal"] = f["F_p"] - abs(f["F_d"]) * scale
            row["net_force_cal_err"] = math.hypot(
                f["F_p_err"] or 0.0, (f["F_d_err"] or 0.0) * scale
            )
        rows.append(row)
    return pd.DataFrame(rows), lam


def selected(df: pd.DataFrame, label: str) -> pd.Series:
    ok = df.window == "rise_window"
    if label == "long_above_floor":
        ok &= (df.n_cycles >= MIN_CYCLES) & df.variates.str.contains("sum_rule")
    return ok


def ratios(df: pd.DataFrame, q: str, e: str, *, trend: bool = False) -> tuple[list[dict], dict]:
    """Per-k and pooled chi2 ratios of ``q`` with errors ``e`` (``trend``: a weighted
    line in the intruder's height removed per k, n_k - 2 degrees of freedom)."""
    per_k, total, dof_total = [], 0.0, 0
    for k, g in df.groupby("k"):
        x = pd.to_numeric(g[q], errors="coerce").to_numpy(float)
        se = pd.to_numeric(g[e], errors="coerce").to_numpy(float)
        y = g.intruder_height.to_numpy(float)
        ok = np.isfinite(x) & np.isfinite(se) & (se > 0)
        n, lost = int(ok.sum()), 2 if trend else 1
        if n <= lost:
            continue
        x, se, y = x[ok], se[ok], y[ok]
        if trend:
            A = np.column_stack([np.ones(n), y]) / se[:, None]
            c, *_ = np.linalg.lstsq(A, x / se, rcond=None)
            s = float((((x - (c[0] + c[1] * y)) / se) ** 2).sum())
        else:
            s = float((((x - x.mean()) / se) ** 2).sum())
        dof = n - lost
        total, dof_total = total + s, dof_total + dof
        lo, hi = chi2_range(dof)
        per_k.append({"k": float(k), "n": n, "dof": dof, "ratio": s / dof, "lo95": lo, "hi95": hi})
    lo, hi = chi2_range(dof_total)
    pooled = {
        "n": sum(p["n"] for p in per_k),
        "dof": dof_total,
        "ratio": total / dof_total if dof_total else math.nan,
        "lo95": lo,
        "hi95": hi,
    }
    return per_k, pooled


# ------------------------------------------------------------------ part 2: causes
def run_series(r: RunDir) -> dict:
    """Today's analysis of ``r`` and the per-cycle series of its force window."""
    a = analyze(r)
    f = a.forces.to_json()
    sc, s = r.scene, r.samples
    cycle = cycle_of_samples(s["t"], sc.period, sc.numerics.samples_per_cycle)
    bal = bz.balance_series(s, a.grid, f["g"], sc.damping.cundall)
    b = a.force_blocks
    return {
        "forces": f,
        "grid": a.grid,
        "P": b.values["P"],
        "sigma_yy": b.values["sigma"][..., 1],
        "hyd": b.values["hydrostatic"],
        "d_above": per_cycle_means(bal.damping_above, cycle, b.cycles),
        "d_total": per_cycle_means(bal.damping_total, cycle, b.cycles),
        "floor": per_cycle_means(bal.floor, cycle, b.cycles),
        "weight": bal.weight,
        "floor_top": sc.vibration.amplitude,
    }


def band_series(z: dict, y_centre: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-cycle P gradient and control variates over the band at ``y_centre``."""
    f, grid = z["forces"], z["grid"]
    sel = band_mask(grid, y_centre, f["D"] / 2 + f["d"])
    W = grid.width
    p = band_slopes(z["P"], grid, sel)
    cv_sum = band_slopes(z["sigma_yy"] - (z["hyd"] - z["d_above"] / W), grid, sel)
    cv_floor = (z["floor"] - z["weight"] + z["d_total"]) / W
    above = bool(grid.edges[:-1][sel].min() >= z["floor_top"] - 1e-12)
    return p, (np.column_stack([cv_sum, cv_floor]) if above else cv_floor[:, None])


def batch_means_se(v: np.ndarray, n_batches: int = 8) -> float:
    b = v.size // n_batches
    if b < 1:
        return math.nan
    return float(v[: b * n_batches].reshape(n_batches, b).mean(axis=1).std(ddof=1)) / math.sqrt(
        n_batches
    )


def geyer_lags(v: np.ndarray) -> int:
    """How many autocorrelation lags (both sides, lag 0 once) Geyer's initial monotone
    sequence of ``v`` sums (vibroseg.stats.autocorrelation_time's rule)."""
    n = v.size
    d = v - v.mean()
    f = np.fft.rfft(d, 2 * n)
    r = np.fft.irfft(f * np.conj(f))[:n]
    r = r / r[0]
    lags = 1
    for m in range(n // 2):
        if r[2 * m] + (r[2 * m + 1] if 2 * m + 1 < n else 0.0) <= 0:
            break
        lags = 2 * (2 * m + 1) + 1
    return lags


def check(x, se) -> dict:
    x, se = np.asarray(x, float), np.asarray(se, float)
    n = x.size
    return {
        "n": n,
        "mean": float(x.mean()),
        "sd_between": float(x.std(ddof=1)),
        "rms_se": float(np.sqrt(np.mean(se**2))),
        "chi2_ratio": float((((x - x.mean()) / se) ** 2).sum() / (n - 1)),
        "var_over_mean_se2": float(x.var(ddof=1) / np.mean(se**2)),
    }


def synthetic_check(n_cycles, taus, *, reps: int = 1000, seed: int = 5) -> dict:
    """The check on replicas of the seeds whose only fault is the estimator's small-sample
    behaviour: each run an AR(1) residual series of its length and autocorrelation time
    (phi = (tau - 1)/(tau + 1)), two variates fitted in-sample, today's error."""
    rng = np.random.default_rng(seed)
    beta = np.array([1.0, 1.0])
    est, se = np.empty((reps, len(n_cycles))), np.empty((reps, len(n_cycles)))
    for i, (n, tau) in enumerate(zip(n_cycles, taus, strict=True)):
        phi = (max(tau, 1.0) - 1.0) / (max(tau, 1.0) + 1.0)
        e = rng.standard_normal((reps, n + 20, 3))
        x = np.zeros_like(e)
        x[:, 0] = e[:, 0]
        for t in range(1, n + 20):
            x[:, t] = phi * x[:, t - 1] + math.sqrt(1 - phi * phi) * e[:, t]
        x = x[:, 20:]
        for r in range(reps):
            _, _, out = bz.control_variate_estimate(x[r, :, :2] @ beta + x[r, :, 2], x[r, :, :2])
            est[r, i], se[r, i] = out["value"], out["err"]
    checks = [check(est[r], se[r]) for r in range(reps)]
    return {
        "reps": reps,
        "chi2_ratio_mean": float(np.mean([c["chi2_ratio"] for c in checks])),
        "var_over_mean_se2_mean": float(np.mean([c["var_over_mean_se2"] for c in checks])),
    }


def candidates(root: Path, label: str) -> tuple[list[dict], dict]:
    runs = complete_runs(root)
    zs = [run_series(r) for r in runs]
    ys = np.array([z["forces"]["intruder_height"] for z in zs])
    series = [band_series(z, y) for z, y in zip(zs, ys, strict=True)]
    y0 = float(ys.mean())
    est: dict[str, list[tuple[float, float]]] = {k: [] for k in CANDIDATES}
    ncyc, taus = [], []
    for i, (z, (p, C)) in enumerate(zip(zs, series, strict=True)):
        f = z["forces"]
        n, m = C.shape
        beta, resid = bz.control_variate_fit(p, C)
        mu, se, tau = long_run_se(resid)
        fac = math.sqrt(fitted_variates_factor(n, m))
        assert math.isclose(mu, f["dpdy_control_variate"], rel_tol=1e-9)
        assert math.isclose(se * fac, f["dpdy_control_variate_err"], rel_tol=1e-9)
        ncyc.append(n)
        taus.append(tau)
        est["published"].append((mu, se))
        est["today"].append((mu, se * fac))
        XX, XY = np.zeros((m, m)), np.zeros(m)
        for j, (p2, C2) in enumerate(series):
            if j != i and C2.shape[1] == m:
                Xc = C2 - C2.mean(axis=0)
                XX += Xc.T @ Xc
                XY += Xc.T @ (p2 - p2.mean())
        r_out = p - C @ np.linalg.solve(XX, XY)
        L = geyer_lags(resid)  # each sample autocovariance is biased by about -var/n
        est["lag_bias"].append((mu, se * fac * math.sqrt(n / max(n - L, 1))))
        est["beta_other_seeds"].append(long_run_se(r_out)[:2])
        est["batch_means_8"].append((mu, batch_means_se(resid)))
        est["plain"].append(long_run_se(p)[:2])
        _, _, fixed = bz.control_variate_estimate(*band_series(z, y0))
        est["fixed_band"].append((fixed["value"], fixed["err"]))
    rows = []
    for name, v in est.items():
        x, se = np.array([a for a, _ in v]), np.array([b for _, b in v])
        rows.append({"set": label, "key": name, "estimator": CANDIDATES[name], **check(x, se)})
    x = np.array([a for a, _ in est["today"]])
    se = np.array([b for _, b in est["today"]])
    A = np.column_stack([np.ones_like(ys), ys]) / se[:, None]
    c, *_ = np.linalg.lstsq(A, x / se, rcond=None)
    resid = x - (c[0] + c[1] * ys)
    n = x.size
    lo, hi = chi2_range(n - 1)
    lo2, hi2 = chi2_range(n - 2)
    info = {
        "set": label,
        "root": str(root),
        "n_runs": n,
        "samples_per_cycle": runs[0].scene.numerics.samples_per_cycle,
        "n_cycles_min": int(min(ncyc)),
        "n_cycles_median": float(np.median(ncyc)),
        "n_cycles_max": int(max(ncyc)),
        "tau_median": float(np.median(taus)),
        "y_mean": y0,
        "y_sd": float(ys.std(ddof=1)),
        "corr_dpdy_y": float(np.corrcoef(x, ys)[0, 1]),
        "slope_dpdy_per_y": float(c[1]),
        "between_from_height": float(abs(c[1]) * ys.std(ddof=1)),
        "trend_removed_chi2_ratio": float(((resid / se) ** 2).sum() / (n - 2)),
        "lo95": lo,
        "hi95": hi,
        "lo95_trend": lo2,
        "hi95_trend": hi2,
        "synthetic": synthetic_check(ncyc, taus),
        "runs": [r.path.name for r in runs],
    }
    return rows, info


#: slug -> the error estimator of the control-variate dp/dy (or the estimate) compared
CANDIDATES = {
    "published": "published: beta fitted in-sample, Geyer's long-run error",
    "today": "today: the same x the fitted-beta factor",
    "lag_bias": "today's x sqrt(n / (n - lags summed)): the mean-centred autocovariances' "
    "bias (not adopted: on white noise it overstates the error)",
    "beta_other_seeds": "beta pooled over the other seeds (out of sample), Geyer",
    "batch_means_8": "beta in-sample, error from 8 batch means",
    "plain": "plain P gradient (no variates), Geyer",
    "fixed_band": "today's, band fixed at the seeds' mean height",
}


# ------------------------------------------------------------------ output
def paper_main(paper: Path, k16: Path, k8: Path) -> None:
    df, lam = campaign_rows(paper)
    df.to_csv(HERE / "paper_runs.csv", index=False, float_format="%.6g")
    table, pooled = [], {}
    pub = df.assign(dpdy_published=df.dpdy, dpdy_err_pub=df.dpdy_err_published)
    for sel in SELECTIONS:
        d = df[selected(df, sel)]
        for q, e in QUANTITIES:
            for trend in (False, True) if sel != "climbed" else (False,):
                name = sel + ("_height_trend_removed" if trend else "")
                per_k, pool = ratios(d, q, e, trend=trend)
                pooled.setdefault(name, {})[q] = pool
                table += [{"selection": name, "quantity": q, **p} for p in per_k]
                table.append({"selection": name, "quantity": q, "k": "pooled", **pool})
        per_k, pool = ratios(pub[selected(df, sel)], "dpdy_published", "dpdy_err_pub")
        pooled.setdefault(sel, {})["dpdy_as_published"] = pool
    pd.DataFrame(table).to_csv(HERE / "paper_chi2.csv", index=False, float_format="%.4g")
    crow, cinfo = [], {}
    for root, label in ((k16, "k6_16"), (k8, "k6_8")):
        rows, info = candidates(root, label)
        crow += rows
        cinfo[label] = info
    pd.DataFrame(crow).to_csv(HERE / "candidates.csv", index=False, float_format="%.4g")
    pkg = Path(vibroseg.__file__).resolve().parent
    commit = subprocess.run(
        ["git", "-C", str(pkg), "rev-parse", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    out = {
        "commit": commit,
        "paper_campaign": str(paper),
        "seeds": list(SEEDS),
        "lambda_calibrated": lam,
        "runs": df.run.tolist(),
        "excluded": {sel: df.loc[~selected(df, sel), "run"].tolist() for sel in SELECTIONS},
        "pooled": pooled,
        "candidates": {label: {r["key"]: r for r in crow if r["set"] == label} for label in cinfo},
        "k6": cinfo,
    }
    (HERE / "paper.json").write_text(json.dumps(out, indent=1, default=float) + "\n")
    write_markdown(out, table, crow)


def write_markdown(out: dict, table: list[dict], crow: list[dict]) -> None:
    L = [
        "# Error bars at 16 snapshots per cycle: the paper campaign and the causes at k = 6",
        "",
        "Regenerate: `python scripts/errorbars_paper.py PAPER_CAMPAIGN K6_16 K6_8` (do not "
        f"edit): the runs of `{out['paper_campaign']}` with seeds {out['seeds'][0]}-{out['seeds'][-1]} "
        "(16 snapshots per cycle, fast preset, 10 s), re-analysed with the analysis at "
        f"commit {out['commit'][:7]}. "
        "R = sum (x - xbar_k)^2 / se^2 / dof, xbar per k; pooled: the sums over k over the "
        "degrees of freedom; the range is chi2_dof/dof at 95 %. `net_force_cal` is "
        f"F_p - |F_d| at the calibrated lambda = {out['lambda_calibrated']:.3f} "
        "(alpha per k = G / its mean).",
        "",
    ]
    for sel, rule in SELECTIONS.items():
        L.append(f"- **{sel}**: {rule}; excluded: {', '.join(out['excluded'][sel]) or 'none'}.")
    L += ["", "## Pooled over k", "", "| selection | quantity | runs | dof | R | 95 % range |"]
    L.append("|---|---|---|---|---|---|")
    for name, qs in out["pooled"].items():
        for q, p in qs.items():
            L.append(
                f"| {name} | {q} | {p['n']} | {p['dof']} | {p['ratio']:.2f} | "
                f"{p['lo95']:.2f}-{p['hi95']:.2f} |"
            )
    L += ["", "## Per k (dp/dy, control variates)", "", "| selection | k | n | R | 95 % range |"]
    L.append("|---|---|---|---|---|")
    for r in table:
        if r["quantity"] == "dpdy" and r["k"] != "pooled":
            L.append(
                f"| {r['selection']} | {r['k']:g} | {r['n']} | {r['ratio']:.2f} | "
                f"{r['lo95']:.2f}-{r['hi95']:.2f} |"
            )
    L += ["", "## The causes at k = 6 (16 seeds each)", ""]
    for label, info in out["k6"].items():
        L.append(
            f"- `{label}` ({info['root']}, {info['samples_per_cycle']} snapshots per cycle): "
            f"windows of {info['n_cycles_min']}-{info['n_cycles_max']} cycles (median "
            f"{info['n_cycles_median']:.0f}), residual tau median {info['tau_median']:.2f}; "
            f"intruder height {info['y_mean']:.4f} +- {info['y_sd']:.4f} m (sd over seeds), "
            f"corr(dp/dy, height) = {info['corr_dpdy_y']:.2f}, slope "
            f"{info['slope_dpdy_per_y']:.3g} Pa/m per m, so {info['between_from_height']:.0f} "
            f"Pa/m of scatter from the height alone; with that line removed R = "
            f"{info['trend_removed_chi2_ratio']:.2f} ({info['lo95_trend']:.2f}-"
            f"{info['hi95_trend']:.2f}). Synthetic replica (AR(1) residuals of the runs' "
            f"lengths and tau, today's error): R = {info['synthetic']['chi2_ratio_mean']:.2f} "
            f"on average, var/mean se^2 = {info['synthetic']['var_over_mean_se2_mean']:.2f}."
        )
    L += ["", "| set | estimator | mean | sd between | rms se | R | var / mean se^2 |"]
    L.append("|---|---|---|---|---|---|---|")
    for r in crow:
        L.append(
            f"| {r['set']} | {r['estimator']} | {r['mean']:.0f} | {r['sd_between']:.0f} | "
            f"{r['rms_se']:.0f} | {r['chi2_ratio']:.2f} | {r['var_over_mean_se2']:.2f} |"
        )
    (HERE / "paper.md").write_text("\n".join(L) + "\n")
    print("\n".join(L))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paper", type=Path, help="the paper campaign")
    ap.add_argument("k16", type=Path, help="16 seeds at k = 6, 16 snapshots per cycle")
    ap.add_argument("k8", type=Path, help="16 seeds at k = 6, 8 snapshots per cycle")
    args = ap.parse_args()
    paper_main(args.paper, args.k16, args.k8)
