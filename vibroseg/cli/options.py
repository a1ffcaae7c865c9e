"""Every option more than one command takes, defined once, and the flag of every
library parameter.

Flag names, types, choices and defaults are defined here and nowhere else in the
CLI; choices and defaults come from the library's own constants (the presets
from :mod:`vibroseg.scene.model`, the engines from the registry (:mod:`vibroseg.engine`),
the executors and the k step from :mod:`vibroseg.campaign`). A command's help
text may be given per command (``out(help=...)``) where the same flag means a
different folder.

:data:`FLAGS` maps the Python parameter names the library's errors carry
(``VibrosegError.parameter``) to the flag a user typed; :func:`error_message`
rewrites a library message to name the flag.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from vibroseg.campaign import DEFAULT_K_STEP, EXECUTORS
from vibroseg.campaign.spec import DEFAULT_RETRIES
from vibroseg.cli import CONTEXT_SETTINGS
from vibroseg.engine import DEFAULT_ENGINE, engine_names
from vibroseg.errors import VibrosegError
from vibroseg.scene.io import PRESETS, load_toml, parse_assignment
from vibroseg.scene.model import Scene

Decorator = Callable[[Callable[..., Any]], Callable[..., Any]]

__all__ = ["CONTEXT_SETTINGS", "FLAGS", "build_scene", "error_message", "scene_options"]

#: Python parameter name (as in ``VibrosegError.parameter`` and the library's
#: messages) -> the command-line flag that sets it. Only same-polarity pairs:
#: ``progress`` (--no-progress) and ``check_timestep`` (--force-timestep) are not here.
FLAGS: dict[str, str] = {
    "k": "--k",
    "ks": "--k",
    "step": "--step",
    "k_step": "--step",
    "seed": "--seed",
    "seeds": "--seeds",
    "vary": "--vary",
    "x": "--x",
    "y": "--y",
    "z": "--z",
    "duration": "--duration",
    "preset": "--preset",
    "scene": "--scene",
    "scene_file": "--scene",
    "assignment": "--set",
    "assignments": "--set",
    "overrides": "--set",
    "engine": "--engine",
    "out": "--out",
    "overwrite": "--overwrite",
    "workers": "--workers",
    "executor": "--executor",
    "scheduler": "--scheduler",
    "scheduler_file": "--scheduler-file",
    "retries": "--retries",
    "cores": "--cores",
    "memory": "--memory",
    "walltime": "--walltime",
    "queue": "--queue",
    "account": "--account",
    "max_jobs": "--max-jobs",
    "adapt": "--adapt",
    "campaign": "--campaign",
    "campaign_file": "--campaign",
    "slab_height": "--slab-height",
    "streaming": "--streaming-mean",
    "streaming_mean": "--streaming-mean",
    "reference_run": "--reference-run",
    "gradient": "--gradient",
    "gradient_estimator": "--gradient-estimator",
    "dpdy_half_width": "--dpdy-window",
    "dpdy_window": "--dpdy-window",
    "window": "--window",
    "lam": "--lambda",
    "cylinder_length": "--cylinder-length",
    "froude_range": "--froude-range",
    "breakpoint": "--breakpoint",
    "k_break": "--breakpoint",
    "calibrate_lambda": "--calibrate-lambda",
    "n_boot": "--n-boot",
    "rng_seed": "--seed",
    "reduced": "--reduced",
    "every": "--every",
    "times": "--t",
    "fps": "--fps",
    "colour": "--color",
    "fmt": "--format",
    "cell": "--cell",
}


def error_message(exc: VibrosegError) -> str:
    """The library's message with the flag in place of the parameter it names.

    ``name=value`` (a keyword argument) becomes ``--flag value``,
    ``name=True`` becomes ``--flag``, and a name opening the message becomes its
    flag, for every parameter in :data:`FLAGS`; the first mention of the
    parameter the error is about (``exc.parameter``) as a word becomes its flag
    too (later mentions may be a campaign file's key). A message that still does
    not name that flag is prefixed with it, so the printed line always says which
    option was wrong.
    """
    text = str(exc)
    names = "|".join(sorted(map(re.escape, FLAGS), key=len, reverse=True))
    text = re.sub(
        rf"(?<![\w.-])({names})=(True\b)?",
        lambda m: FLAGS[m.group(1)] + ("" if m.group(2) else " "),
        text,
    )
    # a message that opens with a parameter's name is about that parameter
    text = re.sub(rf"^({names})(?= )", lambda m: FLAGS[m.group(1)], text)
    parameter = getattr(exc, "parameter", None)
    if not isinstance(parameter, str) or (flag := FLAGS.get(parameter)) is None:
        return text
    # the first mention is the option; later ones may be a file's key or the value's name
    text = re.sub(rf"(?<![\w.-]){re.escape(parameter)}(?![\w.=-])", flag, text, count=1)
    if not re.search(rf"(?<![\w-]){re.escape(flag)}(?![\w-])", text):
        text = f"{flag}: {text}"
    return text


# ------------------------------------------------------------------ scene
def scene_options(func: Callable[..., Any]) -> Callable[..., Any]:
    """``--preset``, ``--scene FILE.toml``, ``--set section.key=value`` (repeatable)."""
    func = click.option(
        "--set",
        "assignments",
        multiple=True,
        metavar="SECTION.KEY=VALUE",
        help="Override one scene value, e.g. --set numerics.timestep=2e-5 (repeatable).",
    )(func)
    func = click.option(
        "--scene",
        "scene_file",
        type=click.Path(dir_okay=False, path_type=Path),
        default=None,
        show_default="none",
        help="TOML file with [scene.<section>] tables (campaign files work too).",
    )(func)
    func = click.option(
        "--preset",
        type=click.Choice(list(PRESETS)),
        default=None,
        show_default="none: the Scene defaults",
        help="Starting point: paper (Table 1), fast (recommended time step), tiny (tests).",
    )(func)
    return func


def build_scene(
    preset: str | None,
    scene_file: Path | None,
    assignments: tuple[str, ...],
    **shortcuts: Any,
) -> Scene:
    """Preset, then the TOML file, then ``--set`` values, then the shortcut options
    (``--k``, ``--seed``, ``--duration``) that were given."""
    scene = Scene.preset(preset) if preset else Scene()
    if scene_file is not None:
        scene = Scene.from_toml(scene_file) if preset is None else _apply_file(scene, scene_file)
    overrides = dict(parse_assignment(a) for a in assignments)
    names = {"k": "particles.size_ratio", "seed": "numerics.seed", "duration": "numerics.duration"}
    for key, value in shortcuts.items():
        if value is not None:
            overrides[names[key]] = value
    return scene.with_overrides(overrides) if overrides else scene


def _apply_file(base: Scene, path: Path) -> Scene:
    data = load_toml(path)
    data = data.get("scene", data)
    data = {k: v for k, v in data.items() if k != "preset"}
    return Scene.from_dict(data, base=base)


# ------------------------------------------------------------- run shortcuts
k_value = click.option(
    "--k",
    type=float,
    default=None,
    show_default="the scene's",
    help="Size ratio D/d of the intruder (> 1).",
)
seed = click.option(
    "--seed",
    type=int,
    default=None,
    show_default="the scene's",
    help="Seed of the initial configuration.",
)


def duration(help: str = "Vibrated time [s].") -> Decorator:
    return click.option(
        "--duration", type=float, default=None, show_default="the scene's", help=help
    )


def engine(default: str | None = DEFAULT_ENGINE, help: str = "DEM engine.") -> Decorator:
    return click.option(
        "--engine",
        type=click.Choice(engine_names()),
        default=default,
        show_default=True if default is not None else f"the campaign file's, else {DEFAULT_ENGINE}",
        help=help,
    )


# ---------------------------------------------------------------- campaigns
def k_list(
    default: str | None = None,
    metavar: str = "K1,K2,...",
    help: str = "",
    show_default: str | bool = "the campaign file's",
) -> Decorator:
    return click.option(
        "--k",
        "k",
        default=default,
        metavar=metavar,
        show_default=True if default is not None else show_default,
        help=help,
    )


k_range = k_list(
    metavar="START:STOP[:STEP] | K1,K2,...",
    help="Size ratios: a range (STOP included when a step lands on it) or a list.",
)
step = click.option(
    "--step",
    type=float,
    default=None,
    show_default=f"{DEFAULT_K_STEP:g}",
    help="Step of a --k START:STOP range.",
)


vary = click.option(
    "--vary",
    "vary",
    multiple=True,
    metavar="SECTION.KEY=V1,V2,...|START:STOP[:STEP]",
    help="An axis of the campaign besides k (repeatable; runs are the product): any scene "
    "key, or derived.gamma, derived.gamma_at_amplitude, derived.density_ratio, "
    "derived.depth_layers (docs/campaigns.md). Adds to the campaign file's [campaign.vary].",
)


def seeds(default: int | None = None, help: str = "Seeds 1..N at every k.") -> Decorator:
    return click.option(
        "--seeds",
        type=click.IntRange(min=1),
        default=default,
        show_default=True if default is not None else "1",
        help=help,
    )


def workers(show_default: str = "one per core", help: str = "Parallel runs.") -> Decorator:
    return click.option(
        "--workers",
        type=click.IntRange(min=1),
        default=None,
        show_default=show_default,
        help=help,
    )


executor = click.option(
    "--executor",
    type=click.Choice(EXECUTORS),
    default=None,
    show_default=EXECUTORS[0],
    help="local spawned processes, a Dask cluster, or SLURM/PBS jobs (dask-jobqueue).",
)
scheduler = click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    show_default="none: dask starts a local cluster",
    help="Dask scheduler address (implies --executor dask).",
)
scheduler_file = click.option(
    "--scheduler-file",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    default=None,
    show_default="none",
    help="Dask scheduler file, as `dask scheduler --scheduler-file` writes it (implies "
    "--executor dask).",
)
retries = click.option(
    "--retries",
    type=click.IntRange(0, 100),
    default=None,
    show_default=f"{DEFAULT_RETRIES}",
    help="Times a run whose worker process died is run again before it is recorded as worker_died.",
)


def cluster_options(func: Callable[..., Any]) -> Callable[..., Any]:
    """The batch-job options of ``--executor slurm|pbs`` (docs/hpc.md); unset ones come
    from dask-jobqueue's jobqueue.yaml. They arrive as one ``cluster`` dict."""
    specs = [
        ("--cores", click.IntRange(min=1), "Cores per job; as many one-thread worker processes."),
        ("--memory", str, "Memory per job, e.g. 16GB."),
        ("--walltime", str, "Wall time per job, [D-]HH:MM[:SS]."),
        ("--queue", str, "Queue (SLURM partition)."),
        ("--account", str, "Account (project) to charge."),
        ("--max-jobs", click.IntRange(min=1), "Jobs to start (the most, with --adapt)."),
    ]
    names = [flag[2:].replace("-", "_") for flag, _, _ in specs] + ["adapt"]

    def collect(f: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(f)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            given = {n: kwargs.pop(n) for n in names}
            given["adapt"] = given["adapt"] or None
            return f(*args, cluster=given, **kwargs)

        return wrapper

    func = collect(func)
    func = click.option(
        "--adapt", is_flag=True, help="Scale jobs with the work (0 to --max-jobs)."
    )(func)
    for flag, kind, text in reversed(specs):
        shown = "1" if flag == "--max-jobs" else "jobqueue.yaml"
        func = click.option(flag, type=kind, default=None, show_default=shown, help=text)(func)
    return func


def campaign_file(default: str | None = None, help: str = "Campaign file.") -> Decorator:
    """``--campaign NAME|FILE``: a packaged campaign's name (``vibroseg campaigns``
    lists them) or a path to a TOML file, resolved to the file's path."""
    return click.option(
        "--campaign",
        "campaign_file",
        metavar="NAME|FILE",
        default=default,
        callback=_find_campaign,
        show_default=f"{default}, packaged" if default is not None else "none",
        help=help + " A name (vibroseg campaigns) or a path.",
    )


def _find_campaign(_ctx: click.Context, _param: click.Parameter, value: str | None) -> Path | None:
    from vibroseg.campaign import packaged as campaigns

    return None if value is None else campaigns.find(value)


# ------------------------------------------------------------------- output
def out(help: str) -> Decorator:
    return click.option(
        "--out", type=click.Path(file_okay=False, path_type=Path), required=True, help=help
    )


overwrite = click.option(
    "--overwrite", is_flag=True, help="Replace the files of an existing run directory."
)


def no_progress(help: str = "No progress bar.") -> Decorator:
    return click.option("--no-progress", is_flag=True, help=help)


# ----------------------------------------------------------------- long runs, output
FLAGS.update({"checkpoint_every": "--checkpoint-every"})

json_output = click.option(
    "--json",
    "as_json",
    is_flag=True,
    help="Print the result as JSON on stdout (human text goes to stderr).",
)


def _seconds_at_least_zero(_ctx: click.Context, _param: click.Parameter, value: Any) -> Any:
    if value is not None and not (math.isfinite(value) and value >= 0):
        raise click.BadParameter(
            f"must be a number of simulated seconds >= 0 (0: no checkpoints); got {value:g}"
        )
    return value


def checkpoint_every(default: float | None = 0.0) -> Decorator:
    return click.option(
        "--checkpoint-every",
        type=float,
        default=default,
        show_default=True if default is not None else "the campaign file's, else 0",
        callback=_seconds_at_least_zero,
        metavar="SECONDS",
        help="Write a restart point every SECONDS of simulated time, so that a run cut off "
        "resumes from it (0: none; docs/long-runs.md).",
    )
