"""A few cells of the stability map on the tiny bed (real engine, a few seconds).

A resolved step completes and passes the independent check; a step beyond the
Verlet limit is caught (unstable in meta.json, no samples.npz, never a result);
the scene refuses an unresolved step unless check_timestep is off.
"""

from __future__ import annotations

import json
import math

import pytest

from vibroseg.campaign import packaged as campaigns
from vibroseg.constants import META_FILE, SAMPLES_FILE
from vibroseg.errors import ConfigError, RunIncompleteError, UnstableRunError
from vibroseg.run.execute import run_scene
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene
from vibroseg.studies.stability_checks import (
    BEYOND_VERLET,
    RESOLVED,
    SANE,
    UNDER_RESOLVED,
    predicted_regime,
    two_body_restitution,
)
from vibroseg.studies.stability_map import BedSpec, load_stability_campaign, run_cell

pytestmark = pytest.mark.engine

TINY = BedSpec(
    name="tiny",
    preset="tiny",
    duration=0.1,
    settle_time=0.15,
    dt_over_tc=(0.05, 1.3),
    stiffness_scale=(1.0,),
)


def test_regimes_follow_the_contact_time() -> None:
    assert predicted_regime(TINY.scene(0.05, 1.0)) == RESOLVED
    assert predicted_regime(TINY.scene(0.3, 1.0)) == UNDER_RESOLVED
    assert predicted_regime(TINY.scene(2 / math.pi, 1.0)) == BEYOND_VERLET
    soft = TINY.scene(0.05, 0.1)  # same resolution, softer contact: a 3.2x longer step
    assert soft.numerics.timestep == pytest.approx(
        math.sqrt(10) * TINY.scene(0.05, 1.0).numerics.timestep
    )


def test_resolved_cell_completes_and_is_sane(tmp_path) -> None:
    cell = run_cell(TINY, 0.05, 1.0, tmp_path / "run")
    assert cell.status == "complete" and cell.verdict == SANE and not cell.detector_miss
    assert abs(cell.e_small_small - cell.e_target) / cell.e_target < 0.01
    assert 0 < cell.overlap_from_positions < 0.1
    assert RunDir(tmp_path / "run").is_complete


def test_step_beyond_the_verlet_limit_is_caught_and_never_a_result(tmp_path) -> None:
    scene = TINY.scene(1.3, 1.0)
    out = tmp_path / "run"
    with pytest.raises(UnstableRunError):
        run_scene(scene, out, progress=False)
    meta = json.loads((out / META_FILE).read_text())
    assert meta["status"] == "unstable" and meta["instability"]["reason"]
    assert not (out / SAMPLES_FILE).exists()
    with pytest.raises(RunIncompleteError):
        RunDir(out)


def test_two_body_restitution_breaks_down_past_the_verlet_limit() -> None:
    resolved = TINY.scene(0.05, 1.0)
    e = two_body_restitution(resolved, "wall")
    assert e == pytest.approx(resolved.restitution, rel=0.01)
    assert two_body_restitution(TINY.scene(1.0, 1.0), "small") > 1.0  # gains energy


def test_scene_refuses_an_unresolved_time_step() -> None:
    tc = Scene.preset("tiny").contact_time_min
    with pytest.raises(ConfigError) as info:
        Scene.preset("tiny").with_overrides({"numerics.timestep": 0.3 * tc})
    message = str(info.value)
    assert "numerics.timestep" in message and "\n" not in message
    Scene.preset("tiny").with_overrides(
        {"numerics.timestep": 0.3 * tc, "numerics.check_timestep": False}
    )


def test_the_campaign_file_loads() -> None:
    beds = load_stability_campaign(campaigns.find("stability"))
    assert [b.name for b in beds] == ["tiny", "paper"]
    assert min(beds[0].dt_over_tc) < 0.1 < 2 / math.pi < max(beds[0].dt_over_tc)


@pytest.mark.engine
@pytest.mark.parametrize("scale", [1.0, 3.0])
def test_former_detector_misses_are_caught(tmp_path, scale):
    """The map's misses under the old 10x speed limit: tiny bed at dt = 0.45 t_c heats
    up (bed kinetic energy 4.5x and 11.9x 1/2 M v_floor^2) without losing a particle.
    The 3x speed limit and the 4x bed-energy limit must both stop such runs."""
    base = Scene.preset("tiny").with_overrides(
        {
            "contact.stiffness_scale": scale,
            "numerics.check_timestep": False,
            "numerics.settle_time": 0.3,
            "numerics.duration": 0.5,
        }
    )
    scene = base.with_overrides({"numerics.timestep": 0.45 * base.contact_time_min})
    with pytest.raises(UnstableRunError) as exc:
        run_scene(scene, tmp_path / "miss", progress=False)
    assert exc.value.reason == "runaway_energy"
    assert not (tmp_path / "miss" / SAMPLES_FILE).exists()


@pytest.mark.engine
def test_last_map_miss_is_caught_by_the_half_step_probe(tmp_path):
    """The map's last miss: the paper bed at dt = 0.4 t_c, stiffness x 10 heats to 2.5x
    the resolved bed's energy with no fast particle. A forced step is rerun at half the
    step over its first cycles; the energies differ by 2.2x, beyond the 1.5 allowed
    (sane forced cells: 0.97-1.13)."""
    base = Scene().with_overrides(
        {
            "particles.size_ratio": 6.0,
            "contact.stiffness_scale": 10.0,
            "numerics.check_timestep": False,
            "numerics.settle_time": 0.4,
            "numerics.duration": 0.3,
        }
    )
    scene = base.with_overrides({"numerics.timestep": 0.4 * base.contact_time_min})
    with pytest.raises(UnstableRunError) as exc:
        run_scene(scene, tmp_path / "miss", progress=False)
    assert exc.value.reason == "forced_timestep"
    assert not (tmp_path / "miss" / SAMPLES_FILE).exists()


@pytest.mark.engine
def test_sane_forced_step_passes_the_probe(tmp_path):
    base = Scene.preset("tiny").with_overrides({"numerics.check_timestep": False})
    scene = base.with_overrides({"numerics.timestep": 0.2 * base.contact_time_min})
    run = run_scene(scene, tmp_path / "ok", progress=False)
    probe = run.meta["timestep_probe"]
    assert probe["ke_ratio"] == pytest.approx(1.0, abs=0.33)  # sane forced cells: 0.97-1.13
    assert probe["half_step"] == scene.numerics.timestep / 2
