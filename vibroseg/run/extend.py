"""Continue a complete run in place for more simulated time (``vibroseg extend``).

A restartable engine (``capabilities.restartable``: LAMMPS) leaves a restart point
``final`` at the end of every run (:mod:`vibroseg.engine.restart`). Extending reads
it, integrates the extra time with the same sampling schedule (the schedule of the
longer duration, whose first samples are the run's own), and replaces ``samples.npz``,
``trajectory.csv`` and the restart point with the continued series. The new
files are written under temporary names and put in place by
:func:`vibroseg.rundir.commit_files`, meta.json last: an extension killed at any
point leaves either the original complete run or the extended one, never a mix.
The old analysis is removed in the same commit and redone after it. What a
restart reproduces exactly and what it does not: docs/long-runs.md.
"""

from __future__ import annotations

import datetime as _dt
import math
from pathlib import Path
from typing import Any

import numpy as np

from vibroseg.analysis import AnalysisOptions, analyze
from vibroseg.constants import (
    FORCES_FILE,
    PROFILE_FIGURE,
    PROFILE_FILE,
    SAMPLES_FILE,
    TRAJECTORY_FILE,
)
from vibroseg.engine import Engine, EngineResult, engine_names, get_engine, require, run_options
from vibroseg.engine.restart import FINAL_STEM, read_point, restart_paths
from vibroseg.errors import ConfigError
from vibroseg.run.execute import lineage, rise_record, run_id
from vibroseg.rundir import PROGRESS_FILE, RunDir, SampleRecorder, commit_files
from vibroseg.scene.model import Scene
from vibroseg.scene.schedule import Schedule
from vibroseg.viz.figures import save_profile

#: Suffix of the files an extension writes before it commits them.
TEMP = ".extending"
_TEMP_STEM = FINAL_STEM + TEMP


def extend_run(
    path: str | Path,
    duration: float,
    *,
    progress: bool = False,
    analysis: AnalysisOptions | dict[str, Any] | None = None,
) -> RunDir:
    """Extend the complete run in ``path`` to ``duration`` seconds of vibration.

    Parameters
    ----------
    path : a complete run directory written by a restartable engine.
    duration : the new total duration [s]; longer than the run's.
    analysis : options of the analysis redone afterwards (default: those the run's
        forces.json recorded, else the defaults).

    Raises
    ------
    ConfigError
        (parameter ``duration``) not longer than the run; (``path``) not a complete
        run, not the run of a restartable engine, no restart point, or another engine
        version.
    UnstableRunError, EngineError
        When the continuation fails; the run directory is then as it was.
    """
    rd = RunDir(path, require_complete=False)
    if not rd.is_complete:
        raise ConfigError(
            f"run directory {rd.path} is not a complete run (status {rd.status})", parameter="path"
        )
    scene = rd.scene
    old = scene.numerics.duration
    if not (isinstance(duration, int | float) and math.isfinite(duration) and duration > old):
        raise ConfigError(
            f"duration must be a number of seconds longer than the run's {old:g} s; "
            f"got {duration!r}",
            parameter="duration",
        )
    if scene.numerics.stop_rule != "off":
        raise ConfigError(
            f"run directory {rd.path} was run with numerics.stop_rule="
            f"{scene.numerics.stop_rule!r}, which chose where it ended; extending it would "
            "continue a run past its own rule: rerun it with a longer numerics.duration",
            parameter="path",
        )
    engine = rd.meta["engine"]["name"]
    if engine not in engine_names():
        raise ConfigError(
            f"run directory {rd.path} was run with engine {engine!r}, which this vibroseg "
            f"does not have (it has {', '.join(engine_names())})",
            parameter="path",
        )
    eng = get_engine(engine)
    require(
        eng,
        "restartable",
        needs=f"run directory {rd.path}: extending it",
        cannot="restart",
        instead="rerun it with a longer numerics.duration",
        parameter="path",
    )
    point = read_point(rd.path, FINAL_STEM)
    if point is None:
        raise ConfigError(
            f"run directory {rd.path} has no restart point ({FINAL_STEM}.restart and "
            f"{FINAL_STEM}.state.npz): it was written before vibroseg kept them; rerun it",
            parameter="path",
        )
    info = eng.info()
    if info.get("version") != rd.meta["engine"].get("version"):
        raise ConfigError(
            f"run directory {rd.path} was run with {eng.title} "
            f"{rd.meta['engine'].get('version')}, this is {info.get('version')}: a "
            "continuation would mix two engines; rerun it",
            parameter="path",
        )
    analysis_options = _options(rd, analysis)
    for stale in rd.path.glob(f"*{TEMP}*"):  # left by an extension that was killed
        stale.unlink()
    new = scene.with_overrides({"numerics.duration": float(duration)})
    rec = SampleRecorder.from_arrays(rd.samples, periodic_width=scene.periodic_width)
    result = EngineResult(recorder=rec)
    started = _now()
    try:
        options = run_options(eng, restart=point, final_stem=_TEMP_STEM)
        eng.run(new, rd.path, result, progress=progress, **options)
        rows = rec.write(rd.path, suffix=TEMP)
    except BaseException:
        for stale in rd.path.glob(f"*{TEMP}*"):
            stale.unlink()
        raise
    meta = _extended_meta(rd.meta, new, eng, info, result, rows, started, old)
    final_restart, final_state = restart_paths(rd.path, FINAL_STEM)
    tmp_restart, tmp_state = restart_paths(rd.path, _TEMP_STEM)
    commit_files(
        rd.path,
        meta,
        {
            SAMPLES_FILE + TEMP: SAMPLES_FILE,
            TRAJECTORY_FILE + TEMP: TRAJECTORY_FILE,
            tmp_restart.name: final_restart.name,
            tmp_state.name: final_state.name,
        },
        remove=(FORCES_FILE, PROFILE_FILE, PROFILE_FIGURE),
    )
    (rd.path / PROGRESS_FILE).unlink(missing_ok=True)
    redone = analyze(rd.path, analysis_options)
    redone.write()
    save_profile(redone)
    return RunDir(rd.path)


def _options(rd: RunDir, analysis: AnalysisOptions | dict[str, Any] | None) -> AnalysisOptions:
    if isinstance(analysis, AnalysisOptions):
        return analysis
    if analysis is None:
        recorded = f.options if (f := RunDir.read_forces(rd.path)) else None
        analysis = recorded if isinstance(recorded, dict) else {}
    opts: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in analysis.items()}
    try:
        return AnalysisOptions(**opts)
    except TypeError:  # recorded by another vibroseg version: take the defaults
        return AnalysisOptions()


def _extended_meta(
    meta: dict[str, Any],
    scene: Scene,
    eng: Engine,
    info: dict[str, Any],
    result: EngineResult,
    rows: np.ndarray,
    started: str,
    old_duration: float,
) -> dict[str, Any]:
    meta = dict(meta)
    n_steps = int(meta.get("n_steps") or 0) + result.n_steps
    wall = float(meta.get("wall_time_s") or 0.0) + result.wall_time_s
    cpu = (
        None
        if meta.get("cpu_time_s") is None or result.cpu_time_s is None
        else float(meta["cpu_time_s"]) + result.cpu_time_s
    )
    extension = {
        "from_duration": old_duration,
        "to_duration": scene.numerics.duration,
        "previous_run_id": meta["run_id"],
        "n_steps": result.n_steps,
        "wall_time_s": result.wall_time_s,
        "cpu_time_s": result.cpu_time_s,
        "steps_per_s": result.steps_per_s,
        "started": started,
        "finished": _now(),
    }
    meta.setdefault("original_duration", old_duration)
    meta["extensions"] = [*meta.get("extensions", []), extension]
    meta.update(
        scene=scene.to_dict(),
        scene_hash=scene.scene_hash(),
        derived=scene.derived(),
        run_id=run_id(scene, info, eng.render(scene)),
        lineage=lineage(scene, info, eng.name),
        n_steps=n_steps,
        wall_time_s=wall,
        cpu_time_s=cpu,
        steps_per_s=n_steps / wall if wall > 0 else float("nan"),
        n_samples=len(result.recorder),
        max_overlap_fraction=max(meta.get("max_overlap_fraction") or 0.0, result.max_overlap),
        rise=rise_record(scene, rows),
    )
    meta["schedule"] = dict(
        meta.get("schedule", {}),
        production_steps=Schedule.for_scene(scene).production_steps,
        n_samples=len(result.recorder),
    )
    return meta


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
