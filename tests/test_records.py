"""vibroseg.records: the statuses and the Forces record, on real data. The committed
fixture runs (tests/fixtures/runs) are analysed and their forces.json read back
through the record, both ways; the published results (docs/results) are read through
the enums; what the reader refuses, it refuses naming the file."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

from vibroseg.analysis import AnalysisOptions, analyze
from vibroseg.records import (
    FORCES_SCHEMA,
    AlphaStatus,
    FitStatus,
    Forces,
    RecordError,
    RiseStatus,
    RunState,
    RunStatus,
    Window,
)
from vibroseg.rundir import RunDir
from vibroseg.storage import atomic_write_json

from _forces import GOLDEN, forces_json

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "tests" / "fixtures" / "runs"
RESULTS = ROOT / "docs" / "results"
#: which enum each status column of the published tables takes
COLUMNS = {
    "status": RunStatus,
    "rise_status": RiseStatus,
    "full_rise_status": RiseStatus,
    "cut_rise_status": RiseStatus,
    "alpha_status": AlphaStatus,
}


@pytest.fixture(
    params=[
        ("k4", {}),
        ("k4", {"lam": -0.31}),  # alpha defined
        ("k4", {"gradient_estimator": "engine"}),  # engine_average filled
        ("k4", {"reference_run": str(RUNS / "ref")}),
        ("ref", {}),  # no intruder
    ],
    ids=["k4", "k4-alpha", "k4-engine", "k4-reference", "ref"],
)
def written(request, tmp_path: Path) -> tuple[Forces, Path]:
    """A fixture run analysed, with its forces.json written into ``tmp_path``."""
    name, options = request.param
    res = analyze(RUNS / name, AnalysisOptions(**options))
    res.write(tmp_path)
    return res.forces, tmp_path / RunDir.FORCES_FILE


def test_fixture_forces_round_trip(written: tuple[Forces, Path]) -> None:
    record, path = written
    data = json.loads(path.read_text())
    assert Forces.from_json(record.to_json()) == record
    assert Forces.from_json(data).to_json() == data
    assert list(record.to_json()) == list(Forces.keys()) and set(data) == set(Forces.keys())


def test_the_record_writes_the_bytes_it_reads(written: tuple[Forces, Path], tmp_path) -> None:
    _, path = written
    again = tmp_path / "again.json"
    atomic_write_json(again, Forces.from_json(json.loads(path.read_text())).to_json())
    assert again.read_bytes() == path.read_bytes()


def test_the_golden_forces_round_trip() -> None:
    data = json.loads(GOLDEN.read_text())
    rec = Forces.from_json(data, where=str(GOLDEN))
    assert rec.to_json() == data and rec.schema == FORCES_SCHEMA
    # the sections are typed: statuses are members, windows are records
    assert rec.status is AlphaStatus.RISE_NOT_SIGNIFICANT and rec.alpha is None
    assert rec.rise.rise_status is RiseStatus.RISE_NOT_SIGNIFICANT
    assert isinstance(rec.windows.force_window, Window)
    assert rec.windows.force_window.n_cycles == data["force_window"]["n_cycles"] == 46
    assert (
        rec.forces.lam == data["lambda"]
        and rec.errors.forces == data["errors"]["F_p, F_d, net_force, alpha"]
    )


def test_the_record_is_read_through_the_run_directory(tmp_path) -> None:
    run = tmp_path / "k4"
    shutil.copytree(RUNS / "k4", run)
    analyze(run).write()
    rd = RunDir(run)
    assert rd.has_forces and rd.forces == RunDir.read_forces(run) == analyze(run).forces
    assert rd.forces.gradient.dpdy == json.loads((run / "forces.json").read_text())["dpdy"]


def test_a_file_without_schema_reads_as_schema_1() -> None:
    data = forces_json()
    del data["schema"]
    assert Forces.from_json(data).schema == 1


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"schema": FORCES_SCHEMA + 1}, "schema 2 is newer than this vibroseg reads"),
        ({"U_err": "fast"}, "key 'U_err' must be a number or null"),
        ({"status": "great"}, "key 'status' must be one of ok, "),
        ({"rise_status": "flew"}, "key 'rise_status' must be one of rose, "),
        ({"rise_window": [0.1]}, "key 'rise_window' must be a pair of numbers"),
        ({"n_slabs": 2.5}, "key 'n_slabs' must be an integer"),
    ],
)
def test_a_bad_value_is_refused_naming_the_file_and_key(change, message) -> None:
    with pytest.raises(RecordError, match=message) as err:
        Forces.from_json(forces_json(**change), where="runs/k6/forces.json")
    assert str(err.value).startswith("runs/k6/forces.json")


def test_a_missing_or_unknown_key_is_refused() -> None:
    data = forces_json()
    del data["nu_max"]
    with pytest.raises(RecordError, match="no key 'nu_max'"):
        Forces.from_json(data, where="f.json")
    with pytest.raises(RecordError, match="unknown keys 'alpah'"):
        Forces.from_json({**forces_json(), "alpah": 1.0}, where="f.json")
    data = forces_json()
    data["force_window"] = {**data["force_window"], "n_cycles": 3}
    with pytest.raises(RecordError, match="its fields give 46"):
        Forces.from_json(data, where="f.json")


def test_statuses_are_their_strings() -> None:
    assert RunStatus.COMPLETE == "complete" and json.dumps(RiseStatus.ROSE) == '"rose"'
    assert f"{AlphaStatus.OK}" == "ok" and str(RunState.EXTEND) == "extend"
    assert [s for s in RiseStatus if s.climbed] == [
        RiseStatus.ROSE,
        RiseStatus.RISE_NOT_SIGNIFICANT,
    ]
    assert {s for s in RunState if s.simulates} == {RunState.RUN, RunState.RESUME, RunState.EXTEND}
    assert {s for s in RunState if s.todo} == {s for s in RunState if s.simulates} | {
        RunState.ANALYZE
    }


def _tables() -> list[Path]:
    return sorted(p for p in RESULTS.rglob("*.csv") if set(COLUMNS) & set(_header(p)))


def _header(path: Path) -> list[str]:
    with path.open(newline="") as fh:
        return next(csv.reader(fh), [])


def test_the_published_tables_hold_statuses() -> None:
    names = {p.relative_to(RESULTS).as_posix() for p in _tables()}
    assert {"paper/summary.csv", "gamma/summary.csv", "density/summary.csv"} <= names


@pytest.mark.parametrize("path", _tables(), ids=lambda p: p.relative_to(RESULTS).as_posix())
def test_published_statuses_parse_as_the_enums(path: Path) -> None:
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows
    for column, kind in COLUMNS.items():
        for row in rows:
            if row.get(column):
                assert kind(row[column]) == row[column], (path, column)


def test_published_json_statuses_parse_as_the_enums() -> None:
    fits = sorted(RESULTS.rglob("alpha_fit*.json"))
    assert fits
    for path in fits:
        rec = json.loads(path.read_text())
        assert FitStatus(rec["status"]) is FitStatus.OK
        threshold = rec.get("rise_threshold") or {}
        if "status" in threshold:
            FitStatus(threshold["status"])
        for group in rec.get("groups", []):
            FitStatus(group["status"])
    per_run = json.loads((RESULTS / "precision-k6" / "engine_average.json").read_text())
    assert {AlphaStatus(r["status"]) for r in per_run["per_run"]}
    restarts = json.loads((RESULTS / "restarts.json").read_text())
    assert RunStatus(restarts["resumed"]["killed_with_status"]) is RunStatus.RUNNING
