"""The campaign directory's handle (vibroseg.campaign.Campaign) and the run
directory's file-level readers, on directories written inline."""

from __future__ import annotations

import json

import pytest

from vibroseg.campaign import SUMMARY_COLUMNS, Campaign
from vibroseg.errors import ConfigError
from vibroseg.records import RecordError
from vibroseg.rundir import RunDir

from _forces import forces_json


def test_an_empty_folder_is_no_campaign(tmp_path) -> None:
    camp = Campaign(tmp_path)
    with pytest.raises(ConfigError, match="not a campaign directory"):
        _ = camp.record
    with pytest.raises(ConfigError, match="summary.csv"):
        camp.summary()
    assert camp.index == {}
    assert camp.alpha_fit is None
    assert camp.read_text(Campaign.VERIFY_MD) is None


def test_run_row_of_a_missing_and_of_an_unreadable_run(tmp_path) -> None:
    camp = Campaign(tmp_path)
    entry = {"k": 4.0, "seed": 1, "run_id": "abc", "dir": "runs/k4-s1-abc", "roles": ["sweep"]}
    assert camp.run_row(entry)["status"] == "missing"
    run = tmp_path / "runs" / "k4-s1-abc"
    run.mkdir(parents=True)
    (run / RunDir.META_FILE).write_text("{not json")
    assert RunDir.read_meta(run) is None
    assert camp.run_row(entry)["status"] == "missing"
    (run / RunDir.META_FILE).write_text(json.dumps({"status": "running"}))
    row = camp.run_row(entry, note="killed")
    assert row["status"] == "running" and row["reason"] == "killed"


def test_forces_valid_needs_the_whole_layout(tmp_path) -> None:
    assert not RunDir.forces_valid(tmp_path)
    (tmp_path / RunDir.FORCES_FILE).write_text(json.dumps({"status": "ok", "alpha": None}))
    assert not RunDir.forces_valid(tmp_path)  # not the layout: the run is re-analysed
    (tmp_path / RunDir.FORCES_FILE).write_text(json.dumps(forces_json(status="ok", alpha=0.7)))
    assert RunDir.forces_valid(tmp_path)
    assert RunDir.read_forces(tmp_path).alpha == 0.7


def test_a_newer_forces_schema_is_refused_not_overwritten(tmp_path) -> None:
    (tmp_path / RunDir.FORCES_FILE).write_text(json.dumps(forces_json(schema=2)))
    with pytest.raises(RecordError, match="schema 2 is newer"):
        RunDir.forces_valid(tmp_path)


def test_summary_keeps_run_ids_that_look_like_numbers_as_text(tmp_path) -> None:
    # a run id is 16 hex digits; one made only of decimal digits (about 1 in 1800) must
    # not become a float, nor lose a leading zero, or it matches no run directory
    row = {c: "" for c in SUMMARY_COLUMNS}
    row.update(k="4", seed="1", run_id="0123456789012345", dir="runs/k4-s1-0123456789012345")
    lines = [",".join(SUMMARY_COLUMNS), ",".join(row[c] for c in SUMMARY_COLUMNS)]
    (tmp_path / Campaign.SUMMARY_FILE).write_text("\n".join(lines) + "\n")
    df = Campaign(tmp_path).summary()
    assert df["run_id"].tolist() == ["0123456789012345"]
    assert df["dir"].tolist() == ["runs/k4-s1-0123456789012345"]
    assert df["k"].tolist() == [4.0]
