"""``vibroseg extend``: continue a complete run in place for more simulated time."""

from __future__ import annotations

import math
from pathlib import Path

import click

from vibroseg.cli import options as opt
from vibroseg.cli.output import json_mode, progress_enabled, result, say


def _duration(_ctx: click.Context, _param: click.Parameter, value: float) -> float:
    if not (math.isfinite(value) and value > 0):
        raise click.BadParameter(f"must be a number of seconds > 0; got {value:g}")
    return value


@click.command("extend", context_settings=opt.CONTEXT_SETTINGS)
@click.argument("run", type=click.Path(file_okay=False, exists=True, path_type=Path))
@click.option(
    "--duration",
    type=float,
    required=True,
    callback=_duration,
    metavar="SECONDS",
    help="The new total duration of the vibrated run [s]; longer than the run's.",
)
@opt.json_output
@opt.no_progress()
def extend_command(run: Path, duration: float, as_json: bool, no_progress: bool) -> None:
    """Continue the complete LAMMPS run RUN to DURATION seconds, in place.

    Reads the run's restart point (final.restart, final.state.npz), runs the
    extra time with the same sampling, appends to samples.npz and trajectory.csv,
    records the extension in meta.json and redoes the analysis (forces.json).
    Killed part way, the run is left as it was (docs/long-runs.md).
    """
    json_mode(as_json)
    from vibroseg.run.extend import extend_run

    rd = extend_run(run, duration, progress=progress_enabled(no_progress))
    m = rd.meta
    ext = m["extensions"][-1]
    say(
        f"{run}: extended from {ext['from_duration']:g} s to {ext['to_duration']:g} s "
        f"({ext['n_steps']:,} steps in {ext['wall_time_s']:.1f} s); run id {m['run_id']}"
    )
    rec = rd.forces if rd.has_forces else None
    say(f"alpha = {rec.alpha if rec else None} ({rec.status if rec else None})")
    forces = rec.to_json() if rec is not None else {}
    result(
        {
            "run": str(run),
            "run_id": m["run_id"],
            "lineage": m.get("lineage"),
            "duration": m["scene"]["numerics"]["duration"],
            "original_duration": m.get("original_duration"),
            "extensions": m["extensions"],
            "rise": m.get("rise"),
            "forces": {k: forces.get(k) for k in ("status", "alpha", "alpha_err", "U", "dpdy")},
        },
        as_json=as_json,
    )
