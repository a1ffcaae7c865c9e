"""What a campaign is doing (``vibroseg status``): runs by status, reasons, the
running ones with their host and process, and an estimate of the time left.

Everything is read through :class:`Campaign` and :class:`~vibroseg.rundir.RunDir`.
Whether a running run's process is alive can only be told on the host that runs
it (``os.kill(pid, 0)``); elsewhere ``alive`` is None. The time left is the steps
still to do over the measured speed: the running runs' own heartbeat
(``progress.json``), the queued runs' steps over the mean speed of the runs that
finished, divided among as many parallel runs as are running now (at least one).
"""

from __future__ import annotations

import math
import os
import socket
from collections import Counter
from pathlib import Path
from typing import Any

from vibroseg.campaign.directory import Campaign
from vibroseg.records import RunStatus
from vibroseg.rundir import RunDir
from vibroseg.scene.schedule import Schedule

#: The statuses ``vibroseg status`` counts, in the order it prints them.
STATUSES = (
    RunStatus.COMPLETE,
    RunStatus.RUNNING,
    RunStatus.INTERRUPTED,
    RunStatus.FAILED,
    RunStatus.UNSTABLE,
    RunStatus.QUEUED,
)


def pid_alive(host: str | None, pid: Any) -> bool | None:
    """True/False when ``host`` is this machine and ``pid`` is (not) a live process;
    None when it cannot be told here."""
    if host != socket.gethostname() or not isinstance(pid, int) or pid <= 0:
        return None
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def campaign_status(path: str | Path) -> dict[str, Any]:
    """The state of the campaign in ``path`` (see the module docstring); JSON-ready."""
    camp = Campaign(path)
    camp.record  # noqa: B018 - refuses a folder that is not a campaign
    runs = []
    for entry in camp.index.values():
        runs.append(_run(camp, entry))
    counts = Counter(r["status"] for r in runs)
    reasons = Counter(
        f"{r['status']}: {r['reason']}"
        for r in runs
        if r["reason"] and r["status"] != RunStatus.COMPLETE
    )
    done = [r for r in runs if r["status"] == RunStatus.COMPLETE and _finite(r["steps_per_s"])]
    mean_speed = sum(r["steps_per_s"] for r in done) / len(done) if done else None
    running = [r for r in runs if r["status"] == RunStatus.RUNNING and r["alive"] is not False]
    left_running = [r["seconds_left"] for r in running if r["seconds_left"] is not None]
    queued_steps = sum(
        r["total_steps"]
        for r in runs
        if r["status"] != RunStatus.COMPLETE
        and r not in running
        and r["status"] != RunStatus.UNSTABLE
    )
    parallel = max(1, len(running))
    eta = None
    if mean_speed or left_running:
        speed = mean_speed or (sum(r["steps_per_s"] or 0 for r in running) / parallel) or None
        queued_s = queued_steps / speed / parallel if speed else None
        if queued_s is not None or not queued_steps:
            eta = (max(left_running) if left_running else 0.0) + (queued_s or 0.0)
    return {
        "campaign": str(camp.path),
        "n_runs": len(runs),
        "counts": {s: counts.get(s, 0) for s in STATUSES},
        "reasons": dict(reasons.most_common()),
        "running": [r for r in runs if r["status"] == RunStatus.RUNNING],
        "mean_steps_per_s": mean_speed,
        "seconds_left": eta,
        "estimate": (
            "running runs: their steps left over their own speed; the others: their steps "
            f"over the mean speed of the finished runs, {parallel} at a time"
        ),
        "this_host": socket.gethostname(),
        "runs": runs,
    }


def _run(camp: Campaign, entry: dict[str, Any]) -> dict[str, Any]:
    path = camp.run_path(entry["dir"])
    meta = RunDir.read_meta(path)
    row: dict[str, Any] = {
        "k": entry["k"],
        "seed": entry["seed"],
        "dir": entry["dir"],
        "status": RunStatus.QUEUED,
        "reason": None,
        "host": None,
        "pid": None,
        "alive": None,
        "steps_per_s": None,
        "seconds_left": None,
        "total_steps": 0,
    }
    if meta is None:
        row["total_steps"] = _steps(camp, entry)
        return row
    status = str(meta.get("status"))
    if status == RunStatus.COMPLETE and not RunDir(path, require_complete=False).is_complete:
        status = RunStatus.FAILED  # says complete but its files are not all there
    row.update(
        status=status,
        reason=meta.get("reason"),
        host=meta.get("host"),
        pid=meta.get("pid"),
        steps_per_s=meta.get("steps_per_s"),
        total_steps=_meta_steps(meta),
    )
    if status == RunStatus.RUNNING:
        row["alive"] = pid_alive(row["host"], row["pid"])
        beat = RunDir.read_progress(path) or {}
        speed, step, total = beat.get("steps_per_s"), beat.get("step"), beat.get("total_steps")
        if speed is not None and _finite(speed) and speed > 0 and step is not None and total:
            row.update(steps_per_s=speed, seconds_left=max(total - step, 0) / speed)
            row["total_steps"] = max(total - step, 0)
        if row["alive"] is False:
            row["reason"] = "its process is gone (killed?): a sweep re-run redoes or resumes it"
    return row


def _meta_steps(meta: dict[str, Any]) -> int:
    s = meta.get("schedule") or {}
    return int(s.get("settle_steps", 0)) + int(s.get("production_steps", 0))


def _steps(camp: Campaign, entry: dict[str, Any]) -> int:
    """Steps of a run not started yet (its k and seed on the campaign's scene; the
    duration and time step, which set the count, are the campaign's)."""
    try:
        scene = camp.scene.with_overrides(
            {"particles.size_ratio": float(entry["k"]), "numerics.seed": int(entry["seed"])}
        )
    except Exception:  # noqa: BLE001 - an estimate only
        return 0
    sched = Schedule.for_scene(scene)
    return sched.settle_steps + sched.production_steps


def _finite(x: Any) -> bool:
    return isinstance(x, int | float) and math.isfinite(x)


def format_status(status: dict[str, Any]) -> str:
    """The human summary of :func:`campaign_status`."""
    c = status["counts"]
    lines = [
        f"{status['campaign']}: {status['n_runs']} runs: "
        + ", ".join(f"{c[s]} {s}" for s in STATUSES if c[s])
    ]
    for why, n in status["reasons"].items():
        lines.append(f"  {n} x {why}")
    for r in status["running"]:
        alive = {True: "alive", False: "NOT alive", None: "unknown from this host"}[r["alive"]]
        if r["pid"] is None:
            alive = "no pid recorded: started by an older vibroseg"
        left = f", {_hms(r['seconds_left'])} left" if r["seconds_left"] is not None else ""
        lines.append(
            f"  running: k = {r['k']:g}, seed {r['seed']} on {r['host']} pid {r['pid']} "
            f"({alive}{left})"
        )
    eta = status["seconds_left"]
    lines.append(
        f"time left: about {_hms(eta)} ({status['estimate']})"
        if eta is not None
        else "time left: unknown (no run has measured its speed yet)"
    )
    return "\n".join(lines)


def _hms(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}h{s % 3600 // 60:02d}m{s % 60:02d}s"
