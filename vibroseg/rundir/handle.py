"""The one handle on a run directory, :class:`RunDir`: metadata, scene, trajectory,
samples, and the analysis' record and profile."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibroseg import constants
from vibroseg.constants import META_FILE, RUN_SCHEMA, SAMPLES_FILE, TRAJECTORY_FILE
from vibroseg.errors import AnalysisError, ConfigError, RunIncompleteError
from vibroseg.records import FORCES_SCHEMA, Forces, RecordError, RunStatus
from vibroseg.rundir.commit import PROGRESS_FILE, read_json, recover
from vibroseg.rundir.samples import format_trajectory
from vibroseg.scene.model import Scene
from vibroseg.storage import atomic_write_bytes, atomic_write_json, atomic_write_text


class RunDir:
    """The one handle on a run directory: metadata, scene, trajectory, samples, and
    the analysis' forces and profile (after signac's ``Job``: file names as class
    attributes, documents loaded when first asked for).

    Parameters
    ----------
    path : directory written by :func:`vibroseg.run.execute.run_scene`.
    require_complete : refuse (``RunIncompleteError``) a run whose status is not
        ``complete``: a killed, unstable or failed run is never read as a result.
    """

    DECK_FILE = constants.DECK_FILE
    META_FILE = constants.META_FILE
    TRAJECTORY_FILE = constants.TRAJECTORY_FILE
    SAMPLES_FILE = constants.SAMPLES_FILE
    FORCES_FILE = constants.FORCES_FILE
    PROFILE_FILE = constants.PROFILE_FILE
    PROFILE_FIGURE = constants.PROFILE_FIGURE

    @classmethod
    def read_meta(cls, path: str | Path) -> dict[str, Any] | None:
        """``meta.json`` of the run directory ``path`` as written, or None when it is
        missing or unreadable (no schema or status check: for listings of runs)."""
        recover(path)
        return read_json(Path(path) / cls.META_FILE)

    @classmethod
    def read_checkpoint(cls, path: str | Path) -> dict[str, Any] | None:
        """The committed checkpoint record (step, t, stem) of the run in ``path``, or None."""
        return read_json(Path(path) / constants.CHECKPOINT_FILE)

    @classmethod
    def read_progress(cls, path: str | Path) -> dict[str, Any] | None:
        """The heartbeat of a running run (:data:`PROGRESS_FILE`), or None."""
        return read_json(Path(path) / PROGRESS_FILE)

    @classmethod
    def read_forces(cls, path: str | Path) -> Forces | None:
        """The analysis record (``forces.json``) of the run directory ``path``, or None
        when it is missing, not JSON, or not the layout this vibroseg writes (a file of a
        newer schema is refused: :class:`~vibroseg.records.RecordError`)."""
        file = Path(path) / cls.FORCES_FILE
        data = read_json(file)
        if not isinstance(data, dict):
            return None
        try:
            return Forces.from_json(data, where=str(file))
        except RecordError:
            if isinstance(data.get("schema"), int) and data["schema"] > FORCES_SCHEMA:
                raise
            return None

    def __init__(self, path: str | Path, *, require_complete: bool = True) -> None:
        self.path = Path(path)
        recover(self.path)
        meta_path = self.path / self.META_FILE
        if not meta_path.is_file():
            raise RunIncompleteError(f"{self.path} is not a run directory (no {META_FILE})")
        try:
            self.meta: dict[str, Any] = json.loads(meta_path.read_text())
        except json.JSONDecodeError as exc:
            raise RunIncompleteError(f"{meta_path} is not valid JSON: {exc}") from None
        if self.meta.get("schema") != RUN_SCHEMA:
            raise RunIncompleteError(
                f"{self.path}: run-directory schema {self.meta.get('schema')!r}, "
                f"this vibroseg reads {RUN_SCHEMA}"
            )
        if require_complete and not self.is_complete:
            why = self.meta.get("reason") or "no reason recorded (killed?)"
            raise RunIncompleteError(
                f"{self.path}: run status is {self.status!r}, not complete: {why}"
            )
        self._samples: dict[str, np.ndarray] | None = None
        self._forces: Forces | None = None

    @property
    def status(self) -> str:
        return str(self.meta.get("status"))

    @property
    def is_complete(self) -> bool:
        return (
            self.status == RunStatus.COMPLETE
            and (self.path / SAMPLES_FILE).is_file()
            and (self.path / TRAJECTORY_FILE).is_file()
        )

    @property
    def scene(self) -> Scene:
        return Scene.from_dict(self.meta["scene"])

    @property
    def trajectory(self) -> pd.DataFrame:
        """``trajectory.csv`` (columns ``TRAJECTORY_COLUMNS``)."""
        return pd.read_csv(self.path / self.TRAJECTORY_FILE)

    @classmethod
    def forces_valid(cls, path: str | Path) -> bool:
        """``forces.json`` of the run directory ``path`` exists and reads as the record
        (:meth:`read_forces`)."""
        return cls.read_forces(path) is not None

    @property
    def has_forces(self) -> bool:
        """This run's ``forces.json`` exists and reads as the record."""
        return self.forces_valid(self.path)

    @property
    def forces(self) -> Forces:
        """The analysis record (``forces.json``, loaded once); AnalysisError when it is
        missing, :class:`~vibroseg.records.RecordError` when it is not the layout."""
        if self._forces is None:
            path = self.path / self.FORCES_FILE
            if not path.is_file():
                raise AnalysisError(f"{path} not found: analyse the run first")
            try:
                data = json.loads(path.read_text())
            except json.JSONDecodeError as exc:
                raise RecordError(f"{path} is not valid JSON: {exc}") from None
            self._forces = Forces.from_json(data, where=str(path))
        return self._forces

    @property
    def profile(self) -> pd.DataFrame:
        """``profile.csv`` written by the analysis."""
        path = self.path / self.PROFILE_FILE
        if not path.is_file():
            raise AnalysisError(f"{path} not found: analyse the run first")
        return pd.read_csv(path, comment="#")

    def write_analysis(
        self, profile_text: str, forces: Forces, out: str | Path | None = None
    ) -> Path:
        """Write ``profile.csv`` and the record as ``forces.json`` into ``out`` (default:
        the run directory), atomically; return the folder."""
        folder = self.path if out is None else Path(out)
        atomic_write_text(folder / self.PROFILE_FILE, profile_text)
        atomic_write_json(folder / self.FORCES_FILE, forces.to_json())
        if folder == self.path:
            self._forces = None
        return folder

    @property
    def samples(self) -> dict[str, np.ndarray]:
        """The arrays of ``samples.npz`` (loaded once)."""
        if self._samples is None:
            with np.load(self.path / SAMPLES_FILE) as data:
                self._samples = {k: data[k] for k in data.files}
        return self._samples

    def write_truncated(self, dst: str | Path, t_max: float) -> RunDir:
        """A copy of this run in ``dst`` as if its vibration had ended at ``t_max`` [s]:
        the samples and trajectory rows at t <= t_max, meta.json with
        ``scene.numerics.duration = t_max`` and ``truncated_from`` (the source, its
        duration and CPU time). For run-length studies by analysis alone; the copy
        has the source's run id (it is no new run) and no checkpoint or deck."""
        duration = self.scene.numerics.duration
        if not (isinstance(t_max, int | float) and 0 < t_max <= duration):
            raise ConfigError(
                f"t_max must be in (0, {duration:g}] s (the run's duration); got {t_max!r}",
                parameter="t_max",
            )
        dst = Path(dst)
        dst.mkdir(parents=True, exist_ok=True)
        s = self.samples
        n = int(np.searchsorted(s["t"], t_max + 1e-9, side="right"))
        cut = int(s["c_ptr"][n])
        per_sample = ("t", "step", "floor_y", "x", "v", "engine_stress")
        per_contact = ("c_i", "c_j", "c_f", "c_b")
        per_particle = ("radius", "mass", "kind")
        other = sorted(set(s) - {*per_sample, *per_contact, *per_particle, "c_ptr"})
        if other:  # an array this method does not know how to cut
            raise AnalysisError(f"{self.path}: cannot truncate samples.npz array {other[0]!r}")
        arrays = {
            k: v[:n] if k in per_sample else v[:cut] if k in per_contact else v
            for k, v in s.items()
        }
        arrays["c_ptr"] = s["c_ptr"][: n + 1]
        buf = io.BytesIO()
        # allow_pickle is numpy's default, spelled out so that mypy does not match the
        # ** arrays against that bool parameter
        np.savez(buf, allow_pickle=True, **arrays)
        tr = self.trajectory
        tr = tr[tr["t"] <= t_max + 1e-9]
        meta = json.loads(json.dumps(self.meta))
        meta["scene"]["numerics"]["duration"] = float(t_max)
        meta["n_samples"] = n
        meta.pop("rise", None)  # the whole run's; the analysis recomputes it
        meta["truncated_from"] = {
            "path": str(self.path),
            "duration": duration,
            "cpu_time_s": self.meta.get("cpu_time_s"),
            "wall_time_s": self.meta.get("wall_time_s"),
        }
        atomic_write_bytes(dst / SAMPLES_FILE, buf.getvalue())
        atomic_write_text(dst / TRAJECTORY_FILE, format_trajectory(tr.to_numpy()))
        atomic_write_json(dst / META_FILE, meta)
        return RunDir(dst)
