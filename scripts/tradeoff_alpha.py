"""The speed-against-accuracy study at the level of alpha (issue 10, section 3), published.

    python scripts/tradeoff_alpha.py STUDY_DIR LAUNCH_DIR

Runs (resumably: finished runs are found by their run ids and kept) the study of
``tradeoff_alpha.toml`` in docs/results/tradeoff-alpha/ (a copy of
vibroseg/campaign/packaged/tradeoff_alpha.toml) into STUDY_DIR with
``vibroseg.studies.tradeoff``, then writes into docs/results/tradeoff-alpha/:

- ``runs.csv``, ``tradeoff.csv``, ``tradeoff.json``, ``tradeoff.png``: the study's own
  outputs (one row per run; one row per setting and metric; the recommendation; relative
  error against CPU cost, one panel per metric);
- ``alpha.png``: alpha's relative error with its 95 % interval against the CPU seconds of
  the estimate (all six seeds);
- ``table.md``: the comparison, included in docs/tradeoff.md;
- ``study.json``: commits, measured wall and CPU time with the load average over the runs,
  the seeds the reference would need, and the decision;
- ``load.csv``: the load average logged every 30 s while the runs ran (LAUNCH_DIR/load.log);
- ``README.md``: the command and this list.

The engine runs were started with ``vibroseg tradeoff --campaign launch.toml --workers 2``
(the scene settings of tradeoff_alpha.toml, identical scenes and run ids; copied here) from
a frozen worktree at ENGINE_COMMIT under ``nice -n 10``; 14 minutes later, with the load
average at 12, a second launcher (``docs/results/tradeoff-alpha/launch2.py`` at commit
aa40618, in git history) started the four scene settings besides the reference with 2 more
workers (the same ``sweep`` calls), so that all would end before the paper campaign's
00:30 UTC window. LAUNCH_DIR holds the logs, start time and load log (``load.log``).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd

import vibroseg
from vibroseg.analysis import analyze
from vibroseg.campaign import Campaign
from vibroseg.rundir import RunDir
from vibroseg.stats import t_quantile
from vibroseg.studies.tradeoff import (
    REFERENCE,
    SETTINGS_DIR,
    load_tradeoff,
    run_study,
    write_results,
)
from vibroseg.viz import figures as plot
from vibroseg.viz.figures import save_profile

ROOT = Path(__file__).resolve().parents[1]
HERE = ROOT / "docs" / "results" / "tradeoff-alpha"
CAMPAIGN = HERE / "tradeoff_alpha.toml"
#: The commit the engine runs were made at (the frozen worktree of the launch).
ENGINE_COMMIT = "6be5a21a8b50a45a4ecc65cb0421d38646809022"
TOLERANCES = (0.05, 0.10)


def readme_md() -> str:
    """The folder's README: the command that regenerates it and what each file holds."""
    return "\n".join(
        [
            "# The speed-against-accuracy study at the level of alpha",
            "",
            "Regenerate: `python scripts/tradeoff_alpha.py STUDY_DIR LAUNCH_DIR` (the runs of "
            "`tradeoff_alpha.toml` into STUDY_DIR, made or resumed; LAUNCH_DIR holds the "
            "launch's `load.log`; do not edit by hand). The comparison is in docs/tradeoff.md, "
            '"At the level of α".',
            "",
            "- `runs.csv`, `tradeoff.csv`, `tradeoff.json`, `tradeoff.png`: the study's own "
            "outputs (one row per run; one row per setting and metric; the recommendation; "
            "relative error against CPU cost, one panel per metric);",
            "- `alpha.png`: alpha's relative error with its 95 % interval against the CPU "
            "seconds of the estimate (all six seeds);",
            "- `table.md`: the comparison, included in docs/tradeoff.md;",
            "- `study.json`: commits, measured wall and CPU time with the load average over "
            "the runs, the seeds the reference would need, and the decision;",
            "- `load.csv`: the load average logged every 30 s while the runs ran;",
            "- `tradeoff_alpha.toml`, `launch.toml`: the study file and the one the engine runs "
            "were launched with (the same scenes and run ids).",
            "",
        ]
    )


def git(*args: str) -> str:
    src = Path(vibroseg.__file__).resolve().parents[1]
    return subprocess.run(["git", "-C", str(src), *args], capture_output=True, text=True).stdout


def fmt(v: float, digits: int = 3) -> str:
    if v is None or not np.isfinite(v):
        return "∞" if v == math.inf else "–"
    return f"{v:.{digits}g}".replace("-", "−")


def pct(v: float) -> str:
    return "–" if v is None or not np.isfinite(v) else f"{v * 100:+.0f} %".replace("-", "−")


def interval(lo: float, hi: float, scale: float = 1.0, p: bool = False) -> str:
    if not np.isfinite(lo):
        return ""
    f = pct if p else fmt
    return f"[{f(lo * scale)}, {f(hi * scale) if np.isfinite(hi) else '∞'}]"


def ceil(v: float) -> int | None:
    return math.ceil(v) if np.isfinite(v) else None


def seeds_for_half_width(sd: float, mean: float, tol: float) -> int:
    """Fewest seeds n with t_{n-1} sd / sqrt(n) <= tol |mean| (a 95 % half-width of the
    mean net force, hence about of alpha, within ``tol``)."""
    if not (np.isfinite(sd) and np.isfinite(mean)):
        return -1
    for n in range(2, 100000):
        if float(t_quantile(0.95, n - 1)) * sd / math.sqrt(n) <= tol * abs(mean):
            return n
    return -1


def table_md(table: list[dict], rows: pd.DataFrame) -> str:
    by = {(r["setting"], r["metric"]): r for r in table}
    names = list(dict.fromkeys(r["setting"] for r in table))
    out = [
        "Generated by `python scripts/tradeoff_alpha.py STUDY_DIR LAUNCH_DIR` from "
        "`tradeoff.csv` (k = 6, "
        "6 seeds per setting, 10 s of vibration, 16 snapshots per cycle, λ = −0.346 fixed). "
        "α = Σ m g / Σ (F_p − 10^λ |F_d(λ=0)|) over the seeds with its Fieller 95 % interval; "
        "the relative error is α_setting / α_reference − 1 with the Fieller interval of the "
        "ratio of the two mean net forces (independent seeds); *in ref. CI*: the setting's α "
        "lies inside the reference's interval; *sig.*: the relative error's interval excludes "
        "0. CPU s: engine-thread CPU seconds of the six runs (the truncated rows: the share "
        "of the dt = 1e-5 s runs' CPU time up to the cut, in proportion to simulated time). "
        "F_p, |F_d(λ=0)|, dp/dy: mean relative difference ± Welch 95 % half-width.",
        "",
        "| setting | runs ok | CPU s | speed-up | α [95 %] | α rel. error [95 %] | in ref. CI "
        "| sig. | F_p | abs F_d(λ=0) | dp/dy | U |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name in names:
        a = by[(name, "alpha")]
        sub = rows[rows["setting"] == name]
        ok = int((sub["status"] == "complete").sum())

        def rel(metric: str, name: str = name) -> str:
            r = by.get((name, metric))
            if r is None or not np.isfinite(r["rel_error"]):
                return "–"
            txt = f"{pct(r['rel_error'])} ± {abs(r['rel_error_ci']) * 100:.0f} %"
            return f"**{txt}**" if r["significant"] else txt

        rel_a = pct(a["rel_error"]) + " " + interval(a["rel_lo"], a["rel_hi"], p=True)
        out.append(
            f"| {name} | {ok}/{len(sub)} | {a['cost_s']:.0f} | {a['speedup']:.1f} | "
            f"{fmt(a['mean'])} {interval(a['lo'], a['hi'])} | "
            f"{'**' + rel_a + '**' if a['significant'] else rel_a} | "
            f"{'yes' if a['within_ref_ci'] else 'no'} | {'yes' if a['significant'] else 'no'} | "
            f"{rel('F_p')} | {rel('F_d0')} | {rel('dpdy')} | {rel('U')} |"
        )
    return "\n".join(out) + "\n"


def cost_of(table: list[dict], setting: str) -> float:
    """CPU seconds of a setting's estimate (all its seeds)."""
    return next(r["cost_s"] for r in table if r["setting"] == setting and r["metric"] == "alpha")


def paper_k6() -> dict:
    """alpha at k = 6 of the paper campaign (docs/results/paper/alpha_fit.json): the same
    scene as the dt = 1e-5 s setting (preset fast, 10 s, 16 snapshots per cycle, seeds
    1-6; the same run ids), so the same alpha when the engine and analysis agree."""
    fit = json.loads((ROOT / "docs/results/paper/alpha_fit.json").read_text())
    row = next(r for r in fit["per_k"] if r["k"] == 6.0)
    return {k: row[k] for k in ("alpha", "alpha_lo", "alpha_hi", "n", "n_defined")}


def load_summary(launch: Path, t0: datetime, t1: datetime) -> tuple[pd.DataFrame, dict]:
    rows = []
    for line in (launch / "load.log").read_text().splitlines():
        stamp, l1, l5, l15, *_ = line.split()
        rows.append({"utc": stamp, "load1": float(l1), "load5": float(l5), "load15": float(l15)})
    df = pd.DataFrame(rows)
    when = pd.to_datetime(df["utc"])
    sel = df[(when >= pd.Timestamp(t0)) & (when <= pd.Timestamp(t1))]
    return df, {
        "load1_mean": float(sel["load1"].mean()),
        "load1_max": float(sel["load1"].max()),
        "n_readings": int(len(sel)),
        "note": "1-minute load average of the 2-core machine every 30 s while the runs ran",
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study_dir", help="the study's runs (created or resumed)")
    ap.add_argument("launch_dir", help="the launch's logs: load.log")
    ap.add_argument("--campaign", default=str(CAMPAIGN), help="(a dry run: a tiny study)")
    ap.add_argument("--out", default=str(HERE), help="(a dry run: not this folder)")
    args = ap.parse_args()
    study, launch, out = Path(args.study_dir), Path(args.launch_dir), Path(args.out)
    spec = load_tradeoff(args.campaign)
    run_study(spec, study, progress=False)  # the runs (resumed: all found done)
    # every run analysed again by this commit's code, so that the full runs (analysed by the
    # engine commit's code when they finished) and the truncated copies differ only in the
    # samples they hold
    for s in spec.settings:
        if s.kind in ("reference", "scene"):
            camp = Campaign(study / SETTINGS_DIR / s.name)
            for entry in camp.index.values():
                path = camp.run_path(entry["dir"])
                if (RunDir.read_meta(path) or {}).get("status") == "complete":
                    analysis = analyze(RunDir(path))
                    save_profile(analysis, analysis.write())
    result = run_study(spec, study, progress=False)  # truncations re-analysed, tables
    rows, table, rec = result["rows"], result["table"], result["recommendation"]
    write_results(spec, out, rows, table, rec)
    fig = plot.tradeoff_figure(table, spec.k, ["alpha"], spec.tolerance, "cost_s")
    plot.save(fig, out / "alpha.png", dpi=130)
    df = pd.DataFrame(rows)
    (out / "table.md").write_text(table_md(table, df))
    (out / "README.md").write_text(readme_md())

    # measured cost: engine-thread CPU seconds, and the wall time of the launch
    real = df[~df["setting"].str.contains(r"\+\d+s$")]  # the truncations are no new runs
    finished = []
    for p in (study / "settings").glob("*/runs/*/meta.json"):
        meta = json.loads(p.read_text())
        if meta.get("finished") and "truncated_from" not in meta:
            finished.append(datetime.fromisoformat(meta["finished"].replace("Z", "+00:00")))
    t0 = datetime.fromisoformat(
        (launch / "started_utc.txt").read_text().strip().replace("Z", "+00:00")
    )
    t1 = max(finished)
    load_df, load = load_summary(launch, t0, t1)
    load_df.to_csv(out / "load.csv", index=False)

    ref = [r for r in table if r["setting"] == REFERENCE and r["metric"] == "alpha"][0]
    net = df.loc[df["setting"] == REFERENCE, "net"].astype(float).dropna()
    fast = [r for r in table if r["setting"] == "dt=1e-5" and r["metric"] == "alpha"][0]
    diff_n = abs(df.loc[df["setting"] == "dt=1e-5", "net"].astype(float).mean() - net.mean())
    seeds = {
        "net_force_mean": float(net.mean()),
        "net_force_sd": float(net.std(ddof=1)),
        "reference_alpha_half_width_rel": (ref["hi"] - ref["lo"]) / 2 / ref["mean"],
        **{
            f"reference_half_width_{int(t * 100)}pct": seeds_for_half_width(
                net.std(ddof=1), net.mean(), t
            )
            for t in TOLERANCES
        },
        **{
            f"per_setting_to_resolve_{int(t * 100)}pct": ceil(
                2 * (1.96 * net.std(ddof=1) / (t * net.mean())) ** 2
            )
            for t in TOLERANCES
        },
        "per_setting_to_resolve_dt1e-5_observed": ceil(2 * (1.96 * net.std(ddof=1) / diff_n) ** 2),
        "rule": "reference half-width: fewest n with t_(n-1) sd(N) / sqrt(n) <= tol mean(N) "
        "(N = F_p - |F_d|; alpha's relative half-width is about N's); per setting: "
        "2 (1.96 sd(N) / (tol mean(N)))^2 seeds in each of two settings to resolve a "
        "relative shift tol at 95 % (power 50 %)",
    }
    record = {
        "study_commit": git("rev-parse", "HEAD").strip(),
        "engine_commit": ENGINE_COMMIT,
        "analysis_commit": git("rev-parse", "HEAD").strip(),
        "analysis_note": "every run (full and truncated) analysed by the study commit's code",
        "campaign": "tradeoff_alpha.toml",
        "launch": "launch.toml",
        "lambda": spec.lam,
        "started_utc": t0.isoformat(),
        "last_run_finished_utc": t1.isoformat(),
        "wall_time_s": (t1 - t0).total_seconds(),
        "workers": spec.workers,
        "cpu_time_s": float(real["cpu_time_s"].astype(float).sum()),
        "cpu_time_s_by_setting": real.groupby("setting")["cpu_time_s"].sum().to_dict(),
        "engine_wall_time_s": float(real["wall_time_s"].astype(float).sum()),
        "n_runs": int(len(real)),
        "n_complete": int((real["status"] == "complete").sum()),
        "max_overlap_by_setting": real.groupby("setting")["max_overlap"].max().to_dict(),
        "max_overlap_limit": spec.scene.numerics.max_overlap,
        "load": load,
        "reference_alpha": {k: ref[k] for k in ("mean", "lo", "hi", "n")},
        "fast_alpha": {k: fast[k] for k in ("mean", "lo", "hi", "rel_error", "rel_lo", "rel_hi")},
        "cost_ratio_dt1e-5_over_dt2e-5": cost_of(table, "dt=1e-5") / cost_of(table, "dt=2e-5"),
        "seeds_needed": seeds,
        "paper_campaign_k6": paper_k6(),
        "recommendation": {k: rec.get(k) for k in ("name", "overrides", "speedup", "rule")},
        "fast_preset": {"numerics.timestep": 1.0e-5},
    }
    (out / "study.json").write_text(json.dumps(record, indent=2, default=str) + "\n")
    print(
        json.dumps(
            {k: record[k] for k in ("recommendation", "wall_time_s", "cpu_time_s", "load")},
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
