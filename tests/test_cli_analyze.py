"""``vibroseg analyze`` through click and through the real entry point (exit codes)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest
from click.testing import CliRunner

from vibroseg.analysis import load_profile
from vibroseg.cli import cli
from vibroseg.constants import FORCES_FILE, PROFILE_FIGURE, PROFILE_FILE
from vibroseg.errors import AnalysisError
from vibroseg.run.execute import run_scene
from vibroseg.scene.model import Scene


def _main(*args: str) -> subprocess.CompletedProcess:
    code = "import sys; from vibroseg.cli import main; main(sys.argv[1:])"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True)


@pytest.mark.engine
def test_analyze_tiny_run(tiny_run, tmp_path):
    run_dir = tmp_path / "tiny"
    shutil.copytree(tiny_run.path, run_dir)
    result = CliRunner().invoke(cli, ["analyze", str(run_dir)], standalone_mode=False)
    # 0.2 s is too short for a rise window: alpha undefined, reported, not a crash
    assert isinstance(result.exception, AnalysisError)
    assert "alpha undefined (rise_window_too_short)" in str(result.exception)
    assert "analysed" in result.output and "dp/dy" in result.output
    for name in (PROFILE_FILE, FORCES_FILE, PROFILE_FIGURE):
        assert (run_dir / name).is_file()
    forces = json.loads((run_dir / FORCES_FILE).read_text())
    assert forces["rise_status"] == "window_too_short"
    assert forces["status"] == "rise_window_too_short" and forces["alpha"] is None
    assert not list(run_dir.glob(".*.tmp"))  # atomic writes leave no temporary files
    profile = load_profile(run_dir)
    assert {"y", "P", "P_err", "hydrostatic", "tau_c_yy", "tau_s_xy_err"} <= set(profile.columns)


@pytest.fixture(scope="module")
def undefined_runs(tiny_run, tmp_path_factory):
    """Real runs that end in three different undefined-alpha statuses."""
    root = tmp_path_factory.mktemp("undefined")
    scene = Scene.preset("tiny")
    return {
        # 0.2 s: too short for the 20-80 % window
        "rise_window_too_short": tiny_run.path,
        # the same bed without the intruder
        "no_intruder": run_scene(
            scene.with_overrides({"particles.n_large": 0}), root / "alone", progress=False
        ).path,
        # 2 s, seed 1: the k = 3 intruder wanders up and down (rise_not_significant, its
        # own status since the analysis gives such runs F_d and the net force)
        "rise_not_significant": run_scene(
            scene.with_overrides({"numerics.duration": 2.0, "numerics.seed": 1}),
            root / "wander",
            progress=False,
        ).path,
    }


@pytest.mark.engine
@pytest.mark.parametrize("status", ["rise_window_too_short", "no_intruder", "rise_not_significant"])
def test_exit_status_3_names_the_status(undefined_runs, status, tmp_path):
    run_dir = tmp_path / "run"
    shutil.copytree(undefined_runs[status], run_dir)
    proc = _main("analyze", str(run_dir), "--no-figure")
    forces = json.loads((run_dir / FORCES_FILE).read_text())
    assert forces["status"] == status and forces["alpha"] is None
    assert proc.returncode == 3, proc.stderr
    # one line on stderr naming the status, and the results written all the same
    assert proc.stderr.strip().splitlines() == [
        f"vibroseg: alpha undefined ({status}): {forces['reason']}; wrote {run_dir}/forces.json"
    ]
    assert (run_dir / PROFILE_FILE).is_file() and not (run_dir / PROFILE_FIGURE).exists()


@pytest.fixture(scope="module")
def rising_run(tmp_path_factory):
    """The tiny bed's k = 4 intruder, seed 2, climbs within 2 s (it passes the rise rule)."""
    scene = Scene.preset("tiny").with_overrides(
        {"particles.size_ratio": 4.0, "numerics.duration": 2.0, "numerics.seed": 2}
    )
    return run_scene(scene, tmp_path_factory.mktemp("rising") / "k4", progress=False).path


@pytest.mark.engine
def test_exit_status_0_when_alpha_is_defined(rising_run, tmp_path):
    run_dir = tmp_path / "run"
    shutil.copytree(rising_run, run_dir)
    # at the paper's lambda the drag outweighs the buoyancy: status 3, and why
    proc = _main("analyze", str(run_dir), "--no-figure")
    forces = json.loads((run_dir / FORCES_FILE).read_text())
    assert forces["status"] == "net_force_not_positive" and forces["rise_status"] == "rose"
    assert proc.returncode == 3 and "alpha undefined (net_force_not_positive)" in proc.stderr
    # at lambda = -0.31 (what our runs calibrate) alpha is defined: exit 0, nothing on stderr
    proc = _main("analyze", str(run_dir), "--no-figure", "--lambda", "-0.31")
    forces = json.loads((run_dir / FORCES_FILE).read_text())
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    assert forces["status"] == "ok" and forces["lambda"] == -0.31
    assert forces["alpha"] > 0 and forces["alpha_err"] > 0
    assert f"alpha = {forces['alpha']:.4g}" in proc.stdout


def test_incomplete_run_refused(tmp_path):
    run_dir = tmp_path / "killed"
    run_dir.mkdir()
    (run_dir / "meta.json").write_text(
        json.dumps({"schema": 1, "status": "running", "reason": None})
    )
    proc = _main("analyze", str(run_dir))
    assert proc.returncode == 3
    assert len(proc.stderr.strip().splitlines()) == 1
    assert "not complete" in proc.stderr
    assert not (run_dir / FORCES_FILE).exists()


@pytest.mark.parametrize(
    "bad",
    [
        ["--slab-height", "-0.01"],
        ["--slab-height", "abc"],
        ["--streaming-mean", "median"],
        ["--cylinder-length", "0"],
        ["--gradient", "reference"],  # without --reference-run
    ],
)
def test_bad_options_exit_2(tmp_path, bad):
    run_dir = tmp_path / "any"
    run_dir.mkdir()
    (run_dir / "meta.json").write_text(json.dumps({"schema": 1, "status": "complete"}))
    proc = _main("analyze", str(run_dir), *bad)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
