"""How long a sweep will take, before it starts: what it has left to do, priced by the
per-run estimate of :mod:`vibroseg.run.estimate`.

A sweep is priced by what it has left to do (:func:`sweep_plan`): in a campaign
directory that already holds runs, each planned run's state is the one the sweep will
find (:func:`vibroseg.campaign.resume.plan_states`), so complete and unstable runs
cost nothing, a cut-off run costs the steps after its checkpoint and an extended run
the steps of its added duration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from vibroseg.campaign.directory import Campaign
from vibroseg.campaign.resume import plan_states
from vibroseg.campaign.spec import ROLE_SWEEP, CampaignSpec, RunTask, plan_runs
from vibroseg.records import RunState
from vibroseg.run.estimate import campaign_seconds, run_steps, steps_per_s
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene
from vibroseg.scene.schedule import Schedule


def sweep_scenes(spec: CampaignSpec, scene: Scene) -> list[Scene]:
    """The scene of every run a campaign spec asks for (k x axis values x seeds), before
    the executor skips the ones already done. Axis values are counted but priced at the
    base scene's step count (an axis over the time step or the duration is not)."""
    ks = spec.k or (scene.particles.size_ratio,)
    n_points = math.prod(len(v) for v in getattr(spec, "vary", {}).values())
    per_k = n_points * len(spec.seeds)
    return [
        s for k in ks for s in [scene.with_overrides({"particles.size_ratio": float(k)})] * per_k
    ]


def sweep_seconds(spec: CampaignSpec, scene: Scene) -> float:
    """Estimated wall time of a whole sweep on ``spec.n_workers`` processes [s], as if
    nothing were done yet (:func:`sweep_plan` subtracts what a directory holds)."""
    return campaign_seconds(sweep_scenes(spec, scene), spec.n_workers)


#: Run states (:func:`vibroseg.campaign.resume.plan_states`) that integrate time steps.
STATES_TO_RUN = tuple(s for s in RunState if s.simulates)


@dataclass(frozen=True, slots=True)
class SweepPlan:
    """What a sweep has left to do: ``n_todo`` of its ``n_runs`` runs integrate steps,
    ``steps`` in all, in about ``seconds`` on ``workers`` processes. ``tasks`` and
    ``states`` (run id -> state) are None when the directory holds no campaign of this
    engine yet (every run is then to do)."""

    n_runs: int
    n_todo: int
    steps: int
    seconds: float
    workers: int
    tasks: list[RunTask] | None = None
    states: dict[str, str] | None = None

    def what(self) -> str:
        """``this sweep (3 of 12 runs to do, on 2 workers)``, for :func:`announcement`."""
        return (
            f"this sweep ({self.n_todo} of {self.n_runs} runs to do, "
            f"on {self.workers} worker{'s' if self.workers != 1 else ''})"
        )


def planned_tasks(
    directory: str | Path, spec: CampaignSpec, scene: Scene, *, role: str = ROLE_SWEEP
) -> list[RunTask] | None:
    """The runs :func:`vibroseg.campaign.executor.sweep` will plan in ``directory``, with
    their ids, from the engine name and version its ``campaign.json`` records (the
    parent process never loads the engine); None when there is no campaign.json or it
    records another engine. After an engine upgrade every id changes and the sweep
    redoes every run, which this cannot see."""
    camp = Campaign(directory)
    if not (camp.path / Campaign.CAMPAIGN_FILE).is_file():
        return None
    info = camp.record.get("engine") or {}
    if info.get("name") != spec.engine:
        return None
    ks = spec.k or (scene.particles.size_ratio,)
    return plan_runs(scene, ks, spec.seeds, info, engine=spec.engine, role=role, vary=spec.vary)


def sweep_plan(directory: str | Path, spec: CampaignSpec, scene: Scene) -> SweepPlan:
    """How much of the sweep of ``spec`` into ``directory`` is left, and its estimated
    wall time on ``spec.n_workers`` processes. Complete runs (analysed or only to be
    re-analysed) and unstable ones cost nothing; a cut-off run costs its steps after its
    checkpoint; an extended run, the steps of its added duration; the others, a whole run.
    Every value of the grid is checked first (:meth:`CampaignSpec.validate`)."""
    spec.validate(scene)
    workers = spec.n_workers
    tasks = planned_tasks(directory, spec, scene)
    if tasks is None:  # nothing of this engine is done: every run, each at its own scene
        ks = spec.k or (scene.particles.size_ratio,)
        fresh = plan_runs(scene, ks, spec.seeds, {}, engine=spec.engine, vary=spec.vary)
        scenes = [t.scene for t in fresh]  # (their ids, without the engine version, unused)
        steps = sum(run_steps(s) for s in scenes)
        return SweepPlan(
            len(scenes), len(scenes), steps, campaign_seconds(scenes, workers), workers
        )
    camp = Campaign(directory)
    states, sources = plan_states(camp, tasks, spec.engine)
    todo = [t for t in tasks if states[t.run_id] in STATES_TO_RUN]
    steps_of = [_steps_left(camp, t, states[t.run_id], sources.get(t.run_id)) for t in todo]
    seconds = sum(n / steps_per_s(t.scene) for n, t in zip(steps_of, todo, strict=True))
    seconds /= max(1, min(workers, len(todo)))
    return SweepPlan(len(tasks), len(todo), sum(steps_of), seconds, workers, tasks, states)


def _steps_left(camp: Campaign, task: RunTask, state: str, source: str | None) -> int:
    """Steps a run in ``state`` still integrates (a whole run when unknown)."""
    total = run_steps(task.scene)
    if state == RunState.RESUME:  # a checkpoint's step counts from the start of vibration
        step = (RunDir.read_checkpoint(camp.run_path(task)) or {}).get("step")
        production = Schedule.for_scene(task.scene).production_steps
        return max(production - int(step), 0) if step is not None else total
    if state == RunState.EXTEND and source is not None:
        meta = RunDir.read_meta(source) or {}
        done = (meta.get("scene") or {}).get("numerics", {}).get("duration")
        if done is not None:
            before = task.scene.with_overrides({"numerics.duration": float(done)})
            return max(total - run_steps(before), 0)
    return total
