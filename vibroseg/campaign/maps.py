"""Segregation maps: one quantity over two of a campaign's axes (k or any varied key),
each cell the mean over its seeds with a Student-t interval
(:func:`vibroseg.stats.mean_ci`), its seed counts and the fraction of
seeds whose intruder rose; written as ``map-<x>-<y>-<z>.csv`` and ``.png``.

The rise/no-rise boundary is drawn between neighbouring cells on either side of a
rise fraction of 1/2 (a cell "rises" when at least half its complete runs rose).
"""

from __future__ import annotations

import io
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibroseg.campaign.directory import Campaign
from vibroseg.campaign.spec import ROLE_SWEEP
from vibroseg.constants import GRAVITY
from vibroseg.errors import ConfigError
from vibroseg.records import AlphaStatus, RiseStatus, RunStatus
from vibroseg.stats import mean_ci
from vibroseg.viz import figures
from vibroseg.viz.figures import save

#: z choice -> (what it is, unit)
Z_CHOICES = {
    "rise_speed": ("rise speed U", "m/s"),
    "equilibrium_height": ("intruder's final height h_end", "m"),
    "alpha": ("alpha (Eq. 8, each run's forces.json)", "-"),
    "U_over_sqrt_gD": ("U / sqrt(g D)", "-"),
    "climb": ("climb h_end - h_start, every complete run", "m"),
    "fitted_speed": ("fitted speed U, every run with a fit (rose or not)", "m/s"),
}
MAP_COLUMNS = (
    "x",
    "y",
    "n_runs",
    "n_complete",
    "n_rose",
    "rise_fraction",
    "n_defined",
    "mean",
    "lo",
    "hi",
)


def _z_values(df: pd.DataFrame, z: str, d_small: float) -> pd.Series:
    num = lambda c: pd.to_numeric(df[c], errors="coerce")  # noqa: E731
    if z == "rise_speed":
        return num("U").where(df["rise_status"] == RiseStatus.ROSE)
    if z == "equilibrium_height":
        return num("h_end")
    if z == "alpha":
        return num("alpha").where(df["alpha_status"] == AlphaStatus.OK)
    if z == "climb":  # the cell-level reading: its interval over seeds, whatever each run's status
        return num("h_end") - num("h_start")
    if z == "fitted_speed":  # the seeds' scatter, not each fit's own error, makes its interval
        return num("U")
    d = num("particles.d_small") if "particles.d_small" in df else d_small
    return num("U").where(df["rise_status"] == RiseStatus.ROSE) / np.sqrt(GRAVITY * num("k") * d)


def map_table(
    directory: str | Path, x: str, y: str, z: str = "rise_speed", *, confidence: float = 0.95
) -> pd.DataFrame:
    """The map of ``z`` (one of :data:`Z_CHOICES`) over the axes ``x`` and ``y`` (``k`` or
    a summary column of an axis) of the campaign's sweep runs: columns
    :data:`MAP_COLUMNS`, one row per (x, y) with runs.

    Raises ConfigError when an axis is not one of the campaign's or other axes
    vary too (each cell would pool them).
    """
    camp = Campaign(directory)
    choices = ["k", *camp.axis_columns]
    if z not in Z_CHOICES:
        raise ConfigError(f"z must be one of {', '.join(Z_CHOICES)}; got {z!r}", parameter="z")
    for name, key in (("x", x), ("y", y)):
        if key not in choices:
            raise ConfigError(
                f"{name} must be one of the campaign's axes: {', '.join(choices)}; got {key!r}",
                parameter=name,
            )
    if x == y:
        raise ConfigError(f"x and y must be different axes; both are {x!r}", parameter="y")
    df = camp.summary(role=ROLE_SWEEP)
    shown = {x, y}
    for key in camp.axes:
        others = {key, *_targets(camp, key)}
        if not (others & shown) and df[key].nunique() > 1:
            raise ConfigError(
                f"the campaign varies {key} too: a map over {x} and {y} would pool its values; "
                "map one group at a time (a campaign with two axes)",
                parameter="x",
            )
    df = df.assign(_z=_z_values(df, z, camp.scene.particles.d_small))
    rows = []
    for (xv, yv), g in df.groupby([x, y], sort=True):
        done = g[g["status"] == RunStatus.COMPLETE]
        rose = int((done["rise_status"] == RiseStatus.ROSE).sum())
        mean, half, n = mean_ci(done["_z"].to_numpy(float), confidence)
        rows.append(
            {
                "x": xv,
                "y": yv,
                "n_runs": len(g),
                "n_complete": len(done),
                "n_rose": rose,
                "rise_fraction": rose / len(done) if len(done) else math.nan,
                "n_defined": n,
                "mean": mean,
                "lo": mean - half,
                "hi": mean + half,
            }
        )
    return pd.DataFrame(rows, columns=list(MAP_COLUMNS))


def _targets(camp: Campaign, key: str) -> list[str]:
    cols = camp.axis_columns
    i = cols.index(key)
    return [c for c in cols[i + 1 : i + 2] if c not in camp.axes]


def map_name(x: str, y: str, z: str) -> str:
    """The file stem of a map: ``map-<x>-<y>-<z>``."""
    return re.sub(r"[^A-Za-z0-9._-]", "_", f"map-{x}-{y}-{z}")


def write_map(
    directory: str | Path, x: str, y: str, z: str = "rise_speed", *, confidence: float = 0.95
) -> dict[str, Path]:
    """Write the map's table (CSV) and figure (PNG) into the campaign directory;
    returns ``{"csv": path, "png": path}``."""
    camp = Campaign(directory)
    table = map_table(directory, x, y, z, confidence=confidence)
    stem = map_name(x, y, z)
    buf = io.StringIO()
    table.rename(columns={"x": x, "y": y}).to_csv(buf, index=False, float_format="%.6g")
    csv_path = camp.write_text(f"{stem}.csv", buf.getvalue())
    what, unit = Z_CHOICES[z]
    fig = figures.map_figure(
        table, x_label=x, y_label=y, z_label=f"{what} [{unit}]", confidence=confidence
    )
    png = save(fig, camp.path / f"{stem}.png", tight=True)
    return {"csv": csv_path, "png": png}


def default_axes(camp: Campaign) -> tuple[str, str] | None:
    """The map a report draws when none was asked for: the first axis against k (when k
    takes several values) or against the second axis; None for a k-only campaign."""
    axes = camp.axes
    if not axes:
        return None
    if len(camp.spec.k) > 1 or len(axes) == 1:
        return (axes[0], "k") if len(axes) == 1 else None
    return (axes[0], axes[1]) if len(axes) == 2 else None


def report_maps(camp: Campaign) -> dict[str, Any]:
    """The maps in the campaign directory (``map-*.png``), drawing the default one
    (:func:`default_axes`, rise speed) first when there is none."""
    found = sorted(camp.path.glob("map-*.png"))
    if not found and (xy := default_axes(camp)) is not None:
        try:
            found = [write_map(camp.path, xy[0], xy[1], "rise_speed")["png"]]
        except ConfigError:
            found = []
    return {p.stem: p for p in found}
