"""vibroseg.run.estimate: the time a command announces before it starts, and its one source."""

from __future__ import annotations

import csv
import json
import statistics
import subprocess
import sys
from pathlib import Path

import pytest

from vibroseg.campaign import estimate as sweep_estimate
from vibroseg.campaign.spec import CampaignSpec
from vibroseg.run import estimate
from vibroseg.scene.model import Scene

ROOT = Path(__file__).resolve().parents[1]
VIBROSEG = [sys.executable, "-m", "vibroseg"]


def vibroseg(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*VIBROSEG, *args], capture_output=True, text=True, timeout=120)


def _source_speed(timestep: float, source: str) -> float:
    """The speed the file says, read as ENGINE_SPEEDS' comment states."""
    path = ROOT / source
    if source.endswith("tradeoff.csv"):
        with path.open(newline="") as fh:
            row = next(r for r in csv.DictReader(fh) if r["setting"] == "reference")
        seeds = 6  # the cost column is per run x the 6 reference seeds
        return 1.0 / (timestep * float(row["ref_cost_per_sim_s"]) / seeds)
    data = json.loads(path.read_text())
    assert data["scene"]["timestep"] == timestep
    assert data["scene"]["n_particles"] == estimate.ENGINE_SPEEDS_PARTICLES
    return statistics.median(
        r["steps_per_s_wall"] for r in data["rows"] if r["variant"] == "in_process"
    )


@pytest.mark.parametrize(("timestep", "speed", "source"), estimate.ENGINE_SPEEDS)
def test_engine_speeds_are_the_measurements(timestep, speed, source):
    """Each constant is its measurement rounded to three figures: 1 % allows the
    rounding (at most 0.2 % here) and nothing more."""
    assert speed == pytest.approx(_source_speed(timestep, source), rel=0.01)


def test_paper_run_is_announced_and_tiny_is_not():
    paper = Scene.preset("paper")
    # 0.5 s settle + 10 s at 1e-6 s = 10.5 M steps at 28 900 steps/s: 363 s
    assert estimate.run_steps(paper) == 10_500_000
    assert estimate.run_seconds(paper) == pytest.approx(10_500_000 / 28_900)
    line = estimate.announcement(estimate.run_seconds(paper), "this run", 1e-6)
    assert line is not None and "about 6 min" in line and "tradeoff.csv" in line
    tiny = Scene.preset("tiny")
    assert estimate.announcement(estimate.run_seconds(tiny), "this run", 2e-5) is None


def test_nearest_measured_step():
    assert estimate.measured_speed(1e-6)[0] == 28_900
    assert estimate.measured_speed(1.2e-5)[0] == 22_500
    assert estimate.measured_speed(1e-4)[0] == 23_100


def test_cost_scales_with_particles_and_workers():
    paper = Scene.preset("paper")
    big = paper.with_overrides({"particles.n_small": 3000, "geometry.width": 2.0})
    assert estimate.run_seconds(big) / estimate.run_seconds(paper) == pytest.approx(3001 / 301)
    spec = CampaignSpec(k=(4.0, 6.0), seeds=(1, 2, 3), workers=2)
    assert len(sweep_estimate.sweep_scenes(spec, paper)) == 6
    assert sweep_estimate.sweep_seconds(spec, paper) == pytest.approx(3 * estimate.run_seconds(paper))


def test_format_duration():
    assert [estimate.format_duration(s) for s in (45, 420, 9000)] == ["45 s", "7 min", "2.5 h"]


@pytest.mark.engine
def test_run_announces_before_it_starts(tmp_path):
    """The line comes before any work: here the run is then refused (the directory
    exists), so nothing ran, yet the estimate was printed first."""
    out = tmp_path / "run"
    out.mkdir()
    (out / "meta.json").write_text("{}")
    proc = vibroseg("run", "--preset", "paper", "--k", "6", "--out", str(out))
    assert proc.returncode == 2, proc.stderr
    first = proc.stderr.splitlines()[0]
    assert first.startswith("vibroseg: this run (10,500,000 steps) will take about 6 min")


@pytest.mark.engine
def test_sweep_announces_and_a_short_one_does_not(tmp_path):
    out = tmp_path / "camp"
    short = vibroseg(
        "sweep", "--preset", "tiny", "--k", "3", "--seeds", "1", "--workers", "1",
        "--set", "numerics.duration=0.02", "--out", str(out), "--no-progress",
    )  # fmt: skip
    assert short.returncode in (0, 3), short.stderr
    assert "will take about" not in short.stderr
    # the paper's scene in the same directory is refused (another scene) after the notice
    long = vibroseg(
        "sweep", "--preset", "paper", "--k", "4,6", "--seeds", "2", "--workers", "2",
        "--out", str(out), "--no-progress",
    )  # fmt: skip
    assert long.returncode == 2, long.stderr
    assert long.stderr.splitlines()[0].startswith(
        "vibroseg: this sweep (4 of 4 runs to do, on 2 workers) will take about 12 min"
    )


def test_a_directory_without_a_campaign_has_every_run_to_do(tmp_path):
    paper = Scene.preset("paper")
    spec = CampaignSpec(k=(4.0, 6.0), seeds=(1, 2, 3), workers=2)
    plan = sweep_estimate.sweep_plan(tmp_path / "none", spec, paper)
    assert (plan.n_runs, plan.n_todo, plan.tasks) == (6, 6, None)
    assert plan.seconds == pytest.approx(sweep_estimate.sweep_seconds(spec, paper))
    assert plan.steps == 6 * estimate.run_steps(paper)
    assert plan.what() == "this sweep (6 of 6 runs to do, on 2 workers)"


def test_a_fresh_sweep_prices_each_axis_value_at_its_own_steps(tmp_path):
    """An axis over the time step: the run at 4e-4 s has 20x fewer steps than the one at
    2e-5 s, and the estimate adds the two, not twice the base scene."""
    scene = Scene.preset("tiny").with_overrides({"numerics.check_timestep": False})
    spec = CampaignSpec(k=(3.0,), vary={"numerics.timestep": (2e-5, 4e-4)}, workers=1)
    plan = sweep_estimate.sweep_plan(tmp_path / "none", spec, scene)
    at = [scene.with_overrides({"particles.size_ratio": 3.0, "numerics.timestep": dt})
          for dt in (2e-5, 4e-4)]  # fmt: skip
    assert (plan.n_runs, plan.n_todo) == (2, 2)
    assert plan.steps == sum(estimate.run_steps(s) for s in at)
    assert plan.seconds == pytest.approx(sum(estimate.run_seconds(s) for s in at))
    assert plan.steps < 2 * estimate.run_steps(at[0])


TINY_1S = ("--preset", "tiny", "--set", "numerics.duration=1", "--seeds", "1", "--workers", "1")


@pytest.mark.engine
def test_a_resumed_sweep_counts_only_the_runs_still_to_do(tmp_path):
    """A real tiny campaign holds k = 3; asked for k = 3 and 3.5, the estimate prices
    only k = 3.5 (and the sweep then runs exactly that one); asked for 1.5 s instead of
    1 s, both runs are extended and priced at their added 0.5 s."""
    out = tmp_path / "camp"
    first = vibroseg("sweep", *TINY_1S, "--k", "3", "--out", str(out), "--no-progress")
    assert first.returncode == 0, first.stderr
    scene = Scene.preset("tiny").with_overrides({"numerics.duration": 1.0})
    spec = CampaignSpec(k=(3.0, 3.5), seeds=(1,), workers=1)
    plan = sweep_estimate.sweep_plan(out, spec, scene)
    assert (plan.n_runs, plan.n_todo) == (2, 1)
    missing = scene.with_overrides({"particles.size_ratio": 3.5})
    assert plan.steps == estimate.run_steps(missing)
    assert plan.seconds == pytest.approx(estimate.run_seconds(missing))
    # the plan's ids are the sweep's: the run it finds done is the one the directory holds
    done = [t for t in plan.tasks if plan.states[t.run_id] == "done"]
    summary = (out / "summary.csv").read_text()
    assert [t.k for t in done] == [3.0] and done[0].run_id in summary
    # the line the command prints (at -vv when it is short) and what the sweep then did
    second = vibroseg("-vv", "sweep", *TINY_1S, "--k", "3,3.5", "--out", str(out), "--no-progress")
    assert second.returncode == 0, second.stderr
    assert "this sweep (1 of 2 runs to do, on 1 worker) will take about" in second.stdout
    assert "2 runs (2 complete); 1 executed, 1 already done" in second.stdout
    # a longer duration: both runs extended by 0.5 s of vibration, no settling again
    longer = scene.with_overrides({"numerics.duration": 1.5})
    plan = sweep_estimate.sweep_plan(out, spec, longer)
    assert (plan.n_runs, plan.n_todo) == (2, 2)
    assert set(plan.states.values()) == {"extend"}
    added = round(0.5 / scene.numerics.timestep)
    assert plan.steps == 2 * added
