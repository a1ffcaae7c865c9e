"""``vibroseg paper-reading``: the paper's Table 2 inverted for the gradient it used."""

from __future__ import annotations

from pathlib import Path

import click

from vibroseg.cli import options as opt


@click.command("paper-reading", context_settings=opt.CONTEXT_SETTINGS)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    required=True,
    help="Folder for inversion.json, table2.csv, readings.csv and README.md (created).",
)
def paper_reading_command(out: Path) -> None:
    """Solve Table 2's rows for the one dp/dy and nu_max (L - d) they imply, and compare
    the other readings of the paper (sphere masses, D instead of D + d)."""
    from vibroseg.fitting.paper_reading import (
        invert_table2,
        paper_reading_markdown,
        readings_table,
    )
    from vibroseg.storage import atomic_write_json, atomic_write_text

    inv = invert_table2()
    readings = readings_table()
    out.mkdir(parents=True, exist_ok=True)
    record = inv.to_dict()
    atomic_write_json(out / "inversion.json", record)
    atomic_write_text(out / "table2.csv", inv.rows.to_csv(index=False, float_format="%.6g"))
    atomic_write_text(out / "readings.csv", readings.to_csv(index=False, float_format="%.6g"))
    command = f"vibroseg paper-reading --out {out}"
    atomic_write_text(out / "README.md", paper_reading_markdown(inv, readings, command))
    click.echo(
        f"dp/dy = {inv.dpdy:.4g} Pa/m, nu_max (L - d) = {inv.nu_max_L:.3f} m: Table 2 back to "
        f"{inv.max_rel_misfit:.2%} -> {out}"
    )
