"""The intruder's steady rise speed from its trajectory, or "did not rise".

The rule (docs/conventions.md, "Rise speed"):

1. Heights are averaged over each whole vibration cycle, which removes the
   rattle at the floor frequency.
2. The start-up transient is skipped: when the floor starts, the settled bed is
   thrown up as a block and lands again within a few tenths of a second. It ends
   at the first cycle after the highest cycle-mean bed centre of mass (searched in
   the first half of the run) at which the bed centre of mass is back within
   three robust standard deviations of its median over the second half
   (:func:`startup_end`). The start height h0 is the median of the intruder's
   cycle means over the next ``START_FRACTION`` of the run (at least
   ``MIN_WINDOW_CYCLES`` cycles; of the planned run when the run-length rule,
   ``numerics.stop_rule``, may have ended it early: ``planned_cycles``).
3. The end height h1 is the median over the last ``END_FRACTION`` of the run.
   The intruder *rose* if max(cycle means) - h0 is at least ``min_climb``
   (default one small diameter); otherwise the result is "did not rise" and no
   speed is given.
4. The constant-speed window runs from the first cycle at h0 + 20 % of the
   climb to the first cycle at h0 + 80 % of it, where the climb is h1 - h0, or
   max - h0 when the intruder is still rising at the end (no plateau).
5. U is the least-squares slope of the cycle means in the window. The height
   wanders like a random walk about its drift, so the residuals of a line are
   not independent; the standard error comes from the per-cycle increments
   instead (:func:`slope_with_error`), and matches the scatter of U between seeds
   (docs/analysis.md, "Error bars"). A U within ``SIGNIFICANCE`` (2) standard
   errors of zero, or negative, gives status ``rise_not_significant``: the climb
   to the maximum was a fluctuation, or the intruder rose and sank back.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TypedDict

import numpy as np

from vibroseg.analysis.steady import cycle_means, cycle_of_samples
from vibroseg.records import RiseStatus
from vibroseg.scene.model import Scene
from vibroseg.scene.sections import STOP_RULES
from vibroseg.stats import long_run_se

SKIP_CYCLES = 2
START_FRACTION = 0.05
END_FRACTION = 0.2
WINDOW_LOW, WINDOW_HIGH = 0.2, 0.8
MIN_WINDOW_CYCLES = 3
#: A rise speed must exceed this many standard errors to count (else the climb to
#: the maximum was a fluctuation, or the intruder rose and sank back).
SIGNIFICANCE = 2.0

RISE_RULE = (
    "cycle-averaged intruder height; start-up transient skipped until the bed centre of "
    "mass is back within 3 robust sd of its second-half median; h0 = median over the next "
    "5% of the run (of its planned duration when numerics.stop_rule is on); h1 = median "
    "over the last 20%; rose if max - h0 >= min_climb (one small diameter); window "
    "from the first cycle at h0 + 20% of the climb to the first at h0 + 80%; U = "
    "least-squares slope in the window; standard error from the long-run variance of the "
    "per-cycle height increments (Geyer initial monotone sequence) times sqrt(6/5), the "
    "slope-to-mean ratio of a random walk; U must exceed 2 standard errors"
)


@dataclass(frozen=True, slots=True)
class Rise:
    """Result of :func:`rise_speed`. Speeds in m/s, heights in m, times in s."""

    status: RiseStatus
    speed: float | None
    speed_err: float | None
    window: tuple[float, float] | None
    h_start: float | None
    h_end: float | None
    h_max: float | None
    plateau_reached: bool | None
    min_climb: float
    startup_end: float | None = None  # time the start-up transient ended [s]
    rule: str = RISE_RULE

    @property
    def rose(self) -> bool:
        return self.status == RiseStatus.ROSE

    def to_dict(self) -> dict:
        return asdict(self)


class _NoSpeed(TypedDict):
    """The fields of a :class:`Rise` without a rise window."""

    speed: None
    speed_err: None
    window: None
    min_climb: float


class _Heights(TypedDict):
    """The height fields of a :class:`Rise` once the start height is measured."""

    h_start: float
    h_end: float
    h_max: float
    startup_end: float


def height_cycle_means(
    t: np.ndarray, y: np.ndarray, period: float
) -> tuple[np.ndarray, np.ndarray]:
    """Mean time [s] and mean ``y`` of each whole cycle of ``period`` [s] (incomplete
    last cycle dropped; the ``spc=None`` rule of
    :func:`vibroseg.analysis.steady.cycle_of_samples`)."""
    cycle = cycle_of_samples(t, period, None)
    n = int(cycle.max()) + 1 if cycle.size and cycle.max() >= 0 else 0
    if n == 0:
        return np.zeros(0), np.zeros(0)
    means = cycle_means(np.column_stack([t, y]), cycle, n)
    ok = np.bincount(cycle[cycle >= 0], minlength=n) > 0
    return means[ok, 0], means[ok, 1]


def planned_cycles(duration: float, period: float) -> int:
    """Whole cycles of a run scheduled for ``duration`` [s] (``rise_speed``'s
    ``planned_cycles`` for a run the run-length rule ended early)."""
    return int(math.floor(duration / period + 1e-9))


def rise_planned_cycles(scene: Scene) -> int | None:
    """``planned_cycles`` of :func:`rise_speed` for a run of ``scene``: the whole cycles
    of its ``numerics.duration`` when the run-length rule is on (the run may have ended
    early), else None (h0 from the cycles present, as for every run before the rule)."""
    if scene.numerics.stop_rule == STOP_RULES[0]:
        return None
    return planned_cycles(scene.numerics.duration, scene.period)


def startup_end(com: np.ndarray) -> int:
    """Index of the first cycle after the start-up transient (see module docstring).

    ``com`` holds the bed's cycle-mean centre-of-mass heights.
    """
    n = com.size
    if n < 4:
        return 0
    late = com[n // 2 :]
    ref = float(np.median(late))
    spread = 1.4826 * float(np.median(np.abs(late - ref)))
    spread = max(spread, 1e-9)
    peak = int(np.argmax(com[: max(n // 2, 1)]))
    calm = np.abs(com - ref) <= 3 * spread
    calm[:peak] = False
    return int(np.argmax(calm)) if calm.any() else 0


#: var(OLS slope) / var(mean increment) for a drift plus a random walk, sampled densely:
#: 12/T^3 times the integral of (t - T/2)(s - T/2) min(t, s) over [0, T]^2 is 6 / (5 T).
RANDOM_WALK_SLOPE_FACTOR = 6.0 / 5.0


def slope_with_error(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """OLS slope of ``y`` on ``t`` and a standard error valid when ``y`` wanders.

    An intruder's cycle-mean height is a drift plus a random walk (its residuals
    about a line are far from independent), so the error comes from the increments:
    the long-run variance of dy per cycle (:func:`~vibroseg.stats.long_run_se`)
    gives the error of their mean, and the OLS slope of a random walk has
    :data:`RANDOM_WALK_SLOPE_FACTOR` times its variance.
    """
    tc = t - t.mean()
    sxx = float(tc @ tc)
    slope = float(tc @ (y - y.mean()) / sxx)
    step = float(np.mean(np.diff(t)))
    _, se_inc, _ = long_run_se(np.diff(y))
    if not math.isfinite(se_inc):
        return slope, math.nan
    return slope, math.sqrt(RANDOM_WALK_SLOPE_FACTOR) * se_inc / step


def rise_speed(
    t: np.ndarray,
    y: np.ndarray | None,
    period: float,
    *,
    min_climb: float,
    bed_com: np.ndarray | None = None,
    planned_cycles: int | None = None,
) -> Rise:
    """The steady rise speed of the intruder (see the module docstring).

    Parameters
    ----------
    t : sample times since the floor started [s].
    y : intruder heights [m], or None when the bed has no intruder.
    period : vibration period [s].
    min_climb : least climb that counts as a rise [m].
    bed_com : centre-of-mass height of the small particles at the same times [m],
        used to skip the start-up transient (none skipped beyond ``SKIP_CYCLES``
        when not given).
    planned_cycles : the whole cycles the run was scheduled for, when it was ended early
        by the run-length rule (``numerics.stop_rule``): h0 is then the median over
        ``START_FRACTION`` of these, the cycles the full-length run would have used, so
        that ending a run early does not move its start height; None: of the cycles
        present.
    """
    blank = _NoSpeed(speed=None, speed_err=None, window=None, min_climb=min_climb)
    if y is None or not np.isfinite(y).all():
        return Rise(
            status=RiseStatus.NO_INTRUDER,
            h_start=None,
            h_end=None,
            h_max=None,
            plateau_reached=None,
            **blank,
        )
    tm, ym = height_cycle_means(np.asarray(t, float), np.asarray(y, float), period)
    n = tm.size
    if n < SKIP_CYCLES + 2 * MIN_WINDOW_CYCLES:
        return Rise(
            status=RiseStatus.WINDOW_TOO_SHORT,
            h_start=None,
            h_end=None,
            h_max=None,
            plateau_reached=None,
            **blank,
        )
    skip = SKIP_CYCLES
    if bed_com is not None:
        _, com = height_cycle_means(np.asarray(t, float), np.asarray(bed_com, float), period)
        skip = max(skip, startup_end(com))
    if n - skip < 2 * MIN_WINDOW_CYCLES:
        return Rise(
            status=RiseStatus.WINDOW_TOO_SHORT,
            h_start=None,
            h_end=None,
            h_max=None,
            plateau_reached=None,
            **blank,
        )
    n_plan = n if planned_cycles is None else max(int(planned_cycles), n)
    n_start = max(MIN_WINDOW_CYCLES, int(round(START_FRACTION * n_plan)))
    h0 = float(np.median(ym[skip : skip + n_start]))
    n_end = max(1, int(round(END_FRACTION * n)))
    h1 = float(np.median(ym[-n_end:]))
    hmax = float(ym[skip:].max())
    heights = _Heights(h_start=h0, h_end=h1, h_max=hmax, startup_end=float(tm[skip]))
    if hmax - h0 < min_climb:
        return Rise(status=RiseStatus.DID_NOT_RISE, plateau_reached=None, **heights, **blank)
    tail_slope, tail_err = slope_with_error(tm[-n_end:], ym[-n_end:]) if n_end >= 3 else (0.0, 1.0)
    plateau = not (tail_slope > 2 * tail_err and tail_slope > 0)
    climb = (h1 if plateau else hmax) - h0
    if climb < min_climb:  # rose, then sank back: take the climb to the maximum
        climb = hmax - h0
    lo_level, hi_level = h0 + WINDOW_LOW * climb, h0 + WINDOW_HIGH * climb
    after = np.arange(n) >= skip
    i0 = int(np.argmax(after & (ym >= lo_level)))
    above_hi = after & (ym >= hi_level) & (np.arange(n) > i0)
    i1 = int(np.argmax(above_hi)) if above_hi.any() else n - 1
    if i1 - i0 + 1 < MIN_WINDOW_CYCLES:
        return Rise(
            status=RiseStatus.WINDOW_TOO_SHORT,
            plateau_reached=plateau,
            **heights,
            speed=None,
            speed_err=None,
            window=(float(tm[i0]), float(tm[i1])),
            min_climb=min_climb,
        )
    u, u_err = slope_with_error(tm[i0 : i1 + 1], ym[i0 : i1 + 1])
    return Rise(
        status=RiseStatus.ROSE if u > SIGNIFICANCE * u_err else RiseStatus.RISE_NOT_SIGNIFICANT,
        speed=u,
        speed_err=u_err,
        window=(float(tm[i0]), float(tm[i1])),
        plateau_reached=plateau,
        min_climb=min_climb,
        **heights,
    )
