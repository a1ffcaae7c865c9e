"""A sweep re-run that lengthens the duration extends runs of the same lineage; a
sweep that finds a run cut off after a checkpoint resumes it; ``vibroseg status``
tells what a campaign is doing. Real LAMMPS on tiny beds, real worker processes."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from vibroseg.campaign import CampaignSpec
from vibroseg.campaign.directory import Campaign
from vibroseg.campaign.executor import sweep
from vibroseg.campaign.spec import plan_runs
from vibroseg.campaign.status import campaign_status, pid_alive
from vibroseg.engine import get_engine
from vibroseg.errors import ConfigError
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene

pytestmark = pytest.mark.engine

VIBROSEG = [sys.executable, "-m", "vibroseg"]


def tiny(duration: float) -> Scene:
    return Scene.preset("tiny").with_overrides({"numerics.duration": duration})


@pytest.fixture(scope="module")
def lengthened(tmp_path_factory):
    """Two seeds swept for 0.2 s, then the same campaign asked for 0.3 s."""
    root = tmp_path_factory.mktemp("camp")
    spec = CampaignSpec(k=(3.0,), seeds=(1, 2), workers=2)
    first = sweep(root, spec, tiny(0.2), progress=False)
    before = {e["seed"]: dict(e) for e in Campaign(root).index.values()}
    metas = {s: RunDir.read_meta(root / e["dir"]) for s, e in before.items()}
    second = sweep(root, spec, tiny(0.3), progress=False)
    return root, first, second, before, metas


def test_longer_duration_extends_instead_of_rerunning(lengthened):
    root, first, second, before, metas = lengthened
    assert first.counts == {"complete": 2} and second.counts == {"complete": 2}
    camp = Campaign(root)
    for entry in camp.index.values():
        rd = camp.run(entry, require_complete=True)
        old = metas[entry["seed"]]
        assert entry["run_id"] != before[entry["seed"]]["run_id"]  # the 0.3 s run's id
        assert rd.meta["run_id"] == entry["run_id"] and rd.meta["lineage"] == old["lineage"]
        [ext] = rd.meta["extensions"]
        assert ext["previous_run_id"] == old["run_id"]
        # only the extra 0.1 s was integrated: 5000 steps, not the 0.3 s run's 30 000
        assert ext["n_steps"] == 5000
        assert rd.meta["n_steps"] == old["n_steps"] + 5000
        assert rd.has_forces
        assert not (root / before[entry["seed"]]["dir"]).exists()  # renamed, not copied
    assert Campaign(root).scene.numerics.duration == 0.3
    rows = camp.summary()
    assert list(rows["status"]) == ["complete", "complete"]


def test_status_of_a_finished_campaign(lengthened):
    root = lengthened[0]
    st = campaign_status(root)
    assert st["counts"]["complete"] == 2 and st["n_runs"] == 2
    assert st["running"] == [] and st["seconds_left"] == 0.0
    res = subprocess.run([*VIBROSEG, "status", str(root), "--json"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)  # stdout is the JSON document alone
    assert data["counts"]["complete"] == 2
    assert "2 complete" in res.stderr  # the human text went to stderr


def test_status_sees_a_running_run_and_its_death(tmp_path):
    """A run started into a campaign's run directory as a worker would: status
    reports it running with its pid alive and a time left; killed, not alive."""
    spec = CampaignSpec(k=(3.0,), seeds=(1,), workers=1)
    sweep(tmp_path, spec, tiny(0.05), progress=False)
    camp = Campaign(tmp_path)
    [entry] = camp.index.values()
    out = camp.run_path(entry["dir"])
    code = (
        "from vibroseg.run.execute import run_scene; from vibroseg.scene.model import Scene; "
        "run_scene(Scene.preset('tiny').with_overrides({'numerics.duration': 30.0}), "
        f"{str(out)!r}, progress=False, overwrite=True)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code])
    try:
        deadline = time.time() + 60
        while not RunDir.read_progress(out) and time.time() < deadline:
            time.sleep(0.1)
        st = campaign_status(tmp_path)
        [r] = st["running"]
        assert r["pid"] == proc.pid and r["alive"] is True
        assert r["seconds_left"] is not None and r["seconds_left"] > 0
        assert st["counts"]["running"] == 1
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    st = campaign_status(tmp_path)
    [r] = st["running"]  # meta.json still says running: SIGKILL left no word
    assert r["alive"] is False and "process is gone" in r["reason"]


def test_pid_alive_only_on_this_host():
    assert pid_alive("another-host.example", os.getpid()) is None
    assert pid_alive(socket.gethostname(), os.getpid()) is True


def test_sweep_checkpoint_every_refuses_bad_values(tmp_path):
    with pytest.raises(ConfigError) as info:
        CampaignSpec(k=(3.0,), checkpoint_every=-2.0)
    assert info.value.parameter == "checkpoint_every"
    res = subprocess.run(
        [
            *VIBROSEG,
            "sweep",
            "--preset",
            "tiny",
            "--k",
            "3",
            "--checkpoint-every",
            "-1",
            "--out",
            str(tmp_path / "c"),
        ],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 2 and "--checkpoint-every" in res.stderr
    assert not (tmp_path / "c").exists()


def test_sweep_resumes_a_run_cut_off_after_a_checkpoint(tmp_path):
    spec = CampaignSpec(k=(3.0,), seeds=(1,), workers=1, checkpoint_every=1.0)
    scene = tiny(3.0)
    [task] = plan_runs(scene, (3.0,), (1,), get_engine("lammps").info())
    out = tmp_path / "runs" / task.dirname
    code = (
        "from vibroseg.run.execute import run_scene; from vibroseg.scene.model import Scene; "
        "run_scene(Scene.preset('tiny').with_overrides({'numerics.duration': 3.0}), "
        f"{str(out)!r}, progress=False, checkpoint_every=1.0)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code])
    deadline = time.time() + 120
    while time.time() < deadline:
        ck = RunDir.read_checkpoint(out)
        if ck and ck["step"] >= 50000:
            break
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    if RunDir.read_meta(out)["status"] == "complete":
        pytest.skip("the run finished before it could be killed")
    result = sweep(tmp_path, spec, scene, progress=False)
    assert result.counts == {"complete": 1}
    rd = RunDir(out)
    [resumed] = rd.meta["resumed"]
    assert resumed["step"] >= 50000 and rd.meta["checkpoint_every"] == 1.0
    assert rd.has_forces


def test_a_run_without_its_restart_point_is_rerun_not_extended(tmp_path):
    spec = CampaignSpec(k=(3.0,), seeds=(1,), workers=1)
    sweep(tmp_path, spec, tiny(0.05), progress=False)
    [entry] = Campaign(tmp_path).index.values()
    for name in ("final.restart", "final.state.npz"):
        (tmp_path / entry["dir"] / name).unlink()
    result = sweep(tmp_path, spec, tiny(0.1), progress=False)
    assert result.counts == {"complete": 1}
    [new] = Campaign(tmp_path).index.values()
    rd = RunDir(tmp_path / new["dir"])
    assert "extensions" not in rd.meta and rd.meta["scene"]["numerics"]["duration"] == 0.1
    assert (tmp_path / entry["dir"]).is_dir()  # the old run is left as it was
