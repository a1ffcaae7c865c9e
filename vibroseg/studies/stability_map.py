"""Where runs go unstable: a map over time step x contact stiffness.

Each cell of the map is one short run of a small bed at a time step given as a
fraction of the shortest contact duration t_c = pi sqrt(m_eff / k) (so the
same column means the same resolution whatever the stiffness), with
``numerics.check_timestep = false``. For each cell the map records

- the regime predicted from t_c (:func:`predicted_regime`);
- what the run did: complete, or unstable with the detector's reason
  (:mod:`vibroseg.engine.stability`; LAMMPS errors mid-run are ``engine_error``);
- an *independent* check of a completed run (:func:`independent_check`): the
  deepest overlap recomputed from the positions (not from the engine's contact
  list), the kinetic energy against the largest a vibrated bed can hold and its
  trend, the bed's centre of mass, and the two-body restitution of the
  small-small and small-wall contacts measured in the engine at the same time
  step (:func:`two_body_restitution`).

A completed run that the independent check calls unstable is a *detector miss*
(the map says so loudly). A completed run that is sane but whose contacts no
longer give the target restitution is *inaccurate*: that is what
``numerics.min_steps_per_contact`` (the refusal of ``vibroseg run``) must guard
against. See docs/stability.md.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from vibroseg.errors import ConfigError, UnstableRunError
from vibroseg.records import RunStatus
from vibroseg.run.execute import run_scene
from vibroseg.rundir import RunDir
from vibroseg.scene.io import load_toml
from vibroseg.scene.model import Scene
from vibroseg.storage import atomic_write_json
from vibroseg.studies.stability_checks import (
    ACCURATE_OVERLAP,
    INACCURATE,
    INSANE,
    INSANE_OVERLAP,
    RESTITUTION_TOLERANCE,
    SANE,
    SANE_KE_FACTOR,
    SANE_KE_REFERENCE,
    independent_check,
    predicted_regime,
    two_body_restitution,
)
from vibroseg.viz import figures as plot

_COLOURS = {SANE: "#4daf4a", INACCURATE: "#ffd92f", "caught": "#e41a1c", INSANE: "#000000"}
#: Columns of stability.csv, in order.
MAP_CSV, MAP_JSON, MAP_FIGURE = "stability.csv", "stability.json", "stability.png"
MAP_COLUMNS = (
    "bed", "dt_over_tc", "stiffness_scale", "timestep", "contact_time_min", "steps_per_contact",
    "min_steps_per_contact", "regime", "refused_by_run", "status", "reason", "fail_time",
    "wall_time_s", "steps_per_s", "detector_max_overlap", "overlap_from_positions",
    "ke_max_factor", "ke_vs_finest", "com_ok", "e_target", "e_small_small", "e_small_wall",
    "e_error", "verdict", "detector_miss", "why",
)  # fmt: skip


@dataclass(frozen=True, slots=True)
class BedSpec:
    """One row of the map: a bed (preset plus overrides) and the grid to sweep.

    ``duration`` and ``settle_time`` [s]; ``dt_over_tc`` are time steps as
    fractions of the scene's shortest contact duration; ``stiffness_scale`` are
    values of ``contact.stiffness_scale``.
    """

    name: str
    preset: str
    duration: float
    settle_time: float
    dt_over_tc: tuple[float, ...]
    stiffness_scale: tuple[float, ...]
    overrides: dict[str, Any] = field(default_factory=dict)
    seed: int = 1

    def scene(self, ratio: float, scale: float) -> Scene:
        """The scene of one cell (time step ``ratio`` t_c at stiffness ``scale``)."""
        base = Scene.preset(self.preset).with_overrides(
            {
                **self.overrides,
                "contact.stiffness_scale": scale,
                "numerics.duration": self.duration,
                "numerics.settle_time": self.settle_time,
                "numerics.seed": self.seed,
                "numerics.check_timestep": False,
            }
        )
        return base.with_overrides({"numerics.timestep": ratio * base.contact_time_min})


def load_stability_campaign(path: str | Path) -> list[BedSpec]:
    """Read a stability map file (the packaged one is vibroseg/campaign/packaged/stability.toml):
    one ``[[bed]]`` table per bed.

    Keys of a bed: ``name``, ``preset``, ``duration``, ``settle_time``,
    ``dt_over_tc`` (list), ``stiffness_scale`` (list), optional ``seed`` and
    ``set`` (a table of ``"section.key" = value`` overrides).
    """
    data = load_toml(path)
    beds = data.get("bed")
    if not isinstance(beds, list) or not beds:
        raise ConfigError(f"{path}: needs at least one [[bed]] table")
    valid = {"name", "preset", "duration", "settle_time", "dt_over_tc", "stiffness_scale",
             "seed", "set"}  # fmt: skip
    out = []
    for i, bed in enumerate(beds):
        unknown = set(bed) - valid
        if unknown:
            raise ConfigError(
                f"{path}: unknown key(s) {', '.join(sorted(unknown))} in [[bed]] {i + 1}; "
                f"valid keys: {', '.join(sorted(valid))}"
            )
        try:
            spec = BedSpec(
                name=str(bed.get("name", bed["preset"])),
                preset=str(bed["preset"]),
                duration=float(bed["duration"]),
                settle_time=float(bed["settle_time"]),
                dt_over_tc=tuple(float(r) for r in bed["dt_over_tc"]),
                stiffness_scale=tuple(float(s) for s in bed["stiffness_scale"]),
                overrides=dict(bed.get("set", {})),
                seed=int(bed.get("seed", 1)),
            )
        except KeyError as exc:
            raise ConfigError(f"{path}: [[bed]] {i + 1} lacks the key {exc.args[0]!r}") from None
        spec.scene(spec.dt_over_tc[0], spec.stiffness_scale[0])  # validates the overrides
        out.append(spec)
    return out


@dataclass
class Cell:
    """One cell of the map (the columns of stability.csv; units in MAP_COLUMNS' docs)."""

    bed: str
    dt_over_tc: float
    stiffness_scale: float
    timestep: float
    contact_time_min: float
    steps_per_contact: float
    min_steps_per_contact: float
    regime: str
    refused_by_run: bool
    status: str = ""
    reason: str = ""
    fail_time: float = float("nan")
    wall_time_s: float = float("nan")
    steps_per_s: float = float("nan")
    detector_max_overlap: float = float("nan")
    overlap_from_positions: float = float("nan")
    ke_max_factor: float = float("nan")
    ke_vs_finest: float = float("nan")
    ke_mean: float = float("nan")
    com_ok: bool | None = None
    e_target: float = float("nan")
    e_small_small: float = float("nan")
    e_small_wall: float = float("nan")
    e_error: float = float("nan")
    verdict: str = ""
    detector_miss: bool = False
    why: str = ""

    def row(self) -> dict[str, Any]:
        d = asdict(self)
        return {k: d[k] for k in MAP_COLUMNS}


def run_cell(
    bed: BedSpec,
    ratio: float,
    scale: float,
    out: str | Path,
    restitution_cache: dict | None = None,
    ke_reference: float | None = None,
) -> Cell:
    """Run one cell into ``out`` and classify it.

    ``ke_reference`` is the mean kinetic energy [J/m] of the same bed and
    stiffness at the finest time step (None for that cell itself).
    """
    scene = bed.scene(ratio, scale)
    cell = Cell(
        bed=bed.name,
        dt_over_tc=ratio,
        stiffness_scale=scale,
        timestep=scene.numerics.timestep,
        contact_time_min=scene.contact_time_min,
        steps_per_contact=scene.steps_per_contact,
        min_steps_per_contact=scene.numerics.min_steps_per_contact,
        regime=predicted_regime(scene),
        refused_by_run=scene.steps_per_contact < scene.numerics.min_steps_per_contact,
        e_target=scene.restitution,
    )
    cache = restitution_cache if restitution_cache is not None else {}
    key = (round(ratio, 12), round(scale, 12), scene.particles.mass_model)
    if key not in cache:
        cache[key] = (two_body_restitution(scene, "small"), two_body_restitution(scene, "wall"))
    cell.e_small_small, cell.e_small_wall = cache[key]
    errs = [abs(e - cell.e_target) / cell.e_target for e in cache[key]]
    cell.e_error = float("nan") if any(math.isnan(e) for e in errs) else max(errs)
    start = time.perf_counter()
    try:
        run_scene(
            scene,
            out,
            progress=False,
            overwrite=True,
            extra_meta={"stability_cell": {"dt_over_tc": ratio, "stiffness_scale": scale}},
        )
        cell.status = RunStatus.COMPLETE
    except UnstableRunError as exc:
        cell.status, cell.reason = RunStatus.UNSTABLE, exc.reason
        cell.fail_time = float("nan") if exc.time is None else exc.time
    meta = RunDir(out, require_complete=False).meta
    cell.wall_time_s = time.perf_counter() - start
    cell.steps_per_s = float(meta.get("steps_per_s") or float("nan"))
    cell.detector_max_overlap = float(meta.get("max_overlap_fraction") or float("nan"))
    if cell.status == RunStatus.COMPLETE:
        check = independent_check(scene, out, ke_reference)
        for k in ("overlap_from_positions", "ke_max_factor", "ke_vs_finest", "ke_mean", "com_ok"):
            setattr(cell, k, check[k])
        problems, inaccuracies = list(check["problems"]), list(check["inaccuracies"])
        if any(e > 1.0 for e in cache[key] if not math.isnan(e)):
            problems.append("a two-body contact gains energy (e > 1)")
        if math.isnan(cell.e_error) or cell.e_error > RESTITUTION_TOLERANCE:
            inaccuracies.append(
                f"restitution off by {cell.e_error:.1%} (> {RESTITUTION_TOLERANCE:.0%})"
            )
        if problems:
            cell.verdict, cell.detector_miss = INSANE, True
            cell.why = "; ".join(problems + inaccuracies)
        elif inaccuracies:
            cell.verdict, cell.why = INACCURATE, "; ".join(inaccuracies)
        else:
            cell.verdict = SANE
    else:
        cell.verdict, cell.why = "caught", f"detector: {cell.reason}"
    return cell


def stability_map(campaign: str | Path, out: str | Path, *, echo=print) -> list[Cell]:
    """Run every cell of ``campaign`` (one at a time) and write the map into ``out``:
    ``stability.csv``, ``stability.json`` (cells and a summary) and
    ``stability.png``. Cell run directories go to ``out/runs/``.
    """
    out = Path(out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    cells: list[Cell] = []
    cache: dict = {}
    for bed in load_stability_campaign(campaign):
        for scale in bed.stiffness_scale:
            ke_ref = None
            for ratio in sorted(bed.dt_over_tc):
                cell = run_cell(
                    bed,
                    ratio,
                    scale,
                    out / "runs" / f"{bed.name}_s{scale:g}_r{ratio:.4g}",
                    cache,
                    ke_ref,
                )
                if ke_ref is None:
                    ke_ref = cell.ke_mean if math.isfinite(cell.ke_mean) else None
                cells.append(cell)
                flag = "  <-- DETECTOR MISS" if cell.detector_miss else ""
                echo(
                    f"{bed.name:6s} dt/tc={ratio:<7.4g} scale={scale:<5g} {cell.regime:15s} "
                    f"{cell.status:9s} {cell.reason:15s} {cell.verdict:10s} "
                    f"e={cell.e_small_small:.3f}/{cell.e_small_wall:.3f}{flag}"
                )
    write_map(cells, out)
    return cells


def summarize(cells: list[Cell]) -> dict[str, Any]:
    """The map's conclusions: detector misses, what the time-step refusal of
    ``vibroseg run`` admits, and where each bed first stops being sane."""
    admitted = [c for c in cells if not c.refused_by_run]

    def brief(c: Cell) -> dict[str, Any]:
        keys = ("bed", "dt_over_tc", "stiffness_scale", "status", "reason", "verdict", "why")
        return {k: getattr(c, k) for k in keys}

    first_bad = {}
    for bed in dict.fromkeys(c.bed for c in cells):
        for scale in sorted({c.stiffness_scale for c in cells if c.bed == bed}):
            row = sorted(
                (c for c in cells if c.bed == bed and c.stiffness_scale == scale),
                key=lambda c: c.dt_over_tc,
            )
            unstable = [c.dt_over_tc for c in row if c.verdict in ("caught", INSANE)]
            first_bad[f"{bed} scale {scale:g}"] = min(unstable, default=None)
    return {
        "n_cells": len(cells),
        "n_complete": sum(c.status == RunStatus.COMPLETE for c in cells),
        "n_caught": sum(c.status != RunStatus.COMPLETE for c in cells),
        "detector_misses": [brief(c) for c in cells if c.detector_miss],
        "admitted_unstable": [brief(c) for c in admitted if c.verdict in ("caught", INSANE)],
        "admitted_inaccurate": [brief(c) for c in admitted if c.verdict == INACCURATE],
        "first_unstable_dt_over_tc": first_bad,
        "thresholds": {
            "insane_overlap": INSANE_OVERLAP,
            "accurate_overlap": ACCURATE_OVERLAP,
            "sane_ke_factor": SANE_KE_FACTOR,
            "sane_ke_reference": SANE_KE_REFERENCE,
            "restitution_tolerance": RESTITUTION_TOLERANCE,
        },
    }


def write_map(cells: list[Cell], out: str | Path) -> None:
    """Write stability.csv, stability.json and stability.png into ``out``."""
    out = Path(out)
    pd.DataFrame([c.row() for c in cells], columns=list(MAP_COLUMNS)).to_csv(
        out / MAP_CSV, index=False, float_format="%.6g"
    )
    atomic_write_json(
        out / MAP_JSON, {"summary": summarize(cells), "cells": [asdict(c) for c in cells]}
    )
    fig = plot.stability_map_figure(
        cells, _COLOURS, dark=("caught", INSANE), tolerance=RESTITUTION_TOLERANCE
    )
    plot.save(fig, out / MAP_FIGURE, dpi=130)
