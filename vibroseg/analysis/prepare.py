"""The preparation of an analysis (MDAnalysis' ``_prepare``): a run directory read once
into what every stage of :func:`vibroseg.analysis.analyze` uses, its scene and samples,
the slab grid, the cycle of each sample, the slab sums, the steady state and the
window the profile is averaged over (:class:`PreparedRun`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vibroseg.analysis.options import AnalysisOptions
from vibroseg.analysis.slabs import SlabGrid
from vibroseg.analysis.steady import cycle_of_samples, steady_state, whole_cycles
from vibroseg.analysis.stress import SlabSums, slab_sums
from vibroseg.constants import GRAVITY, KIND_LARGE
from vibroseg.errors import AnalysisError
from vibroseg.records import SteadyState, Window
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene


@dataclass(frozen=True, slots=True)
class Averaging:
    """A run's slab grid, per-sample cycles, slab sums, steady state and the window the
    profile is averaged over (the steady state, else every whole cycle)."""

    grid: SlabGrid
    sums: SlabSums
    cycle: NDArray[np.int64]
    steady: SteadyState
    profile_window: Window


@dataclass(frozen=True, slots=True)
class PreparedRun:
    """What every stage reads: the run, its options and the bed's numbers (SI)."""

    rd: RunDir
    opt: AnalysisOptions
    scene: Scene
    samples: dict[str, NDArray[Any]]
    g: float
    d: float
    D: float
    has_intruder: bool
    avg: Averaging

    @property
    def half_width(self) -> float:
        """Half-width W of the dp/dy fit band [m]."""
        return self.opt.dpdy_half_width or (self.D / 2 + self.d)

    @property
    def intruder_mass(self) -> float | None:
        """The intruder's mass [kg per m of depth for discs]; None without one."""
        return float(self.samples["mass"][0]) if self.has_intruder else None


def as_run(run: RunDir | str | Path) -> RunDir:
    return run if isinstance(run, RunDir) else RunDir(run)


def slab_grid(run: RunDir, h: float) -> SlabGrid:
    sc = run.scene
    s = run.samples
    if s["t"].size == 0:
        raise AnalysisError(f"{run.path}: samples.npz holds no samples")
    top = float((s["x"][..., 1] + s["radius"][None, :]).max())
    return SlabGrid.covering(-sc.vibration.amplitude, top, h, sc.geometry.width)


def averaging(run: RunDir, h: float) -> Averaging:
    """The slab grid of height ``h`` [m], cycles, slab sums and steady state of ``run``."""
    sc, s = run.scene, run.samples
    grid = slab_grid(run, h)
    cycle = cycle_of_samples(s["t"], sc.period, sc.numerics.samples_per_cycle)
    m, v, x = s["mass"], s["v"], s["x"]
    ke = 0.5 * np.einsum("n,snk,snk->s", m, v, v)
    # area-weighted mean height of all discs: it measures the bed's dilation and, unlike the
    # small discs' centre of mass, does not move when the intruder and the small discs swap
    area = np.pi * s["radius"] ** 2
    centroid = x[..., 1] @ area / area.sum()
    steady = steady_state(ke, centroid, cycle, sc.period)
    if steady.window is not None:
        pw = steady.window
    else:
        avail = whole_cycles(cycle)
        avail = avail[avail >= 1] if (avail >= 1).any() else avail
        if avail.size == 0:
            raise AnalysisError(
                f"{run.path}: the run holds no whole vibration cycle to average over"
            )
        pw = Window(
            int(avail[0]),
            int(avail[-1]),
            avail[0] * sc.period,
            (avail[-1] + 1) * sc.period,
            "all_cycles_no_steady_state",
        )
    return Averaging(grid, slab_sums(s, grid), cycle, steady, pw)


def prepare(rd: RunDir, opt: AnalysisOptions) -> PreparedRun:
    sc, s = rd.scene, rd.samples
    d = sc.particles.d_small
    return PreparedRun(
        rd=rd,
        opt=opt,
        scene=sc,
        samples=s,
        g=float(rd.meta.get("derived", {}).get("gravity", GRAVITY)),
        d=d,
        D=sc.d_large,
        has_intruder=bool((s["kind"] == KIND_LARGE).any()),
        avg=averaging(rd, opt.slab_height or d),
    )
