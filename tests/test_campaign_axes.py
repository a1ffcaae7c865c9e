"""Campaign axes (vibroseg.campaign.axes, the grid in campaign.spec): parsing, derived
axes, validation of every value before a run starts, and a real tiny sweep over an axis
with its summary columns, metadata, resume and map."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pandas as pd
import pytest
from test_campaign_fit import eq12_runs, write_campaign

from vibroseg.campaign import Campaign, spec_from_options
from vibroseg.campaign.axes import DERIVED, apply, columns, parse_vary
from vibroseg.campaign.executor import sweep
from vibroseg.campaign.fit import fit_campaign
from vibroseg.campaign.maps import map_table, write_map
from vibroseg.campaign.spec import plan_runs
from vibroseg.cli import main
from vibroseg.constants import GRAVITY
from vibroseg.errors import ConfigError, FitError
from vibroseg.scene.model import Scene

#: plan_runs needs an engine description only for the run id
INFO = {"name": "lammps", "version": 20250722}


def test_values_lists_ranges_and_types():
    axes = parse_vary(
        [
            "particles.density_large=500,1500,250",
            "particles.n_small=100:300:100",
            "derived.gamma=1.5:2.5:0.5",
        ]
    )
    assert axes["particles.density_large"] == (250.0, 500.0, 1500.0)  # sorted, floats
    assert axes["particles.n_small"] == (100, 200, 300)  # an integer key stays integer
    assert axes["derived.gamma"] == (1.5, 2.0, 2.5)  # STOP included
    assert parse_vary({"geometry.side_walls": [True, False]})["geometry.side_walls"] == (
        False,
        True,
    )
    assert parse_vary(["contact.friction=0:2"])["contact.friction"] == (0.0, 1.0, 2.0)  # step 1


@pytest.mark.parametrize(
    ("texts", "needle"),
    [
        (["particles.size_ratio=3,4"], "use k"),
        (["numerics.seed=1,2"], "use seeds"),
        (["particles.colour=1"], "valid keys of [particles]"),
        (["derived.depth=3"], "valid: derived.gamma"),
        (["density_large=3"], "not SECTION.KEY"),
        (["particles.n_small=1:5:0.5"], "takes integers"),
        (["particles.density_large=5:1:1"], "empty"),
        (["particles.density_large"], "SECTION.KEY=V1"),
        (["derived.gamma=2", "vibration.amplitude=0.001"], "both set vibration.amplitude"),
        (["derived.gamma=2", "derived.gamma_at_amplitude=3"], "same axis"),
        (["particles.density_large=a,b"], "takes numbers"),
    ],
)
def test_bad_axes_are_refused(texts, needle):
    with pytest.raises(ConfigError, match="vary") as exc:
        parse_vary(texts)
    assert needle in str(exc.value)


def test_derived_axes_set_scene_values_and_record_both():
    paper = Scene.preset("paper")
    s, rec = apply(paper, {"derived.gamma": 3.0})
    assert s.gamma == pytest.approx(3.0, rel=1e-12)  # round-off only
    assert s.vibration.frequency == paper.vibration.frequency
    assert rec == {"derived.gamma": 3.0, "vibration.amplitude": s.vibration.amplitude}
    s, rec = apply(paper, {"derived.gamma_at_amplitude": 3.0})
    assert s.gamma == pytest.approx(3.0, rel=1e-12)
    assert s.vibration.amplitude == paper.vibration.amplitude
    expected_f = math.sqrt(3.0 * GRAVITY / paper.vibration.amplitude) / (2 * math.pi)
    assert rec["vibration.frequency"] == pytest.approx(expected_f, rel=1e-12)
    s, rec = apply(paper, {"derived.density_ratio": 0.3})
    assert s.particles.density_large == pytest.approx(750.0, rel=1e-12)  # the paper's intruder
    s, rec = apply(paper, {"derived.depth_layers": 15})
    assert s.particles.n_small == 300  # the paper's bed is 15 rows of W / d = 20 discs
    # a derived axis is computed after the point's scene keys
    s, _ = apply(paper, {"vibration.frequency": 20.0, "derived.gamma": 2.0})
    assert s.gamma == pytest.approx(2.0, rel=1e-12) and s.vibration.frequency == 20.0
    assert columns({"derived.gamma": 1, "contact.friction": 0}) == [
        "derived.gamma",
        "vibration.amplitude",
        "contact.friction",
    ]
    assert set(DERIVED) == {
        "derived.gamma",
        "derived.gamma_at_amplitude",
        "derived.density_ratio",
        "derived.depth_layers",
    }


def test_grid_is_the_product_with_ids_names_and_keys():
    scene = Scene.preset("tiny")
    spec = spec_from_options(k="2.5,3", seeds=2, vary=["particles.density_large=500,5000"])
    tasks = plan_runs(scene, spec.k, spec.seeds, INFO, vary=spec.vary)
    assert len(tasks) == 2 * 2 * 2
    assert len({t.run_id for t in tasks}) == len(tasks) == len({t.key for t in tasks})
    t = next(t for t in tasks if t.k == 3 and t.seed == 2 and t.values[0][1] == 5000)
    assert t.scene.particles.density_large == 5000 and t.scene.particles.size_ratio == 3
    assert t.dirname == f"k3-density_large5000-s2-{t.run_id}"
    assert t.key == "3,2;particles.density_large=5000"
    # no axes: the names and keys of a k-only campaign are as before
    plain = plan_runs(scene, (3.0,), (1,), INFO)[0]
    assert plain.dirname == f"k3-s1-{plain.run_id}" and plain.key == "3,1" and not plain.values


def test_one_bad_value_refuses_the_whole_grid_naming_it():
    scene = Scene.preset("tiny")
    spec = spec_from_options(k="3", vary=["particles.density_large=500,-5,800"])
    with pytest.raises(ConfigError, match=r"particles.density_large = -5 is refused") as exc:
        spec.validate(scene)
    assert exc.value.parameter == "vary"
    # a value valid alone but not with every k: the intruder must fit the box
    wide = spec_from_options(k="3,9", vary=["geometry.width=0.08,0.2"])
    with pytest.raises(ConfigError, match="geometry.width = 0.08"):
        wide.validate(scene)


def test_cli_refuses_a_bad_value_before_anything_runs(tmp_path, capsys):
    out = tmp_path / "campaign"
    with pytest.raises(SystemExit) as exc:
        main(
            [
                "sweep",
                "--preset",
                "tiny",
                "--k",
                "3",
                "--vary",
                "numerics.timestep=2e-5,1e-3",
                "--out",
                str(out),
            ]
        )
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--vary numerics.timestep = 0.001 is refused" in err[0]
    assert not out.exists()


@pytest.mark.engine
def test_tiny_sweep_over_an_axis(tmp_path):
    """Real runs: 2 densities x 1 k x 1 seed, then resumed, then mapped."""
    scene = Scene.preset("tiny").with_overrides({"numerics.duration": 0.4})
    spec = spec_from_options(k="3", seeds=1, vary=["derived.density_ratio=0.2,2"], workers=2)
    out = tmp_path / "camp"
    first = sweep(out, spec, scene, progress=False)
    assert first.n_run == 2 and not first.failures
    camp = Campaign(out)
    df = camp.summary()
    assert list(df.columns[:4]) == ["k", "seed", "derived.density_ratio", "particles.density_large"]
    assert sorted(df["particles.density_large"]) == [500.0, 5000.0]
    for row in df.itertuples():
        meta = json.loads((out / row.dir / "meta.json").read_text())
        assert (
            meta["campaign"]["values"]["particles.density_large"]
            == meta["scene"]["particles"]["density_large"]
        )
        assert f"density_ratio{meta['campaign']['values']['derived.density_ratio']:g}" in row.dir
    again = sweep(out, spec, scene, progress=False)
    assert again.n_run == 0 and again.n_skipped == 2
    table = map_table(out, "derived.density_ratio", "k", "equilibrium_height")
    assert list(table["x"]) == [0.2, 2.0] and list(table["n_runs"]) == [1, 1]
    # the cell-level readings: climb of every complete run, U of every run with a fit
    climb = map_table(out, "derived.density_ratio", "k", "climb").set_index("x")["mean"]
    speed = map_table(out, "derived.density_ratio", "k", "fitted_speed").set_index("x")["mean"]
    for _, row in df.iterrows():  # one seed per cell: the mean is that run's value
        ratio = row["derived.density_ratio"]
        assert climb[ratio] == pytest.approx(row["h_end"] - row["h_start"], rel=1e-12)
        assert speed[ratio] == pytest.approx(row["U"], rel=1e-12, nan_ok=True)
    paths = write_map(out, "derived.density_ratio", "k", "rise_speed")
    assert paths["png"].stat().st_size > 0
    back = pd.read_csv(paths["csv"])
    assert list(back.columns[:2]) == ["derived.density_ratio", "k"]
    with pytest.raises(ConfigError, match="one of the campaign's axes"):
        map_table(out, "contact.friction", "k")
    # a group handle sees only its runs
    assert len(camp.group({"derived.density_ratio": 2.0}).summary()) == 1


def test_fit_alpha_fits_each_group_with_the_same_fit(tmp_path):
    """fit-alpha on a campaign with an axis: one fit per group, each identical to the fit
    of a k-only campaign holding that group's runs alone; a group with too few k is
    'insufficient' without stopping the others."""
    rng = np.random.default_rng(3)
    good = eq12_runs(rng, (4.0, 5.0, 6.0, 7.0), 3)
    short = eq12_runs(rng, (4.0, 5.0), 3)
    grouped = tmp_path / "grouped"
    parts = []
    for name, runs, mu in (("a", good, 0.0), ("b", short, 0.3)):
        write_campaign(tmp_path / name, runs)
        shutil.copytree(tmp_path / name / "runs", grouped / "runs" / name)
        part = pd.read_csv(tmp_path / name / "summary.csv")
        part["dir"] = [d.replace("runs/", f"runs/{name}/", 1) for d in part["dir"]]
        part.insert(2, "contact.friction", mu)
        parts.append(part)
    pd.concat(parts).to_csv(grouped / "summary.csv", index=False)
    spec = spec_from_options(k="4,5,6,7", vary=["contact.friction=0,0.3"])
    (grouped / "campaign.json").write_text(
        json.dumps({"spec": spec.to_dict(), "scene": Scene().to_dict()})
    )
    ref = fit_campaign(tmp_path / "a", n_boot=200, figure=False)
    with pytest.raises(FitError):
        fit_campaign(tmp_path / "b", n_boot=200, figure=False)
    rec = fit_campaign(grouped, n_boot=200, figure=False)
    assert rec["status"] == "ok" and rec["axes"] == ["contact.friction"]
    assert [g["status"] for g in rec["groups"]] == ["ok", "insufficient"]
    assert rec["groups"][0]["fit"] == ref["fit"]
    assert json.loads((grouped / "alpha_fit-friction0.json").read_text())["fit"] == ref["fit"]
    assert (grouped / "alpha_fit-friction0.3.json").is_file()


@pytest.mark.engine
def test_axis_sweep_on_dask(tmp_path):
    """The same grid through a real Dask LocalCluster (scheduler and worker processes on
    loopback): the runs and their axis columns are those of the local executor."""
    scene = Scene.preset("tiny").with_overrides({"numerics.duration": 0.2})
    spec = spec_from_options(
        k="3", seeds=1, vary=["contact.friction=0,0.3"], workers=1, executor="dask"
    )
    result = sweep(tmp_path / "camp", spec, scene, progress=False)
    assert result.n_run == 2 and not result.failures
    df = Campaign(tmp_path / "camp").summary()
    assert sorted(df["contact.friction"]) == [0.0, 0.3]
    assert set(df["status"]) == {"complete"}
