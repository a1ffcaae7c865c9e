"""What a sweep re-run does with the runs it finds: resume, extend, or run.

- A run cut off (status ``running`` after a SIGKILL, ``interrupted``, ``failed``)
  that committed a checkpoint is continued from it (``resume``); without one it is
  redone (``run``).
- A planned run whose directory does not exist yet, when the campaign holds a
  complete run of the same lineage (:func:`vibroseg.run.execute.lineage`: the same scene,
  deck and engine but for ``numerics.duration``) that is shorter, is that run
  extended (:func:`vibroseg.run.extend.extend_run`) and its directory renamed to the
  planned one (``extend``). So lengthening a campaign's duration costs only the
  extra simulated time. A planned run shorter than an existing one is run afresh.

docs/long-runs.md has the design and what a continuation reproduces.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

from vibroseg.campaign.directory import Campaign, run_state
from vibroseg.campaign.spec import RunTask
from vibroseg.engine import get_engine
from vibroseg.engine.restart import FINAL_STEM, restart_paths
from vibroseg.records import RunState, RunStatus
from vibroseg.run.execute import lineage, run_scene
from vibroseg.run.extend import extend_run
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene


def plan_states(
    camp: Campaign, tasks: list[RunTask], engine: str
) -> tuple[dict[str, str], dict[str, str]]:
    """Each task's state (``done``, ``analyze``, ``unstable``, ``run``, ``resume``,
    ``extend``) by run id, and for ``extend`` the directory to extend. Runs of an
    engine that cannot restart (``capabilities.restartable``) are never resumed nor
    extended."""
    states: dict[str, str] = {t.run_id: run_state(camp.run_path(t)) for t in tasks}
    sources: dict[str, str] = {}
    if not get_engine(engine).capabilities.restartable:
        return {r: RunState.RUN if s == RunState.RESUME else s for r, s in states.items()}, sources
    missing = [
        t for t in tasks if states[t.run_id] == RunState.RUN and not camp.run_path(t).exists()
    ]
    if not missing:
        return states, sources
    info = camp.record.get("engine") or {}
    found = complete_by_lineage(camp)
    for t in missing:
        hit = found.get(lineage(t.scene, info, engine))
        # a run made with the run-length rule ended where its rule said: rerun, not extend
        if t.scene.numerics.stop_rule != "off":
            continue
        if hit is not None and hit[1] <= t.scene.numerics.duration:
            states[t.run_id], sources[t.run_id] = RunState.EXTEND, str(hit[0])
    return states, sources


def run_task(
    scene: dict[str, Any],
    out: str | Path,
    *,
    engine: str,
    state: str,
    source: str | None = None,
    checkpoint_every: float = 0.0,
    analysis: dict[str, Any] | None = None,
    extra_meta: dict[str, Any] | None = None,
) -> bool:
    """Run, resume or extend one run into ``out`` (in a worker). Returns True when
    the run was extended (its analysis is then already redone)."""
    out = Path(out)
    sc = Scene.from_dict(scene)
    if state == RunState.EXTEND and source is not None:
        extend_into(Path(source), out, sc.numerics.duration, analysis=analysis)
        return True
    run_scene(
        sc,
        out,
        engine=engine,
        progress=False,
        overwrite=True,
        extra_meta=extra_meta,
        checkpoint_every=checkpoint_every,
        resume=state == RunState.RESUME,
    )
    return False


def extend_into(
    source: Path, dest: Path, duration: float, *, analysis: dict[str, Any] | None = None
) -> RunDir:
    """Extend the complete run ``source`` to ``duration`` and rename it to ``dest``.
    Killed in between, the next sweep finds ``source`` complete at ``duration`` and
    only renames it."""
    meta = RunDir.read_meta(source) or {}
    done = (meta.get("scene") or {}).get("numerics", {}).get("duration")
    if done is None or done < duration:
        extend_run(source, duration, analysis=analysis)
    if source != dest:
        if dest.exists():  # a cut-off attempt of the planned run: not complete
            shutil.rmtree(dest)
        os.replace(source, dest)
    return RunDir(dest)


def complete_by_lineage(camp: Campaign) -> dict[str, tuple[Path, float]]:
    """The longest complete run of each lineage under the campaign's ``runs/`` that
    has its restart point."""
    best: dict[str, tuple[Path, float]] = {}
    for path in camp.run_dirs():
        meta = RunDir.read_meta(path)
        if not meta or meta.get("status") != RunStatus.COMPLETE or not meta.get("lineage"):
            continue  # runs written before lineages were recorded are never extended
        if not all(p.is_file() for p in restart_paths(path, FINAL_STEM)):
            continue  # no restart point to continue from: such a run is rerun
        duration = float(meta["scene"]["numerics"]["duration"])
        old = best.get(meta["lineage"])
        if old is None or duration > old[1]:
            best[meta["lineage"]] = (path, duration)
    return best
