"""Every choice of the analysis, validated when it is made (:class:`AnalysisOptions`),
and the allowed values of its gradient source and estimator."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vibroseg.analysis import averaged as av
from vibroseg.analysis.profile import STREAMING_MEANS
from vibroseg.analysis.steady import FORCE_WINDOW_RULES
from vibroseg.errors import ConfigError
from vibroseg.paper import CD_FROUDE_EXPONENT, FROUDE_RANGE, LAMBDA

#: Where the gradient of Eq. 6 comes from (:attr:`AnalysisOptions.gradient`).
GRADIENT_SOURCES = ("pressure", "hydrostatic", "reference")
#: Estimators of the run's own pressure gradient, the first the default
#: (docs/analysis.md, "Momentum balance").
GRADIENT_ESTIMATORS = ("control-variate", "plain", *av.ENGINE_ESTIMATORS)


@dataclass(frozen=True, slots=True, kw_only=True)
class AnalysisOptions:
    """Every choice of the analysis (all recorded in forces.json).

    Parameters
    ----------
    slab_height : slab height [m]; None: one small diameter d.
    streaming : ``"pooled"`` (Campbell, default) or ``"per-sample"`` streaming mean.
    dpdy_half_width : half-width W of the dp/dy fit band [m]; None: D/2 + d.
    gradient : which gradient enters Eq. 6: ``"pressure"`` (Eq. 5 profile of this run),
        ``"hydrostatic"`` (rho_bulk g of this run) or ``"reference"`` (Eq. 5 profile of
        ``reference_run`` at the intruder's height); None: reference when a reference
        run is given, else pressure.
    reference_run : the same bed without the intruder (``particles.n_large = 0``).
    window : user force window (t0, t1) [s]; None: ``force_window_rule``.
    force_window_rule : ``"rise"`` (default: the rise window alone when the intruder
        rose) or ``"rise-and-steady"`` (the rule before issue 10: the rise window within
        the steady state); :mod:`vibroseg.analysis.steady`.
    gradient_estimator : ``"control-variate"`` (the P gradient corrected by two zero-mean
        control variates from exact momentum balance, with the Cundall damping force;
        :mod:`vibroseg.analysis.balance`), ``"plain"`` (the P gradient alone), or from the
        engine's time-averaged slab stress of a run with ``numerics.stress_average_every``
        (:mod:`vibroseg.analysis.averaged`): ``"engine"`` (its P gradient) or
        ``"engine-control-variate"`` (with the sum-rule control variate); used when the
        gradient source is ``"pressure"``.
    lam : lambda of Eq. 11 [-]. cylinder_length : L of Eq. 9 [m] (1 m: per metre of depth).
    exponent : slope of Eq. 11 [-]. froude_range : where Eq. 11 is trusted [-].
    """

    slab_height: float | None = None
    streaming: str = "pooled"
    dpdy_half_width: float | None = None
    gradient: str | None = None
    reference_run: str | Path | None = None
    window: tuple[float, float] | None = None
    force_window_rule: str = FORCE_WINDOW_RULES[0]
    gradient_estimator: str = GRADIENT_ESTIMATORS[0]
    lam: float = LAMBDA
    cylinder_length: float = 1.0
    exponent: float = CD_FROUDE_EXPONENT
    froude_range: tuple[float, float] = FROUDE_RANGE

    def __post_init__(self) -> None:
        def positive(name: str, v: float | None) -> None:
            if v is not None and not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ConfigError(
                    f"{name} must be a positive number of metres; got {v!r}", parameter=name
                )

        positive("slab_height", self.slab_height)
        positive("dpdy_half_width", self.dpdy_half_width)
        positive("cylinder_length", self.cylinder_length)
        if self.streaming not in STREAMING_MEANS:
            raise ConfigError(
                f"streaming must be one of {', '.join(STREAMING_MEANS)}; got {self.streaming!r}",
                parameter="streaming",
            )
        if self.gradient is not None and self.gradient not in GRADIENT_SOURCES:
            raise ConfigError(
                f"gradient must be one of {', '.join(GRADIENT_SOURCES)}; got {self.gradient!r}",
                parameter="gradient",
            )
        if self.gradient == "reference" and self.reference_run is None:
            raise ConfigError(
                "gradient='reference' needs reference_run (a run directory)",
                parameter="reference_run",
            )
        for name, allowed in (
            ("force_window_rule", FORCE_WINDOW_RULES),
            ("gradient_estimator", GRADIENT_ESTIMATORS),
        ):
            if getattr(self, name) not in allowed:
                raise ConfigError(
                    f"{name} must be one of {', '.join(allowed)}; got {getattr(self, name)!r}",
                    parameter=name,
                )
        if not math.isfinite(self.lam):
            raise ConfigError(f"lam must be a finite number; got {self.lam!r}", parameter="lam")
        if self.window is not None and not (self.window[1] > self.window[0] >= 0):
            raise ConfigError(
                f"window (t0, t1) needs 0 <= t0 < t1 [s]; got {self.window!r}", parameter="window"
            )
        lo, hi = self.froude_range
        if not 0 <= lo < hi:
            raise ConfigError(f"Froude range must satisfy 0 <= lo < hi; got {self.froude_range!r}")

    @property
    def gradient_source(self) -> str:
        return self.gradient or ("reference" if self.reference_run is not None else "pressure")

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["reference_run"] = None if self.reference_run is None else str(self.reference_run)
        d["gradient"] = self.gradient_source
        return d
