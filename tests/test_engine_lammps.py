"""The real LAMMPS engine on tiny beds: start-up, physics checks, instability."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from vibroseg.constants import GRAVITY, SAMPLES_FILE, TRAJECTORY_COLUMNS, WALL_FLOOR
from vibroseg.engine.stability import limits
from vibroseg.errors import RunIncompleteError, UnstableRunError
from vibroseg.run.execute import run_scene
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene

pytestmark = pytest.mark.engine


def test_engine_loads_without_ld_library_path():
    env = {k: v for k, v in os.environ.items() if k != "LD_LIBRARY_PATH"}
    code = "from vibroseg.engine.lammps import load_lammps; load_lammps(); print('ok')"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_tiny_run_directory(tiny_run):
    meta = tiny_run.meta
    assert meta["status"] == "complete" and meta["engine"]["version"] == 20250722
    assert meta["scene"] == Scene.preset("tiny").to_dict()
    assert meta["seed"] == 1 and meta["n_steps"] > 0 and meta["steps_per_s"] > 0
    # the engine thread's CPU time: positive, and (one thread) no more than the wall time
    # it was measured over, plus 10 ms for the clocks' granularity
    assert 0 < meta["cpu_time_s"] <= meta["wall_time_s"] + 0.01
    traj = tiny_run.trajectory
    assert tuple(traj.columns) == TRAJECTORY_COLUMNS
    s = tiny_run.samples
    n_samples = meta["schedule"]["n_samples"]
    # the instability thresholds it ran under, and a sane run keeps to them
    assert meta["stability_limits"] == limits(Scene.preset("tiny"))
    assert np.sqrt((s["v"] ** 2).sum(axis=2)).max() < meta["stability_limits"]["speed_limit"]
    assert s["x"].shape == (n_samples, 41, 2) and s["t"].size == len(traj) == n_samples
    assert s["c_ptr"][-1] == s["c_i"].size == s["c_f"].shape[0]
    # at least one sample per vibration cycle (trajectory requirement)
    assert np.diff(s["t"]).max() <= tiny_run.scene.period + 1e-12
    assert np.isfinite(s["engine_stress"]).all()


def test_settled_bed_overlap_matches_its_weight(tmp_path):
    """Floor still: the floor carries the bed's weight, and each floor contact's
    overlap is its force over the wall stiffness (damping vanishes at rest)."""
    scene = Scene.preset("tiny").with_overrides(
        {"vibration.amplitude": 0.0, "numerics.settle_time": 0.6, "numerics.duration": 0.05}
    )
    run = run_scene(scene, tmp_path / "still", progress=False)
    s = run.samples
    a, b = s["c_ptr"][-2], s["c_ptr"][-1]
    floor = s["c_j"][a:b] == WALL_FLOOR
    f = s["c_f"][a:b][floor]
    br = s["c_b"][a:b][floor]
    weight = s["mass"].sum() * GRAVITY
    # 0.5 %: what is left of the settling motion after 0.6 s (kinetic energy ~1e-6 of the fall)
    assert f[:, 1].sum() == pytest.approx(weight, rel=5e-3)
    overlap = s["radius"][s["c_i"][a:b][floor]] - np.hypot(br[:, 0], br[:, 1])
    # 2 %: residual velocities put a small damping force on top of the spring force
    assert np.allclose(overlap, f[:, 1] / scene.kn_wall, rtol=0.02)
    # and its size is the bottom layer's load over the wall spring: the floor contacts
    # share the weight, so their mean overlap is W / (n k_wall) (0.5 %, as the force sum);
    # the largest carries a force chain, in a packing rarely beyond 2-3 times the mean
    # load (1.7 times here), so 3 times bounds it while 100 times would not notice a
    # stiffness off by an order of magnitude
    per_contact = weight / floor.sum() / scene.kn_wall
    assert overlap.mean() == pytest.approx(per_contact, rel=5e-3)
    assert 0 < overlap.min() and overlap.max() < 3 * per_contact


def test_wall_moves_with_the_asked_period(tmp_path):
    """Low Gamma: the bed rides on the floor, so the floor contacts' contact points
    trace the wall. They must follow -A cos(2 pi f t) and have period 1/f."""
    a, f = 2e-4, 5.0
    scene = Scene.preset("tiny").with_overrides(
        {
            "vibration.amplitude": a,
            "vibration.frequency": f,
            "numerics.duration": 0.6,
            "numerics.samples_per_cycle": 20,
        }
    )
    s = run_scene(scene, tmp_path / "wall", progress=False).samples
    times, heights = [], []
    for k in range(s["t"].size):
        lo, hi = s["c_ptr"][k], s["c_ptr"][k + 1]
        floor = np.flatnonzero(s["c_j"][lo:hi] == WALL_FLOOR) + lo
        if floor.size:
            i = s["c_i"][floor[0]]
            times.append(s["t"][k])
            heights.append(s["x"][k, i, 1] - s["c_b"][floor[0], 1])
    times, heights = np.array(times), np.array(heights)
    assert times.size > 40
    # contact point = wall position exactly (to round-off of positions ~1e-15 m)
    assert np.allclose(heights, -a * np.cos(2 * np.pi * f * times), rtol=0, atol=1e-12)
    # period from the data: least-squares frequency by a fine scan
    freqs = np.linspace(4.5, 5.5, 2001)
    resid = [
        np.linalg.lstsq(
            np.column_stack([np.cos(2 * np.pi * q * times), np.sin(2 * np.pi * q * times)]),
            heights,
            rcond=None,
        )[1].sum()
        for q in freqs
    ]
    f_fit = freqs[int(np.argmin(resid))]
    # 0.1 %: twice the scan resolution (0.0005 Hz) relative to 5 Hz
    assert f_fit == pytest.approx(f, rel=1e-3)  # so the period 1/f_fit matches 1/f too


def test_unstable_time_step_is_caught_and_never_a_result(tmp_path):
    scene = Scene.preset("tiny").with_overrides(
        {"numerics.timestep": 6e-4, "numerics.check_timestep": False}
    )
    with pytest.raises(UnstableRunError):
        run_scene(scene, tmp_path / "bad", progress=False)
    assert not (tmp_path / "bad" / SAMPLES_FILE).exists()
    with pytest.raises(RunIncompleteError, match="status is 'unstable'"):
        RunDir(tmp_path / "bad")
    meta = RunDir(tmp_path / "bad", require_complete=False).meta
    assert meta["instability"]["reason"] in {
        "lost_particles",
        "non_finite",
        "through_floor",
        "overlap",
        "runaway_energy",
        "engine_error",
    }


def test_restitution_formula_inverts():
    # e(zeta) and its inverse zeta = -ln e / sqrt(pi^2 + ln^2 e) agree
    e = Scene().restitution
    zeta = -math.log(e) / math.sqrt(math.pi**2 + math.log(e) ** 2)
    assert zeta == pytest.approx(0.16, rel=1e-12)


def test_missing_mpi_library_says_where_it_looked():
    # in a fresh process, hide the mpich wheel's libmpi.so.12 from the loader
    code = (
        "import vibroseg.engine.lammps as e\n"
        "e._mpi_candidates = lambda: []\n"
        "from vibroseg.errors import EngineNotFoundError\n"
        "try:\n    e.load_lammps()\nexcept EngineNotFoundError as exc:\n    print(exc)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "LD_LIBRARY_PATH"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "libmpi.so.12" in out.stdout and "looked for" in out.stdout
    assert "pip install 'lammps[mpi]'" in out.stdout
