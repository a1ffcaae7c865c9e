"""The default engine against the other registered one (LAMMPS against LIGGGHTS): the
same bed runs (k values x seeds, identical starting states) on both engines, side by
side.

The bed comparison reads each run's rise (``meta.json["rise"]``: speed, equilibrium
height) and, through :func:`vibroseg.analysis.analyze`, dp/dy and alpha; it reports
means over seeds with 95 % Student-t intervals and says whether the engines agree
(difference of the means within the combined interval, sqrt(h1^2 + h2^2)). The engines
and the names shown for them come from the registry (:mod:`vibroseg.engine`); the
columns of compare.csv are ``<engine>_mean``, ``<engine>_ci95``, ``<engine>_n``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pandas as pd

from vibroseg.analysis import analyze
from vibroseg.engine import DEFAULT_ENGINE, engine_names, get_engine
from vibroseg.errors import ConfigError, EngineError, UnstableRunError, VibrosegError
from vibroseg.progress import campaign_bar
from vibroseg.records import RunStatus
from vibroseg.run.execute import run_scene
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene
from vibroseg.stats import mean_ci
from vibroseg.storage import atomic_write_text
from vibroseg.viz import figures as plot

RUNS_FILE = "runs.csv"
SUMMARY_FILE = "compare.csv"
MARKDOWN_FILE = "compare.md"
FIGURE_FILE = "compare.png"
RUNS_DIR = "runs"

#: Per-run quantities compared, with where they come from.
QUANTITIES = {
    "rise_speed": "meta.json rise.speed [m/s]",
    "h_end": "meta.json rise.h_end, equilibrium height [m]",
    "dpdy": "forces.json dpdy [Pa/m]",
    "alpha": "forces.json alpha [-]",
}


def engine_pair() -> tuple[str, str]:
    """The engines compared: the default one (the reference) and the other registered
    one. ConfigError unless exactly two are registered."""
    others = [e for e in engine_names() if e != DEFAULT_ENGINE]
    if len(others) != 1:
        raise ConfigError(
            f"compare-engines compares {DEFAULT_ENGINE} with one other engine; "
            f"registered: {', '.join(engine_names())}"
        )
    return DEFAULT_ENGINE, others[0]


# ------------------------------------------------------------------ bed comparison
def _run_values(run_dir: Path) -> dict[str, Any]:
    """The compared quantities of one complete run directory (None where undefined)."""
    run = RunDir(run_dir)
    rise = run.meta.get("rise") or {}
    out: dict[str, Any] = {
        "status": run.status,
        "rise_status": rise.get("status"),
        "rise_speed": rise.get("speed"),
        "h_end": rise.get("h_end"),
        "steps_per_s": run.meta.get("steps_per_s"),
        "dpdy": None,
        "alpha": None,
        "analysis_status": None,
    }
    try:
        forces = analyze(run).forces
        out.update(dpdy=forces.gradient.dpdy, alpha=forces.alpha, analysis_status=forces.status)
    except VibrosegError as exc:
        out["analysis_status"] = f"{type(exc).__name__}: {exc}".splitlines()[0]
    return out


def run_pairs(
    ks: list[float],
    seeds: list[int],
    out: str | Path,
    *,
    base: Scene,
    duration: float | None = None,
    progress: bool = True,
) -> pd.DataFrame:
    """Run every (k, seed) on both engines from the same initial state (sequentially;
    a complete run directory already there is reused). One row per run."""
    out = Path(out).resolve()
    rows = []
    jobs = [(k, s, e) for k in ks for s in seeds for e in engine_pair()]
    with campaign_bar(len(jobs), enabled=progress) as bar:
        for k, seed, engine in jobs:
            over = {"particles.size_ratio": float(k), "numerics.seed": int(seed)}
            if duration is not None:
                over["numerics.duration"] = float(duration)
            scene = base.with_overrides(over)
            where = out / RUNS_DIR / f"k{k:g}_seed{seed}_{engine}"
            row: dict[str, Any] = {
                "k": float(k),
                "seed": int(seed),
                "engine": engine,
                "run_dir": str(where),
            }
            try:
                try:
                    RunDir(where)
                except VibrosegError:
                    run_scene(scene, where, engine=engine, progress=False, overwrite=True)
                row.update(_run_values(where))
            except (UnstableRunError, EngineError) as exc:
                row.update(status=RunStatus.FAILED, reason=str(exc).splitlines()[0])
            rows.append(row)
            bar.update(1)
    return pd.DataFrame(rows)


def summarise(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per (k, quantity): each engine's mean, CI half-width and n, the difference
    (other engine - reference, :func:`engine_pair`: LIGGGHTS - LAMMPS) and ``agree``
    (|difference| <= sqrt(h1^2 + h2^2); None when an interval is undefined)."""
    ref, other = engine_pair()
    rows = []
    for k, group in runs.groupby("k"):
        for q in QUANTITIES:
            row: dict[str, Any] = {"k": k, "quantity": q}
            for e in (ref, other):
                col = group.loc[group["engine"] == e, q] if q in group else pd.Series([])
                m, h, n = mean_ci(col.to_numpy(dtype=object))
                row.update({f"{e}_mean": m, f"{e}_ci95": h, f"{e}_n": n})
            diff = row[f"{other}_mean"] - row[f"{ref}_mean"]
            comb = math.hypot(row[f"{ref}_ci95"], row[f"{other}_ci95"])
            row["difference"] = diff
            row["agree"] = (
                None
                if not (math.isfinite(diff) and math.isfinite(comb))
                else bool(abs(diff) <= comb)
            )
            rows.append(row)
    return pd.DataFrame(rows)


def markdown_table(summary: pd.DataFrame) -> str:
    """The summary as a Markdown table (means ± 95 % half-widths, n in brackets), one
    column per engine under its title."""

    def cell(m: float, h: float, n: int) -> str:
        if not math.isfinite(m):
            return "n/a"
        return f"{m:.4g} ± {h:.2g} ({n})" if math.isfinite(h) else f"{m:.4g} ({n})"

    pair = engine_pair()
    titles = " | ".join(get_engine(e).title for e in pair)
    lines = [
        f"| k | quantity | {titles} | difference | agree |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in summary.itertuples():
        agree = {True: "yes", False: "no"}.get(r.agree, "n/a")
        diff = f"{r.difference:.3g}" if math.isfinite(r.difference) else "n/a"
        cells = " | ".join(
            cell(getattr(r, f"{e}_mean"), getattr(r, f"{e}_ci95"), getattr(r, f"{e}_n"))
            for e in pair
        )
        lines.append(f"| {r.k:g} | {r.quantity} | {cells} | {diff} | {agree} |")
    return "\n".join(lines) + "\n"


def compare_engines(
    ks: list[float],
    seeds: list[int],
    out: str | Path,
    *,
    base: Scene,
    duration: float | None = None,
    progress: bool = True,
) -> pd.DataFrame:
    """Run, summarise and write ``runs.csv``, ``compare.csv``, ``compare.md`` and
    ``compare.png`` into ``out``; returns the summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = run_pairs(ks, seeds, out, base=base, duration=duration, progress=progress)
    runs.to_csv(out / RUNS_FILE, index=False)
    summary = summarise(runs)
    summary.to_csv(out / SUMMARY_FILE, index=False)
    ref, other = (get_engine(e).title for e in engine_pair())
    head = (
        f"# {ref} vs {other}\n\nk = {', '.join(f'{k:g}' for k in ks)}; seeds "
        f"{', '.join(str(s) for s in seeds)}; identical initial states per (k, seed). "
        "Means over seeds ± 95 % Student-t half-width (n runs); agree: |difference| "
        "within the combined half-width sqrt(h1^2 + h2^2).\n\n"
    )
    atomic_write_text(out / MARKDOWN_FILE, head + markdown_table(summary))
    plot.save(plot.engines_figure(summary, QUANTITIES, engine_pair()), out / FIGURE_FILE)
    return summary
