"""The scene: Table 1 defaults, the conventions of physics.md, and validation."""

from __future__ import annotations

import math

import pytest

from vibroseg.errors import ConfigError
from vibroseg.scene.io import parse_assignment
from vibroseg.scene.model import Scene


def test_defaults_are_table1_mapped_as_physics_md():
    s = Scene()
    assert s.particles.n_small == 300 and s.particles.d_small == 0.01
    assert s.numerics.timestep == 1e-6
    # PFC springs in series: 1e7 and 1e7 -> 5e6; 1e7 and 2e11 -> ~1e7 (not 2e11)
    assert s.kn_particle == pytest.approx(5e6, rel=1e-12)
    assert s.kn_wall == pytest.approx(1e7 * 2e11 / (1e7 + 2e11), rel=1e-12)
    # zeta = 0.16 -> e = exp(-pi zeta / sqrt(1 - zeta^2)) ~ 0.601
    assert s.restitution == pytest.approx(0.6010, abs=1e-4)
    # disc masses: rho pi r^2 per metre of depth
    assert s.mass_small == pytest.approx(2500 * math.pi * 0.005**2, rel=1e-12)
    assert s.mass_large == pytest.approx(750 * math.pi * 0.03**2, rel=1e-12)
    # small-small contact: m_eff = 0.098 kg, t_c = pi sqrt(m_eff/k) ~ 4.4e-4 s
    assert s.contact_times()["small-small"] == pytest.approx(4.4e-4, rel=0.01)
    assert s.gamma == pytest.approx(24.4, rel=0.01)


def test_sphere_masses_and_direct_stiffness_are_options():
    s = Scene().with_overrides(
        {
            "particles.mass_model": "sphere",
            "contact.stiffness_rule": "direct",
            "numerics.timestep": 1e-8,
        }
    )
    assert s.mass_small == pytest.approx(2500 * 4 / 3 * math.pi * 0.005**3)
    assert s.kn_particle == 1e7 and s.kn_wall == 2e11


@pytest.mark.parametrize(
    "overrides, fragment",
    [
        ({"particles.size_ratio": 1.0}, "particles.size_ratio (k) must be > 1"),
        ({"particles.size_ratio": 0.5}, "must be > 1"),
        ({"particles.d_small": -0.01}, "particles.d_small must be a positive number"),
        ({"particles.density_large": 0}, "particles.density_large must be a positive"),
        ({"particles.n_small": 0}, "particles.n_small must be an integer >= 1"),
        ({"particles.mass_model": "cube"}, "particles.mass_model must be one of disc, sphere"),
        ({"numerics.timestep": 1e-4}, "numerics.timestep = 0.0001 s cannot resolve a contact"),
        ({"geometry.width": 0.05}, "geometry.width = 0.05 m is too narrow for the intruder"),
        ({"contact.damping_ratio": 1.2}, "contact.damping_ratio must be in [0, 1)"),
        ({"vibration.frequency": 0}, "vibration.frequency must be a positive number"),
        ({"numerics.seed": 0}, "numerics.seed must be an integer in [1, 2^31)"),
        ({"numerics.samples_per_cycle": 2.5}, "numerics.samples_per_cycle must be an integer"),
        ({"numerics.lid": True}, "unknown key 'numerics.lid'; valid keys of [numerics]:"),
        ({"grid.width": 1}, "unknown scene section 'grid'"),
        ({"geometry.lid": "yes"}, "geometry.lid must be true or false"),
    ],
)
def test_bad_values_name_the_parameter(overrides, fragment):
    with pytest.raises(ConfigError) as exc:
        Scene().with_overrides(overrides)
    assert fragment in str(exc.value)
    assert "\n" not in str(exc.value)


def test_timestep_check_can_be_lifted_for_stability_studies():
    s = Scene().with_overrides({"numerics.timestep": 1e-4, "numerics.check_timestep": False})
    assert s.steps_per_contact < 10


def test_timestep_limit_is_below_the_verlet_limit():
    s = Scene()
    assert s.max_timestep < s.stable_timestep


def test_toml_file_and_unknown_keys(tmp_path):
    good = tmp_path / "s.toml"
    good.write_text('[scene]\npreset = "fast"\n[scene.particles]\nsize_ratio = 4\n')
    s = Scene.from_toml(good)
    assert s.particles.size_ratio == 4.0 and s.numerics.timestep == 1e-5
    bad = tmp_path / "bad.toml"
    bad.write_text("[scene.particles]\nsize_ratoi = 4\n")
    with pytest.raises(ConfigError, match="unknown key 'particles.size_ratoi'"):
        Scene.from_toml(bad)
    broken = tmp_path / "broken.toml"
    broken.write_text("[scene.particles\n")
    with pytest.raises(ConfigError, match="malformed TOML"):
        Scene.from_toml(broken)
    with pytest.raises(ConfigError, match="TOML file not found"):
        Scene.from_toml(tmp_path / "missing.toml")


def test_parse_assignment_reads_toml_values():
    assert parse_assignment("numerics.timestep=2e-5") == ("numerics.timestep", 2e-5)
    assert parse_assignment("geometry.lid=false") == ("geometry.lid", False)
    assert parse_assignment("particles.mass_model=sphere") == ("particles.mass_model", "sphere")
    with pytest.raises(ConfigError, match="an override takes section.key=value"):
        parse_assignment("timestep")


def test_round_trip_and_hash():
    s = Scene.preset("tiny").with_overrides({"numerics.seed": 7})
    again = Scene.from_dict(s.to_dict())
    assert again == s and again.scene_hash() == s.scene_hash()
    assert s.with_overrides({"numerics.seed": 8}).scene_hash() != s.scene_hash()
    with pytest.raises(ConfigError, match="preset must be one of"):
        Scene.preset("huge")
