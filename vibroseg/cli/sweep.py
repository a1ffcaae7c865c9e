"""``vibroseg sweep``: run and analyse a size-ratio campaign, in parallel, resumably."""

from __future__ import annotations

import sys
import time
from typing import Any

import click

from vibroseg.cli import EXIT_PHYSICS
from vibroseg.cli import options as opt
from vibroseg.cli.output import CLI_LOGGER, json_mode, progress_enabled, result, say
from vibroseg.records import RunStatus

#: Statuses ``--json`` always lists the run ids of (empty when none).
LISTED_STATUSES = (RunStatus.COMPLETE, RunStatus.FAILED, RunStatus.UNSTABLE)


@click.command("sweep", context_settings=opt.CONTEXT_SETTINGS)
@opt.k_range
@opt.step
@opt.seeds()
@opt.vary
@opt.workers()
@opt.campaign_file(help="Campaign file (TOML): [campaign] and [scene.*] tables.")
@opt.scene_options
@opt.engine(default=None, help="DEM engine of every run.")
@opt.executor
@opt.scheduler
@opt.scheduler_file
@opt.cluster_options
@opt.retries
@opt.checkpoint_every(default=None)
@opt.out("Campaign directory (created; re-running resumes it).")
@opt.json_output
@opt.no_progress()
def sweep_command(
    k,
    step,
    seeds,
    vary,
    workers,
    campaign_file,
    preset,
    scene_file,
    assignments,
    engine,
    executor,
    scheduler,
    scheduler_file,
    cluster,
    retries,
    checkpoint_every,
    out,
    as_json,
    no_progress,
) -> None:
    """Run every (k, axis values, seed) of a campaign that is not done yet, and analyse it.

    Writes OUT/campaign.json, OUT/index.json, OUT/summary.csv and one run
    directory per run under OUT/runs (docs/campaigns.md). Exit status 3 when
    some runs did not complete (their reasons are in summary.csv). With --json,
    one JSON document on stdout at the end (the runs of this sweep, their ids and
    statuses, the wall time); every other line goes to stderr.
    """
    json_mode(as_json)
    from vibroseg.campaign import spec_from_options
    from vibroseg.campaign.executor import sweep

    spec = spec_from_options(
        campaign_file,
        k=k,
        step=step,
        seeds=seeds,
        vary=vary,
        workers=workers,
        engine=engine,
        executor=executor,
        scheduler=scheduler,
        scheduler_file=scheduler_file,
        cluster=cluster,
        retries=retries,
        checkpoint_every=checkpoint_every,
    )
    scene = opt.build_scene(preset, scene_file or campaign_file, assignments)
    from vibroseg.campaign.estimate import sweep_plan
    from vibroseg.run.estimate import announcement, describe

    plan = sweep_plan(out, spec, scene)  # only the runs the directory does not hold yet
    notice = announcement(plan.seconds, plan.what(), scene.numerics.timestep)
    if notice:
        click.echo(notice, err=True)
    else:  # short: shown with -vv
        CLI_LOGGER.debug(describe(plan.seconds, plan.what(), scene.numerics.timestep))
    start = time.monotonic()
    done = sweep(out, spec, scene, progress=progress_enabled(no_progress))
    wall = time.monotonic() - start
    say(f"{out}: {done.summary_line()}")
    for k_, seed, status, reason in done.failures:  # axis values: in summary.csv
        click.echo(f"  k = {k_:g}, seed {seed}: {status}: {reason}", err=True)
    if as_json:
        result(_record(out, spec, scene, done, plan, wall), as_json=True)
    if done.failures:
        sys.exit(EXIT_PHYSICS)


def _record(out, spec, scene, done, plan, wall: float) -> dict[str, Any]:
    """What ``--json`` prints: this sweep's runs (their summary.csv rows, in plan order),
    the run ids by status, the counts, the estimate it started with and its wall time."""
    from vibroseg.campaign import Campaign
    from vibroseg.campaign.estimate import planned_tasks

    camp = Campaign(out)
    # by directory: read back from CSV, an id of digits only would be a number
    rows = {r["dir"]: r for r in camp.summary().to_dict(orient="records")}
    tasks = planned_tasks(out, spec, scene) or []  # campaign.json now records the engine
    runs = [
        {**rows[d], "run_id": t.run_id}
        for t in tasks
        if (d := str(camp.run_path(t).relative_to(camp.path))) in rows
    ]
    by_status: dict[str, list[str]] = {s: [] for s in LISTED_STATUSES}
    for r in runs:
        by_status.setdefault(str(r["status"]), []).append(r["run_id"])
    return {
        "campaign": str(camp.path.resolve()),
        "n_planned": len(tasks),
        "n_executed": done.n_run,
        "n_already_done": done.n_skipped,
        "counts": dict(done.counts),
        "run_ids": by_status,
        "runs": runs,
        "estimate": {"n_runs": plan.n_runs, "n_todo": plan.n_todo, "seconds": plan.seconds},
        "wall_time_s": wall,
    }
