"""When things happen in a run: the floor's motion y(t) and the step schedule.

Both engines, their decks and the stability checks take the floor from
:class:`FloorMotion` (via ``Scene.floor_motion``), so changing the floor's motion
is one edit here; the engines' deck keywords (LAMMPS ``wiggle``, LIGGGHTS ``viblin``)
encode the cosine form and change with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from vibroseg.scene.model import Scene

_FROZEN = {"frozen": True, "slots": True, "kw_only": True}


#: The floor motion in words, recorded in every run's metadata.
FLOOR_MOTION = (
    "y_floor = -A cos(2 pi f t), t = 0 when the floor starts (mean 0, range -A..A); "
    "the paper's A sin(2 pi f t) up to a phase"
)


@dataclass(**_FROZEN)
class FloorMotion:
    """The floor: still at :attr:`rest` = -A while the bed settles, then
    y(t) = -A cos(2 pi f t) from t = 0 (:data:`FLOOR_MOTION`). Both engines, their
    decks and the stability checks take the floor from here."""

    amplitude: float
    frequency: float

    @property
    def rest(self) -> float:
        """Floor height while the bed settles, and the moving floor's reference [m]."""
        return -self.amplitude

    @property
    def period(self) -> float:
        """1/f [s]."""
        return 1.0 / self.frequency

    def y(self, t: float) -> float:
        """Floor height [m] at time ``t`` [s] since the floor started."""
        return -self.amplitude * np.cos(2 * np.pi * self.frequency * t)


@dataclass(frozen=True, slots=True)
class Schedule:
    """Step counts of one run: settle, production, and the sample steps
    (counted from the start of production)."""

    settle_steps: int
    production_steps: int
    sample_steps: np.ndarray

    @classmethod
    def for_scene(cls, scene: Scene) -> Schedule:
        n = scene.numerics
        dt = n.timestep
        production = int(round(n.duration / dt))
        spc = n.samples_per_cycle
        n_samples = int(math.floor(n.duration * scene.vibration.frequency * spc + 1e-9)) + 1
        times = np.arange(n_samples) * scene.period / spc
        steps = np.unique(np.clip(np.rint(times / dt).astype(np.int64), 0, production))
        return cls(int(round(n.settle_time / dt)), production, steps)
