"""Vibration cycles, the steady state, and the averaging windows.

Rules (docs/analysis.md, "Steady state"):

- **Cycles.** The samples are taken ``spc`` times per period at nominal phases
  ``t = p T / spc``; sample ``p`` belongs to cycle ``p // spc``. Only *whole* cycles
  (all ``spc`` phases present) are used, so every average is over whole periods of
  the floor and the floor's phase never biases a mean.
- **Steady state.** Take the cycle means of the total kinetic energy and of the bed
  centroid, the area-weighted mean height of all discs (it measures the bed's
  dilation and, unlike the small discs' centre of mass, does not move when the
  rising intruder and the small discs swap places at constant packing). For each
  series the start of the steady state is
  the truncation point of MSER (White 1997, the marginal standard error rule):
  the first ``d`` cycles are dropped where ``d`` minimises
  sum_{i>=d} (x_i - mean_d)^2 / (n - d)^2, searched over 1 <= d <= n/2 (cycle 0,
  the start from rest, is always dropped). The steady state starts at the later of
  the two truncation points and runs to the end of the last whole cycle. It needs
  at least :data:`MIN_CYCLES` cycles; otherwise there is no steady window.
- **Force window.** Rule ``"rise"`` (default): when the intruder rose, the pressure
  gradient at the intruder is averaged over the whole cycles of its constant-speed
  rise window alone, when that holds at least :data:`MIN_CYCLES` cycles; otherwise
  over the steady state. Rule ``"rise-and-steady"`` (the rule before issue 10): the
  cycles in both the steady state and the rise window, else the steady state. The
  intersection breaks when the bed-centroid MSER puts the start of the steady state
  after the end of the rise (seed 14 of the k = 6 study: the window fell back to the
  plateau, where dp/dy is a third of its value during the rise). A user window
  (t0, t1) replaces either rule (its whole cycles are used).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from vibroseg.records import SteadyState, Window

#: Fewest whole cycles an average (and its standard error) is taken over.
MIN_CYCLES = 3
#: Fraction of a period by which a sample may precede its nominal phase (the
#: ``spc=None`` rule of :func:`cycle_of_samples`).
PHASE_TOLERANCE = 0.01

#: The force-window rules (module docstring), the first the default.
FORCE_WINDOW_RULES = ("rise", "rise-and-steady")

FORCE_WINDOW_RULE_TEXT = {
    "rise": "the whole cycles of the rise window (the rise rule of meta rise.window) when the "
    "intruder rose and they are at least 3, else the steady state, unless a user window is given",
    "rise-and-steady": "the cycles in both the steady state and the rise window, else the "
    "steady state, unless a user window is given",
}

STEADY_RULE = (
    "MSER truncation (White 1997) of the cycle means of the total kinetic energy and of the "
    "bed centroid (area-weighted mean height of all discs), searched over 1 <= d <= n/2 "
    "cycles; the steady "
    "state starts at the later of the two and ends with the last whole cycle"
)


def cycle_of_samples(t: NDArray[np.float64], period: float, spc: int | None) -> NDArray[np.int64]:
    """Cycle of each sample, or -1 when it is not used (see module docstring).

    ``spc`` is the number of samples per cycle at nominal phases: a cycle is used when
    all ``spc`` phases were sampled. With ``spc=None`` (samples whose phases are not
    known, e.g. the trajectory the rise speed is measured on) sample times ``t`` are
    binned by ``floor(t / period + PHASE_TOLERANCE)`` and every cycle but the
    incomplete last one is used. The two rules differ, so the caller names its rule.
    """
    if spc is None:
        return _cycle_by_time(np.asarray(t, float), period)
    phase = np.rint(np.asarray(t, float) / (period / spc)).astype(np.int64)
    cycle = phase // spc
    if cycle.size == 0:
        return cycle
    counts = np.bincount(cycle, minlength=int(cycle.max()) + 1)
    distinct = np.zeros_like(counts)
    # a cycle is whole when every one of its spc phases was sampled
    uniq = np.unique(phase)
    np.add.at(distinct, uniq // spc, 1)
    whole = distinct == spc
    return np.where(whole[cycle], cycle, -1)


def _cycle_by_time(t: NDArray[np.float64], period: float) -> NDArray[np.int64]:
    # Samples sit at the steps nearest to their nominal phases, up to half a time step
    # early; a tolerance of 1 % of a period keeps a cycle's first sample in its cycle.
    cycle = np.floor(t / period + PHASE_TOLERANCE).astype(np.int64)
    n_full = int(math.floor(t.max() / period + PHASE_TOLERANCE)) if t.size else 0
    return np.where(cycle < n_full, cycle, -1)


def cycle_means(values: NDArray[np.float64], cycle: NDArray[np.int64], n_cycles: int):
    """Mean of ``values`` (S, ...) over the samples of each cycle -> (n_cycles, ...)."""
    keep = cycle >= 0
    c = cycle[keep]
    vals = values[keep].reshape(c.size, -1)
    counts = np.bincount(c, minlength=n_cycles).astype(float)
    out = np.stack(
        [np.bincount(c, weights=vals[:, j], minlength=n_cycles) for j in range(vals.shape[1])], -1
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        out = out / counts[:, None]
    return out.reshape((n_cycles, *values.shape[1:]))


def mser_truncation(x: NDArray[np.float64], *, d_min: int = 1) -> int:
    """MSER truncation point of the series ``x``: cycles to drop, ``d_min <= d <= n/2``."""
    n = x.size
    d_max = max(d_min, n // 2)
    best, best_d = np.inf, d_min
    for d in range(d_min, min(d_max, n - 1) + 1):
        tail = x[d:]
        score = float(((tail - tail.mean()) ** 2).sum()) / (n - d) ** 2
        if score < best - 1e-300:
            best, best_d = score, d
    return best_d


def _window(first: int, last: int, period: float, source: str) -> Window:
    return Window(
        first=first, last=last, t_start=first * period, t_end=(last + 1) * period, source=source
    )


def _steady(
    window: Window | None, n: int, ke_start: int | None, centroid_start: int | None
) -> SteadyState:
    return SteadyState(
        window=window,
        n_whole_cycles=n,
        ke_start_cycle=ke_start,
        centroid_start_cycle=centroid_start,
        rule=STEADY_RULE,
    )


def whole_cycles(cycle: NDArray[np.int64]) -> NDArray[np.int64]:
    """Sorted distinct whole cycles present."""
    return np.unique(cycle[cycle >= 0])


def steady_state(
    ke: NDArray[np.float64], com_y: NDArray[np.float64], cycle: NDArray[np.int64], period: float
) -> SteadyState:
    """The steady state of a run (rule in the module docstring).

    Parameters
    ----------
    ke : (S,) total kinetic energy per sample [J per m].
    com_y : (S,) bed centroid, the area-weighted mean height of all discs [m].
    cycle : (S,) cycle of each sample (:func:`cycle_of_samples`).
    period : vibration period [s].
    """
    cycles = whole_cycles(cycle)
    n = int(cycles.size)
    if n == 0 or not np.array_equal(cycles, np.arange(cycles[0], cycles[0] + n)):
        return _steady(None, n, None, None)
    c0 = int(cycles[0])
    n_all = c0 + n
    ke_c = cycle_means(ke, cycle, n_all)[c0:]
    com_c = cycle_means(com_y, cycle, n_all)[c0:]
    if n < MIN_CYCLES + 1:
        return _steady(None, n, None, None)
    d_ke = mser_truncation(ke_c)
    d_com = mser_truncation(com_c)
    first = c0 + max(d_ke, d_com)
    last = c0 + n - 1
    if last - first + 1 < MIN_CYCLES:
        return _steady(None, n, c0 + d_ke, c0 + d_com)
    return _steady(_window(first, last, period, "steady_state"), n, c0 + d_ke, c0 + d_com)


def force_window(
    steady: Window | None,
    period: float,
    *,
    rise_window: tuple[float, float] | None,
    user_window: tuple[float, float] | None = None,
    available: NDArray[np.int64] | None = None,
    rule: str = "rise",
) -> Window | None:
    """The window of the pressure gradient at the intruder (module docstring; ``rule``
    one of :data:`FORCE_WINDOW_RULES`).

    Returns None when the user window holds fewer than :data:`MIN_CYCLES` whole cycles,
    or when no rule applies and there is no ``steady`` window.
    """
    if user_window is not None:
        t0, t1 = user_window
        first = int(np.ceil(t0 / period - 1e-9))
        last = int(np.floor(t1 / period + 1e-9)) - 1
        if available is not None and available.size:
            first = max(first, int(available.min()))
            last = min(last, int(available.max()))
        if last - first + 1 < MIN_CYCLES:
            return None
        return _window(first, last, period, "user")
    if rule not in FORCE_WINDOW_RULES:
        raise ValueError(f"rule must be one of {FORCE_WINDOW_RULES}; got {rule!r}")
    if rise_window is not None:
        t0, t1 = rise_window
        first = int(np.floor(t0 / period + 1e-9))
        last = int(np.ceil(t1 / period - 1e-9)) - 1
        if available is not None and available.size:
            first = max(first, int(available.min()))
            last = min(last, int(available.max()))
        source = "rise_window"
        if rule == "rise-and-steady":
            if steady is None:
                return None
            first, last = max(steady.first, first), min(steady.last, last)
            source = "rise_window_and_steady_state"
        if last - first + 1 >= MIN_CYCLES:
            return _window(first, last, period, source)
    if steady is None:
        return None
    return _window(steady.first, steady.last, period, "steady_state")


def plateau_window(
    t_cycle: NDArray[np.float64],
    y_cycle: NDArray[np.float64],
    period: float,
    *,
    rise_end: float,
    h_end: float,
    available: NDArray[np.int64],
) -> Window | None:
    """The intruder's plateau: from the first cycle after the rise window (ending at
    ``rise_end`` [s]) whose mean intruder height ``y_cycle`` reaches the plateau height
    ``h_end``, to the last whole cycle; None when it is shorter than :data:`MIN_CYCLES`."""
    after = (t_cycle > rise_end) & (y_cycle >= h_end)
    if not after.any() or available.size == 0:
        return None
    first = max(int(np.floor(t_cycle[int(np.argmax(after))] / period)), int(available.min()))
    last = int(available.max())
    if last - first + 1 < MIN_CYCLES:
        return None
    return _window(first, last, period, "plateau")
