"""``vibroseg stability``: map where runs go unstable over time step x stiffness."""

from __future__ import annotations

from pathlib import Path

import click

from vibroseg.cli import options as opt

#: the packaged campaign (vibroseg/campaign/packaged/stability.toml), found by name
DEFAULT_CAMPAIGN = "stability"


@click.command("stability", context_settings=opt.CONTEXT_SETTINGS)
@opt.campaign_file(
    default=DEFAULT_CAMPAIGN,
    help="Map file: one [[bed]] table per bed (preset, durations, dt_over_tc, stiffness_scale).",
)
@opt.out("Directory for stability.csv, stability.json, stability.png and runs/.")
def stability_command(campaign_file: Path, out: Path) -> None:
    """Run short runs over time step x contact stiffness (check_timestep off) and
    classify each: predicted regime, what the run did, and an independent check
    of every completed run (docs/stability.md). Detector misses are printed last."""
    from vibroseg.studies.stability_map import stability_map, summarize

    cells = stability_map(campaign_file, out, echo=click.echo)
    summary = summarize(cells)
    click.echo(
        f"{out}: {summary['n_cells']} cells, {summary['n_complete']} complete, "
        f"{summary['n_caught']} caught by the detector"
    )
    for c in summary["admitted_unstable"]:
        click.echo(
            f"UNSAFE: vibroseg run admits {c['bed']} dt/t_c = {c['dt_over_tc']:g}, "
            f"scale {c['stiffness_scale']:g}, and it was unstable ({c['why']})",
            err=True,
        )
    for c in summary["detector_misses"]:
        click.echo(
            f"DETECTOR MISS: {c['bed']} dt/t_c = {c['dt_over_tc']:g}, scale "
            f"{c['stiffness_scale']:g} completed but was unstable: {c['why']}",
            err=True,
        )
    if not summary["detector_misses"]:
        click.echo("no detector miss: every run the independent check calls unstable was caught")
