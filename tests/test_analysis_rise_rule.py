"""The rise rule (vibroseg.analysis.rise, docs/conventions.md "Rise speed") at its
boundaries: trajectories built from chosen cycle means, so each step of the rule (the
shortest usable run, the start-up skip, the 20/80 % window, the plateau, the
2-standard-error significance) is met exactly or missed by one cycle."""

from __future__ import annotations

import numpy as np
import pytest

from vibroseg.analysis import rise as rz
from vibroseg.analysis.rise import height_cycle_means, planned_cycles, rise_speed, startup_end
from vibroseg.scene.model import Scene

PERIOD = 0.04
SPC = 8


def _from_cycle_means(means, com=None):
    """Sample times and heights whose whole-cycle means are ``means`` (constant within a
    cycle), plus one sample of the next cycle so the last listed cycle is whole."""
    means = np.asarray(means, float)
    t = np.arange(means.size * SPC + 1) * PERIOD / SPC
    y = np.append(np.repeat(means, SPC), means[-1])
    if com is None:
        return t, y
    com = np.asarray(com, float)
    return t, y, np.append(np.repeat(com, SPC), com[-1])


def test_cycle_means_of_a_built_trajectory() -> None:
    t, y = _from_cycle_means([1.0, 2.0, 4.0])
    tm, ym = height_cycle_means(t, y, PERIOD)
    assert ym.tolist() == [1.0, 2.0, 4.0]
    assert tm == pytest.approx((np.arange(3) + 0.5) * PERIOD - PERIOD / SPC / 2, rel=1e-12)
    # the incomplete last cycle (one sample) is dropped; no whole cycle: empty
    assert [a.size for a in height_cycle_means(t[:5], y[:5], PERIOD)] == [0, 0]
    assert [a.size for a in height_cycle_means(t[:0], y[:0], PERIOD)] == [0, 0]


def test_the_shortest_usable_run_is_skip_plus_two_windows() -> None:
    n_min = rz.SKIP_CYCLES + 2 * rz.MIN_WINDOW_CYCLES
    assert n_min == 8
    # a steady climb of 1 cm per cycle after the skipped cycles
    ramp = [0.0] * 4 + [0.01 * k for k in range(1, n_min - 3)]
    t, y = _from_cycle_means(ramp[:n_min])
    r = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert r.status != "window_too_short" and r.window is not None
    assert r.h_start == 0.0 and r.startup_end == pytest.approx(
        (rz.SKIP_CYCLES + 0.5) * PERIOD - PERIOD / SPC / 2, rel=1e-12
    )
    t, y = _from_cycle_means(ramp[: n_min - 1])
    short = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert short.status == "window_too_short" and short.window is None
    assert (short.h_start, short.h_end, short.h_max, short.speed) == (None,) * 4
    assert short.min_climb == 0.01


def _ramp_run(tail, *, base=0.0, lead=6, step=0.01, top=0.10):
    """``lead`` cycles at ``base``, a climb of ``step`` per cycle to ``base + top``, then
    the cycle means ``tail`` (offsets from base)."""
    k = int(round(top / step))
    means = [base] * lead + [base + step * i for i in range(1, k + 1)] + [base + v for v in tail]
    return _from_cycle_means(means)


def _window_cycles(r) -> tuple[int, int]:
    """The window's first and last cycle (cycle means sit at (c + 7/16) PERIOD)."""
    return tuple(int(round(w / PERIOD - 0.5 + 1 / (2 * SPC))) for w in r.window)


def test_the_window_is_20_to_80_percent_of_the_climb_to_the_plateau() -> None:
    # overshoot to 0.10, then a plateau at 0.08: the climb is h1 - h0 = 0.08, so the
    # window runs from the first cycle at >= 0.016 (0.02, cycle 7) to the first at
    # >= 0.064 (0.07, cycle 12); with the maximum instead it would be cycles 8 to 14
    t, y = _ramp_run([0.08] * 4)
    r = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert (r.status, r.plateau_reached) == ("rose", True)
    assert (r.h_start, r.h_end, r.h_max) == (0.0, 0.08, pytest.approx(0.10, abs=1e-15))
    assert _window_cycles(r) == (7, 12)
    # U: the slope of the cycle means in the window, 1 cm per cycle
    assert r.speed == pytest.approx(0.01 / PERIOD, rel=1e-9)
    assert r.min_climb == 0.01


def test_still_rising_takes_the_climb_to_the_maximum() -> None:
    # no plateau: the last 20 % (4 cycles) still climb, so the climb is max - h0 = 0.14:
    # window from >= 0.028 (0.03, cycle 8) to >= 0.112 (0.12, cycle 17); with h1 = 0.125
    # instead it would end at cycle 15
    t, y = _ramp_run([], top=0.14)
    r = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert (r.status, r.plateau_reached) == ("rose", False)
    assert _window_cycles(r) == (8, 17)


def test_a_tail_of_three_cycles_is_tested_for_a_plateau() -> None:
    # 13 cycles: the last 20 % is 3 cycles (round(2.6)), enough for a slope and its
    # error: a tail that still climbs steadily is no plateau
    t, y = _from_cycle_means([0.0] * 5 + [0.01 * i for i in range(1, 9)])
    r = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert r.plateau_reached is False
    # 12 cycles: 2 tail cycles (round(2.4)) give no error, so a plateau is assumed
    t, y = _from_cycle_means([0.0] * 4 + [0.01 * i for i in range(1, 9)])
    assert rise_speed(t, y, PERIOD, min_climb=0.01).plateau_reached is True


def test_a_climb_of_exactly_min_climb_rose() -> None:
    t, y = _ramp_run([0.01] * 4, top=0.01, step=0.0025)
    r = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert r.status != "did_not_rise" and r.h_max - r.h_start == 0.01
    t, y = _ramp_run([0.01] * 4, top=0.01, step=0.0025)
    assert rise_speed(t, y, PERIOD, min_climb=0.0100001).status == "did_not_rise"


def test_rose_and_sank_back_uses_the_climb_to_the_maximum() -> None:
    # from 0.02 up to 0.07, then back to 0.022: h1 - h0 = 0.002 is below min_climb, so
    # the window is 20-80 % of the climb to the maximum (0.05): from >= 0.03 (0.03,
    # cycle 7) to >= 0.06 (0.06, cycle 10); h0 + the maximum (0.09) would never be met
    t, y = _ramp_run([0.002] * 6, base=0.02, top=0.05)
    r = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert r.h_start == 0.02 and r.h_end == pytest.approx(0.022, abs=1e-15)
    assert _window_cycles(r) == (7, 10)


def test_a_window_of_exactly_three_cycles_is_long_enough() -> None:
    # a climb of 1 in big steps: 0.3 (>= 0.2) at cycle 6, 0.85 (>= 0.8) at cycle 8
    t, y = _from_cycle_means([0.0] * 6 + [0.3, 0.5, 0.85] + [1.0] * 5)
    r = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert _window_cycles(r) == (6, 8) and r.status != "window_too_short"
    assert r.speed is not None
    # two cycles: too short, but the window and the plateau are still reported
    t, y = _from_cycle_means([0.0] * 6 + [0.3, 0.85] + [1.0] * 6)
    r = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert r.status == "window_too_short" and r.speed is None and r.speed_err is None
    assert _window_cycles(r) == (6, 7) and r.plateau_reached is True
    assert r.min_climb == 0.01 and r.h_end == 1.0


def test_the_window_starts_at_a_level_met_exactly_and_may_start_at_the_skip() -> None:
    # climb 0.625: the 20 % level is 0.125 (exact in binary, as are the cycle means of
    # these dyadic heights), met exactly by the mean at cycle 7
    t, y = _from_cycle_means([0.0] * 6 + [0.0625, 0.125, 0.25, 0.375, 0.5] + [0.625] * 5)
    r = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert _window_cycles(r)[0] == 7
    # a jump from below 20 % straight past 80 % at cycle 7: the window ends at the NEXT
    # cycle past 80 % (8), so it is two cycles long, too short
    t, y = _from_cycle_means([0.0] * 6 + [0.1, 0.9, 0.95, 1.0] + [1.0] * 6)
    r = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert r.status == "window_too_short" and _window_cycles(r) == (7, 8)
    # the intruder already above 20 % at the first cycle after the skip (a spike at
    # cycle 2, the median start height stays 0): the window starts there
    t, y = _from_cycle_means(
        [0.0, 0.0, 0.03, 0.0, 0.0, 0.0] + [0.01 * i for i in range(1, 11)] + [0.1] * 4
    )
    r = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert r.h_start == 0.0 and _window_cycles(r)[0] == 2


def test_startup_end_needs_four_cycles_and_skips_to_calm() -> None:
    assert startup_end(np.array([5.0, 1.0, 1.0])) == 0
    # four cycles: the bed is calm (at its late median 1) from cycle 1
    assert startup_end(np.array([5.0, 1.0, 1.0, 1.0])) == 1
    # the search for calm starts at the highest cycle of the first half, not before
    assert startup_end(np.array([0.0, 10.0, 0.0, 0.0, 0.0, 0.0])) == 2
    com = np.zeros(12)
    com[4] = 10.0  # the throw, in the first half (6 cycles) but after its first third
    assert startup_end(com) == 5
    # calm: within 3 robust standard deviations (1.4826 MAD) of the late median
    late = [-1.0, 1.0, -1.0, 0.0, 0.0]  # median 0, MAD 1
    assert startup_end(np.array([10.0, 5.0, 0.0, 0.0, 0.0, *late])) == 2
    edge = 3 * (1.4826 * 1.0)  # exactly 3 sigma: calm
    assert startup_end(np.array([10.0, edge, 0.0, 0.0, 0.0, *late])) == 1
    # the late median is over the second half: a shift in the first half does not move it
    first = [9.0, 1.0, 1.0, 1.0, 1.0]
    assert startup_end(np.array([*first, 2.0, 2.0, 2.0, 2.0])) == 5
    # nothing calm (a NaN bed): no skip
    assert startup_end(np.full(6, np.nan)) == 0


def test_cycle_means_of_sparse_and_gappy_trajectories() -> None:
    # one sample per cycle is enough for a cycle mean; a cycle with no sample has none
    t = np.array([0.0, 1.0, 3.0, 4.0]) * PERIOD + 0.001
    y = np.array([1.0, 2.0, 4.0, 5.0])
    tm, ym = height_cycle_means(t, y, PERIOD)
    assert ym.tolist() == [1.0, 2.0, 4.0]  # cycle 2 empty, cycle 3 unfinished
    # exactly one whole cycle
    t1 = np.arange(SPC + 1) * PERIOD / SPC
    assert height_cycle_means(t1, np.ones(t1.size), PERIOD)[1].tolist() == [1.0]


def test_a_long_start_up_leaves_too_few_cycles() -> None:
    # 12 cycles, but the bed is thrown up and settles only at cycle 8: 4 cycles left,
    # fewer than 2 x 3, so the window is too short, though 12 >= 8
    means = [0.0] * 4 + [0.01 * i for i in range(1, 9)]
    com = [0.5] * 8 + [0.1] * 4
    com[0] = 1.0
    t, y, c = _from_cycle_means(means, com)
    r = rise_speed(t, y, PERIOD, min_climb=0.01, bed_com=c)
    assert r.status == "window_too_short"
    assert (r.h_start, r.h_end, r.h_max, r.plateau_reached, r.speed) == (None,) * 5
    assert r.min_climb == 0.01


def test_a_plateau_climb_of_exactly_min_climb_is_kept() -> None:
    # up to 0.02, back to a plateau at 0.01: h1 - h0 = 0.01 = min_climb is a climb (not
    # "sank back"), so the window is 20-80 % of 0.01: from >= 0.002 (0.0025, cycle 6) to
    # >= 0.008 (0.01, cycle 9); with the maximum it would be cycles 7 to 12
    t, y = _ramp_run([0.01] * 5, step=0.0025, top=0.02)
    r = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert r.h_end == 0.01 and r.h_max == 0.02
    assert _window_cycles(r) == (6, 9)


def test_a_spike_that_falls_back_runs_the_window_to_the_end() -> None:
    # one cycle at 1.0, then back: no cycle after it reaches 80 % of the climb, so the
    # window runs from the spike to the last cycle
    means = [0.0] * 10 + [1.0] + [0.0] * 9
    t, y = _from_cycle_means(means)
    r = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert _window_cycles(r) == (10, 19)


def test_planned_cycles_set_the_start_height_of_a_run_ended_early() -> None:
    # the start height is the median over 5 % of the cycles the run was planned for:
    # 3 cycles of 40 (at least 3), 10 of 200
    means = [0.0] * 2 + [0.0, 0.0, 0.0] + [0.004] * 7 + [0.01 * i for i in range(1, 9)]
    t, y = _from_cycle_means(means)
    assert rise_speed(t, y, PERIOD, min_climb=0.01).h_start == 0.0
    assert rise_speed(t, y, PERIOD, min_climb=0.01, planned_cycles=40).h_start == 0.0
    assert rise_speed(t, y, PERIOD, min_climb=0.01, planned_cycles=200).h_start == 0.004
    # fewer planned than present: the cycles present
    assert rise_speed(t, y, PERIOD, min_climb=0.01, planned_cycles=5).h_start == 0.0


def test_planned_cycles_of_a_scheduled_duration() -> None:
    assert planned_cycles(2.0, 0.1) == 20  # 2 / 0.1 = 19.999... in floats: still 20
    assert planned_cycles(1.99, 0.1) == 19
    assert planned_cycles(0.05, 0.1) == 0


def test_planned_cycles_only_when_the_run_length_rule_may_end_a_run() -> None:
    scene = Scene.preset("tiny").with_overrides({"numerics.duration": 2.0})
    assert rz.rise_planned_cycles(scene) is None  # stop_rule "off": the cycles present
    ruled = scene.with_overrides({"numerics.stop_rule": "plateau"})
    assert rz.rise_planned_cycles(ruled) == planned_cycles(2.0, scene.period) == 59
