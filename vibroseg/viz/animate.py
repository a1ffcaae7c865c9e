"""``vibroseg animate`` and ``vibroseg snapshot``: the bed as a video, and at chosen
times side by side.

Frames are drawn by :class:`vibroseg.viz.bed.BedMovie` (one figure, artists updated,
Agg canvas to RGB) and encoded by ffmpeg through ``imageio-ffmpeg`` (its wheel carries
ffmpeg): H.264 for ``.mp4``, a per-frame palette for ``.gif``. The encoder writes a
temporary file beside ``out`` that is renamed onto it only when the last frame is in.

Colour modes: ``kind`` (small discs blue-grey, the intruder red), ``speed`` (|v| of each
disc, the scale up to the 99th percentile over the frames drawn), ``pressure`` (each
disc's contact pressure 1/2 tr sigma_i, sigma_i = its share of its contacts' f (x) b over
its own area: :func:`vibroseg.analysis.fields.particle_contact_stress`; instantaneous,
so it shows force chains; the scale up to the 99th percentile).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from vibroseg.analysis.fields import particle_contact_stress
from vibroseg.constants import KIND_LARGE
from vibroseg.errors import ConfigError
from vibroseg.rundir import RunDir
from vibroseg.storage import atomic_path
from vibroseg.viz import figures as plot
from vibroseg.viz.bed import COLOUR_MODES, BedMovie, Frame, snapshot_figure
from vibroseg.viz.common import Bed, check_out, open_run, samples_at, strided

#: Video containers by suffix -> (ffmpeg codec, output pixel format, extra output args).
VIDEO_FORMATS = {
    ".mp4": ("libx264", "yuv420p", ["-preset", "veryfast", "-crf", "23"]),
    ".gif": (
        "gif",
        "pal8",
        [
            "-filter_complex",
            "split[a][b];[a]palettegen=stats_mode=single[p];[b][p]paletteuse=new=1",
        ],
    ),
}
#: Percentile of the per-disc values the colour scale ends at.
SCALE_PERCENTILE = 99.0
#: At most this many frames are scanned for the pressure colour scale.
SCALE_FRAMES = 200


def _title(run: RunDir) -> str:
    sc = run.scene
    engine = (run.meta.get("engine") or {}).get("name", "?")
    return f"{run.path.name}: k = {sc.particles.size_ratio:g}, seed {sc.numerics.seed}, {engine}"


def _values(s: dict[str, NDArray], i: int, colour: str) -> NDArray[np.float64] | None:
    if colour == "speed":
        return np.hypot(s["v"][i, :, 0], s["v"][i, :, 1])
    if colour == "pressure":
        sig = particle_contact_stress(s, i)
        return 0.5 * (sig[:, 0] + sig[:, 1])
    return None


def _scale(s: dict[str, NDArray], frames: NDArray[np.int64], colour: str) -> float:
    if colour == "speed":
        v = s["v"][frames]
        top = np.percentile(np.hypot(v[..., 0], v[..., 1]), SCALE_PERCENTILE)
    elif colour == "pressure":
        pick = frames[:: max(1, math.ceil(frames.size / SCALE_FRAMES))]
        vals = np.concatenate([_values(s, int(i), colour) for i in pick])
        top = np.percentile(vals, SCALE_PERCENTILE)
    else:
        return 1.0
    return float(top) if top > 0 else 1.0


def _path(s: dict[str, NDArray], i: int) -> NDArray[np.float64] | None:
    if not (s["kind"] == KIND_LARGE).any():
        return None
    return s["x"][: i + 1, 0, :]


def animate_run(
    run: RunDir | str | Path,
    out: str | Path,
    *,
    every: int = 1,
    fps: float = 30.0,
    colour: str = "kind",
    progress: bool = True,
) -> Path:
    """Render every ``every``-th sample of ``run`` as a frame of the video ``out``
    (``.mp4`` or ``.gif``) at ``fps`` frames per second, discs coloured by ``colour``
    (module docstring); returns ``out``."""
    if colour not in COLOUR_MODES:
        raise ConfigError(
            f"colour must be one of {', '.join(COLOUR_MODES)}; got {colour!r}", parameter="colour"
        )
    if not (isinstance(fps, int | float) and math.isfinite(fps) and fps > 0):
        raise ConfigError(f"fps must be a positive number; got {fps!r}", parameter="fps")
    rd = open_run(run)
    path = check_out(out, tuple(VIDEO_FORMATS))
    s = rd.samples
    frames = strided(s["t"].size, every)
    movie = BedMovie(
        Bed.of(rd.scene),
        s["radius"],
        s["kind"],
        title=_title(rd),
        colour=colour,
        vmax=_scale(s, frames, colour),
    )
    codec, pix_fmt, extra = VIDEO_FORMATS[path.suffix.lower()]
    import imageio_ffmpeg

    first = movie.render(Frame(s["x"][0], float(s["floor_y"][0]), float(s["t"][0])))
    height, width = first.shape[:2]
    with atomic_path(path) as tmp:
        writer = imageio_ffmpeg.write_frames(
            str(tmp),
            (width, height),
            fps=fps,
            codec=codec,
            pix_fmt_out=pix_fmt,
            macro_block_size=16,
            ffmpeg_log_level="error",
            output_params=extra,
        )
        writer.send(None)
        try:
            for i in tqdm(frames, desc="animate", unit="frame", disable=not progress):
                i = int(i)
                frame = Frame(
                    s["x"][i],
                    float(s["floor_y"][i]),
                    float(s["t"][i]),
                    path=_path(s, i),
                    values=_values(s, i, colour),
                )
                writer.send(movie.render(frame))
        finally:
            writer.close()
    return path


def snapshot_run(run: RunDir | str | Path, times: Sequence[float], out: str | Path) -> Path:
    """The bed at the samples nearest ``times`` [s], side by side, as the PNG ``out``."""
    rd = open_run(run)
    path = check_out(out, (".png",))
    s = rd.samples
    idx = samples_at(s["t"], list(times))
    frames = [
        Frame(s["x"][i], float(s["floor_y"][i]), float(s["t"][i]), path=_path(s, int(i)))
        for i in idx
    ]
    bed = Bed.of(rd.scene)
    # show the bed, not the empty box: up to the highest disc top at these times, or the lid
    top = float(max((s["x"][i, :, 1] + s["radius"]).max() for i in idx)) + 2 * bed.d_small
    top = min(top, bed.height + bed.d_small) if bed.lid else top
    fig = snapshot_figure(bed, s["radius"], s["kind"], frames, title=_title(rd), top=top)
    return plot.save(fig, path)
