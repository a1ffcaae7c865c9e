"""What every command of the viz stage shares: opening a run (complete runs only, as a
bad-input error), the stride and time checks, the output-name check, and the bed's
geometry as drawn.

Every library error here is a :class:`~vibroseg.errors.ConfigError` naming its Python
parameter (``run``, ``every``, ``times``, ``out``, ``fmt``, ``fps``, ``color``), so the
command line prints one line and exits 2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from vibroseg.errors import ConfigError, RunIncompleteError
from vibroseg.rundir import RunDir
from vibroseg.scene.initial import box_for
from vibroseg.scene.model import Scene


def open_run(run: RunDir | str | Path) -> RunDir:
    """The complete run at ``run``; anything else is a ConfigError (parameter ``run``)."""
    if isinstance(run, RunDir):
        return run
    try:
        return RunDir(run)
    except RunIncompleteError as exc:
        raise ConfigError(f"run {exc}", parameter="run") from None


def check_every(every: int) -> int:
    if isinstance(every, bool) or not isinstance(every, int | np.integer) or every < 1:
        raise ConfigError(
            f"every must be an integer >= 1 (take every N-th sample); got {every!r}",
            parameter="every",
        )
    return int(every)


def strided(n_samples: int, every: int) -> NDArray[np.int64]:
    """Sample indices 0, every, 2 every, ... below ``n_samples``."""
    return np.arange(0, n_samples, check_every(every), dtype=np.int64)


def samples_at(t: NDArray[np.float64], times: Sequence[float]) -> NDArray[np.int64]:
    """The sample nearest each of ``times`` [s]; a time outside [t_0, t_last] by more
    than one sample interval (so that a run's nominal duration still names its last
    sample) is a ConfigError (parameter ``times``)."""
    if len(times) == 0:
        raise ConfigError("times must name at least one time [s]", parameter="times")
    slack = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    out = []
    for value in times:
        if not (isinstance(value, int | float) and math.isfinite(value)):
            raise ConfigError(f"times must be numbers of seconds; got {value!r}", parameter="times")
        if value < t[0] - slack or value > t[-1] + slack:
            raise ConfigError(
                f"times: t = {value:g} s is outside the run, which spans {t[0]:g} to {t[-1]:.4g} s",
                parameter="times",
            )
        out.append(int(np.argmin(np.abs(t - value))))
    return np.asarray(out, dtype=np.int64)


def check_out(out: str | Path, suffixes: Sequence[str]) -> Path:
    """``out`` as a Path with one of ``suffixes`` (lower case, with the dot) in an
    existing folder."""
    path = Path(out)
    if path.suffix.lower() not in suffixes:
        raise ConfigError(
            f"out={path} must end in {' or '.join(suffixes)}; got {path.suffix or 'no suffix'!r}",
            parameter="out",
        )
    if not path.parent.is_dir():
        raise ConfigError(f"out={path}: folder {path.parent} does not exist", parameter="out")
    if path.is_dir():
        raise ConfigError(f"out={path} is a directory; give a file name", parameter="out")
    return path


@dataclass(frozen=True, slots=True)
class Bed:
    """The box as drawn and exported [m]: x from 0 to ``width`` (periodic unless
    ``side_walls``), the simulation box's y range ``ylo``..``yhi``, the lid at
    ``height`` when there is one, the floor's amplitude and the small diameter."""

    width: float
    height: float
    ylo: float
    yhi: float
    periodic: bool
    lid: bool
    amplitude: float
    d_small: float

    @classmethod
    def of(cls, scene: Scene) -> Bed:
        box = box_for(scene)
        g = scene.geometry
        return cls(
            width=g.width,
            height=g.height,
            ylo=box.ylo,
            yhi=box.yhi,
            periodic=not g.side_walls,
            lid=g.lid,
            amplitude=scene.vibration.amplitude,
            d_small=scene.particles.d_small,
        )
