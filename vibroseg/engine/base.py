"""The engine boundary: one small interface, a registry, and what every engine shares.

Nothing outside ``vibroseg.engine`` knows which engine produced a run
directory. An engine takes a validated scene and a prepared run directory
(initial configuration already written) and fills it: the deck it ran, the
engine log, the samples (through :class:`vibroseg.rundir.SampleRecorder`) and
its own description for the metadata. Each engine owns every deck it runs: the
bed (:meth:`Engine.render`, :meth:`Engine.run`) and the two-body collision
(:meth:`Engine.collide`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from vibroseg.constants import ENGINES
from vibroseg.engine.datafile import DataFile
from vibroseg.errors import ConfigError
from vibroseg.rundir import SampleRecorder
from vibroseg.scene.model import Scene

#: Steps between stability checks while the bed settles (every engine).
SETTLE_CHECK_STEPS = 5000
#: Lines of the engine log quoted in an error.
LOG_TAIL_LINES = 20


@dataclass
class EngineResult:
    """What an engine reports about a finished (or failed) integration."""

    recorder: SampleRecorder
    n_steps: int = 0
    wall_time_s: float = 0.0
    #: CPU seconds of the thread that drove an in-process engine (None: not measured,
    #: e.g. an engine in a child process); unlike the wall time, it does not grow when
    #: other work shares the cores, so it is what cost studies compare
    cpu_time_s: float | None = None
    max_overlap: float = 0.0
    #: The run-length rule's record (vibroseg.engine.stop_rule.record) when
    #: ``numerics.stop_rule`` is on, else None
    stop: dict | None = None

    @property
    def steps_per_s(self) -> float:
        return self.n_steps / self.wall_time_s if self.wall_time_s > 0 else float("nan")


class Engine(Protocol):
    """What every engine implements."""

    name: str

    def info(self) -> dict[str, Any]:
        """Name, version and capabilities, recorded in meta.json."""
        ...

    def render(self, scene: Scene) -> str:
        """The full deck text for ``scene``."""
        ...

    def run(
        self,
        scene: Scene,
        run_dir: Path,
        result: EngineResult,
        *,
        progress: bool,
        checkpoint_every: float = 0.0,
        restart: Any = None,
    ) -> None:
        """Integrate ``scene`` in ``run_dir``, filling ``result`` as it goes (so a
        failure part way still leaves what was measured). ``checkpoint_every`` [s]
        and ``restart`` (a :class:`vibroseg.engine.restart.RestartPoint` to continue
        from) are for engines that can restart; others refuse them (ConfigError)."""
        ...

    def collide(
        self, scene: Scene, data: DataFile, *, steps: int, wall: bool, folder: Path
    ) -> np.ndarray:
        """Run the two bodies of ``data`` for ``steps`` steps with the bed's contact
        model (no gravity, no Cundall damping; a still floor at y = 0 when ``wall``)
        in ``folder``; the final velocities (n, 2) [m/s] in id order. Raises
        :class:`vibroseg.errors.EngineError` when the integration fails."""
        ...


_REGISTRY: dict[str, Callable[[], Engine]] = {}


def register(name: str) -> Callable[[type], type]:
    """Class decorator: make ``get_engine(name)`` build this engine."""

    def decorate(cls: type) -> type:
        _REGISTRY[name] = cls
        return cls

    return decorate


def get_engine(name: str) -> Engine:
    """The engine called ``name`` (one of :data:`vibroseg.constants.ENGINES`)."""
    if name not in _REGISTRY:
        raise ConfigError(f"engine must be one of {', '.join(ENGINES)}; got {name!r}")
    return _REGISTRY[name]()
