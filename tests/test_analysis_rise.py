"""The rise-speed rule on synthetic trajectories with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from vibroseg.analysis.rise import height_cycle_means, rise_speed, slope_with_error, startup_end
from vibroseg.stats import long_run_se

PERIOD = 1 / 29.85
SPC = 8


def _trajectory(
    speed: float,
    *,
    duration: float = 8.0,
    t_start: float = 1.0,
    top: float = 0.18,
    noise: float = 0.002,
    seed: int = 0,
):
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration / PERIOD * SPC) + 1) * PERIOD / SPC
    y = 0.05 + speed * np.clip(t - t_start, 0, None)
    y = np.minimum(y, top)
    rattle = 0.003 * np.sin(2 * np.pi * t / PERIOD)  # removed by whole-cycle means
    com = 0.09 + 0.1 * np.exp(-t / 0.1)  # bed thrown up at the start, then steady
    return t, y + rattle + rng.normal(0, noise, t.size), com + rng.normal(0, 0.001, t.size)


def test_recovers_a_known_speed_and_window():
    t, y, com = _trajectory(0.04)
    r = rise_speed(t, y, PERIOD, min_climb=0.01, bed_com=com)
    assert r.status == "rose" and r.plateau_reached
    # 5 %: noise of 2 mm per sample over ~2 s of window gives a slope error well below that
    assert r.speed == pytest.approx(0.04, rel=0.05)
    assert r.speed_err < 0.1 * r.speed
    # the window lies inside the climb (from 1 s to 1 + 0.13/0.04 = 4.25 s)
    assert r.window[0] > 1.0 and r.window[0] < r.window[1] < 4.25
    assert r.h_start == pytest.approx(0.05, abs=0.002) and r.h_end == pytest.approx(0.18, abs=0.002)


def test_still_rising_at_the_end_has_no_plateau():
    t, y, com = _trajectory(0.01, top=1.0)
    r = rise_speed(t, y, PERIOD, min_climb=0.01, bed_com=com)
    assert r.status == "rose" and r.plateau_reached is False
    assert r.speed == pytest.approx(0.01, rel=0.1)


def test_flat_trajectory_did_not_rise():
    t, y, com = _trajectory(0.0)
    r = rise_speed(t, y, PERIOD, min_climb=0.01, bed_com=com)
    assert r.status == "did_not_rise" and r.speed is None and not r.rose


def test_no_intruder_and_too_short():
    t, y, com = _trajectory(0.04, duration=0.15)
    assert rise_speed(t, None, PERIOD, min_climb=0.01).status == "no_intruder"
    assert rise_speed(t, y, PERIOD, min_climb=0.01).status == "window_too_short"


def test_startup_transient_is_skipped():
    t, _, com = _trajectory(0.0)
    _, cm = height_cycle_means(t, com, PERIOD)
    end = startup_end(cm)
    # exp(-t/0.1) falls below 3 robust sd (~1.5e-3 / sqrt(8) per cycle mean) after ~0.6 s
    assert 0.2 < end * PERIOD < 1.0


def test_cycle_means_keep_each_cycles_first_sample():
    # a sample half a step early (t = T - 1e-6) still belongs to its own cycle
    t = np.array([0.0, PERIOD / 2, PERIOD - 1e-6, 1.5 * PERIOD, 2 * PERIOD])
    tm, ym = height_cycle_means(t, np.array([0.0, 0.0, 1.0, 1.0, 5.0]), PERIOD)
    assert np.allclose(ym, [0.0, 1.0])


def test_a_fluctuation_is_not_a_rise():
    # flat but noisy enough that one cycle mean pokes a diameter above the start:
    # the climb test passes, the window slope is not significant
    t, y, com = _trajectory(0.0, noise=0.0)
    y = y.copy()
    spike = (t > 4.0) & (t < 4.0 + PERIOD)
    y[spike] += 0.02
    r = rise_speed(t, y, PERIOD, min_climb=0.01, bed_com=com)
    assert r.status in ("rise_not_significant", "window_too_short") and not r.rose


def test_noisy_flat_trajectory_is_not_a_significant_rise():
    # cycle means scatter by ~6 mm, so the highest pokes a diameter above the start;
    # the slope in the window is within two standard errors of zero (seed fixed)
    t, y, com = _trajectory(0.0, noise=0.017, seed=0)
    r = rise_speed(t, y, PERIOD, min_climb=0.01, bed_com=com)
    assert r.h_max - r.h_start >= 0.01
    assert r.status == "rise_not_significant" and not r.rose


def _synthetic_slopes(rng, n, white, reps=2000, speed=0.03, dt=0.0335):
    """Slopes and reported errors of ``reps`` heights y = U t + random walk (+ white noise)."""
    slopes, errors = np.empty(reps), np.empty(reps)
    t = np.arange(n) * dt
    for r in range(reps):
        y = speed * t + np.cumsum(rng.standard_normal(n) * 1e-3)
        if white:
            y = y + rng.standard_normal(n) * 1e-3
        slopes[r], errors[r] = slope_with_error(t, y)
    return slopes, errors


def test_slope_error_describes_the_scatter_of_random_walks():
    # A drift plus a random walk is how an intruder climbs (its residuals about a line are
    # not independent). Over 2000 realisations of 60 cycles the mean reported variance must
    # match the variance of the slopes: the ratio's own sampling error is ~3 % and the tau
    # estimator's small-sample bias a few % more, so [0.9, 1.25]; and |z| < 2 must hold
    # 95 % of the time, within 3 binomial standard errors (0.5 %) plus that bias: [0.93, 0.975].
    slopes, errors = _synthetic_slopes(np.random.default_rng(7), 60, white=False)
    ratio = float(np.mean(errors**2) / np.var(slopes))
    assert 0.9 <= ratio <= 1.25, ratio
    cover = float(np.mean(np.abs(slopes - 0.03) < 2 * errors))
    assert 0.93 <= cover <= 0.975, cover


def test_slope_error_is_not_too_small_with_measurement_noise():
    # White noise on top of the walk makes the increments anti-correlated; the initial
    # monotone sequence cannot credit that, so the error errs large, never small.
    slopes, errors = _synthetic_slopes(np.random.default_rng(8), 60, white=True)
    assert np.mean(errors**2) / np.var(slopes) >= 1.0


def _designed_climb(noise: float, seed: int):
    """Samples whose cycle means are set exactly, with a known 20-80 % window.

    40 flat cycles at h0 = 0.05 m, 10 cycles climbing to just below the 20 % level, a
    window of 61 cycles from exactly the 20 % level to exactly the 80 % level (a line
    plus a random-walk bridge of ``noise`` m per cycle, kept strictly between the two
    levels), then 40 cycles at h0 + 0.05 m. Every sample of a cycle holds its cycle's
    value, so the cycle means are the designed ones to round-off.
    Returns t, y, the window's first and last cycle, the drift [m/s] and the walk's
    standard error of a slope over the window [m/s] (sqrt(6/5) sigma / (T sqrt(n)))."""
    rng = np.random.default_rng(seed)
    h0, climb, n_flat, n_pre, n_win, n_top = 0.05, 0.05, 40, 10, 61, 40
    lo, hi = h0 + 0.2 * climb, h0 + 0.8 * climb
    pre = h0 + (lo - h0) * np.arange(1, n_pre + 1) / (n_pre + 1)
    j = np.arange(n_win)
    walk = np.concatenate([[0.0], np.cumsum(rng.standard_normal(n_win - 1))])
    win = lo + (hi - lo) * j / (n_win - 1) + noise * (walk - j / (n_win - 1) * walk[-1])
    win = np.clip(win, lo + 1e-5, hi - 1e-5)
    win[0], win[-1] = lo, hi
    ym = np.concatenate([np.full(n_flat, h0), pre, win, np.full(n_top, h0 + climb)])
    # SPC samples per cycle, plus the first sample of one more cycle so the last is whole
    t = np.arange(ym.size * SPC + 1) * PERIOD / SPC
    y = np.append(np.repeat(ym, SPC), ym[-1])
    first, last = n_flat + n_pre, n_flat + n_pre + n_win - 1
    drift = (hi - lo) / ((n_win - 1) * PERIOD)
    walk_se = noise * np.sqrt(6 / 5) / (PERIOD * np.sqrt(n_win - 1))
    return t, y, first, last, drift, walk_se


def _check_designed(r, t, y, first, last, drift, walk_se):
    # the window is the designed one, to within one period (the cycle means sit mid-cycle)
    mid = (SPC - 1) / (2 * SPC)
    assert r.window[0] == pytest.approx((first + mid) * PERIOD, abs=PERIOD)
    assert r.window[1] == pytest.approx((last + mid) * PERIOD, abs=PERIOD)
    assert r.h_start == pytest.approx(0.05, abs=1e-12) and r.h_end == pytest.approx(0.1, abs=1e-12)
    # the speed: the drift within 3 of its standard errors
    assert abs(r.speed - drift) < 3 * r.speed_err
    # the error itself: sqrt(6/5) times the long-run error of the mean increment per cycle,
    # over the window's cycle means (exact, round-off only) ...
    ym = y[:-1].reshape(-1, SPC).mean(axis=1)
    _, se_inc, _ = long_run_se(np.diff(ym[first : last + 1]))
    assert r.speed_err == pytest.approx(np.sqrt(6 / 5) * se_inc / PERIOD, rel=1e-9)
    # ... and near the walk's true error: tau estimated from 60 increments scatters by
    # about 30 %, so a factor 2 either way
    assert 0.5 < r.speed_err / walk_se < 2.0


def test_a_rise_of_about_one_standard_error_is_not_significant():
    # noise 2 mm per cycle over a 30 mm climb in 60 cycles: U / se = 1.07 for this seed,
    # so the climb test passes and the 2-standard-error rule is what refuses it
    t, y, first, last, drift, walk_se = _designed_climb(0.002, seed=5)
    r = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert r.status == "rise_not_significant" and not r.rose and r.plateau_reached
    assert 0.8 < r.speed / r.speed_err < 1.5
    _check_designed(r, t, y, first, last, drift, walk_se)


def test_a_rise_of_between_two_and_three_standard_errors_counts():
    # the same design with another seed: U / se = 2.41, just past the rule
    t, y, first, last, drift, walk_se = _designed_climb(0.002, seed=3)
    r = rise_speed(t, y, PERIOD, min_climb=0.01)
    assert r.status == "rose" and r.rose
    assert 2.0 < r.speed / r.speed_err < 3.0
    _check_designed(r, t, y, first, last, drift, walk_se)
