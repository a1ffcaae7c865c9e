"""vibroseg.analysis.steady: whole cycles, the steady state and the force window, on
inline series with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from vibroseg.analysis.steady import (
    MIN_CYCLES,
    Window,
    cycle_means,
    cycle_of_samples,
    force_window,
    steady_state,
    whole_cycles,
)

P = 0.1  # period [s]


def test_a_cycle_with_a_missing_phase_is_not_used():
    spc = 4
    t = np.arange(12) * P / spc  # cycles 0, 1, 2
    t = np.delete(t, 6)  # cycle 1 loses one phase
    c = cycle_of_samples(t, P, spc)
    assert c.tolist() == [0, 0, 0, 0, -1, -1, -1, 2, 2, 2, 2]
    assert whole_cycles(c).tolist() == [0, 2]
    # samples up to half a step off their phase keep it
    assert cycle_of_samples(t + 0.4 * P / spc, P, spc).tolist() == c.tolist()


def test_cycle_means_average_each_cycle():
    c = np.array([0, 0, 1, 1, -1])
    v = np.array([1.0, 3.0, 10.0, 20.0, 99.0])
    assert cycle_means(v, c, 2).tolist() == [2.0, 15.0]


def test_steady_state_starts_after_the_transient():
    spc, n = 4, 60
    t = np.arange(n * spc) * P / spc
    cycle = cycle_of_samples(t, P, spc)
    rng = np.random.default_rng(0)
    # kinetic energy settles within 10 cycles, the centroid within 20: the later counts
    ke = 1 + 5 * (t < 10 * P) + 0.01 * rng.normal(size=t.size)
    com = 0.1 + 0.05 * (t < 20 * P) + 1e-4 * rng.normal(size=t.size)
    st = steady_state(ke, com, cycle, P)
    assert st.ke_start_cycle == 10 and st.centroid_start_cycle == 20
    assert (st.window.first, st.window.last) == (20, n - 1)
    assert st.window.t_start == pytest.approx(2.0) and st.window.t_end == pytest.approx(n * P)
    assert st.to_json()["skipped_cycles"] == 20
    # too few cycles for a steady state
    short = cycle_of_samples(t[: 3 * spc], P, spc)
    assert steady_state(ke[: 3 * spc], com[: 3 * spc], short, P).window is None


def test_force_window_rules():
    steady = Window(10, 59, 1.0, 6.0, "steady_state")
    avail = np.arange(0, 60)
    # a user window takes its whole cycles: [0.25, 1.0) s holds cycles 3..9
    w = force_window(steady, P, rise_window=(2.0, 3.0), user_window=(0.25, 1.0), available=avail)
    assert (w.first, w.last, w.source) == (3, 9, "user")
    # ... clipped to the cycles the run has, and refused below MIN_CYCLES
    w = force_window(steady, P, rise_window=None, user_window=(5.5, 9.0), available=avail)
    assert (w.first, w.last) == (55, 59)
    assert force_window(steady, P, rise_window=None, user_window=(0.0, 0.25)) is None
    assert MIN_CYCLES == 3
    # the rise window's cycles: [2.05, 2.95] s touches cycles 20..29
    w = force_window(steady, P, rise_window=(2.05, 2.95), available=avail)
    assert (w.first, w.last, w.source) == (20, 29, "rise_window")
    # within the steady state under the old rule
    w = force_window(steady, P, rise_window=(0.5, 1.5), available=avail, rule="rise-and-steady")
    assert (w.first, w.last, w.source) == (10, 14, "rise_window_and_steady_state")
    # a rise window of fewer than 3 cycles falls back to the steady state
    w = force_window(steady, P, rise_window=(2.0, 2.2), available=avail)
    assert (w.first, w.last, w.source) == (10, 59, "steady_state")
    with pytest.raises(ValueError, match="rule must be one of"):
        force_window(steady, P, rise_window=None, rule="any")
