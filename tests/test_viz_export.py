"""vibroseg.viz.export and the engines' own dump (numerics.dump_every): the files are
read back with ASE's readers (an independent implementation of both formats) and
compared with samples.npz, on real tiny runs of both engines."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from ase.calculators.lammps import convert
from ase.io import read

from vibroseg.analysis.fields import particle_contact_stress
from vibroseg.analysis.stress import box_sums
from vibroseg.constants import DUMP_FILE
from vibroseg.engine.lammps_deck import render_lammps
from vibroseg.engine.liggghts_deck import render_liggghts
from vibroseg.errors import ConfigError
from vibroseg.run.execute import run_scene
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene
from vibroseg.viz.animate import snapshot_run
from vibroseg.viz.export import export_run

#: The files hold 12 significant digits: values agree to 1e-10 relative, plus an absolute
#: floor for values that are zero up to round-off (stresses of discs without contacts).
RTOL = 1e-10

needs_liggghts = pytest.mark.skipif(
    shutil.which("liggghts") is None, reason="liggghts not installed (apt-get install liggghts)"
)


@pytest.mark.engine
def test_extxyz_reads_back_with_ase(tiny_run, tmp_path: Path) -> None:
    s = tiny_run.samples
    out = export_run(tiny_run, "extxyz", out=tmp_path / "bed.extxyz", every=5)
    frames = read(out, index=":", format="extxyz")
    picked = np.arange(0, s["t"].size, 5)
    assert len(frames) == picked.size
    sc = tiny_run.scene
    for atoms, i in zip(frames, picked, strict=True):
        assert list(atoms.pbc) == [True, False, False]  # periodic in x only
        assert atoms.cell[0, 0] == pytest.approx(sc.geometry.width, rel=RTOL)
        np.testing.assert_allclose(atoms.positions[:, :2], s["x"][i], rtol=RTOL, atol=1e-15)
        np.testing.assert_array_equal(atoms.positions[:, 2], 0.0)
        np.testing.assert_allclose(atoms.arrays["velo"][:, :2], s["v"][i], rtol=RTOL, atol=1e-15)
        np.testing.assert_array_equal(atoms.arrays["id"], np.arange(1, s["radius"].size + 1))
        np.testing.assert_array_equal(atoms.arrays["kind"], s["kind"])
        np.testing.assert_allclose(atoms.arrays["radius"], s["radius"], rtol=RTOL)
        np.testing.assert_allclose(atoms.get_masses(), s["mass"], rtol=RTOL)
        np.testing.assert_allclose(
            atoms.arrays["contact_stress"], particle_contact_stress(s, i), rtol=RTOL, atol=1e-6
        )
        assert atoms.info["Time"] == pytest.approx(s["t"][i], rel=RTOL, abs=1e-15)
        assert atoms.info["step"] == s["step"][i]


@pytest.mark.engine
def test_lammps_dump_reads_back_with_ase(tiny_run, tmp_path: Path) -> None:
    s = tiny_run.samples
    out = export_run(tiny_run, "lammps-dump", out=tmp_path / "bed.lammpstrj", every=7)
    frames = read(out, index=":", format="lammps-dump-text", units="si")
    picked = np.arange(0, s["t"].size, 7)
    assert len(frames) == picked.size
    to_m = convert(1.0, "distance", "ASE", "si")
    to_ms = convert(1.0, "velocity", "ASE", "si")
    types = np.where(s["kind"] == 0, 2, 1)
    for atoms, i in zip(frames, picked, strict=True):
        assert atoms.info["timestep"] == s["step"][i]
        assert list(atoms.pbc) == [True, False, True]  # LAMMPS' 2D box: z periodic
        np.testing.assert_allclose(atoms.positions[:, :2] * to_m, s["x"][i], rtol=RTOL, atol=1e-15)
        v = atoms.get_velocities()[:, :2] * to_ms
        np.testing.assert_allclose(v, s["v"][i], rtol=RTOL, atol=1e-15)
        np.testing.assert_array_equal(atoms.arrays["type"], types)
        sig = np.column_stack([atoms.arrays[f"d_s{c}"] for c in ("xx", "yy", "xy")])
        np.testing.assert_allclose(sig, particle_contact_stress(s, i), rtol=RTOL, atol=1e-6)
    # ASE's dump reader drops radius and mass: read those two columns with numpy
    lines = out.read_text().splitlines()
    header = lines.index("ITEM: ATOMS id type radius x y z vx vy vz mass d_sxx d_syy d_sxy")
    block = np.loadtxt(lines[header + 1 : header + 1 + s["radius"].size])
    np.testing.assert_allclose(block[:, 2], s["radius"], rtol=RTOL)
    np.testing.assert_allclose(block[:, 9], s["mass"], rtol=RTOL)


@pytest.mark.engine
def test_particle_stress_sums_to_the_bed_collisional_sum(tiny_run) -> None:
    """sum_i sigma_i pi r_i^2 = sum over contacts of f (x) b (pairs and walls): each
    pair's f (x) b is shared half and half, so nothing is lost or counted twice."""
    s = tiny_run.samples
    area = np.pi * s["radius"] ** 2
    pair_fb, _ = box_sums(s)
    for i in (0, s["t"].size // 2, s["t"].size - 1):
        total = (particle_contact_stress(s, i) * area[:, None]).sum(axis=0)
        lo, hi = s["c_ptr"][i], s["c_ptr"][i + 1]
        wall = s["c_j"][lo:hi] < 0
        f, b = s["c_f"][lo:hi][wall], s["c_b"][lo:hi][wall]
        wall_fb = np.array([(f[:, 0] * b[:, 0]).sum(), (f[:, 1] * b[:, 1]).sum()])
        # round-off of sums of ~100 terms of similar size
        np.testing.assert_allclose(total[:2], pair_fb[i, :2] + wall_fb, rtol=1e-9, atol=1e-12)


@pytest.mark.engine
def test_bad_input_leaves_nothing(tiny_run, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="every"):
        export_run(tiny_run, "extxyz", out=tmp_path / "a.extxyz", every=0)
    with pytest.raises(ConfigError, match="fmt"):
        export_run(tiny_run, "pdb", out=tmp_path / "a.pdb")
    with pytest.raises(ConfigError, match="out"):
        export_run(tiny_run, "extxyz", out=tmp_path / "a.lammpstrj")
    broken = tmp_path / "broken"
    shutil.copytree(tiny_run.path, broken)
    (broken / RunDir.SAMPLES_FILE).unlink()  # a run whose samples never landed
    with pytest.raises(ConfigError, match="not complete"):
        export_run(broken, "extxyz", out=tmp_path / "b.extxyz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken"]


def _dump_scene() -> Scene:
    return Scene.preset("tiny").with_overrides(
        {"numerics.duration": 0.1, "numerics.dump_every": 250}
    )


def test_dump_switch_off_renders_nothing_and_keeps_the_identity() -> None:
    off = Scene.preset("tiny")
    assert "dump_every" not in off.to_dict()["numerics"]
    assert "trajectory" not in render_lammps(off).text
    assert "trajectory" not in render_liggghts(off).text
    on = _dump_scene()
    assert on.scene_hash() != on.with_overrides({"numerics.dump_every": 0}).scene_hash()
    assert f"custom 250 {DUMP_FILE} id type radius x y z vx vy vz" in render_lammps(on).text
    with pytest.raises(ConfigError, match="dump_every"):
        off.with_overrides({"numerics.dump_every": -1})


def _check_engine_dump(run: RunDir) -> None:
    """The engine's dump holds a frame every dump_every steps from step 0; a frame at a
    sample step equals that sample (the dump's 10 significant digits: rtol 1e-9)."""
    frames = read(run.path / DUMP_FILE, index=":", format="lammps-dump-text", units="si")
    s = run.samples
    every = run.scene.numerics.dump_every
    steps = np.array([a.info["timestep"] for a in frames])
    np.testing.assert_array_equal(steps, np.arange(steps.size) * every)
    assert steps[-1] + every > s["step"][-1]
    to_m = convert(1.0, "distance", "ASE", "si")
    to_ms = convert(1.0, "velocity", "ASE", "si")
    common = np.intersect1d(steps, s["step"])
    assert common.size >= 1  # step 0 at least
    for step in common:
        atoms = frames[int(np.flatnonzero(steps == step)[0])]
        i = int(np.flatnonzero(s["step"] == step)[0])
        np.testing.assert_allclose(atoms.positions[:, :2] * to_m, s["x"][i], rtol=1e-9, atol=1e-12)
        v = atoms.get_velocities()[:, :2] * to_ms
        np.testing.assert_allclose(v, s["v"][i], rtol=1e-9, atol=1e-12)


@pytest.mark.engine
def test_lammps_writes_its_own_dump(tmp_path: Path) -> None:
    _check_engine_dump(run_scene(_dump_scene(), tmp_path / "run", progress=False))


@pytest.mark.engine
@pytest.mark.liggghts
@needs_liggghts
def test_liggghts_writes_its_own_dump_and_its_run_exports(tmp_path: Path) -> None:
    """The same run-directory contract: the viz stage reads a LIGGGHTS run as it reads
    a LAMMPS one."""
    run = run_scene(_dump_scene(), tmp_path / "run", engine="liggghts", progress=False)
    _check_engine_dump(run)
    frames = read(export_run(run, "extxyz", out=tmp_path / "lig.extxyz"), index=":")
    assert len(frames) == run.samples["t"].size
    np.testing.assert_allclose(frames[-1].positions[:, :2], run.samples["x"][-1], rtol=RTOL)
    png = snapshot_run(run, [0.0, 0.05], tmp_path / "lig.png")
    assert png.stat().st_size > 0
