"""Publish the paper campaign into docs/results/paper/.

Usage: python scripts/publish_paper.py CAMPAIGN_DIR [--workers 2] [--loadlog F ...]
       python scripts/publish_paper.py --readme-only

CAMPAIGN_DIR is the output of ``vibroseg sweep --campaign paper --out CAMPAIGN_DIR``
(the campaign file is copied into the folder as paper.toml; re-running the sweep with it
reproduces any run exactly: the runs are deterministic given the scene and the seed).
The script re-analyses every complete run with the installed vibroseg (so the published
numbers are the current analysis of the stored samples), rewrites summary.csv, runs
fit-alpha --calibrate-lambda, verify and report, and copies the results, the figures,
the campaign file and the measured wall time (bench/campaign_cost.py's record of the
campaign, kept in the folder as wall_time.json) there; README.md and headline.md are
written from those files. ``--readme-only`` rewrites README.md and headline.md from the
folder's committed files alone (no campaign needed). Nothing there is typed by hand.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pandas as pd

from vibroseg import paper
from vibroseg.analysis import AnalysisOptions, analyze
from vibroseg.campaign import Campaign, packaged
from vibroseg.campaign.report import CLIMBED_HEADER, CLIMBED_LEGEND, ROSE_LEGEND
from vibroseg.fitting import fit_alpha
from vibroseg.fitting.paper_reading import alpha_paper_reading
from vibroseg.rundir import RunDir
from vibroseg.viz.figures import save_profile

ROOT = Path(__file__).resolve().parents[1]
HERE = ROOT / "docs" / "results" / "paper"
#: The README's first line after the title: what regenerates the folder.
REGENERATE = (
    "Regenerate: `vibroseg sweep --campaign paper --out CAMPAIGN_DIR`, then "
    "`python scripts/publish_paper.py CAMPAIGN_DIR` (README.md and headline.md alone, from "
    "the files in this folder: `python scripts/publish_paper.py --readme-only`; do not edit "
    "by hand)."
)
SUMMARY_COLUMNS = ["run_id", "role", "k", "seed", "status", "rise_status", "U", "U_err",
                   "dpdy", "F_p", "F_d", "alpha", "alpha_status", "wall_time_s"]  # fmt: skip


def _analyse(path: str) -> str:
    analysis = analyze(path, AnalysisOptions())
    save_profile(analysis, analysis.write())
    return path


def _vibroseg(*args: str) -> int:
    exe = Path(sys.executable).with_name("vibroseg")
    return subprocess.run([str(exe), *args], check=False).returncode


def _fmt(v, spec=".3f") -> str:
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign", type=Path, nargs="?",
                    help="the paper campaign's directory (vibroseg sweep --campaign paper)")  # fmt: skip
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--readme-only", action="store_true",
                    help="only rewrite README.md and headline.md, from the folder's files")  # fmt: skip
    ap.add_argument("--loadlog", action="append", default=[],
                    help="load-average logs of the campaign's passes (bench/campaign_cost.py)")  # fmt: skip
    args = ap.parse_args()
    if args.readme_only:
        write_readme(json.loads((HERE / Campaign.ALPHA_FIT_FILE).read_text()),
                     pd.read_csv(HERE / Campaign.VERIFY_CSV), pd.read_csv(HERE / "summary.csv"),
                     json.loads((HERE / "wall_time.json").read_text()))  # fmt: skip
        return
    if args.campaign is None:
        ap.error("CAMPAIGN_DIR is required (or --readme-only)")
    camp = Campaign(args.campaign)

    runs = [
        str(p) for p in sorted((args.campaign / "runs").iterdir())
        if RunDir(p, require_complete=False).is_complete
    ]  # fmt: skip
    with ProcessPoolExecutor(args.workers) as pool:
        list(pool.map(_analyse, runs))
    camp.write_summary()
    _vibroseg("fit-alpha", str(args.campaign), "--calibrate-lambda")
    _vibroseg("verify", str(args.campaign), "--no-progress")
    _vibroseg("report", str(args.campaign))
    with tempfile.TemporaryDirectory() as tmp:
        # the cost as bench/campaign_cost.py measures it, written outside bench/results (a
        # publication is not a benchmark); what the README needs is kept in wall_time.json
        subprocess.run(
            [sys.executable, str(ROOT / "bench" / "campaign_cost.py"), str(args.campaign),
             "--name", "paper_campaign", "--results", tmp,
             *[a for f in args.loadlog for a in ("--loadlog", f)]],
            check=True,
        )  # fmt: skip
        cost = json.loads((Path(tmp) / "paper_campaign.json").read_text())

    summary = camp.summary()
    summary[[c for c in SUMMARY_COLUMNS if c in summary.columns]].to_csv(
        HERE / "summary.csv", index=False, float_format="%.6g"
    )
    for name in (Campaign.ALPHA_FIT_FILE, Campaign.VERIFY_CSV, Campaign.VERIFY_MD,
                 Campaign.REPORT_FILE, Campaign.FIG_RISE_CURVES, Campaign.FIG_RISE_WINDOW,
                 Campaign.FIG_ALPHA, Campaign.FIG_SPEED):  # fmt: skip
        src = args.campaign / name
        if src.is_file():
            shutil.copyfile(src, HERE / name)
    k6 = summary[(summary["k"] == 6.0) & (summary["status"] == "complete")].sort_values("seed")
    if not k6.empty:
        shutil.copyfile(args.campaign / k6.iloc[0]["dir"] / "profile.png", HERE / "profile_k6.png")
    shutil.copyfile(packaged.find("paper"), HERE / "paper.toml")
    wall = {
        "wall_time_s": cost["span_s"],
        "engine_s": cost["engine_s_sum"],
        "cpu_s": cost.get("cpu_s_sum"),
        "passes": [{k: p[k] for k in ("runs", "started", "finished", "span_s", "engine_s_sum",
                                      "cpu_s_sum", "load_average_1min")}
                   for p in cost.get("passes", [])],  # fmt: skip
        "machine": cost["machine"],
        "load": "the two cores were shared with other engineers' work: each pass's "
        "load_average_1min (None where no load log was kept)",
        "source": "bench/campaign_cost.py on the campaign (span_s: first run's start to last "
        "run's end, summed over the passes)",
    }
    (HERE / "wall_time.json").write_text(json.dumps(wall, indent=2, sort_keys=True) + "\n")
    write_readme(json.loads((HERE / Campaign.ALPHA_FIT_FILE).read_text()),
                 pd.read_csv(HERE / Campaign.VERIFY_CSV), summary, wall)  # fmt: skip


#: The half-width the issue asks of alpha per k.
TARGET_HALF_WIDTH = 0.03
SEEDS_FOR_NOTE = (
    "*half-width*: of the 95 % interval; *seeds for 0.03*: the climbing seeds that would bring "
    f"it to {TARGET_HALF_WIDTH}, from the spread per seed the interval implies, "
    "sd₁ = half-width · √n / t₀.₉₇₅(n − 1), as (1.96 sd₁ / 0.03)², rounded up (the Student "
    "factor of n seeds becomes the normal one); an unbounded interval: –."
)


def _seeds_for(r: dict) -> tuple[float | None, str]:
    lo, hi = r.get("alpha_lo"), r.get("alpha_hi")
    if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)):
        return None, "–"
    from scipy import stats

    hw, n = (hi - lo) / 2, r["n_defined"]
    if n < 2:
        return hw, "–"
    sd1 = hw * math.sqrt(n) / stats.t.ppf(0.975, n - 1)
    return hw, str(math.ceil((1.96 * sd1 / TARGET_HALF_WIDTH) ** 2))


def _pass_lines(wall: dict) -> list[str]:
    """One line per pass of the campaign (seeds added later run as a second pass)."""
    passes = wall.get("passes") or []
    if len(passes) < 2:
        return []
    out = []
    for i, p in enumerate(passes, 1):
        load = p.get("load_average_1min")
        out.append(
            f"  - pass {i}: {p['runs']} runs, {p['started'][:16]} to {p['finished'][:16]} UTC, "
            f"{p['span_s'] / 60:.1f} min"
            + (f", {p['cpu_s_sum'] / 60:.1f} CPU-min of engine time" if p.get("cpu_s_sum") else "")
            + (f", 1-minute load average {load['mean']:.1f} (max {load['max']:.1f})"
               if load else ", load not logged")  # fmt: skip
        )
    return out


def write_readme(fit: dict, verify: pd.DataFrame, summary: pd.DataFrame, wall: dict) -> None:
    lam = fit["lambda"]
    f = fit.get("fit") or {}
    eq = paper.EQ12
    complete = summary[summary["status"] == "complete"]
    lines = [
        "# The paper's campaign, run",
        "",
        REGENERATE,
        "",
        f"- campaign: `paper.toml` ({len(summary)} runs, {len(complete)} complete; "
        f"{int((complete['rise_status'] == 'rose').sum())} rose)",
        f"- wall time: {_fmt(wall.get('wall_time_s'), '.0f')} s on {wall['machine'].get('nproc')} cores, {wall['machine'].get('cpu_model', '')} "
        f"(`wall_time.json`; summed engine time {_fmt(wall.get('engine_s'), '.0f')} s)",
        *_pass_lines(wall),
        f"- λ: {_fmt(lam['value'])} ({lam['source']}), 95 % interval "
        f"[{_fmt((lam.get('ci') or [None])[0])}, {_fmt((lam.get('ci') or [None, None])[1])}]; "
        f"the paper's {paper.LAMBDA:g}",
    ]
    if f:
        lines += [
            f"- fit: α = 1 + a (k − k_break) below k_break: a = {_fmt(f['a'], '.4f')} "
            f"[{_fmt(f['a_ci'][0], '.4f')}, {_fmt(f['a_ci'][1], '.4f')}], k_break = "
            f"{_fmt(f['k_break'], '.2f')} [{_fmt(f['k_break_ci'][0], '.2f')}, "
            f"{_fmt(f['k_break_ci'][1], '.2f')}]; the paper's a = {eq['slope']}, "
            f"k_break = {eq['k_break']}",
            f"- fit quality: χ² = {_fmt(f['chi2'], '.1f')} over {f['dof']} degrees of freedom; "
            f"intervals: {f['interval_note']}",
        ]
        runs = pd.DataFrame(fit["runs"])
        weight = runs["k"].map({r["k"]: r["weight"] for r in fit["per_k"]})
        fixed = fit_alpha(runs["k"], weight, runs["net_force"], breakpoint=eq["k_break"],
                          n_boot=f["n_boot"], rng_seed=f["rng_seed"])  # fmt: skip
        lines.append(
            f"- with k_break fixed at the paper's {eq['k_break']}: a = {fixed.a:.4f} "
            f"[{fixed.a_ci[0]:.4f}, {fixed.a_ci[1]:.4f}], χ² = {fixed.chi2:.1f} over "
            f"{fixed.dof} degrees of freedom"
            + ("; the free k_break ran to the end of its search range" if f["breakpoint_at_bound"] else "")
        )
    else:
        lines.append(f"- no fit: {fit.get('reason')}")
    lines += ["", "## α per k (fitted k)", "",
              f"| k | {CLIMBED_HEADER} | α | 95 % interval | half-width | seeds for 0.03 | our fit | Eq. 12 |",
              "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in fit.get("per_k") or []:
        hw, need = _seeds_for(r)
        lines.append(
            f"| {r['k']:g} | {r['n_defined']}/{r['n']} | {_fmt(r['alpha'])} | "
            f"[{_fmt(r['alpha_lo'])}, {_fmt(r['alpha_hi'])}] | {_fmt(hw)} | {need} | "
            f"{_fmt(r.get('alpha_fit'))} | {_fmt(r.get('alpha_eq12'))} |"
        )
    lines += ["", SEEDS_FOR_NOTE]
    lines += ["", "## Held-out k (cf. Table 2)", "",
              f"| k | {CLIMBED_HEADER} | v (m/s) | α_r measured | 95 % interval | α_p our fit | paper α_r | paper α_r from our v |",
              "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in verify.to_dict(orient="records"):
        from_v = float(alpha_paper_reading(r["k"], r["v"])) if math.isfinite(r["v"]) else math.nan
        lines.append(
            f"| {r['k']:g} | {_fmt(r['n_defined'], '.0f')}/{_fmt(r['n_runs'], '.0f')} | "
            f"{_fmt(r['v'], '.4f')} | {_fmt(r['alpha_r'])} | [{_fmt(r['alpha_r_lo'])}, "
            f"{_fmt(r['alpha_r_hi'])}] | {_fmt(r['alpha_p'])} | {_fmt(r['paper_alpha_r'])} | "
            f"{_fmt(from_v)} |"
        )
    lines += ["", CLIMBED_LEGEND, "", ROSE_LEGEND]  # the words of both tables, as report.md
    per_k = pd.DataFrame(fit.get("per_k") or [])
    if not per_k.empty:
        low = per_k[(per_k["k"] <= 6.5) & (per_k["alpha_se"] > 0)]
        w = 1 / low["alpha_se"] ** 2
        flat, flat_se = (w * low["alpha"]).sum() / w.sum(), w.sum() ** -0.5
        inside = ((verify["alpha_p"] >= verify["alpha_r_lo"]) & (verify["alpha_p"] <= verify["alpha_r_hi"]))
        lower = (verify["alpha_r"] < verify["paper_alpha_r"]).sum()
        from_v = pd.Series(alpha_paper_reading(verify["k"], verify["v"]))
        rho_g = paper.TABLE1["density_small"][0] * 9.81
        q = (pd.to_numeric(complete["dpdy"], errors="coerce") / rho_g).quantile([0.25, 0.5, 0.75])
        lines += [
            "",
            "## What agrees and what does not",
            "",
            f"- **Shape of α(k).** From k = {low['k'].min():g} to {low['k'].max():g} our α is nearly "
            f"flat, {low['alpha'].min():.3f} to {low['alpha'].max():.3f} (precision-weighted mean "
            f"{flat:.3f} ± {flat_se:.3f}), against "
            f"Eq. 12's rise from {paper.eq12(low['k'].min()):.3f} to {paper.eq12(low['k'].max()):.3f}. "
            "Above, α climbs towards 1 at k = 8, where λ is calibrated to make it 1. A hinge "
            f"α = 1 + a (k − k_break) fits this poorly (χ² {_fmt(f.get('chi2'), '.1f')} over "
            f"{f.get('dof')} degrees of freedom).",
            f"- **Held-out k.** Our fit's α_p falls inside the measured α_r's 95 % interval at "
            f"{int(inside.sum())} of {len(verify)} held-out k.",
            f"- **Table 2.** Our α_r is below the paper's at {int(lower)} of {len(verify)} held-out k. "
            "Computed the paper's way (one constant gradient, λ = 0.18) from our own rise speeds "
            f"(last column), α is {from_v.min():.2f} to {from_v.max():.2f}: the reading, more "
            "than the beds, separates the paper's α from ours (docs/paper-reading.md).",
            f"- **The gradient.** dp/dy at the intruder over the {len(complete)} runs: median "
            f"{q[0.5]:.2f} ρ_s g, half of the runs between {q[0.25]:.2f} and {q[0.75]:.2f} ρ_s g; "
            "the paper's Table 2 implies one constant 1.10 ρ_s g (docs/results/paper-reading/).",
            f"- **λ.** Calibrated from our runs at k = 8: {_fmt(lam['value'])}; the paper's 0.18 "
            "would make the drag exceed the buoyancy at large k.",
            "- **Single runs.** With rise-speed errors that describe the scatter between seeds, "
            f"only {int((complete['rise_status'] == 'rose').sum())} of {len(complete)} runs have a "
            "rise speed more than 2 standard errors from 0 on their own; α per k is a ratio of "
            "means over every seed that climbed, so it does not need them to.",
        ]
    half = [r for r in fit.get("per_k") or [] if math.isfinite(r.get("alpha_hi") or math.nan)]
    widths = [(r["alpha_hi"] - r["alpha_lo"]) / 2 for r in half]
    lines += [
        "",
        "The last column is α computed the way the paper's Table 2 implies it was "
        "(one constant gradient for every k; docs/paper-reading.md) from our measured v.",
        "",
        f"Interval half-widths of α per k: {_fmt(min(widths) if widths else None)} to "
        f"{_fmt(max(widths) if widths else None)} (target 0.03).",
        "",
        "![Fig. 6](fig6_alpha.png)",
        "",
        "![Fig. 3](fig3_rise_curves.png) ![Fig. 4](fig4_rise_window.png)",
        "",
        "![profile at k = 6](profile_k6.png)",
    ]
    (HERE / "README.md").write_text("\n".join(lines) + "\n")
    # the headline the project README includes (<!-- include: docs/results/paper/headline.md -->)
    head = lines[lines.index("## α per k (fitted k)") + 2 :]
    head = [ln for ln in head if not ln.startswith("![")]
    bullets = lines[4 : lines.index("## α per k (fitted k)") - 1]
    (HERE / "headline.md").write_text("\n".join(bullets + [""] + head).rstrip() + "\n")


if __name__ == "__main__":
    main()
