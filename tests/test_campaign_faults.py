"""A worker process that dies (SIGKILL) costs only the run it held: the local pool is
rebuilt, the other runs finish in the same sweep, the lost run is retried a bounded
number of times and then recorded as ``worker_died`` (vibroseg.campaign.executor)."""

from __future__ import annotations

import json

import pytest
from _faults import kill_k4_always, kill_k4_once

from vibroseg.campaign import Campaign, CampaignSpec, read_summary
from vibroseg.campaign.executor import sweep
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene

pytestmark = pytest.mark.engine


def _scene() -> Scene:
    return Scene.preset("tiny").with_overrides({"numerics.duration": 0.5})


def test_a_run_that_kills_its_worker_every_time_is_given_up_and_the_rest_finish(
    tmp_path,
) -> None:
    # retries=0: one attempt. If the executor blamed every run the broken pool stopped
    # (the other worker's run gets SIGTERM), k = 3 or 5 would be worker_died too.
    spec = CampaignSpec(k=(3.0, 4.0, 5.0), seeds=(1,), workers=2, retries=0)
    result = sweep(tmp_path / "c", spec, _scene(), analyze=kill_k4_always, progress=False)
    rows = read_summary(tmp_path / "c").set_index("k")
    assert rows.loc[4.0, "reason"].startswith("worker_died")
    assert rows.loc[4.0, "alpha_status"] == "not_analysed"
    for k in (3.0, 5.0):
        assert rows.loc[k, "status"] == "complete", rows.loc[k].to_dict()
        assert RunDir.forces_valid(tmp_path / "c" / rows.loc[k, "dir"])
    assert result.n_run == 3


def test_a_worker_killed_once_is_retried_and_its_run_completes(tmp_path) -> None:
    marker = tmp_path / "killed-once"
    spec = CampaignSpec(
        k=(3.0, 4.0), seeds=(1,), workers=2, retries=2, analysis={"kill_marker": str(marker)}
    )
    result = sweep(tmp_path / "c", spec, _scene(), analyze=kill_k4_once, progress=False)
    assert marker.exists()  # the k = 4 worker was killed once
    rows = read_summary(tmp_path / "c")
    assert list(rows["status"]) == ["complete", "complete"]
    assert rows["reason"].isna().all(), rows["reason"].tolist()
    for d in rows["dir"]:
        assert RunDir.forces_valid(tmp_path / "c" / d)
    assert not result.failures


def test_a_run_whose_worker_died_mid_run_is_failed_in_the_summary(tmp_path) -> None:
    # meta.json still says running (SIGKILL left no chance to write); the sweep's note
    # says the worker died, so the summary must not show it as running
    camp = Campaign(tmp_path)
    entry = {"k": 4.0, "seed": 1, "run_id": "abc", "dir": "runs/k4-s1-abc", "roles": ["sweep"]}
    run = tmp_path / "runs" / "k4-s1-abc"
    run.mkdir(parents=True)
    (run / RunDir.META_FILE).write_text(json.dumps({"status": "running"}))
    row = camp.run_row(entry, note="worker_died: its worker process died on all 3 attempts")
    assert row["status"] == "failed" and row["reason"].startswith("worker_died")
    assert camp.run_row(entry)["status"] == "running"  # without the note: as recorded
