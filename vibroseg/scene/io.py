"""Reading scene values: TOML files, ``section.key=value`` assignments, value types,
and the named presets. No dependency on :class:`vibroseg.scene.model.Scene` itself, which
builds on these (``Scene.preset``, ``Scene.from_toml``, ``Scene.with_overrides``)."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

from vibroseg.errors import ConfigError

#: Named starting points. ``paper`` is Table 1 as mapped in physics.md; ``fast``
#: is the paper's scene at the time step the tradeoff study recommends
#: (docs/tradeoff.md: dt = 1e-5 s, 44 steps per contact, 7x faster than 1e-6; at
#: 2e-5 s the two-body restitution is 5 % low and dp/dy 15 +- 14 % low);
#: ``tiny`` is a bed of a few dozen discs for tests and CI.
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "fast": {"numerics.timestep": 1.0e-5},
    "tiny": {
        "geometry.width": 0.08,
        "geometry.height": 0.2,
        "particles.n_small": 40,
        "particles.size_ratio": 3.0,
        "numerics.timestep": 2.0e-5,
        "numerics.duration": 0.2,
        "numerics.settle_time": 0.3,
    },
}


def positive(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ConfigError(f"{name} must be a positive number; got {value!r}")


def non_negative(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise ConfigError(f"{name} must be a number >= 0; got {value!r}")


def in_unit_interval(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and 0 <= value < 1):
        raise ConfigError(f"{name} must be in [0, 1); got {value!r}")


def one_of(name: str, value: Any, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ConfigError(f"{name} must be one of {', '.join(allowed)}; got {value!r}")


def coerce(dotted: str, value: Any, section_cls: type, key: str) -> Any:
    """Check a value's type against the field's default; ints are accepted for floats."""
    default = next(f for f in dataclasses.fields(section_cls) if f.name == key).default
    kind = type(default)
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{dotted} must be true or false; got {value!r}")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{dotted} must be an integer; got {value!r}")
        return value
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{dotted} must be a number; got {value!r}")
        return float(value)
    if kind is str and not isinstance(value, str):
        raise ConfigError(f"{dotted} must be a string; got {value!r}")
    return value


def parse_assignment(text: str) -> tuple[str, Any]:
    """Parse ``section.key=value`` (an override as text); the value is read as TOML
    (numbers, true/false, quoted strings) and falls back to a bare string."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or "." not in key:
        raise ConfigError(f"an override takes section.key=value; got {text!r}")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; a missing or malformed file is a one-line ConfigError."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"TOML file not found: {path}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"malformed TOML in {path}: {exc}") from None
