"""Physics checks of the stress analysis on real LAMMPS output (tiny beds, seconds)."""

from __future__ import annotations

import numpy as np
import pytest

from vibroseg.analysis import AnalysisOptions, analyze
from vibroseg.analysis.balance import balance_series
from vibroseg.analysis.profile import per_cycle_means
from vibroseg.analysis.steady import cycle_of_samples
from vibroseg.analysis.stress import box_sums, collisional_sums
from vibroseg.constants import WALL_FLOOR
from vibroseg.run.execute import run_scene
from vibroseg.scene.model import Scene
from vibroseg.stats import long_run_se

pytestmark = pytest.mark.engine


def test_box_sums_equal_lammps_stress_atom(tmp_path):
    # resync_forces: the sampled pair forces are LAMMPS' own forces at the sample
    scene = Scene.preset("tiny").with_overrides(
        {"numerics.resync_forces": True, "numerics.duration": 0.1}
    )
    run = run_scene(scene, tmp_path / "resync", progress=False)
    s = run.samples
    pair_fb, kinetic = box_sums(s)
    eng = s["engine_stress"]
    # round-off: LAMMPS sums per-atom halves of each pair in double precision, so the
    # two sums agree to ~1e-12 relative; 1e-9 of the largest value leaves room for that
    scale = np.abs(eng).max()
    np.testing.assert_allclose(pair_fb, -eng[:, :3], rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(kinetic, -eng[:, 3:], rtol=0, atol=1e-9 * scale)
    # and the slab decomposition loses nothing: slabs summed = the box (pairs and walls)
    res = analyze(run)
    slabs = collisional_sums(s, res.grid, walls=False).sum(axis=1)
    np.testing.assert_allclose(slabs, pair_fb, rtol=0, atol=1e-9 * scale)


def test_sum_rule_settled_bed(tmp_path):
    # floor still: every particle is in equilibrium, so for every plane the force
    # transmitted equals the weight above it, slab by slab (the Cundall damping force,
    # -c s F_y, vanishes with the net force F_y: test_sum_rule_vibrated_bed checks it)
    scene = Scene.preset("tiny").with_overrides(
        {"vibration.amplitude": 0.0, "numerics.duration": 0.2, "numerics.settle_time": 0.6}
    )
    run = run_scene(scene, tmp_path / "still", progress=False)
    s = run.samples
    g = run.meta["derived"]["gravity"]
    weight = s["mass"].sum() * g
    floor = s["c_j"] == WALL_FLOOR
    last = slice(s["c_ptr"][-2], s["c_ptr"][-1])
    f_floor = s["c_f"][last][floor[last], 1].sum()
    # residual accelerations of a settled bed: kinetic energy ~1e-6 J against 80 N of weight;
    # 1e-3 of the weight is far above that and far below any missing contact (~2 N)
    assert f_floor / scene.geometry.width == pytest.approx(weight / scene.geometry.width, rel=1e-3)
    res = analyze(run, AnalysisOptions(slab_height=0.01))
    p = res.profile
    bed = p[p.rho_bulk > 0]
    scale = p.hydrostatic.max()
    # same bound: 1e-3 of the floor stress (about 1 Pa of 1000 Pa)
    np.testing.assert_allclose(p.sigma_yy, p.hydrostatic, rtol=0, atol=1e-3 * scale)
    # d sigma_yy / dy = -rho_bulk g over the bed's interior (above the first slab, below
    # the last two): a straight-line fit against the mean bulk density; 10 % because slab
    # edges cut the crystalline layers of the settled bed
    inner = bed.iloc[1:-2]
    slope = np.polyfit(inner.y, inner.sigma_yy, 1)[0]
    assert -slope == pytest.approx(inner.rho_bulk.mean() * g, rel=0.10)


def test_sum_rule_vibrated_bed(tmp_path):
    # 32 samples per cycle: the floor's impacts last 0.44 ms, so 8 samples per cycle
    # estimate the cycle average of the bottom slabs' stress coarsely (docs/analysis.md)
    scene = Scene.preset("tiny").with_overrides(
        {"numerics.duration": 2.0, "numerics.samples_per_cycle": 32, "numerics.seed": 1}
    )
    run = run_scene(scene, tmp_path / "vib", progress=False)
    res = analyze(run)
    p = res.profile
    s = run.samples
    g = run.meta["derived"]["gravity"]
    W = scene.geometry.width
    # the Cundall damping is a body force (docs/analysis.md, "Momentum balance"): over
    # whole cycles sigma_yy(y) = (g m_above - D_above) / W, D_above the damping force on
    # the discs above y. On a still bed it vanishes (every force is 0), so the settled
    # test above cannot see it; here it is a sizeable share of the weight
    bal = balance_series(s, res.grid, g, scene.damping.cundall)
    cycle = cycle_of_samples(s["t"], scene.period, scene.numerics.samples_per_cycle)
    cycles = res.blocks.cycles
    d_total = per_cycle_means(bal.damping_total, cycle, cycles).mean()
    assert d_total < -0.05 * bal.weight  # points down, more than 5 % of the weight
    d_above = per_cycle_means(bal.damping_above, cycle, cycles)
    resid = res.blocks.values["sigma"][..., 1] - (res.blocks.values["hydrostatic"] - d_above / W)
    A = scene.vibration.amplitude
    # slabs wholly above the floor's highest position (below it the floor carries the
    # load part of the time) and holding at least 5 % of the peak bulk density
    sel = ((p.y_lo > A) & (p.rho_bulk > 0.05 * p.rho_bulk.max())).to_numpy()
    assert sel.sum() >= 5
    z = np.array(
        [(lambda m, se, _t: m / se)(*long_run_se(resid[:, j])) for j in np.flatnonzero(sel)]
    )
    # tolerances from the slab statistics: long-run standard errors of the per-cycle
    # residual; no slab beyond 3 of them, and the residuals' rms near 1 (not one slab)
    assert np.abs(z).max() < 3.0
    assert np.sqrt((z**2).mean()) < 1.5
    # the whole bed: the floor carries the weight plus the damping force (the sharpest
    # check of the term, free of slab cuts): floor - weight + damping is 0 within 3 of its
    # long-run standard errors, while floor - weight alone is clearly positive
    floor = per_cycle_means(bal.floor, cycle, cycles)
    damp = per_cycle_means(bal.damping_total, cycle, cycles)
    m, se, _ = long_run_se(floor - bal.weight + damp)
    m0, se0, _ = long_run_se(floor - bal.weight)
    assert abs(m) < 3 * se
    # 2 s of a tiny bed resolve the excess (about 30 % of the weight, seed 1) at 2.8 of
    # its errors; 2 keeps the check from hanging on the last decimal of the noise
    assert m0 > 2 * se0
    # the per-sample streaming mean drops the flux of the slab's mean motion: it must
    # fall short of the weight in the lower bed, where that flux is largest
    ps = analyze(run, AnalysisOptions(streaming="per-sample")).profile
    assert (ps.sigma_yy[sel] <= p.sigma_yy[sel] + 1e-9).all()


def _band(res, y_centre: float, half_width: float, blocks=None):
    """Slab centres, and the window means of the given blocks, within +-half_width."""
    blocks = blocks if blocks is not None else res.force_blocks
    y = res.grid.centres
    sel = np.abs(y - y_centre) <= half_width + 1e-12
    assert sel.sum() >= 3
    return y[sel], {n: blocks.mean(n)[sel] for n in ("P", "hydrostatic", "rho_bulk")}


def _slope(y, v) -> float:
    return -float(np.polyfit(y, v, 1)[0])


def test_reference_run_gradient(tmp_path):
    # 2 s, not the 0.2 s tiny run: that one ends while the bed is still in flight after the
    # start, where no gradient means anything
    scene = Scene.preset("tiny").with_overrides({"numerics.duration": 2.0, "numerics.seed": 1})
    run = run_scene(scene, tmp_path / "run", progress=False)
    ref = run_scene(
        scene.with_overrides({"particles.n_large": 0}), tmp_path / "ref", progress=False
    )
    alone = analyze(ref)
    assert alone.status == "no_intruder" and alone.alpha is None
    res = analyze(run, AnalysisOptions(reference_run=ref.path))
    f = res.forces.to_json()
    g = f["g"]
    assert f["dpdy_source"] == "reference"
    assert f["dpdy"] == f["dpdy_reference"] and f["dpdy_err"] == f["dpdy_reference_err"]
    y_i, w = f["intruder_height"], f["dpdy_fit"]["half_width"]
    assert w == pytest.approx(scene.d_large / 2 + scene.particles.d_small, rel=1e-12)
    # "reference" means the reference bed's Eq. 5 profile (over its steady state) in the
    # band around THIS run's intruder: the mean of per-block line fits is the line fit of
    # the mean profile (the fit is linear in the values), to round-off
    y_ref, ref_band = _band(alone, y_i, w, blocks=alone.blocks)
    assert f["dpdy_reference"] == pytest.approx(_slope(y_ref, ref_band["P"]), rel=1e-9)
    # and this run's hydrostatic gradient is the line through its own hydrostatic column
    # over the force window
    y_run, band = _band(res, y_i, w)
    assert f["dpdy_hydrostatic"] == pytest.approx(_slope(y_run, band["hydrostatic"]), rel=1e-9)
    # physics, within the stated errors (3 standard errors over cycle blocks): the
    # hydrostatic gradient is rho_bulk g over the band (a column whose local slope is
    # rho_bulk g; the density profile's curvature over the band adds up to ~3 %)
    rho_g = float(band["rho_bulk"].mean()) * g
    assert abs(f["dpdy_hydrostatic"] - rho_g) < 3 * f["dpdy_hydrostatic_err"] + 0.03 * rho_g
    # the reference bed's pressure gradient at that height is its own rho_bulk g ...
    ref_rho_g = float(ref_band["rho_bulk"].mean()) * g
    assert abs(f["dpdy_reference"] - ref_rho_g) < 3 * f["dpdy_reference_err"]
    # ... and agrees with this run's hydrostatic gradient within their combined error
    combined = np.hypot(f["dpdy_reference_err"], f["dpdy_hydrostatic_err"])
    assert abs(f["dpdy_reference"] - f["dpdy_hydrostatic"]) < 3 * combined
    # the errors are real errors, so the checks above are not vacuous: positive and well
    # below the values (a 2 s run gives ~15 % on P, ~6 % on the hydrostatic gradient)
    assert 0 < f["dpdy_reference_err"] < 0.3 * f["dpdy_reference"]
    assert 0 < f["dpdy_hydrostatic_err"] < 0.15 * f["dpdy_hydrostatic"]


def test_a_rising_run_reaches_alpha_ok(tmp_path):
    """The whole chain to a defined alpha on a real run: the tiny bed with a k = 4
    intruder, seed 2, climbs within 2 s (U about 2.7 standard errors, past the rise rule);
    at the paper's lambda = 0.18 its drag exceeds the buoyancy (net_force_not_positive),
    at lambda = -0.31, the value our own runs calibrate (docs/analysis.md), alpha is
    defined."""
    scene = Scene.preset("tiny").with_overrides(
        {"particles.size_ratio": 4.0, "numerics.duration": 2.0, "numerics.seed": 2}
    )
    run = run_scene(scene, tmp_path / "k4", progress=False)
    paper_lam = analyze(run).forces.to_json()
    res = analyze(run, AnalysisOptions(lam=-0.31))
    f = res.forces.to_json()
    assert f["rise_status"] == "rose" and f["U"] > 2 * f["U_err"] > 0
    assert f["status"] == "ok", f["reason"]
    assert paper_lam["status"] == "net_force_not_positive" and paper_lam["alpha"] is None
    # the pressure gradient at the intruder is the hydrostatic one within 3 combined
    # standard errors (sum rule; the P and sigma_yy gradients differ by the normal-stress
    # anisotropy, which at this height is within that error)
    combined = np.hypot(f["dpdy_err"], f["dpdy_hydrostatic_err"])
    assert abs(f["dpdy"] - f["dpdy_hydrostatic"]) < 3 * combined
    assert f["dpdy"] > 2 * f["dpdy_err"] > 0
    # nu_max: a solid fraction of discs, above a loose fluidized packing (0.5) and below
    # hexagonal close packing (pi / (2 sqrt 3) = 0.9069)
    assert 0.5 < f["nu_max"] < np.pi / (2 * np.sqrt(3))
    # Eq. 6, 9-11 and 8 from the reported parts
    D, d, g = scene.d_large, scene.particles.d_small, f["g"]
    assert f["F_p"] == pytest.approx(np.pi / 4 * D**2 * f["dpdy"], rel=1e-12)
    fr = f["U"] / np.sqrt(g * (D + d))
    cd = 10 ** (-1.882 * np.log10(fr) + -0.31)
    drag = 0.5 * cd * scene.particles.density_small * f["nu_max"] * f["U"] ** 2 * (D + d) * (1 - d)
    assert f["Fr"] == pytest.approx(fr, rel=1e-12) and f["F_d"] == pytest.approx(-drag, rel=1e-12)
    assert f["G"] == pytest.approx(-scene.mass_large * g, rel=1e-12)
    net = f["F_p"] - abs(f["F_d"])
    assert f["net_force"] == pytest.approx(net, rel=1e-12) and net > 0
    assert np.isfinite(f["alpha"]) and f["alpha"] == pytest.approx(-f["G"] / net, rel=1e-12)
    assert np.isfinite(f["alpha_err"]) and f["alpha_err"] > 0
    # the drag scales as 10^lambda (Eq. 11) and nothing else changes with lambda
    assert f["F_d"] / paper_lam["F_d"] == pytest.approx(10 ** (-0.31 - 0.18), rel=1e-12)
    assert f["F_p"] == paper_lam["F_p"] and f["U"] == paper_lam["U"]
    assert f["lambda"] == -0.31 and paper_lam["lambda"] == 0.18
