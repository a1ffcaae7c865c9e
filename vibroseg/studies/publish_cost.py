"""What a study's runs cost and on which commit they ran, read from the runs' own
meta.json and the sweep's logs (vibroseg.studies.publish): CPU and wall seconds, the load
average over the runs' span, the fastest sampled disc."""

from __future__ import annotations

import json
import math
import os
import platform
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibroseg.campaign import Campaign
from vibroseg.constants import SAMPLES_FILE

#: issue 13, "Cost": the studies in one hour of the 2-core machine
BUDGET_CPU_S = 2 * 3600.0


def commit_of(name: str, work: Path) -> str | None:
    """The commit the study ran from: scripts/run_studies.sh appends one line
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


def cost(metas: pd.DataFrame, loadlog: Path | None, command: str) -> dict[str, Any]:
    """What the study's runs cost, from their meta.json (:func:`run_metas`): CPU seconds,
    simulated seconds, the wall time from the first start to the last finish [s], the load
    average over that span (``loadlog``, :func:`load_over`), and ``command``, the command
    that published it. ``sweep_wall_time_s`` is None: the sweep runs on its own (the
    span is its wall time)."""
    out: dict[str, Any] = {"runs_finished": len(metas), "command": command}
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
        "sweep_wall_time_s": None,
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
            "at nice 19 (scripts/run_studies.sh; load_mean, load_max: the 1-minute load "
            "average logged over that span)"
        ),
    }
    return out
