"""The analysis of a run directory: Campbell's stress profile in horizontal slabs,
the pressure gradient at the intruder, buoyancy (Eq. 6), drag (Eq. 9-11) and the
reduction coefficient alpha (Eq. 8). Conventions: docs/analysis.md.

One pattern throughout: functions taking a run and frozen options, returning frozen
results.

    from vibroseg.analysis import AnalysisOptions, analyze, load_forces, load_profile
    res = analyze("runs/k6", AnalysisOptions(streaming="pooled"))
    res.profile  # DataFrame (profile.csv)
    res.forces   # vibroseg.records.Forces (forces.json)
    res.write()  # profile.csv and forces.json into the run directory

The analysis never knows which engine wrote the run directory.
"""

from vibroseg.analysis.core import Analysis, analyze, load_forces, load_profile
from vibroseg.analysis.options import AnalysisOptions
from vibroseg.records import FORCES_SCHEMA

__all__ = [
    "FORCES_SCHEMA",
    "Analysis",
    "AnalysisOptions",
    "analyze",
    "load_forces",
    "load_profile",
]
