"""Both engines' run directories satisfy one contract (docs/run-directory.md): the same
reader, the same keys, shapes and dtypes in samples.npz, the same trajectory columns, and
the same analysis."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from vibroseg.analysis import AnalysisOptions, analyze
from vibroseg.constants import TRAJECTORY_COLUMNS, WALL_FLOOR
from vibroseg.run.execute import run_scene
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene

pytestmark = [pytest.mark.liggghts, pytest.mark.engine]

ENGINES = ("lammps", "liggghts")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    if shutil.which("liggghts") is None:
        pytest.skip("liggghts not installed (apt-get install liggghts)")
    scene = Scene.preset("tiny")
    root = tmp_path_factory.mktemp("contract")
    for e in ENGINES:
        run_scene(scene, root / e, engine=e, progress=False)
    return {e: RunDir(root / e) for e in ENGINES}


def test_same_reader_same_arrays(runs):
    a, b = runs["lammps"].samples, runs["liggghts"].samples
    assert sorted(a) == sorted(b)
    for key in a:
        assert a[key].dtype == b[key].dtype, key
        if key.startswith("c_") and key != "c_ptr":
            assert a[key].shape[1:] == b[key].shape[1:], key
        else:
            assert a[key].shape == b[key].shape, key
    for s in (a, b):
        assert s["c_ptr"][-1] == s["c_i"].size == s["c_f"].shape[0] == s["c_b"].shape[0]
        assert s["kind"][0] == 0 and (s["kind"][1:] == 1).all()
    assert np.isnan(b["engine_stress"]).all()


def test_same_trajectory_and_meta(runs):
    for run in runs.values():
        assert tuple(run.trajectory.columns) == TRAJECTORY_COLUMNS
        assert run.meta["status"] == "complete" and "rise" in run.meta
    assert runs["liggghts"].meta["engine"]["name"] == "liggghts"
    assert not any(p.suffix == ".dump" for p in runs["liggghts"].path.iterdir())


def test_contacts_have_the_same_conventions(runs):
    """Pairs once each, walls coded, wall branch vectors from the contact point to the centre
    (f . b can be negative: the dashpot pulls while a contact separates, on both engines)."""
    for run in runs.values():
        s = run.samples
        i, j = s["c_i"], s["c_j"]
        assert ((j >= 0) | np.isin(j, [-1, -2])).all()
        assert (s["c_b"][j == -1, 1] > 0).all() and (s["c_b"][j == -2, 1] < 0).all()
        for p in range(len(s["t"])):
            sl = slice(s["c_ptr"][p], s["c_ptr"][p + 1])
            pairs = np.sort(np.stack([i[sl], j[sl]]), axis=0)[:, j[sl] >= 0]
            assert np.unique(pairs, axis=1).shape[1] == pairs.shape[1]


def test_analysis_reads_both(runs):
    keys = {}
    for e, run in runs.items():
        forces = analyze(run).forces.to_json()
        keys[e] = set(forces)
        assert "alpha" in forces and "dpdy" in forces and "status" in forces
    assert keys["lammps"] == keys["liggghts"]


@pytest.fixture(scope="module")
def still(tmp_path_factory):
    """The tiny bed settled on a still floor, on both engines."""
    if shutil.which("liggghts") is None:
        pytest.skip("liggghts not installed (apt-get install liggghts)")
    scene = Scene.preset("tiny").with_overrides(
        {"vibration.amplitude": 0.0, "numerics.duration": 0.2, "numerics.settle_time": 0.6}
    )
    root = tmp_path_factory.mktemp("still")
    return {e: run_scene(scene, root / e, engine=e, progress=False) for e in ENGINES}


@pytest.fixture(scope="module")
def vibrated(tmp_path_factory):
    """The tiny bed vibrated for 2 s (the 0.2 s default ends with the bed in flight)."""
    if shutil.which("liggghts") is None:
        pytest.skip("liggghts not installed (apt-get install liggghts)")
    scene = Scene.preset("tiny").with_overrides(
        {"numerics.duration": 2.0, "numerics.samples_per_cycle": 32}
    )
    root = tmp_path_factory.mktemp("vibrated")
    return {e: run_scene(scene, root / e, engine=e, progress=False) for e in ENGINES}


@pytest.mark.parametrize("engine", ENGINES)
def test_floor_carries_the_weight_and_sigma_yy_is_hydrostatic_at_rest(still, engine):
    run = still[engine]
    s = run.samples
    g = run.meta["derived"]["gravity"]
    weight = s["mass"].sum() * g
    last = slice(s["c_ptr"][-2], s["c_ptr"][-1])
    floor = s["c_j"][last] == WALL_FLOOR
    # settled for 0.6 s: residual kinetic energy ~1e-6 J against 80 N of weight, so the
    # floor force is the weight to 1e-3 (a missing contact would cost ~2 N, 2.5 %)
    assert s["c_f"][last][floor, 1].sum() == pytest.approx(weight, rel=1e-3)
    p = analyze(run, AnalysisOptions(slab_height=0.01)).profile
    # the same bound slab by slab: 1e-3 of the floor stress (about 1 Pa of 1000 Pa)
    np.testing.assert_allclose(p.sigma_yy, p.hydrostatic, rtol=0, atol=1e-3 * p.hydrostatic.max())


def test_both_engines_settle_to_the_same_stress(still):
    # the same bed from the same start: the settled column weighs the same (masses exact),
    # and the slab stresses agree to the 1e-3 of the floor stress each meets the sum rule with
    a, b = (analyze(still[e], AnalysisOptions(slab_height=0.01)).profile for e in ENGINES)
    np.testing.assert_allclose(
        a.hydrostatic, b.hydrostatic, rtol=0, atol=2e-3 * a.hydrostatic.max()
    )
    np.testing.assert_allclose(a.sigma_yy, b.sigma_yy, rtol=0, atol=2e-3 * a.hydrostatic.max())


@pytest.mark.parametrize("engine", ENGINES)
def test_vibrated_sum_rule_on_both_engines(vibrated, engine):
    run = vibrated[engine]
    p = analyze(run).profile
    A = run.scene.vibration.amplitude
    # slabs wholly above the floor's highest position, holding >= 5 % of the peak density
    sel = (p.y_lo > A) & (p.rho_bulk > 0.05 * p.rho_bulk.max())
    assert sel.sum() >= 5
    z = ((p.sigma_yy - p.hydrostatic) / np.hypot(p.sigma_yy_err, p.hydrostatic_err))[sel]
    # standard errors from whole-cycle blocks: no slab beyond 3, rms near 1
    assert np.abs(z).max() < 3.0
    assert np.sqrt((z**2).mean()) < 1.5
