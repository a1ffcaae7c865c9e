"""One run, end to end: scene → initial state → engine → run directory.

``meta.json`` is written with status ``running`` before the engine starts and
rewritten last with the final status; a run killed in between (even by
SIGKILL) therefore never reads as complete. An unstable or failed run keeps its
partial trajectory as ``trajectory.partial.csv`` for diagnosis and has no
``samples.npz`` or ``trajectory.csv``.
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import socket
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from vibroseg import __version__
from vibroseg.analysis.rise import rise_planned_cycles, rise_speed
from vibroseg.constants import (
    GRAVITY,
    INITIAL_DATA_FILE,
    META_FILE,
    RUN_SCHEMA,
    TRAJECTORY_COLUMNS,
)
from vibroseg.engine import DEFAULT_ENGINE, Engine, EngineResult, get_engine, run_options
from vibroseg.engine.datafile import write_data_file
from vibroseg.engine.restart import RestartPoint, clear_checkpoints, last_checkpoint
from vibroseg.engine.stability import limits as stability_limits
from vibroseg.errors import ConfigError, EngineError, UnstableRunError
from vibroseg.records import RunStatus
from vibroseg.run import stop_rule
from vibroseg.rundir import (
    PROGRESS_FILE,
    RunDir,
    SampleRecorder,
    atomic_write_json,
    atomic_write_text,
    format_trajectory,
    prepare_run_dir,
)
from vibroseg.scene.initial import make_initial_state
from vibroseg.scene.model import Scene
from vibroseg.scene.schedule import FLOOR_MOTION, Schedule
from vibroseg.storage import identity

#: How the scene maps onto the engine, recorded in every run's metadata.
CONVENTIONS = {
    "units": "SI; in 2D with disc masses, masses are kg per m of depth and forces N per m",
    "floor_motion": FLOOR_MOTION,
    "settling": "the bed settles for numerics.settle_time on a still floor at y = -A first",
    "contact_stiffness": "PFC ball stiffnesses in series (contact.stiffness_rule)",
    "damping": "normal restitution e = exp(-pi zeta / sqrt(1 - zeta^2)), same for every pair",
    "branch_vector": "pairs: x_i - x_j (minimum image); walls: centre of i minus the contact point",
    "contact_force": "force on particle i from partner j (j < 0: wall)",
    "intruder_index": 0,
}


def run_id(scene: Scene, engine_info: dict[str, Any], deck_text: str) -> str:
    """A run's identity: hash of the scene, the rendered deck and the engine version."""
    return identity(
        {
            "scene": scene.to_dict(),
            "deck": deck_text,
            "engine": engine_info.get("name"),
            "engine_version": engine_info.get("version"),
        }
    )


#: The duration at which :func:`lineage` renders the deck (any fixed value would do).
LINEAGE_DURATION = 1.0


def lineage(scene: Scene, engine_info: dict[str, Any], engine: str) -> str:
    """A run's identity without its duration budget: the hash of the scene without
    ``numerics.duration``, the deck rendered at :data:`LINEAGE_DURATION`, and the
    engine and its version. Runs of one lineage differ only in how long they run,
    so a shorter complete one can be extended instead of rerun (docs/long-runs.md)."""
    ref = scene.with_overrides({"numerics.duration": LINEAGE_DURATION})
    data = scene.to_dict()
    data["numerics"] = {k: v for k, v in data["numerics"].items() if k != "duration"}
    return identity(
        {
            "scene": data,
            "deck": get_engine(engine).render(ref),
            "engine": engine_info.get("name"),
            "engine_version": engine_info.get("version"),
        }
    )


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def run_scene(
    scene: Scene,
    out: str | Path,
    *,
    engine: str = DEFAULT_ENGINE,
    progress: bool = True,
    overwrite: bool = False,
    extra_meta: dict[str, Any] | None = None,
    probe_forced_timestep: bool = True,
    checkpoint_every: float = 0.0,
    resume: bool = False,
) -> RunDir:
    """Run ``scene`` into the directory ``out`` and return it, read back.

    A time step forced past the resolution limit (``numerics.check_timestep =
    false``) is checked after the run against the same bed at half the step
    (:func:`probe_forced_timestep`); ``probe_forced_timestep = False`` skips that
    (the probe itself uses it).

    ``checkpoint_every`` [s of simulated time] writes a restart point that often
    (0: never); with ``resume``, a run directory of the same run id that was cut
    off after a checkpoint is continued from its last one instead of being redone.
    The scene's run-length rule (``numerics.stop_rule``, :mod:`vibroseg.run.stop_rule`)
    is handed to the engine. Both need an engine that can (its ``capabilities``:
    ``stops_early``, ``restartable``); ConfigError otherwise.

    Raises
    ------
    UnstableRunError, EngineError
        After recording the status and reason in ``meta.json``.
    KeyboardInterrupt
        After recording status ``interrupted``.
    """
    if not (isinstance(checkpoint_every, int | float) and checkpoint_every >= 0):
        raise ConfigError(
            f"checkpoint_every must be a number of seconds >= 0 (0: no checkpoints); "
            f"got {checkpoint_every!r}",
            parameter="checkpoint_every",
        )
    eng = get_engine(engine)
    rule = stop_rule.for_scene(scene)
    # what the engine cannot do is refused before it is probed (info may start it)
    options = run_options(eng, stop_rule=rule, checkpoint_every=checkpoint_every)
    info = eng.info()
    deck_text = eng.render(scene)
    rid = run_id(scene, info, deck_text)
    point, old = (last_checkpoint(Path(out)), RunDir.read_meta(out)) if resume else (None, None)
    if (
        point is not None
        and old
        and old.get("run_id") == rid
        and old.get("status") != RunStatus.COMPLETE
    ):
        options = run_options(eng, stop_rule=rule, checkpoint_every=checkpoint_every, restart=point)
        return _resume(scene, Path(out).resolve(), eng, old, point, progress, options)
    run_dir = prepare_run_dir(out, overwrite=overwrite)
    schedule = Schedule.for_scene(scene)
    meta: dict[str, Any] = {
        "schema": RUN_SCHEMA,
        "status": RunStatus.RUNNING,
        "reason": None,
        "run_id": rid,
        "lineage": lineage(scene, info, engine),
        "checkpoint_every": checkpoint_every,
        "scene_hash": scene.scene_hash(),
        "scene": scene.to_dict(),
        "derived": scene.derived(),
        "stability_limits": stability_limits(scene),
        "conventions": CONVENTIONS,
        "seed": scene.numerics.seed,
        "engine": info,
        "schedule": {
            "settle_steps": schedule.settle_steps,
            "production_steps": schedule.production_steps,
            "n_samples": int(schedule.sample_steps.size),
        },
        "vibroseg_version": __version__,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "platform": platform.platform(),
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "started": _now(),
        **(extra_meta or {}),
    }
    atomic_write_json(run_dir / META_FILE, meta)
    write_data_file(make_initial_state(scene), run_dir / INITIAL_DATA_FILE)
    result = EngineResult(recorder=SampleRecorder(np.zeros(0), np.zeros(0), np.zeros(0, np.int8)))
    _integrate(scene, run_dir, eng, meta, result, progress, probe_forced_timestep, options)
    return RunDir(run_dir)


def _resume(
    scene: Scene,
    run_dir: Path,
    eng: Engine,
    meta: dict[str, Any],
    point: RestartPoint,
    progress: bool,
    options: dict[str, Any],
) -> RunDir:
    """Continue the cut-off run in ``run_dir`` from its checkpoint ``point``; ``options``
    are the engine's run options (:func:`vibroseg.engine.run_options`), ``point`` in
    them."""
    meta = dict(meta)
    meta.setdefault("resumed", []).append({"step": point.step, "at": _now()})
    meta.update(status=RunStatus.RUNNING, reason=None, host=socket.gethostname(), pid=os.getpid())
    atomic_write_json(run_dir / META_FILE, meta)
    assert point.samples is not None  # a checkpoint holds the samples up to it
    rec = SampleRecorder.from_arrays(point.samples, periodic_width=scene.periodic_width)
    result = EngineResult(recorder=rec)
    _integrate(scene, run_dir, eng, meta, result, progress, True, options)
    return RunDir(run_dir)


def _integrate(
    scene: Scene,
    run_dir: Path,
    eng: Engine,
    meta: dict[str, Any],
    result: EngineResult,
    progress: bool,
    probe: bool,
    options: dict[str, Any],
) -> None:
    """Run the engine with its run ``options`` and record the outcome (meta.json last,
    whatever happens)."""
    status, reason = RunStatus.FAILED, None
    try:
        eng.run(scene, run_dir, result, progress=progress, **options)
        if probe and is_forced(scene):
            meta["timestep_probe"] = probe_forced_timestep_run(scene, eng.name, result.recorder)
        status = RunStatus.COMPLETE
    except UnstableRunError as exc:
        status, reason = RunStatus.UNSTABLE, str(exc)
        meta["instability"] = {"reason": exc.reason, "detail": exc.detail, "time": exc.time}
        raise
    except EngineError as exc:
        status, reason = RunStatus.FAILED, str(exc).splitlines()[0]
        raise
    except KeyboardInterrupt:
        status, reason = RunStatus.INTERRUPTED, "interrupted (SIGINT or SIGTERM)"
        raise
    except Exception as exc:
        status, reason = RunStatus.FAILED, f"{type(exc).__name__}: {exc}"
        raise
    finally:
        _finish(scene, run_dir, meta, result, status, reason)


#: Cycles of the half-step probe of a forced time step.
PROBE_CYCLES = 10
#: Largest ratio (either way) of the bed's mean kinetic energy at the forced step to
#: that at half the step. Sane forced cells of the stability map stay within 1.2; the
#: heated bed the other checks cannot see reaches 2.5 (docs/stability.md).
PROBE_KE_RATIO = 1.5


def is_forced(scene: Scene) -> bool:
    """True when the time step resolves a contact with fewer steps than required and
    the check was lifted (``numerics.check_timestep = false``)."""
    n = scene.numerics
    return not n.check_timestep and scene.steps_per_contact < n.min_steps_per_contact


def probe_forced_timestep_run(
    scene: Scene, engine: str, recorder: SampleRecorder
) -> dict[str, Any]:
    """Check a run at a forced time step against the same bed at half the step.

    A bed can heat up at a coarse step without any single particle, overlap or
    energy limit tripping (the stability map's last miss). Here the first
    ``PROBE_CYCLES`` vibration cycles are rerun from the same initial state at
    half the step, and the mean kinetic energies over those cycles are compared.
    A ratio beyond ``PROBE_KE_RATIO`` either way, or an unstable probe, makes the
    run unstable (reason ``forced_timestep``). Returns what was compared.
    """
    n = scene.numerics
    span = min(n.duration, PROBE_CYCLES * scene.period)
    half = scene.with_overrides({"numerics.timestep": n.timestep / 2, "numerics.duration": span})
    rows = recorder.trajectory_rows()
    t, ke = rows[:, 0], rows[:, TRAJECTORY_COLUMNS.index("ke")]
    with tempfile.TemporaryDirectory() as tmp:
        try:
            probe = run_scene(
                half,
                Path(tmp) / "probe",
                engine=engine,
                progress=False,
                probe_forced_timestep=False,
            )
        except UnstableRunError as exc:
            raise UnstableRunError(
                "forced_timestep", f"the same bed at half the step went unstable: {exc.detail}"
            ) from exc
        tp, kep = probe.trajectory["t"].to_numpy(), probe.trajectory["ke"].to_numpy()
    mass = float(recorder.mass.sum())
    v = max(scene.floor_peak_speed, (GRAVITY * scene.particles.d_small) ** 0.5)
    floor = 0.01 * 0.5 * mass * v * v  # keeps a still bed's near-zero energies comparable
    coarse = float(ke[t <= span].mean()) + floor
    fine = float(kep[tp <= span].mean()) + floor
    ratio = coarse / fine
    record = {
        "span_s": span,
        "ke_ratio": ratio,
        "limit": PROBE_KE_RATIO,
        "half_step": n.timestep / 2,
    }
    if not 1 / PROBE_KE_RATIO <= ratio <= PROBE_KE_RATIO:
        raise UnstableRunError(
            "forced_timestep",
            f"over the first {span:.3g} s the bed's mean kinetic energy is {ratio:.3g} x that "
            f"of the same bed at half the step (allowed {1 / PROBE_KE_RATIO:.3g}-{PROBE_KE_RATIO:g})",
        )
    return record


def _finish(
    scene: Scene,
    run_dir: Path,
    meta: dict[str, Any],
    result: EngineResult,
    status: str,
    reason: str | None,
) -> None:
    rec = result.recorder
    meta.update(
        status=status,
        reason=reason,
        finished=_now(),
        wall_time_s=result.wall_time_s,
        cpu_time_s=result.cpu_time_s,
        n_steps=result.n_steps,
        steps_per_s=result.steps_per_s,
        n_samples=len(rec),
        max_overlap_fraction=result.max_overlap,
    )
    if result.stop is not None:  # numerics.stop_rule on: what it decided, and the samples
        meta["stop_rule"] = result.stop
        meta["stopped_at_s"] = result.stop["stopped_at_s"]
        meta["stop_reason"] = result.stop["stop_reason"]
        if result.stop["stop_step"] is not None:
            meta["schedule"] = {
                **meta["schedule"],
                "planned_production_steps": meta["schedule"]["production_steps"],
                "production_steps": result.stop["stop_step"],
                "n_samples": len(rec),
            }
    if status == RunStatus.COMPLETE:
        rows = rec.write(run_dir)
        meta["rise"] = rise_record(scene, rows)
    elif len(rec):
        atomic_write_text(
            run_dir / "trajectory.partial.csv", format_trajectory(rec.trajectory_rows())
        )
    atomic_write_json(run_dir / META_FILE, meta)
    (run_dir / PROGRESS_FILE).unlink(missing_ok=True)  # not running any more
    if status == RunStatus.COMPLETE:
        clear_checkpoints(run_dir)


def rise_record(scene: Scene, rows: np.ndarray) -> dict[str, Any]:
    """The rise speed of the trajectory ``rows`` as meta.json records it."""
    y = rows[:, 4] if scene.particles.n_large else None
    return rise_speed(
        rows[:, 0],
        y,
        scene.period,
        min_climb=scene.particles.d_small,
        bed_com=rows[:, 6],
        planned_cycles=rise_planned_cycles(scene),
    ).to_dict()
