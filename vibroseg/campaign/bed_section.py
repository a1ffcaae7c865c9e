"""The report's "The bed" section: per size ratio, one seed's snapshot strip, a short
video, and its pressure map over (x, y) beside the slab profile.

Kept cheap so that writing report.md stays quick: one run per k (the lowest complete
seed), a video of at most :data:`VIDEO_FRAMES` frames, and one field map each. The
files go into ``bed/`` of the campaign directory; a run that cannot be drawn gets a
line saying why instead of its pictures.
"""

from __future__ import annotations

import math
from pathlib import Path

from vibroseg.campaign.directory import Campaign
from vibroseg.errors import VibrosegError
from vibroseg.viz import bed as plot_bed
from vibroseg.viz import figures as plot
from vibroseg.viz.animate import animate_run, snapshot_run
from vibroseg.viz.fields import compute_fields

#: Folder of the section's files inside the campaign directory.
BED_DIR = "bed"
#: Most frames of each report video, and its frame rate [1/s].
VIDEO_FRAMES = 240
VIDEO_FPS = 24.0
#: Snapshot times as fractions of the run's duration.
SNAPSHOT_FRACTIONS = (0.0, 1 / 3, 2 / 3, 1.0)


def _one_k(camp: Campaign, row, folder: Path) -> list[str]:
    run = camp.run(row, require_complete=True)
    s = run.samples
    t_end = float(s["t"][-1])
    stem = f"k{row['k']:g}-s{row['seed']}"
    snap = snapshot_run(run, [f * t_end for f in SNAPSHOT_FRACTIONS], folder / f"{stem}-bed.png")
    every = max(1, math.ceil(s["t"].size / VIDEO_FRAMES))
    video = animate_run(run, folder / f"{stem}-bed.mp4", every=every, fps=VIDEO_FPS, progress=False)
    fields = compute_fields(run)
    profile = run.profile if (run.path / run.PROFILE_FILE).is_file() else None
    path = None if fields.path is None else (fields.path[1], fields.path[2])
    title = (
        f"k = {row['k']:g}, seed {row['seed']}: mean over "
        f"{fields.map.t_start:.2f}-{fields.map.t_end:.2f} s ({fields.window.source})"
    )
    fig = plot_bed.pressure_field_figure(
        fields.map.arrays(), fields.bed, profile=profile, path=path, title=title
    )
    pmap = plot.save(fig, folder / f"{stem}-pressure.png")
    rel = f"{BED_DIR}/"
    return [
        f"### k = {row['k']:g} (seed {row['seed']}, `{row['dir']}`)",
        "",
        f"![bed at t = {', '.join(f'{f * t_end:.2f}' for f in SNAPSHOT_FRACTIONS)} s]"
        f"({rel}{snap.name})",
        "",
        f"Video: [{video.name}]({rel}{video.name}) (one sample in {every}, "
        f"{VIDEO_FPS:g} frames/s).",
        "",
        f"![pressure map beside the slab profile]({rel}{pmap.name})",
        "",
    ]


def bed_section(camp: Campaign) -> list[str]:
    """The section's Markdown lines (and its files in ``bed/``)."""
    lines = ["## The bed", ""]
    df = camp.complete_runs()
    if df.empty:
        return [*lines, "No complete run to draw.", ""]
    lines += [
        "One seed per k: the bed at four times (the intruder red, its path so far orange), "
        "a video, and the time-averaged pressure over (x, y) beside the slab profile "
        "(`vibroseg snapshot`, `animate`, `fields`; docs/visualisation.md).",
        "",
    ]
    folder = camp.path / BED_DIR
    folder.mkdir(exist_ok=True)
    first = df.sort_values(["k", "seed"]).groupby("k").head(1)
    for _, row in first.iterrows():
        try:
            lines += _one_k(camp, row, folder)
        except VibrosegError as exc:
            lines += [f"### k = {row['k']:g}", "", f"Not drawn: {exc}", ""]
    return lines
