"""Two-body head-on collisions with the scene's contact model: the restitution check.

One collision per pair type of the bed (small-small, small-large, small-wall,
large-wall), built from the scene's sizes, densities, stiffnesses and damping
ratio, and measured on either engine with the same contact model as the bed deck
(each engine owns its two-body deck: :meth:`vibroseg.engine.base.Engine.collide`).
The engine tests, the stability map and the engine comparison all measure
restitution through :func:`restitution`.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vibroseg.engine import DEFAULT_ENGINE, get_engine
from vibroseg.engine.datafile import DataFile
from vibroseg.errors import ConfigError, EngineError
from vibroseg.scene.initial import Z_HALF, Box, box_for
from vibroseg.scene.model import Scene

#: The pair types of the bed (the wall is the floor's material).
PAIR_TYPES = ("small-small", "small-large", "small-wall", "large-wall")
#: Approach speed of the two bodies [m/s] (about the floor's peak speed).
COLLISION_SPEED = 1.0
#: Gap between the surfaces at the start [m].
COLLISION_GAP = 1.0e-4
#: Contact durations the run covers after first touch (a coarse step lengthens contacts).
CONTACT_MARGIN = 4.0


@dataclass(frozen=True, slots=True)
class Collision:
    """A two-body scene: particles (type, diameter, density, x, y, vx, vy) and whether a
    still floor at y = 0 takes part; ``steps`` covers approach and contact with margin."""

    pair: str
    atoms: list[tuple[int, float, float, float, float, float, float]]
    wall: bool
    steps: int

    def data_file(self, box: Box) -> DataFile:
        """The data file (``atom_style sphere``, 3 types: the third is LIGGGHTS' wall
        material) with the initial velocities."""
        t, d, rho, x, y, vx, vy = (list(col) for col in zip(*self.atoms, strict=True))
        return DataFile(
            title="vibroseg two-body collision",
            n_types=3,
            bounds=(box.xlo, box.xhi, box.ylo, box.yhi, -Z_HALF, Z_HALF),
            type=np.array(t, dtype=np.int64),
            diameter=np.array(d, dtype=float),
            density=np.array(rho, dtype=float),
            x=np.array(x, dtype=float),
            y=np.array(y, dtype=float),
            velocity=np.column_stack([vx, vy]).astype(float),
        )

    def restitution(self, v_after: np.ndarray) -> float:
        """Normal restitution from the velocities after the collision (id order)."""
        if self.wall:
            return float(v_after[0, 1] / -self.atoms[0][6])
        v_before = self.atoms[1][5] - self.atoms[0][5]
        return float((v_after[1, 0] - v_after[0, 0]) / -v_before)


def collision(
    scene: Scene, pair: str, *, gap: float = COLLISION_GAP, speed: float = COLLISION_SPEED
) -> Collision:
    """The two-body scene of ``pair`` (one of :data:`PAIR_TYPES`) with the scene's sizes
    and densities, the surfaces ``gap`` [m] apart, approaching at ``speed`` [m/s]."""
    if pair not in PAIR_TYPES:
        raise ConfigError(f"pair must be one of {', '.join(PAIR_TYPES)}; got {pair!r}")
    gap, speed = float(gap), float(speed)  # plain floats: numpy scalars repr as np.float64(...)
    p = scene.particles
    kinds = {"small": (1, p.d_small, p.density_small), "large": (2, scene.d_large, p.density_large)}
    a, b = pair.split("-")
    times = scene.contact_times()
    t_c = times.get(pair, times["small-small"])
    box = box_for(scene)
    if b == "wall":
        t, d, rho = kinds[a]
        atoms = [(t, d, rho, box.xhi / 2, d / 2 + gap, 0.0, -speed)]
    else:
        (t1, d1, r1), (t2, d2, r2) = kinds[a], kinds[b]
        y = box.yhi / 2
        x1 = box.xhi / 2 - (d1 + d2) / 4
        atoms = [
            (t1, d1, r1, x1, y, speed / 2, 0.0),
            (t2, d2, r2, x1 + (d1 + d2) / 2 + gap, y, -speed / 2, 0.0),
        ]
    steps = int(math.ceil((gap / speed + CONTACT_MARGIN * t_c) / scene.numerics.timestep)) + 10
    return Collision(pair, atoms, b == "wall", steps)


def restitution(
    scene: Scene,
    pair: str,
    *,
    engine: str = DEFAULT_ENGINE,
    folder: str | Path | None = None,
    gap: float = COLLISION_GAP,
    speed: float = COLLISION_SPEED,
) -> float:
    """Restitution of ``pair`` measured on ``engine`` at the scene's time step, with
    the contact model of the bed deck (no gravity, no Cundall damping).

    ``folder`` keeps the engine's files (data file, deck, log; a temporary folder
    otherwise). Returns NaN when the integration failed or the bodies did not
    separate (passed through each other): a result that is not a restitution. An
    engine that is not installed raises :class:`vibroseg.errors.EngineNotFoundError`.
    """
    eng = get_engine(engine)
    c = collision(scene, pair, gap=gap, speed=speed)
    with tempfile.TemporaryDirectory() as tmp:
        where = Path(folder).resolve() if folder else Path(tmp)
        where.mkdir(parents=True, exist_ok=True)
        try:
            v = eng.collide(
                scene, c.data_file(box_for(scene)), steps=c.steps, wall=c.wall, folder=where
            )
        except EngineError:
            return float("nan")
    if v.shape[0] != len(c.atoms) or not np.all(np.isfinite(v)):
        return float("nan")
    value = c.restitution(v)
    return value if value > 0 else float("nan")
