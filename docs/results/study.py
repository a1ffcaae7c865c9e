"""Run one of the packaged study campaigns (density, gamma) and publish it.

Usage: python docs/results/study.py NAME [CAMPAIGN_DIR] [--no-sweep] [--loadlog FILE]
       [--reference DIR] [--out DIR]      (CAMPAIGN_DIR defaults to /work/runs/NAME)

``--no-sweep`` publishes a campaign whose sweep ran elsewhere or in passes
(docs/results/run_studies.sh): what finished, timed from the runs' own meta.json.
``--loadlog FILE`` (lines ``<unix time> <contents of /proc/loadavg>``, as
bench/campaign_cost.py reads them) gives the load average over the runs' span.
``--reference DIR`` is a campaign over the same axis with other contacts (the density
study's first round at the paper's stiffness): each shared cell is compared with it.
``--out DIR`` writes the publication elsewhere (a trial); bench/results is then left alone.

1. ``vibroseg sweep --campaign NAME --out CAMPAIGN_DIR`` unless ``--no-sweep``.
2. The cost from the runs' meta.json (``cpu_time_s``, ``wall_time_s``, steps, start and
   finish): docs/results/NAME/cost.json and bench/results/study_NAME.json.
3. ``vibroseg map`` of the climb, the final height, the fitted speed and the rise speed
   over the study's axis and k.
4. docs/results/NAME/: summary.csv, cells.csv (one row per cell, the numbers the README
   quotes), the campaign file, the maps (CSV + PNG), README.md. Nothing here is typed
   by hand.
"""

from __future__ import annotations

import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd

from vibroseg.campaign import packaged as campaigns
from vibroseg.campaign import Campaign, load_campaign
from vibroseg.campaign.fit import climbed
from vibroseg.campaign.maps import map_name
from vibroseg.constants import SAMPLES_FILE, TRAJECTORY_FILE
from vibroseg.stats import diff_ci, mean_ci
from vibroseg.scene.initial import make_initial_state
from vibroseg.scene.model import Scene

sys.path.insert(0, str(Path(__file__).resolve().parent))
from study_text import LITERATURE, headline, readme  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
#: study -> its axis (the maps are this axis against k); "sink" is the density study's
#: second question (the intruder starts on top of the bed), published on its own
STUDIES = {
    "density": "particles.density_large",
    "gamma": "derived.gamma",
    "sink": "particles.density_large",
}
#: summary statuses of a run that has not ended (never started, or cut off)
UNFINISHED = ("missing", "running", "interrupted")
#: the maps each study publishes (vibroseg map --z)
MAPS = ("climb", "equilibrium_height", "fitted_speed", "rise_speed")
#: issue 13, "Cost": the studies in one hour of the 2-core machine
BUDGET_CPU_S = 2 * 3600.0
BUDGET_WALL_S = 3600.0


def commit_of(name: str, work: Path) -> str | None:
    """The commit the study ran from: docs/results/run_studies.sh appends one line
    ``CAMPAIGN COMMIT`` per sweep to WORK/COMMIT (WORK is the campaign folder's parent);
    a file holding a single commit (an older round) names it for every campaign."""
    for f in (work / "COMMIT", work.parent / "COMMIT"):
        if not f.is_file():
            continue
        lines = [line.split() for line in f.read_text().splitlines() if line.strip()]
        mine = [parts[1] for parts in lines if len(parts) == 2 and parts[0] == name]
        if mine:
            return mine[-1]
        if len(lines) == 1 and len(lines[0]) == 1:
            return lines[0][0]
    return None


def _num(df: pd.DataFrame, col: str) -> np.ndarray:
    return pd.to_numeric(df[col], errors="coerce").to_numpy(float)


def run_metas(camp: Campaign, *, speeds: bool = True) -> pd.DataFrame:
    """One row per run of the campaign that finished (complete or not): its directory,
    status, start and finish, engine wall and CPU seconds, simulated seconds, deepest
    overlap (meta.json); with ``speeds``, the fastest sampled disc (samples.npz, the one
    column that reads more than meta.json) and the speed limit the run recorded."""
    rows = []
    for entry in camp.index.values():
        path = camp.path / entry["dir"] / "meta.json"
        if not path.is_file():
            continue
        meta = json.loads(path.read_text())
        if not (meta.get("started") and meta.get("finished")):
            continue
        num = meta["scene"]["numerics"]
        rows.append(
            {
                "dir": entry["dir"],
                "status": meta["status"],
                "started": datetime.fromisoformat(meta["started"]),
                "finished": datetime.fromisoformat(meta["finished"]),
                "wall_time_s": meta.get("wall_time_s"),
                "cpu_time_s": meta.get("cpu_time_s"),
                "simulated_s": (meta.get("n_steps") or 0) * num["timestep"],
                "max_overlap": meta.get("max_overlap_fraction"),
                "fastest": (
                    fastest_disc(camp.path / entry["dir"] / SAMPLES_FILE) if speeds else math.nan
                ),
                "speed_limit": (meta.get("stability_limits") or {}).get("speed_limit"),
            }
        )
    return pd.DataFrame(rows)


def fastest_disc(path: Path) -> float:
    """The fastest sampled particle speed once the floor moves (t >= 0) [m/s], from a
    complete run's samples.npz (nan without one)."""
    if not path.is_file():
        return math.nan
    with np.load(path) as z:
        t, v = z["t"], z["v"]
    moving = t >= 0
    if not moving.any():
        return math.nan
    return float(np.sqrt((v[moving] ** 2).sum(axis=2)).max())


def load_over(loadlog: Path | None, t0: datetime, t1: datetime) -> dict:
    """Mean and largest 1-minute load average logged between t0 and t1."""
    if loadlog is None or not loadlog.is_file():
        return {"load_mean": None, "load_max": None, "load_samples": 0}
    a, b = t0.timestamp(), t1.timestamp()
    loads = [
        float(parts[1])
        for line in loadlog.read_text().splitlines()
        if len(parts := line.split()) >= 2 and a <= float(parts[0]) <= b
    ]
    if not loads:
        return {"load_mean": None, "load_max": None, "load_samples": 0}
    return {"load_mean": float(np.mean(loads)), "load_max": max(loads), "load_samples": len(loads)}


def cost(
    metas: pd.DataFrame, loadlog: Path | None, sweep_wall: float | None, argv: list[str]
) -> dict:
    """What the study's runs cost, from their meta.json (:func:`run_metas`)."""
    out: dict = {"runs_finished": len(metas), "command": " ".join(argv)}
    if metas.empty:
        return out
    t0, t1 = metas["started"].min(), metas["finished"].max()
    cpu = pd.to_numeric(metas["cpu_time_s"], errors="coerce")
    sim = metas["simulated_s"].sum()
    out |= {
        "cpu_time_s": float(cpu.sum()),
        "runs_with_cpu_time": int(cpu.notna().sum()),
        "cpu_s_per_simulated_s": float(cpu.sum() / sim) if sim else None,
        "simulated_s": float(sim),
        "sum_run_wall_time_s": float(pd.to_numeric(metas["wall_time_s"]).sum()),
        "span_wall_time_s": (t1 - t0).total_seconds(),
        "sweep_wall_time_s": sweep_wall,
        "first_start": t0.isoformat(),
        "last_finish": t1.isoformat(),
        **load_over(loadlog, t0, t1),
        "budget_cpu_time_s": BUDGET_CPU_S,
        "machine": {
            "nproc": os.cpu_count(),
            "platform": platform.platform(),
            "python": platform.python_version(),
        },
        "note": (
            "cpu_time_s: the engine thread's CPU seconds summed over every finished run "
            "(complete or stopped by the stability rule); span_wall_time_s: first run's "
            "start to last run's finish, 2 workers, every other process on the machine held "
            "at nice 19 (docs/results/run_studies.sh; load_mean, load_max: the 1-minute load "
            "average logged over that span)"
        ),
    }
    return out


def cells(df: pd.DataFrame, axis: str, metas: pd.DataFrame, scene: Scene) -> list[dict]:
    """Per (k, axis value): counts and the 95 % Student-t intervals over seeds of the
    climb h_end - h_start, h_end, h_start and the fitted U (every run with a fit)."""
    overlap = dict(zip(metas["dir"], metas["max_overlap"], strict=True)) if len(metas) else {}
    fastest = dict(zip(metas["dir"], metas["fastest"], strict=True)) if len(metas) else {}
    limit = dict(zip(metas["dir"], metas["speed_limit"], strict=True)) if len(metas) else {}
    rows = []
    ended = df[~df["status"].isin(UNFINISHED)]  # a cut-off run is in "not run", not here
    for (k, v), g in ended.groupby(["k", axis]):
        done = g[g["status"] == "complete"]
        h0, h1, u = _num(done, "h_start"), _num(done, "h_end"), _num(done, "U")
        d_large = float(k) * scene.particles.d_small
        rows.append(
            {
                "k": float(k),
                "value": float(v),
                "n_runs": len(g),
                "n": len(done),
                "rose": int((done["rise_status"] == "rose").sum()),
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
    done = df[df["status"] == "complete"]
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


def paper_check(ks: list[float]) -> list[dict]:
    """The paper campaign's runs (docs/results/paper/summary.csv: Gamma = 24.4, 10 s, 16
    snapshots per cycle, 12 seeds) at the study's k: runs that climbed and the interval of
    the fitted U of every run, a cross-check of the study's top Gamma with four times the
    seeds (that summary has no heights)."""
    path = ROOT / "docs" / "results" / "paper" / "summary.csv"
    if not path.is_file():
        return []
    df = pd.read_csv(path, dtype={"run_id": str, "dir": str})
    out = []
    for k in ks:
        done = df[(df["k"] == k) & (df["status"] == "complete")]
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
        row |= {"n_rose": c["rose"], "n_climbed_runs": c["climbed_runs"]}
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
        done = g[g["status"] == "complete"]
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


def plan(name: str, axis: str, df: pd.DataFrame) -> tuple[list[tuple], list[tuple]]:
    """The packaged campaign's grid (k, axis value, seed), and the part of it without a
    finished run (never started in a pass, or cut off)."""
    spec, _ = load_campaign(name)
    grid = [
        (float(k), float(v), int(s)) for k in spec.k for v in spec.vary[axis] for s in spec.seeds
    ]
    ended = df[~df["status"].isin(UNFINISHED)]
    have = {(float(r["k"]), round(float(r[axis]), 9), int(r["seed"])) for _, r in ended.iterrows()}
    return grid, [g for g in grid if (g[0], round(g[1], 9), g[2]) not in have]


def publish(
    name: str,
    work: Path,
    *,
    sweep: bool,
    loadlog: Path | None,
    ref: Path | None,
    out: Path | None = None,
) -> dict:
    """Publish into ``out`` (default docs/results/NAME; only then also bench/results)."""
    bench = out is None
    out = out or ROOT / "docs" / "results" / name
    out.mkdir(parents=True, exist_ok=True)
    exe = Path(sys.executable).with_name("vibroseg")
    sweep_wall = None
    if sweep:
        t0 = time.perf_counter()
        proc = subprocess.run(
            [str(exe), "sweep", "--campaign", name, "--out", str(work), "--no-progress"],
            capture_output=True,
            text=True,
        )
        sweep_wall = time.perf_counter() - t0
        print(proc.stdout, proc.stderr, sep="\n")
        if proc.returncode not in (0, 3):
            raise SystemExit(f"sweep failed with exit {proc.returncode}")
    camp = Campaign(work)
    df = camp.summary()
    axis = STUDIES[name]
    argv = ["python", "docs/results/study.py", *sys.argv[1:]]
    metas = run_metas(camp)
    spent = cost(metas, loadlog, sweep_wall, argv)
    text = json.dumps(spent, indent=2) + "\n"
    (out / "cost.json").write_text(text)
    if bench:
        (ROOT / "bench" / "results" / f"study_{name}.json").write_text(text)
    (out / "wall_time.json").unlink(missing_ok=True)  # the first round's, replaced by cost.json
    for z in MAPS:
        subprocess.run([str(exe), "map", str(work), "--x", axis, "--y", "k", "--z", z], check=True)
        for ext in ("csv", "png"):
            shutil.copy(work / f"{map_name(axis, 'k', z)}.{ext}", out)
    shutil.copy(work / Campaign.SUMMARY_FILE, out / "summary.csv")
    shutil.copy(campaigns.find(name), out / f"{name}.toml")
    scene = camp.scene
    cs = cells(df, axis, metas, scene)
    read = sink_reading if name == "sink" else reading
    if name == "sink":
        sink_cells(cs, camp, df, axis)
    cells_table(cs, scene.particles.d_small, axis, read).to_csv(
        out / "cells.csv", index=False, float_format="%.6g"
    )
    refs, ref_scene = [], None
    if ref is not None:
        ref_camp = Campaign(ref)
        ref_scene = ref_camp.scene
        shutil.copy(ref_camp.path / Campaign.SUMMARY_FILE, out / "reference_summary.csv")
        refs = compare_reference(cs, ref_camp, axis)
    others = {name: spent}
    for other in set(STUDIES) - {name}:
        f = ROOT / "bench" / "results" / f"study_{other}.json"
        if f.is_file():
            others[other] = json.loads(f.read_text())
    commit = commit_of(name, work)
    grid, not_run = plan(name, axis, df)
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
            for k in sorted({c["k"] for c in cs})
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
        "commit": commit,
        "paper_check": paper_check(sorted({c["k"] for c in cs})) if name == "gamma" else [],
    }
    (out / "README.md").write_text(readme(context))
    (out / "headline.md").write_text(headline(context))
    return spent


def main(argv: list[str]) -> None:
    if not argv or argv[0] not in STUDIES:
        raise SystemExit(f"study must be one of {', '.join(STUDIES)}; got {argv[:1]!r}")
    name, rest = argv[0], argv[1:]
    opts: dict[str, Path] = {}
    for flag in ("--loadlog", "--reference", "--out"):
        if flag in rest:
            i = rest.index(flag)
            if i + 1 >= len(rest):
                raise SystemExit(f"{flag} needs a path")
            opts[flag] = Path(rest[i + 1])
            del rest[i : i + 2]
    sweep = "--no-sweep" not in rest
    rest = [a for a in rest if a != "--no-sweep"]
    where = Path(rest[0]) if rest else Path("/work/runs") / name
    spent = publish(
        name,
        where,
        sweep=sweep,
        loadlog=opts.get("--loadlog"),
        ref=opts.get("--reference"),
        out=opts.get("--out"),
    )
    print(json.dumps(spent, indent=2))


if __name__ == "__main__":
    main(sys.argv[1:])
