"""The engine's time-averaged slab stress (``numerics.stress_average_every``): the scene
switch, the deck, the engine's arrays against the samples and LAMMPS' own computes, the
sum rule, the dp/dy estimators, and a resumed run (real LAMMPS on the tiny bed)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from _faults import kill_after_checkpoint

from vibroseg.analysis import AnalysisOptions, analyze
from vibroseg.analysis import averaged as av
from vibroseg.analysis.balance import cundall_damping_y
from vibroseg.analysis.slabs import SlabGrid
from vibroseg.analysis.stress import contact_sample_index
from vibroseg.engine.lammps_deck import render_lammps
from vibroseg.engine.liggghts_deck import check_representable
from vibroseg.errors import AnalysisError, ConfigError
from vibroseg.run.execute import run_scene
from vibroseg.rundir import AVERAGE_KEY, RunDir
from vibroseg.scene.model import Scene
from vibroseg.stats import long_run_se

KEY = "numerics.stress_average_every"


def test_off_by_default_renders_nothing_and_keeps_the_identity():
    off = Scene.preset("tiny")
    assert "stress_average_every" not in off.to_dict()["numerics"]
    assert render_lammps(off).average == "" and "ave/chunk" not in render_lammps(off).text
    on = off.with_overrides({KEY: 10, "numerics.samples_per_cycle": 16})
    assert on.to_dict()["numerics"]["stress_average_every"] == 10
    assert on.scene_hash() != off.with_overrides({"numerics.samples_per_cycle": 16}).scene_hash()
    deck = render_lammps(on)
    assert "fix             stress_average all ave/chunk 10 " in deck.text
    assert deck.text.index(deck.average) > deck.text.index(deck.vibrate)


@pytest.mark.parametrize("value", [-1, 2.5, True, "10"])
def test_bad_values_are_refused(value):
    with pytest.raises(ConfigError) as info:
        Scene.preset("tiny").with_overrides({KEY: value})
    assert "stress_average_every" in str(info.value)


def test_needs_two_samples_per_cycle_and_liggghts_refuses():
    with pytest.raises(ConfigError, match="samples_per_cycle >= 2"):
        Scene.preset("tiny").with_overrides({KEY: 10, "numerics.samples_per_cycle": 1})
    on = Scene.preset("tiny").with_overrides({KEY: 10})
    with pytest.raises(ConfigError) as info:
        check_representable(on)
    assert info.value.parameter == "numerics.stress_average_every"


@pytest.mark.engine
def test_engine_arrays_equal_the_samples_and_lammps_own_computes(tmp_path):
    # a floor period of exactly 1600 steps (f = 31.25 Hz at dt = 2e-5 s) and 16 samples
    # 100 steps apart: with every = 100 the engine evaluates exactly at the sample steps,
    # and block b is the mean over the 16 samples at steps 1600 b + 100 ... 1600 (b + 1)
    scene = Scene.preset("tiny").with_overrides(
        {
            "vibration.frequency": 31.25,
            "numerics.samples_per_cycle": 16,
            "numerics.duration": 0.32,
            KEY: 100,
        }
    )
    run = run_scene(scene, tmp_path / "r", progress=False)
    s = run.samples
    cols = [str(c) for c in s[AVERAGE_KEY + "_columns"]]
    steps = s[AVERAGE_KEY + "_step"]
    assert list(steps) == [1600 * (b + 1) for b in range(10)]
    edges = s[AVERAGE_KEY + "_edges"]
    grid = SlabGrid(y0=edges[0], h=edges[1] - edges[0], n=edges.size - 1, width=0.08)
    assert grid.y0 == pytest.approx(-scene.vibration.amplitude) and grid.h == 0.01
    S, N = s["x"].shape[:2]
    k = grid.index(s["x"][..., 1])
    rows = np.repeat(np.arange(S), N).reshape(S, N)

    def binned(w):
        out = np.zeros((S, grid.n))
        np.add.at(out, (rows, k), np.broadcast_to(w, (S, N)))
        return out

    def blocks(per_sample):
        return np.array(
            [per_sample[(s["step"] > e - 1600) & (s["step"] <= e)].mean(axis=0) for e in steps]
        )

    m, v = s["mass"], s["v"]
    eng = s[AVERAGE_KEY]
    # positions and velocities are the sampled ones: equal to round-off (1e-12 relative)
    for name, w in {
        "count": np.ones(N),
        "mass": m,
        "px": m * v[..., 0],
        "py": m * v[..., 1],
        "ke_yy": -m * v[..., 1] ** 2,
    }.items():
        ref = blocks(binned(w))
        np.testing.assert_allclose(eng[..., cols.index(name)], ref, atol=1e-12 * np.abs(ref).max())
    # the pair virial summed over the slabs is LAMMPS' own stress/atom sum of the samples
    # (engine_stress, compute reduce of the same per-atom virial): equal to round-off
    for j, comp in enumerate(("xx", "yy", "xy")):
        total = eng[..., cols.index(f"virial_{comp}")].sum(axis=1)
        ref = blocks(s["engine_stress"][:, j])
        np.testing.assert_allclose(total, ref, atol=1e-12 * np.abs(ref).max())
    # slab by slab against the sampled contacts, half of each f.b to each disc's slab; the
    # sampled pair forces are re-evaluated with end-of-step velocities, the engine's are the
    # integrator's (half-step): their dashpot parts differ by O(dt), 1.3 % of the largest
    # block value on this bed, so 3 %
    si = contact_sample_index(s["c_ptr"])
    ci, cj, fb = s["c_i"], s["c_j"], s["c_f"][:, 1] * s["c_b"][:, 1]
    pair = cj >= 0
    vir = np.zeros((S, grid.n))
    for who in (ci[pair], cj[pair]):
        np.add.at(vir, (si[pair], k[si[pair], who]), -0.5 * fb[pair])
    wall = np.zeros((S, grid.n))
    np.add.at(wall, (si[~pair], k[si[~pair], ci[~pair]]), fb[~pair])
    ref = blocks(vir)
    got = eng[..., cols.index("virial_yy")]
    np.testing.assert_allclose(got, ref, atol=0.03 * np.abs(ref).max())
    # the wall forces are the fix's own per-atom array, read at the sample: equal
    ref = blocks(wall)
    np.testing.assert_allclose(eng[..., cols.index("wall_yy")], ref, atol=1e-12 * ref.max())
    assert ref.max() > 0  # the floor was hit
    # the Cundall force from the final force equals the analysis' recomputation from the
    # sampled contacts (the same O(dt) dashpot lag: 3 %)
    damp = cundall_damping_y(s, run.meta["derived"]["gravity"], scene.damping.cundall)
    ref = blocks(binned(damp))
    np.testing.assert_allclose(
        eng[..., cols.index("damping_y")], ref, atol=0.03 * np.abs(ref).max()
    )


@pytest.fixture(scope="module")
def averaged_run(tmp_path_factory):
    """2 s of the tiny bed with the engine's average every 5 steps and 32 samples a cycle."""
    scene = Scene.preset("tiny").with_overrides(
        {
            "numerics.duration": 2.0,
            "numerics.samples_per_cycle": 32,
            "numerics.seed": 1,
            KEY: 5,
        }
    )
    return run_scene(scene, tmp_path_factory.mktemp("avg") / "r", progress=False)


@pytest.mark.engine
def test_sum_rule_and_snapshots(averaged_run):
    run, sc = averaged_run, averaged_run.scene
    s = run.samples
    g = run.meta["derived"]["gravity"]
    res = analyze(run)
    cycles = res.blocks.cycles
    cyc = av.block_cycles(s, sc.numerics.timestep, sc.period)
    sel = np.isin(cyc, cycles)
    assert sel.sum() >= 0.9 * cycles.size
    prof = av.window_profile(s, sel, sc.geometry.width, g)
    edges = s[AVERAGE_KEY + "_edges"]
    centres = 0.5 * (edges[1:] + edges[:-1])
    # slabs wholly above the floor's reach holding 5 % of the peak mass (as the snapshot
    # test of the sum rule in test_analysis_engine.py)
    mass = prof["mass"].mean(axis=0)
    live = (edges[:-1] > sc.vibration.amplitude) & (mass > 0.05 * mass.max())
    assert live.sum() >= 5
    # exact momentum balance with the Cundall body force: sigma_yy = (g m_above - D_above)/W
    # per block up to the change of the momentum above, so within 3 long-run standard errors
    # of the per-block residual in every slab and an rms of them near 1
    resid = prof["sigma_yy"] - prof["hydrostatic_damped"]
    z = np.array(
        [(lambda m, se, _t: m / se)(*long_run_se(resid[:, j])) for j in np.flatnonzero(live)]
    )
    assert np.abs(z).max() < 3.0 and np.sqrt((z**2).mean()) < 1.5
    # the damping term matters: the Cundall force on the bed points down, > 5 % of its weight
    cols = [str(c) for c in s[AVERAGE_KEY + "_columns"]]
    damping = s[AVERAGE_KEY][sel][..., cols.index("damping_y")].sum(axis=1).mean()
    assert damping < -0.05 * s["mass"].sum() * g
    # against the snapshot estimator of the same cycles (32 samples a cycle, branch segments
    # shared between slabs): the same sigma_yy within 3 long-run errors of the paired
    # per-cycle difference, slab by slab, in the slabs above
    blk = res.blocks.values["sigma"][..., 1]
    both = np.intersect1d(cyc[sel], cycles)
    e_rows = np.searchsorted(cyc[sel], both)
    s_rows = np.searchsorted(cycles, both)
    for j in np.flatnonzero(live):
        i = int(np.argmin(np.abs(res.grid.centres - centres[j])))
        diff = prof["sigma_yy"][e_rows, j] - blk[s_rows, i]
        m, se, _ = long_run_se(diff)
        assert abs(m) < 3 * se + 1e-9 * abs(blk[:, i].mean()), (centres[j], m, se)


@pytest.mark.engine
def test_gradient_estimators(averaged_run, tiny_run):
    res = analyze(averaged_run, AnalysisOptions(gradient_estimator="engine"))
    f = res.forces.to_json()
    eng = f["engine_average"]
    assert f["gradient_estimator"] == "engine" and eng["every"] == 5 and eng["n_blocks"] >= 3
    if eng["plain"] is None:
        pytest.skip("the dp/dy band holds too few slabs on this seed")
    assert f["dpdy"] == eng["plain"]["value"] and f["dpdy_err"] == eng["plain"]["err"]
    assert f["errors"]["tau"]["dpdy_engine"] == eng["plain"]["tau"]
    snap = analyze(averaged_run, AnalysisOptions(gradient_estimator="plain")).forces.to_json()
    # the two P gradients of the same run agree within their combined errors (they share
    # the run's physics, so the bound is loose, but it fails on a sign or factor slip)
    assert abs(f["dpdy"] - snap["dpdy"]) < 3 * np.hypot(f["dpdy_err"], snap["dpdy_err"])
    cv = analyze(averaged_run, AnalysisOptions(gradient_estimator="engine-control-variate"))
    assert cv.forces.to_json()["dpdy"] == eng["control_variate"]["value"]
    # a run without the engine's average: refused, naming the option
    with pytest.raises(AnalysisError) as info:
        analyze(tiny_run, AnalysisOptions(gradient_estimator="engine"))
    assert info.value.parameter == "gradient_estimator"
    assert analyze(tiny_run).forces.to_json()["engine_average"] is None


@pytest.mark.engine
def test_resumed_run_keeps_the_blocks_it_can(tmp_path):
    # killed after a checkpoint and resumed: LAMMPS keeps no partial sums of fix ave/chunk
    # in a restart file, so the block the checkpoint fell in (and one ended but not read
    # yet) is missing; every other block equals the uninterrupted run's bit for bit
    over = {"numerics.duration": 3.0, "numerics.samples_per_cycle": 16, KEY: 10}
    out = tmp_path / "run"
    kill_after_checkpoint(out, over, checkpoint_every=1.0, step=50000)
    if RunDir.read_meta(out)["status"] == "complete":
        pytest.skip("the run finished before it could be killed")
    scene = Scene.preset("tiny").with_overrides(over)
    done = run_scene(scene, out, progress=False, checkpoint_every=1.0, resume=True)
    alone = run_scene(scene, tmp_path / "alone", progress=False, checkpoint_every=1.0)
    a_steps, d_steps = alone.samples[AVERAGE_KEY + "_step"], done.samples[AVERAGE_KEY + "_step"]
    assert set(d_steps) <= set(a_steps) and a_steps.size - d_steps.size in (1, 2)
    rows = np.searchsorted(a_steps, d_steps)
    assert np.array_equal(done.samples[AVERAGE_KEY], alone.samples[AVERAGE_KEY][rows])


@pytest.mark.engine
def test_cli_flag(tiny_run):
    code = "import sys; from vibroseg.cli import main; main(sys.argv[1:])"
    res = subprocess.run(
        [
            sys.executable,
            "-c",
            code,
            "analyze",
            str(tiny_run.path),
            "--gradient-estimator",
            "engine",
        ],
        capture_output=True,
        text=True,
    )
    # a run made without the average: one line naming the flag, exit 3
    # (an analysis the run cannot give, like the CLI's other AnalysisErrors)
    [line] = res.stderr.strip().splitlines()
    assert res.returncode == 3 and "--gradient-estimator 'engine'" in line
    assert "stress_average_every" in line
