"""docs/results/study.py, the publisher of the density, gamma and sink studies: the parts
that decide what its README says (which cells climbed or sank, what was not run, the
commit, the load) on hand-made inputs whose answers are known."""

from __future__ import annotations

import importlib.util
import math
import sys
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from vibroseg.campaign import load_campaign
from vibroseg.stats import mean_ci

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"


@pytest.fixture(scope="module")
def study():
    sys.path.insert(0, str(RESULTS))
    try:
        spec = importlib.util.spec_from_file_location("study", RESULTS / "study.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.path.remove(str(RESULTS))


def _cell(climbs: list[float]) -> dict:
    return {"climb": mean_ci(np.asarray(climbs, float))}


def test_a_cell_is_read_from_its_climb_interval_against_one_diameter(study) -> None:
    d = 0.01
    assert study.reading(_cell([0.05, 0.06, 0.07]), d) == "climbed"
    assert study.reading(_cell([0.0, 0.001, -0.001]), d) == "stayed"
    # mean above one diameter, but the 3-seed interval (t = 4.3) reaches below it
    assert study.reading(_cell([0.0, 0.02, 0.04]), d) == "undecided"
    assert study.reading(_cell([0.05]), d) == "climbed (one run)"
    assert study.reading(_cell([]), d) == "no complete run"


def test_not_run_is_the_campaign_grid_minus_the_finished_runs(study) -> None:
    spec, _ = load_campaign("gamma")
    axis = "derived.gamma"
    first = spec.vary[axis][0]
    df = pd.DataFrame(
        [
            {"k": spec.k[0], axis: first, "seed": 1, "status": "complete"},
            {"k": spec.k[0], axis: first, "seed": 2, "status": "unstable"},  # ended: a result
            {"k": spec.k[0], axis: first, "seed": 3, "status": "interrupted"},  # cut off
        ]
    )
    grid, not_run = study.plan("gamma", axis, df)
    assert len(grid) == len(spec.k) * len(spec.vary[axis]) * len(spec.seeds)
    assert len(not_run) == len(grid) - 2
    assert (float(spec.k[0]), float(first), 3) in not_run
    assert (float(spec.k[0]), float(first), 1) not in not_run


def test_the_commit_is_the_campaigns_own_line(study, tmp_path) -> None:
    # run_studies.sh appends "CAMPAIGN COMMIT" per sweep to WORK/COMMIT; the campaign
    # folder is WORK/CAMPAIGN
    work = tmp_path / "work"
    (work / "gamma").mkdir(parents=True)
    (work / "COMMIT").write_text("gamma aaa\ndensity bbb\nsink bbb\ndensity ccc\n")
    assert study.commit_of("gamma", work / "gamma") == "aaa"
    assert study.commit_of("density", work / "density") == "ccc"  # the last sweep's
    assert study.commit_of("tradeoff", work / "tradeoff") is None
    # an older round's file: one commit for every campaign
    (work / "COMMIT").write_text("1be295a\n")
    assert study.commit_of("sink", work / "sink") == "1be295a"


def test_a_top_start_cell_is_read_from_its_sink_against_one_diameter(study) -> None:
    d = 0.01

    def cell(sinks: list[float]) -> dict:
        return {"sink": mean_ci(np.asarray(sinks, float))}

    assert study.sink_reading(cell([-0.05, -0.06, -0.055]), d) == "sank"
    assert study.sink_reading(cell([0.01, 0.02, 0.015]), d) == "held"
    # the mean sank more than a diameter, but the 3-seed interval reaches above -d
    assert study.sink_reading(cell([0.0, -0.02, -0.04]), d) == "undecided"
    assert study.sink_reading(cell([-0.05]), d) == "sank (one run)"
    assert study.sink_reading(cell([]), d) == "no complete run"


def test_load_over_a_span_reads_only_the_lines_inside_it(study, tmp_path) -> None:
    log = tmp_path / "load.log"
    t0 = datetime(2026, 12, 15, 0, 0, tzinfo=UTC)
    base = int(t0.timestamp())
    log.write_text(
        f"{base - 10} 9.00 1 1 1/1 1\n{base} 2.00 1 1 1/1 1\n{base + 10} 4.00 1 1 1/1 1\n"
        f"{base + 30} 9.00 1 1 1/1 1\n"
    )
    out = study.load_over(log, t0, datetime.fromtimestamp(base + 20, UTC))
    assert out == {"load_mean": 3.0, "load_max": 4.0, "load_samples": 2}
    assert study.load_over(None, t0, t0)["load_samples"] == 0


def test_the_deepest_overlap_takes_the_one_a_run_was_stopped_at(study) -> None:
    g = pd.DataFrame(
        {
            "dir": ["runs/a", "runs/b"],
            "reason": [
                None,
                "unstable run (overlap) at t = 2.0 s: an overlap of 0.203 diameters exceeds "
                "numerics.max_overlap = 0.15",
            ],
        }
    )
    assert study._deepest(g, {"runs/a": 0.05, "runs/b": 0.139}) == pytest.approx(0.203)
    assert math.isnan(study._deepest(g.iloc[:1], {}))
