"""The samples of a run: :class:`SampleRecorder` collects each sample's state in memory
and writes ``samples.npz`` and ``trajectory.csv`` once (:func:`format_trajectory`)."""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vibroseg.constants import SAMPLES_FILE, TRAJECTORY_COLUMNS, TRAJECTORY_FILE
from vibroseg.storage import atomic_write_bytes, atomic_write_text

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
        # allow_pickle is numpy's default, spelled out so that mypy does not match the
        # ** arrays against that bool parameter
        np.savez(buf, allow_pickle=True, **self.arrays())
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
