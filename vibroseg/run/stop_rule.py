"""The run-length rule (``numerics.stop_rule``): when a production run may end early.

A run needs to last until the analysis' rise window (vibroseg.analysis.rise) is
closed and measured on a plateau; longer buys nothing for Eq. 8's alpha, whose force
window is the rise window. The rule ``"plateau"`` asks the analysis' own rise rule,
applied to the trajectory so far, at each check time (every :data:`CHECK_EVERY` s of
the vibrated run from :data:`MIN_TIME` on), and ends the run at the first check where

* **plateau**: the intruder climbed (status ``rose`` or ``rise_not_significant``),
  the tail of the run says it has stopped climbing (``plateau_reached``) and it is at
  the free surface (h1 >= 2 x the bed's centre-of-mass height - :data:`SURFACE_MARGIN`
  small diameters; an intruder often pauses on its way up, and a window measured on
  such a pause is a different window from the whole run's), the rise
  window ended before the last :data:`~vibroseg.analysis.rise.END_FRACTION` of the
  run began (so the end height h1 is measured on the plateau, after the window), the
  window agrees with the previous check's to :data:`WINDOW_TOLERANCE_CYCLES` cycles at
  both ends (more run no longer moves it), and it holds at least :data:`MIN_EFFECTIVE`
  effective cycles (whole cycles in the window / the autocorrelation time of the
  intruder's per-cycle height increments there, the series behind U's error); or
* **no_rise**: from :data:`NO_RISE_TIME` on, the intruder has not climbed one small
  diameter above its start height (status ``did_not_rise``).

Because the decision is the analysis' rule on the same samples, the analysis of the
shortened run sees the window the rule saw. The parameters are fixed for the rule's
name (a change would be a new name, so a run id always means one rule); they are
recorded in meta.json with the check that fired (:func:`record`). The evidence
that chose them: docs/results/run-length/.

The rule sits in the run stage because it is the analysis' rule: the engine does not
know it. :func:`for_scene` gives the scene's rule (a :class:`PlateauRule`, None when
``numerics.stop_rule`` is ``off``), which :func:`vibroseg.run.execute.run_scene` hands
to an engine that can stop early; the engine asks it what
:class:`vibroseg.engine.base.StopRule` defines (check times, rows, decision, record).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, ClassVar

import numpy as np

from vibroseg.analysis.rise import END_FRACTION, height_cycle_means, planned_cycles, rise_speed
from vibroseg.records import RiseStatus
from vibroseg.rundir import SampleRecorder
from vibroseg.scene.model import Scene
from vibroseg.scene.sections import STOP_RULES
from vibroseg.stats import autocorrelation_time

__all__ = [
    "STOP_RULES", "PlateauRule", "StopCheck", "check_times", "decide", "decide_rows",
    "for_scene", "heights", "record", "replay",
]  # fmt: skip
#: Simulated time between two checks [s].
CHECK_EVERY = 0.5
#: The first check [s of the vibrated run].
MIN_TIME = 2.0
#: From this time on [s] a run whose intruder has not climbed one small diameter ends.
NO_RISE_TIME = 7.5
#: Least number of effective cycles in the rise window.
MIN_EFFECTIVE = 10.0
#: The intruder is at the free surface when its end height h1 is at least twice the bed's
#: centre-of-mass height (the surface of a uniformly packed bed standing on y = 0), both
#: medians over the run's last END_FRACTION, less this many small diameters.
SURFACE_MARGIN = 1.0
#: The rise window must end before the last this fraction of the run so far begins: the
#: start-up rule's reference (the bed's centre of mass over the second half of the run)
#: and the end height h1 (its last END_FRACTION) are then measured on the plateau, as in
#: the full-length run.
PLATEAU_FRACTION = 0.5
#: Two checks agree on the rise window when both ends moved by at most this many cycles.
WINDOW_TOLERANCE_CYCLES = 2.0

CLIMBED = tuple(s for s in RiseStatus if s.climbed)


@dataclass(frozen=True, slots=True)
class StopCheck:
    """One check of the rule at time ``t`` [s]: ``stop`` and why (``reason``:
    ``plateau`` or ``no_rise``; None while the run goes on), the rise status, window
    [s] and effective cycles it saw."""

    t: float
    stop: bool
    reason: str | None
    rise_status: str
    window: tuple[float, float] | None
    n_effective: float | None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def check_times(duration: float) -> np.ndarray:
    """The check times [s] of a vibrated run of ``duration`` s (before its end)."""
    n = int(math.floor((duration - MIN_TIME) / CHECK_EVERY + 1e-9)) + 1
    t = MIN_TIME + CHECK_EVERY * np.arange(max(n, 0))
    return t[t < duration - 1e-9]


def effective_cycles(tm: np.ndarray, ym: np.ndarray, window: tuple[float, float]) -> float:
    """Whole cycles in ``window`` over the autocorrelation time of the per-cycle height
    increments in it (the series U's standard error comes from)."""
    inside = (tm >= window[0] - 1e-12) & (tm <= window[1] + 1e-12)
    n = int(inside.sum())
    if n < 3:
        return float(n)
    tau = autocorrelation_time(np.diff(ym[inside]))
    return n / tau if math.isfinite(tau) and tau > 0 else float(n)


def decide(
    t: np.ndarray,
    y: np.ndarray,
    bed_com: np.ndarray,
    *,
    period: float,
    min_climb: float,
    previous: StopCheck | None = None,
    planned_cycles: int | None = None,
) -> StopCheck:
    """Apply the rule to the trajectory so far (sample times ``t`` [s] since the floor
    started, intruder heights ``y`` and bed centre of mass ``bed_com`` [m]); the check
    time is ``t[-1]``. ``previous`` is the check before this one (None at the first)."""
    t = np.asarray(t, float)
    now = float(t[-1]) if t.size else 0.0
    r = rise_speed(
        t, y, period, min_climb=min_climb, bed_com=bed_com, planned_cycles=planned_cycles
    )
    window = r.window  # a tuple (rise_speed builds it) or None
    if r.status == RiseStatus.DID_NOT_RISE:
        return StopCheck(now, now >= NO_RISE_TIME - 1e-9, "no_rise", r.status, None, None)
    if r.status not in CLIMBED or window is None:
        return StopCheck(now, False, None, r.status, window, None)
    tm, ym = height_cycle_means(t, np.asarray(y, float), period)
    _, com = height_cycle_means(t, np.asarray(bed_com, float), period)
    n_tail = max(1, int(round(END_FRACTION * tm.size)))
    surface = 2.0 * float(np.median(com[-n_tail:])) - SURFACE_MARGIN * min_climb
    at_surface = r.h_end is not None and r.h_end >= surface
    n_eff = effective_cycles(tm, ym, window)
    stable = (
        previous is not None
        and previous.window is not None
        and all(
            abs(a - b) <= WINDOW_TOLERANCE_CYCLES * period + 1e-12
            for a, b in zip(window, previous.window, strict=True)
        )
    )
    stop = bool(
        r.plateau_reached
        and at_surface
        and window[1] <= (1.0 - PLATEAU_FRACTION) * now
        and stable
        and n_eff >= MIN_EFFECTIVE
    )
    return StopCheck(now, stop, "plateau" if stop else None, r.status, window, n_eff)


#: The columns of :func:`heights` (and of the rows :func:`decide_rows` takes).
HEIGHT_COLUMNS = ("t", "step", "intruder_y", "bed_com_y")


def heights(rec: SampleRecorder, start: int = 0) -> np.ndarray:
    """Rows of :data:`HEIGHT_COLUMNS` for the samples ``start:`` of ``rec``: the
    columns of ``SampleRecorder.trajectory_rows`` the rule reads, computed the same way,
    from the new samples only (the driver adds them up check by check)."""
    x = np.stack(rec.x[start:])
    small = rec.kind != 0
    m = rec.mass
    com = (x[:, small, 1] * m[small]).sum(axis=1) / m[small].sum()
    y = x[:, 0, 1] if bool((rec.kind == 0).any()) else np.full(com.size, np.nan)
    return np.column_stack([rec.t[start:], rec.step[start:], y, com])


def decide_rows(
    rows: np.ndarray, *, period: float, min_climb: float, previous: StopCheck | None,
    duration: float,
) -> StopCheck:  # fmt: skip
    """:func:`decide` on rows of :data:`HEIGHT_COLUMNS` (:func:`heights`) of a run
    scheduled for ``duration`` [s]."""
    return decide(
        rows[:, 0], rows[:, 2], rows[:, 3], period=period, min_climb=min_climb,
        previous=previous, planned_cycles=planned_cycles(duration, period),
    )  # fmt: skip


def record(
    rule: str, check: StopCheck | None, *, step: int | None, n_checks: int
) -> dict[str, Any]:
    """What meta.json records of the rule (key ``stop_rule``): the rule, its parameters,
    the check that fired (or the last one made, when the run went its whole duration),
    ``stopped_at_s`` and ``stop_reason`` (None both when it did not fire)."""
    fired = check if check is not None and check.stop else None
    return {
        "rule": rule,
        "parameters": parameters(),
        "stopped_at_s": fired.t if fired else None,
        "stop_reason": fired.reason if fired else None,
        "stop_step": step if fired else None,
        "n_checks": n_checks,
        "check": check.to_dict() if check is not None else None,
    }


def parameters() -> dict[str, float]:
    """The rule's fixed parameters (recorded in meta.json)."""
    return {
        "check_every_s": CHECK_EVERY,
        "min_time_s": MIN_TIME,
        "no_rise_time_s": NO_RISE_TIME,
        "min_effective_cycles": MIN_EFFECTIVE,
        "window_tolerance_cycles": WINDOW_TOLERANCE_CYCLES,
        "surface_margin_d": SURFACE_MARGIN,
        "end_fraction": END_FRACTION,
        "plateau_fraction": PLATEAU_FRACTION,
    }


def replay(
    t: np.ndarray, y: np.ndarray, bed_com: np.ndarray, *, period: float, min_climb: float,
    duration: float,
) -> StopCheck | None:  # fmt: skip
    """The check that would have ended a run with this whole trajectory early, or None
    when the rule lets it run to ``duration`` (the offline study, and what the engine
    does: it calls :func:`decide` on the samples up to each check time)."""
    t = np.asarray(t, float)
    prev = None
    plan = planned_cycles(duration, period)
    for tc in check_times(duration):
        upto = t <= tc + 1e-12
        prev = decide(
            t[upto], y[upto], bed_com[upto], period=period, min_climb=min_climb,
            previous=prev, planned_cycles=plan,
        )  # fmt: skip
        if prev.stop:
            return prev
    return None


@dataclass(frozen=True, slots=True, kw_only=True)
class PlateauRule:
    """The rule ``plateau`` for one scene: a bed of vibration period ``period`` [s] whose
    small grains are ``min_climb`` [m] across, scheduled for ``duration`` [s] of
    vibration. What an engine asks of it is :class:`vibroseg.engine.base.StopRule`."""

    period: float
    min_climb: float
    duration: float
    #: The rule's name in ``numerics.stop_rule``.
    name: ClassVar[str] = STOP_RULES[1]

    @classmethod
    def for_scene(cls, scene: Scene) -> PlateauRule:
        return cls(
            period=scene.period,
            min_climb=scene.particles.d_small,
            duration=scene.numerics.duration,
        )

    def check_times(self) -> np.ndarray:
        """:func:`check_times` of the scheduled duration [s]."""
        return check_times(self.duration)

    def rows(self, recorder: SampleRecorder, start: int) -> np.ndarray:
        """:func:`heights`: rows of :data:`HEIGHT_COLUMNS`."""
        return heights(recorder, start)

    def decide(self, rows: np.ndarray, previous: StopCheck | None) -> StopCheck:
        """:func:`decide_rows` on the rows of the samples so far."""
        return decide_rows(
            rows,
            period=self.period,
            min_climb=self.min_climb,
            previous=previous,
            duration=self.duration,
        )

    def record(self, last: StopCheck | None, *, step: int | None, n_checks: int) -> dict[str, Any]:
        """:func:`record` of this rule."""
        return record(self.name, last, step=step, n_checks=n_checks)


def for_scene(scene: Scene) -> PlateauRule | None:
    """The run-length rule of ``scene`` (``numerics.stop_rule``), None when it is off."""
    rule = scene.numerics.stop_rule
    if rule == STOP_RULES[0]:
        return None
    if rule == PlateauRule.name:
        return PlateauRule.for_scene(scene)
    raise ValueError(f"no run-length rule {rule!r}")  # the scene validates its choices
