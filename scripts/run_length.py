"""The run-length rule (numerics.stop_rule = "plateau", issue 10 section 3), replayed offline.

    python scripts/run_length.py PAPER_CAMPAIGN K6X16_CAMPAIGN [--jobs N] [--cache DIR]

For every complete run of the paper campaign (PAPER_CAMPAIGN: ``vibroseg sweep --campaign
paper``) and of the 16 seeds at k = 6 (K6X16_CAMPAIGN: ``vibroseg sweep --campaign
docs/results/precision-k6/k6x16.toml``), :func:`vibroseg.run.stop_rule.replay` finds the check at which
the rule would have ended it. Each run that would have stopped is cut at that time (its
samples.npz and trajectory.csv sliced, into a scratch copy) and analysed again; the full run
is analysed with the same code, so the two differ only in the samples they hold. Both use
the paper campaign's calibrated lambda (docs/results/paper/alpha_fit.json), and alpha per k
is the ratio of means with its Fieller interval (vibroseg.fitting.alpha_per_k) over the runs
fit-alpha uses (vibroseg.campaign.fit.climbed).

Acceptance, stated before the replay: every per-k alpha of the cut runs lies within a third
of the full-length interval's half-width of the full-length alpha.

Writes into docs/results/run-length/: ``stops.csv`` (one row per run), ``alpha.csv`` (per k: alpha
and U, full and cut, with intervals), ``study.json`` and ``README.md``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from vibroseg.analysis import AnalysisOptions, analyze
from vibroseg.analysis.rise import height_cycle_means, rise_speed
from vibroseg.campaign.fit import climbed
from vibroseg.fitting import alpha_per_k
from vibroseg.run import stop_rule
from vibroseg.rundir import RunDir, format_trajectory
from vibroseg.storage import atomic_write_json, atomic_write_text

ROOT = Path(__file__).resolve().parents[1]
HERE = ROOT / "docs" / "results" / "run-length"
#: The campaigns replayed, by the name stops.csv and study.json give them, in the order of
#: the command line.
CAMPAIGNS = ("paper", "k6x16")
REGENERATE = (
    "Regenerate: `python scripts/run_length.py PAPER_CAMPAIGN K6X16_CAMPAIGN` (do not edit "
    "by hand)"
)
LAMBDA = json.loads((ROOT / "docs/results/paper/alpha_fit.json").read_text())["lambda"]["value"]
#: Acceptance: |alpha_cut - alpha_full| < this fraction of the full-length half-width.
SHIFT_LIMIT = 1.0 / 3.0
PER_SAMPLE = ("t", "step", "floor_y", "x", "v", "engine_stress")


def cut_copy(run: RunDir, t_stop: float, dest: Path) -> Path:
    """A copy of ``run`` holding only its samples at t <= t_stop, as the engine would
    have left it had the rule ended it there."""
    dest.mkdir(parents=True, exist_ok=True)
    s = dict(np.load(run.path / run.SAMPLES_FILE))
    n = int((s["t"] <= t_stop + 1e-12).sum())
    nc = int(s["c_ptr"][n])
    for key in PER_SAMPLE:
        s[key] = s[key][:n]
    s["c_ptr"] = s["c_ptr"][: n + 1]
    for key in ("c_i", "c_j", "c_f", "c_b"):
        s[key] = s[key][:nc]
    np.savez(dest / run.SAMPLES_FILE, **s)
    tr = run.trajectory.iloc[:n]
    atomic_write_text(dest / run.TRAJECTORY_FILE, format_trajectory(tr.to_numpy()))
    meta = json.loads(json.dumps(run.meta))
    meta["n_samples"] = n
    # as the engine would have recorded it: the rule on (so the analysis measures h0 over
    # the cycles of the planned duration, vibroseg.analysis.rise.rise_planned_cycles)
    meta["scene"]["numerics"]["stop_rule"] = "plateau"
    atomic_write_json(dest / run.META_FILE, meta)
    return dest


def forces_row(forces: dict) -> dict:
    fd = forces.get("F_d")
    return {
        "rise_status": forces.get("rise_status"),
        "U": forces.get("U"),
        "window_t0": (forces.get("rise_window") or [None, None])[0],
        "window_t1": (forces.get("rise_window") or [None, None])[1],
        "F_p": forces.get("F_p"),
        "drag0": abs(fd) * 10.0 ** (-forces["lambda"]) if fd is not None else None,
        "W": -forces["G"] if forces.get("G") is not None else None,
    }


def full_row(run: RunDir, opt: AnalysisOptions, cache: Path | None) -> dict:
    """The full-length analysis (cached in ``cache`` by run id: it does not depend on
    the rule)."""
    hit = cache / f"{run.meta['run_id']}.json" if cache else None
    if hit is not None and hit.is_file():
        return json.loads(hit.read_text())
    row = forces_row(analyze(run, opt).forces.to_json())
    if hit is not None:
        atomic_write_json(hit, row)
    return row


def first_climb(tr: pd.DataFrame, sc) -> float | None:
    """The first cycle-mean time [s] after the start-up transient at which the intruder
    is one small diameter above its start height (full-length rise rule), or None."""
    t, y = tr["t"].to_numpy(), tr["intruder_y"].to_numpy()
    d = sc.particles.d_small
    r = rise_speed(t, y, sc.period, min_climb=d, bed_com=tr["bed_com_y"].to_numpy())
    if r.h_start is None:
        return None
    tm, ym = height_cycle_means(t, y, sc.period)
    hit = np.nonzero((ym >= r.h_start + d) & (tm >= (r.startup_end or 0.0)))[0]
    return float(tm[hit[0]]) if hit.size else None


def one_run(path: str, cache: Path | None = None, cut_at: float | None = None) -> dict:
    run = RunDir(path)
    sc, meta = run.scene, run.meta
    tr = run.trajectory
    if cut_at is not None:  # the control: every run cut at one time, whatever it did
        stop = stop_rule.StopCheck(cut_at, True, "fixed", "", None, None)
    else:
        stop = stop_rule.replay(
            tr["t"].to_numpy(),
            tr["intruder_y"].to_numpy(),
            tr["bed_com_y"].to_numpy(),
            period=sc.period,
            min_climb=sc.particles.d_small,
            duration=sc.numerics.duration,
        )
    opt = AnalysisOptions(lam=LAMBDA)
    full = full_row(run, opt, cache)
    full["first_climb_s"] = first_climb(tr, sc)
    row = {
        "run_dir": path,
        "run_id": meta["run_id"],
        "k": sc.particles.size_ratio,
        "seed": sc.numerics.seed,
        "duration_s": sc.numerics.duration,
        "settle_s": sc.numerics.settle_time,
        "cost_s": meta.get("cpu_time_s") or meta.get("wall_time_s"),
        "cost_kind": "cpu_time_s" if meta.get("cpu_time_s") else "wall_time_s",
        "stop_s": stop.t if stop else None,
        "stop_reason": stop.reason if stop else None,
        "n_effective": stop.n_effective if stop else None,
        **{f"full_{k}": v for k, v in full.items()},
    }
    if stop is None:
        row.update({f"cut_{k}": v for k, v in full.items()})
        return row
    with tempfile.TemporaryDirectory() as tmp:
        cut = cut_copy(run, stop.t, Path(tmp) / "run")
        row.update({f"cut_{k}": v for k, v in forces_row(analyze(cut, opt).forces.to_json()).items()})
    return row


def per_k(df: pd.DataFrame, which: str) -> pd.DataFrame:
    sel = climbed(df.rename(columns={f"{which}_rise_status": "rise_status", f"{which}_U": "U"}))
    sub = df[sel]
    net = sub[f"{which}_F_p"] - sub[f"{which}_drag0"] * 10.0**LAMBDA
    table = alpha_per_k(sub["k"], sub[f"{which}_W"], net).set_index("k")
    u = sub.groupby("k")[f"{which}_U"].agg(["mean", "std", "count"])
    table["U_mean"] = u["mean"]
    table["U_se"] = u["std"] / np.sqrt(u["count"])
    return table


def alpha_table(runs: pd.DataFrame) -> pd.DataFrame:
    parts = []
    for camp, df in runs.groupby("campaign"):
        full, cut = per_k(df, "full"), per_k(df, "cut")
        t = pd.DataFrame(
            {
                "campaign": camp,
                "n_full": full["n_defined"],
                "n_cut": cut["n_defined"],
                "alpha_full": full["alpha"],
                "alpha_full_lo": full["alpha_lo"],
                "alpha_full_hi": full["alpha_hi"],
                "alpha_cut": cut["alpha"],
                "alpha_cut_lo": cut["alpha_lo"],
                "alpha_cut_hi": cut["alpha_hi"],
                "U_full": full["U_mean"],
                "U_full_se": full["U_se"],
                "U_cut": cut["U_mean"],
                "U_cut_se": cut["U_se"],
            }
        ).reset_index()
        parts.append(t)
    t = pd.concat(parts, ignore_index=True)
    t["half_width"] = (t["alpha_full_hi"] - t["alpha_full_lo"]) / 2
    t["shift"] = t["alpha_cut"] - t["alpha_full"]
    # an unbounded interval (the mean net force not significantly above 0) tests nothing
    t["shift_over_half_width"] = (t["shift"].abs() / t["half_width"]).where(
        np.isfinite(t["half_width"])
    )
    t["U_shift_over_se"] = (t["U_cut"] - t["U_full"]).abs() / t["U_full_se"]
    return t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paper", type=Path, help="the paper campaign's directory")
    ap.add_argument("k6x16", type=Path, help="the 16 seeds at k = 6 (k6x16.toml)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--cache", type=Path, default=None, help="directory for the full analyses")
    ap.add_argument(
        "--control-cut",
        type=float,
        default=None,
        help="the control: cut every run at this time [s] instead of by the rule; results "
        "go to control-cut-<T>s/ (the main README quotes it when present)",
    )
    args = ap.parse_args()
    out = HERE if args.control_cut is None else HERE / f"control-cut-{args.control_cut:g}s"
    out.mkdir(exist_ok=True)
    if args.cache:
        args.cache.mkdir(parents=True, exist_ok=True)
    paths = {
        str(p): camp
        for camp, root in zip(CAMPAIGNS, (args.paper, args.k6x16), strict=True)
        for p in sorted((root / "runs").iterdir())
        if (RunDir.read_meta(p) or {}).get("status") == "complete"
    }
    with ProcessPoolExecutor(args.jobs) as pool:
        n = len(paths)
        rows = list(pool.map(one_run, paths, [args.cache] * n, [args.control_cut] * n))
    runs = pd.DataFrame(rows)
    runs.insert(0, "campaign", [paths[p] for p in runs["run_dir"]])
    end = runs["stop_s"].fillna(runs["duration_s"])
    runs["saved_s"] = runs["duration_s"] - end
    # cost scales with the steps run: settle + vibrated time
    runs["cost_s_saved"] = (
        runs["cost_s"] * runs["saved_s"] / (runs["duration_s"] + runs["settle_s"])
    )
    runs.to_csv(out / "stops.csv", index=False, float_format="%.6g")
    table = alpha_table(runs)
    table.to_csv(out / "alpha.csv", index=False, float_format="%.6g")
    if args.control_cut is None:
        write_summary(runs, table)
    else:
        record = summary(runs, table)
        record["rule"] = f"control: every run cut at {args.control_cut:g} s"
        atomic_write_json(out / "study.json", record)


def summary(runs: pd.DataFrame, table: pd.DataFrame) -> dict:
    by = {}
    for camp, df in runs.groupby("campaign"):
        total = float((df["duration_s"] + df["settle_s"]).sum())
        by[camp] = {
            "n_runs": len(df),
            "n_stopped_plateau": int((df["stop_reason"] == "plateau").sum()),
            "n_stopped_no_rise": int((df["stop_reason"] == "no_rise").sum()),
            "n_full_length": int(df["stop_s"].isna().sum()),
            "simulated_s_full": total,
            "simulated_s_saved": float(df["saved_s"].sum()),
            "saved_fraction": float(df["saved_s"].sum()) / total,
            "cost_kind": sorted(set(df["cost_kind"])),
            "cost_s_full": float(df["cost_s"].sum()),
            "cost_s_saved": float(df["cost_s_saved"].sum()),
            "mean_stop_s": float(df["stop_s"].fillna(df["duration_s"]).mean()),
        }
    rose = climbed(runs.rename(columns={"full_rise_status": "rise_status", "full_U": "U"}))
    no_rise = runs["stop_reason"] == "no_rise"
    ok = table["shift_over_half_width"].dropna()
    worst = table.loc[ok.idxmax()] if not ok.empty else None
    return {
        "rule": "plateau",
        "parameters": stop_rule.parameters(),
        "lambda": LAMBDA,
        "acceptance": f"|alpha_cut - alpha_full| < {SHIFT_LIMIT:.3g} x the full-length half-width at every k",
        "accepted": bool((ok < SHIFT_LIMIT).all()),
        "max_shift_over_half_width": float(ok.max()) if not ok.empty else None,
        "n_k_over_limit": int((ok >= SHIFT_LIMIT).sum()),
        "worst_k": None
        if worst is None
        else {"campaign": worst["campaign"], "k": float(worst["k"])},
        "n_k": int(ok.size),
        "max_U_shift_over_se": float(table["U_shift_over_se"].max()),
        "latest_first_climb_s": float(runs.loc[rose, "full_first_climb_s"].max()),
        "no_rise_time_over_latest_first_climb": stop_rule.NO_RISE_TIME
        / float(runs.loc[rose, "full_first_climb_s"].max()),
        "n_no_rise_stops_that_climbed_at_full_length": int((no_rise & rose).sum()),
        "campaigns": by,
        "commit": _commit(),
    }


def _commit() -> str:
    try:
        out = subprocess.run(
            ["git", "-C", str(Path(stop_rule.__file__).parent), "rev-parse", "HEAD"],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def src(text: str, key: str) -> str:
    """``text`` followed by its docs_numbers marker into study.json."""
    return f"{text} <!-- src: docs/results/run-length/study.json#{key} -->"


def control_lines() -> list[str]:
    """The README's lines on the controls (``--control-cut``) found in this directory."""
    lines = []
    for path in sorted(HERE.glob("control-cut-*s/study.json")):
        c = json.loads(path.read_text())
        key = f"{path.parent.name}/study.json"
        a = pd.read_csv(path.parent / "alpha.csv")
        ratio = (a["shift"].abs() / a["half_width"]).where(np.isfinite(a["half_width"]))
        n_over, n_k = int((ratio >= SHIFT_LIMIT).sum()), int(ratio.notna().sum())
        lines.append(
            f"- Control ({c['rule']}, no rule; `{path.parent.name}/`): largest |alpha shift| / "
            "half-width "
            + f"{c['max_shift_over_half_width']:.3f} <!-- src: docs/results/run-length/"
            f"{key}#max_shift_over_half_width -->"
            + f" (at {c['worst_k']['campaign']} k = {c['worst_k']['k']:g}); over the limit "
            f"at {n_over} of {n_k} k values: how far the analysis moves "
            "when a run is merely shorter, whatever the rule."
        )
    return lines


def write_summary(runs: pd.DataFrame, table: pd.DataFrame) -> None:
    s = summary(runs, table)
    atomic_write_json(HERE / "study.json", s)
    p = s["campaigns"]["paper"]
    lines = [
        "# The run-length rule, replayed on complete runs",
        "",
        f"{REGENERATE}; code at commit "
        f'`{s["commit"]}`. The rule: `numerics.stop_rule = "plateau"` '
        "(vibroseg/run/stop_rule.py, docs/long-runs.md), parameters "
        f"`{json.dumps(s['parameters'])}`.",
        "",
        "Each run is cut where the rule would have ended it and analysed again with the "
        f"same code as the full run, at the paper campaign's calibrated lambda = {LAMBDA:.4f}.",
        f"Acceptance, stated before the replay: {s['acceptance']}.",
        "",
        "## Result",
        "",
        f"- Accepted: **{'yes' if s['accepted'] else 'no'}**. Largest |alpha shift| / "
        "half-width: "
        + src(f"{s['max_shift_over_half_width']:.3f}", "max_shift_over_half_width")
        + f" over {s['n_k']} k values, {s['n_k_over_limit']} over the limit (the largest at "
        f"{s['worst_k']['campaign']} k = "
        f"{s['worst_k']['k']:g}); largest |U shift| / se of the per-k mean U: "
        + src(f"{s['max_U_shift_over_se']:.2f}", "max_U_shift_over_se")
        + ".",
        f"- Paper campaign ({p['n_runs']} runs): {p['n_stopped_plateau']} stop on the plateau, "
        f"{p['n_stopped_no_rise']} by the no-rise rule, {p['n_full_length']} run the whole "
        f"{runs['duration_s'].max():g} s. Simulated time saved: "
        + src(f"{p['simulated_s_saved']:.1f}", "campaigns.paper.simulated_s_saved")
        + " s of "
        + src(f"{p['simulated_s_full']:.1f}", "campaigns.paper.simulated_s_full")
        + " s (settle included), "
        + src(f"{100 * p['saved_fraction']:.0f}", "campaigns.paper.saved_fraction*100")
        + " %; mean end of the vibrated run "
        + src(f"{p['mean_stop_s']:.2f}", "campaigns.paper.mean_stop_s")
        + " s.",
        "- No-rise rule: of the runs it stopped, "
        + src(
            f"{s['n_no_rise_stops_that_climbed_at_full_length']}",
            "n_no_rise_stops_that_climbed_at_full_length",
        )
        + " climbed at full length (U > 0, fit-alpha's selection); the latest first climb of "
        "one small diameter among the runs that did: "
        + src(f"{s['latest_first_climb_s']:.2f}", "latest_first_climb_s")
        + f" s, against the rule's {stop_rule.NO_RISE_TIME:g} s.",
        *control_lines(),
        "- Cost saved: "
        + src(f"{p['cost_s_saved']:.0f}", "campaigns.paper.cost_s_saved")
        + " s of "
        + src(f"{p['cost_s_full']:.0f}", "campaigns.paper.cost_s_full")
        + f" s ({', '.join(p['cost_kind'])} of the original runs, which predate cpu_time_s: "
        "their wall time under the load they ran at, an upper bound on the engine thread's "
        "CPU time, scaled by the fraction of steps not run).",
        "",
        "## alpha per k, full length against cut (alpha.csv)",
        "",
        "| campaign | k | n | alpha full [95 %] | alpha cut [95 %] | shift / half-width |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for _, r in table.iterrows():
        lines.append(
            f"| {r['campaign']} | {r['k']:g} | {r['n_full']:.0f}/{r['n_cut']:.0f} | "
            f"{r['alpha_full']:.3f} [{r['alpha_full_lo']:.3f}, {r['alpha_full_hi']:.3f}] | "
            f"{r['alpha_cut']:.3f} [{r['alpha_cut_lo']:.3f}, {r['alpha_cut_hi']:.3f}] | "
            f"{r['shift_over_half_width']:.2f} |"
        )
    lines += ["", "Per run: stops.csv (stop time, reason, full and cut rise window, U, F_p).", ""]
    atomic_write_text(HERE / "README.md", "\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
