"""Shared fixtures. Engine fixtures run the real LAMMPS on tiny beds (seconds)."""

from __future__ import annotations

from pathlib import Path

import pytest

from vibroseg.run.execute import run_scene
from vibroseg.scene.model import Scene

SHARED = Path(__file__).resolve().parents[1].parent / "shared"


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """The project's ../shared folder (paper, reference tables)."""
    if not SHARED.is_dir():
        pytest.skip("../shared is not present")
    return SHARED


@pytest.fixture()
def tiny_scene() -> Scene:
    """40 small discs and a k = 3 intruder in a 0.08 x 0.2 m box, dt = 2e-5 s."""
    return Scene.preset("tiny")


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory: pytest.TempPathFactory):
    """One complete tiny run on the real engine, shared by the tests that read it."""
    out = tmp_path_factory.mktemp("runs") / "tiny"
    return run_scene(Scene.preset("tiny"), out, progress=False)
