"""The tradeoff study at the level of alpha: the ratio-of-means alpha at a fixed lambda,
the Fieller interval of a ratio of independent means (coverage tested as a statistic),
run-length settings by truncation (against a real shorter run on the engine), and the
recommendation by the reference's interval (docs/tradeoff.md, "At the level of alpha")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vibroseg.campaign import packaged as campaigns
from vibroseg.errors import ConfigError
from vibroseg.records import Forces
from vibroseg.run.execute import run_scene
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene
from vibroseg.stats import diff_ci, ratio_of_independent_means_ci
from vibroseg.studies.tradeoff import (
    REFERENCE,
    TradeoffSpec,
    compare,
    expand_settings,
    load_tradeoff,
    recommend,
)
from vibroseg.studies.tradeoff_stats import alpha_comparison, run_forces

from _forces import forces_json

W = 20.8  # m g of the k = 6 intruder [N/m]


def test_ratio_of_independent_means_covers_the_truth() -> None:
    """95 % Fieller intervals of mean(x)/mean(y), 6 + 6 normal values with different
    spreads, cover the true ratio in 93-97 % of 4000 draws (the binomial sd of the
    coverage is 0.34 %, so +-2 % is ~6 sd: a real miss, not chance)."""
    rng = np.random.default_rng(7)
    mx, my, hits, n = 10.0, 14.0, 0, 4000
    for _ in range(n):
        x = rng.normal(mx, 3.0, 6)
        y = rng.normal(my, 1.5, 6)
        _, (lo, hi) = ratio_of_independent_means_ci(x, y)
        hits += lo <= mx / my <= hi
    assert 0.93 <= hits / n <= 0.97


def test_fieller_and_welch_agree_on_significance_but_at_the_margin() -> None:
    """Fieller's set excludes R = 1 iff |mean x - mean y| > t sqrt(v_x + v_y), Welch's
    test, but with t at the dof of R-hat instead of R = 1: over 500 draws whose true
    difference sweeps across the detection limit, at most 1 % may disagree (observed:
    2 of 500), and every disagreement is a case within 10 % of the margin."""
    rng = np.random.default_rng(3)
    disagree = 0
    for _ in range(500):
        x, y = rng.normal(10.0, 2.0, 6), rng.normal(rng.uniform(8, 12), 2.0, 6)
        _, (lo, hi) = ratio_of_independent_means_ci(x, y)
        d, dci = diff_ci(x, y)
        if (not lo <= 1.0 <= hi) != (abs(d) > dci):
            disagree += 1
            assert abs(abs(d) / dci - 1) < 0.1
    assert disagree <= 5


def test_fieller_is_unbounded_when_the_denominator_is_not_away_from_zero() -> None:
    _, (lo, hi) = ratio_of_independent_means_ci([1.0, 2.0, 3.0], [-1.0, 0.5, 1.0])
    assert (lo, hi) == (-math.inf, math.inf)
    assert math.isnan(ratio_of_independent_means_ci([1.0], [2.0, 3.0])[1][0])


def _record(**values) -> Forces:
    return Forces.from_json(forces_json(**values))


def test_run_forces_rescales_the_drag_to_the_study_lambda() -> None:
    forces = _record(G=-W, F_p=40.0, F_d=-30.0, **{"lambda": 0.18})
    r = run_forces(forces, -0.346)
    assert r["W"] == W and r["F_d0"] == pytest.approx(30.0 * 10**-0.18)
    assert r["net"] == pytest.approx(40.0 - 30.0 * 10 ** (-0.346 - 0.18))
    assert r["alpha_run"] == pytest.approx(W / r["net"])
    low = _record(G=-W, F_p=1.0, F_d=-30.0, **{"lambda": 0.18})
    assert run_forces(low, 0.0)["alpha_run"] is None
    assert run_forces(_record(G=-W, F_d=None), -0.346)["net"] is None  # no drag, no net
    assert run_forces(None, -0.346)["W"] is None  # not analysed


def _rows(setting: str, net: np.ndarray) -> list[dict]:
    return [{"setting": setting, "W": W, "net": float(v)} for v in net]


def test_alpha_is_a_ratio_of_means_and_its_shift_is_resolved() -> None:
    rng = np.random.default_rng(11)
    ref_net = 30.0 + rng.normal(0, 1.0, 6)
    low_net = 24.0 + rng.normal(0, 1.0, 6)  # alpha 25 % higher
    c = alpha_comparison(_rows("x", low_net), _rows(REFERENCE, ref_net), 0.95, 0.1)
    assert c["mean"] == pytest.approx(W / low_net.mean())  # not the mean of W / net
    assert c["ref_mean"] == pytest.approx(W / ref_net.mean())
    assert c["rel_error"] == pytest.approx(ref_net.mean() / low_net.mean() - 1)
    assert c["rel_lo"] < c["rel_error"] < c["rel_hi"]
    assert c["significant"] and not c["within_ref_ci"]
    same = alpha_comparison(_rows("y", ref_net[::-1]), _rows(REFERENCE, ref_net), 0.95, 0.1)
    assert same["rel_error"] == pytest.approx(0.0, abs=1e-12) and not same["significant"]
    assert same["within_ref_ci"]
    # seeds per setting to resolve 10 %: 2 (1.96 sd / (0.1 mean))^2 of the net force
    sd = ref_net.std(ddof=1)
    assert c["seeds_needed"] == math.ceil(2 * (1.96 * sd / (0.1 * ref_net.mean())) ** 2)


def _spec() -> TradeoffSpec:
    settings = expand_settings(
        [
            {"name": "fast", "set": {"numerics.timestep": 1e-5}},
            {"name": "faster", "set": {"numerics.timestep": 2e-5}},
            {"name": "fast+6s", "analysis": {"t_max": 6.0}, "base": "fast"},
        ]
    )
    return TradeoffSpec(
        k=(6.0,), seeds=tuple(range(1, 7)), scene=Scene(), settings=settings,
        tolerance=0.1, metrics=("alpha", "dpdy"), lam=-0.346,
    )  # fmt: skip


def test_recommendation_at_a_fixed_lambda_uses_the_reference_interval() -> None:
    """The cheapest setting within the reference's interval and not significantly
    different wins: here the truncated runs, whose overrides carry the duration."""
    rng = np.random.default_rng(5)
    rows = []
    for name, cpu, net in (
        ("reference", 315.0, 30.0), ("fast", 31.5, 30.3), ("faster", 16.0, 22.0),
        ("fast+6s", 19.5, 29.8),
    ):  # fmt: skip
        for seed, noise in enumerate(rng.normal(0, 1.0, 6), start=1):
            rows.append({
                "setting": name, "k": 6.0, "seed": seed, "status": "complete",
                "cost_per_sim_s": cpu / 10.5, "cost_s": cpu, "W": W, "net": net + noise,
                "dpdy": 16000 + 300 * noise, "alpha": None,
            })  # fmt: skip
    spec = _spec()
    table = compare(rows, spec)
    by = {(r["setting"], r["metric"]): r for r in table}
    assert by[("faster", "alpha")]["significant"]
    assert by[("fast", "alpha")]["speedup"] == pytest.approx(10.0)
    assert by[("fast+6s", "alpha")]["cost_s"] == pytest.approx(6 * 19.5)
    rec = recommend(table, spec)
    assert rec["rule"] == "within_ref_ci" and rec["name"] == "fast+6s"
    assert rec["overrides"] == {"numerics.timestep": 1e-5, "numerics.duration": 6.0}


def test_the_alpha_study_file_loads_and_bad_run_lengths_are_refused(tmp_path) -> None:
    spec = load_tradeoff(campaigns.find("tradeoff_alpha"))
    assert spec.lam == -0.346 and spec.scene.numerics.timestep == 1e-6
    assert spec.scene.numerics.samples_per_cycle == 16 and len(spec.seeds) == 6
    trunc = [s for s in spec.settings if "t_max" in s.analysis]
    assert {s.base for s in trunc} == {"dt=1e-5"}
    head = (
        '[tradeoff]\nlambda = 0.0\n[[setting]]\nname = "a"\nset = { "numerics.timestep" = 1e-5 }\n'
    )
    for extra, match in (
        ('[[setting]]\nname = "b"\nanalysis = { t_max = 20.0 }\nbase = "a"\n', "t_max"),
        ('[[setting]]\nname = "b"\nanalysis = { t_max = 2.0 }\nbase = "nope"\n', "base 'nope'"),
        ('[[setting]]\nname = "b"\nseeds = 2\nbase = "a"\n', "analysis settings only"),
    ):
        bad = tmp_path / "bad.toml"
        bad.write_text(head + extra)
        with pytest.raises(ConfigError, match=match):
            load_tradeoff(bad)


@pytest.mark.engine
def test_a_truncated_run_is_the_shorter_run(tmp_path) -> None:
    """The engine is deterministic and the sampling grid does not depend on the
    duration, so a 0.2 s tiny run cut at 0.1 s has exactly the samples of a 0.1 s run:
    run-length settings need no new runs."""
    scene = Scene.preset("tiny")
    run_scene(scene, tmp_path / "long", progress=False)
    run_scene(scene.with_overrides({"numerics.duration": 0.1}), tmp_path / "short", progress=False)
    cut = RunDir(tmp_path / "long").write_truncated(tmp_path / "cut", 0.1)
    short = RunDir(tmp_path / "short")
    assert cut.is_complete and cut.scene.numerics.duration == 0.1
    assert cut.samples.keys() == short.samples.keys()
    for key, value in short.samples.items():
        assert np.array_equal(cut.samples[key], value), key
    assert (tmp_path / "cut" / RunDir.TRAJECTORY_FILE).read_text() == (
        tmp_path / "short" / RunDir.TRAJECTORY_FILE
    ).read_text()
    assert "rise" not in cut.meta and cut.meta["truncated_from"]["duration"] == 0.2
    with pytest.raises(ConfigError, match="t_max must be in"):
        short.write_truncated(tmp_path / "bad", 0.5)
