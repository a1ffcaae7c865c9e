"""``particles.intruder_start``: the intruder on the floor (default) or on top of the bed."""

from __future__ import annotations

import hashlib
import math
import subprocess
import sys

import numpy as np
import pytest

from vibroseg.campaign import read_summary
from vibroseg.campaign.axes import apply, parse_vary, tag
from vibroseg.errors import ConfigError
from vibroseg.rundir import RunDir
from vibroseg.scene.initial import make_initial_state
from vibroseg.scene.model import Scene

VIBROSEG = [sys.executable, "-c", "from vibroseg.cli import main; main()"]
TOP = {"particles.intruder_start": "top"}


def _digest(st) -> str:
    h = hashlib.sha256()
    for a in (st.kind, st.diameter, st.density, st.x, st.y):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def _gaps(st, scene: Scene) -> np.ndarray:
    r = st.diameter / 2
    dx = st.x[:, None] - st.x[None, :]
    if not scene.geometry.side_walls:
        dx -= scene.geometry.width * np.round(dx / scene.geometry.width)
    gap = np.hypot(dx, st.y[:, None] - st.y[None, :]) - (r[:, None] + r[None, :])
    np.fill_diagonal(gap, np.inf)
    return gap


#: sha256 of the floor placement's arrays, taken from the code before the option
#: existed (commit 5ad5dfc): "floor" must stay bit-identical.
FLOOR_DIGESTS = [
    (Scene.preset("tiny"), "5f842fe855898bb6"),
    (Scene().with_overrides({"particles.size_ratio": 6.0}), "7d22ca9378b9e1d8"),
    (Scene().with_overrides({"geometry.side_walls": True}), "f36a0eb5d36c0847"),
]


@pytest.mark.parametrize(("scene", "digest"), FLOOR_DIGESTS)
def test_floor_is_the_placement_of_before(scene, digest):
    assert _digest(make_initial_state(scene)) == digest
    explicit = scene.with_overrides({"particles.intruder_start": "floor"})
    assert _digest(make_initial_state(explicit)) == digest


@pytest.mark.parametrize(("scene", "_digest_unused"), FLOOR_DIGESTS)
def test_top_puts_the_intruder_above_the_unholed_bed(scene, _digest_unused):
    s = scene.with_overrides(TOP)
    st = make_initial_state(s)
    bare = make_initial_state(s.with_overrides({"particles.n_large": 0}))
    g, d = s.geometry, s.particles.d_small
    assert st.kind[0] == 0 and (st.kind[1:] == 1).all() and st.n == bare.n + 1
    # the small discs are exactly the no-intruder placement (no hole)
    assert np.array_equal(st.x[1:], bare.x) and np.array_equal(st.y[1:], bare.y)
    # the intruder: centred in x, one small radius + the lattice gap above the top row
    gap = 0.15 * d
    assert st.x[0] == g.width / 2
    assert st.y[0] == pytest.approx(bare.y.max() + d / 2 + gap + s.d_large / 2, abs=1e-15)
    assert (st.y[0] - st.diameter[0] / 2 > bare.y + d / 2).all()  # above every small disc
    assert _gaps(st, s).min() > 0  # no pair overlaps
    r = st.diameter / 2
    assert (st.y - r > st.floor_y).all() and (st.y + r < g.height).all()
    if g.side_walls:
        assert (st.x - r > 0).all() and (st.x + r < g.width).all()


def test_top_that_does_not_fit_names_the_height():
    s = Scene.preset("tiny").with_overrides({**TOP, "geometry.height": 0.09})
    with pytest.raises(ConfigError, match=r"geometry\.height = 0\.09 m has no room") as exc:
        make_initial_state(s)
    assert "particles.intruder_start" in str(exc.value) and "at least 0.096956 m" in str(exc.value)
    # the height it asks for is enough (rounded up to a micrometre), and the same bed fits
    # with the intruder on the floor
    make_initial_state(s.with_overrides({"geometry.height": 0.096956}))
    make_initial_state(s.with_overrides({"particles.intruder_start": "floor"}))


def test_bad_value_is_refused_in_one_line():
    with pytest.raises(ConfigError) as exc:
        Scene().with_overrides({"particles.intruder_start": "side"})
    assert str(exc.value) == "particles.intruder_start must be one of floor, top; got 'side'"


def test_bad_value_from_the_cli_exits_2_and_writes_nothing(tmp_path):
    out = tmp_path / "run"
    cmd = [*VIBROSEG, "run", "--preset", "tiny", "--set", "particles.intruder_start=side"]
    p = subprocess.run([*cmd, "--out", str(out)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and not out.exists()
    assert p.stderr.strip().splitlines() == [
        "vibroseg: error: particles.intruder_start must be one of floor, top; got 'side'"
    ]


def test_to_dict_omits_floor_and_records_top():
    base = Scene.preset("tiny")
    floor = base.with_overrides({"particles.intruder_start": "floor"})
    assert "intruder_start" not in floor.to_dict()["particles"]
    assert floor.scene_hash() == base.scene_hash()
    top = base.with_overrides(TOP)
    assert top.to_dict()["particles"]["intruder_start"] == "top"
    assert top.scene_hash() != base.scene_hash()
    assert Scene.from_dict(top.to_dict()) == top and Scene.from_dict(floor.to_dict()) == floor


@pytest.mark.parametrize(
    "given", [["particles.intruder_start=top"], {"particles.intruder_start": ["top"]}]
)
def test_a_campaign_axis_takes_the_string(given):
    axes = parse_vary(given)
    assert axes == {"particles.intruder_start": ("top",)}
    scene, recorded = apply(Scene.preset("tiny"), {"particles.intruder_start": "top"})
    assert scene.particles.intruder_start == "top" and recorded == {
        "particles.intruder_start": "top"
    }
    assert tag(recorded, axes) == "intruder_starttop"
    with pytest.raises(ConfigError, match="intruder_start = side is refused"):
        apply(Scene.preset("tiny"), {"particles.intruder_start": "side"})


@pytest.mark.engine
def test_a_dense_intruder_on_top_sinks_into_the_tiny_bed(tmp_path):
    """One real tiny run from a campaign TOML whose axis is the start: a 10x dense
    intruder placed on top of the bed. The run completes, its summary row and meta.json
    carry the value, and the intruder has sunk into the bed by the end of settling."""
    camp = tmp_path / "sink.toml"
    camp.write_text(
        '[campaign]\nk = [3.0]\nseeds = 1\n\n[campaign.vary]\n"particles.intruder_start" = ["top"]\n\n'
        '[scene]\npreset = "tiny"\n\n[scene.particles]\ndensity_large = 25000.0\n\n'
        "[scene.numerics]\nduration = 0.6\n"
    )
    out = tmp_path / "camp"
    cmd = [*VIBROSEG, "sweep", "--campaign", str(camp), "--workers", "1", "--out", str(out)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    (row,) = [r for _, r in read_summary(out).iterrows()]
    assert row["status"] == "complete" and row["particles.intruder_start"] == "top"
    assert "intruder_starttop" in str(row["dir"])
    run = RunDir(out / row["dir"])
    assert run.meta["scene"]["particles"]["intruder_start"] == "top"
    height = run.scene.geometry.height
    for h in (row["h_start"], row["h_end"]):  # the analysis gives both for a sinker too
        assert math.isfinite(float(h)) and 0 < float(h) < height
    placed = make_initial_state(run.scene).y[0]
    y = run.samples["x"][0, :, 1]  # t = 0: the settled bed, the floor not yet moving
    # placed with no small disc above its centre, it has sunk below its start and below
    # at least 5 of the 40 small discs' centres. Measured at seeds 1-4 (this bed, 0.2 s
    # runs): 28, 8, 15, 20 discs above a 25000 kg/m^3 intruder, 0 above a 250 or 2500
    # kg/m^3 one (the bed's compaction alone lowers it but puts none above it), so 5
    # separates sinking from settling with margin.
    assert y[0] < placed and (y[1:] > y[0]).sum() >= 5
