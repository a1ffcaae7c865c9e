"""``vibroseg run`` and ``vibroseg render``."""

from __future__ import annotations

import click

from vibroseg.cli import options as opt
from vibroseg.cli.output import json_mode, progress_enabled, result, say
from vibroseg.records import RiseStatus


def _scene_and_engine(func):
    """The options that define a scene and the engine that runs it."""
    for option in (opt.engine(), opt.scene_options, opt.duration(), opt.seed, opt.k_value):
        func = option(func)
    return func


@click.command("run", context_settings=opt.CONTEXT_SETTINGS)
@_scene_and_engine
@opt.out("Run directory to create.")
@opt.overwrite
@click.option(
    "--force-timestep",
    is_flag=True,
    help="Accept a time step that cannot resolve a contact (stability studies).",
)
@opt.checkpoint_every()
@opt.json_output
@opt.no_progress()
def run_command(
    k,
    seed,
    duration,
    preset,
    scene_file,
    assignments,
    engine,
    out,
    overwrite,
    force_timestep,
    checkpoint_every,
    as_json,
    no_progress,
) -> None:
    """Run one size ratio end to end into a run directory.

    Writes deck.lmp, initial.data, meta.json, trajectory.csv and samples.npz
    (docs/run-directory.md), then prints the rise speed.
    """
    json_mode(as_json)
    if force_timestep:
        assignments = (*assignments, "numerics.check_timestep=false")
    scene = opt.build_scene(preset, scene_file, assignments, k=k, seed=seed, duration=duration)
    from vibroseg.run.estimate import announcement, run_seconds, run_steps
    from vibroseg.run.execute import run_scene

    notice = announcement(
        run_seconds(scene), f"this run ({run_steps(scene):,} steps)", scene.numerics.timestep
    )
    if notice:
        click.echo(notice, err=True)
    run = run_scene(
        scene,
        out,
        engine=engine,
        progress=progress_enabled(no_progress),
        overwrite=overwrite,
        checkpoint_every=checkpoint_every,
    )
    rise = run.meta["rise"]
    m = run.meta
    result(
        {
            "run": str(out),
            **{key: m.get(key) for key in ("run_id", "lineage", "status", "n_steps", "rise")},
            "wall_time_s": m.get("wall_time_s"),
            "steps_per_s": m.get("steps_per_s"),
        },
        as_json=as_json,
    )
    say(
        f"run {m['run_id']} complete: {m['n_steps']:,} steps in {m['wall_time_s']:.1f} s "
        f"({m['steps_per_s']:,.0f} steps/s) -> {out}"
    )
    if rise["status"] == RiseStatus.ROSE:
        say(
            f"intruder rose at U = {rise['speed']:.4g} ± {rise['speed_err']:.2g} m/s "
            f"(window {rise['window'][0]:.2f}-{rise['window'][1]:.2f} s, "
            f"from {rise['h_start']:.3f} m to {rise['h_end']:.3f} m)"
        )
    elif rise["status"] == RiseStatus.DID_NOT_RISE:
        say(
            f"intruder did not rise (climb {rise['h_max'] - rise['h_start']:.4f} m "
            f"< {rise['min_climb']:.3g} m)"
        )
    else:
        say(f"rise speed not defined: {rise['status']}")


@click.command("render", context_settings=opt.CONTEXT_SETTINGS)
@_scene_and_engine
@opt.out("Directory to write deck.lmp and initial.data into.")
def render_command(k, seed, duration, preset, scene_file, assignments, engine, out) -> None:
    """Render a scene's deck and initial configuration without running it."""
    scene = opt.build_scene(preset, scene_file, assignments, k=k, seed=seed, duration=duration)
    from vibroseg.constants import DECK_FILE, INITIAL_DATA_FILE
    from vibroseg.engine import get_engine
    from vibroseg.engine.datafile import write_data_file
    from vibroseg.scene.initial import make_initial_state

    text = get_engine(engine).render(scene)
    state = make_initial_state(scene)
    out.mkdir(parents=True, exist_ok=True)
    (out / DECK_FILE).write_text(text)
    write_data_file(state, out / INITIAL_DATA_FILE)
    say(f"wrote {out / DECK_FILE} and {out / INITIAL_DATA_FILE}")
