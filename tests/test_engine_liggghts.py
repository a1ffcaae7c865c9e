"""LIGGGHTS as the cross-check engine: contact physics per pair type against the
restitution asked for and against LAMMPS, the tiny bed on both engines from the same
start, refusals, and errors. Needs ``liggghts`` (apt-get install liggghts)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from vibroseg.constants import DECK_FILE, GRAVITY, WALL_FLOOR
from vibroseg.engine.liggghts import LiggghtsEngine, LiggghtsProcess
from vibroseg.engine.liggghts_deck import render_liggghts
from vibroseg.errors import ConfigError, EngineError, EngineNotFoundError, UnstableRunError
from vibroseg.run.execute import run_scene
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene
from vibroseg.studies.collision import PAIR_TYPES, restitution

needs_liggghts = pytest.mark.skipif(
    shutil.which("liggghts") is None, reason="liggghts not installed (apt-get install liggghts)"
)
pytestmark = [pytest.mark.liggghts]

#: Two-body time step: 220 steps per contact, where velocity Verlet's discretisation error in
#: e is below 0.2 % (measured 0.5987-0.5999 against 0.6010); 5e-3 allows for it with margin.
FINE_DT = 2.0e-6
RESTITUTION_TOL = 5.0e-3


@needs_liggghts
@pytest.mark.parametrize("pair", PAIR_TYPES)
def test_two_body_restitution_matches_scene_and_lammps(pair, tmp_path):
    scene = Scene.preset("tiny").with_overrides({"numerics.timestep": FINE_DT})
    e_lig = restitution(scene, pair, engine="liggghts", folder=tmp_path / "liggghts")
    e_lmp = restitution(scene, pair, engine="lammps", folder=tmp_path / "lammps")
    assert e_lig == pytest.approx(scene.restitution, abs=RESTITUTION_TOL)
    assert e_lmp == pytest.approx(scene.restitution, abs=RESTITUTION_TOL)
    # same force law, same velocity-Verlet integration: the engines differ by round-off
    assert e_lig == pytest.approx(e_lmp, abs=1e-9)


@needs_liggghts
@pytest.mark.parametrize("pair", ["small-small", "small-large", "large-wall"])
def test_two_body_restitution_at_bed_time_step_agrees(pair, tmp_path):
    """At the tiny bed's dt = 2e-5 s (22 steps per small contact) e is off by up to 5 %
    on both engines alike; small-wall is the exception (LAMMPS' fix wall/gran 0.5985,
    LIGGGHTS' mesh 0.5712: the O(dt) error of the two wall implementations differs)."""
    scene = Scene.preset("tiny")
    e_lig = restitution(scene, pair, engine="liggghts", folder=tmp_path / "liggghts")
    e_lmp = restitution(scene, pair, engine="lammps", folder=tmp_path / "lammps")
    assert e_lig == pytest.approx(e_lmp, abs=1e-9)
    assert e_lig == pytest.approx(scene.restitution, abs=0.05)


@pytest.fixture(scope="module")
def both_tiny(tmp_path_factory):
    if shutil.which("liggghts") is None:
        pytest.skip("liggghts not installed (apt-get install liggghts)")
    scene = Scene.preset("tiny").with_overrides({"numerics.duration": 0.06})
    root = tmp_path_factory.mktemp("tiny_both")
    return {e: run_scene(scene, root / e, engine=e, progress=False) for e in ("lammps", "liggghts")}


def test_tiny_bed_same_start_same_trajectory(both_tiny):
    """Same initial.data, same contact law, the bed settled (0.3 s) then vibrated for 0.06 s
    (about two cycles at Gamma = 24, the whole bed thrown off the floor twice).

    Measured: every disc within 0.08 d of its LAMMPS position, intruder height within 0.015 d,
    bed centre of mass within 0.006 d, kinetic energy within 0.3 % of its peak. The gap grows
    linearly after the first floor impacts (a systematic ~1e-3 m/s in the bed's vertical
    velocity): the two wall implementations differ by O(dt) at this dt (2e-5 s, 22 steps per
    contact; see the small-wall restitution above), and a dense bed amplifies round-off besides.
    Tolerances are twice the measured gaps."""
    a, b = both_tiny["lammps"], both_tiny["liggghts"]
    sa, sb = a.samples, b.samples
    np.testing.assert_array_equal(sa["step"], sb["step"])
    np.testing.assert_allclose(sa["floor_y"], sb["floor_y"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(sa["mass"], sb["mass"], rtol=1e-12)
    d = a.scene.particles.d_small
    w = a.scene.geometry.width
    dx = sa["x"] - sb["x"]
    dx[..., 0] -= w * np.rint(dx[..., 0] / w)
    assert np.abs(dx).max() < 0.15 * d
    ta, tb = a.trajectory, b.trajectory
    np.testing.assert_allclose(ta["intruder_y"], tb["intruder_y"], rtol=0, atol=0.03 * d)
    np.testing.assert_allclose(ta["bed_com_y"], tb["bed_com_y"], rtol=0, atol=0.012 * d)
    np.testing.assert_allclose(ta["ke"], tb["ke"], rtol=0, atol=0.006 * ta["ke"].max())


@needs_liggghts
def test_settled_bed_floor_carries_its_weight(tmp_path):
    scene = Scene.preset("tiny").with_overrides(
        {"vibration.amplitude": 0.0, "numerics.settle_time": 0.6, "numerics.duration": 0.02}
    )
    s = run_scene(scene, tmp_path / "still", engine="liggghts", progress=False).samples
    a, b = s["c_ptr"][-2], s["c_ptr"][-1]
    floor = s["c_j"][a:b] == WALL_FLOOR
    fy = s["c_f"][a:b][floor, 1].sum()
    assert fy == pytest.approx(s["mass"].sum() * GRAVITY, rel=5e-3)
    # branch vectors of floor contacts point up from the contact point to the centre
    assert (s["c_b"][a:b][floor, 1] > 0).all()


@pytest.mark.parametrize(
    "override",
    [
        {"particles.mass_model": "sphere", "numerics.timestep": 1e-6},
        {"contact.friction": 0.5},
        {"geometry.side_walls": True},
        {"numerics.resync_forces": True},
    ],
)
def test_unrepresentable_scenes_are_refused(override):
    scene = Scene.preset("tiny").with_overrides(override)
    with pytest.raises(ConfigError, match="engine liggghts"):
        render_liggghts(scene)


def test_missing_executable_names_the_package():
    with pytest.raises(EngineNotFoundError, match="apt-get install liggghts"):
        LiggghtsEngine(executable="no-such-liggghts-here").info()


@needs_liggghts
def test_info_reports_version_and_path():
    info = LiggghtsEngine().info()
    assert info["name"] == "liggghts" and info["version"].endswith("3.8.0")
    assert info["executable"].endswith("liggghts")


@needs_liggghts
def test_bad_deck_raises_engine_error_with_context(tmp_path):
    (tmp_path / DECK_FILE).write_text("units si\natom_style granular\nno_such_command 1 2\n")
    proc = LiggghtsProcess(shutil.which("liggghts"), tmp_path)
    with pytest.raises(EngineError) as info:
        proc.run()
    err = info.value
    assert "no_such_command" in str(err) or "Unknown command" in str(err)
    assert err.deck.endswith(DECK_FILE) and err.log_tail
    assert err.last_command == "atom_style granular" or "no_such_command" in err.last_command


@needs_liggghts
@pytest.mark.parametrize("pair", ["small-small", "small-wall"])
def test_limit_damping_maps_to_limitforce(pair, tmp_path):
    """contact.limit_damping is LAMMPS' limit_damping and LIGGGHTS' limitForce on: the
    same no-attraction rule, so the engines still agree to round-off."""
    scene = Scene.preset("tiny").with_overrides(
        {"numerics.timestep": FINE_DT, "contact.limit_damping": True}
    )
    e_lig = restitution(scene, pair, engine="liggghts", folder=tmp_path / "liggghts")
    e_lmp = restitution(scene, pair, engine="lammps", folder=tmp_path / "lammps")
    assert e_lig == pytest.approx(e_lmp, abs=1e-9)
    assert e_lmp > scene.restitution + 0.02


@needs_liggghts
def test_run_writes_nothing_into_the_working_directory(tmp_path, monkeypatch):
    """A LIGGGHTS run (its version probe included) leaves the working directory as it was:
    without ``-log``, LIGGGHTS opens ``log.liggghts`` in the cwd even for ``-h``."""
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    scene = Scene.preset("tiny").with_overrides({"numerics.duration": 0.02})
    run = run_scene(scene, tmp_path / "run", engine="liggghts", progress=False)
    assert run.meta["status"] == "complete"
    assert sorted(p.name for p in cwd.iterdir()) == []


def test_unstable_bed_is_stopped_live_from_thermo(tmp_path):
    """A bed that blows up (a time step 20 x too coarse) is caught from LIGGGHTS'
    thermo lines while it runs: the process is killed in the settling run, long
    before the deck's end, and the run recorded unstable with the reason."""
    scene = Scene.preset("tiny").with_overrides(
        {"numerics.timestep": 4e-4, "numerics.check_timestep": False, "numerics.duration": 2.0}
    )
    with pytest.raises(UnstableRunError) as info:
        run_scene(
            scene, tmp_path / "r", engine="liggghts", progress=False, probe_forced_timestep=False
        )
    meta = RunDir.read_meta(tmp_path / "r")
    assert meta["status"] == "unstable" and info.value.reason in meta["reason"]
    total = meta["schedule"]["settle_steps"] + meta["schedule"]["production_steps"]
    assert 0 < meta["n_steps"] < total / 2
    log = (tmp_path / "r" / "engine.log").read_text()
    assert "Loop time" not in log  # killed inside its first run, not after it ended
