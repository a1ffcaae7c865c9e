"""Re-analyse the 16 seeds of the paper's bed at k = 6 and check the error bars.

Usage: python scripts/errorbars.py CAMPAIGN_DIR
    CAMPAIGN_DIR: ``vibroseg sweep --campaign docs/results/precision-k6/k6x16.toml --out
    CAMPAIGN_DIR`` (16 seeds at k = 6, 8 snapshots per cycle). Writes chi2.csv, per_run.csv
    and README.md into docs/results/errorbars/. The 16-snapshot checks of the same folder
    (paper.md, paper.json, paper_chi2.csv, paper_runs.csv, candidates.csv) are
    scripts/errorbars_paper.py's.

The runs are NOT re-simulated: each run directory is analysed afresh (vibroseg.analysis)
under the force-window rules and dp/dy estimators below, and for every reported quantity
the ratio  chi2/(n-1) = sum_i (x_i - xbar)^2 / se_i^2 / (n - 1)  is written to chi2.csv,
with its 95 % range for n values (chi2_{n-1} quantiles / (n - 1)); README.md is the same
table in Markdown. The runs hold 8 snapshots per cycle (fast preset, dt = 1e-5 s, 10 s).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd

from vibroseg.analysis import AnalysisOptions, analyze

HERE = Path(__file__).resolve().parents[1] / "docs" / "results" / "errorbars"
#: The README's first line after the title (the campaign's own name is added).
REGENERATE = (
    "Regenerate: `vibroseg sweep --campaign docs/results/precision-k6/k6x16.toml --out "
    "CAMPAIGN_DIR`, then `python scripts/errorbars.py CAMPAIGN_DIR`"
)
QUANTITIES = (
    ("U", "U_err"),
    ("dpdy_pressure", "dpdy_pressure_err"),
    ("dpdy_hydrostatic", "dpdy_hydrostatic_err"),
    ("dpdy_control_variate", "dpdy_control_variate_err"),
    ("F_p", "F_p_err"),
    ("F_d", "F_d_err"),
    ("nu_max", "nu_max_err"),
    ("net_force", "net_force_err"),
    ("alpha_eq", "alpha_eq_err"),
)
VARIANTS = {
    "rise window, control variate": AnalysisOptions(),
    "rise window, plain P gradient": AnalysisOptions(gradient_estimator="plain"),
    "rise-and-steady window, plain": AnalysisOptions(
        force_window_rule="rise-and-steady", gradient_estimator="plain"
    ),
}


def chi2_ratio(x: np.ndarray, se: np.ndarray) -> tuple[float, int]:
    ok = np.isfinite(x) & np.isfinite(se) & (se > 0)
    n = int(ok.sum())
    if n < 2:
        return math.nan, n
    return float((((x[ok] - x[ok].mean()) / se[ok]) ** 2).sum() / (n - 1)), n


def main(campaign: Path) -> None:
    from scipy import stats

    runs = sorted(p for p in (campaign / "runs").iterdir() if (p / "meta.json").is_file())
    rows = []
    per_run = []
    for label, opt in VARIANTS.items():
        forces = [analyze(r, opt).forces.to_json() for r in runs]
        for r, f in zip(runs, forces, strict=True):
            per_run.append(
                {"variant": label, "run": r.name, **{q: f.get(q) for q, _ in QUANTITIES}}
            )
        for q, e in QUANTITIES:
            x = np.array([np.nan if f.get(q) is None else f[q] for f in forces], float)
            se = np.array([np.nan if f.get(e) is None else f[e] for f in forces], float)
            ratio, n = chi2_ratio(x, se)
            lo, hi = (stats.chi2.ppf([0.025, 0.975], n - 1) / (n - 1)) if n > 1 else (math.nan,) * 2
            ok = np.isfinite(x) & np.isfinite(se)
            rows.append(
                {
                    "variant": label,
                    "quantity": q,
                    "n": n,
                    "mean": float(np.mean(x[ok])) if n else math.nan,
                    "sd_between_seeds": float(np.std(x[ok], ddof=1)) if n > 1 else math.nan,
                    "rms_se": float(np.sqrt(np.mean(se[ok] ** 2))) if n else math.nan,
                    "chi2_ratio": ratio,
                    "lo95": float(lo),
                    "hi95": float(hi),
                    "consistent": bool(lo <= ratio <= hi) if n > 1 else False,
                }
            )
    df = pd.DataFrame(rows)
    df.to_csv(HERE / "chi2.csv", index=False, float_format="%.6g")
    pd.DataFrame(per_run).to_csv(HERE / "per_run.csv", index=False, float_format="%.6g")
    lines = [
        "# Error bars against the scatter between seeds: the paper's bed at k = 6",
        "",
        f"{REGENERATE} (here: the {len(runs)} runs of `{campaign.name}`, fast preset, "
        "dt = 1e-5 s, 10 s, **8 snapshots per cycle**, re-analysed, not re-simulated).",
        "chi2/(n-1) = sum (x_i - xbar)^2 / se_i^2 / (n - 1) is 1 when the per-run standard "
        "errors describe the scatter between seeds; `lo95`-`hi95` is the 95 % range of "
        "chi2_{n-1}/(n-1) for n independent Gaussian runs. n < 16: the quantity is "
        "undefined in some runs.",
        "",
        "| variant | quantity | n | mean | sd between seeds | rms se | chi2/(n-1) | 95 % range |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['variant']} | {r['quantity']} | {r['n']} | {r['mean']:.4g} | "
            f"{r['sd_between_seeds']:.3g} | {r['rms_se']:.3g} | {r['chi2_ratio']:.2f} | "
            f"{r['lo95']:.2f}-{r['hi95']:.2f} |"
        )
    (HERE / "README.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign", type=Path, help="the 16 seeds at k = 6 (k6x16.toml)")
    main(ap.parse_args().campaign)
