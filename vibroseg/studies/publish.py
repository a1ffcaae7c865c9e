"""Publish a study campaign (density, gamma, sink): its summary, its cells with their
95 % intervals over seeds, its maps, its cost and a README in which nothing is typed by
hand (scripts/publish_study.py writes docs/results/NAME/ with it).

A study is a campaign over one scene axis against k, run by ``vibroseg sweep``; what is
published from its directory:

- ``summary.csv`` (one row per run), ``cells.csv`` (one row per cell of k and the axis:
  counts, climb, h_end, h_start, U and the height above rest, each with its 95 %
  Student-t interval over seeds, the deepest overlap, the fastest sampled disc, and the
  cell's reading), the campaign file;
- ``cost.json`` (vibroseg.studies.publish_cost);
- the maps of :data:`MAPS` over the axis and k (vibroseg.campaign.maps), CSV and PNG;
- ``README.md`` and ``headline.md`` (vibroseg.studies.publish_text).
"""

from __future__ import annotations

import json
import math
import re
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibroseg.campaign import Campaign, CampaignSpec, load_campaign
from vibroseg.campaign import packaged as campaigns
from vibroseg.campaign.fit import climbed
from vibroseg.campaign.maps import map_name, write_map
from vibroseg.constants import TRAJECTORY_FILE
from vibroseg.records import RiseStatus, RunStatus
from vibroseg.scene.initial import make_initial_state
from vibroseg.scene.model import Scene
from vibroseg.stats import diff_ci, mean_ci
from vibroseg.studies.literature import LITERATURE
from vibroseg.studies.publish_cost import BUDGET_CPU_S, commit_of, cost, run_metas
from vibroseg.studies.publish_text import headline, readme

#: study -> its axis (the maps are this axis against k); "sink" is the density study's
#: second question (the intruder starts on top of the bed), published on its own
STUDIES = {
    "density": "particles.density_large",
    "gamma": "derived.gamma",
    "sink": "particles.density_large",
}


#: summary statuses of a run that has not ended (never started, or cut off)
UNFINISHED = ("missing", "running", "interrupted")


#: the maps each study publishes (the quantities of vibroseg.campaign.maps.write_map)
MAPS = ("climb", "equilibrium_height", "fitted_speed", "rise_speed")


#: issue 13, "Cost": the studies in one hour of the 2-core machine (the CPU budget is
#: vibroseg.studies.publish_cost.BUDGET_CPU_S)
BUDGET_WALL_S = 3600.0


def _num(df: pd.DataFrame, col: str) -> np.ndarray:
    return pd.to_numeric(df[col], errors="coerce").to_numpy(float)


def cells(df: pd.DataFrame, axis: str, metas: pd.DataFrame, scene: Scene) -> list[dict]:
    """Per (k, axis value): counts and the 95 % Student-t intervals over seeds of the
    climb h_end - h_start, h_end, h_start and the fitted U (every run with a fit)."""
    overlap = dict(zip(metas["dir"], metas["max_overlap"], strict=True)) if len(metas) else {}
    fastest = dict(zip(metas["dir"], metas["fastest"], strict=True)) if len(metas) else {}
    limit = dict(zip(metas["dir"], metas["speed_limit"], strict=True)) if len(metas) else {}
    rows = []
    ended = df[~df["status"].isin(UNFINISHED)]  # a cut-off run is in "not run", not here
    for (k, v), g in ended.groupby(["k", axis]):
        done = g[g["status"] == RunStatus.COMPLETE]
        h0, h1, u = _num(done, "h_start"), _num(done, "h_end"), _num(done, "U")
        d_large = float(k) * scene.particles.d_small
        rows.append(
            {
                "k": float(k),
                "value": float(v),
                "n_runs": len(g),
                "n": len(done),
                "rose_runs": int((done["rise_status"] == RiseStatus.ROSE).sum()),
                "climbed_runs": int(climbed(done).sum()),
                "climb": mean_ci(h1 - h0),
                "climb_all": h1 - h0,
                "h_end": mean_ci(h1),
                "h_end_all": h1,
                "h_start": mean_ci(h0),
                "U": mean_ci(u),
                "U_all": u,
                "above_rest": mean_ci((h1 - d_large / 2) / scene.particles.d_small),
                "h_start_rest": mean_ci((h0 - d_large / 2) / scene.particles.d_small),
                "max_overlap": _deepest(g, overlap),
                "fastest": _largest([fastest.get(d) for d in g["dir"]]),
                "speed_limit": _largest([limit.get(d) for d in g["dir"]]),
            }
        )
    return rows


def _largest(values: list) -> float:
    found = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    return max(found) if found else math.nan


def reading(c: dict, d_small: float) -> str:
    """climbed: the climb's interval lies above one small diameter; stayed: below it;
    undecided: across it (one run: its value against one diameter, marked)."""
    mean, half, n = c["climb"]
    if n == 0:
        return "no complete run"
    half = half if n >= 2 else 0.0
    word = (
        "climbed" if mean - half > d_small else "stayed" if mean + half < d_small else "undecided"
    )
    return word + (" (one run)" if n == 1 else "")


def sink_cells(cs: list[dict], camp: Campaign, df: pd.DataFrame, axis: str) -> None:
    """Add to each cell of the sink study the intruder's height when the floor starts
    (the first row of each complete run's trajectory.csv, t = 0, after
    numerics.settle_time on a still floor) and the sink h_end - h_settled, per run; and
    its height as placed. The sink, not the climb from h_start, is what the reading uses:
    the bed's first lurch throws a light intruder up during the start-up transient, so
    h_start is not where it sat in the bed."""
    scene = camp.scene
    d = scene.particles.d_small
    done = df[df["status"] == RunStatus.COMPLETE]
    for c in cs:
        rows = done[(done["k"] == c["k"]) & (done[axis] == c["value"])]
        settled, end = [], []
        for _, r in rows.iterrows():
            traj = camp.path / str(r["dir"]) / TRAJECTORY_FILE
            first = pd.read_csv(traj, nrows=1)
            settled.append(float(first["intruder_y"].iloc[0]))
            end.append(float(r["h_end"]))
        rest = c["k"] * d / 2
        settled_a, end_a = np.asarray(settled), np.asarray(end)
        c["settled_rest"] = mean_ci((settled_a - rest) / d)
        c["sink"] = mean_ci(end_a - settled_a)
        c["sink_all"] = end_a - settled_a
        c["placed_rest"] = (placed_height(scene, c["k"]) - rest) / d


def placed_height(scene: Scene, k: float) -> float:
    """The intruder's height as placed (vibroseg.scene.initial; the lattice rows do not depend
    on the seed or the intruder's density)."""
    return float(make_initial_state(scene.with_overrides({"particles.size_ratio": k})).y[0])


def paper_check(ks: list[float], path: Path) -> list[dict[str, Any]]:
    """The paper campaign's runs (its published summary.csv, ``path``: Gamma = 24.4, 10 s,
    16 snapshots per cycle, 12 seeds) at the study's k: runs that climbed and the interval
    of the fitted U of every run, a cross-check of the study's top Gamma with four times
    the seeds (that summary has no heights); empty without the file."""
    if not path.is_file():
        return []
    df = pd.read_csv(path, dtype={"run_id": str, "dir": str})
    out = []
    for k in ks:
        done = df[(df["k"] == k) & (df["status"] == RunStatus.COMPLETE)]
        if done.empty:
            continue
        u = _num(done, "U")
        out.append({"k": k, "n": len(done), "climbed": int(climbed(done).sum()), "U": mean_ci(u)})
    return out


def sink_reading(c: dict, d_small: float) -> str:
    """sank: the interval of the sink h_end - h_settled (:func:`sink_cells`) lies below
    minus one small diameter; held: above it; undecided: across it (one run: its value,
    marked)."""
    mean, half, n = c["sink"]
    if n == 0:
        return "no complete run"
    half = half if n >= 2 else 0.0
    word = "sank" if mean + half < -d_small else "held" if mean - half > -d_small else "undecided"
    return word + (" (one run)" if n == 1 else "")


def cells_table(cs: list[dict], d_small: float, axis: str, read=None) -> pd.DataFrame:
    read = read or reading
    rows = []
    for c in cs:
        row = {"k": c["k"], axis: c["value"], "n_runs": c["n_runs"], "n_complete": c["n"]}
        row |= {"n_rose": c["rose_runs"], "n_climbed_runs": c["climbed_runs"]}
        keys = ("climb", "h_end", "h_start", "U", "above_rest")
        for key in keys + (("sink", "settled_rest") if "sink" in c else ()):
            mean, half, n = c[key]
            row |= {key: mean, f"{key}_lo": mean - half, f"{key}_hi": mean + half}
            if key == "U":
                row["n_U"] = n
        row |= {"max_overlap": c["max_overlap"], "fastest": c["fastest"]}
        row |= {"speed_limit": c["speed_limit"], "reading": read(c, d_small)}
        rows.append(row)
    return pd.DataFrame(rows)


def neighbours(row: list[dict]) -> list[dict]:
    """Welch differences (next minus this) of climb, h_end and U between neighbouring
    values of one k."""
    out = []
    for a, b in zip(row, row[1:], strict=False):
        item = {"a": a["value"], "b": b["value"], "k": a["k"]}
        for key in ("climb", "h_end", "U"):
            d, half = diff_ci(b[f"{key}_all"], a[f"{key}_all"])
            item[key] = (d, half, bool(math.isfinite(half) and abs(d) > half))
        out.append(item)
    return out


def _deepest(g: pd.DataFrame, overlap: dict) -> float:
    """The deepest overlap of a cell's runs: meta.json's largest sampled overlap, or the
    overlap an unstable run was stopped at (its reason), whichever is larger."""
    found = [overlap.get(d) for d in g["dir"]]
    for reason in g["reason"].dropna().astype(str):
        m = re.search(r"an overlap of ([0-9.]+) diameters", reason)
        found.append(float(m.group(1)) if m else None)
    return _largest(found)


def compare_reference(cs: list[dict], ref: Campaign, axis: str) -> list[dict]:
    """Each cell against the reference campaign's cell of the same k and value: Welch
    differences (this minus reference) of h_end and climb, the reference's counts and
    its deepest overlap."""
    df = ref.summary()
    metas = run_metas(ref, speeds=False)
    overlap = dict(zip(metas["dir"], metas["max_overlap"], strict=True)) if len(metas) else {}
    out = []
    for c in cs:
        g = df[(df["k"] == c["k"]) & (df[axis] == c["value"])]
        if g.empty:
            continue
        done = g[g["status"] == RunStatus.COMPLETE]
        r_h1, r_h0 = _num(done, "h_end"), _num(done, "h_start")
        out.append(
            {
                "k": c["k"],
                "value": c["value"],
                "ref_runs": len(g),
                "ref_complete": len(done),
                "ref_overlap_stops": int(g["reason"].astype(str).str.contains("overlap").sum()),
                "ref_max_overlap": _deepest(g, overlap),
                "max_overlap": c["max_overlap"],
                "h_end": diff_ci(c["h_end_all"], r_h1),
                "climb": diff_ci(c["climb_all"], r_h1 - r_h0),
            }
        )
    return out


def plan(
    spec: CampaignSpec, axis: str, df: pd.DataFrame
) -> tuple[list[tuple[float, float, int]], list[tuple[float, float, int]]]:
    """The campaign file's grid (k, axis value, seed), and the part of it without a
    finished run (never started in a pass, or cut off)."""
    grid = [
        (float(k), float(v), int(s)) for k in spec.k for v in spec.vary[axis] for s in spec.seeds
    ]
    ended = df[~df["status"].isin(UNFINISHED)]
    have = {(float(r["k"]), round(float(r[axis]), 9), int(r["seed"])) for _, r in ended.iterrows()}
    return grid, [g for g in grid if (g[0], round(g[1], 9), g[2]) not in have]


def publish(
    name: str,
    work: str | Path,
    out: str | Path,
    *,
    regenerate: str,
    command: str,
    campaign_file: str | Path | None = None,
    loadlog: str | Path | None = None,
    reference: str | Path | None = None,
    paper_summary: str | Path | None = None,
    other_costs: Mapping[str, dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """Publish the study campaign in ``work`` into the folder ``out`` (created).

    Parameters
    ----------
    name : the study, a key of :data:`STUDIES` (its axis, its reading, its findings).
    work : the campaign directory ``vibroseg sweep`` wrote (complete or not: what
        finished is published, the rest is listed as not run).
    out : the publication's folder; nothing is written anywhere else but the maps,
        which ``vibroseg.campaign.maps.write_map`` draws into ``work`` first.
    regenerate : the README's first line after the title: the commands that remake
        the folder (the caller knows them; this module names no command-line flag).
    command : the command that ran this publication, recorded in cost.json.
    campaign_file : the campaign file whose grid is planned and which is copied into
        ``out`` as NAME.toml [default: the packaged campaign NAME].
    loadlog : lines ``<unix time> <contents of /proc/loadavg>`` over the sweep, for the
        load average over the runs' span (cost.json).
    reference : a campaign over the same axis with other contacts or another start,
        compared cell by cell (the density study's first round; for the sink study the
        density study).
    paper_summary : the paper campaign's published summary.csv, the cross-check of the
        gamma study's top Gamma (ignored by the other studies).
    other_costs : the cost.json of the other studies by name, for the studies' total
        against the budget.

    Returns
    -------
    dict : the cost record written to cost.json.
    """
    work, out = Path(work), Path(out)
    source = campaigns.find(name if campaign_file is None else campaign_file)
    spec, _ = load_campaign(source)
    log = None if loadlog is None else Path(loadlog)
    out.mkdir(parents=True, exist_ok=True)
    camp = Campaign(work)
    df = camp.summary()
    axis = STUDIES[name]
    metas = run_metas(camp)
    spent = cost(metas, log, command)
    (out / "cost.json").write_text(json.dumps(spent, indent=2) + "\n")
    (out / "wall_time.json").unlink(missing_ok=True)  # the first round's, replaced by cost.json
    for z in MAPS:
        for path in write_map(work, axis, "k", z).values():
            shutil.copy(path, out)
    shutil.copy(work / Campaign.SUMMARY_FILE, out / "summary.csv")
    shutil.copy(source, out / f"{name}.toml")
    scene = camp.scene
    cs = cells(df, axis, metas, scene)
    read = sink_reading if name == "sink" else reading
    if name == "sink":
        sink_cells(cs, camp, df, axis)
    cells_table(cs, scene.particles.d_small, axis, read).to_csv(
        out / "cells.csv", index=False, float_format="%.6g"
    )
    refs: list[dict[str, Any]] = []
    ref_scene = None
    if reference is not None:
        ref_camp = Campaign(reference)
        ref_scene = ref_camp.scene
        shutil.copy(ref_camp.path / Campaign.SUMMARY_FILE, out / "reference_summary.csv")
        refs = compare_reference(cs, ref_camp, axis)
    others = {name: spent, **{k: v for k, v in (other_costs or {}).items() if k != name}}
    grid, not_run = plan(spec, axis, df)
    ks = sorted({c["k"] for c in cs})
    context = {
        "grid": grid,
        "not_run": not_run,
        "name": name,
        "axis": axis,
        "camp": camp,
        "df": df,
        "cells": cs,
        "neighbours": [
            n
            for k in ks
            for n in neighbours(sorted((c for c in cs if c["k"] == k), key=lambda c: c["value"]))
        ],
        "reference": refs,
        "reference_scene": ref_scene,
        "cost": spent,
        "costs": others,
        "reading": read,
        "literature": LITERATURE[name],
        "maps": [map_name(axis, "k", z) for z in MAPS],
        "budget": BUDGET_CPU_S,
        "budget_wall": BUDGET_WALL_S,
        "commit": commit_of(name, work),
        "paper_check": (
            paper_check(ks, Path(paper_summary))
            if name == "gamma" and paper_summary is not None
            else []
        ),
        "regenerate": regenerate,
    }
    (out / "README.md").write_text(readme(context))
    (out / "headline.md").write_text(headline(context))
    return spent
