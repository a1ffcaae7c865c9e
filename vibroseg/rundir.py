"""The run directory: writing it so that a killed run never reads as complete,
and reading it back for the analysis (which never knows which engine wrote it).

Layout (docs/run-directory.md): ``deck.lmp``, ``initial.data``, ``meta.json``,
``trajectory.csv``, ``samples.npz``, ``engine.log``. Every file is written to a
temporary name and renamed into place; ``meta.json`` is written first with
status ``running`` and last with the final status, so ``status == "complete"``
is the commit marker of a run.
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vibroseg import constants
from vibroseg.constants import (
    META_FILE,
    RUN_SCHEMA,
    SAMPLES_FILE,
    STATUS_COMPLETE,
    TRAJECTORY_COLUMNS,
    TRAJECTORY_FILE,
)
from vibroseg.errors import AnalysisError, ConfigError, RunIncompleteError
from vibroseg.scene.model import Scene
from vibroseg.storage import atomic_write_bytes, atomic_write_json, atomic_write_text

__all__ = [
    "RunDir",
    "SampleRecorder",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
]


def prepare_run_dir(path: str | Path, *, overwrite: bool = False) -> Path:
    """Create an empty run directory; refuse a non-empty one unless ``overwrite``."""
    path = Path(path)
    if path.exists():
        if not path.is_dir():
            raise ConfigError(f"out={path} exists and is not a directory", parameter="out")
        if any(path.iterdir()):
            if not overwrite:
                raise ConfigError(
                    f"out={path} is not empty; choose a new directory or pass overwrite=True",
                    parameter="out",
                )
            for child in path.iterdir():
                if child.is_file() or child.is_symlink():
                    child.unlink()
    path.mkdir(parents=True, exist_ok=True)
    # absolute: the engine changes into the run directory to resolve the deck's files
    return path.resolve()


#: Key of the engine's slab average in samples.npz (``numerics.stress_average_every``).
AVERAGE_KEY = "stress_average"


@dataclass
class SampleRecorder:
    """Collects per-sample state in memory and writes ``samples.npz`` once.

    Particle arrays are in engine order with the intruder (when present) at
    index 0. A contact row is (i, j, f, b): ``f`` is the force on particle i
    from its partner j, ``b`` the branch vector from the partner to i
    (x_i - x_j, minimum image) or, for a wall (j < 0), from the contact point to
    the centre of i. So f (x) b is compressive-positive for a repulsive contact.
    ``periodic_width`` [m], when the box is periodic in x, wraps every recorded x
    into [0, W): an engine lets atoms drift up to a neighbour skin out of the box
    between re-neighbourings.
    """

    radius: np.ndarray
    mass: np.ndarray
    kind: np.ndarray
    periodic_width: float | None = None
    t: list[float] = field(default_factory=list)
    step: list[int] = field(default_factory=list)
    floor_y: list[float] = field(default_factory=list)
    x: list[np.ndarray] = field(default_factory=list)
    v: list[np.ndarray] = field(default_factory=list)
    c_i: list[np.ndarray] = field(default_factory=list)
    c_j: list[np.ndarray] = field(default_factory=list)
    c_f: list[np.ndarray] = field(default_factory=list)
    c_b: list[np.ndarray] = field(default_factory=list)
    engine_stress: list[np.ndarray] = field(default_factory=list)
    #: the engine's slab average (``numerics.stress_average_every``): end step and
    #: (n_slabs, columns) values of each block, and the layout (slab edges, column names)
    average_step: list[int] = field(default_factory=list)
    average: list[np.ndarray] = field(default_factory=list)
    average_layout: dict[str, Any] | None = None

    def add_average(self, *, step: int, values: np.ndarray, layout: dict[str, Any]) -> None:
        """One block of the engine's slab average, ending at ``step``."""
        self.average_layout = self.average_layout or {
            "edges": layout["y0"] + layout["h"] * np.arange(layout["n_slabs"] + 1),
            "columns": np.array(layout["columns"]),
            "every": layout["every"],
            "repeat": layout["repeat"],
        }
        self.average_step.append(int(step))
        self.average.append(np.asarray(values, dtype=float))

    def add(
        self,
        *,
        t: float,
        step: int,
        floor_y: float,
        x: np.ndarray,
        v: np.ndarray,
        c_i: np.ndarray,
        c_j: np.ndarray,
        c_f: np.ndarray,
        c_b: np.ndarray,
        engine_stress: np.ndarray | None = None,
    ) -> None:
        self.t.append(float(t))
        self.step.append(int(step))
        self.floor_y.append(float(floor_y))
        pos = np.array(x, dtype=float).reshape(-1, 2)
        if self.periodic_width is not None:
            pos[:, 0] = np.mod(pos[:, 0], self.periodic_width)
        self.x.append(pos)
        self.v.append(np.asarray(v, dtype=float).reshape(-1, 2))
        self.c_i.append(np.asarray(c_i, dtype=np.int32))
        self.c_j.append(np.asarray(c_j, dtype=np.int32))
        self.c_f.append(np.asarray(c_f, dtype=float).reshape(-1, 2))
        self.c_b.append(np.asarray(c_b, dtype=float).reshape(-1, 2))
        stress = np.full(6, np.nan) if engine_stress is None else np.asarray(engine_stress, float)
        self.engine_stress.append(stress)

    def __len__(self) -> int:
        return len(self.t)

    @classmethod
    def from_arrays(
        cls, arrays: dict[str, np.ndarray], *, periodic_width: float | None = None
    ) -> SampleRecorder:
        """A recorder holding the samples of :meth:`arrays` (a run being continued)."""
        rec = cls(
            radius=arrays["radius"],
            mass=arrays["mass"],
            kind=arrays["kind"],
            periodic_width=periodic_width,
        )
        ptr = arrays["c_ptr"]
        for n in range(arrays["t"].size):
            sl = slice(int(ptr[n]), int(ptr[n + 1]))
            rec.t.append(float(arrays["t"][n]))
            rec.step.append(int(arrays["step"][n]))
            rec.floor_y.append(float(arrays["floor_y"][n]))
            rec.x.append(arrays["x"][n])
            rec.v.append(arrays["v"][n])
            rec.c_i.append(arrays["c_i"][sl])
            rec.c_j.append(arrays["c_j"][sl])
            rec.c_f.append(arrays["c_f"][sl])
            rec.c_b.append(arrays["c_b"][sl])
            rec.engine_stress.append(arrays["engine_stress"][n])
        if AVERAGE_KEY in arrays:
            rec.average_step = [int(x) for x in arrays[AVERAGE_KEY + "_step"]]
            rec.average = list(arrays[AVERAGE_KEY])
            rec.average_layout = {
                k: arrays[f"{AVERAGE_KEY}_{k}"] for k in ("edges", "columns", "every", "repeat")
            }
        return rec

    def arrays(self) -> dict[str, np.ndarray]:
        counts = np.array([a.size for a in self.c_i], dtype=np.int64)
        ptr = np.concatenate([[0], np.cumsum(counts)])
        empty2 = np.zeros((0, 2))
        return {
            "t": np.asarray(self.t),
            "step": np.asarray(self.step, dtype=np.int64),
            "floor_y": np.asarray(self.floor_y),
            "x": np.stack(self.x) if self.x else np.zeros((0, self.radius.size, 2)),
            "v": np.stack(self.v) if self.v else np.zeros((0, self.radius.size, 2)),
            "radius": self.radius,
            "mass": self.mass,
            "kind": self.kind,
            "c_ptr": ptr,
            "c_i": np.concatenate(self.c_i) if self.c_i else np.zeros(0, np.int32),
            "c_j": np.concatenate(self.c_j) if self.c_j else np.zeros(0, np.int32),
            "c_f": np.concatenate(self.c_f) if self.c_f else empty2,
            "c_b": np.concatenate(self.c_b) if self.c_b else empty2,
            "engine_stress": np.stack(self.engine_stress)
            if self.engine_stress
            else np.zeros((0, 6)),
            **self._average_arrays(),
        }

    def _average_arrays(self) -> dict[str, np.ndarray]:
        """``stress_average`` (blocks, slabs, columns), its steps and layout, if any."""
        if (lay := self.average_layout) is None:
            return {}
        out = {f"{AVERAGE_KEY}_{k}": np.asarray(v) for k, v in lay.items()}
        out[AVERAGE_KEY + "_step"] = np.asarray(self.average_step, dtype=np.int64)
        out[AVERAGE_KEY] = np.stack(self.average)
        return out

    def trajectory_rows(self) -> np.ndarray:
        """One row per sample in the order of ``TRAJECTORY_COLUMNS``."""
        x = np.stack(self.x)
        v = np.stack(self.v)
        small = self.kind != 0
        has_large = bool((self.kind == 0).any())
        m = self.mass
        ke = 0.5 * np.einsum("n,snk,snk->s", m, v, v)
        com = (x[:, small, 1] * m[small]).sum(axis=1) / m[small].sum()
        nan = np.full(len(self), np.nan)
        return np.column_stack(
            [
                np.asarray(self.t),
                np.asarray(self.step),
                np.asarray(self.floor_y),
                x[:, 0, 0] if has_large else nan,
                x[:, 0, 1] if has_large else nan,
                v[:, 0, 1] if has_large else nan,
                com,
                ke,
            ]
        )

    def write(self, run_dir: Path, *, suffix: str = "") -> np.ndarray:
        """Write ``samples.npz`` and ``trajectory.csv`` (with ``suffix`` appended to
        their names) atomically; return the trajectory rows written."""
        buf = io.BytesIO()
        # uncompressed: float64 positions and forces barely compress, and zlib cost
        # about 5 % of a run's wall time
        np.savez(buf, **self.arrays())
        atomic_write_bytes(run_dir / (SAMPLES_FILE + suffix), buf.getvalue())
        rows = self.trajectory_rows()
        atomic_write_text(run_dir / (TRAJECTORY_FILE + suffix), format_trajectory(rows))
        return rows


def format_trajectory(rows: np.ndarray) -> str:
    out = io.StringIO()
    out.write(",".join(TRAJECTORY_COLUMNS) + "\n")
    for row in rows:
        out.write(
            ",".join(
                f"{v:.0f}" if c == "step" else f"{v:.9g}"
                for c, v in zip(TRAJECTORY_COLUMNS, row, strict=True)
            )
        )
        out.write("\n")
    return out.getvalue()


#: A running run's heartbeat: step, total steps, steps/s, written by the engine.
PROGRESS_FILE = "progress.json"
#: Least wall time [s] between two heartbeats.
PROGRESS_EVERY_S = 2.0


def write_progress(path: str | Path, *, step: int, total: int, steps_per_s: float) -> None:
    """Write the heartbeat of the run in ``path`` (read by ``vibroseg status``)."""
    atomic_write_json(
        Path(path) / PROGRESS_FILE,
        {"step": int(step), "total_steps": int(total), "steps_per_s": steps_per_s},
    )


#: The new meta.json of a run whose files are being replaced (``vibroseg extend``),
#: with the renames still to do: its presence is the commit point (see commit_files).
PENDING_FILE = "meta.pending.json"


def commit_files(
    path: str | Path, meta: dict[str, Any], renames: dict[str, str], remove: tuple[str, ...] = ()
) -> None:
    """Replace several files of the run directory ``path`` as one step: write
    :data:`PENDING_FILE` (the new ``meta`` and the ``renames`` temporary -> final
    name, the files to ``remove``), then do them, then rename it to meta.json.
    Killed before the pending file is written, the run is as it was; after, the
    next :class:`RunDir` or :meth:`RunDir.read_meta` of it finishes the job."""
    path = Path(path)
    atomic_write_json(
        path / PENDING_FILE, {"meta": meta, "renames": renames, "remove": list(remove)}
    )
    recover(path)


def recover(path: str | Path) -> None:
    """Finish a :func:`commit_files` that was cut off (nothing to do without one)."""
    path = Path(path)
    pending = _read_json(path / PENDING_FILE)
    if pending is None:
        return
    for tmp, final in pending["renames"].items():
        if (path / tmp).exists():
            os.replace(path / tmp, path / final)
    for name in pending["remove"]:
        (path / name).unlink(missing_ok=True)
    atomic_write_json(path / META_FILE, pending["meta"])
    (path / PENDING_FILE).unlink(missing_ok=True)


def _read_json(path: Path) -> dict[str, Any] | None:
    """The JSON object in ``path``, or None when it is missing or not valid JSON."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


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
        return _read_json(Path(path) / cls.META_FILE)

    @classmethod
    def read_checkpoint(cls, path: str | Path) -> dict[str, Any] | None:
        """The committed checkpoint record (step, t, stem) of the run in ``path``, or None."""
        return _read_json(Path(path) / constants.CHECKPOINT_FILE)

    @classmethod
    def read_progress(cls, path: str | Path) -> dict[str, Any] | None:
        """The heartbeat of a running run (:data:`PROGRESS_FILE`), or None."""
        return _read_json(Path(path) / PROGRESS_FILE)

    @classmethod
    def read_forces(cls, path: str | Path) -> dict[str, Any] | None:
        """``forces.json`` of the run directory ``path``, or None when missing or unreadable."""
        return _read_json(Path(path) / cls.FORCES_FILE)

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
        self._forces: dict[str, Any] | None = None

    @property
    def status(self) -> str:
        return str(self.meta.get("status"))

    @property
    def is_complete(self) -> bool:
        return (
            self.status == STATUS_COMPLETE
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
        """``forces.json`` of the run directory ``path`` exists, parses, and has the
        documented keys."""
        data = cls.read_forces(path)
        return isinstance(data, dict) and {"status", "alpha"} <= set(data)

    @property
    def has_forces(self) -> bool:
        """This run's ``forces.json`` exists, parses, and has the documented keys."""
        return self.forces_valid(self.path)

    @property
    def forces(self) -> dict[str, Any]:
        """``forces.json`` written by the analysis (loaded once)."""
        if self._forces is None:
            path = self.path / self.FORCES_FILE
            if not path.is_file():
                raise AnalysisError(f"{path} not found: analyse the run first")
            self._forces = json.loads(path.read_text())
        return self._forces

    @property
    def profile(self) -> pd.DataFrame:
        """``profile.csv`` written by the analysis."""
        path = self.path / self.PROFILE_FILE
        if not path.is_file():
            raise AnalysisError(f"{path} not found: analyse the run first")
        return pd.read_csv(path, comment="#")

    def write_analysis(
        self, profile_text: str, forces: dict[str, Any], out: str | Path | None = None
    ) -> Path:
        """Write ``profile.csv`` and ``forces.json`` into ``out`` (default: the run
        directory), atomically; return the folder."""
        folder = self.path if out is None else Path(out)
        atomic_write_text(folder / self.PROFILE_FILE, profile_text)
        atomic_write_json(folder / self.FORCES_FILE, forces)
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
        np.savez(buf, **arrays)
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
