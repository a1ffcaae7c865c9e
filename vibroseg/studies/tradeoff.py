"""Speed against accuracy: the numerical settings varied one at a time.

A tradeoff study (the packaged one: vibroseg/campaign/packaged/tradeoff.toml; docs/tradeoff.md)
has a reference (the paper's settings) and a list of *settings*, each one change
from it:

- ``scene`` settings change the scene (time step, stiffness scale, sampling,
  rotation, Cundall damping, lid, mass model) and need their own runs;
- ``analysis`` settings change only the analysis (the averaging window) and
  re-analyse the reference runs;
- ``seeds`` settings use the first ``n`` seeds of the reference.

Each setting's runs go through the campaign executor
(:func:`vibroseg.campaign.sweep`), one campaign directory per setting. For every
(setting, k, metric) the study reports the mean over seeds with its 95 %
confidence interval, the difference from the reference with the Welch interval
of the difference (so a real difference can be told from seed noise), the
relative error, the cost (mean wall seconds per simulated second of one run (one core),
times the number of seeds the setting's estimate uses) and the number of seeds per setting that would resolve a
difference of the tolerance (``seeds_needed``: 2 (1.96 sd / (tol |mean|))^2 from
the reference's spread). Metrics: rise speed ``U`` [m/s], equilibrium height
``h_end`` [m] (meta.json ``rise.h_end``), ``dpdy`` [Pa/m] and ``alpha`` [-]
(forces.json).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibroseg.analysis import AnalysisOptions, analyze
from vibroseg.analysis.estimates import rise_of
from vibroseg.campaign import Campaign, CampaignSpec
from vibroseg.campaign.executor import sweep
from vibroseg.errors import ConfigError, VibrosegError
from vibroseg.records import RunStatus
from vibroseg.rundir import RunDir
from vibroseg.scene.io import load_toml
from vibroseg.scene.model import Scene
from vibroseg.storage import atomic_write_json
from vibroseg.studies import tradeoff_stats as ts
from vibroseg.studies.tradeoff_stats import mean_comparison, pareto_front
from vibroseg.viz import figures as plot
from vibroseg.viz.figures import save_profile

KINDS = ("reference", "scene", "analysis", "seeds")
#: F_p, F_d0 = |F_d(lambda = 0)| and G = m g [N/m] come from forces.json; with the
#: study's ``lambda`` set, alpha is a ratio of means at that lambda (tradeoff_stats).
METRICS = ("U", "h_end", "dpdy", "alpha", "F_p", "F_d0", "G")
#: Columns of tradeoff.csv, in order. ci: half-width; lo, hi: the interval itself
#: (asymmetric for alpha at a fixed lambda). cost_s: CPU seconds of the estimate.
TRADEOFF_COLUMNS = (
    "setting", "kind", "k", "metric", "n", "n_ref", "mean", "ci", "lo", "hi", "ref_mean",
    "ref_ci", "ref_lo", "ref_hi", "diff", "diff_ci", "rel_error", "rel_error_ci", "rel_lo",
    "rel_hi", "significant", "within_tolerance", "within_ref_ci", "cost_per_sim_s",
    "ref_cost_per_sim_s", "cost_s", "ref_cost_s", "speedup", "pareto", "seeds_needed",
    "n_failed",
)  # fmt: skip
CONFIDENCE = 0.95
REFERENCE = "reference"
_SPEC_KEYS = ("k", "seeds", "tolerance", "workers", "metrics", "reduced", "lambda")
_SETTING_KEYS = ("name", "set", "analysis", "seeds", "base")
#: The analysis option that truncates the runs (run length by analysis alone) [s].
T_MAX = "t_max"


@dataclass(frozen=True, slots=True)
class Setting:
    """One change from the reference: scene overrides ``{"section.key": value}``,
    analysis options (``vibroseg.analysis.AnalysisOptions`` fields), or a
    number of seeds. An analysis setting re-analyses the runs of ``base`` (a scene
    setting or the reference); ``analysis["t_max"]`` truncates them first."""

    name: str
    kind: str
    overrides: dict[str, Any] = field(default_factory=dict)
    analysis: dict[str, Any] = field(default_factory=dict)
    n_seeds: int | None = None
    base: str = REFERENCE


@dataclass(frozen=True, slots=True)
class TradeoffSpec:
    """A study: size ratios ``k``, ``seeds``, the base scene, the settings (the
    reference first), the relative ``tolerance`` on each metric of ``metrics``
    and the number of ``workers``; ``lam``: alpha as a ratio of means at this
    lambda (None: the mean of the runs' own alpha at the analysis' lambda)."""

    k: tuple[float, ...]
    seeds: tuple[int, ...]
    scene: Scene
    settings: tuple[Setting, ...]
    tolerance: float = 0.1
    metrics: tuple[str, ...] = ("alpha", "U", "h_end")
    workers: int = 1
    lam: float | None = None

    def setting(self, name: str) -> Setting:
        for s in self.settings:
            if s.name == name:
                return s
        raise ConfigError(
            f"no setting {name!r}; settings: {', '.join(s.name for s in self.settings)}"
        )

    def scene_of(self, setting: Setting) -> Scene:
        return (
            self.scene.with_overrides(setting.overrides) if setting.kind == "scene" else self.scene
        )


def expand_settings(entries: list[dict[str, Any]], where: str = "tradeoff") -> tuple[Setting, ...]:
    """Settings from the ``[[setting]]`` tables, the reference first.

    A table with ``set`` is a scene setting, with ``analysis`` an analysis
    setting, with ``seeds`` (an integer) a seeds setting; exactly one of the
    three. Names must be unique.
    """
    out = [Setting(REFERENCE, "reference")]
    for i, e in enumerate(entries):
        unknown = sorted(set(e) - set(_SETTING_KEYS))
        if unknown:
            raise ConfigError(
                f"{where}: unknown key {unknown[0]!r} in [[setting]] {i + 1}; "
                f"valid keys: {', '.join(_SETTING_KEYS)}"
            )
        given = [key for key in ("set", "analysis", "seeds") if key in e]
        if len(given) != 1 or "name" not in e:
            raise ConfigError(
                f"{where}: [[setting]] {i + 1} needs a name and exactly one of set, analysis, seeds"
            )
        name = str(e["name"])
        if "base" in e and given[0] != "analysis":
            raise ConfigError(f"{where}: base is for analysis settings only (setting {name!r})")
        if name in (s.name for s in out):
            raise ConfigError(f"{where}: setting name {name!r} is used twice")
        if given[0] == "set":
            out.append(Setting(name, "scene", overrides=dict(e["set"])))
        elif given[0] == "analysis":
            base = str(e.get("base", REFERENCE))
            out.append(Setting(name, "analysis", analysis=dict(e["analysis"]), base=base))
        else:
            n = e["seeds"]
            if not (isinstance(n, int) and n >= 2):
                raise ConfigError(f"{where}: seeds of setting {name!r} must be an integer >= 2")
            out.append(Setting(name, "seeds", n_seeds=n))
    return tuple(out)


def load_tradeoff(path: str | Path, *, reduced: bool = False) -> TradeoffSpec:
    """Read a tradeoff file: ``[tradeoff]``, ``[scene.*]`` and ``[[setting]]`` tables.

    With ``reduced``, the ``[tradeoff.reduced]`` table replaces ``k``, ``seeds``
    and ``duration`` and keeps only the settings it lists (``settings = [...]``).
    """
    data = load_toml(path)
    table = dict(data.get("tradeoff", {}))
    unknown = sorted(set(table) - set(_SPEC_KEYS))
    if unknown:
        raise ConfigError(
            f"{path}: unknown [tradeoff] key {unknown[0]!r}; valid keys: {', '.join(_SPEC_KEYS)}"
        )
    settings = expand_settings(list(data.get("setting", [])), str(path))
    scene = Scene.from_toml(path)
    red = table.pop("reduced", {})
    if reduced:
        if not red:
            raise ConfigError(f"{path} has no [tradeoff.reduced] table")
        keep = set(red.get("settings", [s.name for s in settings])) | {REFERENCE}
        missing = keep - {s.name for s in settings}
        if missing:
            raise ConfigError(
                f"{path}: [tradeoff.reduced] lists unknown settings {sorted(missing)}"
            )
        settings = tuple(s for s in settings if s.name in keep)
        table.update({k: red[k] for k in ("k", "seeds") if k in red})
        if "duration" in red:
            scene = scene.with_overrides({"numerics.duration": red["duration"]})
    seeds = table.get("seeds", 3)
    seeds = tuple(range(1, seeds + 1)) if isinstance(seeds, int) else tuple(seeds)
    metrics = tuple(table.get("metrics", ("alpha", "U", "h_end")))
    bad = [m for m in metrics if m not in METRICS]
    if bad:
        raise ConfigError(f"{path}: unknown metric {bad[0]!r}; valid metrics: {', '.join(METRICS)}")
    spec = TradeoffSpec(
        k=tuple(float(k) for k in table.get("k", (6.0,))),
        seeds=seeds,
        scene=scene,
        settings=settings,
        tolerance=float(table.get("tolerance", 0.1)),
        metrics=metrics,
        workers=int(table.get("workers", 1)),
        lam=float(table["lambda"]) if "lambda" in table else None,
    )
    scene_settings = {s.name for s in spec.settings if s.kind in ("reference", "scene")}
    for s in spec.settings:
        if s.kind == "analysis" and s.base not in scene_settings:
            raise ConfigError(
                f"{path}: base {s.base!r} of setting {s.name!r} is not the reference or a "
                f"scene setting"
            )
        t_max = s.analysis.get(T_MAX)
        duration = spec.scene_of(spec.setting(s.base)).numerics.duration
        if t_max is not None and not (isinstance(t_max, int | float) and 0 < t_max <= duration):
            raise ConfigError(f"{path}: t_max of setting {s.name!r} must be in (0, {duration:g}]")
    for s in spec.settings:
        spec.scene_of(s)  # validates every override now, not hours into the study
        if s.n_seeds is not None and s.n_seeds > len(spec.seeds):
            raise ConfigError(f"{path}: setting {s.name!r} uses {s.n_seeds} seeds of {len(seeds)}")
    return spec


# ----------------------------------------------------------------- statistics
def compare(rows: list[dict[str, Any]], spec: TradeoffSpec) -> list[dict[str, Any]]:
    """The table of tradeoff.csv from per-run rows.

    ``rows`` has one dict per (setting, k, seed) with ``setting``, ``k``,
    ``seed``, ``status``, ``cost_per_sim_s`` [CPU (else wall) s per simulated s, one
    core], ``cost_s`` [CPU s of the run] and the metrics (None or NaN when missing);
    with ``spec.lam``, also ``W`` and ``net`` (:func:`tradeoff_stats.run_forces`).
    Seeds settings are derived here from the reference rows.
    """

    def pick(setting: str, k: float) -> list[dict[str, Any]]:
        return [r for r in rows if r["setting"] == setting and r["k"] == k]

    out: list[dict[str, Any]] = []
    for s in spec.settings:
        for k in spec.k:
            ref = pick(REFERENCE, k)
            mine = pick(s.name if s.kind in ("reference", "scene", "analysis") else REFERENCE, k)
            if s.kind == "seeds":
                mine = sorted(mine, key=lambda r: r["seed"])[: s.n_seeds]
            n_failed = sum(r.get("status") != RunStatus.COMPLETE for r in mine)
            n_used = s.n_seeds or len(spec.seeds)  # the cost of an estimate from n_used seeds
            cost = _nanmean([r["cost_per_sim_s"] for r in mine]) * n_used
            ref_cost = _nanmean([r["cost_per_sim_s"] for r in ref]) * len(spec.seeds)
            cost_s = _nanmean([r.get("cost_s") for r in mine]) * n_used
            ref_cost_s = _nanmean([r.get("cost_s") for r in ref]) * len(spec.seeds)
            if s.kind == "analysis" and T_MAX not in s.analysis:
                # the same runs; the analysis costs seconds
                base = pick(s.base, k)
                cost = _nanmean([r["cost_per_sim_s"] for r in base]) * n_used
                cost_s = _nanmean([r.get("cost_s") for r in base]) * n_used
            speed = ref_cost_s / cost_s if np.isfinite(cost_s) and cost_s else ref_cost / cost
            for metric in spec.metrics:
                rec = {
                    "setting": s.name, "kind": s.kind, "k": k, "metric": metric,
                    "cost_per_sim_s": cost, "ref_cost_per_sim_s": ref_cost, "cost_s": cost_s,
                    "ref_cost_s": ref_cost_s, "speedup": speed if cost else float("nan"),
                    "pareto": False, "n_failed": n_failed,
                }  # fmt: skip
                if metric == "alpha" and spec.lam is not None:
                    rec.update(ts.alpha_comparison(mine, ref, CONFIDENCE, spec.tolerance))
                else:
                    rec.update(
                        mean_comparison(_values(mine, metric), _values(ref, metric), spec.tolerance)
                    )
                out.append(rec)
    for k in spec.k:
        for metric in spec.metrics:
            sel = [r for r in out if r["k"] == k and r["metric"] == metric
                   and r["kind"] != "seeds" and r["n_failed"] == 0]  # fmt: skip
            key = "cost_s" if all(np.isfinite(r["cost_s"]) for r in sel) else "cost_per_sim_s"
            front = pareto_front(
                np.array([r[key] for r in sel]),
                np.array([abs(r["rel_error"]) for r in sel]),
            )
            for r, f in zip(sel, front, strict=True):
                r["pareto"] = bool(f)
    return out


def _values(rows: list[dict[str, Any]], metric: str) -> np.ndarray:
    return np.array([np.nan if r.get(metric) is None else float(r[metric]) for r in rows])


def _nanmean(values: list[Any]) -> float:
    v = np.array([np.nan if x is None else float(x) for x in values])
    return float(np.nanmean(v)) if np.isfinite(v).any() else float("nan")


def recommend(table: list[dict[str, Any]], spec: TradeoffSpec) -> dict[str, Any]:
    """The cheapest setting whose runs all completed and whose every primary metric,
    at every k, is not significantly different from the reference (with a finite
    interval) and close to it: within ``spec.tolerance`` or, with ``spec.lam`` set
    (alpha at a fixed lambda), within the reference's own interval (``name = None``
    when none is). Candidates: scene settings, and with ``spec.lam`` also the run-length
    (``t_max``) analysis settings, whose overrides are their base's plus the duration.

    The primary metrics are ``alpha`` when every reference run gave one (with
    ``spec.lam``: when the reference's ratio-of-means alpha is defined), else
    ``U`` and ``h_end``. Returns the setting's name, overrides, speed-up and evidence.
    """
    ref_alpha = [r for r in table if r["setting"] == REFERENCE and r["metric"] == "alpha"]
    have_alpha = bool(ref_alpha) and all(
        np.isfinite(r["mean"]) if spec.lam is not None else r["n"] == len(spec.seeds)
        for r in ref_alpha
    )
    primary = ["alpha"] if have_alpha else [m for m in ("U", "h_end") if m in spec.metrics]
    close = "within_ref_ci" if spec.lam is not None else "within_tolerance"
    candidates = []
    for s in spec.settings:
        truncated = s.kind == "analysis" and T_MAX in s.analysis and spec.lam is not None
        if s.kind != "scene" and not truncated:
            continue
        overrides = s.overrides
        if truncated:
            overrides = {**spec.setting(s.base).overrides, "numerics.duration": s.analysis[T_MAX]}
        rows = [r for r in table if r["setting"] == s.name and r["metric"] in primary]
        if rows and all(
            r[close] and not r["significant"] and r["n_failed"] == 0 and np.isfinite(r["diff_ci"])
            for r in rows
        ):
            candidates.append((max(r["speedup"] for r in rows), s, overrides, rows))
    if not candidates:
        return {"name": None, "primary_metrics": primary, "tolerance": spec.tolerance,
                "rule": close}  # fmt: skip
    speedup, best, overrides, rows = max(candidates, key=lambda c: c[0])
    return {
        "name": best.name,
        "overrides": overrides,
        "speedup": speedup,
        "primary_metrics": primary,
        "tolerance": spec.tolerance,
        "rule": close,
        "evidence": rows,
    }


def with_duration(spec: TradeoffSpec, duration: float) -> TradeoffSpec:
    """The same study with every run ``duration`` seconds long."""
    return replace(spec, scene=spec.scene.with_overrides({"numerics.duration": duration}))


# ----------------------------------------------------------------- running
SETTINGS_DIR = "settings"
RUNS_FILE = "runs.csv"
TABLE_FILE = "tradeoff.csv"
RESULT_FILE = "tradeoff.json"
FIGURE_FILE = "tradeoff.png"


def run_study(spec: TradeoffSpec, out: str | Path, *, progress: bool = True, echo=print) -> dict:
    """Run (resumably) and compare every setting of ``spec`` into ``out``.

    Scene settings (and the reference) are campaigns under
    ``out/settings/<name>/`` run by :func:`vibroseg.campaign.sweep`; analysis
    settings re-analyse the reference runs into ``out/settings/<name>/<run>/``.
    Writes ``runs.csv`` (one row per run), ``tradeoff.csv`` (:data:`TRADEOFF_COLUMNS`),
    ``tradeoff.json`` (spec, table, recommendation) and ``tradeoff.png``.
    """
    out = Path(out)
    for s in spec.settings:
        if s.kind not in ("reference", "scene"):
            continue
        camp = CampaignSpec(k=spec.k, seeds=spec.seeds, workers=spec.workers)
        result = sweep(out / SETTINGS_DIR / s.name, camp, spec.scene_of(s), progress=progress)
        echo(f"{s.name}: {result.summary_line()}")
    for s in spec.settings:
        if s.kind == "analysis":
            _reanalyse(out, s)
            echo(f"{s.name}: the runs of {s.base} re-analysed")
    rows = collect(spec, out)
    table = compare(rows, spec)
    rec = recommend(table, spec)
    write_results(spec, out, rows, table, rec)
    return {"rows": rows, "table": table, "recommendation": rec}


def _runs_of(out: Path, setting: str) -> list[tuple[dict[str, Any], Path]]:
    camp = Campaign(out / SETTINGS_DIR / setting)
    return [(e, camp.run_path(e["dir"])) for e in camp.index.values()]


def _reanalyse(out: Path, setting: Setting) -> None:
    """Analyse the base setting's runs with the setting's options into
    ``out/settings/<name>/<run>/`` (truncated copies there first with ``t_max``)."""
    opts: dict[str, Any] = {
        k: tuple(v) if isinstance(v, list) else v for k, v in setting.analysis.items()
    }
    t_max = opts.pop(T_MAX, None)
    options = AnalysisOptions(**opts)
    for _entry, path in _runs_of(out, setting.base):
        target = out / SETTINGS_DIR / setting.name / path.name
        target.mkdir(parents=True, exist_ok=True)
        try:
            source = RunDir(path)
            if t_max is not None:
                source = source.write_truncated(target, t_max)
            analysis = analyze(source, options)
            save_profile(analysis, analysis.write(target))
        except VibrosegError:
            continue  # the row shows no alpha for this run


def collect(spec: TradeoffSpec, out: str | Path) -> list[dict[str, Any]]:
    """One row per run of every setting: ``setting``, ``k``, ``seed``, ``status``,
    the CPU and wall seconds, the run's largest overlap (fraction of d), ``cost_per_sim_s`` (CPU s per simulated s; wall s for
    runs from before meta.json recorded ``cpu_time_s``), ``cost_s`` (the run's CPU s;
    a ``t_max`` setting's share of its base run, in proportion to the simulated time),
    the metrics and :data:`tradeoff_stats.FORCE_COLUMNS` (None when missing)."""
    out = Path(out)
    rows = []
    for s in spec.settings:
        if s.kind == "seeds":
            continue
        base = out / SETTINGS_DIR / (s.name if s.kind != "analysis" else s.base)
        if not base.is_dir():
            continue
        camp = Campaign(base)
        for entry in camp.index.values():
            path = camp.run_path(entry["dir"])
            if entry["k"] not in spec.k or entry["seed"] not in spec.seeds:
                continue
            meta = RunDir.read_meta(path) or {"status": RunStatus.MISSING}
            forces_dir = path if s.kind != "analysis" else out / SETTINGS_DIR / s.name / path.name
            forces = RunDir.read_forces(forces_dir)
            sim = _simulated_time(meta)
            rise = meta.get("rise") or {}
            if s.kind == "analysis" and T_MAX in s.analysis:  # the copy's meta has the base's
                rise = rise_of(RunDir(forces_dir), True) if forces is not None else {}
            wall, cpu = meta.get("wall_time_s"), meta.get("cpu_time_s")
            spent = cpu or wall
            per_sim = spent / sim if spent and sim else None
            run_sim = sim
            if s.kind == "analysis" and T_MAX in s.analysis and sim:
                run_sim = sim - _duration(meta) + float(s.analysis[T_MAX])
            rows.append({
                "setting": s.name, "k": float(entry["k"]), "seed": int(entry["seed"]),
                "status": meta.get("status"), "reason": meta.get("reason"),
                "wall_time_s": wall, "cpu_time_s": cpu, "simulated_s": run_sim,
                "max_overlap": meta.get("max_overlap_fraction"),
                "cost_per_sim_s": per_sim,
                "cost_s": per_sim * run_sim if per_sim and run_sim else None,
                "U": forces.rise.U if forces else rise.get("speed"), "h_end": rise.get("h_end"),
                "dpdy": forces.gradient.dpdy if forces else None,
                "alpha": forces.alpha if forces else None,
                "alpha_status": forces.status if forces else None,
                **ts.run_forces(forces, spec.lam),
            })  # fmt: skip
    return rows


def _duration(meta: dict[str, Any]) -> float:
    return float(((meta.get("scene") or {}).get("numerics") or {})["duration"])


def _simulated_time(meta: dict[str, Any]) -> float | None:
    n = (meta.get("scene") or {}).get("numerics") or {}
    if "duration" not in n:
        return None
    return float(n["duration"]) + float(n.get("settle_time", 0.0))


def write_results(spec: TradeoffSpec, out: str | Path, rows, table, rec) -> None:
    """runs.csv, tradeoff.csv, tradeoff.json and tradeoff.png into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows).to_csv(out / RUNS_FILE, index=False, float_format="%.6g")
    pd.DataFrame(table, columns=list(TRADEOFF_COLUMNS)).to_csv(
        out / TABLE_FILE, index=False, float_format="%.6g"
    )
    atomic_write_json(out / RESULT_FILE, {
        "k": spec.k, "seeds": spec.seeds, "tolerance": spec.tolerance, "metrics": spec.metrics,
        "lambda": spec.lam,
        "confidence": CONFIDENCE, "scene": spec.scene.to_dict(),
        "settings": [{"name": s.name, "kind": s.kind, "overrides": s.overrides,
                      "analysis": s.analysis, "n_seeds": s.n_seeds, "base": s.base}
                     for s in spec.settings],
        "recommendation": rec, "table": table,
    })  # fmt: skip
    cpu = all(np.isfinite(r["cost_s"]) for r in table)
    fig = plot.tradeoff_figure(
        table, spec.k, spec.metrics, spec.tolerance, "cost_s" if cpu else "cost_per_sim_s"
    )
    plot.save(fig, out / FIGURE_FILE, dpi=130)
