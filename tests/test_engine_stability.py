"""The bed-energy limit of the instability checks (vibroseg.engine.stability) at gentle
and at strong shaking: the thermo check the engines run every few hundred steps; and the
speed limit under light and heavy intruders: the per-sample check."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vibroseg.constants import GRAVITY
from vibroseg.engine.stability import (
    ENERGY_LIMIT_FACTOR,
    SPEED_LIMIT_FACTOR,
    check_sample,
    check_thermo,
    energy_scale,
    limits,
    pinch_speed,
    speed_limit,
)
from vibroseg.errors import UnstableRunError
from vibroseg.scene.model import Scene

M = 2.0  # total bed mass [kg]; the checks scale with it


def _check(scene: Scene, ke: float) -> None:
    n = scene.particles.n_small + scene.particles.n_large
    check_thermo(scene, t=1.0, n_expected=n, n_atoms=n, ke=ke, total_mass=M)


def test_gentle_shaking_uses_the_one_diameter_drop():
    # Gamma = 1.5 at the paper's 29.85 Hz: v_floor^2 is ~1/30 of 2 g d, so the scale is
    # the bed dropped by one small diameter, and a bed moving at a mean speed of
    # 0.3 m/s (10 x its floor's energy, what a settling k = 8 intruder gave) is sane
    f = Scene.preset("paper").vibration.frequency
    amplitude = 1.5 * GRAVITY / (2 * math.pi * f) ** 2  # Gamma = A (2 pi f)^2 / g = 1.5
    scene = Scene.preset("paper").with_overrides({"vibration.amplitude": amplitude})
    d = scene.particles.d_small
    assert scene.floor_peak_speed**2 < 2 * GRAVITY * d / 10
    assert energy_scale(scene, M) == pytest.approx(0.5 * M * 2 * GRAVITY * d, rel=1e-12)
    floor_ke = 0.5 * M * scene.floor_peak_speed**2
    _check(scene, 10 * floor_ke)  # no error: far below 4 x the drop's energy
    with pytest.raises(UnstableRunError, match="2 g d"):
        _check(scene, 1.01 * ENERGY_LIMIT_FACTOR * energy_scale(scene, M))


def test_strong_shaking_keeps_the_floor_scale():
    # the paper's Gamma = 24.4: v_floor^2 = 8 x 2 g d, the scale is the floor's as before
    scene = Scene.preset("paper")
    v2 = scene.floor_peak_speed**2
    assert v2 > 2 * GRAVITY * scene.particles.d_small
    assert energy_scale(scene, M) == pytest.approx(0.5 * M * v2, rel=1e-12)
    _check(scene, 0.99 * ENERGY_LIMIT_FACTOR * 0.5 * M * v2)
    with pytest.raises(UnstableRunError) as err:
        _check(scene, 1.01 * ENERGY_LIMIT_FACTOR * 0.5 * M * v2)
    assert err.value.reason == "runaway_energy"


def _bed_with_one_fast_disc(scene: Scene, speed: float) -> dict:
    """A still bed of the scene's particle count and masses, with one small disc moving
    at ``speed``; no contacts (the speed and energy checks only)."""
    n = scene.particles.n_small + scene.particles.n_large
    d = scene.particles.d_small
    cols = int(scene.geometry.width / d) - 1
    x = np.column_stack([(np.arange(n) % cols + 1) * d, (np.arange(n) // cols + 1) * d])
    v = np.zeros((n, 2))
    v[1, 0] = speed
    mass = np.full(n, scene.mass_small)
    mass[0] = scene.mass_large
    radius = np.full(n, d / 2)
    radius[0] = scene.d_large / 2
    x[0] = (scene.geometry.width / 2, scene.geometry.height - scene.d_large)
    return dict(
        x=x,
        v=v,
        radius=radius,
        mass=mass,
        c_i=np.zeros(0, int),
        c_j=np.zeros(0, int),
        c_f=np.zeros((0, 2)),
        c_b=np.zeros((0, 2)),
    )


def test_speed_limit_takes_the_larger_of_its_scales():
    paper = Scene.preset("paper")
    free_fall = math.sqrt(2 * GRAVITY * paper.geometry.height)
    # without an intruder: the free fall from the lid (3.4 m/s) beats the floor (1.28)
    bare = paper.with_overrides({"particles.n_large": 0})
    assert pinch_speed(bare) == 0.0
    assert speed_limit(bare) == pytest.approx(SPEED_LIMIT_FACTOR * free_fall, rel=1e-12)
    # the paper's intruder (M/m = 0.3 x 36 = 10.8): the pinch scale, 4.2 m/s, is larger
    pinch = paper.floor_peak_speed * math.sqrt(paper.mass_large / paper.mass_small)
    assert pinch == pytest.approx(paper.floor_peak_speed * math.sqrt(0.3 * 36), rel=1e-12)
    assert pinch > free_fall
    assert speed_limit(paper) == pytest.approx(SPEED_LIMIT_FACTOR * pinch, rel=1e-12)
    # ten times denser: the scale grows as sqrt(M_large)
    heavy = paper.with_overrides({"particles.density_large": 7500.0})
    assert pinch_speed(heavy) / pinch_speed(paper) == pytest.approx(math.sqrt(10), rel=1e-12)


def test_a_pinched_disc_is_a_runaway_only_under_a_light_intruder():
    # 14.8 m/s: the fastest disc of the density study's runs the old limit (10.3 m/s)
    # stopped, at rho_large = 7500 kg/m^3 (docs/results/density/). Under such an
    # intruder the pinch scale is 13.3 m/s and the limit 39.8 m/s: the run goes on.
    # Under the paper's 750 kg/m^3 intruder (limit 12.6 m/s) the same disc stops it.
    heavy = Scene.preset("paper").with_overrides({"particles.density_large": 7500.0})
    light = Scene.preset("paper")
    n = light.particles.n_small + 1
    for scene in (heavy, light):
        state = _bed_with_one_fast_disc(scene, 14.8)
        ke = 0.5 * float(state["mass"] @ (state["v"] ** 2).sum(axis=1))
        assert ke < ENERGY_LIMIT_FACTOR * energy_scale(scene, float(state["mass"].sum()))
    check_sample(heavy, t=1.0, n_expected=n, floor_y=0.0, **_bed_with_one_fast_disc(heavy, 14.8))
    with pytest.raises(UnstableRunError, match="beyond the limit of 12.6 m/s"):
        check_sample(
            light, t=1.0, n_expected=n, floor_y=0.0, **_bed_with_one_fast_disc(light, 14.8)
        )
    # and a heavy intruder does not switch the check off: 1.01 x its limit still stops it
    with pytest.raises(UnstableRunError, match="beyond the limit of 39.8 m/s"):
        check_sample(
            heavy,
            t=1.0,
            n_expected=n,
            floor_y=0.0,
            **_bed_with_one_fast_disc(heavy, 1.01 * speed_limit(heavy)),
        )


def test_the_limits_are_what_the_checks_apply():
    # meta.json records them (vibroseg.run.execute): each must be the value the checks use
    scene = Scene.preset("paper").with_overrides({"particles.density_large": 7500.0})
    lim = limits(scene)
    p = scene.particles
    total = p.n_small * scene.mass_small + scene.mass_large
    assert lim["speed_limit"] == speed_limit(scene)
    assert lim["pinch_speed"] == pinch_speed(scene)
    assert lim["energy_limit"] == pytest.approx(
        ENERGY_LIMIT_FACTOR * 0.5 * total * scene.floor_peak_speed**2, rel=1e-12
    )
    assert lim["max_overlap"] == scene.numerics.max_overlap
