"""The scene: a typed, immutable, validated description of one simulation.

Defaults are Table 1 of the paper mapped onto a DEM engine (PFC stiffnesses in
series, restitution from the damping ratio, disc masses, Cundall local damping;
docs/conventions.md). Every value can be set from a TOML file and as a
``section.key=value`` override (:mod:`vibroseg.scene.io`); every value lands in the run's metadata through :meth:`Scene.to_dict`.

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
from vibroseg.scene.io import PRESETS, coerce, load_toml
from vibroseg.scene.schedule import FloorMotion
from vibroseg.scene.sections import (
    INTRUDER_STARTS,
    SECTIONS,
    STOP_RULES,
    Contact,
    Damping,
    Geometry,
    Numerics,
    Particles,
    Vibration,
)
from vibroseg.storage import canonical_json, identity

__all__ = ["Scene"]

_FROZEN = {"frozen": True, "slots": True, "kw_only": True}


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
