"""Sweeps on a real Dask cluster: `dask scheduler` and `dask worker` processes started
as their command line starts them (the worker with its default of several threads), on
127.0.0.1, give exactly the local executor's results; SLURM/PBS job scripts from
dask-jobqueue carry the options given (vibroseg.campaign.cluster)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from _faults import kill_k4_counting
from distributed import Client

from vibroseg.campaign import CampaignSpec, read_summary
from vibroseg.campaign.cluster import jobqueue_cluster
from vibroseg.campaign.executor import sweep
from vibroseg.errors import ConfigError
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene

DASK = str(Path(sys.executable).with_name("dask"))
#: columns that measure the machine, not the result
TIMING = ["wall_time_s", "cpu_time_s", "steps_per_s"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


@pytest.fixture()
def dask_cluster(tmp_path):
    """A scheduler and one worker process (default threads: one per core) on loopback;
    yields the scheduler file. Both run from an empty folder and are always stopped."""
    cwd = tmp_path / "cluster-cwd"
    cwd.mkdir()
    sched_file = tmp_path / "scheduler.json"
    port = _free_port()
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    common = {"cwd": cwd, "env": env, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [
        subprocess.Popen(
            [
                DASK,
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                "--no-dashboard",
                "--scheduler-file",
                str(sched_file),
            ],
            **common,
        )  # fmt: skip
    ]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert sched_file.is_file(), "dask scheduler did not start within 60 s"
        procs.append(
            subprocess.Popen(
                [
                    DASK,
                    "worker",
                    f"tcp://127.0.0.1:{port}",
                    "--host",
                    "127.0.0.1",
                    "--no-dashboard",
                    "--nworkers",
                    "1",
                ],
                **common,
            )  # fmt: skip
        )
        with Client(scheduler_file=str(sched_file), timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
            threads = sum(client.nthreads().values())
        yield sched_file, threads
    finally:
        for p in reversed(procs):
            _stop(p)


def _scene() -> Scene:
    return Scene.preset("tiny").with_overrides({"numerics.duration": 0.5})


@pytest.mark.engine
def test_a_sweep_on_dask_workers_gives_exactly_the_local_results(tmp_path, dask_cluster) -> None:
    sched_file, threads = dask_cluster
    # default `dask worker`: one process with several threads, so both runs are in one
    # process at once (the LAMMPS lock serialises their engine part)
    assert threads == (
        len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else threads
    )
    spec = CampaignSpec(k=(3.0, 4.0), seeds=(1,), workers=2)
    local = sweep(tmp_path / "local", spec, _scene(), progress=False)
    on_dask = CampaignSpec(
        k=(3.0, 4.0), seeds=(1,), executor="dask", scheduler_file=str(sched_file)
    )
    remote = sweep(tmp_path / "dask", on_dask, _scene(), progress=False)
    assert local.counts == remote.counts == {"complete": 2}
    a = read_summary(tmp_path / "local").drop(columns=TIMING)
    b = read_summary(tmp_path / "dask").drop(columns=TIMING)
    pd.testing.assert_frame_equal(a, b)  # exact: same run ids, same numbers
    for d in a["dir"]:
        fa = RunDir.read_forces(tmp_path / "local" / d)
        fb = RunDir.read_forces(tmp_path / "dask" / d)
        # identical but for the run directory's own path, which forces.json names
        assert fa is not None and fb is not None
        ta = json.dumps(fa.to_json(), sort_keys=True).replace(str(tmp_path / "local"), "CAMPAIGN")
        tb = json.dumps(fb.to_json(), sort_keys=True).replace(str(tmp_path / "dask"), "CAMPAIGN")
        assert ta == tb
        # the samples too, bit for bit
        sa = RunDir(tmp_path / "local" / d).samples
        sb = RunDir(tmp_path / "dask" / d).samples
        assert sa.keys() == sb.keys() and all((sa[k] == sb[k]).all() for k in sa)
    # nothing was written into the workers' working directory
    assert not list((tmp_path / "cluster-cwd").iterdir()) or all(
        p.name.startswith("dask-scratch-space") for p in (tmp_path / "cluster-cwd").iterdir()
    )


@pytest.mark.engine
def test_a_task_whose_dask_worker_dies_is_rescheduled_then_recorded(tmp_path) -> None:
    # a LocalCluster of 2 nanny-managed worker processes; the k = 4 run SIGKILLs its
    # worker every time: Dask reschedules it retries times, then KilledWorker
    kills = tmp_path / "kills"
    kills.mkdir()
    spec = CampaignSpec(
        k=(3.0, 4.0), seeds=(1,), workers=2, executor="dask", retries=1,
        analysis={"kill_dir": str(kills)},
    )  # fmt: skip
    sweep(tmp_path / "c", spec, _scene(), analyze=kill_k4_counting, progress=False)
    rows = read_summary(tmp_path / "c").set_index("k")
    assert rows.loc[4.0, "reason"].startswith("worker_died: KilledWorker")
    assert len(list(kills.iterdir())) == 2  # 1 + retries attempts, no more
    assert rows.loc[3.0, "status"] == "complete"
    assert RunDir.forces_valid(tmp_path / "c" / rows.loc[3.0, "dir"])


@pytest.mark.parametrize(
    ("kind", "directives"),
    [
        ("slurm", ["#SBATCH -p short", "#SBATCH -A proj42", "#SBATCH -t 01:30:00",
                   "#SBATCH --cpus-per-task=4", "#SBATCH --mem=15G"]),
        ("pbs", ["#PBS -q short", "#PBS -A proj42", "#PBS -l walltime=01:30:00",
                 "#PBS -l select=1:ncpus=4:mem=15GB"]),
    ],
)  # fmt: skip
def test_the_job_script_carries_the_options(kind, directives) -> None:
    options = {"cores": 4, "memory": "16GB", "walltime": "01:30:00", "queue": "short",
               "account": "proj42"}  # fmt: skip
    cluster = jobqueue_cluster(kind, options, scheduler_options={"host": "127.0.0.1"})
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    for line in directives:
        assert line in script, f"{line!r} not in\n{script}"
    # one single-threaded worker process per core: one LAMMPS instance each
    assert "--nworkers 4" in script and "--nthreads 1" in script


@pytest.mark.parametrize(
    ("options", "needle"),
    [
        ({"cores": 0}, "cores must be an integer >= 1"),
        ({"memory": "lots"}, "memory must be"),
        ({"walltime": "4h"}, "walltime must be"),
        ({"queue": ""}, "queue must be"),
        ({"max_jobs": 1.5}, "max_jobs must be"),
        ({"nodes": 2}, "unknown cluster option 'nodes'"),
    ],
)
def test_bad_cluster_options_are_refused(options, needle) -> None:
    with pytest.raises(ConfigError, match=needle):
        CampaignSpec(k=(3.0,), executor="slurm", cluster=options)


def test_cluster_options_need_a_batch_executor() -> None:
    with pytest.raises(ConfigError, match="cores needs executor='slurm'") as info:
        CampaignSpec(k=(3.0,), cluster={"cores": 2})
    assert info.value.parameter == "cores"
