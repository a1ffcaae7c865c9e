"""``vibroseg tradeoff``: speed against accuracy of the numerical settings."""

from __future__ import annotations

from pathlib import Path

import click

from vibroseg.cli import options as opt
from vibroseg.cli.output import progress_enabled

#: the packaged campaign (vibroseg/campaign/packaged/tradeoff.toml), found by name
DEFAULT_CAMPAIGN = "tradeoff"


@click.command("tradeoff", context_settings=opt.CONTEXT_SETTINGS)
@opt.campaign_file(
    default=DEFAULT_CAMPAIGN,
    help="Study file: [tradeoff], [scene.*] and one [[setting]] per change.",
)
@click.option(
    "--reduced",
    is_flag=True,
    help="Run the file's [tradeoff.reduced] study (fewer k, seeds, settings).",
)
@opt.workers(show_default="the file's")
@opt.out("Study directory (created; re-running resumes it).")
@opt.no_progress("No progress bars.")
def tradeoff_command(
    campaign_file: Path, reduced: bool, workers: int | None, out: Path, no_progress: bool
) -> None:
    """Run every setting of a tradeoff study and compare it with the reference.

    Writes OUT/runs.csv, OUT/tradeoff.csv, OUT/tradeoff.json and OUT/tradeoff.png
    (docs/tradeoff.md), and prints the recommended fast setting.
    """
    from dataclasses import replace

    from vibroseg.studies.tradeoff import load_tradeoff, run_study

    spec = load_tradeoff(campaign_file, reduced=reduced)
    if workers is not None:
        spec = replace(spec, workers=workers)
    result = run_study(spec, out, progress=progress_enabled(no_progress), echo=click.echo)
    rec = result["recommendation"]
    metrics = ", ".join(rec["primary_metrics"])
    close = (
        "within the reference's interval"
        if rec.get("rule") == "within_ref_ci"
        else f"within {rec['tolerance']:.0%} of the reference"
    )
    if rec["name"] is None:
        click.echo(f"no setting keeps {metrics} {close}")
    else:
        click.echo(
            f"recommended: {rec['name']} {rec['overrides']} ({rec['speedup']:.1f}x faster; "
            f"{metrics} {close} and not significantly different)"
        )
