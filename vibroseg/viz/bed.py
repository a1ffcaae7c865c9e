"""The figures of the bed itself: discs to scale, the moving floor, the lid, the
intruder and its path (video frames and snapshots), and the time-averaged field maps.

The home of every bed picture, as :mod:`vibroseg.viz.figures` is of every line plot (it would
pass 500 lines with these): functions take data and return a Figure, saved with
:func:`vibroseg.viz.figures.save`. :class:`BedMovie` is the one stateful piece: one figure
whose artists are updated per frame and rendered by the Agg canvas to RGB buffers,
which is what makes a video of thousands of frames cheap.

Discs are drawn as an ``EllipseCollection`` in data units (their true radii); in a
periodic box a disc crossing the seam is drawn on both sides.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from vibroseg.constants import KIND_LARGE

if TYPE_CHECKING:
    from vibroseg.viz.common import Bed

#: Colours: small discs, the intruder, its path, the floor and lid.
SMALL_COLOUR = "#8fa8c8"
INTRUDER_COLOUR = "#d62728"
PATH_COLOUR = "#ff7f0e"
WALL_COLOUR = "#404040"
#: Colour modes of the discs.
COLOUR_MODES = ("kind", "speed", "pressure")
#: Colour maps of the modes that need one, and their bar labels.
CMAPS = {
    "speed": ("viridis", "speed |v| [m/s]"),
    "pressure": ("inferno", "contact pressure [Pa] (grey: no contact)"),
}
#: Decades of the pressure colour scale, and the colour of a disc touching nothing.
PRESSURE_DECADES = 3
NO_CONTACT_COLOUR = "#e8e8e8"
#: Cells whose mean solid fraction is below this show no granular temperature.
DILUTE_NU = 0.05
#: Video frame size [pixels] (multiples of 16, which video encoders want) and resolution.
FRAME_PX = (320, 880)
FRAME_DPI = 100


@dataclass
class Frame:
    """One sample to draw: positions ``x`` (N, 2) [m], the floor height [m], the time
    [s], the intruder's path so far (P, 2) [m] (or None), per-disc values for a colour
    mode (or None)."""

    x: NDArray[np.float64]
    floor_y: float
    t: float
    path: NDArray[np.float64] | None = None
    values: NDArray[np.float64] | None = None


def _figure(**kw: Any):
    from matplotlib.figure import Figure

    return Figure(**kw)


def _path_with_breaks(path: NDArray[np.float64], width: float, periodic: bool):
    """x, y of a path with NaN where it jumps across the periodic seam."""
    x, y = path[:, 0].astype(float), path[:, 1].astype(float)
    if periodic and x.size > 1:
        jump = np.flatnonzero(np.abs(np.diff(x)) > width / 2) + 1
        x, y = np.insert(x, jump, np.nan), np.insert(y, jump, np.nan)
    return x, y


class _BedArtists:
    """The artists of one panel of the bed, updated frame by frame."""

    def __init__(
        self,
        ax: Any,
        bed: Bed,
        radius: NDArray[np.float64],
        kind: NDArray[np.integer],
        *,
        colour: str = "kind",
        vmax: float = 1.0,
        top: float | None = None,
    ) -> None:
        from matplotlib.collections import EllipseCollection
        from matplotlib.colors import LogNorm, Normalize, to_rgba
        from matplotlib.patches import Rectangle

        self.ax, self.bed, self.radius, self.colour = ax, bed, radius, colour
        self.large = np.asarray(kind) == KIND_LARGE
        # pressure spans decades (a resting contact to an impact): a log scale over
        # PRESSURE_DECADES; a disc without contacts is drawn light grey
        self.norm = (
            LogNorm(vmax * 10.0**-PRESSURE_DECADES, vmax)
            if colour == "pressure"
            else Normalize(0.0, vmax)
        )
        # the intruder stands out in every mode: a thick edge, red when the face is a colour map
        self.edge = to_rgba(INTRUDER_COLOUR if colour in CMAPS else "black")
        self.small_edge = to_rgba("0.25")
        self.edge_width = 2.0 if colour in CMAPS else 1.2
        self.cmap = CMAPS[colour][0] if colour in CMAPS else None
        top = bed.height + bed.d_small if top is None else top
        ax.set_xlim(0, bed.width)
        ax.set_ylim(bed.ylo, top)
        ax.set_aspect("equal")
        ax.set_xticks([0, bed.width])
        ax.tick_params(labelsize=6, length=2)
        # floor: a slab below the floor line; lid: a hatched band above the box
        self.floor = ax.add_patch(
            Rectangle((0, bed.ylo - 1), bed.width, 1.0, color=WALL_COLOUR, zorder=3, lw=0)
        )
        if bed.lid and bed.height <= top:
            ax.add_patch(
                Rectangle(
                    (0, bed.height),
                    bed.width,
                    max(top - bed.height, bed.d_small / 4),
                    facecolor="0.85",
                    edgecolor=WALL_COLOUR,
                    hatch="///",
                    lw=0.5,
                    zorder=3,
                )
            )
            ax.axhline(bed.height, color=WALL_COLOUR, lw=1.0, zorder=3)
        if not bed.periodic:
            for xw in (0, bed.width):
                ax.axvline(xw, color=WALL_COLOUR, lw=2.0, zorder=3)
        self.discs = EllipseCollection(
            widths=[],
            heights=[],
            angles=[],
            units="xy",
            offsets=np.zeros((0, 2)),
            offset_transform=ax.transData,
            linewidths=0.3,
            edgecolors="0.25",
            zorder=2,
        )
        ax.add_collection(self.discs)
        (self.path,) = ax.plot([], [], color=PATH_COLOUR, lw=1.2, zorder=4)

    def update(self, frame: Frame) -> None:
        r, x, bed = self.radius, frame.x, self.bed
        face = self._faces(frame.values)
        idx = np.arange(r.size)
        if bed.periodic:  # ghosts of the discs crossing the seam
            left = np.flatnonzero(x[:, 0] < r)
            right = np.flatnonzero(x[:, 0] > bed.width - r)
            idx = np.concatenate([idx, left, right])
            shift = np.concatenate(
                [np.zeros(r.size), np.full(left.size, bed.width), np.full(right.size, -bed.width)]
            )
        else:
            shift = np.zeros(r.size)
        xy = x[idx] + np.column_stack([shift, np.zeros(idx.size)])
        d = 2 * r[idx]
        self.discs.set_offsets(xy)
        self.discs.set_widths(d)
        self.discs.set_heights(d)
        self.discs.set_angles(np.zeros(idx.size))
        self.discs.set(  # arrays, one value per disc (the stubs allow only sequences)
            facecolor=face[idx],
            linewidth=np.where(self.large[idx], self.edge_width, 0.3),
            edgecolor=np.where(self.large[idx, None], self.edge, self.small_edge),
        )
        self.floor.set_y(frame.floor_y - 1.0)
        if frame.path is not None and len(frame.path):
            self.path.set_data(*_path_with_breaks(frame.path, bed.width, bed.periodic))

    def _faces(self, values: NDArray[np.float64] | None) -> NDArray[np.float64]:
        from matplotlib import colormaps
        from matplotlib.colors import to_rgba

        n = self.radius.size
        if self.cmap is None or values is None:
            face = np.tile(to_rgba(SMALL_COLOUR), (n, 1))
            face[self.large] = to_rgba(INTRUDER_COLOUR)
            return face
        face = colormaps[self.cmap](self.norm(np.maximum(values, cast(float, self.norm.vmin))))
        face[values <= 0] = to_rgba(NO_CONTACT_COLOUR)
        return face

    def colourbar(self, fig: Any, cax: Any) -> None:
        from matplotlib.cm import ScalarMappable

        bar = fig.colorbar(
            ScalarMappable(norm=self.norm, cmap=self.cmap), cax=cax, orientation="horizontal"
        )
        bar.set_label(CMAPS[self.colour][1], fontsize=6)
        bar.ax.tick_params(labelsize=5)


class BedMovie:
    """One figure for every frame of a video: :meth:`render` updates its artists and
    returns the frame as an (H, W, 3) uint8 array from the Agg canvas."""

    def __init__(
        self,
        bed: Bed,
        radius: NDArray[np.float64],
        kind: NDArray[np.integer],
        *,
        title: str = "",
        colour: str = "kind",
        vmax: float = 1.0,
    ) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        w, h = FRAME_PX
        self.fig = _figure(figsize=(w / FRAME_DPI, h / FRAME_DPI), dpi=FRAME_DPI)
        self.canvas = FigureCanvasAgg(self.fig)
        bar = colour in CMAPS
        bottom = 0.1 if bar else 0.03
        ax = self.fig.add_axes((0.14, bottom, 0.82, 0.93 - bottom))
        self.artists = _BedArtists(ax, bed, radius, kind, colour=colour, vmax=vmax)
        if bar:
            self.artists.colourbar(self.fig, self.fig.add_axes((0.14, 0.045, 0.82, 0.012)))
        ax.set_ylabel("y [m]", fontsize=6, labelpad=1)
        self.fig.text(0.5, 0.985, title, ha="center", va="top", fontsize=7)
        self.clock = self.fig.text(
            0.5, 0.962, "", ha="center", va="top", fontsize=8, family="monospace"
        )
        # blitting: the axes, ticks, lid and titles are drawn once; each frame restores
        # that background and draws only what moves (in z order: discs, floor, path, clock)
        art = self.artists
        self.moving = (art.discs, art.floor, art.path, self.clock)
        for a in self.moving:
            a.set_animated(True)
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)

    def render(self, frame: Frame) -> NDArray[np.uint8]:
        self.artists.update(frame)
        self.clock.set_text(f"t = {frame.t:7.3f} s")
        self.canvas.restore_region(self.background)
        for a in self.moving:
            self.fig.draw_artist(a)
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()


def snapshot_figure(
    bed: Bed,
    radius: NDArray[np.float64],
    kind: NDArray[np.integer],
    frames: Sequence[Frame],
    *,
    title: str = "",
    top: float | None = None,
):
    """The bed at several times side by side (one panel per :class:`Frame`, the same
    scale), the intruder's path up to each time drawn in its panel."""
    n = len(frames)
    top = bed.height + bed.d_small if top is None else top
    aspect = (top - bed.ylo) / bed.width
    fig = _figure(figsize=(1.1 + 1.6 * n, 0.7 + 1.6 * aspect), layout="constrained")
    axes = fig.subplots(1, n, squeeze=False, sharey=True)[0]
    for ax, frame in zip(axes, frames, strict=True):
        art = _BedArtists(ax, bed, radius, kind, top=top)
        art.update(frame)
        ax.set_title(f"t = {frame.t:.3f} s", fontsize=8)
        ax.set_xlabel("x [m]", fontsize=7)
    axes[0].set_ylabel("y [m]", fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    return fig


def field_figure(
    fields: Mapping[str, NDArray[np.float64]],
    bed: Bed,
    *,
    path: tuple[NDArray, NDArray] | None = None,
    title: str = "",
):
    """Solid fraction, granular temperature and pressure over (x, y), each a panel
    (``fields``: ``x_edges``, ``y_edges``, ``nu``, ``T``, ``P``, as
    :meth:`vibroseg.analysis.fields.FieldMap.arrays`); ``path`` (x, y) [m], the
    intruder's mean path, drawn over every panel."""
    xe, ye = fields["x_edges"], fields["y_edges"]
    occupied = np.flatnonzero(np.nanmax(fields["nu"], axis=1) > 0.02)
    top = ye[min(occupied.max() + 3, ye.size - 1)] if occupied.size else ye[-1]
    aspect = (top - ye[0]) / (xe[-1] - xe[0])
    fig = _figure(figsize=(8.4, 1.3 + 2.2 * aspect), layout="constrained")
    axes = fig.subplots(1, 3, sharey=True)
    panels = (
        ("nu", "solid fraction ν", "Blues", None),
        ("T", "granular temperature T [m²/s²]", "viridis", None),
        ("P", "pressure P [Pa]", "inferno", None),
    )
    dilute = ~(np.nan_to_num(fields["nu"]) >= DILUTE_NU)
    for ax, (key, label, cmap, _) in zip(axes, panels, strict=True):
        data = np.ma.masked_invalid(fields[key])
        vmax = None
        if key == "T":  # a few particle visits in the dilute top give no temperature to show
            data = np.ma.masked_where(dilute, data)
            label += f" (blank: ν < {DILUTE_NU:g})"
            vmax = np.nanpercentile(data.filled(np.nan), 99) if data.count() else None
        mesh = ax.pcolormesh(
            xe, ye, data, cmap=cmap, shading="flat", rasterized=True, vmin=0, vmax=vmax
        )
        bar = fig.colorbar(mesh, ax=ax, orientation="horizontal", pad=0.02, aspect=25)
        bar.set_label(label, fontsize=8)
        bar.ax.tick_params(labelsize=7)
        if path is not None:
            px, py = _path_with_breaks(np.column_stack(path), bed.width, bed.periodic)
            ax.plot(px, py, color="white", lw=2.2)
            ax.plot(px, py, color=PATH_COLOUR, lw=1.2, label="intruder mean path")
        ax.set_xlim(xe[0], xe[-1])
        ax.set_ylim(ye[0], top)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel("y [m] (lab frame; floor oscillates about 0)", fontsize=8)
    if path is not None:
        axes[0].legend(fontsize=6, loc="upper right")
    if title:
        fig.suptitle(title, fontsize=9)
    return fig


def pressure_field_figure(
    fields: Mapping[str, NDArray[np.float64]],
    bed: Bed,
    *,
    profile: Any = None,
    path: tuple[NDArray, NDArray] | None = None,
    title: str = "",
):
    """The pressure map over (x, y) beside the slab profile P(y): the run's
    ``profile`` (profile.csv, with its standard error) when given, and the map's own
    width average, which must lie on it."""
    xe, ye = fields["x_edges"], fields["y_edges"]
    occupied = np.flatnonzero(np.nanmax(fields["nu"], axis=1) > 0.02)
    top = ye[min(occupied.max() + 3, ye.size - 1)] if occupied.size else ye[-1]
    fig = _figure(figsize=(6.4, 4.8), layout="constrained")
    ax, axp = fig.subplots(1, 2, sharey=True, width_ratios=(1.0, 1.0))
    mesh = ax.pcolormesh(xe, ye, fields["P"], cmap="inferno", shading="flat", rasterized=True)
    fig.colorbar(mesh, ax=ax, label="pressure P [Pa]", orientation="horizontal", aspect=25)
    if path is not None:
        px, py = _path_with_breaks(np.column_stack(path), bed.width, bed.periodic)
        ax.plot(px, py, color=PATH_COLOUR, lw=1.2, label="intruder mean path")
        ax.legend(fontsize=6, loc="upper right")
    ax.set(xlim=(xe[0], xe[-1]), ylim=(ye[0], top), xlabel="x [m]", ylabel="y [m]")
    ax.set_aspect("equal")
    yc = 0.5 * (ye[:-1] + ye[1:])
    if profile is not None:
        y, p, err = (profile[c].to_numpy() for c in ("y", "P", "P_err"))
        axp.plot(p, y, color="black", label="slab profile (profile.csv)")
        axp.fill_betweenx(y, p - np.nan_to_num(err), p + np.nan_to_num(err), color="0.6", lw=0)
    axp.plot(np.nanmean(fields["P"], axis=1), yc, "--", color="tab:red", label="map, width mean")
    axp.set(xlabel="P [Pa]", title="slab profile")
    axp.legend(fontsize=6)
    if title:
        fig.suptitle(title, fontsize=9)
    return fig
