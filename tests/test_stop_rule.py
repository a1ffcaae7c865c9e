"""The run-length rule (``numerics.stop_rule``, vibroseg.run.stop_rule): the decision
on synthetic trajectories, the scene switch, and real LAMMPS runs of the tiny bed that
end early and record why."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from _faults import kill_after_checkpoint

from vibroseg.analysis.rise import planned_cycles, rise_planned_cycles, rise_speed
from vibroseg.campaign import CampaignSpec
from vibroseg.campaign.directory import Campaign
from vibroseg.campaign.executor import sweep
from vibroseg.constants import TRAJECTORY_COLUMNS
from vibroseg.engine import get_engine
from vibroseg.errors import ConfigError
from vibroseg.run import stop_rule as sr
from vibroseg.run.execute import run_scene
from vibroseg.run.extend import extend_run
from vibroseg.rundir import RunDir, SampleRecorder
from vibroseg.scene.model import Scene

PERIOD = 1 / 29.85
D_SMALL = 0.01
SPC = 8


def synthetic(height, duration=10.0, noise=0.002, seed=1, com=0.08):
    """Sample times and heights ``height(t)`` [m] plus white noise of ``noise`` m,
    ``SPC`` samples per cycle, and a constant bed centre of mass ``com`` [m]."""
    t = np.arange(0, duration, PERIOD / SPC)
    rng = np.random.default_rng(seed)
    y = height(t) + rng.normal(0, noise, t.size)
    return t, y, np.full(t.size, com)


def replay(t, y, c, duration=10.0):
    return sr.replay(t, y, c, period=PERIOD, min_climb=D_SMALL, duration=duration)


def test_rise_to_the_surface_stops_on_the_plateau_after_the_climb():
    # from 0.04 m to the surface 2 x 0.08 = 0.16 m, centred at 2 s, ~1 s wide
    t, y, c = synthetic(lambda t: 0.04 + 0.12 / (1 + np.exp(-(t - 2.0) / 0.25)))
    stop = replay(t, y, c)
    assert stop is not None and stop.reason == "plateau" and stop.rise_status != "did_not_rise"
    # the climb from 20 % to 80 % of it spans 2 -+ 0.35 s; the window must hold it, and the
    # run must go on past it for the end height (last 20 % of the run) to lie on the plateau
    assert 1.4 < stop.window[0] < 2.0 < stop.window[1] < 2.6
    assert stop.window[1] < 0.8 * stop.t and stop.t < 10.0
    assert stop.n_effective >= sr.MIN_EFFECTIVE


def test_a_pause_below_the_surface_is_not_the_plateau():
    # climbs to 0.10 m (below the surface at 0.16 m - d) and stays there: never at the
    # surface, so the rule lets it run its whole duration
    t, y, c = synthetic(lambda t: 0.04 + 0.06 / (1 + np.exp(-(t - 2.0) / 0.25)))
    assert replay(t, y, c) is None


def test_still_rising_at_the_end_runs_the_whole_duration():
    t, y, c = synthetic(lambda t: 0.04 + 0.012 * t)
    assert replay(t, y, c) is None


def test_no_climb_stops_at_the_no_rise_time():
    t, y, c = synthetic(lambda t: 0.04 + 0 * t)
    stop = replay(t, y, c)
    assert stop is not None and stop.reason == "no_rise" and stop.rise_status == "did_not_rise"
    assert stop.t == pytest.approx(sr.NO_RISE_TIME, abs=PERIOD / SPC)


def test_check_times():
    assert sr.check_times(10.0)[0] == sr.MIN_TIME
    assert np.allclose(np.diff(sr.check_times(10.0)), sr.CHECK_EVERY)
    assert sr.check_times(10.0)[-1] < 10.0
    assert sr.check_times(1.0).size == 0  # shorter than the first check: never stops


def test_stop_rule_validation_names_the_parameter_and_the_choices():
    with pytest.raises(ConfigError, match="numerics.stop_rule must be one of off, plateau") as e:
        Scene.preset("tiny").with_overrides({"numerics.stop_rule": "bogus"})
    assert e.value.parameter == "numerics.stop_rule"


def test_off_is_left_out_of_the_scene_and_renders_nothing():
    off, on = Scene(), Scene().with_overrides({"numerics.stop_rule": "plateau"})
    assert "stop_rule" not in off.to_dict()["numerics"]
    assert Scene().with_overrides({"numerics.stop_rule": "off"}).scene_hash() == off.scene_hash()
    assert on.to_dict()["numerics"]["stop_rule"] == "plateau"
    assert on.scene_hash() != off.scene_hash()  # a run with the rule is another run
    eng = get_engine("lammps")
    # the engine's loop ends the run, not the deck: only the scene-hash comment differs
    deck_on, deck_off = eng.render(on).splitlines(), eng.render(off).splitlines()
    differ = [a for a, b in zip(deck_on, deck_off, strict=True) if a != b]
    assert len(differ) == 1 and differ[0].startswith("# scene ")


def test_liggghts_is_refused():
    scene = Scene.preset("tiny").with_overrides({"numerics.stop_rule": "plateau"})
    with pytest.raises(ConfigError, match="needs the lammps engine") as e:
        run_scene(scene, "/nonexistent/never", engine="liggghts", progress=False)
    assert e.value.parameter == "numerics.stop_rule"


@pytest.fixture(scope="module")
def plateau_run(tmp_path_factory):
    """The tiny bed for up to 8 s with the rule on: its k = 3 intruder reaches the
    surface of the 5-row bed within 2 s, so the rule ends it at a check soon after."""
    scene = Scene.preset("tiny").with_overrides(
        {"numerics.duration": 8.0, "numerics.stop_rule": "plateau"}
    )
    return run_scene(scene, tmp_path_factory.mktemp("stop") / "run", progress=False)


@pytest.mark.engine
def test_engine_run_stops_on_the_plateau_and_records_why(plateau_run):
    rd = plateau_run
    meta, s = rd.meta, rd.samples
    assert meta["status"] == "complete" and meta["stop_reason"] == "plateau"
    stop = meta["stopped_at_s"]
    assert sr.MIN_TIME <= stop < 8.0 and meta["stop_rule"]["rule"] == "plateau"
    assert meta["stop_rule"]["parameters"] == sr.parameters()
    # the schedule recorded is what was sampled: the last sample is the check's
    dt = rd.scene.numerics.timestep
    assert meta["n_samples"] == s["t"].size == meta["schedule"]["n_samples"]
    assert s["step"][-1] == meta["schedule"]["production_steps"] == meta["stop_rule"]["stop_step"]
    assert s["t"][-1] == pytest.approx(stop, abs=dt)
    assert meta["schedule"]["planned_production_steps"] == round(8.0 / dt)
    assert meta["n_steps"] == meta["schedule"]["settle_steps"] + s["step"][-1]
    # the analysis of the shortened run sees the window the rule saw
    assert meta["rise"]["window"] == pytest.approx(meta["stop_rule"]["check"]["window"])
    # the same decision replayed offline on the trajectory the run wrote
    tr = rd.trajectory
    again = sr.replay(
        tr["t"].to_numpy(), tr["intruder_y"].to_numpy(), tr["bed_com_y"].to_numpy(),
        period=rd.scene.period, min_climb=D_SMALL, duration=8.0,
    )  # fmt: skip
    assert again is not None and again.t == pytest.approx(stop, abs=dt)


@pytest.mark.engine
def test_extend_refuses_a_run_made_with_the_rule(plateau_run):
    with pytest.raises(ConfigError, match="stop_rule") as e:
        extend_run(plateau_run.path, 9.0)
    assert e.value.parameter == "path"
    assert RunDir(plateau_run.path).meta["stop_reason"] == "plateau"  # untouched


@pytest.mark.engine
def test_rule_off_records_nothing_and_runs_the_whole_duration(tiny_run):
    meta = tiny_run.meta
    assert "stop_rule" not in meta and "stopped_at_s" not in meta
    assert "stop_rule" not in meta["scene"]["numerics"]
    assert meta["n_samples"] == meta["schedule"]["n_samples"]


@pytest.mark.engine
@pytest.mark.slow
def test_engine_run_that_does_not_rise_stops_at_the_no_rise_time(tmp_path):
    # Gamma = A w^2 / g = 0.7 < 1: the bed never leaves the floor, the intruder stays
    scene = Scene.preset("tiny").with_overrides(
        {"numerics.duration": 8.0, "numerics.stop_rule": "plateau", "vibration.amplitude": 2e-4}
    )
    meta = run_scene(scene, tmp_path / "run", progress=False).meta
    assert meta["stop_reason"] == "no_rise" and meta["rise"]["status"] == "did_not_rise"
    assert meta["stopped_at_s"] == pytest.approx(sr.NO_RISE_TIME, abs=scene.numerics.timestep)
    assert json.loads(json.dumps(meta["stop_rule"]))["check"]["rise_status"] == "did_not_rise"


@pytest.mark.engine
def test_cli_set_turns_the_rule_on(tmp_path):
    out = tmp_path / "run"
    args = ["--set", "numerics.stop_rule=plateau", "--set", "numerics.duration=6"]
    res = subprocess.run(
        [sys.executable, "-m", "vibroseg", "run", "--preset", "tiny", *args,
         "--out", str(out), "--no-progress"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    meta = RunDir(out).meta
    assert meta["scene"]["numerics"]["stop_rule"] == "plateau"
    assert meta["stop_reason"] == "plateau" and meta["stopped_at_s"] < 6.0


def test_cli_bad_stop_rule_is_one_line_exit_2_and_nothing_written(tmp_path):
    out = tmp_path / "never"
    res = subprocess.run(
        [sys.executable, "-m", "vibroseg", "run", "--preset", "tiny",
         "--set", "numerics.stop_rule=sometimes", "--out", str(out)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "numerics.stop_rule must be one of off, plateau" in lines[0]
    assert not out.exists()


@pytest.mark.engine
def test_a_resumed_run_stops_where_the_uninterrupted_one_does(tmp_path, plateau_run):
    # killed after the checkpoint at 2.0 s (the first check, which does not stop it): the
    # resumed run replays that check and ends at the same later one
    out = tmp_path / "run"
    over = {"numerics.duration": 8.0, "numerics.stop_rule": "plateau"}
    kill_after_checkpoint(out, over, checkpoint_every=0.5, step=100000)
    if RunDir.read_meta(out)["status"] == "complete":
        pytest.skip("the run finished before it could be killed")
    scene = plateau_run.scene
    done = run_scene(scene, out, progress=False, checkpoint_every=0.5, resume=True)
    alone = run_scene(scene, tmp_path / "alone", progress=False, checkpoint_every=0.5)
    assert done.meta["resumed"] and done.meta["stop_reason"] == "plateau"
    for key in ("stopped_at_s", "stop_reason", "schedule", "n_samples"):
        assert done.meta[key] == alone.meta[key], key
    assert done.meta["stop_rule"]["n_checks"] == alone.meta["stop_rule"]["n_checks"]
    assert np.array_equal(done.samples["x"], alone.samples["x"])  # bitwise, as resume is


def test_planned_cycles_keeps_h0_of_the_full_run_when_cut():
    # an intruder that starts to creep up within the first 0.5 s: h0 over 5 % of a 10 s
    # run (15 cycles) is higher than over 5 % of the 5 s the cut run holds (7 cycles)
    t, y, c = synthetic(lambda t: 0.04 + 0.004 * t, noise=0.0005)
    full = rise_speed(t, y, PERIOD, min_climb=D_SMALL, bed_com=c)
    cut = t <= 5.0
    args = dict(min_climb=D_SMALL, bed_com=c[cut])
    plain = rise_speed(t[cut], y[cut], PERIOD, **args)
    planned = rise_speed(
        t[cut], y[cut], PERIOD, planned_cycles=planned_cycles(10.0, PERIOD), **args
    )
    assert planned.h_start == pytest.approx(full.h_start, abs=1e-12)
    # 4 cycles of 0.004 m/s x 0.0335 s apart in the medians: about 0.0003 m
    assert plain.h_start < full.h_start - 2e-4
    # never fewer than the cycles present
    longer = rise_speed(t, y, PERIOD, planned_cycles=10, min_climb=D_SMALL, bed_com=c)
    assert longer.h_start == full.h_start


def test_rise_planned_cycles_only_with_the_rule_on():
    assert rise_planned_cycles(Scene()) is None  # every run before the rule: unchanged
    on = Scene().with_overrides({"numerics.stop_rule": "plateau"})
    assert rise_planned_cycles(on) == int(on.numerics.duration / on.period)


@pytest.mark.engine
def test_a_longer_campaign_with_the_rule_reruns_instead_of_extending(tmp_path):
    spec = CampaignSpec(k=(3.0,), seeds=(1,), workers=1)

    def scene(duration):
        return Scene.preset("tiny").with_overrides(
            {"numerics.duration": duration, "numerics.stop_rule": "plateau"}
        )

    sweep(tmp_path, spec, scene(0.05), progress=False)
    [entry] = Campaign(tmp_path).index.values()
    result = sweep(tmp_path, spec, scene(0.1), progress=False)
    assert result.counts == {"complete": 1}
    [new] = Campaign(tmp_path).index.values()
    rd = RunDir(tmp_path / new["dir"])
    assert "extensions" not in rd.meta and rd.meta["scene"]["numerics"]["duration"] == 0.1
    assert (tmp_path / entry["dir"]).is_dir()  # the old run is left as it was


def test_heights_are_the_trajectory_columns_the_rule_reads():
    rng = np.random.default_rng(3)
    n = 5
    rec = SampleRecorder(
        radius=np.full(n, 0.005),
        mass=rng.uniform(0.1, 0.3, n),
        kind=np.array([0, 1, 1, 1, 1], np.int8),
    )
    for i in range(7):
        rec.add(
            t=0.01 * i, step=10 * i, floor_y=0.0, x=rng.uniform(0, 0.1, (n, 2)),
            v=rng.normal(0, 1, (n, 2)), c_i=np.zeros(0), c_j=np.zeros(0),
            c_f=np.zeros((0, 2)), c_b=np.zeros((0, 2)),
        )  # fmt: skip
    cols = [TRAJECTORY_COLUMNS.index(c) for c in sr.HEIGHT_COLUMNS]
    whole = rec.trajectory_rows()[:, cols]
    # built in two pieces, as the driver does check by check: the same numbers exactly
    pieces = np.concatenate([sr.heights(rec, 0)[:3], sr.heights(rec, 3)])
    assert np.array_equal(pieces, whole)
