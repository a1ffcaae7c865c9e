"""One contract for every engine: the protocol's shape against each registered engine's
signature and capabilities (vibroseg.engine.base), what a capability promises done by the
real engine on a tiny bed, and both engines' run directories read alike
(docs/run-directory.md): the same reader, the same keys, shapes and dtypes in
samples.npz, the same trajectory columns, and the same analysis."""

from __future__ import annotations

import dataclasses
import inspect
import shutil
from typing import Any

import numpy as np
import pytest

from vibroseg.analysis import AnalysisOptions, analyze
from vibroseg.constants import INITIAL_DATA_FILE, TRAJECTORY_COLUMNS, WALL_FLOOR
from vibroseg.engine import (
    Capabilities,
    Engine,
    EngineResult,
    Restartable,
    StopsEarly,
    engine_names,
    get_engine,
    run_options,
)
from vibroseg.engine.base import CAPABILITY_ARGUMENTS, CAPABILITY_FLAGS
from vibroseg.engine.datafile import write_data_file
from vibroseg.engine.restart import read_point
from vibroseg.errors import ConfigError
from vibroseg.run.execute import run_scene
from vibroseg.rundir import RunDir, SampleRecorder
from vibroseg.scene.initial import make_initial_state
from vibroseg.scene.model import Scene
from vibroseg.scene.schedule import Schedule

ENGINES = ("lammps", "liggghts")
#: The protocol of each capability that adds arguments to ``run``.
PROTOCOLS = {"stops_early": StopsEarly, "restartable": Restartable}


# ------------------------------------------------------------------ the protocol's shape
def _parameters(function: Any) -> dict[str, inspect.Parameter]:
    return dict(inspect.signature(function).parameters)


def _keywords(function: Any) -> dict[str, inspect.Parameter]:
    return {n: p for n, p in _parameters(function).items() if p.kind is p.KEYWORD_ONLY}


def _engine_class(name: str) -> type:
    return type(get_engine(name))


def test_the_registry_holds_both_engines_under_their_names():
    assert engine_names() == ENGINES
    for name in engine_names():
        engine = get_engine(name)
        assert engine.name == name and isinstance(engine.title, str) and engine.title
    with pytest.raises(ConfigError, match="engine must be one of lammps, liggghts"):
        get_engine("gromacs")


def test_capability_arguments_are_those_the_capability_protocols_add():
    base = set(_keywords(Engine.run))
    assert set(CAPABILITY_ARGUMENTS) == set(PROTOCOLS) <= set(CAPABILITY_FLAGS)
    for flag, protocol in PROTOCOLS.items():
        added = set(_keywords(protocol.run)) - base
        assert added == set(CAPABILITY_ARGUMENTS[flag]), flag
        assert base <= set(_keywords(protocol.run))


@pytest.mark.parametrize("name", ENGINES)
def test_every_engine_takes_exactly_what_its_capabilities_promise(name):
    """The arguments of an engine's run are the protocol's plus those of each capability
    it declares, with the protocols' defaults; no ``**kwargs`` swallows the others."""
    cls = _engine_class(name)
    caps = cls.capabilities
    assert isinstance(caps, Capabilities) and dataclasses.is_dataclass(caps)
    assert set(CAPABILITY_FLAGS) == {"in_process", "restartable", "stops_early", "live_checks"}
    run = _parameters(cls.run)
    assert not [p for p in run.values() if p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL)]
    positional = [n for n, p in run.items() if p.kind is not p.KEYWORD_ONLY]
    assert positional == [
        n for n, p in _parameters(Engine.run).items() if p.kind is not p.KEYWORD_ONLY
    ]
    expected = dict(_keywords(Engine.run))
    for flag, protocol in PROTOCOLS.items():
        if getattr(caps, flag):
            expected.update(_keywords(protocol.run))
    assert set(_keywords(cls.run)) == set(expected)
    for key, p in _keywords(cls.run).items():
        assert p.default == expected[key].default, key
    for method in ("info", "render", "collide"):
        assert list(_parameters(getattr(cls, method))) == list(
            _parameters(getattr(Engine, method))
        ), method
    # a capability it lacks comes with the reason, for the messages that refuse it
    lacks = [f for f in CAPABILITY_FLAGS if not getattr(caps, f)]
    assert bool(caps.limitation) == bool(lacks)


def test_the_engines_capabilities():
    lammps, liggghts = (get_engine(e).capabilities for e in ENGINES)
    assert lammps == Capabilities(
        in_process=True, restartable=True, stops_early=True, live_checks=True
    )
    assert not (liggghts.in_process or liggghts.restartable or liggghts.stops_early)
    assert not liggghts.live_checks
    assert engine_names(can="restartable") == engine_names(can="stops_early") == ("lammps",)
    with pytest.raises(ValueError, match="no capability"):
        engine_names(can="flies")


class _FirstCheck:
    """A run-length rule that ends the run at its only check time: what an engine asks
    of a rule is the protocol (vibroseg.engine.base.StopRule), nothing of the plateau
    rule's own."""

    name = "first"

    def __init__(self, at: float) -> None:
        self.at = at
        self.seen: list[int] = []

    def check_times(self) -> np.ndarray:
        return np.array([self.at])

    def rows(self, recorder: SampleRecorder, start: int) -> np.ndarray:
        return np.column_stack([recorder.t[start:], recorder.step[start:]])

    def decide(self, rows: np.ndarray, previous: Any) -> Any:
        self.seen.append(rows.shape[0])
        return dataclasses.make_dataclass("Check", [("stop", bool), ("t", float)])(
            True, float(rows[-1, 0])
        )

    def record(self, last: Any, *, step: int | None, n_checks: int) -> dict[str, Any]:
        return {"rule": self.name, "t": last.t if last else None, "step": step, "n": n_checks}


def test_options_an_engine_lacks_are_refused_naming_who_can():
    rule = _FirstCheck(0.1)
    for name in ENGINES:
        engine = get_engine(name)
        assert run_options(engine) == {}
        caps = engine.capabilities
        asks = {
            "stops_early": ({"stop_rule": rule}, "numerics.stop_rule"),
            "restartable": ({"checkpoint_every": 0.5}, "checkpoint_every"),
        }
        for flag, (kw, parameter) in asks.items():
            if getattr(caps, flag):
                assert run_options(engine, **kw) == kw
                continue
            with pytest.raises(ConfigError) as e:
                run_options(engine, **kw)
            assert e.value.parameter == parameter
            able = " or ".join(engine_names(can=flag))
            assert f"needs the {able} engine (the {name} engine {caps.limitation}" in str(e.value)


def _prepared(tmp_path, scene: Scene):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    write_data_file(make_initial_state(scene), run_dir / INITIAL_DATA_FILE)
    empty = SampleRecorder(np.zeros(0), np.zeros(0), np.zeros(0, np.int8))
    return run_dir, EngineResult(recorder=empty)


@pytest.mark.engine
@pytest.mark.parametrize("name", engine_names(can="stops_early"))
def test_an_engine_that_stops_early_ends_where_the_rule_it_is_handed_says(tmp_path, name):
    scene = Scene.preset("tiny")  # 0.2 s of vibration
    run_dir, result = _prepared(tmp_path, scene)
    rule = _FirstCheck(0.1)
    get_engine(name).run(scene, run_dir, result, progress=False, stop_rule=rule)
    schedule = Schedule.for_scene(scene)
    dt = scene.numerics.timestep
    samples = schedule.sample_steps[schedule.sample_steps >= 0]
    last = int(samples[samples * dt <= 0.1 + 1e-12][-1])
    # checked once, on every sample up to the last one at or before 0.1 s, and ended there
    rec = result.recorder
    assert rec.step[-1] == last and rule.seen == [len(rec)] == [int((samples <= last).sum())]
    assert result.stop == {"rule": "first", "t": rec.t[-1], "step": last, "n": 1}
    assert result.n_steps == schedule.settle_steps + last


@pytest.mark.engine
@pytest.mark.parametrize("name", engine_names(can="restartable"))
def test_a_restartable_engine_writes_its_final_point_under_the_stem_asked(tmp_path, name):
    scene = Scene.preset("tiny").with_overrides({"numerics.duration": 0.05})
    run_dir, result = _prepared(tmp_path, scene)
    get_engine(name).run(scene, run_dir, result, progress=False, final_stem="last")
    point = read_point(run_dir, "last")
    # the end of the production run, which the last sample need not fall on
    assert point is not None and point.step == Schedule.for_scene(scene).production_steps
    assert not (run_dir / "final.restart").exists()


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    if shutil.which("liggghts") is None:
        pytest.skip("liggghts not installed (apt-get install liggghts)")
    scene = Scene.preset("tiny")
    root = tmp_path_factory.mktemp("contract")
    for e in ENGINES:
        run_scene(scene, root / e, engine=e, progress=False)
    return {e: RunDir(root / e) for e in ENGINES}


@pytest.mark.liggghts
@pytest.mark.engine
def test_same_reader_same_arrays(runs):
    a, b = runs["lammps"].samples, runs["liggghts"].samples
    assert sorted(a) == sorted(b)
    for key in a:
        assert a[key].dtype == b[key].dtype, key
        if key.startswith("c_") and key != "c_ptr":
            assert a[key].shape[1:] == b[key].shape[1:], key
        else:
            assert a[key].shape == b[key].shape, key
    for s in (a, b):
        assert s["c_ptr"][-1] == s["c_i"].size == s["c_f"].shape[0] == s["c_b"].shape[0]
        assert s["kind"][0] == 0 and (s["kind"][1:] == 1).all()
    assert np.isnan(b["engine_stress"]).all()


@pytest.mark.liggghts
@pytest.mark.engine
def test_same_trajectory_and_meta(runs):
    for run in runs.values():
        assert tuple(run.trajectory.columns) == TRAJECTORY_COLUMNS
        assert run.meta["status"] == "complete" and "rise" in run.meta
    assert runs["liggghts"].meta["engine"]["name"] == "liggghts"
    assert not any(p.suffix == ".dump" for p in runs["liggghts"].path.iterdir())


@pytest.mark.liggghts
@pytest.mark.engine
def test_contacts_have_the_same_conventions(runs):
    """Pairs once each, walls coded, wall branch vectors from the contact point to the centre
    (f . b can be negative: the dashpot pulls while a contact separates, on both engines)."""
    for run in runs.values():
        s = run.samples
        i, j = s["c_i"], s["c_j"]
        assert ((j >= 0) | np.isin(j, [-1, -2])).all()
        assert (s["c_b"][j == -1, 1] > 0).all() and (s["c_b"][j == -2, 1] < 0).all()
        for p in range(len(s["t"])):
            sl = slice(s["c_ptr"][p], s["c_ptr"][p + 1])
            pairs = np.sort(np.stack([i[sl], j[sl]]), axis=0)[:, j[sl] >= 0]
            assert np.unique(pairs, axis=1).shape[1] == pairs.shape[1]


@pytest.mark.liggghts
@pytest.mark.engine
def test_analysis_reads_both(runs):
    keys = {}
    for e, run in runs.items():
        forces = analyze(run).forces.to_json()
        keys[e] = set(forces)
        assert "alpha" in forces and "dpdy" in forces and "status" in forces
    assert keys["lammps"] == keys["liggghts"]


@pytest.fixture(scope="module")
def still(tmp_path_factory):
    """The tiny bed settled on a still floor, on both engines."""
    if shutil.which("liggghts") is None:
        pytest.skip("liggghts not installed (apt-get install liggghts)")
    scene = Scene.preset("tiny").with_overrides(
        {"vibration.amplitude": 0.0, "numerics.duration": 0.2, "numerics.settle_time": 0.6}
    )
    root = tmp_path_factory.mktemp("still")
    return {e: run_scene(scene, root / e, engine=e, progress=False) for e in ENGINES}


@pytest.fixture(scope="module")
def vibrated(tmp_path_factory):
    """The tiny bed vibrated for 2 s (the 0.2 s default ends with the bed in flight)."""
    if shutil.which("liggghts") is None:
        pytest.skip("liggghts not installed (apt-get install liggghts)")
    scene = Scene.preset("tiny").with_overrides(
        {"numerics.duration": 2.0, "numerics.samples_per_cycle": 32}
    )
    root = tmp_path_factory.mktemp("vibrated")
    return {e: run_scene(scene, root / e, engine=e, progress=False) for e in ENGINES}


@pytest.mark.liggghts
@pytest.mark.engine
@pytest.mark.parametrize("engine", ENGINES)
def test_floor_carries_the_weight_and_sigma_yy_is_hydrostatic_at_rest(still, engine):
    run = still[engine]
    s = run.samples
    g = run.meta["derived"]["gravity"]
    weight = s["mass"].sum() * g
    last = slice(s["c_ptr"][-2], s["c_ptr"][-1])
    floor = s["c_j"][last] == WALL_FLOOR
    # settled for 0.6 s: residual kinetic energy ~1e-6 J against 80 N of weight, so the
    # floor force is the weight to 1e-3 (a missing contact would cost ~2 N, 2.5 %)
    assert s["c_f"][last][floor, 1].sum() == pytest.approx(weight, rel=1e-3)
    p = analyze(run, AnalysisOptions(slab_height=0.01)).profile
    # the same bound slab by slab: 1e-3 of the floor stress (about 1 Pa of 1000 Pa)
    np.testing.assert_allclose(p.sigma_yy, p.hydrostatic, rtol=0, atol=1e-3 * p.hydrostatic.max())


@pytest.mark.liggghts
@pytest.mark.engine
def test_both_engines_settle_to_the_same_stress(still):
    # the same bed from the same start: the settled column weighs the same (masses exact),
    # and the slab stresses agree to the 1e-3 of the floor stress each meets the sum rule with
    a, b = (analyze(still[e], AnalysisOptions(slab_height=0.01)).profile for e in ENGINES)
    np.testing.assert_allclose(
        a.hydrostatic, b.hydrostatic, rtol=0, atol=2e-3 * a.hydrostatic.max()
    )
    np.testing.assert_allclose(a.sigma_yy, b.sigma_yy, rtol=0, atol=2e-3 * a.hydrostatic.max())


@pytest.mark.liggghts
@pytest.mark.engine
@pytest.mark.parametrize("engine", ENGINES)
def test_vibrated_sum_rule_on_both_engines(vibrated, engine):
    run = vibrated[engine]
    p = analyze(run).profile
    A = run.scene.vibration.amplitude
    # slabs wholly above the floor's highest position, holding >= 5 % of the peak density
    sel = (p.y_lo > A) & (p.rho_bulk > 0.05 * p.rho_bulk.max())
    assert sel.sum() >= 5
    z = ((p.sigma_yy - p.hydrostatic) / np.hypot(p.sigma_yy_err, p.hydrostatic_err))[sel]
    # standard errors from whole-cycle blocks: no slab beyond 3, rms near 1
    assert np.abs(z).max() < 3.0
    assert np.sqrt((z**2).mean()) < 1.5
