"""``vibroseg analyze DIR``: thin wiring of options to :func:`vibroseg.analysis.analyze`."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import click

from vibroseg.analysis.options import GRADIENT_ESTIMATORS, GRADIENT_SOURCES, AnalysisOptions
from vibroseg.analysis.profile import STREAMING_MEANS
from vibroseg.cli import options as opt
from vibroseg.cli.output import json_mode, result, say

#: The library's defaults, shown in --help and passed on unchanged.
_DEFAULTS = {f.name: f.default for f in dataclasses.fields(AnalysisOptions)}


def _fmt(value: float | None, err: float | None = None, unit: str = "", spec: str = ".4g") -> str:
    if value is None:
        return "undefined"
    text = format(value, spec)
    if err is not None:
        text += f" ± {err:.2g}"
    return f"{text} {unit}".rstrip()


@click.command("analyze", context_settings=opt.CONTEXT_SETTINGS)
@click.argument("run_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option(
    "--slab-height",
    type=float,
    default=None,
    metavar="H",
    show_default="one small diameter d",
    help="Slab height [m].",
)
@click.option(
    "--streaming-mean",
    type=click.Choice(STREAMING_MEANS),
    default=_DEFAULTS["streaming"],
    help="pooled: mean velocity of the slab over the whole window (Campbell; sum rule "
    "holds); per-sample: instantaneous slab mean (does not satisfy the sum rule).",
)
@click.option(
    "--reference-run",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    show_default="none",
    help="The same bed without the intruder: its pressure gradient at the intruder's height.",
)
@click.option(
    "--gradient",
    type=click.Choice(GRADIENT_SOURCES),
    default=None,
    show_default="reference with --reference-run, else pressure",
    help="Gradient entering Eq. 6.",
)
@click.option(
    "--gradient-estimator",
    type=click.Choice(GRADIENT_ESTIMATORS),
    default=_DEFAULTS["gradient_estimator"],
    help="Estimator of this run's pressure gradient: control-variate (momentum balance), "
    "plain, or from the engine's time-averaged slab stress (engine, "
    "engine-control-variate; runs made with numerics.stress_average_every).",
)
@click.option(
    "--dpdy-window",
    type=float,
    default=None,
    metavar="W",
    show_default="D/2 + d",
    help="Half-width of the dp/dy fit band around the intruder [m].",
)
@click.option(
    "--window",
    type=(float, float),
    default=None,
    metavar="T0 T1",
    show_default="rise window intersected with the steady state",
    help="Force window [s].",
)
@click.option(
    "--lambda",
    "lam",
    type=float,
    default=_DEFAULTS["lam"],
    help="Intercept lambda of Eq. 11.",
)
@click.option(
    "--cylinder-length",
    type=float,
    default=_DEFAULTS["cylinder_length"],
    help="L of Eq. 9 [m]; 1 m gives forces per metre of depth in 2D.",
)
@click.option(
    "--froude-range",
    type=(float, float),
    default=_DEFAULTS["froude_range"],
    metavar="LO HI",
    help="Froude numbers where Eq. 11 is trusted (outside: a warning).",
)
@click.option("--no-figure", is_flag=True, help="Skip profile.png.")
@opt.json_output
def analyze_command(
    run_dir,
    slab_height,
    streaming_mean,
    reference_run,
    gradient,
    gradient_estimator,
    dpdy_window,
    window,
    lam,
    cylinder_length,
    froude_range,
    no_figure,
    as_json,
) -> None:
    """Stress profile, pressure gradient, buoyancy, drag and alpha of a run.

    Writes RUN_DIR/profile.csv, forces.json and profile.png (docs/analysis.md).
    Exit status 0 when alpha is defined, 3 when it is not (forces.json says why).
    """
    json_mode(as_json)
    from vibroseg.analysis import analyze
    from vibroseg.errors import AnalysisError

    options = AnalysisOptions(
        slab_height=slab_height,
        streaming=streaming_mean,
        reference_run=reference_run,
        gradient=gradient,
        gradient_estimator=gradient_estimator,
        dpdy_half_width=dpdy_window,
        window=window,
        lam=lam,
        cylinder_length=cylinder_length,
        froude_range=froude_range,
    )
    analysis = analyze(run_dir, options)
    analysis.write()
    if not no_figure:
        from vibroseg.viz.figures import save_profile

        save_profile(analysis)
    rec = analysis.forces
    result({"run": str(run_dir), "forces": rec.to_json()}, as_json=as_json)
    pw, prof, win = rec.windows.profile_window, rec.profile, rec.windows.force_window
    grad, f = rec.gradient, rec.forces
    say(
        f"analysed {run_dir}: {prof.n_slabs} slabs of {prof.slab_height:.4g} m, "
        f"{pw.n_cycles} steady cycles from t = {pw.t_start:.3f} s "
        f"({prof.streaming_mean} streaming)"
    )
    if win:
        say(
            f"force window {win.t_start:.3f}-{win.t_end:.3f} s ({win.source}), "
            f"intruder at y = {_fmt(grad.intruder_height, unit='m', spec='.4f')}"
        )
    say(
        f"dp/dy = {_fmt(grad.dpdy, grad.dpdy_err, 'Pa/m')} ({grad.dpdy_source}); "
        f"hydrostatic {_fmt(grad.dpdy_hydrostatic, grad.dpdy_hydrostatic_err, 'Pa/m')}"
    )
    say(
        f"F_p = {_fmt(f.F_p, f.F_p_err, 'N/m')}, F_d = {_fmt(f.F_d, f.F_d_err, 'N/m')}, "
        f"G = {_fmt(f.G, unit='N/m')}, U = {_fmt(rec.rise.U, rec.rise.U_err, 'm/s')}, "
        f"Fr = {_fmt(f.Fr)}, nu_max = {_fmt(f.nu_max, spec='.3f')}"
    )
    for warning in f.warnings:
        say(f"warning: {warning}")
    if f.alpha is None:
        raise AnalysisError(
            f"alpha undefined ({f.status}): {f.reason}; wrote {run_dir}/forces.json"
        )
    say(f"alpha = {_fmt(f.alpha, f.alpha_err)}")
