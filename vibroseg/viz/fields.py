"""``vibroseg fields``: time-averaged maps of solid fraction, granular temperature and
pressure over (x, y) (:mod:`vibroseg.analysis.fields`), with the intruder's mean path.

The window is the analysis' steady state (:func:`vibroseg.analysis.steady.steady_state`,
the same rule as the slab profile), or every whole cycle after the first when the run
has no steady state, or a user window (its whole cycles). Writes the figure (PNG) and
the numbers beside it: ``<stem>.npz`` (2D arrays, row 0 at the bottom) and
``<stem>.csv`` (one row per cell), each atomically.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibroseg.analysis.fields import CellGrid, FieldMap, field_map, intruder_path
from vibroseg.analysis.steady import Window, cycle_of_samples, steady_state, whole_cycles
from vibroseg.errors import ConfigError
from vibroseg.rundir import RunDir
from vibroseg.storage import atomic_write_bytes, atomic_write_text
from vibroseg.viz import bed as plot_bed
from vibroseg.viz import figures as plot
from vibroseg.viz.common import Bed, check_out, open_run

#: The figure written into the run directory when no ``out`` is given.
FIELDS_FIGURE = "fields.png"


@dataclass(frozen=True, slots=True)
class Fields:
    """Result of :func:`compute_fields`: the map, the intruder's mean path (t, x, y) or
    None, the bed, and the window's rule."""

    map: FieldMap
    path: tuple[np.ndarray, np.ndarray, np.ndarray] | None
    bed: Bed
    window: Window

    def frame(self) -> pd.DataFrame:
        """One row per cell: centre x, y [m] and every field."""
        g = self.map.grid
        xc = 0.5 * (g.x_edges[:-1] + g.x_edges[1:])
        yc = 0.5 * (g.y_edges[:-1] + g.y_edges[1:])
        X, Y = np.meshgrid(xc, yc)
        cols = {"x": X.ravel(), "y": Y.ravel()}
        for k, v in self.map.arrays().items():
            if k not in ("x_edges", "y_edges"):
                cols[k] = v.ravel()
        return pd.DataFrame(cols)


def _window(run: RunDir, window: tuple[float, float] | None) -> Window:
    sc, s = run.scene, run.samples
    cycle = cycle_of_samples(s["t"], sc.period, sc.numerics.samples_per_cycle)
    avail = whole_cycles(cycle)
    if window is not None:
        t0, t1 = window
        if not (math.isfinite(t0) and math.isfinite(t1) and 0 <= t0 < t1):
            raise ConfigError(
                f"window (t0, t1) needs 0 <= t0 < t1 [s]; got {window!r}", parameter="window"
            )
        inside = avail[(avail * sc.period >= t0 - 1e-9) & ((avail + 1) * sc.period <= t1 + 1e-9)]
        if inside.size == 0:
            raise ConfigError(
                f"window={window} holds no whole vibration cycle of the run "
                f"(0 to {s['t'][-1]:.4g} s)",
                parameter="window",
            )
        first, last = int(inside[0]), int(inside[-1])
        return Window(first, last, first * sc.period, (last + 1) * sc.period, "user")
    m, v, x = s["mass"], s["v"], s["x"]
    ke = 0.5 * np.einsum("n,snk,snk->s", m, v, v)
    area = np.pi * s["radius"] ** 2
    steady = steady_state(ke, x[..., 1] @ area / area.sum(), cycle, sc.period)
    if steady.window is not None:
        return steady.window
    later = avail[avail >= 1] if (avail >= 1).any() else avail
    if later.size == 0:
        raise ConfigError(f"run {run.path} holds no whole vibration cycle", parameter="run")
    first, last = int(later[0]), int(later[-1])
    return Window(
        first, last, first * sc.period, (last + 1) * sc.period, "all_cycles_no_steady_state"
    )


def compute_fields(
    run: RunDir | str | Path,
    *,
    cell: float | None = None,
    window: tuple[float, float] | None = None,
) -> Fields:
    """The maps of ``run`` on square cells of side ``cell`` [m] (default: one small
    diameter, the slab profile's height) over ``window`` (module docstring)."""
    if cell is not None and not (
        isinstance(cell, int | float) and math.isfinite(cell) and cell > 0
    ):
        raise ConfigError(
            f"cell must be a positive number of metres; got {cell!r}", parameter="cell"
        )
    rd = open_run(run)
    sc, s = rd.scene, rd.samples
    bed = Bed.of(sc)
    h = cell or sc.particles.d_small
    win = _window(rd, window)
    cycle = cycle_of_samples(s["t"], sc.period, sc.numerics.samples_per_cycle)
    use = np.flatnonzero((cycle >= win.first) & (cycle <= win.last))
    top = float((s["x"][use, :, 1] + s["radius"]).max())
    grid = CellGrid.covering(-sc.vibration.amplitude, top, h, sc.geometry.width, bed.periodic)
    fmap = field_map(s, grid, use)
    return Fields(fmap, intruder_path(s, use, sc.period, sc.geometry.width), bed, win)


def _title(run: RunDir, f: Fields) -> str:
    sc = run.scene
    return (
        f"{run.path.name}: k = {sc.particles.size_ratio:g}, seed {sc.numerics.seed}; "
        f"mean over t = {f.map.t_start:.2f}-{f.map.t_end:.2f} s ({f.map.n_samples} samples, "
        f"{f.window.source}), cells {f.map.grid.h * 1e3:.3g} mm"
    )


def fields_run(
    run: RunDir | str | Path,
    *,
    out: str | Path | None = None,
    cell: float | None = None,
    window: tuple[float, float] | None = None,
) -> dict[str, Any]:
    """Compute the maps of ``run`` and write the figure ``out`` (default
    ``fields.png`` in the run directory) with ``.npz`` and ``.csv`` beside it; returns
    ``{"figure", "npz", "csv", "fields"}``."""
    rd = open_run(run)
    path = check_out(rd.path / FIELDS_FIGURE if out is None else out, (".png",))
    f = compute_fields(rd, cell=cell, window=window)
    meta = f"window {f.window.to_json()}; cell {f.map.grid.h:g} m; see docs/visualisation.md"
    buf = io.BytesIO()
    arrays: dict[str, Any] = {**f.map.arrays(), "window": np.array([f.map.t_start, f.map.t_end])}
    np.savez(buf, **arrays)
    npz, csv = path.with_suffix(".npz"), path.with_suffix(".csv")
    text = io.StringIO()
    text.write(f"# vibroseg fields of {rd.path.name}: {meta}\n")
    f.frame().to_csv(text, index=False, float_format="%.9g")
    xy = None if f.path is None else (f.path[1], f.path[2])
    fig = plot_bed.field_figure(f.map.arrays(), f.bed, path=xy, title=_title(rd, f))
    atomic_write_bytes(npz, buf.getvalue())
    atomic_write_text(csv, text.getvalue())
    plot.save(fig, path)
    return {"figure": path, "npz": npz, "csv": csv, "fields": f}
