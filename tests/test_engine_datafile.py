"""The one reader and writer of engine files: data files and dumps round-trip exactly."""

from __future__ import annotations

import numpy as np

from vibroseg.engine.datafile import DataFile, DumpFrame, read_dump, write_data_file, write_dump
from vibroseg.scene.initial import box_for, make_initial_state
from vibroseg.scene.model import Scene
from vibroseg.studies.collision import collision


def test_data_file_round_trips(tmp_path):
    st = make_initial_state(Scene.preset("tiny"))
    write_data_file(st, tmp_path / "initial.data")
    lines = (tmp_path / "initial.data").read_text().splitlines()
    atoms = np.loadtxt(lines[lines.index("Atoms # sphere") + 2 :])
    assert atoms.shape == (st.n, 7)
    assert np.array_equal(atoms[:, 1], np.where(st.kind == 0, 2, 1))
    assert np.allclose(atoms[:, 4], st.x, rtol=0, atol=0)


def test_read_then_write_reproduces_the_file(tmp_path):
    path = write_data_file(make_initial_state(Scene.preset("tiny")), tmp_path / "a.data")
    data = DataFile.read(path)
    assert data.write(tmp_path / "b.data").read_text() == path.read_text()
    three = data.with_types(3).text()
    assert three == path.read_text().replace("2 atom types", "3 atom types", 1)


def test_velocities_round_trip(tmp_path):
    scene = Scene.preset("tiny")
    data = collision(scene, "small-large").data_file(box_for(scene))
    back = DataFile.read(data.write(tmp_path / "c.data"))
    assert back.n == 2 and back.n_types == 3
    assert np.array_equal(back.velocity, data.velocity)
    assert np.array_equal(back.x, data.x) and back.bounds == data.bounds


def test_dump_round_trips(tmp_path):
    rows = np.array([[1, 0.1, -0.2], [2, 1 / 3, 2e-17]])
    frames = [DumpFrame(0, ("id", "vx", "vy"), rows), DumpFrame(10, ("id", "vx", "vy"), rows[:0])]
    back = read_dump(write_dump(tmp_path / "d.dump", frames))
    assert [f.step for f in back] == [0, 10]
    assert np.array_equal(back[0].rows, rows) and back[1].rows.shape == (0, 3)
    assert np.array_equal(back[0].column("vy"), rows[:, 2])
    assert read_dump(tmp_path / "missing.dump") == []
