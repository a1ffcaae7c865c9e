"""``analyze``: one run directory in, the profile and the :class:`~vibroseg.records.Forces`
record out.

Pattern: MDAnalysis' prepare / per-step / conclude. :func:`~vibroseg.analysis.prepare.prepare`
reads the run once (its samples, slab grid, cycles, slab sums and steady state); then
one short function per stage (:mod:`vibroseg.analysis.stages`) fills one section of the
record, in pipeline order, each from the run and the sections before it:

    rise -> windows -> profile -> gradient -> forces -> plateau

and :func:`_conclude` adds the errors and the conventions and assembles the record.
No stage keeps hidden state: each returns frozen values.

    from vibroseg.analysis import analyze, AnalysisOptions, load_profile, load_forces
    result = analyze("runs/k6", AnalysisOptions(slab_height=0.01))
    result.profile            # pandas DataFrame, one row per slab (profile.csv)
    result.forces             # vibroseg.records.Forces (forces.json)
    result.forces.forces.F_p  # buoyancy [N/m]; result.alpha, result.status
    result.write()            # profile.csv and forces.json, atomically
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from vibroseg.analysis import stages
from vibroseg.analysis.conventions import conventions
from vibroseg.analysis.options import AnalysisOptions
from vibroseg.analysis.prepare import PreparedRun, as_run, prepare
from vibroseg.analysis.profile import CycleBlocks
from vibroseg.analysis.slabs import SlabGrid
from vibroseg.records import (
    AlphaStatus,
    Forces,
    ForceTerms,
    Plateau,
    ProfileSection,
    RiseSection,
    RunInfo,
    Windows,
)
from vibroseg.rundir import RunDir


@dataclass(frozen=True, slots=True)
class Analysis:
    """Result of :func:`analyze`: ``profile`` (DataFrame) and ``forces`` (the record)."""

    run: RunDir
    profile: pd.DataFrame
    forces: Forces
    grid: SlabGrid
    blocks: CycleBlocks = field(repr=False)
    force_blocks: CycleBlocks | None = field(repr=False)

    @property
    def alpha(self) -> float | None:
        """alpha of Eq. 8 [-], None when undefined (:attr:`status` says why)."""
        return self.forces.alpha

    @property
    def status(self) -> AlphaStatus:
        return self.forces.status

    def write(self, out: str | Path | None = None) -> Path:
        """Write profile.csv and forces.json into ``out`` (default: the run directory),
        each atomically (temporary file + rename); return ``out``. The profile figure is
        the picture stage's (:func:`vibroseg.viz.figures.save_profile`)."""
        out = Path(out) if out is not None else self.run.path
        buf = io.StringIO()
        buf.write(
            "# vibroseg profile: slab y in the lab frame (floor oscillates about y = 0); "
            f"window {self.forces.windows.profile_window.to_json()}; see docs/analysis.md\n"
        )
        self.profile.to_csv(buf, index=False, float_format="%.9g")
        self.run.write_analysis(buf.getvalue(), self.forces, out)
        return out


def _conclude(
    r: PreparedRun,
    *,
    run: RunInfo,
    rise: RiseSection,
    windows: Windows,
    profile: ProfileSection,
    work: stages.GradientWork,
    forces: ForceTerms,
    plateau: Plateau,
    nu: dict[str, Any],
) -> Forces:
    """The record (MDAnalysis' ``_conclude``): the stages' sections, the errors, the
    conventions and the options."""
    return Forces(
        run=run,
        rise=rise,
        windows=windows,
        profile=profile,
        gradient=work.section,
        forces=forces,
        plateau=plateau,
        errors=stages.errors(work, nu),
        conventions=conventions(run, windows, profile, forces),
        options=r.opt.to_dict(),
    )


def analyze(run: RunDir | str | Path, options: AnalysisOptions | None = None) -> Analysis:
    """Profile, pressure gradient, buoyancy, drag and alpha of one run.

    Parameters
    ----------
    run : a complete run directory (or its path; incomplete runs are refused with
        :class:`~vibroseg.errors.RunIncompleteError`).
    options : the analysis choices (:class:`AnalysisOptions`).

    Returns
    -------
    Analysis : ``.profile`` (DataFrame, profile.csv), ``.forces``
        (:class:`~vibroseg.records.Forces`, forces.json).
    """
    r = prepare(as_run(run), options or AnalysisOptions())
    rise, rise_rule = stages.rise(r)
    windows = stages.windows(r, rise)
    profile_section, profile, blocks = stages.profile(r)
    work = stages.gradient(r, windows.force_window)
    nu = stages.nu_max(r, work)
    forces = _conclude(
        r,
        run=stages.run_info(r),
        rise=rise,
        windows=windows,
        profile=profile_section,
        work=work,
        forces=stages.forces(r, rise, windows.force_window, work.section, nu),
        plateau=stages.plateau(r, rise, rise_rule, work),
        nu=nu,
    )
    return Analysis(r.rd, profile, forces, r.avg.grid, blocks, work.blocks)


def load_profile(run_dir: str | Path) -> pd.DataFrame:
    """Read ``profile.csv`` written by :meth:`Analysis.write`."""
    return RunDir(run_dir, require_complete=False).profile


def load_forces(run_dir: str | Path) -> Forces:
    """Read ``forces.json`` written by :meth:`Analysis.write` as its record."""
    return RunDir(run_dir, require_complete=False).forces


__all__ = ["Analysis", "AnalysisOptions", "analyze", "load_forces", "load_profile"]
