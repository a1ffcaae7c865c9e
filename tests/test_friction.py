"""Friction as a scene value end to end: the tangential history model with rotation
integrated, the Coulomb bound on every sampled contact force, the restitution per pair
type unchanged, and friction 0 rendering the frictionless deck."""

from __future__ import annotations

import numpy as np
import pytest

from vibroseg.analysis.stress import box_sums
from vibroseg.constants import WALL_FLOOR
from vibroseg.engine.lammps_deck import render_collision, render_lammps
from vibroseg.run.execute import run_scene
from vibroseg.scene.model import Scene
from vibroseg.studies.collision import PAIR_TYPES, restitution

MU = 0.5
#: Relative slack on |F_t| <= mu |F_n|: LAMMPS caps the tangential force at exactly
#: mu |F_n| (rescaling the history spring), so a sliding contact sits on the bound up to
#: the rounding of a few multiplications (~1e-15 relative); 1e-9 leaves ample room.
COULOMB_RTOL = 1e-9


def frictional(**more) -> Scene:
    return Scene.preset("tiny").with_overrides({"contact.friction": MU, **more})


def test_friction_zero_renders_the_frictionless_deck():
    base = Scene.preset("tiny")
    zero = base.with_overrides({"contact.friction": 0.0})
    assert render_lammps(zero).text == render_lammps(base).text
    assert "tangential linear_nohistory" in render_lammps(base).text
    assert render_collision(zero, data_file="c.data", steps=10, wall=True) == render_collision(
        base, data_file="c.data", steps=10, wall=True
    )


def test_friction_renders_history_model_and_rotation():
    text = render_lammps(frictional()).text
    contacts = [
        ln
        for ln in text.splitlines()
        if ln.startswith(("pair_coeff", "fix")) and ("pair_coeff" in ln or "wall/gran" in ln)
    ]
    assert len(contacts) >= 3  # the pairs, the floor, the lid
    assert all("tangential linear_history" in ln and f" {MU!r}" in ln for ln in contacts)
    assert "fix             integrate all nve/sphere disc" in text
    assert "nve\n" not in text.replace("nve/sphere disc\n", "")
    assert "tangential linear_history" in render_collision(
        frictional(), data_file="c.data", steps=10, wall=True
    )


def _split(f: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normal and tangential magnitudes of forces ``f`` along the branch vectors ``b``."""
    n = b / np.linalg.norm(b, axis=1)[:, None]
    fn = np.einsum("ij,ij->i", f, n)
    ft = f - fn[:, None] * n
    return np.abs(fn), np.linalg.norm(ft, axis=1)


@pytest.mark.engine
def test_frictional_bed_obeys_the_coulomb_bound(tmp_path):
    """A vibrated frictional tiny bed: every sampled wall and pair contact force has
    |F_t| <= mu |F_n|, and friction acts (some contacts carry a tangential force, some
    slide on the bound)."""
    run = run_scene(frictional(), tmp_path / "run", progress=False)
    s = run.samples
    assert run.meta["status"] == "complete"
    wall = s["c_j"] < 0
    floor = s["c_j"] == WALL_FLOOR
    assert floor.sum() > 5  # the bed lands on the floor in some of the 48 samples
    # floor contacts: the normal is y, so the wall fix's (fx, fy) splits by component
    fn_w, ft_w = np.abs(s["c_f"][floor, 1]), np.abs(s["c_f"][floor, 0])
    assert np.all(ft_w <= MU * fn_w * (1 + COULOMB_RTOL) + 1e-12)
    fn_p, ft_p = _split(s["c_f"][~wall], s["c_b"][~wall])
    assert np.all(ft_p <= MU * fn_p * (1 + COULOMB_RTOL) + 1e-12)
    ratio = np.concatenate([ft_w / np.maximum(fn_w, 1e-30), ft_p / np.maximum(fn_p, 1e-30)])
    assert (ratio > 0.01).mean() > 0.1  # friction acts on many contacts ...
    assert (ratio > MU * (1 - 1e-6)).any()  # ... and some slide on the bound


@pytest.mark.engine
@pytest.mark.parametrize("pair", PAIR_TYPES)
def test_restitution_per_pair_type_with_friction(pair):
    """Head-on collisions carry no tangential motion: the frictional contact model
    keeps the restitution of the damping ratio (same 2e-3 as the frictionless check in
    test_studies_collision.py)."""
    base = frictional()
    scene = base.with_overrides({"numerics.timestep": base.contact_times()[pair] / 400})
    assert restitution(scene, pair) == pytest.approx(scene.restitution, rel=2e-3)


@pytest.mark.engine
def test_frictional_pair_forces_sum_to_lammps_virial(tmp_path):
    """The sampled pair forces include the tangential part: their box sum of f (x) b equals
    LAMMPS' own stress/atom virial (which includes every force), as in the frictionless
    check of test_analysis_engine.py (same 1e-9 of the largest value, for round-off)."""
    scene = frictional(**{"numerics.resync_forces": True, "numerics.duration": 0.1})
    s = run_scene(scene, tmp_path / "resync", progress=False).samples
    pair_fb, _ = box_sums(s)
    eng = s["engine_stress"]
    scale = np.abs(eng).max()
    np.testing.assert_allclose(pair_fb[:, :2], -eng[:, :2], rtol=0, atol=1e-9 * scale)
    # a tangential force makes f (x) b asymmetric: LAMMPS' xy is sum b_x f_y, the
    # analysis' the symmetric part; compare like with like
    pair = s["c_j"] >= 0
    sample = np.repeat(np.arange(s["t"].size), np.diff(s["c_ptr"]))[pair]
    bx_fy = np.bincount(
        sample, weights=s["c_b"][pair, 0] * s["c_f"][pair, 1], minlength=s["t"].size
    )
    np.testing.assert_allclose(bx_fy, -eng[:, 2], rtol=0, atol=1e-9 * scale)
    assert np.abs(pair_fb[:, 2] - bx_fy).max() > 1e-6 * scale  # friction made it asymmetric
