"""Run-time instability detection, shared by every engine.

A sample is checked as soon as it is read; the first failed check ends the run
with :class:`UnstableRunError` and the run directory records why. The checks
and their thresholds (docs/conventions.md, "Instability"):

- lost particles: fewer particles than were created;
- non-finite positions, velocities or contact forces;
- a particle outside the box or below the floor by more than its radius;
- an overlap deeper than ``numerics.max_overlap`` times the smaller diameter of the
  pair (the particle's own diameter for a wall contact); runs at the paper's
  parameters reach about 0.05 when the bed lands on the floor after the start;
- a particle faster than :func:`speed_limit`, or, once the floor moves, a bed
  whose kinetic energy exceeds ``ENERGY_LIMIT_FACTOR`` x :func:`energy_scale` (kinetic
  energy running away).

The two energy thresholds come from the stability map (docs/stability.md): over
every complete, sane run of the map, the tradeoff study and the quick campaign,
the fastest particle reached 4.4 m/s (limit then 10.3 m/s in the paper's box, now 12.6
m/s with the pinch term of :func:`speed_limit`) and the
bed's kinetic energy 2.34 x 1/2 M v_floor^2 (at the start-up launch), while the
runs the map found unstable but the old limits (10 x) let through reached
4.5-11.9 x.
"""

from __future__ import annotations

import math

import numpy as np

from vibroseg.constants import GRAVITY
from vibroseg.errors import UnstableRunError
from vibroseg.scene.model import Scene

#: Multiple of the largest physical speed scale a particle may reach.
SPEED_LIMIT_FACTOR = 3.0
#: Multiple of :func:`energy_scale` the bed's kinetic energy may reach while vibrated.
ENERGY_LIMIT_FACTOR = 4.0


def energy_scale(scene: Scene, total_mass: float) -> float:
    """The bed's kinetic-energy scale [J]: 1/2 M max(v_floor^2, 2 g d_small), the larger
    of the floor's peak kinetic energy and that of the bed dropped by one small diameter.
    The second term matters only for gentle shaking: at Gamma = 1.5 and the paper's
    frequency v_floor^2 is 1/30 of 2 g d, and a bed settling by a fraction of a diameter
    (an intruder sinking into place) passed 4 x 1/2 M v_floor^2 without any runaway
    (docs/results/gamma/: two k = 8 runs at Gamma = 1.5). At the paper's Gamma = 24.4,
    v_floor^2 is 8 x 2 g d and the scale is the floor's, as before."""
    v2 = max(scene.floor_peak_speed**2, 2 * GRAVITY * scene.particles.d_small)
    return 0.5 * total_mass * v2


def pinch_speed(scene: Scene) -> float:
    """Speed scale of a small disc pinched under the intruder [m/s]:
    v_floor sqrt(M_large / m_small), the speed a small disc takes if it is given the
    kinetic energy of the intruder moving at the floor's peak speed (0 without an
    intruder). A small disc caught between the floor and a heavy intruder that lands on
    it is squeezed out sideways; in the density study's runs (docs/results/density/,
    k = 6, Gamma = 24.4) the fastest sampled disc of a complete run grew from 3-5 m/s at
    rho_large <= 1500 kg/m^3 to 6-10 m/s at 5000-7500 (0.5-0.9 of this scale there),
    and the bed's kinetic energy jumped to 68.6 J in one such pinch, 1/2 M_large
    (2 v_floor)^2 = 68.9 J: energy the intruder brought, not energy the integrator made."""
    if scene.particles.n_large == 0:
        return 0.0
    return scene.floor_peak_speed * math.sqrt(scene.mass_large / scene.mass_small)


def speed_limit(scene: Scene) -> float:
    """Largest particle speed accepted [m/s]: ``SPEED_LIMIT_FACTOR`` times the largest
    of the floor's peak speed, the free-fall speed from the lid, sqrt(2 g H), and
    :func:`pinch_speed`. In the paper's box the last is the largest (4.2 m/s against
    3.4 m/s free fall): 12.6 m/s; 39.8 m/s for a k = 6 intruder of 7500 kg/m^3."""
    free_fall = math.sqrt(2 * GRAVITY * scene.geometry.height)
    return SPEED_LIMIT_FACTOR * max(scene.floor_peak_speed, free_fall, pinch_speed(scene))


def limits(scene: Scene) -> dict[str, float]:
    """The thresholds the checks apply to this scene, for the run's metadata."""
    p = scene.particles
    total_mass = p.n_small * scene.mass_small + p.n_large * scene.mass_large
    return {
        "speed_limit": speed_limit(scene),
        "pinch_speed": pinch_speed(scene),
        "energy_limit": ENERGY_LIMIT_FACTOR * energy_scale(scene, total_mass),
        "max_overlap": scene.numerics.max_overlap,
    }


def overlaps(radius: np.ndarray, c_i: np.ndarray, c_j: np.ndarray, c_b: np.ndarray) -> np.ndarray:
    """Overlap of each contact as a fraction of the smaller diameter involved:
    (r_i + r_j - |b|) / (2 min(r_i, r_j)) for pairs, (r_i - |b|) / (2 r_i) for walls."""
    dist = np.hypot(c_b[:, 0], c_b[:, 1])
    wall = c_j < 0
    r_i = radius[c_i]
    r_j = np.where(wall, 0.0, radius[np.maximum(c_j, 0)])
    smaller = np.where(wall, r_i, np.minimum(r_i, r_j))
    return (r_i + r_j - dist) / (2 * smaller)


def check_thermo(
    scene: Scene,
    *,
    t: float,
    n_expected: int,
    n_atoms: int,
    ke: float,
    total_mass: float,
) -> None:
    """The checks an engine's thermo line allows, while it runs (LIGGGHTS prints
    step, atoms and kinetic energy): lost particles, a non-finite energy, and a
    kinetic energy that only a runaway can have: beyond ``ENERGY_LIMIT_FACTOR`` x
    :func:`energy_scale` once the floor moves (as :func:`check_sample`), or so large that
    some particle must move faster than :func:`speed_limit` (sqrt(2 KE / M) is a
    lower bound of the fastest speed). Raises :class:`UnstableRunError`."""
    if n_atoms != n_expected:
        raise UnstableRunError(
            "lost_particles",
            f"{n_expected - n_atoms} of {n_expected} particles left the box",
            time=t,
        )
    if not math.isfinite(ke):
        raise UnstableRunError("non_finite", "non-finite kinetic energy", time=t)
    limit = speed_limit(scene)
    if total_mass > 0 and math.sqrt(2 * max(ke, 0.0) / total_mass) > limit:
        raise UnstableRunError(
            "runaway_energy",
            f"the bed's kinetic energy {ke:.3g} J means a particle faster than the limit of "
            f"{limit:.3g} m/s",
            time=t,
        )
    v_floor = scene.floor_peak_speed
    if t >= 0 and v_floor > 0:
        scale = energy_scale(scene, total_mass)
        if ke > ENERGY_LIMIT_FACTOR * scale:
            raise UnstableRunError(
                "runaway_energy",
                f"the bed's kinetic energy is {ke / scale:.3g} x 1/2 M max(v_floor^2, 2 g d), "
                f"beyond {ENERGY_LIMIT_FACTOR:g}",
                time=t,
            )


def check_sample(
    scene: Scene,
    *,
    t: float,
    n_expected: int,
    x: np.ndarray,
    v: np.ndarray,
    radius: np.ndarray,
    c_i: np.ndarray,
    c_j: np.ndarray,
    c_f: np.ndarray,
    c_b: np.ndarray,
    floor_y: float,
    mass: np.ndarray,
) -> float:
    """Raise :class:`UnstableRunError` if the sample shows an unstable run.

    Returns the deepest overlap as a fraction of the smaller diameter (recorded
    in the metadata).
    """
    if x.shape[0] != n_expected:
        raise UnstableRunError(
            "lost_particles",
            f"{n_expected - x.shape[0]} of {n_expected} particles left the box",
            time=t,
        )
    for name, arr in (("positions", x), ("velocities", v), ("contact forces", c_f)):
        if not np.all(np.isfinite(arr)):
            raise UnstableRunError("non_finite", f"non-finite {name}", time=t)
    below = x[:, 1] < floor_y - radius
    if below.any():
        raise UnstableRunError(
            "through_floor", f"{int(below.sum())} particles passed through the floor", time=t
        )
    deepest = float(overlaps(radius, c_i, c_j, c_b).max(initial=0.0))
    if deepest > scene.numerics.max_overlap:
        raise UnstableRunError(
            "overlap",
            f"an overlap of {deepest:.3g} diameters exceeds numerics.max_overlap = "
            f"{scene.numerics.max_overlap:g}",
            time=t,
        )
    speed2 = (v * v).sum(axis=1)
    vmax = float(np.sqrt(speed2.max(initial=0.0)))
    limit = speed_limit(scene)
    if vmax > limit:
        raise UnstableRunError(
            "runaway_energy",
            f"a particle moves at {vmax:.3g} m/s, beyond the limit of {limit:.3g} m/s",
            time=t,
        )
    v_floor = scene.floor_peak_speed
    if t >= 0 and v_floor > 0:
        ke = 0.5 * float(mass @ speed2)
        scale = energy_scale(scene, float(mass.sum()))
        if ke > ENERGY_LIMIT_FACTOR * scale:
            raise UnstableRunError(
                "runaway_energy",
                f"the bed's kinetic energy is {ke / scale:.3g} x 1/2 M max(v_floor^2, 2 g d), "
                f"beyond {ENERGY_LIMIT_FACTOR:g}",
                time=t,
            )
    return deepest
