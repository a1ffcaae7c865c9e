"""The six sections of a scene, each a typed, immutable value validated when built:
``geometry``, ``particles``, ``contact``, ``damping``, ``vibration``, ``numerics``.

Defaults are Table 1 of the paper mapped onto a DEM engine (docs/conventions.md); units
are SI. :class:`vibroseg.scene.model.Scene` composes them and derives the physical
quantities (masses, stiffnesses, restitution) that depend on more than one section.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vibroseg.errors import ConfigError
from vibroseg.scene.io import in_unit_interval, non_negative, one_of, positive

__all__ = [
    "INTRUDER_STARTS", "MASS_MODELS", "STIFFNESS_RULES", "STOP_RULES",
    "Contact", "Damping", "Geometry", "Numerics", "Particles", "Vibration",
]  # fmt: skip

MASS_MODELS = ("disc", "sphere")
INTRUDER_STARTS = ("floor", "top")
STIFFNESS_RULES = ("series", "direct")

_FROZEN = {"frozen": True, "slots": True, "kw_only": True}


@dataclass(**_FROZEN)
class Geometry:
    """The box. ``width`` and ``height`` [m]; x periodic unless ``side_walls``."""

    width: float = 0.2
    height: float = 0.6
    side_walls: bool = False
    lid: bool = True

    def __post_init__(self) -> None:
        positive("geometry.width", self.width)
        positive("geometry.height", self.height)


@dataclass(**_FROZEN)
class Particles:
    """One intruder of diameter ``size_ratio * d_small`` and ``n_small`` small discs.

    ``n_large = 0`` gives the same bed without the intruder (the reference bed of
    the analysis' reference run). ``mass_model`` is ``"disc"`` (rho*pi*r^2 per metre
    of depth, the default) or ``"sphere"`` (rho*4/3*pi*r^3). ``intruder_start`` is
    ``"floor"`` (the default: the intruder on the floor, the small discs above it) or
    ``"top"`` (the small discs from the floor up, the intruder above them: for the
    sinking question of the density study; :mod:`vibroseg.scene.initial`).
    """

    size_ratio: float = 6.0
    n_small: int = 300
    n_large: int = 1
    d_small: float = 0.01
    density_small: float = 2500.0
    density_large: float = 750.0
    mass_model: str = "disc"
    intruder_start: str = "floor"

    def __post_init__(self) -> None:
        k = self.size_ratio
        if not (isinstance(k, int | float) and math.isfinite(k) and k > 1):
            raise ConfigError(f"particles.size_ratio (k) must be > 1; got {k!r}")
        if not (isinstance(self.n_small, int) and self.n_small >= 1):
            raise ConfigError(f"particles.n_small must be an integer >= 1; got {self.n_small!r}")
        if self.n_large not in (0, 1):
            raise ConfigError(f"particles.n_large must be 0 or 1; got {self.n_large!r}")
        positive("particles.d_small", self.d_small)
        positive("particles.density_small", self.density_small)
        positive("particles.density_large", self.density_large)
        one_of("particles.mass_model", self.mass_model, MASS_MODELS)
        one_of("particles.intruder_start", self.intruder_start, INTRUDER_STARTS)


@dataclass(**_FROZEN)
class Contact:
    """Linear (Hooke) contacts with PFC ball stiffnesses [N/m].

    ``stiffness_rule = "series"`` combines the two bodies' springs as PFC does,
    k = k1 k2 / (k1 + k2); ``"direct"`` uses the table values as contact
    stiffnesses (the misreading, kept for comparison). ``stiffness_scale``
    multiplies every contact stiffness (the soft-contact study of ``tradeoff``).
    ``damping_ratio`` is the normal critical damping ratio zeta, turned into a
    restitution coefficient that is the same for every pair whatever the masses.
    ``limit_damping`` forbids an attractive normal force at the end of a contact
    (LAMMPS ``limit_damping``, LIGGGHTS ``limitForce on``; PFC's linear model with
    no tension behaves so); off by default, as the restitution formula assumes.
    """

    particle_stiffness: float = 1.0e7
    wall_stiffness: float = 2.0e11
    stiffness_rule: str = "series"
    stiffness_scale: float = 1.0
    damping_ratio: float = 0.16
    friction: float = 0.0
    limit_damping: bool = False

    def __post_init__(self) -> None:
        positive("contact.particle_stiffness", self.particle_stiffness)
        positive("contact.wall_stiffness", self.wall_stiffness)
        positive("contact.stiffness_scale", self.stiffness_scale)
        one_of("contact.stiffness_rule", self.stiffness_rule, STIFFNESS_RULES)
        in_unit_interval("contact.damping_ratio", self.damping_ratio)
        non_negative("contact.friction", self.friction)


@dataclass(**_FROZEN)
class Damping:
    """Cundall's non-viscous local damping coefficient (PFC "local damping")."""

    cundall: float = 0.056

    def __post_init__(self) -> None:
        in_unit_interval("damping.cundall", self.cundall)


@dataclass(**_FROZEN)
class Vibration:
    """Floor motion: amplitude A [m] and frequency f [Hz]; A = 0 keeps it still."""

    amplitude: float = 0.0068
    frequency: float = 29.85

    def __post_init__(self) -> None:
        non_negative("vibration.amplitude", self.amplitude)
        positive("vibration.frequency", self.frequency)


#: The values of ``numerics.stop_rule`` (vibroseg.run.stop_rule), ``off`` first.
STOP_RULES = ("off", "plateau")


@dataclass(**_FROZEN)
class Numerics:
    """Integration and sampling.

    ``timestep`` [s]; ``duration`` of the vibrated run [s]; ``settle_time`` [s]
    with the floor still before it; ``samples_per_cycle`` snapshots per vibration
    period; ``min_steps_per_contact`` is the least number of steps a contact of the
    shortest duration may take (``check_timestep = false`` lifts it, for
    stability studies only); ``max_overlap`` the largest overlap, as a fraction of
    the smaller diameter of the pair, before a run counts as unstable (runs at the
    paper's parameters reach about 0.05). ``resync_forces`` re-evaluates
    every force at each sample with the end-of-step velocities (``run 0``) so that
    the sampled pair forces and LAMMPS' virial agree to round-off; it perturbs the
    trajectory by O(dt) in the damping force, so it is off by default (the sampled
    pair forces then carry an O(dt) damping-velocity lag, about 0.05 % at dt = 2e-5 s).
    ``dump_every`` > 0 makes the engine itself write a LAMMPS ``dump custom`` trajectory
    (``id type radius x y z vx vy vz``) every that many steps of the vibrated run into the
    run directory (docs/visualisation.md); 0 (default) writes none, renders nothing into
    the deck and is left out of :meth:`Scene.to_dict`, so run ids stay as they were.
    ``stress_average_every`` > 0: LAMMPS itself averages the slab sums of the stress every
    that many steps over each cycle (docs/analysis.md, "Engine-averaged slab stress");
    needs ``samples_per_cycle >= 2``; 0 (default): off, as ``dump_every``.
    ``stop_rule`` ends the vibrated run early when the run-length rule says so
    (vibroseg.run.stop_rule, docs/long-runs.md): ``"off"`` (default: run the whole
    ``duration``; left out of :meth:`Scene.to_dict`) or ``"plateau"`` (end once the
    intruder's rise window is closed on its plateau at the free surface, or once it has
    not climbed by the rule's no-rise time); ``duration`` is then the longest run.
    """

    timestep: float = 1.0e-6
    duration: float = 10.0
    settle_time: float = 0.5
    samples_per_cycle: int = 8
    min_steps_per_contact: float = 10.0
    check_timestep: bool = True
    max_overlap: float = 0.15
    integrate_rotation: bool = False
    resync_forces: bool = False
    seed: int = 1
    dump_every: int = 0
    stop_rule: str = "off"
    stress_average_every: int = 0

    def __post_init__(self) -> None:
        positive("numerics.timestep", self.timestep)
        positive("numerics.duration", self.duration)
        non_negative("numerics.settle_time", self.settle_time)
        if not (isinstance(self.samples_per_cycle, int) and self.samples_per_cycle >= 1):
            raise ConfigError(
                f"numerics.samples_per_cycle must be an integer >= 1; got {self.samples_per_cycle!r}"
            )
        positive("numerics.min_steps_per_contact", self.min_steps_per_contact)
        positive("numerics.max_overlap", self.max_overlap)
        if not (isinstance(self.seed, int) and 1 <= self.seed < 2**31):
            raise ConfigError(f"numerics.seed must be an integer in [1, 2^31); got {self.seed!r}")
        if isinstance(self.dump_every, bool) or not (
            isinstance(self.dump_every, int) and self.dump_every >= 0
        ):
            raise ConfigError(
                "numerics.dump_every must be an integer >= 0 (steps between dump frames; "
                f"0: no dump); got {self.dump_every!r}"
            )
        every = self.stress_average_every
        bad = isinstance(every, bool) or not isinstance(every, int) or every < 0
        if bad or (every and self.samples_per_cycle < 2):
            raise ConfigError(
                "numerics.stress_average_every must be an integer >= 0 (steps between stress "
                f"evaluations; 0: off), > 0 only with samples_per_cycle >= 2; got {every!r}",
                parameter="numerics.stress_average_every",
            )
        if self.stop_rule not in STOP_RULES:
            raise ConfigError(
                f"numerics.stop_rule must be one of {', '.join(STOP_RULES)}; "
                f"got {self.stop_rule!r}",
                parameter="numerics.stop_rule",
            )


SECTIONS: dict[str, type] = {
    "geometry": Geometry,
    "particles": Particles,
    "contact": Contact,
    "damping": Damping,
    "vibration": Vibration,
    "numerics": Numerics,
}
