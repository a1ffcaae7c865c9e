"""``vibroseg extend`` and checkpoints on the real LAMMPS engine, tiny beds."""

from __future__ import annotations

import hashlib
import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _faults import kill_after_checkpoint

from vibroseg.campaign.directory import run_state
from vibroseg.engine import get_engine
from vibroseg.errors import ConfigError
from vibroseg.run import extend as extend_mod
from vibroseg.run.execute import lineage, run_id, run_scene
from vibroseg.run.extend import extend_run
from vibroseg.rundir import PENDING_FILE, RunDir, atomic_write_json
from vibroseg.scene.model import Scene
from vibroseg.scene.schedule import Schedule

pytestmark = pytest.mark.engine

VIBROSEG = [sys.executable, "-m", "vibroseg"]


def tiny(duration: float) -> Scene:
    return Scene.preset("tiny").with_overrides({"numerics.duration": duration})


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def short_and_long(tmp_path_factory):
    """A 0.2 s run extended to 0.3 s, the same 0.2 s run kept, and a straight 0.3 s run."""
    root = tmp_path_factory.mktemp("extend")
    short = run_scene(tiny(0.2), root / "short", progress=False)
    ext = run_scene(tiny(0.2), root / "ext", progress=False)
    before = {n: digest(ext.path / n) for n in ("samples.npz", "trajectory.csv")}
    extended = extend_run(ext.path, 0.3)
    straight = run_scene(tiny(0.3), root / "straight", progress=False)
    return short, extended, straight, before


def test_extension_is_one_continuous_series(short_and_long):
    short, ext, straight, before = short_and_long
    s = ext.samples
    # the sampling schedule of the longer duration, whose first samples are the short run's
    assert np.array_equal(s["step"], Schedule.for_scene(tiny(0.3)).sample_steps)
    n = short.samples["t"].size
    for key in ("t", "x", "v", "floor_y"):
        assert np.array_equal(s[key][:n], short.samples[key]), key
    assert s["c_ptr"].size == s["t"].size + 1 and s["c_ptr"][-1] == s["c_i"].size
    assert len(ext.trajectory) == s["t"].size
    assert np.all(np.diff(ext.trajectory["t"]) > 0)
    assert before["samples.npz"] != digest(ext.path / "samples.npz")


def test_extension_is_recorded_and_analysed(short_and_long):
    short, ext, _, _ = short_and_long
    m = ext.meta
    assert m["status"] == "complete" and m["scene"]["numerics"]["duration"] == 0.3
    assert m["original_duration"] == 0.2
    [e] = m["extensions"]
    assert (e["from_duration"], e["to_duration"]) == (0.2, 0.3)
    assert e["previous_run_id"] == short.meta["run_id"]
    assert e["n_steps"] == int(round(0.1 / 2e-5))
    info = get_engine("lammps").info()
    scene = tiny(0.3)
    # the id a fresh 0.3 s run has, and the lineage of both
    assert m["run_id"] == run_id(scene, info, get_engine("lammps").render(scene))
    assert m["lineage"] == short.meta["lineage"] == lineage(scene, info, "lammps")
    assert m["n_samples"] == ext.samples["t"].size == m["schedule"]["n_samples"]
    assert ext.has_forces
    window = ext.forces.to_json()["profile_window"]
    assert window["t_start"] < 0.3  # analysed over the extended series
    assert not list(ext.path.glob("*.extending*")) and not (ext.path / PENDING_FILE).exists()


def test_extension_starts_where_a_straight_run_is(short_and_long):
    """Restart file + saved forces + the wiggle's time origin: the continuation
    differs from the straight run only by round-off at first (the neighbour lists
    are rebuilt at the restart, so sums run in another order), which then grows as
    chaos does. Measured: < 1e-18 m at the first sample after the restart."""
    _, ext, straight, _ = short_and_long
    a, b = ext.samples, straight.samples
    assert np.array_equal(a["step"], b["step"])
    dx = np.abs(a["x"] - b["x"]).max(axis=(1, 2))
    after = a["t"] > 0.2 + 1e-12
    assert (dx[~after] == 0).all()
    # 1e-12 m: a billionth of a particle diameter, far below any physical effect and
    # far above round-off; a wrong floor phase or lost forces give 1e-5 m or more
    assert dx[np.flatnonzero(after)[0]] < 1e-12


def test_extend_refuses_bad_input(short_and_long, tmp_path):
    short, ext, _, _ = short_and_long
    with pytest.raises(ConfigError) as info:
        extend_run(ext.path, 0.3)
    assert info.value.parameter == "duration"
    res = subprocess.run(
        [*VIBROSEG, "extend", str(ext.path), "--duration", "0.25"], capture_output=True, text=True
    )
    assert res.returncode == 2
    [line] = res.stderr.strip().splitlines()
    assert "--duration" in line and "longer than the run's 0.3 s" in line
    res = subprocess.run(
        [*VIBROSEG, "extend", str(ext.path), "--duration", "nan"], capture_output=True, text=True
    )
    assert res.returncode == 2 and "--duration" in res.stderr
    not_run = tmp_path / "empty"
    not_run.mkdir()
    res = subprocess.run(
        [*VIBROSEG, "extend", str(not_run), "--duration", "1"], capture_output=True, text=True
    )
    assert res.returncode != 0 and len(res.stderr.strip().splitlines()) == 1


def test_killed_extension_leaves_the_run_intact(tmp_path):
    run = run_scene(tiny(0.2), tmp_path / "run", progress=False)
    files = {n: digest(run.path / n) for n in ("samples.npz", "trajectory.csv", "meta.json")}
    proc = subprocess.Popen(
        [*VIBROSEG, "extend", str(run.path), "--duration", "3"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 60
    while not list(run.path.glob("engine.from-*.log")) and time.time() < deadline:
        time.sleep(0.01)
    time.sleep(0.3)  # well inside the 2.8 s extension (about 140 000 steps)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    again = RunDir(run.path)
    assert again.is_complete and again.meta["scene"]["numerics"]["duration"] == 0.2
    assert {n: digest(run.path / n) for n in files} == files
    assert run_state(run.path) == "analyze"  # as before: complete, never analysed
    extend_run(run.path, 0.25)  # the leftovers do not stop the next extension
    assert RunDir(run.path).meta["scene"]["numerics"]["duration"] == 0.25


def test_extension_cut_off_after_its_commit_point_is_finished(tmp_path, monkeypatch):
    """Killed between writing meta.pending.json and the renames (simulated by raising
    there), the next reader of the run finishes the commit: never a mix."""
    run = run_scene(tiny(0.2), tmp_path / "run", progress=False)

    def cut_off(path, meta, renames, remove=()):
        atomic_write_json(
            Path(path) / PENDING_FILE, {"meta": meta, "renames": renames, "remove": list(remove)}
        )
        raise KeyboardInterrupt

    monkeypatch.setattr(extend_mod, "commit_files", cut_off)
    with pytest.raises(KeyboardInterrupt):
        extend_run(run.path, 0.3)
    assert RunDir.read_meta(run.path)["scene"]["numerics"]["duration"] == 0.3  # rolled forward
    rd = RunDir(run.path)
    assert rd.is_complete and rd.samples["t"].size == rd.meta["n_samples"]
    assert not (run.path / PENDING_FILE).exists()


def test_checkpointed_run_killed_resumes_from_its_checkpoint(tmp_path):
    out = tmp_path / "run"
    kill_after_checkpoint(out, {"numerics.duration": 3.0}, checkpoint_every=1.0, step=50000)
    meta = RunDir.read_meta(out)
    if meta["status"] == "complete":
        pytest.skip("the run finished before it could be killed")
    assert meta["status"] == "running" and run_state(out) == "resume"
    ck = json.loads((out / "checkpoint.json").read_text())
    scene = tiny(3.0)
    done = run_scene(scene, out, progress=False, checkpoint_every=1.0, resume=True)
    alone = run_scene(scene, tmp_path / "alone", progress=False, checkpoint_every=1.0)
    # bitwise: the resume repeats what the uninterrupted run does at a checkpoint
    for key in ("x", "v", "c_f"):
        assert np.array_equal(done.samples[key], alone.samples[key]), key
    assert done.is_complete and done.meta["resumed"][0]["step"] == ck["step"]
    assert np.array_equal(done.samples["step"], Schedule.for_scene(scene).sample_steps)
    assert done.meta["n_steps"] == Schedule.for_scene(scene).production_steps - ck["step"]
    assert not (out / "checkpoint.json").exists() and not list(out.glob("checkpoint-*"))


def test_checkpoint_every_refuses_bad_values(tmp_path):
    with pytest.raises(ConfigError) as info:
        run_scene(tiny(0.1), tmp_path / "r", progress=False, checkpoint_every=-1.0)
    assert info.value.parameter == "checkpoint_every"
    assert not (tmp_path / "r").exists()
    res = subprocess.run(
        [*VIBROSEG, "run", "--preset", "tiny", "--checkpoint-every", "-1", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 2
    [line] = res.stderr.strip().splitlines()
    assert "--checkpoint-every" in line and ">= 0" in line


def test_liggghts_refuses_checkpoints(tmp_path):
    if shutil.which("liggghts") is None:
        pytest.skip("LIGGGHTS is not installed")
    with pytest.raises(ConfigError) as info:
        run_scene(
            tiny(0.1), tmp_path / "r", engine="liggghts", progress=False, checkpoint_every=0.05
        )
    assert info.value.parameter == "checkpoint_every"


@pytest.mark.liggghts
def test_extend_refuses_the_run_of_an_engine_that_cannot_restart(tmp_path):
    if shutil.which("liggghts") is None:
        pytest.skip("LIGGGHTS is not installed")
    run = run_scene(tiny(0.05), tmp_path / "r", engine="liggghts", progress=False)
    before = digest(run.path / "meta.json")
    with pytest.raises(ConfigError) as info:
        extend_run(run.path, 0.1)
    assert info.value.parameter == "path"
    # which engine cannot, why, and which can: the capability's text, from the registry
    assert "extending it needs the lammps engine (the liggghts engine runs its whole deck" in str(
        info.value
    )
    assert digest(run.path / "meta.json") == before
