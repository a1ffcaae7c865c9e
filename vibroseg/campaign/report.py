"""``report.md``: one Markdown page for a campaign, with its figures, tables,
conventions (read from the runs' meta.json and forces.json), engine version and
run counts with the reasons of the failures; and the campaign's figures, from the
data gathered here and drawn by :mod:`vibroseg.viz.figures`."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibroseg import paper
from vibroseg.analysis.rise import height_cycle_means
from vibroseg.campaign.bed_section import bed_section
from vibroseg.campaign.directory import Campaign
from vibroseg.campaign.maps import report_maps
from vibroseg.records import FitStatus, RiseStatus, RunStatus
from vibroseg.rundir import RunDir
from vibroseg.stats import per_k_mean
from vibroseg.viz import figures as plot

REPORT_FILE = Campaign.REPORT_FILE
#: The k whose run Fig. 4 shows when present (the paper's choice) [-].
FIG4_K = 6.0
LAMBDA_HEADER = f"α defined at λ = {paper.LAMBDA:g}"
#: The per-k tables' count of the runs alpha at that k is a ratio of means over.
CLIMBED_HEADER = "seeds climbed / runs"
#: What the words of the tables mean (report.md and scripts/publish_paper.py print them).
CLIMBED_LEGEND = (
    "**climbed**: the intruder climbed at least one small diameter with a measured rise "
    "speed (rise status `rose` or `rise_not_significant`; `vibroseg.campaign.fit.climbed`) "
    "and the pressure gradient at it was measured, so the run has a drag and a net force "
    "F_p − |F_d|; its speed need not be more than 2 standard errors from 0. "
    f"*{CLIMBED_HEADER}*: such runs over the complete runs at that k."
)
ROSE_LEGEND = (
    "**rose**: the run's rise speed is more than 2 standard errors above 0 (rise status "
    "`rose`, the per-run rule); a run can climb without rising by this rule."
)


def _f(v: Any, fmt: str = ".4g") -> str:
    if isinstance(v, float) and v == math.inf:
        return "∞"
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return format(v, fmt) if isinstance(v, int | float) else str(v)


def _ci(v: Any) -> str:
    return f"[{_f(v[0])}, {_f(v[1])}]" if isinstance(v, list | tuple) and len(v) == 2 else "–"


def _table(rows: list[list[Any]], header: list[str]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return out + ["| " + " | ".join(_f(c) for c in r) + " |" for r in rows]


def _conventions(camp: Campaign, df: pd.DataFrame) -> list[str]:
    done = df[df["status"] == RunStatus.COMPLETE]
    if done.empty:
        return ["No complete run: no conventions to show."]
    run = camp.run_path(done.iloc[0]["dir"])
    meta = RunDir.read_meta(run) or {}
    lines = [f"From `{done.iloc[0]['dir']}` (every run of the campaign shares them).", ""]
    for key, value in sorted((meta.get("conventions") or {}).items()):
        lines.append(f"- **{key}**: {value}")
    if (meta.get("rise") or {}).get("rule"):
        lines.append(f"- **rise speed**: {meta['rise']['rule']}")
    record = RunDir.read_forces(run)
    forces = record.to_json() if record is not None else {}
    for key, value in sorted(forces.items()):
        if isinstance(value, str) and (
            "rule" in key or "convention" in key or key.endswith("_method")
        ):
            lines.append(f"- **{key}** (analysis): {value}")
    for key, value in sorted((record.conventions if record is not None else {}).items()):
        lines.append(f"- **{key}** (analysis): {value}")
    return lines


def write_report(directory: str | Path) -> Path:
    """Make the figures and write ``report.md`` in the campaign ``directory``."""
    camp = Campaign(directory)
    spec, scene, record = camp.spec, camp.scene, camp.record
    df = camp.summary()
    figures = campaign_figures(camp)
    eng = record.get("engine", {})
    counts = Counter(df["status"])
    lines = [
        f"# Campaign report: `{camp.path.name}`",
        "",
        f"- vibroseg {record.get('vibroseg_version')}, "
        f"engine {eng.get('name')} {eng.get('version')}",
        f"- scene hash {record.get('scene_hash')} (k and seed vary per run); time step "
        f"{scene.numerics.timestep:g} s, duration {scene.numerics.duration:g} s, "
        f"{scene.particles.n_small} small discs, mass model {scene.particles.mass_model}",
        f"- sweep k = {', '.join(f'{k:g}' for k in spec.k)}; verify k = "
        f"{', '.join(f'{k:g}' for k in spec.verify_k) or '–'}; "
        f"seeds {', '.join(map(str, spec.seeds))}",
        f"- runs: {len(df)} ({', '.join(f'{n} {s}' for s, n in sorted(counts.items()))})",
        *(
            f"- axis {key} = {', '.join(map(_f, values))} (runs: the product with k and seeds)"
            for key, values in spec.vary.items()
        ),
        "",
    ]
    bad = df[df["status"] != RunStatus.COMPLETE]
    if not bad.empty:
        lines += ["## Runs that did not complete", ""]
        lines += _table(
            [[r.k, r.seed, r.status, r.reason] for r in bad.itertuples()],
            ["k", "seed", "status", "reason"],
        )
        lines.append("")
    lines += ["## Runs by size ratio", ""]
    rows = []
    keys = [*camp.axes, "k"]  # one row per group of axis values and k
    for key, g in df.groupby(keys):
        c = g[g["status"] == RunStatus.COMPLETE]
        rows.append(
            [
                *(key if isinstance(key, tuple) else (key,)),
                len(g),
                len(c),
                int((c["rise_status"] == RiseStatus.ROSE).sum()),
                pd.to_numeric(c["U"], errors="coerce").mean(),
                int(np.isfinite(pd.to_numeric(c["alpha"], errors="coerce")).sum()),
                ", ".join(sorted(set(c["alpha_status"].dropna()))),
            ]
        )
    # the columns count the runs of each status: named by the status itself
    counted = [str(RunStatus.COMPLETE), str(RiseStatus.ROSE)]
    header = [*keys, "runs", *counted, "mean U [m/s]", LAMBDA_HEADER, "α status"]
    lines += _table(rows, header)
    lines += [
        "",
        f"α statuses here are each run's forces.json, at the paper's λ = {paper.LAMBDA:g}; "
        "per-run α is never averaged: α at a k is a ratio of means over its seeds, at the "
        "λ the fit below states.",
        "",
        ROSE_LEGEND,
        "",
        "## α(k) against Eq. 12",
        "",
    ]
    for values in camp.groups() if camp.axes else [{}]:  # one fit per group of axis values
        if values:
            lines += [f"### {', '.join(f'{k} = {_f(v)}' for k, v in values.items())}", ""]
        lines += _fit_section(camp.group(values) if values else camp) + [""]
    lines += ["", "## Verification (cf. Table 2)", ""]
    verify = camp.read_text(Campaign.VERIFY_MD)
    lines += [verify.rstrip()] if verify is not None else ["Not run yet: `vibroseg verify`."]
    lines += ["", "## Figures", ""]
    for name, path in figures.items():
        lines += [f"![{name}]({path.name})", ""]
    lines += bed_section(camp)
    lines += ["## Conventions", ""] + _conventions(camp, df)
    return camp.write_text(REPORT_FILE, "\n".join(lines) + "\n")


def _fit_section(camp: Campaign) -> list[str]:
    rec = camp.alpha_fit
    if rec is None:
        return ["Not fitted yet: `vibroseg fit-alpha`."]
    paper = rec["paper"]["eq12"]
    lines = []
    if rec["status"] != FitStatus.OK:
        lines += [f"No fit: {rec['reason']}", ""]
    fit = rec.get("fit")
    rows = [
        ["slope a", paper["slope"], fit and fit["a"], fit and _ci(fit["a_ci"])],
        ["intercept b", paper["intercept"], fit and fit["b"], fit and _ci(fit["b_ci"])],
        ["k_break", paper["k_break"], fit and fit["k_break"], fit and _ci(fit["k_break_ci"])],
    ]
    rt = rec.get("rise_threshold") or {}
    rows.append(["rise threshold k", paper["k_min"], rt.get("threshold"), _ci(rt.get("ci"))])
    lam = rec.get("lambda") or {}
    rows.append([f"λ ({lam.get('source')})", paper["lambda"], lam.get("value"), _ci(lam.get("ci"))])
    lines += _table(rows, ["quantity", "paper", "ours", "95% interval"])
    lines += ["", f"Paper's constants from {rec['paper']['source']}."]
    if fit:
        lines += [
            "",
            f"Fit: χ² = {_f(fit['chi2'])} over {fit['dof']} degrees of freedom "
            f"({fit['n_k']} size ratios); intervals: {fit['interval_method']} "
            f"({fit['interval_note']}).",
        ]
    per_k = rec.get("per_k") or []
    if per_k:
        lines += ["", f"α per k at λ = {_f(lam.get('value'))} ({rec.get('per_k_method')}):", ""]
        lines += _table(
            [
                [
                    r["k"],
                    f"{r['n_defined']}/{r['n']}",
                    r["alpha"],
                    _ci([r["alpha_lo"], r["alpha_hi"]]),
                    r.get("alpha_fit"),
                    r.get("alpha_eq12"),
                ]
                for r in per_k
            ],
            ["k", CLIMBED_HEADER, "α", "95% interval", "our fit", "Eq. 12"],
        )
        lines += ["", CLIMBED_LEGEND]
    return lines


# ----------------------------------------------------------------- figures
def _trajectory(camp: Campaign, row: Any) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    run = camp.run(row)
    traj = run.trajectory
    return traj["t"].to_numpy(), traj["intruder_y"].to_numpy(), run.meta


def _period(meta: dict[str, Any]) -> float:
    return 1.0 / meta["scene"]["vibration"]["frequency"]


def campaign_figures(camp: Campaign) -> dict[str, Path]:
    """Every figure that the campaign's data allow (Fig. 3, 4, 6 and the rise speed);
    name -> path."""
    out: dict[str, Path] = {}
    df = camp.complete_runs()
    if not df.empty:
        curves = []
        for _, row in df.sort_values(["k", "seed"]).groupby("k").head(1).iterrows():
            t, y, meta = _trajectory(camp, row)
            tm, ym = height_cycle_means(t, y, _period(meta))
            curves.append((f"k = {row['k']:g} (seed {row['seed']})", tm, ym))
        out["rise_curves"] = plot.save(
            plot.rise_curves_figure(curves), camp.path / Campaign.FIG_RISE_CURVES, tight=True
        )
        rose = df[df["rise_status"] == RiseStatus.ROSE]
        pool = rose if not rose.empty else df
        row = pool.iloc[int(np.argmin(np.abs(pool["k"].to_numpy() - FIG4_K)))]
        t, y, meta = _trajectory(camp, row)
        rise = meta.get("rise") or {}
        tm, ym = height_cycle_means(t, y, _period(meta))
        title = f"k = {row['k']:g}, seed {row['seed']}: {rise.get('status')} (cf. paper Fig. 4)"
        out["rise_window"] = plot.save(
            plot.rise_window_figure(t, y, tm, ym, rise, title=title),
            camp.path / Campaign.FIG_RISE_WINDOW,
            tight=True,
        )
    rose = df[df["rise_status"] == RiseStatus.ROSE]
    speed = per_k_mean(rose, "U") if not rose.empty else None
    out["rise_speed"] = plot.save(
        plot.speed_figure(speed, paper.table2()), camp.path / Campaign.FIG_SPEED, tight=True
    )
    record = camp.alpha_fit
    if record is not None and not camp.axes:
        out["alpha"] = plot.save(
            plot.alpha_figure(record), camp.path / Campaign.FIG_ALPHA, tight=True
        )
    for values in camp.groups() if camp.axes else []:  # fit-alpha drew one per group
        fig = camp.path / camp.group(values).file_name(Campaign.FIG_ALPHA)
        if fig.is_file():
            out[fig.stem] = fig
    out.update(report_maps(camp))  # the segregation maps (a default one when none)
    return out
