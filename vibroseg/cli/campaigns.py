"""``vibroseg campaigns``: the campaign files that ship with vibroseg."""

from __future__ import annotations

import click

from vibroseg.cli import options as opt


@click.command("campaigns", context_settings=opt.CONTEXT_SETTINGS)
@click.option("--path", "show_path", is_flag=True, help="Print each file's installed path too.")
def campaigns_command(show_path: bool) -> None:
    """List the packaged campaigns (give one to --campaign by its name) with the
    first line of each file's description."""
    from vibroseg.campaign import packaged as campaigns

    names = campaigns.names()
    width = max(map(len, names), default=0)
    for name in names:
        line = f"{name:{width}s}  {campaigns.describe(name)}"
        if show_path:
            line += f"\n{'':{width}s}  {campaigns.find(name)}"
        click.echo(line)
