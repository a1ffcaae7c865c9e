"""Rendered LAMMPS decks: golden files, strict templates, the schedule."""

from __future__ import annotations

import sys
from pathlib import Path

import jinja2
import numpy as np
import pytest

from vibroseg.engine.decks import jinja_environment
from vibroseg.engine.lammps_deck import render_lammps
from vibroseg.scene.model import Scene
from vibroseg.scene.schedule import Schedule

GOLDEN = Path(__file__).parent / "golden"
CASES = {
    "tiny.lmp": lambda: Scene.preset("tiny"),
    "paper_k6.lmp": lambda: Scene().with_overrides({"particles.size_ratio": 6.0}),
}


def _without_version(text: str) -> str:
    # the first line names the vibroseg version; everything else must match exactly
    return "\n".join(text.splitlines()[1:])


@pytest.mark.parametrize("name", sorted(CASES))
def test_rendered_deck_matches_golden_file(name):
    expected = (GOLDEN / name).read_text()
    got = render_lammps(CASES[name]()).text
    assert _without_version(got) == _without_version(expected)


def test_paper_deck_uses_the_conventions():
    text = render_lammps(Scene().with_overrides({"particles.size_ratio": 6.0})).text
    assert (
        "pair_coeff      * * hooke 5000000.0 0.6009671321394048 damping coeff_restitution" in text
    )
    assert "wall/gran granular hooke 9999500.02499875" in text  # 1e7 and 2e11 in series
    assert "density/disc 2500.0" in text and "density/disc 750.0" in text
    assert "damping/cundall 0.056 0.056" in text
    assert "wiggle y 0.0068 0.03350083752093802" in text
    assert "fix             integrate all nve\n" in text  # no rotation without friction
    # Cundall damping is defined after the floor both times, so it sees the wall force
    for stage in text.split("stage: settle"):
        assert stage.index("fix             floor") < stage.index("fix             cundall")


def test_options_change_the_deck():
    s = Scene.preset("tiny").with_overrides(
        {
            "particles.mass_model": "sphere",
            "geometry.side_walls": True,
            "geometry.lid": False,
            "contact.friction": 0.5,
            "damping.cundall": 0.0,
            "numerics.timestep": 2e-6,
        }
    )
    text = render_lammps(s).text
    assert "set             type 1 density 2500.0" in text
    assert "boundary        f fm p" in text and "xplane 0.0 0.08" in text
    assert "yplane NULL" not in text
    assert "tangential linear_history" in text and "nve/sphere disc" in text
    assert "damping/cundall" not in text


def test_still_floor_has_no_wiggle():
    text = render_lammps(Scene.preset("tiny").with_overrides({"vibration.amplitude": 0.0})).text
    assert "wiggle" not in text


def test_undefined_template_variable_is_an_error():
    env = jinja_environment()
    with pytest.raises(jinja2.UndefinedError):
        env.from_string("timestep {{ not_defined }}").render()


def test_schedule_samples_whole_cycles():
    s = Scene.preset("tiny").with_overrides({"numerics.samples_per_cycle": 8})
    sch = Schedule.for_scene(s)
    assert sch.production_steps == round(0.2 / 2e-5)
    times = sch.sample_steps * 2e-5
    # eight samples per period, each within half a step of its phase
    expected = np.arange(times.size) * s.period / 8
    assert np.all(np.abs(times - expected) <= 1e-5 + 1e-12)
    assert times.size == int(0.2 * 29.85 * 8) + 1


if __name__ == "__main__" and "--regenerate" in sys.argv:
    for name, make in CASES.items():
        (GOLDEN / name).write_text(render_lammps(make()).text)
        print("wrote", GOLDEN / name)


def test_limit_damping_reaches_pair_and_walls():
    text = render_lammps(Scene.preset("tiny").with_overrides({"contact.limit_damping": True})).text
    assert text.count("limit_damping") == 1 + 2 * 2  # pair; floor and lid, in both stages
