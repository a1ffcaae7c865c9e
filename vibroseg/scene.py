"""The scene: a typed, immutable, validated description of one simulation.

Defaults are Table 1 of the paper mapped onto a DEM engine (PFC stiffnesses in
series, restitution from the damping ratio, disc masses, Cundall local damping;
docs/conventions.md). Every value can be set from a TOML file and as a
``section.key=value`` override (:mod:`vibroseg.scene_io`); every value lands in the run's metadata through :meth:`Scene.to_dict`.

Units are SI. In 2D, masses are per metre of depth when ``mass_model = "disc"``
(mass = rho * pi * r^2), and forces and stresses follow.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vibroseg.constants import GRAVITY
from vibroseg.errors import ConfigError
from vibroseg.scene_io import (
    PRESETS,
    coerce,
    in_unit_interval,
    load_toml,
    non_negative,
    one_of,
    parse_assignment,
    positive,
)
from vibroseg.schedule import FLOOR_MOTION, FloorMotion, Schedule
from vibroseg.storage import canonical_json, identity

__all__ = [
    "PRESETS",
    "FLOOR_MOTION",
    "FloorMotion",
    "Scene",
    "Schedule",
    "load_toml",
    "parse_assignment",
]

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
    sinking question of the density study; :mod:`vibroseg.initial`).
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


#: The values of ``numerics.stop_rule`` (vibroseg.engine.stop_rule), ``off`` first.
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
    (vibroseg.engine.stop_rule, docs/long-runs.md): ``"off"`` (default: run the whole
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


@dataclass(**_FROZEN)
class Scene:
    """Everything that defines one simulation; validated when built.

    Build it with :meth:`preset`, :meth:`from_dict`, :meth:`from_toml`, and
    derive variants with :meth:`with_overrides`. Derived physical quantities
    (masses, contact stiffnesses, restitution, contact times) are properties, so
    they can never disagree with the inputs.
    """

    geometry: Geometry = field(default_factory=Geometry)
    particles: Particles = field(default_factory=Particles)
    contact: Contact = field(default_factory=Contact)
    damping: Damping = field(default_factory=Damping)
    vibration: Vibration = field(default_factory=Vibration)
    numerics: Numerics = field(default_factory=Numerics)

    def __post_init__(self) -> None:
        g, p = self.geometry, self.particles
        if p.n_large and self.d_large >= g.width:
            raise ConfigError(
                f"geometry.width = {g.width} m is too narrow for the intruder: it must exceed "
                f"D = size_ratio * d_small = {self.d_large:.4g} m"
            )
        if p.d_small >= g.width / 2:
            raise ConfigError(
                f"geometry.width = {g.width} m must be more than twice particles.d_small = {p.d_small} m"
            )
        if (
            max(self.d_large if p.n_large else 0.0, p.d_small) + 2 * self.vibration.amplitude
            >= g.height
        ):
            raise ConfigError(f"geometry.height = {g.height} m leaves no room above the floor")
        n = self.numerics
        if n.check_timestep and self.steps_per_contact < n.min_steps_per_contact:
            raise ConfigError(
                f"numerics.timestep = {n.timestep:g} s cannot resolve a contact: the shortest contact "
                f"lasts {self.contact_time_min:.3g} s, i.e. {self.steps_per_contact:.3g} steps, and at least "
                f"{n.min_steps_per_contact:g} are required (timestep <= {self.max_timestep:.3g} s; "
                "set numerics.check_timestep=false to force, for stability studies)"
            )

    # ----------------------------------------------------------------- building
    @classmethod
    def preset(cls, name: str) -> Scene:
        """A named starting point: ``paper`` (Table 1), ``fast`` or ``tiny``."""
        try:
            overrides = PRESETS[name]
        except KeyError:
            raise ConfigError(f"preset must be one of {', '.join(PRESETS)}; got {name!r}") from None
        return cls().with_overrides(overrides)

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, base: Scene | None = None) -> Scene:
        """Build from nested ``{section: {key: value}}``, on top of ``base``.

        Unknown sections and keys are refused with the list of valid ones.
        """
        if not isinstance(data, dict):
            raise ConfigError(f"a scene must be a table of sections; got {type(data).__name__}")
        base = base or cls()
        flat: dict[str, Any] = {}
        for section, values in data.items():
            if section not in SECTIONS:
                raise ConfigError(
                    f"unknown scene section {section!r}; valid sections: {', '.join(SECTIONS)}"
                )
            if not isinstance(values, dict):
                raise ConfigError(f"scene section {section!r} must be a table of key = value")
            for key, value in values.items():
                flat[f"{section}.{key}"] = value
        return base.with_overrides(flat)

    @classmethod
    def from_toml(cls, path: str | Path, *, table: str | None = "scene") -> Scene:
        """Read a scene from a TOML file (its ``[scene.*]`` tables, or the top level
        when ``table`` is None or absent from the file)."""
        data = load_toml(path)
        if table and table in data:
            data = data[table]
        elif table and any(k in SECTIONS for k in data):
            pass
        elif table:
            data = {}
        preset = data.pop("preset", None) if isinstance(data, dict) else None
        base = cls.preset(preset) if preset else None
        return cls.from_dict(data, base=base)

    def with_overrides(self, overrides: dict[str, Any]) -> Scene:
        """A copy with ``{"section.key": value}`` replaced; refuses unknown keys."""
        changes: dict[str, dict[str, Any]] = {}
        for dotted, value in overrides.items():
            section, _, key = dotted.partition(".")
            if section not in SECTIONS:
                raise ConfigError(
                    f"unknown scene section {section!r} in {dotted!r}; valid sections: "
                    f"{', '.join(SECTIONS)}"
                )
            names = [f.name for f in dataclasses.fields(SECTIONS[section])]
            if key not in names:
                raise ConfigError(
                    f"unknown key {dotted!r}; valid keys of [{section}]: {', '.join(names)}"
                )
            changes.setdefault(section, {})[key] = coerce(dotted, value, SECTIONS[section], key)
        kwargs = {}
        for section in SECTIONS:
            current = getattr(self, section)
            kwargs[section] = (
                dataclasses.replace(current, **changes[section]) if section in changes else current
            )
        return Scene(**kwargs)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Nested plain dict of every input value (what meta.json records)."""
        out = {name: dataclasses.asdict(getattr(self, name)) for name in SECTIONS}
        if not self.numerics.dump_every:  # off: the identity of every earlier scene holds
            del out["numerics"]["dump_every"]
        if self.numerics.stop_rule == STOP_RULES[0]:  # off: likewise
            del out["numerics"]["stop_rule"]
        if not self.numerics.stress_average_every:  # off: likewise
            del out["numerics"]["stress_average_every"]
        if self.particles.intruder_start == INTRUDER_STARTS[0]:  # floor: likewise
            del out["particles"]["intruder_start"]
        return out

    def canonical_json(self) -> str:
        """The canonical JSON of :meth:`to_dict` (sorted keys, no spaces)."""
        return canonical_json(self.to_dict())

    def scene_hash(self) -> str:
        """SHA-256 of :meth:`canonical_json`, the scene's identity (first 16 hex)."""
        return identity(self.to_dict())

    # ----------------------------------------------------------------- derived
    @property
    def periodic_width(self) -> float | None:
        """The box width W [m] when x is periodic, None with side walls."""
        return None if self.geometry.side_walls else self.geometry.width

    @property
    def d_large(self) -> float:
        """Intruder diameter D = k d [m]."""
        return self.particles.size_ratio * self.particles.d_small

    def mass_of(self, diameter: float, density: float) -> float:
        """Mass of one particle under the scene's mass model [kg, per m for discs]."""
        r = diameter / 2
        if self.particles.mass_model == "disc":
            return density * math.pi * r * r
        return density * 4.0 / 3.0 * math.pi * r**3

    @property
    def mass_small(self) -> float:
        return self.mass_of(self.particles.d_small, self.particles.density_small)

    @property
    def mass_large(self) -> float:
        return self.mass_of(self.d_large, self.particles.density_large)

    @property
    def kn_particle(self) -> float:
        """Particle-particle contact stiffness [N/m]."""
        c = self.contact
        k = c.particle_stiffness / 2 if c.stiffness_rule == "series" else c.particle_stiffness
        return k * c.stiffness_scale

    @property
    def kn_wall(self) -> float:
        """Particle-wall contact stiffness [N/m]."""
        c = self.contact
        if c.stiffness_rule == "series":
            k = c.particle_stiffness * c.wall_stiffness / (c.particle_stiffness + c.wall_stiffness)
        else:
            k = c.wall_stiffness
        return k * c.stiffness_scale

    @property
    def restitution(self) -> float:
        """e = exp(-pi zeta / sqrt(1 - zeta^2)) of the linear spring-dashpot."""
        z = self.contact.damping_ratio
        return math.exp(-math.pi * z / math.sqrt(1.0 - z * z))

    def contact_times(self) -> dict[str, float]:
        """Undamped contact duration t_c = pi sqrt(m_eff / k) of each pair type [s]."""
        ms, ml = self.mass_small, self.mass_large
        pairs = {
            "small-small": (ms / 2, self.kn_particle),
            "small-wall": (ms, self.kn_wall),
        }
        if self.particles.n_large:
            pairs["small-large"] = (ms * ml / (ms + ml), self.kn_particle)
            pairs["large-wall"] = (ml, self.kn_wall)
        return {name: math.pi * math.sqrt(m / k) for name, (m, k) in pairs.items()}

    @property
    def contact_time_min(self) -> float:
        return min(self.contact_times().values())

    @property
    def steps_per_contact(self) -> float:
        """Time steps per shortest contact."""
        return self.contact_time_min / self.numerics.timestep

    @property
    def max_timestep(self) -> float:
        """Largest time step the ``min_steps_per_contact`` rule admits [s]."""
        return self.contact_time_min / self.numerics.min_steps_per_contact

    @property
    def stable_timestep(self) -> float:
        """Velocity-Verlet stability limit of the stiffest, lightest spring,
        dt < 2 / omega = 2 t_c / pi [s] (undamped; damping lowers it slightly)."""
        return 2.0 * self.contact_time_min / math.pi

    @property
    def period(self) -> float:
        return 1.0 / self.vibration.frequency

    @property
    def floor_motion(self) -> FloorMotion:
        """The floor's motion (:class:`FloorMotion`)."""
        return FloorMotion(amplitude=self.vibration.amplitude, frequency=self.vibration.frequency)

    @property
    def gamma(self) -> float:
        """Dimensionless peak floor acceleration A (2 pi f)^2 / g."""
        v = self.vibration
        return v.amplitude * (2 * math.pi * v.frequency) ** 2 / GRAVITY

    @property
    def floor_peak_speed(self) -> float:
        v = self.vibration
        return v.amplitude * 2 * math.pi * v.frequency

    def derived(self) -> dict[str, Any]:
        """Derived quantities recorded beside the scene in meta.json."""
        return {
            "d_large": self.d_large,
            "mass_small": self.mass_small,
            "mass_large": self.mass_large if self.particles.n_large else None,
            "kn_particle": self.kn_particle,
            "kn_wall": self.kn_wall,
            "restitution": self.restitution,
            "contact_times": self.contact_times(),
            "contact_time_min": self.contact_time_min,
            "steps_per_contact": self.steps_per_contact,
            "stable_timestep": self.stable_timestep,
            "period": self.period,
            "gamma": self.gamma,
            "floor_peak_speed": self.floor_peak_speed,
            "gravity": GRAVITY,
        }
