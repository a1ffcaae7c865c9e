"""The paper's scene itself (slow: about a minute of one core; `pytest -m slow`)."""

from __future__ import annotations

import pytest

from vibroseg.run.execute import run_scene
from vibroseg.scene.model import Scene

pytestmark = [pytest.mark.engine, pytest.mark.slow]


def test_k6_intruder_climbs_and_k3_does_not(tmp_path):
    """Fig. 3's two facts at the fast preset, one seed each: the k = 6 intruder climbs
    most of the bed within 8 s, the k = 3 one stays low. Thresholds from physics.md's
    prototype (k = 6 settles near 0.18 m within 6 s; k = 3 creeps ~0.03 m in 10 s) with
    margin for seed-to-seed noise: 0.08 m of climb for k = 6, at most 0.05 m for k = 3."""
    base = Scene.preset("fast").with_overrides({"numerics.duration": 8.0})
    big = run_scene(
        base.with_overrides({"particles.size_ratio": 6.0}), tmp_path / "k6", progress=False
    )
    small = run_scene(
        base.with_overrides({"particles.size_ratio": 3.0}), tmp_path / "k3", progress=False
    )
    rb, rs = big.meta["rise"], small.meta["rise"]
    assert rb["status"] == "rose" and rb["h_max"] - rb["h_start"] > 0.08
    assert rs["h_max"] - rs["h_start"] < 0.05
