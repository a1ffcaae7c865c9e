"""analyze (vibroseg.analysis.core, .estimates) on committed engine runs (no engine:
tests/fixtures/runs, made by tests/fixtures/make_runs.py): the tiny bed with a k = 4
intruder that rises within 2 s, and the same bed without it. The physics is checked
within the errors the analysis reports; the same chain on a fresh engine run is
tests/test_analysis_engine.py."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from vibroseg.analysis import AnalysisOptions, analyze, load_forces, load_profile
from vibroseg.analysis import averaged as av
from vibroseg.analysis import balance as bz
from vibroseg.analysis import estimates as ez
from vibroseg.analysis import forces as fz
from vibroseg.analysis.prepare import slab_grid as _grid
from vibroseg.analysis.profile import per_cycle_means
from vibroseg.analysis.rise import height_cycle_means, rise_speed
from vibroseg.analysis.steady import cycle_of_samples
from vibroseg.constants import PROFILE_FIGURE
from vibroseg.errors import AnalysisError, ConfigError
from vibroseg.rundir import RunDir

RUNS = Path(__file__).resolve().parent / "fixtures" / "runs"
K4, REF = RUNS / "k4", RUNS / "ref"
#: the lambda our own runs calibrate (docs/analysis.md), at which the k = 4 run's
#: buoyancy exceeds its drag, so alpha is defined
LAM = -0.31
#: "within the error": 3 standard errors (a 0.3 % chance of a false alarm each)
Z = 3.0


def _analysis(path: Path = K4, **options):
    """analyze, afresh in every test: mutmut maps a test to the functions it calls while
    it runs, so a result cached by an earlier test would leave the later ones unmapped
    (and blind to every mutant they catch)."""
    return analyze(path, AnalysisOptions(**options))


def _band(blocks, grid, y: float, w: float) -> np.ndarray:
    return np.abs(grid.centres - y) <= w + 1e-12


def _empty_samples(path: Path) -> None:
    """Rewrite a run's samples.npz with the same arrays cut to no sample (and no contact)."""
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    for key in ("t", "step", "floor_y", "x", "v", "engine_stress"):
        arrays[key] = arrays[key][:0]
    arrays.update(c_ptr=arrays["c_ptr"][:1], c_i=arrays["c_i"][:0], c_j=arrays["c_j"][:0])
    arrays.update(c_f=arrays["c_f"][:0], c_b=arrays["c_b"][:0])
    np.savez(path, **arrays)


def test_the_rising_run_reaches_alpha_through_eqs_6_and_8_to_11() -> None:
    res = _analysis(lam=LAM)
    f, sc = res.forces.to_json(), res.run.scene
    assert (res.status, res.alpha) == ("ok", f["alpha"])
    assert f["rise_status"] == "rose" and f["U"] > 2 * f["U_err"] > 0
    D, d, g = sc.d_large, sc.particles.d_small, f["g"]
    assert (f["D"], f["d"], f["k"]) == (D, d, 4.0)
    # the disc mass model: m = rho_large pi D^2 / 4 per metre of depth
    m = sc.particles.density_large * math.pi * D**2 / 4
    assert f["intruder_mass"] == pytest.approx(m, rel=1e-12)
    assert f["G"] == pytest.approx(-m * g, rel=1e-12)
    assert f["F_p"] == pytest.approx(math.pi / 4 * D**2 * f["dpdy"], rel=1e-12)
    assert f["F_p_err"] == pytest.approx(math.pi / 4 * D**2 * f["dpdy_err"], rel=1e-12)
    fr = f["U"] / math.sqrt(g * (D + d))
    cd = 10 ** (-1.882 * math.log10(fr) + LAM)
    # Eq. 9 with (L - d), L = 1 m of depth
    drag = 0.5 * cd * sc.particles.density_small * f["nu_max"] * f["U"] ** 2 * (D + d) * (1 - d)
    assert f["Fr"] == pytest.approx(fr, rel=1e-12) and f["C_D"] == pytest.approx(cd, rel=1e-12)
    assert f["F_d"] == pytest.approx(-drag, rel=1e-12)
    net = f["F_p"] - abs(f["F_d"])
    assert f["net_force"] == pytest.approx(net, rel=1e-12) and net > 0
    assert f["alpha"] == pytest.approx(m * g / net, rel=1e-12)
    assert 0 < f["alpha_err"] < math.inf
    # lambda changes the drag by 10^lambda and nothing measured
    paper = _analysis().forces.to_json()
    assert paper["status"] == "net_force_not_positive" and paper["alpha"] is None
    assert f["F_d"] / paper["F_d"] == pytest.approx(10 ** (LAM - 0.18), rel=1e-12)
    assert (f["F_p"], f["U"], f["nu_max"]) == (paper["F_p"], paper["U"], paper["nu_max"])
    assert f["lambda"] == LAM and f["options"]["lam"] == LAM


def test_the_force_window_is_the_rise_window_in_whole_cycles() -> None:
    f = _analysis().forces.to_json()
    period = _analysis().run.scene.period
    fw, (r0, r1) = f["force_window"], f["rise_window"]
    assert fw["source"] == "rise_window" and f["force_window_rule"] == "rise"
    # whole cycles covering the rise window, to within one period at each end
    assert r0 - period <= fw["t_start"] <= r0 + 1e-9
    assert r1 - 1e-9 <= fw["t_end"] <= r1 + period
    assert fw["n_cycles"] == fw["last"] - fw["first"] + 1
    assert fw["t_start"] == pytest.approx(fw["first"] * period, rel=1e-12)
    assert fw["t_end"] == pytest.approx((fw["last"] + 1) * period, rel=1e-12)
    # the profile is averaged over the steady state, not the force window
    st = f["steady_state"]["window"]
    assert f["profile_window"] == st and st["n_cycles"] > fw["n_cycles"]
    # the older rule: the rise window within the steady state
    old = _analysis(force_window_rule="rise-and-steady").forces.to_json()["force_window"]
    assert old["first"] >= st["first"] and old["last"] <= st["last"]
    assert old["first"] >= fw["first"] and old["last"] <= fw["last"]


def test_the_pressure_gradient_is_hydrostatic_within_its_error() -> None:
    res = _analysis()
    f = res.forces.to_json()
    y, w = f["intruder_height"], f["dpdy_fit"]["half_width"]
    D, d = f["D"], f["d"]
    assert w == pytest.approx(D / 2 + d, rel=1e-12)
    assert f["dpdy_fit"]["y_lo"] == pytest.approx(y - w, rel=1e-12)
    assert f["dpdy_fit"]["y_hi"] == pytest.approx(y + w, rel=1e-12)
    # the intruder's height: its mean over the force window's samples
    s = res.run.samples
    fw = f["force_window"]
    inside = (s["t"] >= fw["t_start"] - 1e-9) & (s["t"] < fw["t_end"] - 1e-9)
    assert y == pytest.approx(s["x"][inside, 0, 1].mean(), abs=0.1 * d)
    assert 0 < f["intruder_height_std"] < d
    # sum rule: the pressure gradient at the intruder is the hydrostatic one, and that is
    # rho_bulk g over the band (its curvature over the band adds a few per cent)
    combined = math.hypot(f["dpdy_err"], f["dpdy_hydrostatic_err"])
    assert abs(f["dpdy"] - f["dpdy_hydrostatic"]) < Z * combined
    band = _band(res.force_blocks, res.grid, y, w)
    rho_g = float(res.force_blocks.mean("rho_bulk")[band].mean()) * f["g"]
    assert abs(f["dpdy_hydrostatic"] - rho_g) < Z * f["dpdy_hydrostatic_err"] + 0.05 * rho_g
    assert 0 < f["dpdy_err"] < 0.1 * f["dpdy"] and f["dpdy_hydrostatic_err"] > 0
    # the default is the control-variate gradient; it shrinks the plain one's error
    assert f["gradient_estimator"] == "control-variate" and f["dpdy_source"] == "pressure"
    assert (f["dpdy"], f["dpdy_err"]) == (f["dpdy_control_variate"], f["dpdy_control_variate_err"])
    assert f["dpdy_control_variate_err"] < f["dpdy_pressure_err"]
    assert abs(f["dpdy_control_variate"] - f["dpdy_pressure"]) < Z * f["dpdy_pressure_err"]
    plain = _analysis(gradient_estimator="plain").forces.to_json()
    assert (plain["dpdy"], plain["dpdy_err"]) == (f["dpdy_pressure"], f["dpdy_pressure_err"])
    assert plain["F_p"] == pytest.approx(math.pi / 4 * D**2 * f["dpdy_pressure"], rel=1e-12)
    hyd = _analysis(gradient="hydrostatic").forces.to_json()
    assert hyd["dpdy_source"] == "hydrostatic"
    assert (hyd["dpdy"], hyd["dpdy_err"]) == (f["dpdy_hydrostatic"], f["dpdy_hydrostatic_err"])
    assert hyd["options"]["gradient"] == "hydrostatic"
    # the recorded fit and errors belong to the gradient used
    assert f["dpdy_fit"]["n_cycles"] == fw["n_cycles"] == f["errors"]["n_cycles"]
    assert f["errors"]["tau"]["dpdy_pressure"] == f["dpdy_fit"]["tau"] >= 0
    assert f["dpdy_reference"] is None and f["reference_run"] is None


def test_nu_max_is_a_dense_disc_packing_near_the_intruder() -> None:
    f = _analysis().forces.to_json()
    # above a loose fluidized packing (0.5), below hexagonal close packing (0.9069)
    assert 0.5 < f["nu_max"] < math.pi / (2 * math.sqrt(3))
    assert 0 < f["nu_max_err"] < 0.05
    assert abs(f["nu_max_height"] - f["intruder_height"]) <= f["D"] / 2 + f["d"] + 1e-9


def test_momentum_balance_counts_the_whole_bed() -> None:
    res = _analysis()
    mb, s = res.forces.to_json()["momentum_balance"], res.run.samples
    assert mb["bed_weight"] == pytest.approx(s["mass"].sum() * res.forces.to_json()["g"], rel=1e-12)
    assert mb["damping_fraction_of_weight"] == pytest.approx(
        mb["damping_force"] / mb["bed_weight"], rel=1e-12
    )
    assert mb["cundall"] == res.run.scene.damping.cundall
    assert mb["control_variates"] == ["sum_rule", "floor"] and len(mb["beta"]) == 2
    for key in ("cv_sum_rule", "cv_floor", "dpdy_hydrostatic_damped"):
        assert set(mb[key]) == {"value", "err", "tau"} and mb[key]["err"] > 0


def test_the_profile_satisfies_the_sum_rule_in_the_steady_state() -> None:
    res = _analysis()
    p, f = res.profile, res.forces.to_json()
    assert (
        len(p) == f["n_slabs"] == res.grid.n and f["slab_height"] == res.run.scene.particles.d_small
    )
    assert p["y"].to_numpy() == pytest.approx(res.grid.centres, rel=1e-12)
    # pooled streaming: sigma_yy equals the weight of the bed above (the hydrostatic
    # column) in every slab clear of the floor's stroke, within 3 errors
    A, d = res.run.scene.vibration.amplitude, f["d"]
    clear = (p["y_lo"] > A + d) & (p["nu"] > 0.3)
    assert clear.sum() >= 3
    dev = (p["sigma_yy"] - p["hydrostatic"])[clear].abs()
    err = np.hypot(p["sigma_yy_err"], p["hydrostatic_err"])[clear]
    assert (dev < Z * err).all()
    # P is the mean normal stress, sigma = streaming + collisional
    assert p["P"].to_numpy() == pytest.approx(
        0.5 * (p["sigma_xx"] + p["sigma_yy"]).to_numpy(), rel=1e-9
    )
    assert p["sigma_yy"].to_numpy() == pytest.approx(
        (p["tau_s_yy"] + p["tau_c_yy"]).to_numpy(), rel=1e-9
    )
    # the solid fraction of a disc bed stays below close packing
    assert p["nu"].max() < math.pi / (2 * math.sqrt(3)) and (p["nu"] >= 0).all()


def test_alpha_eq_on_the_plateau_after_the_rise() -> None:
    res = _analysis()
    f, sc = res.forces.to_json(), res.run.scene
    pl = f["plateau"]
    assert f["plateau_reached"] is True
    # the plateau starts after the rise window and runs to the last whole cycle
    assert pl["window"]["source"] == "plateau"
    assert pl["window"]["t_start"] >= f["rise_window"][1] - sc.period
    assert pl["window"]["last"] == f["steady_state"]["window"]["last"]
    D, g = f["D"], f["g"]
    assert pl["F_p"] == pytest.approx(math.pi / 4 * D**2 * pl["dpdy"], rel=1e-12)
    assert pl["F_p_err"] == pytest.approx(math.pi / 4 * D**2 * pl["dpdy_err"], rel=1e-12)
    a = f["intruder_mass"] * g / pl["F_p"]
    assert f["alpha_eq"] == pytest.approx(a, rel=1e-12)
    assert f["alpha_eq_err"] == pytest.approx(a * pl["F_p_err"] / pl["F_p"], rel=1e-12)
    # on the plateau the intruder sits at its final height, within a small diameter
    assert abs(pl["intruder_height"] - res.run.meta["rise"]["h_end"]) < f["d"]
    plain = _analysis(gradient_estimator="plain").forces.to_json()
    assert plain["plateau"]["window"] == pl["window"]
    assert plain["alpha_eq"] == pytest.approx(
        f["intruder_mass"] * g / plain["plateau"]["F_p"], rel=1e-12
    )
    # both estimators measure the same gradient, within the plain one's error
    assert abs(plain["plateau"]["dpdy"] - pl["dpdy"]) < Z * plain["plateau"]["dpdy_err"]


def test_rise_is_recomputed_from_the_trajectory() -> None:
    run = RunDir(K4)
    tr = run.trajectory
    sc = run.scene
    r = rise_speed(
        tr["t"].to_numpy(),
        tr["intruder_y"].to_numpy(),
        sc.period,
        min_climb=sc.particles.d_small,
        bed_com=tr["bed_com_y"].to_numpy(),
    ).to_dict()
    assert ez.rise_of(run, True) == r
    assert r["speed"] == pytest.approx(run.meta["rise"]["speed"], rel=1e-6)
    # without an intruder (or a trajectory) the rise is meta.json's
    assert ez.rise_of(run, False) == run.meta["rise"]
    tc, yc = ez.intruder_cycle_means(run, True)
    t_ref, y_ref = height_cycle_means(tr["t"].to_numpy(), tr["intruder_y"].to_numpy(), sc.period)
    assert np.array_equal(tc, t_ref) and np.array_equal(yc, y_ref) and tc.size > 50
    assert [a.size for a in ez.intruder_cycle_means(run, False)] == [0, 0]


def test_a_run_without_a_trajectory_uses_meta_rise(tmp_path) -> None:
    dst = tmp_path / "k4"
    shutil.copytree(K4, dst)
    (dst / "trajectory.csv").unlink()
    run = RunDir(dst, require_complete=False)
    assert ez.trajectory(run) is None
    assert ez.rise_of(run, True) == run.meta["rise"]
    assert ez.intruder_cycle_means(run, True)[0].size == 0


def test_the_reference_gradient_is_the_reference_beds_hydrostatic_one() -> None:
    res = _analysis(reference_run=REF)
    f = res.forces.to_json()
    assert f["dpdy_source"] == "reference" and f["reference_run"] == str(REF)
    assert (f["dpdy"], f["dpdy_err"]) == (f["dpdy_reference"], f["dpdy_reference_err"])
    assert set(f["dpdy_fit"]) == set(ez.FIT_KEYS)
    alone = _analysis(REF)
    y, w = f["intruder_height"], f["dpdy_fit"]["half_width"]
    # "reference" is the reference bed's Eq. 5 profile over its steady state in the band
    # around THIS run's intruder: the mean of per-block line fits is the line fit of the
    # mean profile (the fit is linear in the values), to round-off
    band = _band(alone.blocks, alone.grid, y, w)
    slope = -np.polyfit(alone.grid.centres[band], alone.blocks.mean("P")[band], 1)[0]
    assert f["dpdy_reference"] == pytest.approx(slope, rel=1e-9)
    # a real gradient with a real error: the bed's pressure grows downwards; near the
    # reference bed's surface it is below rho_bulk g of the densest slab in the band
    rho_g = float(alone.blocks.mean("rho_bulk")[band].max()) * f["g"]
    assert 0 < f["dpdy_reference_err"] < 0.3 * f["dpdy_reference"]
    assert f["dpdy_reference"] < rho_g + Z * f["dpdy_reference_err"]
    # with the per-sample streaming mean, the reference's profile is the per-sample one
    per = _analysis(reference_run=REF, streaming="per-sample").forces.to_json()
    alone_ps = _analysis(REF, streaming="per-sample")
    slope_ps = -np.polyfit(alone_ps.grid.centres[band], alone_ps.blocks.mean("P")[band], 1)[0]
    assert per["dpdy_reference"] == pytest.approx(slope_ps, rel=1e-9)
    assert per["dpdy_reference"] != pytest.approx(f["dpdy_reference"], rel=1e-6)
    # the gradients of this run are the same as without the reference
    own = _analysis().forces.to_json()
    assert f["dpdy_pressure"] == own["dpdy_pressure"]
    assert f["dpdy_hydrostatic"] == own["dpdy_hydrostatic"]
    assert f["errors"]["tau"]["dpdy_reference"] == f["dpdy_fit"]["tau"]


def test_a_bed_without_intruder(tmp_path) -> None:
    res = _analysis(REF)
    f = res.forces.to_json()
    assert res.status == "no_intruder" and res.alpha is None
    assert (f["D"], f["intruder_mass"], f["intruder_height"]) == (None, None, None)
    assert (f["dpdy"], f["nu_max"], f["momentum_balance"], f["alpha_eq"]) == (None,) * 4
    assert f["rise_status"] == "no_intruder" and f["force_window"] is not None
    assert res.force_blocks is None and len(res.profile) == f["n_slabs"]


def test_a_reference_of_another_bed_is_refused(tmp_path) -> None:
    other = tmp_path / "wide"
    shutil.copytree(REF, other)
    meta = json.loads((other / "meta.json").read_text())
    meta["scene"]["geometry"]["width"] = 0.1
    (other / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(ConfigError, match="is not the same bed") as e:
        analyze(K4, AnalysisOptions(reference_run=other))
    assert e.value.parameter == "reference_run"
    short = RunDir(REF).write_truncated(tmp_path / "short", 0.1)
    with pytest.raises(AnalysisError, match="has no steady state") as e:
        analyze(K4, AnalysisOptions(reference_run=short.path))
    assert e.value.parameter == "reference_run"


def test_options_reach_the_grid_and_the_window() -> None:
    res = _analysis(slab_height=0.005)
    f, top = res.forces.to_json(), res.run.scene
    assert f["slab_height"] == res.grid.h == 0.005
    assert res.grid.y0 == -top.vibration.amplitude
    s = res.run.samples
    highest = float((s["x"][..., 1] + s["radius"]).max())
    assert res.grid.edges[-1] >= highest > res.grid.edges[-2]
    assert f["n_slabs"] == len(res.profile) == res.grid.n
    win = _analysis(window=(0.5, 1.5)).forces.to_json()
    fw, period = win["force_window"], top.period
    assert fw["t_start"] >= 0.5 - 1e-9 and fw["t_end"] <= 1.5 + 1e-9
    assert fw["t_end"] - fw["t_start"] > 1.0 - 2 * period
    assert tuple(win["options"]["window"]) == (0.5, 1.5)
    assert _analysis(dpdy_half_width=0.02).forces.to_json()["dpdy_fit"]["half_width"] == 0.02
    per = _analysis(streaming="per-sample").forces.to_json()
    assert per["streaming_mean"] == "per-sample"
    with pytest.raises(ConfigError, match="fewer than 3 whole cycles") as e:
        analyze(K4, AnalysisOptions(window=(0.5, 0.55)))
    assert e.value.parameter == "window"


def test_a_short_run_without_steady_state_averages_all_its_cycles(tmp_path) -> None:
    short = RunDir(REF).write_truncated(tmp_path / "short", 0.15)
    res = analyze(short)
    f, period = res.forces.to_json(), short.scene.period
    assert f["steady_state"]["window"] is None
    pw = f["profile_window"]
    assert pw["source"] == "all_cycles_no_steady_state"
    # from the first whole cycle after the start-up cycle 0 to the last whole one
    assert pw["first"] == 1 and pw["t_start"] == pytest.approx(period, rel=1e-12)
    assert pw["t_end"] == pytest.approx((pw["last"] + 1) * period, rel=1e-12)
    assert pw["last"] == 3 and pw["n_cycles"] == 3 and f["force_window"] is None
    assert f["status"] == "no_intruder" and f["dpdy"] is None
    # only the start-up cycle is whole: it is used rather than nothing
    one = analyze(RunDir(REF).write_truncated(tmp_path / "one", 0.05)).forces.to_json()[
        "profile_window"
    ]
    assert (one["first"], one["last"], one["t_start"]) == (0, 0, 0.0)
    tiny = RunDir(REF).write_truncated(tmp_path / "tiny", 0.02)
    with pytest.raises(AnalysisError, match="no whole vibration cycle"):
        analyze(tiny)
    none = tmp_path / "none"
    shutil.copytree(REF, none)
    _empty_samples(none / "samples.npz")
    with pytest.raises(AnalysisError, match="samples.npz holds no samples"):
        analyze(none)


def test_write_puts_profile_and_forces_beside_the_run(tmp_path) -> None:
    dst = tmp_path / "k4"
    shutil.copytree(K4, dst)
    res = analyze(dst)
    assert res.write() == dst
    assert not (dst / PROFILE_FIGURE).exists()
    text = (dst / "profile.csv").read_text()
    assert text.startswith("# vibroseg profile: slab y in the lab frame")
    assert f"window {res.forces.to_json()['profile_window']}" in text.splitlines()[0]
    back = load_profile(dst)
    assert list(back.columns) == list(res.profile.columns)
    assert np.allclose(back.to_numpy(float), res.profile.to_numpy(float), rtol=1e-8, equal_nan=True)
    assert load_forces(dst).to_json() == json.loads(json.dumps(res.forces.to_json()))
    out = tmp_path / "elsewhere"
    out.mkdir()
    assert res.write(out) == out
    assert (out / "forces.json").is_file() and not (out / PROFILE_FIGURE).exists()
    assert isinstance(pd.read_csv(out / "profile.csv", comment="#"), pd.DataFrame)
    # profile.png itself is drawn by vibroseg.viz.figures (tests/test_cli_analyze.py renders
    # it): left out here, where every mutant of the analysis reruns this test


def test_conventions_and_errors_name_the_rules_used() -> None:
    f = _analysis().forces.to_json()
    c = f["conventions"]
    assert c["steady_state"] == f["steady_state"]["rule"]
    assert "pooled" in c["streaming_mean"] and "1.0 m" in c["L"]
    assert "disc masses" in c["mass_model"]
    assert f["errors"]["tau"]["nu_max"] is not None
    assert f["errors"]["tau"]["dpdy_control_variate"] > 0
    assert f["run_id"] == RunDir(K4).meta["run_id"] and f["schema"] == 1
    assert f["rho_small"] == 2500.0 and f["mass_model"] == "disc"


def test_control_variates_have_mean_zero_by_momentum_balance() -> None:
    """The two control variates on the real run, called directly: each has mean zero by
    exact momentum balance (within its error), and removing them keeps the P gradient
    within its plain error while shrinking that error."""
    res = _analysis()
    f, run = res.forces.to_json(), res.run
    sc, s = run.scene, run.samples
    cycle = cycle_of_samples(s["t"], sc.period, sc.numerics.samples_per_cycle)
    y_i, w = f["intruder_height"], f["dpdy_fit"]["half_width"]
    sel = fz.band_mask(res.grid, y_i, w)
    bal = bz.balance_series(s, res.grid, f["g"], sc.damping.cundall)
    p = fz.gradient_fit(res.force_blocks, res.grid, "P", y_i, w)
    cv = bz.control_variate_gradient(
        res.force_blocks, res.grid, sel, bal, cycle, p["series"], floor_top=sc.vibration.amplitude
    )
    for key in ("cv_sum_rule", "cv_floor"):
        assert abs(cv[key]["value"]) < Z * cv[key]["err"]
    assert cv["control_variates"] == ["sum_rule", "floor"] and len(cv["beta"]) == 2
    assert abs(cv["value"] - p["value"]) < Z * p["err"] and 0 < cv["err"] < p["err"]
    assert cv["n_cycles"] == f["force_window"]["n_cycles"]
    # the floor carries the bed's weight and the damping force: floor - weight + damping
    # per width is the floor variate
    W = res.grid.width
    assert cv["cv_floor"]["value"] == pytest.approx(
        (cv["floor_force"] - cv["bed_weight"] + cv["damping_force"]) / W, rel=1e-9
    )
    assert cv["bed_weight"] == pytest.approx(s["mass"].sum() * f["g"], rel=1e-12)
    # the damped hydrostatic gradient: within its error of the run's pressure gradient
    hd = cv["hydrostatic_damped"]
    assert abs(hd["value"] - f["dpdy_hydrostatic"]) < Z * math.hypot(
        hd["err"], f["dpdy_hydrostatic_err"]
    )
    # the same numbers analyze wrote
    mb = f["momentum_balance"]
    assert mb["cv_floor"]["value"] == pytest.approx(cv["cv_floor"]["value"], rel=1e-12)
    # the residual series is kept for the caller, one value per cycle
    assert cv["series"].shape == (fw_n := f["force_window"]["n_cycles"],) and fw_n > 3
    # the damped hydrostatic gradient by its definition: -d/dy of (g m_above - D_above) / W
    d_above = per_cycle_means(bal.damping_above, cycle, res.force_blocks.cycles)
    hyd_d = res.force_blocks.values["hydrostatic"] - d_above / W
    assert hd["value"] == pytest.approx(fz.band_slopes(hyd_d, res.grid, sel).mean(), rel=1e-9)
    # a band starting exactly at the floor's top keeps the sum-rule variate
    edge = float(res.grid.edges[:-1][sel].min())
    at = bz.control_variate_gradient(
        res.force_blocks, res.grid, sel, bal, cycle, p["series"], floor_top=edge
    )
    assert at["control_variates"] == ["sum_rule", "floor"]
    # a band the floor sweeps through drops the sum-rule variate
    low = bz.control_variate_gradient(
        res.force_blocks, res.grid, sel, bal, cycle, p["series"], floor_top=1.0
    )
    assert low["control_variates"] == ["floor"] and len(low["beta"]) == 1


def test_the_slab_grid_covers_every_disc_from_the_floors_lowest_point() -> None:
    run = RunDir(K4)
    s, sc = run.samples, run.scene
    for h in (0.01, 0.004):
        g = _grid(run, h)
        assert g.h == h and g.width == sc.geometry.width
        assert g.y0 == -sc.vibration.amplitude
        top = float((s["x"][..., 1] + s["radius"][None, :]).max())
        # the last slab reaches the highest disc top, the one below does not
        assert g.edges[-1] >= top > g.edges[-2]


def test_load_profile_and_forces_of_an_incomplete_run(tmp_path) -> None:
    """An analysis written into a run that is no longer (or not yet) complete is still
    readable: load_profile and load_forces do not require a complete run."""
    dst = tmp_path / "k4"
    shutil.copytree(K4, dst)
    res = analyze(dst)
    res.write()
    meta = json.loads((dst / "meta.json").read_text())
    meta["status"] = "failed"
    (dst / "meta.json").write_text(json.dumps(meta))
    assert load_forces(dst).to_json()["status"] == res.forces.to_json()["status"]
    assert len(load_profile(dst)) == len(res.profile)
    # profile.csv: no index column, 9 significant digits
    header, first = (dst / "profile.csv").read_text().splitlines()[1:3]
    assert header.split(",")[0] == "y"
    assert all(
        len(v.lstrip("-").replace(".", "").split("e")[0].lstrip("0")) <= 9 for v in first.split(",")
    )


def test_the_slab_grid_needs_a_sample(tmp_path) -> None:
    one = RunDir(REF).write_truncated(tmp_path / "one", 1e-6)  # the sample at t = 0 alone
    assert one.samples["t"].size == 1 and _grid(one, 0.01).n >= 1
    none = tmp_path / "none"
    shutil.copytree(tmp_path / "one", none)
    _empty_samples(none / "samples.npz")
    with pytest.raises(AnalysisError, match=r"none: samples\.npz holds no samples"):
        _grid(RunDir(none), 0.01)


def test_the_engines_own_average_gives_the_same_gradient() -> None:
    """k4 carries LAMMPS' own slab-stress average (every 10 steps, period-long blocks):
    its P gradient over the same band and window agrees with the snapshot one within
    their errors, its sum-rule variate has mean zero, and the control variate shrinks its
    error."""
    snap = _analysis().forces.to_json()
    eng = _analysis(gradient_estimator="engine").forces.to_json()
    ecv = _analysis(gradient_estimator="engine-control-variate").forces.to_json()
    ea = snap["engine_average"]
    s = RunDir(K4).samples
    assert (ea["every"], ea["repeat"]) == (
        int(s["stress_average_every"]),
        int(s["stress_average_repeat"]),
    )
    assert ea["n_blocks"] == snap["force_window"]["n_cycles"]
    assert (ea["y_lo"], ea["y_hi"]) == (snap["dpdy_fit"]["y_lo"], snap["dpdy_fit"]["y_hi"])
    assert ea["n_slabs"] == snap["dpdy_fit"]["n_slabs"]
    assert ea["slab_height"] == pytest.approx(float(np.diff(s["stress_average_edges"][:2])[0]))
    assert ea["control_variates"] == ["sum_rule"] and len(ea["beta"]) == 1
    assert abs(ea["cv_sum_rule"]["value"]) < Z * ea["cv_sum_rule"]["err"]
    # the estimators read the engine average
    assert (eng["dpdy"], eng["dpdy_err"]) == (ea["plain"]["value"], ea["plain"]["err"])
    cv = ea["control_variate"]
    assert (ecv["dpdy"], ecv["dpdy_err"]) == (cv["value"], cv["err"])
    assert 0 < cv["err"] < ea["plain"]["err"]
    for f in (eng, ecv):
        assert abs(f["dpdy"] - snap["dpdy"]) < Z * math.hypot(f["dpdy_err"], snap["dpdy_err"])
        assert f["F_p"] == pytest.approx(math.pi / 4 * f["D"] ** 2 * f["dpdy"], rel=1e-12)
    hd = ea["hydrostatic_damped"]
    snap_hd = snap["momentum_balance"]["dpdy_hydrostatic_damped"]
    assert abs(hd["value"] - snap_hd["value"]) < Z * math.hypot(hd["err"], snap_hd["err"])
    # the per-sample streaming mean cannot be formed from the engine's block sums
    per = _analysis(streaming="per-sample").forces.to_json()
    assert per["engine_average"] is None


def test_the_engine_average_profile_carries_the_bed() -> None:
    """The engine's block profiles of k4 (vibroseg.analysis.averaged), called directly:
    the blocks fall in consecutive vibration cycles; over all of the steady state the
    vertical stress carries the weight above it and the damping (the sum rule) in every
    slab clear of the floor, within 3 standard errors over the blocks; the mass of the
    blocks is the bed's."""
    run = RunDir(K4)
    s, sc = run.samples, run.scene
    assert av.has_average(s) and not av.has_average(RunDir(REF).samples)
    cyc = av.block_cycles(s, sc.numerics.timestep, sc.period)
    assert (np.diff(cyc) == 1).all() and cyc.dtype.kind == "i"
    grid = av._grid(s, sc.geometry.width)
    assert grid.edges == pytest.approx(s["stress_average_edges"], rel=1e-12)
    st = analyze(run).forces.to_json()["steady_state"]["window"]
    sel = (cyc >= st["first"]) & (cyc <= st["last"])
    prof = av.window_profile(s, sel, sc.geometry.width, run.meta["derived"]["gravity"])
    n = int(sel.sum())
    assert prof["P"].shape == (n, grid.n) and n >= 20
    # the blocks' mean count of mass in the slabs is the bed's mass
    assert prof["mass"].sum(axis=1) == pytest.approx(np.full(n, s["mass"].sum()), rel=1e-6)
    mean = {k: v.mean(axis=0) for k, v in prof.items()}
    sem = {k: v.std(axis=0, ddof=1) / math.sqrt(n) for k, v in prof.items()}
    # the weight above: falls from at most the bed's weight per width at the bottom to
    # nothing above the bed; the damped column differs from it by the damping above
    g, W = run.meta["derived"]["gravity"], sc.geometry.width
    hyd = mean["hydrostatic"]
    assert (np.diff(hyd) <= 1e-9 * hyd[0]).all() and hyd[-1] == 0.0
    assert 0.5 * g * s["mass"].sum() / W < hyd[0] <= g * s["mass"].sum() / W
    # the vertical stress carries it in the bottom slabs, within 3 standard errors over the
    # blocks and 15 % of the weight: the engine splits each contact half and half between
    # its discs' slabs, which departs from the slab average of the stress by the profile's
    # curvature over a contact (vibroseg.analysis.averaged's docstring)
    low = slice(1, 3)
    dev = np.abs(mean["sigma_yy"] - mean["hydrostatic_damped"])[low]
    assert (
        dev < Z * np.hypot(sem["sigma_yy"], sem["hydrostatic_damped"])[low] + 0.15 * hyd[low]
    ).all()
    assert mean["P"] == pytest.approx(0.5 * (mean["sigma_xx"] + mean["sigma_yy"]), rel=1e-9)
    assert mean["sigma_yy"] == pytest.approx(mean["tau_s_yy"] + mean["tau_c_yy"], rel=1e-9)
    # the estimators: none without a force window, a refusal without the average
    assert av.chosen(None, "engine", available=True) == {}
    est = {"plain": {"value": 1.0}, "control_variate": {"value": 2.0}}
    assert av.chosen(est, "engine", available=True) == {"value": 1.0}
    assert av.chosen(est, "engine-control-variate", available=True) == {"value": 2.0}
    with pytest.raises(AnalysisError, match="needs a run with the engine's slab average") as e:
        av.chosen(est, "engine", available=False)
    assert e.value.parameter == "gradient_estimator"
    assert av.summary(None) is None and av.summary({"a": 1, "series": 2}) == {"a": 1}
