"""The campaign: k parsing, campaign files, run identity, resumability states,
failures inside a sweep and the Dask executor (real LAMMPS on the tiny bed)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from vibroseg.campaign import (
    INDEX_FILE,
    RUNS_DIR,
    SUMMARY_COLUMNS,
    CampaignSpec,
    load_campaign,
    parse_k,
    parse_seeds,
    plan_runs,
    read_summary,
    run_state,
)
from vibroseg.campaign.executor import sweep
from vibroseg.engine import get_engine
from vibroseg.errors import ConfigError
from vibroseg.scene.model import Scene

from _forces import forces_json

FAKE_ENGINE = {"name": "lammps", "version": 20250722}


@pytest.mark.parametrize(
    ("text", "step", "expected"),
    [
        ("3.5:8", None, tuple(3.5 + 0.5 * i for i in range(10))),
        ("3.5:8:0.25", None, tuple(3.5 + 0.25 * i for i in range(19))),
        ("3.5:4", 0.2, (3.5, 3.7, 3.9)),
        ("4.3,3.8", None, (3.8, 4.3)),
        ("6", None, (6.0,)),
        ([4, 6, 8], None, (4.0, 6.0, 8.0)),
    ],
)
def test_parse_k(text, step, expected) -> None:
    assert parse_k(text, step) == pytest.approx(expected)


@pytest.mark.parametrize(
    "text", ["", ",", "8:3.5", "3:5:0", "3:5:-1", "1:3", "0.5,3", "a:b", "3:5:1:1", "3,x"]
)
def test_parse_k_refuses(text) -> None:
    with pytest.raises(ConfigError, match="^k "):
        parse_k(text)


def test_parse_seeds() -> None:
    assert parse_seeds(3) == (1, 2, 3)
    assert parse_seeds([5, 2]) == (2, 5)
    for bad in (0, -1, [], [0], True):
        with pytest.raises(ConfigError, match="^seeds "):
            parse_seeds(bad)


@pytest.mark.parametrize("name", ["paper", "quick", "smoke"])
def test_campaign_files_load(name) -> None:
    spec, scene = load_campaign(name)
    assert spec.k and all(k > 1 for k in spec.k)
    assert spec.seeds
    assert isinstance(scene, Scene)


def test_paper_campaign_is_the_papers_sweep() -> None:
    spec, scene = load_campaign("paper")
    assert spec.k[0] == 3.5 and spec.k[-1] == 8.0
    assert spec.verify_k == (3.8, 4.3, 4.8, 5.3, 5.8, 6.3, 6.8)
    # the paper's bed at the settings docs/results/paper/README.md justifies
    assert scene == Scene.preset("fast").with_overrides(
        {"numerics.duration": 10.0, "numerics.samples_per_cycle": 16}
    )


def test_campaign_file_refuses_unknown_key(tmp_path) -> None:
    path = tmp_path / "c.toml"
    path.write_text("[campaign]\nk = [4]\nkays = 3\n")
    with pytest.raises(ConfigError, match="kays.*valid keys"):
        load_campaign(path)


def test_run_identity() -> None:
    """Each (k, seed) gets its own id (hash of scene incl. seed, deck, engine version);
    the same inputs give the same id; another engine version another id."""
    scene = Scene.preset("tiny")
    a = plan_runs(scene, [3.0, 4.0], [1, 2], FAKE_ENGINE)
    b = plan_runs(scene, [3.0, 4.0], [1, 2], FAKE_ENGINE)
    c = plan_runs(scene, [3.0], [1], {**FAKE_ENGINE, "version": 1})
    assert [t.run_id for t in a] == [t.run_id for t in b]
    assert len({t.run_id for t in a}) == 4
    assert c[0].run_id != a[0].run_id
    assert a[1].dirname == f"k3-s2-{a[1].run_id}"
    assert a[1].scene.numerics.seed == 2 and a[2].scene.particles.size_ratio == 4.0


def _meta(path: Path, status: str) -> None:
    path.mkdir(parents=True)
    (path / "meta.json").write_text(json.dumps({"schema": 1, "status": status}))


def test_run_state(tmp_path) -> None:
    """Only a complete run with samples, trajectory and a valid forces.json is done."""
    assert run_state(tmp_path / "missing") == "run"
    _meta(tmp_path / "killed", "running")
    assert run_state(tmp_path / "killed") == "run"
    _meta(tmp_path / "unstable", "unstable")
    assert run_state(tmp_path / "unstable") == "unstable"
    done = tmp_path / "done"
    _meta(done, "complete")
    assert run_state(done) == "run"  # complete in meta but no samples: not a result
    (done / "samples.npz").write_bytes(b"")
    (done / "trajectory.csv").write_text("t\n")
    assert run_state(done) == "analyze"
    (done / "forces.json").write_text("{not json")
    assert run_state(done) == "analyze"
    (done / "forces.json").write_text(json.dumps(forces_json(status="ok", alpha=0.9)))
    assert run_state(done) == "done"


@pytest.mark.engine
def test_unstable_run_is_recorded_and_others_complete(tmp_path) -> None:
    """dt = 1e-3 s is 3.6 times the Verlet limit 2 t_c / pi = 2.8e-4 s of the
    small-small contact (t_c = 4.4e-4 s): every disc leaves the box while the bed
    settles, every time (``lost_particles``). The other runs of the same sweep
    complete and are analysed."""
    spec = CampaignSpec(k=(3.0, 4.0), seeds=(1,), workers=2)
    scene = Scene.preset("tiny")
    tasks = plan_runs(scene, spec.k, spec.seeds, get_engine("lammps").info())
    bad = scene.with_overrides(
        {"numerics.timestep": 1e-3, "numerics.check_timestep": False, "particles.size_ratio": 3.5}
    )
    tasks.append(
        replace(tasks[0], k=3.5, scene=bad, run_id="unstable0000", dirname="k3.5-s1-unstable")
    )
    result = sweep(tmp_path, spec, scene, tasks=tasks, progress=False)
    assert result.counts == {"complete": 2, "unstable": 1}
    assert result.failures and result.failures[0][:3] == (3.5, 1, "unstable")
    assert "lost_particles" in result.failures[0][3]
    df = read_summary(tmp_path)
    assert list(df.columns) == list(SUMMARY_COLUMNS)
    row = df[df["k"] == 3.5].iloc[0]
    assert row["status"] == "unstable" and "unstable run" in row["reason"]
    assert set(df[df["k"] != 3.5]["alpha_status"]) <= {
        "ok",
        "did_not_rise",
        "rise_window_too_short",
        "no_steady_window",
        "gradient_not_significant",
        "net_force_not_positive",
    }
    assert "failed" not in result.summary_line()
    assert "unstable run" in result.summary_line()
    # an unstable run is a result: re-running the sweep does not redo it
    again = sweep(tmp_path, spec, scene, tasks=tasks, progress=False)
    assert again.n_run == 0 and again.n_skipped == 3


@pytest.mark.engine
def test_dask_executor_runs_the_smoke_campaign(tmp_path) -> None:
    """Two runs on a LocalCluster of two single-threaded worker processes."""
    distributed = pytest.importorskip("distributed")
    spec, scene = load_campaign("smoke")
    scene = scene.with_overrides({"numerics.duration": 0.3})
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None
    ) as cluster:
        dask_spec = CampaignSpec(
            k=spec.k, seeds=(1,), executor="dask", scheduler=cluster.scheduler_address
        )
        result = sweep(tmp_path, dask_spec, scene, progress=False)
    assert result.counts == {"complete": 2}
    index = json.loads((tmp_path / INDEX_FILE).read_text())["runs"]
    assert sorted(index) == ["3,1", "4,1"]
    assert len(list((tmp_path / RUNS_DIR).iterdir())) == 2
    assert all((tmp_path / e["dir"] / "forces.json").is_file() for e in index.values())
