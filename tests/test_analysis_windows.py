"""Slab grids, windows and per-slab estimates of vibroseg.analysis at the edges of
their rules (slabs, steady, profile, forces, balance, drag): each rule met exactly or
missed by one cycle, one slab or one ulp-sized step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vibroseg.analysis import averaged as av
from vibroseg.analysis import balance as bz
from vibroseg.analysis import drag, profile, slabs, steady, stress
from vibroseg.analysis import forces as fz
from vibroseg.analysis.slabs import SlabGrid
from vibroseg.analysis.stress import SlabSums
from vibroseg.constants import WALL_FLOOR, WALL_LID
from vibroseg.errors import AnalysisError, ConfigError
from vibroseg.stats import long_run_se


def test_slab_grid_covers_exactly_to_the_top() -> None:
    g = SlabGrid.covering(-0.002, 0.048, 0.01, 0.05)
    # (0.048 + 0.002) / 0.01 = 5 slabs exactly: no sixth for round-off
    assert (g.n, g.y0, g.h, g.width) == (5, -0.002, 0.01, 0.05)
    assert g.edges[-1] == pytest.approx(0.048, abs=1e-15)
    assert SlabGrid.covering(-0.002, 0.0481, 0.01, 0.05).n == 6
    # a top below the start still gives one slab
    assert SlabGrid.covering(0.0, -1.0, 0.01, 0.05).n == 1
    assert g.area == pytest.approx(0.05 * 0.01, rel=1e-15)
    assert g.centres[0] == pytest.approx(0.003, rel=1e-12)
    assert g.index([-0.002, 0.0079999, 0.008, 1.0, -1.0]).tolist() == [0, 0, 1, 4, 0]
    for bad in (0.0, -0.01, math.inf, math.nan):
        with pytest.raises(ConfigError, match="slab_height must be a positive number") as e:
            SlabGrid.covering(0.0, 0.05, bad, 0.05)
        assert e.value.parameter == "slab_height"


# ------------------------------------------------------------- steady state and windows
def _mser_reference(x: np.ndarray, d_min: int = 1) -> int:
    """MSER (White 1997) by its definition: the d in [d_min, max(d_min, n // 2)] (and
    below n) minimising sum((x[d:] - mean)^2) / (n - d)^2, the first on ties."""
    n = x.size
    ds = [d for d in range(d_min, max(d_min, n // 2) + 1) if d < n]
    if not ds:
        return d_min
    scores = [float(((x[d:] - x[d:].mean()) ** 2).sum()) / (n - d) ** 2 for d in ds]
    return ds[int(np.argmin(scores))]


def test_mser_truncation_is_whites_rule() -> None:
    rng = np.random.default_rng(21)
    for _ in range(60):
        n = int(rng.integers(4, 40))
        transient = rng.uniform(0, 5) * np.exp(-np.arange(n) / rng.uniform(0.5, 6))
        x = transient + rng.normal(0, rng.uniform(0.05, 1.0), n)
        assert steady.mser_truncation(x) == _mser_reference(x)
    # ties: a constant tail scores 0 from d = 1 on; the first d is taken
    assert steady.mser_truncation(np.array([5.0, 0, 0, 0, 0, 0])) == 1
    assert steady.mser_truncation(np.zeros(6)) == 1  # never below d_min
    # the search reaches n // 2: a transient of 4 of 8 cycles is cut whole
    assert steady.mser_truncation(np.array([9.0, 8, 7, 6, 0, 0, 0, 0])) == 4
    # d_min = 0 may keep everything, and d = n - 1 is a candidate
    assert steady.mser_truncation(np.array([1.0, 2.0]), d_min=0) == 1
    # a d_min at or past the end: returned as is (no empty tail is scored)
    assert steady.mser_truncation(np.array([1.0, 2.0, 3.0, 4.0]), d_min=4) == 4
    assert steady.mser_truncation(np.array([1.0, 2.0, 3.0, 4.0]), d_min=5) == 5


def _cycles(c0: int, n: int, spc: int = 2) -> np.ndarray:
    """Cycle labels of samples: ``c0`` cycles not used (-1), then n whole cycles."""
    return np.concatenate([np.full(c0 * spc, -1), np.repeat(np.arange(c0, c0 + n), spc)])


def test_steady_state_starts_after_both_transients() -> None:
    period = 0.1
    c0, n, spc = 3, 12, 2
    cycle = _cycles(c0, n, spc)
    # kinetic energy settles after 2 cycles, the centroid after 3 (per cycle means)
    ke_c = np.array([10.0, 6.0] + [1.0] * (n - 2))
    com_c = np.array([0.5, 0.4, 0.3] + [0.1] * (n - 3))
    ke = np.concatenate([np.full(c0 * spc, 99.0), np.repeat(ke_c, spc)])
    com = np.concatenate([np.full(c0 * spc, 99.0), np.repeat(com_c, spc)])
    st = steady.steady_state(ke, com, cycle, period)
    assert (st.n_whole_cycles, st.ke_start_cycle, st.centroid_start_cycle) == (n, 5, 6)
    w = st.window
    assert (w.first, w.last, w.source, w.n_cycles) == (6, 14, "steady_state", 9)
    assert (w.t_start, w.t_end) == (pytest.approx(0.6), pytest.approx(1.5))
    d = st.to_json()
    assert d["window"] == w.to_json() and d["skipped_cycles"] == 6
    assert (d["n_whole_cycles"], d["ke_start_cycle"], d["centroid_start_cycle"]) == (12, 5, 6)
    assert d["rule"] == steady.STEADY_RULE


def test_steady_state_needs_consecutive_cycles_and_enough_of_them() -> None:
    flat = np.ones(40)
    # a gap in the whole cycles: no steady state, the count still reported
    gap = np.concatenate([np.repeat([0, 1, 2], 2), np.repeat([4, 5, 6, 7], 2)])
    st = steady.steady_state(flat[: gap.size], flat[: gap.size], gap, 0.1)
    assert st.window is None and st.n_whole_cycles == 7
    assert (st.ke_start_cycle, st.centroid_start_cycle) == (None, None)
    assert st.to_json()["window"] is None and st.to_json()["skipped_cycles"] is None
    # MIN_CYCLES + 1 whole cycles is the least with a steady state
    n = steady.MIN_CYCLES + 1
    cyc = _cycles(0, n)
    st = steady.steady_state(flat[: cyc.size], flat[: cyc.size], cyc, 0.1)
    assert st.window is not None and st.n_whole_cycles == n
    cyc = _cycles(0, n - 1)
    st = steady.steady_state(flat[: cyc.size], flat[: cyc.size], cyc, 0.1)
    assert st.window is None and st.n_whole_cycles == n - 1
    assert (st.ke_start_cycle, st.centroid_start_cycle) == (None, None)
    # no whole cycle at all
    st = steady.steady_state(np.ones(3), np.ones(3), np.full(3, -1), 0.1)
    assert st.window is None and st.n_whole_cycles == 0


def test_steady_state_too_short_after_truncation_keeps_the_starts() -> None:
    # 4 cycles (d up to 2): the centroid settles only at the last two, so what is left
    # is shorter than MIN_CYCLES; the truncation points are still reported
    cyc = _cycles(2, 4, spc=1)
    ke = np.array([0.0, 0.0, 9.0, 1.0, 1.0, 1.0])
    com = np.array([0.0, 0.0, 9.0, 8.0, 1.0, 1.0])
    st = steady.steady_state(ke, com, cyc, 0.1)
    assert steady.mser_truncation(np.array([9.0, 1, 1, 1])) == 1
    assert steady.mser_truncation(np.array([9.0, 8, 1, 1])) == 2
    assert st.window is None and st.n_whole_cycles == 4
    assert (st.ke_start_cycle, st.centroid_start_cycle) == (3, 4)


def test_force_window_rules_at_three_cycles() -> None:
    period = 0.1
    st = steady.Window(2, 20, 0.2, 2.1, "steady_state")
    avail = np.arange(0, 25)
    # a rise window spanning exactly 3 whole cycles (5 to 7) is used as it is
    w = steady.force_window(st, period, rise_window=(0.5, 0.8), available=avail)
    assert (w.first, w.last, w.source) == (5, 7, "rise_window")
    # two cycles are too few: the steady state instead
    w = steady.force_window(st, period, rise_window=(0.5, 0.7), available=avail)
    assert (w.first, w.last, w.source) == (2, 20, "steady_state")
    # the rise window is clipped to the cycles the run has
    w = steady.force_window(st, period, rise_window=(2.0, 3.0), available=avail)
    assert (w.first, w.last) == (20, 24)
    # within the steady state (the older rule)
    w = steady.force_window(st, period, rise_window=(0.0, 1.0), rule="rise-and-steady")
    assert (w.first, w.last, w.source) == (2, 9, "rise_window_and_steady_state")
    assert steady.force_window(None, period, rise_window=(0.0, 1.0), rule="rise-and-steady") is None
    assert steady.force_window(None, period, rise_window=None) is None
    with pytest.raises(ValueError, match="rule must be one of"):
        steady.force_window(st, period, rise_window=None, rule="nonsense")
    # a user window: whole cycles inside it, exactly 3 is enough, fewer is None
    w = steady.force_window(st, period, rise_window=(0.5, 0.8), user_window=(0.3, 0.6))
    assert (w.first, w.last, w.source) == (3, 5, "user")
    assert (w.t_start, w.t_end) == (pytest.approx(0.3), pytest.approx(0.6))
    assert steady.force_window(st, period, rise_window=None, user_window=(0.3, 0.55)) is None
    # clipped to the available cycles, without them taken as they are
    w = steady.force_window(st, period, rise_window=None, user_window=(0.0, 5.0), available=avail)
    assert (w.first, w.last) == (0, 24)
    w = steady.force_window(st, period, rise_window=None, user_window=(0.0, 5.0))
    assert (w.first, w.last) == (0, 49)
    w = steady.force_window(
        st, period, rise_window=None, user_window=(0.0, 5.0), available=np.arange(0)
    )
    assert (w.first, w.last) == (0, 49)


def test_cycles_of_samples_by_phase_and_by_time() -> None:
    period = 0.1
    # by phase (spc = 2): a cycle is used when both its phases were sampled
    t = np.array([0.0, 0.05, 0.1, 0.2, 0.25])
    assert steady.cycle_of_samples(t, period, 2).tolist() == [0, 0, -1, 2, 2]
    assert steady.cycle_of_samples(np.array([0.0]), period, 2).tolist() == [-1]
    assert steady.cycle_of_samples(np.array([0.0]), period, 1).tolist() == [0]
    assert steady.cycle_of_samples(np.zeros(0), period, 2).size == 0
    # by time: every cycle but the incomplete last one
    t = np.array([0.0, 0.04, 0.099, 0.15, 0.2, 0.21])
    assert steady.cycle_of_samples(t, period, None).tolist() == [0, 0, 1, 1, -1, -1]
    assert steady.cycle_of_samples(np.zeros(0), period, None).size == 0


def test_cycle_means_leave_empty_cycles_nan() -> None:
    values = np.array([[1.0, 2.0], [3.0, 4.0], [10.0, 20.0], [7.0, 7.0]])
    cycle = np.array([0, 0, 2, -1])
    out = steady.cycle_means(values, cycle, 4)
    assert out.shape == (4, 2)
    assert out[0].tolist() == [2.0, 3.0] and out[2].tolist() == [10.0, 20.0]
    assert np.isnan(out[1]).all() and np.isnan(out[3]).all()
    assert steady.cycle_means(np.array([1.0, 3.0, 5.0]), np.array([0, 0, 1]), 2).tolist() == [
        2.0,
        5.0,
    ]


# --------------------------------------------------------------- cycle blocks, profile
def _sums(v_of, masses, slab_of, S, B=3):
    """SlabSums of point masses: particle i of mass masses[i] in slab slab_of[i] with
    velocity v_of(s, i) (2,) at sample s; no contacts, no areas."""
    mass = np.zeros((S, B))
    mom = np.zeros((S, B, 2))
    kin = np.zeros((S, B, 3))
    for s in range(S):
        for i, (m, b) in enumerate(zip(masses, slab_of, strict=True)):
            v = np.asarray(v_of(s, i), float)
            mass[s, b] += m
            mom[s, b] += m * v
            kin[s, b] += m * np.array([v[0] * v[0], v[1] * v[1], v[0] * v[1]])
    z = np.zeros((S, B))
    return SlabSums(
        mass=mass,
        momentum=mom,
        kinetic=kin,
        kinetic_per_sample=kin.copy(),
        collisional=np.zeros((S, B, 3)),
        area_small=z,
        area_large=z.copy(),
        mass_above=z.copy(),
    )


GRID = SlabGrid(y0=0.0, h=0.01, n=3, width=0.05)


def test_pooled_streaming_stress_is_galilean_invariant() -> None:
    # every particle moves with the same velocity, different in each sample: no
    # fluctuation about the pooled mean, so no streaming stress in any component
    # (slab 2 is empty: its mean velocity is 0, and nothing is divided by 0)
    S = 6
    drift = np.array([[0.3, -0.2], [0.1, 0.5], [-0.4, 0.2], [0.3, -0.2], [0.1, 0.5], [-0.4, 0.2]])
    sums = _sums(lambda s, i: drift[s], [1.0, 2.0, 0.5], [0, 0, 1], S)
    cycle = np.repeat([0, 1, 2], 2)
    b = profile.cycle_blocks(sums, cycle, np.array([0, 1, 2]), GRID, g=9.81)
    # the fluctuations about the pooled mean are the drift's own scatter over the window
    d = drift - drift.mean(axis=0)
    for slab, m in ((0, 3.0), (1, 0.5)):
        expect = m * np.array([d[:, 0] @ d[:, 0], d[:, 1] @ d[:, 1], d[:, 0] @ d[:, 1]])
        # per cycle block: the sum over its samples / (samples per block) / A; the mean
        # over the blocks is the window's pooled stress
        got = b.mean("tau_s")[slab]
        assert got == pytest.approx(expect / S / GRID.area, rel=1e-9)
    assert b.mean("tau_s")[2] == pytest.approx([0.0, 0.0, 0.0], abs=0)
    # a constant velocity: no streaming stress at all
    still = _sums(lambda s, i: (0.7, -0.3), [1.0, 2.0, 0.5], [0, 0, 1], S)
    b = profile.cycle_blocks(still, cycle, np.array([0, 1, 2]), GRID, g=9.81)
    assert np.allclose(b.values["tau_s"], 0.0, atol=1e-12)
    # the mean vertical velocity of a slab, and 0 in the empty one
    assert b.mean("vy_mean") == pytest.approx([-0.3, -0.3, 0.0], rel=1e-12)
    assert b.mean("rho_bulk") == pytest.approx([3.0 / GRID.area, 0.5 / GRID.area, 0.0])


def test_pooled_and_per_sample_streaming_of_opposite_pairs() -> None:
    # two equal masses with +-u in x in one slab: both means give m u^2 + m u^2 over A
    u = 0.2
    sums = _sums(lambda s, i: (u if i == 0 else -u, 0.0), [1.0, 1.0], [1, 1], 4)
    per = sums.kinetic  # the pair's mean velocity is 0: per-sample = pooled
    sums = SlabSums(
        **{**{f: getattr(sums, f) for f in sums.__dataclass_fields__}, "kinetic_per_sample": per}
    )
    cycle = np.array([0, 0, 1, 1])
    for streaming in ("pooled", "per-sample"):
        b = profile.cycle_blocks(sums, cycle, np.array([0, 1]), GRID, g=1.0, streaming=streaming)
        assert b.mean("tau_s")[1] == pytest.approx([2 * u * u / GRID.area, 0.0, 0.0])
    with pytest.raises(AnalysisError, match="streaming mean must be one of"):
        profile.cycle_blocks(sums, cycle, np.array([0, 1]), GRID, g=1.0, streaming="x")
    with pytest.raises(AnalysisError, match="no whole vibration cycle"):
        profile.cycle_blocks(sums, cycle, np.array([], dtype=np.int64), GRID, g=1.0)
    with pytest.raises(AnalysisError, match="a cycle of the averaging window has no samples"):
        profile.cycle_blocks(sums, cycle, np.array([0, 1, 2]), GRID, g=1.0)


def test_free_area_share_and_hydrostatic_column() -> None:
    S, B = 2, 3
    area_l = np.array([[0.0, 0.5, 1.0], [0.0, 0.5, 1.0]]) * GRID.area
    area_s = np.array([[0.6, 0.25, 0.0], [0.6, 0.25, 0.0]]) * GRID.area
    above = np.array([[3.0, 2.0, 1.0], [3.0, 2.0, 1.0]])
    sums = SlabSums(
        mass=np.ones((S, B)),
        momentum=np.zeros((S, B, 2)),
        kinetic=np.zeros((S, B, 3)),
        kinetic_per_sample=np.zeros((S, B, 3)),
        collisional=np.zeros((S, B, 3)),
        area_small=area_s,
        area_large=area_l,
        mass_above=above,
    )
    b = profile.cycle_blocks(sums, np.array([0, 0]), np.array([0]), GRID, g=2.0)
    assert b.mean("nu") == pytest.approx([0.6, 0.75, 1.0])
    # the small discs' share of the area the intruder leaves free; none is left in a
    # slab the intruder fills
    free = b.mean("nu_small_free")
    assert free[:2] == pytest.approx([0.6, 0.5]) and np.isnan(free[2])
    # g x (mass above) / W
    assert b.mean("hydrostatic") == pytest.approx(2.0 * above[0] / GRID.width)
    # one block: no standard error, NaN of the right shape
    assert b.sem("nu").shape == (3,) and np.isnan(b.sem("nu")).all()
    assert b.sem("tau_s").shape == (3, 3) and np.isnan(b.sem("tau_s")).all()


def test_per_cycle_sums_only_the_window_in_any_order() -> None:
    arr = np.arange(1.0, 9.0)  # samples 1 ... 8
    cycle = np.array([-1, 0, 0, 1, 1, 2, 2, -1])
    # the window's cycles 2 and 0 (in that order); cycle 1 and the unused samples left out
    sums = profile.per_cycle_means(arr, cycle, np.array([2, 0]))
    assert sums.tolist() == [6.5, 2.5]
    # samples out of time order: the same sums
    perm = np.array([5, 1, 3, 0, 6, 2, 4, 7])
    assert profile.per_cycle_means(arr[perm], cycle[perm], np.array([2, 0])).tolist() == [6.5, 2.5]
    # a window of one sample
    assert profile.per_cycle_means(np.array([4.0]), np.array([3]), np.array([3])).tolist() == [4.0]
    # a window cycle with no sample is refused, also when nothing was sampled at all
    with pytest.raises(AnalysisError, match="has no samples"):
        profile.per_cycle_means(arr, cycle, np.array([0, 5]))
    with pytest.raises(AnalysisError, match="has no samples"):
        profile.per_cycle_means(np.zeros(0), np.zeros(0, dtype=np.int64), np.array([0]))
    assert profile.per_cycle_means(arr, cycle, np.array([], dtype=np.int64)).size == 0
    # tensors keep their trailing shape
    t = np.arange(16.0).reshape(8, 2)
    assert profile.per_cycle_means(t, cycle, np.array([1])).tolist() == [[7.0, 8.0]]


# ------------------------------------------------------------ Eq. 6, 8-11 at their edges
BASE = dict(
    D=0.04,
    d=0.01,
    rho_small=2500.0,
    m_large=0.9,
    g=9.81,
    U=0.05,
    U_err=0.01,
    rise_status="rose",
    steady=True,
    dpdy=8000.0,
    dpdy_err=200.0,
    nu_max=0.7,
    nu_max_err=0.01,
    lam=-0.31,
    exponent=-1.882,
    L=1.0,
)


def _forces(**change):
    return fz.buoyancy_and_alpha(**{**BASE, **change})


def test_statuses_and_reasons_of_each_branch() -> None:
    ok = _forces()
    assert (ok["status"], ok["reason"]) == ("ok", "alpha defined")
    assert _forces(m_large=None)["status"] == "no_intruder" and _forces(m_large=None)["G"] is None
    assert _forces(steady=False)["status"] == "no_steady_window"
    dn = _forces(rise_status="did_not_rise")
    assert dn["reason"] == "the intruder did not rise: U and the drag are undefined"
    ns = _forces(rise_status="rise_not_significant", U=0.01, U_err=0.008)
    assert ns["status"] == "rise_not_significant"
    assert ns["reason"] == (
        "U = 0.01 +- 0.008 m/s is within 2 standard errors of 0 (rise rule); "
        "F_d and net_force are given, alpha is not"
    )
    assert ns["F_d"] is not None and ns["net_force"] is not None and ns["alpha"] is None
    short = _forces(rise_status="window_too_short", U=None, U_err=None)
    assert (short["status"], short["reason"]) == (
        "rise_window_too_short",
        "rise speed undefined (rise status 'window_too_short')",
    )
    # a speed with a status that is not a rise is no rise
    assert _forces(rise_status="window_too_short")["status"] == "rise_window_too_short"
    assert _forces(rise_status="rose", U=None)["status"] == "did_not_rise"
    assert _forces(rise_status="rose", U=0.0)["status"] == "did_not_rise"
    assert _forces(rise_status="rose", U=0.0)["F_d"] is None
    ng = _forces(dpdy=None, dpdy_err=None)
    assert (ng["status"], ng["reason"]) == (
        "gradient_not_significant",
        "no pressure gradient could be fitted at the intruder",
    )
    nu = _forces(nu_max=None)
    assert (nu["status"], nu["reason"]) == (
        "gradient_not_significant",
        "nu_max near the intruder is undefined",
    )
    with pytest.raises(AnalysisError, match="cylinder_length L must exceed d"):
        _forces(L=0.01)


def test_the_two_standard_error_gradient_rule_and_net_force_edges() -> None:
    # |dp/dy| exactly 2 standard errors is significant (the rule is "within" 2)
    assert _forces(dpdy=400.0, dpdy_err=200.0)["status"] != "gradient_not_significant"
    low = _forces(dpdy=399.0, dpdy_err=200.0)
    assert low["status"] == "gradient_not_significant"
    assert low["reason"] == "dp/dy = 399 +- 2e+02 Pa/m is within 2 standard errors of 0"
    # no drag (nu_max 0) and no gradient: net force exactly 0 is not positive
    zero = _forces(dpdy=0.0, dpdy_err=None, nu_max=0.0)
    assert zero["net_force"] == 0.0 and zero["status"] == "net_force_not_positive"
    assert zero["F_p_err"] is None and zero["net_force_err"] is not None
    # a small positive net force (below 1 N/m) defines alpha
    fd = abs(_forces()["F_d"])
    area = math.pi / 4 * 0.04**2
    small = _forces(dpdy=(fd + 0.5) / area)
    assert small["net_force"] == pytest.approx(0.5, rel=1e-9) and small["status"] == "ok"
    assert small["alpha"] == pytest.approx(0.9 * 9.81 / 0.5, rel=1e-9)


def test_errors_are_none_when_nothing_is_known() -> None:
    f = _forces(dpdy_err=None, U_err=None)
    assert f["F_p_err"] is None and f["F_d_err"] is None
    assert f["net_force_err"] is None and f["alpha_err"] is None and f["status"] == "ok"
    # nu_max of 0 with an error: no relative error of nu_max, no division by zero
    f = _forces(nu_max=0.0, nu_max_err=0.01)
    assert f["F_d"] == 0.0 and f["F_d_err"] == 0.0
    # F_d's error: |2 + exponent| U_err / U and nu_max's relative error, in quadrature
    f = _forces()
    rel = math.hypot(abs(2 - 1.882) * 0.01 / 0.05, 0.01 / 0.7)
    assert f["F_d_err"] == pytest.approx(abs(f["F_d"]) * rel, rel=1e-12)
    assert f["net_force_err"] == pytest.approx(math.hypot(f["F_p_err"], f["F_d_err"]), rel=1e-12)
    assert f["alpha_err"] == pytest.approx(f["alpha"] * f["net_force_err"] / f["net_force"])


def test_gravity_exponent_and_froude_range_are_used() -> None:
    f = _forces(g=9.0, exponent=-1.5, froude_range=(0.01, 100.0))
    fr = 0.05 / math.sqrt(9.0 * 0.05)
    assert f["Fr"] == pytest.approx(fr, rel=1e-12)
    assert f["C_D"] == pytest.approx(10**-0.31 * fr**-1.5, rel=1e-12)
    drag = 0.5 * f["C_D"] * 2500.0 * 0.7 * 0.05**2 * 0.05 * 0.99
    assert f["F_d"] == pytest.approx(-drag, rel=1e-12) and f["G"] == pytest.approx(-0.9 * 9.0)
    assert f["warnings"] == []
    # the ends of the Froude range are inside it
    assert _forces(froude_range=(fr_default := _forces()["Fr"], 10.0))["warnings"] == []
    assert _forces(froude_range=(0.01, fr_default))["warnings"] == []
    out = _forces(froude_range=(0.5, 10.0))["warnings"]
    assert len(out) == 1 and out[0].startswith("froude_out_of_range: Fr = ")


def test_drag_law_inputs_of_any_numeric_type() -> None:
    # integers are numbers: Eq. 10 and 11 with an integer exponent and integer inputs
    assert drag.froude_number(1, 1, 0, g=1) == 1.0
    assert drag.drag_coefficient(np.array([1, 2]), 0, -2).tolist() == [1.0, 0.25]
    assert float(drag.drag_force(2, 1, 1, 1, 1, 3, 0, g=1.0, exponent=-2)) == pytest.approx(
        0.5 * 1 * 4 * (1 + 1) * (3 - 1) * (2 / math.sqrt(2)) ** -2
    )
    # gravity must be positive, any positive value is
    assert drag.froude_number(1.0, 0.5, 0.5, g=0.5) == pytest.approx(math.sqrt(2))
    assert float(drag.drag_force(1.0, 0.5, 0.5, 1.0, 1.0, 2.0, 0.0, g=0.5)) > 0
    for bad in (0.0, -1.0):
        with pytest.raises(ConfigError, match="g must be positive"):
            drag.froude_number(1.0, 0.5, 0.5, g=bad)
        with pytest.raises(ConfigError, match="g must be positive"):
            drag.drag_force(1.0, 0.5, 0.5, 1.0, 1.0, 2.0, 0.0, g=bad)
    # U = 0: no drag and no division warning
    assert float(drag.drag_force(0.0, 0.04, 0.01, 2500.0, 0.7, 1.0, 0.18)) == 0.0


# ------------------------------------------------------------------ sharing by slabs
def test_slab_grid_refuses_bad_heights_and_counts() -> None:
    for bad in (0.0, -0.01, math.nan, math.inf):
        with pytest.raises(ConfigError, match="slab height must be a positive number of metres"):
            SlabGrid(y0=0.0, h=bad, n=3, width=0.05)
    with pytest.raises(ConfigError, match="a slab grid needs at least one slab; got 0"):
        SlabGrid(y0=0.0, h=0.01, n=0, width=0.05)
    assert SlabGrid(y0=0.0, h=0.01, n=1, width=0.05).n == 1


def test_disc_shares_are_exact_and_keep_parts_outside_the_grid() -> None:
    g = SlabGrid(y0=0.0, h=0.01, n=3, width=0.05)
    # a disc centred on an edge: half on each side; one across the bottom of the grid and
    # one across its top: the parts outside go to the end slabs
    yc = np.array([0.01, 0.001, 0.029])
    r = np.array([0.004, 0.003, 0.003])
    row, slab, area = slabs.disc_shares(yc, r, g)
    per = np.zeros((3, 3))
    np.add.at(per, (row, slab), area)
    assert per.sum(axis=1) == pytest.approx(np.pi * r**2, rel=1e-12)
    assert per[0, :2] == pytest.approx([np.pi * 0.004**2 / 2] * 2, rel=1e-12)
    assert per[1, 0] == pytest.approx(np.pi * 0.003**2, rel=1e-12)
    assert per[2, 2] == pytest.approx(np.pi * 0.003**2, rel=1e-12)
    assert (area > 0).all()  # no empty shares listed
    empty = slabs.disc_shares(np.zeros(0), np.zeros(0), g)
    assert [a.size for a in empty] == [0, 0, 0]


def test_segment_shares_by_length_with_flat_and_outside_parts() -> None:
    g = SlabGrid(y0=0.0, h=0.01, n=3, width=0.05)
    y_a = np.array([0.005, 0.015, -0.01, 0.01 - 1e-14, 0.025])
    y_b = np.array([0.025, 0.005, 0.005, 0.01 + 1e-14, 0.04])
    row, slab, w = slabs.segment_shares(y_a, y_b, g)
    per = np.zeros((5, 3))
    np.add.at(per, (row, slab), w)
    assert per.sum(axis=1) == pytest.approx(np.ones(5), rel=1e-12)
    assert per[0] == pytest.approx([0.25, 0.5, 0.25], rel=1e-12)
    assert per[1] == pytest.approx([0.5, 0.5, 0.0], rel=1e-12)
    # below the grid: that part goes to the lowest slab
    assert per[2] == pytest.approx([1.0, 0.0, 0.0], rel=1e-12)
    # a (nearly) horizontal segment straddling an edge is wholly in its lower end's slab
    assert per[3] == pytest.approx([1.0, 0.0, 0.0])
    # above the grid: to the highest slab
    assert per[4] == pytest.approx([0.0, 0.0, 1.0], rel=1e-12)
    assert (w > 0).all()
    assert [a.size for a in slabs.segment_shares(np.zeros(0), np.zeros(0), g)] == [0, 0, 0]


def test_fraction_of_slab_below_is_clipped_to_the_grid() -> None:
    g = SlabGrid(y0=0.0, h=0.01, n=3, width=0.05)
    k, frac = slabs.fraction_of_slab_below(np.array([0.0125, -0.02, 0.05, 0.03]), g)
    assert k.tolist() == [1, 0, 2, 2]
    assert frac == pytest.approx([0.25, 0.0, 1.0, 1.0], abs=1e-12)


# ----------------------------------------------------------------- momentum balance
def _contact_samples():
    """Two samples of three discs: sample 0 holds a pair (0, 1) with force f on 0 (and
    -f on 1) and a floor contact of 1; sample 1 a lid contact of 0. Disc 2 never
    touches anything."""
    return {
        "t": np.array([0.0, 0.01]),
        "x": np.array([[[0.0, 0.01], [0.0, 0.005], [0.02, 0.025]]] * 2),
        "v": np.array(
            [[[0.0, 0.2], [0.0, -0.1], [0.0, 0.0]], [[0.0, -0.3], [0.0, 0.1], [0.0, 0.0]]]
        ),
        "mass": np.array([1.0, 2.0, 0.5]),
        "c_ptr": np.array([0, 2, 3]),
        "c_i": np.array([0, 1, 0]),
        "c_j": np.array([1, WALL_FLOOR, WALL_LID]),
        "c_f": np.array([[0.0, 3.0], [0.0, 25.0], [0.0, -4.0]]),
    }


def test_vertical_force_sums_contacts_and_gravity() -> None:
    s = _contact_samples()
    F = bz.vertical_force(s, g=10.0)
    assert F.shape == (2, 3)
    # sample 0: disc 0 gets +3 from the pair; disc 1 gets -3 and the floor's 25
    assert F[0].tolist() == [3.0 - 10.0, -3.0 + 25.0 - 20.0, -5.0]
    # sample 1: disc 0 is pushed down by the lid
    assert F[1].tolist() == [-4.0 - 10.0, -20.0, -5.0]
    assert bz.floor_force(s).tolist() == [25.0, 0.0]


def test_cundall_damping_opposes_the_motion_the_force_drives() -> None:
    s = _contact_samples()
    F = bz.vertical_force(s, g=10.0)
    c = 0.5
    D = bz.cundall_damping_y(s, 10.0, c)
    # -c s F, s = +1 when F v >= 0 (at rest, v = 0: +1), else -1
    sign = np.where(F * s["v"][..., 1] >= 0, 1.0, -1.0)
    assert D.tolist() == (-c * sign * F).tolist()
    assert D[0, 2] == -c * F[0, 2]  # disc 2 at rest: s = +1
    # disc 0 in sample 1: pushed down (F < 0) while moving down (v < 0): F v > 0, s = +1
    assert D[1, 0] == -c * F[1, 0] > 0
    # disc 1 in sample 0: pushed up (F > 0) while moving down: s = -1, the damping adds
    assert D[0, 1] == c * F[0, 1] > 0
    assert bz.cundall_damping_y(s, 10.0, 1.0).tolist() == (-sign * F).tolist()
    zero = bz.cundall_damping_y(s, 10.0, 0.0)
    assert zero.shape == (2, 3) and not zero.any()


def test_balance_series_totals() -> None:
    s = _contact_samples()
    grid = SlabGrid(y0=0.0, h=0.01, n=3, width=0.05)
    bal = bz.balance_series(s, grid, 10.0, 0.5)
    D = bz.cundall_damping_y(s, 10.0, 0.5)
    assert bal.damping_total.tolist() == D.sum(axis=1).tolist()
    assert bal.floor.tolist() == [25.0, 0.0] and bal.weight == 35.0 and bal.coefficient == 0.5
    assert bal.damping_above == pytest.approx(bz.above_sums(s["x"][..., 1], D, grid))


def test_above_sums_over_samples_and_slabs() -> None:
    grid = SlabGrid(y0=0.0, h=0.01, n=3, width=0.05)
    # sample 0: a disc at 1/4 of slab 0 and one at 3/4 of slab 1; sample 1: both in slab 0
    y = np.array([[0.0025, 0.0175], [0.005, 0.001]])
    w = np.array([[1.0, 2.0], [3.0, 4.0]])
    out = bz.above_sums(y, w, grid)
    # slab k: the weights strictly above it, plus each weight in it times the fraction
    # of the slab below that disc (slab-averaged over its planes); slab 2 is empty
    assert out[0].tolist() == pytest.approx([2.0 + 0.25 * 1.0, 0.75 * 2.0, 0.0])
    assert out[1].tolist() == pytest.approx([0.5 * 3.0 + 0.1 * 4.0, 0.0, 0.0])


def test_control_variate_fit_about_the_means() -> None:
    rng = np.random.default_rng(4)
    cv = rng.normal(size=(8, 2)) + np.array([5.0, -3.0])  # not mean zero in the sample
    y = 7.0 + cv @ np.array([2.0, -0.5])
    beta, resid = bz.control_variate_fit(y, cv)
    assert beta == pytest.approx([2.0, -0.5], rel=1e-9)
    assert resid == pytest.approx(np.full(8, 7.0), rel=1e-9)
    # m + 3 cycles is enough to fit m coefficients; fewer give the plain series
    beta, resid = bz.control_variate_fit(y[:5], cv[:5])
    assert beta == pytest.approx([2.0, -0.5], rel=1e-9)
    beta, resid = bz.control_variate_fit(y[:4], cv[:4])
    assert beta.tolist() == [0.0, 0.0] and resid.tolist() == y[:4].tolist()
    assert resid is not y


# ------------------------------------------------------ gradient fits in a band of slabs
def _blocks(values: dict) -> profile.CycleBlocks:
    n = next(iter(values.values())).shape[0]
    return profile.CycleBlocks(cycles=np.arange(n), values=values)


G6 = SlabGrid(y0=0.0, h=0.01, n=6, width=0.05)


def test_gradient_fit_is_the_line_through_the_band_per_cycle() -> None:
    y = G6.centres
    # per cycle a line P = a - b_c y
    b = np.array([1000.0, 1200.0, 800.0, 1100.0])
    P = 500.0 - b[:, None] * y[None, :]
    sigma = np.zeros((4, 6, 3))
    sigma[..., 1] = 2 * P
    bl = _blocks({"P": P, "sigma": sigma, "hydrostatic": P / 2})
    # the band: centres within 0.03 +- 0.0151, the four slabs at 0.015 ... 0.045
    f = fz.gradient_fit(bl, G6, "P", 0.03, 0.0151)
    assert f["n_slabs"] == 4 and (f["y_lo"], f["y_hi"]) == (0.03 - 0.0151, 0.03 + 0.0151)
    assert f["half_width"] == 0.0151 and f["n_cycles"] == 4
    assert f["series"] == pytest.approx(b, rel=1e-9)
    assert f["value"] == pytest.approx(b.mean(), rel=1e-12)
    mean, se, tau = long_run_se(b)
    assert (f["err"], f["tau"]) == (pytest.approx(se), pytest.approx(tau))
    # sigma_yy is the yy component of sigma; other names are read as they are
    assert fz.gradient_fit(bl, G6, "sigma_yy", 0.03, 0.0151)["value"] == pytest.approx(2 * b.mean())
    assert fz.gradient_fit(bl, G6, "hydrostatic", 0.03, 0.0151)["value"] == pytest.approx(
        b.mean() / 2
    )
    # values given explicitly replace the blocks'
    f2 = fz.gradient_fit(bl, G6, "P", 0.03, 0.0151, values=3 * P)
    assert f2["value"] == pytest.approx(3 * b.mean())
    # a centre band edge exactly on a slab centre is inside it; 3 slabs are enough
    f3 = fz.gradient_fit(bl, G6, "P", 0.025, 0.01)
    assert f3["n_slabs"] == 3 and f3["value"] == pytest.approx(b.mean())
    # fewer than 3 slabs: no gradient
    f4 = fz.gradient_fit(bl, G6, "P", 0.025, 0.005)
    assert f4["n_slabs"] == 1 and f4["value"] is None and f4["series"] is None


def test_series_estimate_of_one_and_many_cycles() -> None:
    one = fz.series_estimate(np.array([4.0]))
    assert one == {"value": 4.0, "err": None, "tau": None, "n_cycles": 1}
    many = fz.series_estimate(np.array([1.0, 2.0, 4.0, 3.0, 5.0]))
    mean, se, tau = long_run_se([1.0, 2.0, 4.0, 3.0, 5.0])
    assert many == {"value": mean, "err": se, "tau": tau, "n_cycles": 5}


def test_nu_max_is_the_largest_free_share_within_d_over_2_plus_d() -> None:
    free = np.array([[0.5, 0.6, 0.7, 0.9, 0.65, 0.95], [0.5, 0.62, 0.72, 0.88, 0.67, 0.93]])
    free[1, 2] = np.nan  # a cycle where the intruder filled the slab
    bl = _blocks({"nu_small_free": free})
    # D = 0.02, d = 0.005: the band is 0.03 +- 0.015, slabs 1 to 4 (not 5, whose 0.95
    # is outside; with D/3 + d only slabs 2 and 3)
    nu = fz.nu_max_near(bl, G6, 0.03, 0.02, 0.005)
    assert nu["value"] == pytest.approx(0.89) and nu["height"] == pytest.approx(0.035)
    assert nu["n_cycles"] == 2
    # slabs 0 to 2: slab 2's mean skips its NaN cycle, and so does its error series
    nu = fz.nu_max_near(bl, G6, 0.0199, 0.02, 0.005)
    assert nu["value"] == pytest.approx(0.7) and nu["height"] == pytest.approx(0.025)
    assert nu["n_cycles"] == 1 and nu["err"] is None
    assert fz.nu_max_near(bl, G6, 1.0, 0.02, 0.005) is None  # no slab in the band
    assert (
        fz.nu_max_near(_blocks({"nu_small_free": np.full((2, 6), np.nan)}), G6, 0.03, 0.02, 0.005)
        is None
    )


# ------------------------------------------------- slab sums over several samples
def _two_samples():
    """Two samples of two discs: sample 1 is sample 0 moved up one slab, with the pair
    force doubled (the sums of each sample are its own)."""
    x = np.array([[[0.05, 0.015], [0.05, 0.035]], [[0.05, 0.025], [0.05, 0.045]]])
    return {
        "t": np.array([0.0, 0.01]),
        "x": x,
        "v": np.array([[[1.0, 2.0], [0.0, -1.0]], [[1.0, 2.0], [0.0, -1.0]]]),
        "mass": np.array([2.0, 0.5]),
        "radius": np.array([0.005, 0.005]),
        "kind": np.array([0, 1]),
        "c_ptr": np.array([0, 1, 2]),
        "c_i": np.array([1, 1]),
        "c_j": np.array([0, 0]),
        "c_f": np.array([[0.0, 3.0], [0.0, 6.0]]),
        "c_b": np.array([[0.0, 0.02], [0.0, 0.02]]),
    }


def test_slab_sums_keep_each_sample_apart() -> None:
    grid = SlabGrid(y0=0.0, h=0.01, n=6, width=0.1)
    ss = stress.slab_sums(_two_samples(), grid)
    assert ss.mass.tolist() == [[0, 2.0, 0, 0.5, 0, 0], [0, 0, 2.0, 0, 0.5, 0]]
    # the pair's f_y b_y = 0.06 (then 0.12) shared over the slabs its branch crosses, in
    # each sample by itself: 2 cm from 1.5 to 3.5 cm, then 2.5 to 4.5 cm
    assert ss.collisional[..., 1].sum(axis=1) == pytest.approx([0.06, 0.12], rel=1e-12)
    assert ss.collisional[0, :, 1] == pytest.approx([0, 0.015, 0.03, 0.015, 0, 0], abs=1e-15)
    assert ss.collisional[1, :, 1] == pytest.approx([0, 0, 0.03, 0.06, 0.03, 0], abs=1e-15)
    # mass above, slab-averaged: per sample, from its own positions
    assert ss.mass_above[1] == pytest.approx([2.5, 2.5, 1.5, 0.5, 0.25, 0.0], rel=1e-12)
    # the same through collisional_sums directly
    assert stress.collisional_sums(_two_samples(), grid) == pytest.approx(ss.collisional)


def test_cycle_block_errors_from_two_blocks() -> None:
    bl = profile.CycleBlocks(cycles=np.arange(2), values={"x": np.array([[1.0, 4.0], [3.0, 8.0]])})
    # the standard error of the mean of two blocks: |a - b| / 2
    assert bl.sem("x") == pytest.approx([1.0, 2.0], rel=1e-12)
    assert bl.mean("x").tolist() == [2.0, 6.0]


def test_cycle_labels_are_integers_and_keep_a_last_cycle_within_tolerance() -> None:
    period = 0.1
    # the last sample 0.5 % of a period before cycle 2 begins counts as cycle 2's first
    # (within the tolerance), so cycle 1 ended and is whole; cycle 2 is not
    t = np.array([0.0, 0.05, 0.1, 0.15, 0.1995])
    cyc = steady.cycle_of_samples(t, period, None)
    assert cyc.tolist() == [0, 0, 1, 1, -1]
    assert cyc.dtype.kind == "i"
    # the tolerance keeps a cycle's first sample in it when it sits just before it
    t2 = np.array([0.0, 0.05, 0.0995, 0.15, 0.2])
    assert steady.cycle_of_samples(t2, period, None).tolist() == [0, 0, 1, 1, -1]
    # n_full counts the cycles begun by t.max() (with the same tolerance)
    assert steady.cycle_of_samples(np.array([0.0, 0.05, 0.0995]), period, None).tolist() == [
        0,
        0,
        -1,
    ]


def test_disc_area_below_a_line_is_the_circular_segment() -> None:
    # the area below y = yc + u r of a disc of radius r, by numerical integration of its
    # chord length 2 sqrt(r^2 - (y - yc)^2)
    r, yc = 0.01, 0.0
    for u in (-0.8, -0.3, 0.0, 0.5, 0.9):
        edges = np.linspace(-r, u * r, 20001)
        y = 0.5 * (edges[1:] + edges[:-1])  # midpoint rule
        area = float((2 * np.sqrt(r * r - y * y)).sum() * (edges[1] - edges[0]))
        got = float(slabs.disc_area_below(np.array(u * r), np.array(yc), np.array(r)))
        # the midpoint rule on 20 000 intervals: error ~1e-6 relative (the sqrt ends)
        assert got == pytest.approx(area, rel=1e-5)
    assert float(slabs.disc_area_below(np.array(1.0), np.array(0.0), np.array(r))) == (
        pytest.approx(np.pi * r * r, rel=1e-15)
    )


def test_drag_of_integer_speeds_and_steep_exponents() -> None:
    # an integer speed with an exponent below -2: |U|^(2 + exponent) of a float, not an
    # integer power (numpy refuses negative integer powers of integers)
    f = float(drag.drag_force(2, 1.0, 1.0, 1.0, 1.0, 3.0, 0.0, g=1.0, exponent=-3.0))
    assert f == pytest.approx(0.5 * 2.0**-1 * (1.0 * 2.0) ** 1.5 * 2.0 * 2.0, rel=1e-12)
    # U = 0 with an exponent below -2: an infinite drag, without a division warning
    assert (
        float(drag.drag_force(0.0, 0.04, 0.01, 2500.0, 0.7, 1.0, 0.18, exponent=-2.5)) == math.inf
    )


def test_plateau_window_after_the_rise() -> None:
    period = 0.1
    t = (np.arange(12) + 0.5) * period
    y = np.array([0.0, 0.0, 0.1, 0.2, 0.3, 0.35, 0.4, 0.4, 0.41, 0.4, 0.4, 0.4])
    avail = np.arange(12)
    # from the first cycle after the rise window (ending at 0.45 s) at the plateau height
    w = steady.plateau_window(t, y, period, rise_end=0.45, h_end=0.4, available=avail)
    assert (w.first, w.last, w.source) == (6, 11, "plateau")
    assert (w.t_start, w.t_end) == (pytest.approx(0.6), pytest.approx(1.2))
    # the first such cycle is at the height, not merely after the rise window
    w = steady.plateau_window(t, y, period, rise_end=0.05, h_end=0.4, available=avail)
    assert w.first == 6
    # never at the plateau height, or only in the last two cycles: no plateau
    assert steady.plateau_window(t, y, period, rise_end=0.45, h_end=0.5, available=avail) is None
    assert steady.plateau_window(t, y, period, rise_end=1.0, h_end=0.4, available=avail) is None
    # exactly MIN_CYCLES cycles are enough
    w = steady.plateau_window(t, y, period, rise_end=0.9, h_end=0.4, available=avail)
    assert (w.first, w.last) == (9, 11)
    # the window starts no earlier than the first available cycle
    w = steady.plateau_window(t, y, period, rise_end=0.45, h_end=0.4, available=np.arange(7, 12))
    assert w.first == 7
    assert (
        steady.plateau_window(t, y, period, rise_end=0.45, h_end=0.4, available=np.arange(0))
        is None
    )


def test_intruder_height_over_the_window_cycles() -> None:
    y = np.array([1.0, 2.0, 3.0, 4.0, 10.0, 20.0])
    cycle = np.array([0, 0, 1, 1, 2, -1])
    mean, std = fz.intruder_height(y, cycle, np.array([0, 1]))
    assert (mean, std) == (2.5, pytest.approx(np.std([1.0, 2.0, 3.0, 4.0])))
    assert fz.intruder_height(y, cycle, np.array([2]))[0] == 10.0


# ------------------------------------------- the engine's slab average, by hand
AVG_COLS = ["count", "mass", "px", "py", "ke_xx", "ke_yy", "virial_xx", "virial_yy"]
AVG_COLS += ["wall_xx", "wall_yy", "damping_y", "mass_frac", "damping_frac"]


def _average(blocks: np.ndarray, every: int = 10, repeat: int = 4, steps=None) -> dict:
    """samples.npz's engine-average arrays from per-block, per-slab columns AVG_COLS."""
    n_b = blocks.shape[0]
    return {
        "stress_average": blocks,
        "stress_average_columns": np.array(AVG_COLS),
        "stress_average_edges": np.array([0.0, 0.01, 0.02, 0.03]),
        "stress_average_every": np.array(every),
        "stress_average_repeat": np.array(repeat),
        "stress_average_step": np.arange(1, n_b + 1) * every * repeat if steps is None else steps,
    }


def test_engine_average_streaming_is_the_scatter_of_a_common_drift() -> None:
    # three slabs; slab 0 holds 0.5 kg/m, slab 1 0.8 kg/m, slab 2 is empty; in block b
    # every disc moves with (Vx_b, Vy_b): the pooled streaming stress is M (V_b - mean V)^2
    V = np.array([[0.3, -0.2], [0.1, 0.5], [-0.4, 0.3]])
    M = np.array([0.5, 0.8, 0.0])
    a = np.zeros((3, 3, len(AVG_COLS)))
    c = {name: i for i, name in enumerate(AVG_COLS)}
    for b in range(3):
        a[b, :, c["mass"]] = M
        a[b, :, c["px"]], a[b, :, c["py"]] = M * V[b, 0], M * V[b, 1]
        a[b, :, c["ke_xx"]], a[b, :, c["ke_yy"]] = -M * V[b, 0] ** 2, -M * V[b, 1] ** 2
    a[..., c["virial_xx"]] = -2.0  # LAMMPS' sign: -f b
    a[..., c["virial_yy"]] = -3.0
    a[..., c["wall_xx"]], a[..., c["wall_yy"]] = 0.5, 1.5
    a[..., c["mass_frac"]] = 0.5 * M  # each slab's mass sits mid-slab
    a[..., c["damping_y"]] = np.array([-0.2, -0.1, 0.0])
    a[..., c["damping_frac"]] = np.array([-0.1, -0.05, 0.0])
    s = _average(a)
    W, g = 0.05, 10.0
    prof = av.window_profile(s, np.ones(3, bool), W, g)
    area = 0.01 * W
    d = V - V.mean(axis=0)
    expect_s_yy = M[None, :] * d[:, 1:2] ** 2 / area
    assert prof["tau_s_yy"] == pytest.approx(expect_s_yy, abs=1e-9)
    assert prof["tau_c_yy"] == pytest.approx(np.full((3, 3), (3.0 + 1.5) / area), rel=1e-12)
    sxx = (M[None, :] * d[:, 0:1] ** 2 + 2.0 + 0.5) / area
    assert prof["sigma_xx"] == pytest.approx(sxx, rel=1e-9)
    assert prof["sigma_yy"] == pytest.approx(expect_s_yy + 4.5 / area, rel=1e-9)
    assert prof["P"] == pytest.approx(0.5 * (prof["sigma_xx"] + prof["sigma_yy"]), rel=1e-12)
    # the weight above each slab, slab-averaged: the slabs above plus half its own
    m_above = np.array([0.8 + 0.25, 0.4, 0.0])
    assert prof["hydrostatic"] == pytest.approx(np.tile(g * m_above / W, (3, 1)), rel=1e-12)
    d_above = np.array([-0.1 - 0.1, -0.05, 0.0])
    assert prof["hydrostatic_damped"] == pytest.approx(
        np.tile((g * m_above - d_above) / W, (3, 1)), rel=1e-12
    )
    # a subset of blocks: the pooled mean is over those alone
    two = av.window_profile(s, np.array([True, True, False]), W, g)
    d2 = V[:2] - V[:2].mean(axis=0)
    assert two["tau_s_yy"] == pytest.approx(M[None, :] * d2[:, 1:2] ** 2 / area, abs=1e-9)


def test_engine_average_presence_and_block_cycles() -> None:
    one = _average(np.zeros((1, 3, len(AVG_COLS))))
    assert av.has_average(one)
    assert not av.has_average(_average(np.zeros((0, 3, len(AVG_COLS)))))
    assert not av.has_average({"x": np.zeros(3)})
    # blocks of every x repeat = 40 steps of 1e-3 s, period 0.1 s: block b ends at step
    # 40 (b + 1); its middle, 20 steps before, is at 0.02, 0.06, 0.10 (+-) ... s
    s = _average(np.zeros((5, 3, len(AVG_COLS))), every=10, repeat=4)
    assert av.block_cycles(s, 1e-3, 0.1).tolist() == [0, 0, 1, 1, 1]
    s = _average(
        np.zeros((3, 3, len(AVG_COLS))), every=10, repeat=4, steps=np.array([100, 140, 180])
    )
    # middles at steps 80, 120, 160: 0.08, 0.12, 0.16 s
    assert av.block_cycles(s, 1e-3, 0.1).tolist() == [0, 1, 1]
    g = av._grid(s, 0.05)
    assert (g.y0, g.h, g.n, g.width) == (0.0, pytest.approx(0.01), 3, 0.05)
