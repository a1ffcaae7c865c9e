"""vibroseg.studies.publish, the publisher of the density, gamma and sink studies: the
parts that decide what its README says (which cells climbed or sank, what was not run,
the commit, the load) on hand-made inputs whose answers are known, and a whole
publication of a tiny sweep made here by the real engine."""

from __future__ import annotations

import json
import math
from datetime import UTC, datetime

import numpy as np
import pandas as pd
import pytest

from vibroseg.campaign import Campaign, load_campaign
from vibroseg.campaign.executor import sweep
from vibroseg.campaign.maps import map_name
from vibroseg.stats import mean_ci
from vibroseg.studies import publish as pub
from vibroseg.studies import publish_cost


def _cell(climbs: list[float]) -> dict:
    return {"climb": mean_ci(np.asarray(climbs, float))}


def test_a_cell_is_read_from_its_climb_interval_against_one_diameter() -> None:
    d = 0.01
    assert pub.reading(_cell([0.05, 0.06, 0.07]), d) == "climbed"
    assert pub.reading(_cell([0.0, 0.001, -0.001]), d) == "stayed"
    # mean above one diameter, but the 3-seed interval (t = 4.3) reaches below it
    assert pub.reading(_cell([0.0, 0.02, 0.04]), d) == "undecided"
    assert pub.reading(_cell([0.05]), d) == "climbed (one run)"
    assert pub.reading(_cell([]), d) == "no complete run"


def test_not_run_is_the_campaign_grid_minus_the_finished_runs() -> None:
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
    grid, not_run = pub.plan(spec, axis, df)
    assert len(grid) == len(spec.k) * len(spec.vary[axis]) * len(spec.seeds)
    assert len(not_run) == len(grid) - 2
    assert (float(spec.k[0]), float(first), 3) in not_run
    assert (float(spec.k[0]), float(first), 1) not in not_run


def test_the_commit_is_the_campaigns_own_line(tmp_path) -> None:
    # scripts/run_studies.sh appends "CAMPAIGN COMMIT" per sweep to WORK/COMMIT; the campaign
    # folder is WORK/CAMPAIGN
    work = tmp_path / "work"
    (work / "gamma").mkdir(parents=True)
    (work / "COMMIT").write_text("gamma aaa\ndensity bbb\nsink bbb\ndensity ccc\n")
    assert publish_cost.commit_of("gamma", work / "gamma") == "aaa"
    assert publish_cost.commit_of("density", work / "density") == "ccc"  # the last sweep's
    assert publish_cost.commit_of("tradeoff", work / "tradeoff") is None
    # an older round's file: one commit for every campaign
    (work / "COMMIT").write_text("1be295a\n")
    assert publish_cost.commit_of("sink", work / "sink") == "1be295a"


def test_a_top_start_cell_is_read_from_its_sink_against_one_diameter() -> None:
    d = 0.01

    def cell(sinks: list[float]) -> dict:
        return {"sink": mean_ci(np.asarray(sinks, float))}

    assert pub.sink_reading(cell([-0.05, -0.06, -0.055]), d) == "sank"
    assert pub.sink_reading(cell([0.01, 0.02, 0.015]), d) == "held"
    # the mean sank more than a diameter, but the 3-seed interval reaches above -d
    assert pub.sink_reading(cell([0.0, -0.02, -0.04]), d) == "undecided"
    assert pub.sink_reading(cell([-0.05]), d) == "sank (one run)"
    assert pub.sink_reading(cell([]), d) == "no complete run"


def test_load_over_a_span_reads_only_the_lines_inside_it(tmp_path) -> None:
    log = tmp_path / "load.log"
    t0 = datetime(2026, 12, 15, 0, 0, tzinfo=UTC)
    base = int(t0.timestamp())
    log.write_text(
        f"{base - 10} 9.00 1 1 1/1 1\n{base} 2.00 1 1 1/1 1\n{base + 10} 4.00 1 1 1/1 1\n"
        f"{base + 30} 9.00 1 1 1/1 1\n"
    )
    out = publish_cost.load_over(log, t0, datetime.fromtimestamp(base + 20, UTC))
    assert out == {"load_mean": 3.0, "load_max": 4.0, "load_samples": 2}
    assert publish_cost.load_over(None, t0, t0)["load_samples"] == 0


def test_the_deepest_overlap_takes_the_one_a_run_was_stopped_at() -> None:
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
    assert pub._deepest(g, {"runs/a": 0.05, "runs/b": 0.139}) == pytest.approx(0.203)
    assert math.isnan(pub._deepest(g.iloc[:1], {}))


TINY_STUDY = """
[campaign]
k = [3.0]
seeds = 2

[campaign.vary]
"particles.density_large" = [750.0, 2500.0]

[scene]
preset = "tiny"

[scene.numerics]
duration = 1.0
"""


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    """A tiny density study swept by the real engine: k = 3, two densities, two seeds."""
    root = tmp_path_factory.mktemp("study")
    toml = root / "tiny_density.toml"
    toml.write_text(TINY_STUDY)
    spec, scene = load_campaign(toml)
    work = root / "work" / "density"
    sweep(work, spec, scene, progress=False)
    (root / "work" / "COMMIT").write_text("density abc123\nsink abc123\n")
    log = root / "work" / "load.log"
    now = int(datetime.now(UTC).timestamp())
    log.write_text("".join(f"{t} 1.50 1 1 1/1 1\n" for t in range(now - 600, now + 60)))
    return toml, work, log


@pytest.mark.engine
@pytest.mark.parametrize("name", ["density", "sink"])
def test_a_tiny_study_is_published_from_its_campaign_directory(tiny_study, tmp_path, name):
    toml, work, log = tiny_study
    out = tmp_path / name
    other = {"gamma": {"cpu_time_s": 1.0, "span_wall_time_s": 2.0}}
    spent = pub.publish(
        name,
        work,
        out,
        regenerate="Regenerate: `the command`.",
        command="the command as run",
        campaign_file=toml,
        loadlog=log,
        reference=work if name == "sink" else None,
        other_costs=other,
    )
    summary = Campaign(work).summary()
    n_runs = len(summary)
    assert n_runs == 4
    assert (out / "summary.csv").read_bytes() == (work / Campaign.SUMMARY_FILE).read_bytes()
    assert (out / f"{name}.toml").read_text() == TINY_STUDY
    recorded = json.loads((out / "cost.json").read_text())
    assert recorded == spent
    assert recorded["command"] == "the command as run"
    assert recorded["runs_finished"] == n_runs
    assert recorded["cpu_time_s"] > 0 and recorded["load_samples"] > 0
    assert recorded["load_mean"] == pytest.approx(1.5)
    cells = pd.read_csv(out / "cells.csv")
    assert sorted(cells["particles.density_large"]) == [750.0, 2500.0]
    complete = summary[summary["status"] == "complete"]
    for row in cells.itertuples():
        mine = complete[complete["particles.density_large"] == row[2]]
        assert row.n_complete == len(mine)
        climb = (mine["h_end"] - mine["h_start"]).to_numpy(float)
        assert row.climb == pytest.approx(climb.mean(), rel=1e-5)
    assert ("sink" in cells.columns) == (name == "sink")
    for z in pub.MAPS:
        stem = map_name("particles.density_large", "k", z)
        assert (out / f"{stem}.png").stat().st_size > 0
        assert (out / f"{stem}.csv").read_text() == (work / f"{stem}.csv").read_text()
    readme = (out / "README.md").read_text().splitlines()
    assert readme[0].startswith("# Study: ")
    assert readme[2].startswith("Regenerate: `the command`. The campaign: ")
    assert "- code: vibroseg at commit abc123 (a frozen worktree)" in readme
    assert f"{n_runs} runs planned" in "\n".join(readme)
    assert (name == "sink") == ("### Against the floor start (the density study)" in readme)
    assert "Cost:" in (out / "headline.md").read_text()
