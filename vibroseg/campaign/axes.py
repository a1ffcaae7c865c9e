"""Campaign axes: any scene value (``section.key``) or a derived quantity users think
in, each with its list of values; what one point of the grid does to the scene.

An axis is given as ``SECTION.KEY=V1,V2,...`` or ``SECTION.KEY=START:STOP[:STEP]``
(STOP included when a step lands on it; STEP 1 when not given), on the command line (``vary``) or in a
campaign file's ``[campaign.vary]`` table (``key = [v1, v2]`` or ``key = "a:b:s"``).
Values are read as TOML (numbers, true/false, strings). The size ratio and the
seed have their own parameters (``k``, ``seeds``) and are not axes.

Derived axes (docs/campaigns.md, "Axes") map onto scene values, and each run
records both the derived value and the scene value it set:

=============================  ========================  ====================================
axis                           sets                      mapping
=============================  ========================  ====================================
``derived.gamma``              ``vibration.amplitude``   A = Gamma g / (2 pi f)^2 at the scene's f
``derived.gamma_at_amplitude`` ``vibration.frequency``   f = sqrt(Gamma g / A) / (2 pi) at the scene's A
``derived.density_ratio``      ``particles.density_large``  rho_large = ratio * rho_small
``derived.depth_layers``       ``particles.n_small``     n_small = round(layers * W / d_small)
=============================  ========================  ====================================

A layer is one row of W / d small discs across the box (the paper's 300 discs in a
0.2 m box of 0.01 m discs are 15 layers). Derived values are computed from the scene
after the grid point's scene-key values are applied, so ``vibration.frequency`` and
``derived.gamma`` can vary together (each run at its own f).
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from vibroseg.constants import GRAVITY
from vibroseg.errors import ConfigError
from vibroseg.scene.model import Scene
from vibroseg.scene.sections import SECTIONS

VARY_HELP = (
    "vary takes 'SECTION.KEY=V1,V2,...' or 'SECTION.KEY=START:STOP[:STEP]' "
    "(a scene key, or one of derived.gamma, derived.gamma_at_amplitude, "
    "derived.density_ratio, derived.depth_layers)"
)
#: Keys with their own campaign parameter.
RESERVED = {"particles.size_ratio": "k", "numerics.seed": "seeds"}
#: Step of a ``START:STOP`` range given without one.
DEFAULT_STEP = 1
#: The prefix of the derived axes.
DERIVED_SECTION = "derived"


def _amplitude(scene: Scene, gamma: float) -> float:
    return gamma * GRAVITY / (2 * math.pi * scene.vibration.frequency) ** 2


def _frequency(scene: Scene, gamma: float) -> float:
    a = scene.vibration.amplitude
    if a <= 0:
        raise ConfigError("derived.gamma_at_amplitude needs vibration.amplitude > 0")
    return math.sqrt(gamma * GRAVITY / a) / (2 * math.pi)


def _density_large(scene: Scene, ratio: float) -> float:
    return ratio * scene.particles.density_small


def _n_small(scene: Scene, layers: float) -> int:
    per_layer = scene.geometry.width / scene.particles.d_small
    n = round(layers * per_layer)
    if n < 1:
        raise ConfigError(f"derived.depth_layers = {layers:g} gives no small disc")
    return int(n)


#: derived key -> (scene key it sets, mapping, what it means)
DERIVED: dict[str, tuple[str, Callable[[Scene, float], Any], str]] = {
    "derived.gamma": (
        "vibration.amplitude",
        _amplitude,
        "Gamma = A (2 pi f)^2 / g at the scene's frequency: A = Gamma g / (2 pi f)^2",
    ),
    "derived.gamma_at_amplitude": (
        "vibration.frequency",
        _frequency,
        "Gamma = A (2 pi f)^2 / g at the scene's amplitude: f = sqrt(Gamma g / A) / (2 pi)",
    ),
    "derived.density_ratio": (
        "particles.density_large",
        _density_large,
        "rho_large / rho_small: rho_large = ratio * particles.density_small",
    ),
    "derived.depth_layers": (
        "particles.n_small",
        _n_small,
        "bed depth in rows of W / d small discs: n_small = round(layers * W / d_small)",
    ),
}


def _field_kind(key: str) -> type | None:
    """The Python type of a scene key's default, or None for a derived key."""
    section, _, name = key.partition(".")
    if section == DERIVED_SECTION:
        return float
    for f in dataclasses.fields(SECTIONS[section]):
        if f.name == name:
            return type(f.default)
    return None  # pragma: no cover - check_key refused it


def check_key(key: str) -> str:
    """``key`` when it is a scene key or a derived axis, else a ConfigError naming the
    valid ones."""
    if key in RESERVED:
        raise ConfigError(
            f"vary {key}: the {'size ratio' if RESERVED[key] == 'k' else 'seed'} has its own "
            f"parameter; use {RESERVED[key]}",
            parameter="vary",
        )
    section, dot, name = key.partition(".")
    if section == DERIVED_SECTION:
        if key not in DERIVED:
            raise ConfigError(
                f"vary: unknown derived axis {key!r}; valid: {', '.join(DERIVED)}",
                parameter="vary",
            )
        return key
    if not dot or section not in SECTIONS:
        raise ConfigError(
            f"vary: {key!r} is not SECTION.KEY; valid sections: "
            f"{', '.join([*SECTIONS, DERIVED_SECTION])} ({VARY_HELP})",
            parameter="vary",
        )
    names = [f.name for f in dataclasses.fields(SECTIONS[section])]
    if name not in names:
        raise ConfigError(
            f"vary: unknown key {key!r}; valid keys of [{section}]: {', '.join(names)}",
            parameter="vary",
        )
    return key


def _scalar(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        return text.strip()


def _range(key: str, text: str) -> list[Any]:
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise ConfigError(f"vary {key}: {VARY_HELP}; got {text!r}", parameter="vary")
    nums = [_scalar(p) for p in parts]
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in nums):
        raise ConfigError(
            f"vary {key}: a range takes numbers START:STOP[:STEP]; got {text!r}", parameter="vary"
        )
    start, stop, *rest = nums
    step = rest[0] if rest else DEFAULT_STEP
    if not (math.isfinite(step) and step > 0) or stop < start:
        raise ConfigError(
            f"vary {key}: range {text!r} is empty (STEP must be > 0 and STOP >= START)",
            parameter="vary",
        )
    n = int(math.floor((stop - start) / step + 1e-9))
    values = [round(start + i * step, 10) for i in range(n + 1)]
    if _field_kind(key) is int:
        if not all(float(v).is_integer() for v in values):
            raise ConfigError(
                f"vary {key} takes integers; the range {text!r} gives {values}", parameter="vary"
            )
        values = [int(v) for v in values]
    return values


def parse_values(key: str, value: Any) -> tuple[Any, ...]:
    """An axis' values from text (``"1,2,3"``, ``"1:3:1"``), a list or one value."""
    check_key(key)
    if isinstance(value, str) and ":" in value and _field_kind(key) is not str:
        values = _range(key, value)
    elif isinstance(value, str):
        values = [_scalar(p) for p in value.split(",") if p.strip()]
    elif isinstance(value, list | tuple):
        values = list(value)
    else:
        values = [value]
    if not values:
        raise ConfigError(f"vary {key} has no values ({VARY_HELP})", parameter="vary")
    kind = _field_kind(key)
    out = []
    for v in values:
        if kind is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if kind is float and not (isinstance(v, float) and math.isfinite(v)):
            raise ConfigError(f"vary {key} = {v!r}: {key} takes numbers", parameter="vary")
        out.append(v)
    unique = list(dict.fromkeys(out))
    try:
        return tuple(sorted(unique))
    except TypeError:
        return tuple(unique)


def parse_vary(texts: Iterable[str] | Mapping[str, Any]) -> dict[str, tuple[Any, ...]]:
    """Axes from ``["KEY=VALUES", ...]`` or a ``{key: values}`` table, checked for
    conflicts (one key twice, a derived axis and the scene key it sets)."""
    axes: dict[str, tuple[Any, ...]] = {}
    items: Iterable[tuple[str, Any]]
    if isinstance(texts, Mapping):
        items = texts.items()
    else:
        pairs = []
        for text in texts:
            key, sep, raw = str(text).partition("=")
            if not sep or not raw.strip():
                raise ConfigError(f"{VARY_HELP}; got {text!r}", parameter="vary")
            pairs.append((key.strip(), raw))
        items = pairs
    for key, raw in items:
        if key in axes:
            raise ConfigError(f"vary {key} is given twice", parameter="vary")
        axes[key] = parse_values(key, raw)
    targets = {DERIVED[k][0]: k for k in axes if k in DERIVED}
    for key in axes:
        if key in targets:
            raise ConfigError(
                f"vary {key} and {targets[key]} both set {key}: vary one of them",
                parameter="vary",
            )
    if {"derived.gamma", "derived.gamma_at_amplitude"} <= set(axes):
        raise ConfigError(
            "vary derived.gamma and derived.gamma_at_amplitude are the same axis: vary one",
            parameter="vary",
        )
    return axes


def columns(axes: Mapping[str, Any]) -> list[str]:
    """The summary columns of ``axes``: each key, and after a derived key the scene key
    it sets."""
    out: list[str] = []
    for key in axes:
        out.append(key)
        if key in DERIVED:
            out.append(DERIVED[key][0])
    return out


def apply(scene: Scene, point: Mapping[str, Any]) -> tuple[Scene, dict[str, Any]]:
    """The scene at one grid ``point`` (``{axis key: value}``) and what the run records:
    every axis value and, for a derived axis, the scene value it set.

    Raises ConfigError naming the point when the scene refuses a value.
    """
    direct = {k: v for k, v in point.items() if k not in DERIVED}
    recorded: dict[str, Any] = dict(point)
    try:
        s = scene.with_overrides(direct) if direct else scene
        derived = {}
        for key, value in point.items():
            if key in DERIVED:
                target, fn, _ = DERIVED[key]
                derived[target] = fn(s, float(value))
                recorded[target] = derived[target]
        if derived:
            s = s.with_overrides(derived)
    except ConfigError as exc:
        what = ", ".join(f"{k} = {format_value(v)}" for k, v in point.items())
        raise ConfigError(f"vary {what} is refused: {exc}", parameter="vary") from None
    return s, recorded


def format_value(value: Any) -> str:
    return format(value, "g") if isinstance(value, float) else str(value)


def tag(recorded: Mapping[str, Any], axes: Iterable[str]) -> str:
    """The part of a run's directory name that names its axis values:
    ``density_large2500-gamma1.5`` (each key's last part and its value)."""
    parts = []
    for key in axes:
        text = f"{key.partition('.')[2]}{format_value(recorded[key])}"
        parts.append(re.sub(r"[^A-Za-z0-9._+-]", "_", text))
    return "-".join(parts)
