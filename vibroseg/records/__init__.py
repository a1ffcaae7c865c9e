"""The shape of what the stages hand each other: every status as an enum
(:mod:`vibroseg.records.status`) and the result of an analysis, :class:`Forces`
(``forces.json``), as a typed record (:mod:`vibroseg.records.forces`); how a record is
stored and read back is :mod:`vibroseg.records.base`.

A newcomer learns the shape of a run's result from :mod:`vibroseg.records.forces`.
Ground floor: imports only the standard library, numpy and :mod:`vibroseg.errors`.
"""

from vibroseg.records.base import RecordError
from vibroseg.records.forces import (
    FORCES_SCHEMA,
    Errors,
    ErrorTaus,
    Estimate,
    Forces,
    ForceTerms,
    Gradient,
    GradientFit,
    MomentumBalance,
    Plateau,
    PlateauEstimate,
    ProfileSection,
    RiseSection,
    RunInfo,
    SteadyState,
    Window,
    Windows,
)
from vibroseg.records.status import AlphaStatus, FitStatus, RiseStatus, RunState, RunStatus

__all__ = [
    "FORCES_SCHEMA",
    "AlphaStatus",
    "ErrorTaus",
    "Errors",
    "Estimate",
    "FitStatus",
    "ForceTerms",
    "Forces",
    "Gradient",
    "GradientFit",
    "MomentumBalance",
    "Plateau",
    "PlateauEstimate",
    "ProfileSection",
    "RecordError",
    "RiseSection",
    "RiseStatus",
    "RunInfo",
    "RunState",
    "RunStatus",
    "SteadyState",
    "Window",
    "Windows",
]
