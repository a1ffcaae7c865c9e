"""The tradeoff machinery on synthetic numbers: settings, statistics, Pareto front,
comparison and recommendation (no engine)."""

from __future__ import annotations

import numpy as np
import pytest

from vibroseg.campaign import packaged as campaigns
from vibroseg.errors import ConfigError
from vibroseg.scene.model import Scene
from vibroseg.studies.tradeoff import (
    REFERENCE,
    TradeoffSpec,
    compare,
    expand_settings,
    load_tradeoff,
    pareto_front,
    recommend,
)


def test_expand_settings_puts_the_reference_first_and_sorts_kinds() -> None:
    s = expand_settings(
        [
            {"name": "dt=2e-5", "set": {"numerics.timestep": 2e-5}},
            {"name": "late", "analysis": {"window": [1.0, 2.0]}},
            {"name": "two", "seeds": 2},
        ]
    )
    assert [x.name for x in s] == [REFERENCE, "dt=2e-5", "late", "two"]
    assert [x.kind for x in s] == ["reference", "scene", "analysis", "seeds"]
    assert s[1].overrides == {"numerics.timestep": 2e-5}
    assert s[3].n_seeds == 2


@pytest.mark.parametrize(
    "entry, match",
    [
        ({"name": "a", "set": {}, "seeds": 2}, "exactly one"),
        ({"set": {}}, "needs a name"),
        ({"name": "a", "sett": {}}, "unknown key 'sett'"),
        ({"name": "a", "seeds": 1}, "integer >= 2"),
    ],
)
def test_expand_settings_refuses_malformed_entries(entry, match) -> None:
    with pytest.raises(ConfigError, match=match):
        expand_settings([entry])


def test_duplicate_names_are_refused() -> None:
    with pytest.raises(ConfigError, match="used twice"):
        expand_settings([{"name": "a", "seeds": 2}, {"name": "a", "seeds": 3}])


def test_the_campaign_file_and_its_reduced_study_load(tmp_path) -> None:
    path = campaigns.find("tradeoff")
    full = load_tradeoff(path)
    reduced = load_tradeoff(path, reduced=True)
    assert full.settings[0].name == REFERENCE and len(full.settings) > len(reduced.settings)
    assert reduced.k == (6.0,) and len(reduced.seeds) == 3
    assert reduced.scene.numerics.duration == 3.0
    assert full.scene.numerics.timestep == 1e-6  # the reference is the paper's
    bad = tmp_path / "bad.toml"
    bad.write_text('[[setting]]\nname = "x"\nset = { "numerics.timestpe" = 1e-5 }\n')
    with pytest.raises(ConfigError, match="numerics.timestpe"):
        load_tradeoff(bad)  # refused when loaded, not hours into the study


def test_pareto_front() -> None:
    cost = np.array([1.0, 2.0, 3.0, 0.5, np.nan, 2.0])
    err = np.array([0.3, 0.1, 0.05, 0.5, 0.0, 0.2])
    assert pareto_front(cost, err).tolist() == [True, True, True, True, False, False]


def _spec() -> TradeoffSpec:
    settings = expand_settings(
        [
            {"name": "fast", "set": {"numerics.timestep": 2e-5}},
            {"name": "faster", "set": {"numerics.timestep": 4e-5}},
            {"name": "broken", "set": {"numerics.timestep": 3e-5}},
            {"name": "two", "seeds": 2},
        ]
    )
    return TradeoffSpec(
        k=(6.0,),
        seeds=(1, 2, 3, 4),
        scene=Scene(),
        settings=settings,
        tolerance=0.1,
        metrics=("U", "h_end"),
    )


def _rows() -> list[dict]:
    rng = np.random.default_rng(1)
    rows = []
    for name, cost, u, h in (
        ("reference", 40.0, 0.020, 0.18),
        ("fast", 2.0, 0.0202, 0.181),
        ("faster", 1.0, 0.0199, 0.179),
        ("broken", 1.5, 0.030, 0.25),
    ):
        for seed in (1, 2, 3, 4):
            rows.append(
                {
                    "setting": name,
                    "k": 6.0,
                    "seed": seed,
                    "status": "complete",
                    "cost_per_sim_s": cost,
                    "U": u + 1e-4 * rng.standard_normal(),
                    "h_end": h + 1e-3 * rng.standard_normal(),
                    "dpdy": None,
                    "alpha": None,
                }
            )
    return rows


def test_compare_errors_cis_and_recommendation() -> None:
    spec = _spec()
    table = compare(_rows(), spec)
    by = {(r["setting"], r["metric"]): r for r in table}
    ref = by[("reference", "U")]
    assert ref["diff"] == 0 and ref["rel_error"] == 0 and not ref["significant"]
    broken = by[("broken", "U")]
    assert broken["rel_error"] == pytest.approx(0.5, abs=0.02)
    assert broken["significant"] and not broken["within_tolerance"]
    assert by[("fast", "U")]["speedup"] == pytest.approx(20.0)
    two = by[("two", "U")]
    assert two["n"] == 2 and two["cost_per_sim_s"] == pytest.approx(80.0)  # 2 runs x 40
    assert by[("faster", "U")]["pareto"] and not by[("broken", "U")]["pareto"]
    rec = recommend(table, spec)
    assert rec["primary_metrics"] == ["U", "h_end"]  # no alpha measured
    assert rec["name"] == "faster" and rec["speedup"] == pytest.approx(40.0)


def test_recommendation_prefers_alpha_when_measured() -> None:
    spec = _spec()
    spec = TradeoffSpec(
        k=spec.k,
        seeds=spec.seeds,
        scene=spec.scene,
        settings=spec.settings,
        tolerance=0.1,
        metrics=("alpha", "U"),
    )
    rows = _rows()
    for r in rows:
        r["alpha"] = 0.9 if r["setting"] != "faster" else 1.5
    rec = recommend(compare(rows, spec), spec)
    assert rec["primary_metrics"] == ["alpha"]
    assert rec["name"] == "broken"  # alpha alone decides: 'faster' fails it


def test_a_setting_with_a_failed_run_is_never_recommended() -> None:
    spec = _spec()
    rows = _rows()
    for r in rows:
        if r["setting"] == "faster" and r["seed"] == 4:
            r.update(status="unstable", U=None, h_end=None)
    table = compare(rows, spec)
    assert {r["n_failed"] for r in table if r["setting"] == "faster"} == {1}
    assert recommend(table, spec)["name"] != "faster"  # it lost a run to instability
