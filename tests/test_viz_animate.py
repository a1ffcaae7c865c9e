"""vibroseg animate / snapshot / fields on a real tiny run: the videos are decoded again
with imageio (ffmpeg for mp4, Pillow for GIF), the field numbers read back, and bad
input leaves nothing under the output name."""

from __future__ import annotations

import shutil
from pathlib import Path

import imageio.v2 as iio2
import imageio.v3 as iio
import numpy as np
import pandas as pd
import pytest

from vibroseg.cli import main
from vibroseg.rundir import RunDir
from vibroseg.viz.animate import animate_run, snapshot_run
from vibroseg.viz.bed import FRAME_PX
from vibroseg.viz.fields import fields_run

pytestmark = pytest.mark.engine


def _red_pixels(frame: np.ndarray) -> int:
    """Pixels of the intruder's red (#d62728), allowing for the encoder's colour error."""
    r, g, b = (frame[..., c].astype(int) for c in range(3))
    return int(((r > 170) & (g < 90) & (b < 90)).sum())


def test_mp4_has_every_frame_and_shows_the_intruder(tiny_run, tmp_path: Path) -> None:
    s = tiny_run.samples
    out = animate_run(tiny_run, tmp_path / "bed.mp4", every=4, fps=10, progress=False)
    reader = iio2.get_reader(out, format="FFMPEG")
    assert reader.count_frames() == len(range(0, s["t"].size, 4))
    frame = reader.get_data(0)
    assert frame.shape == (FRAME_PX[1], FRAME_PX[0], 3)
    # the intruder (k = 3: 0.03 m across in a 0.08 m wide box) covers a disc of red pixels
    px_per_m = frame.shape[1] * 0.84 / tiny_run.scene.geometry.width
    disc = np.pi * (0.5 * tiny_run.scene.d_large * px_per_m) ** 2
    assert 0.5 * disc < _red_pixels(frame) < 1.5 * disc
    reader.close()


def test_gif_speed_colour(tiny_run, tmp_path: Path) -> None:
    out = animate_run(tiny_run, tmp_path / "bed.gif", every=6, colour="speed", progress=False)
    frames = iio.imread(out, index=None)
    assert frames.shape[0] == len(range(0, tiny_run.samples["t"].size, 6))
    assert frames.shape[1:3] == (FRAME_PX[1], FRAME_PX[0])
    # speed colouring: the discs are no longer all one colour
    assert np.unique(frames[-1].reshape(-1, frames.shape[-1]), axis=0).shape[0] > 20


def test_snapshot_and_fields(tiny_run, tmp_path: Path) -> None:
    png = snapshot_run(tiny_run, [0.0, 0.1], tmp_path / "snap.png")
    img = iio.imread(png)
    assert img.shape[1] > img.shape[0] / 3  # two panels side by side
    res = fields_run(tiny_run, out=tmp_path / "fields.png")
    f = res["fields"]
    with np.load(res["npz"]) as z:
        np.testing.assert_array_equal(z["P"], f.map.P)
        assert z["nu"].shape == (f.map.grid.ny, f.map.grid.nx)
    table = pd.read_csv(res["csv"], comment="#")
    assert len(table) == f.map.grid.nx * f.map.grid.ny
    np.testing.assert_allclose(table["nu"].to_numpy(), f.map.nu.ravel(), rtol=1e-8)
    assert 0.3 < np.nanmax(f.map.nu) <= 1.0  # a packed bed somewhere, never over-full
    assert f.path is not None and len(f.path[0]) >= 1


def test_bad_input_is_one_line_exit_2_and_leaves_nothing(tiny_run, tmp_path: Path, capsys) -> None:
    """Through the real entry point, main(), in this process."""
    broken = tmp_path / "broken"
    shutil.copytree(tiny_run.path, broken)
    meta = (broken / RunDir.META_FILE).read_text().replace('"complete"', '"unstable"')
    (broken / RunDir.META_FILE).write_text(meta)
    run = str(tiny_run.path)
    out = tmp_path / "out"
    out.mkdir()
    cases = [
        (["animate", str(broken), "--out", str(out / "a.mp4")], "not complete"),
        (["export", str(broken), "--format", "extxyz", "--out", str(out / "a.xyz")], "unstable"),
        (["export", run, "--format", "vtk", "--out", str(out / "a.vtk")], "--format"),
        (["snapshot", run, "--t", "0,99", "--out", str(out / "s.png")], "--t"),
        (["animate", run, "--every", "0", "--out", str(out / "b.mp4")], "--every"),
        (["export", run, "--format", "extxyz", "--every", "-2"], "--every"),
        (["animate", run, "--out", str(out / "b.avi")], "--out"),
        (["fields", run, "--window", "50", "60", "--out", str(out / "f.png")], "--window"),
    ]
    for argv, needle in cases:
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0], (argv, err)
    assert list(out.iterdir()) == []
    assert not any(p.name.startswith(".") for p in tiny_run.path.iterdir())  # no temp left
