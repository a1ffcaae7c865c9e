"""``vibroseg verify``: held-out size ratios against the fit, like the paper's Table 2."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from vibroseg.cli import EXIT_PHYSICS
from vibroseg.cli import options as opt
from vibroseg.cli.output import json_mode, progress_enabled, result, say
from vibroseg.records import FitStatus


@click.command("verify", context_settings=opt.CONTEXT_SETTINGS)
@click.argument("campaign", type=click.Path(file_okay=False, exists=True, path_type=Path))
@opt.k_list(help="Held-out size ratios.", show_default="the campaign's verify_k, else Table 2's")
@opt.workers(show_default="the campaign's")
@opt.no_progress()
@opt.json_output
def verify_command(campaign, k, workers, no_progress, as_json) -> None:
    """Run the held-out k values (if missing) with CAMPAIGN's scene and seeds, and
    compare alpha measured there with alpha predicted by CAMPAIGN/alpha_fit.json.

    Writes CAMPAIGN/verify.csv and CAMPAIGN/verify.md (beside the paper's Table 2).
    Exit status 3 when there is no fit to predict with.
    """
    json_mode(as_json)
    from vibroseg.campaign import Campaign, parse_k
    from vibroseg.campaign.verify import VERIFY_MD, verify_campaign

    ks = parse_k(k) if k is not None else None
    out = verify_campaign(campaign, ks, progress=progress_enabled(no_progress), workers=workers)
    sweep = out["sweep"]
    result(
        {
            **{k_: v for k_, v in out.items() if k_ != "sweep"},
            "sweep": {"counts": sweep.counts, "failures": sweep.failures},
        },
        as_json=as_json,
    )
    say(out["sweep"].summary_line())
    say((Campaign(campaign).read_text(VERIFY_MD) or "").rstrip())
    if out["status"] != FitStatus.OK:
        click.echo(f"vibroseg: {out['reason']}", err=True)
        sys.exit(EXIT_PHYSICS)
