"""The result of an analysis, :class:`Forces` (``forces.json``), as a typed record.

:class:`Forces` holds the analysis of one run in sections, in the order of the
pipeline that fills them (:func:`vibroseg.analysis.analyze`): the run and its bed
(:class:`RunInfo`), the rise (:class:`RiseSection`), the averaging windows
(:class:`Windows`), the slab profile (:class:`ProfileSection`), the pressure gradient
(:class:`Gradient`), the forces and alpha (:class:`ForceTerms`), the plateau
(:class:`Plateau`), the errors (:class:`Errors`), the conventions and the options.
``forces.json`` is flat: each section owns a set of its top-level keys (a field is
stored under its own name unless its metadata names the key, as ``lambda``), and
:meth:`Forces.to_json` / :meth:`Forces.from_json` write and read exactly those keys.
A key renamed in code is an attribute error that the type checker sees, not a
silent ``None``.

Schema: :data:`FORCES_SCHEMA` = 1 is the layout written since the first analysis,
which has always carried ``"schema": 1``. A file without the key reads as 1; a newer
schema, a missing key or an unknown key is refused with
:class:`~vibroseg.records.base.RecordError`, naming the file (re-analyse the run with
this vibroseg to rewrite it).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vibroseg.records.base import (
    Record,
    RecordError,
    at,
    flag,
    integer,
    mapping,
    member,
    nested,
    number,
    numbers,
    of,
    optional,
    optional_mapping,
    pair,
    plain,
    required_integer,
    required_number,
    required_pair,
    required_text,
    sentences,
    stored_as,
    text,
    texts,
)
from vibroseg.records.status import AlphaStatus, RiseStatus

#: Version of the forces.json layout (module docstring).
FORCES_SCHEMA = 1


# ----------------------------------------------------------------------------- windows
@dataclass(frozen=True, slots=True)
class Window(Record):
    """Consecutive whole vibration cycles ``[first, last]`` and their span
    ``[t_start, t_end]`` [s] from the start of the vibration; ``source`` names the rule
    that chose it (steady_state, rise_window, rise_window_and_steady_state, user,
    all_cycles_no_steady_state, plateau). JSON adds ``n_cycles``."""

    first: int = of(required_integer)
    last: int = of(required_integer)
    t_start: float = of(required_number)
    t_end: float = of(required_number)
    source: str = of(required_text)

    @property
    def n_cycles(self) -> int:
        """Whole cycles in the window."""
        return self.last - self.first + 1

    def cycles(self) -> NDArray[np.int64]:
        """The cycle numbers ``first .. last``."""
        return np.arange(self.first, self.last + 1)

    DERIVED = ("n_cycles",)

    def derived(self) -> dict[str, Any]:
        return {"n_cycles": self.n_cycles}


@dataclass(frozen=True, slots=True, kw_only=True)
class SteadyState(Record):
    """The steady state of a run (:func:`vibroseg.analysis.steady.steady_state`):
    ``window`` None when there is none; the MSER truncation cycles of the kinetic energy
    and of the bed centroid; ``rule`` in words. JSON adds ``skipped_cycles``."""

    window: Window | None = of(optional(Window))
    n_whole_cycles: int = of(required_integer)
    ke_start_cycle: int | None = of(integer)
    centroid_start_cycle: int | None = of(integer)
    rule: str = of(required_text)

    @property
    def skipped_cycles(self) -> int | None:
        """Cycles before the steady state (None without one)."""
        return self.window.first if self.window else None

    DERIVED = ("skipped_cycles",)

    def derived(self) -> dict[str, Any]:
        return {"skipped_cycles": self.skipped_cycles}


# ----------------------------------------------------------------------------- estimates
@dataclass(frozen=True, slots=True, kw_only=True)
class Estimate(Record):
    """A mean over the cycles of a window: ``value``, its long-run standard error
    ``err`` and the autocorrelation time ``tau`` [cycles] of the series (units of the
    quantity)."""

    value: float | None = of(number)
    err: float | None = of(number)
    tau: float | None = of(number)


@dataclass(frozen=True, slots=True, kw_only=True)
class GradientFit(Record):
    """The band of the dp/dy fit (forces.json ``dpdy_fit``): ``y_lo``, ``y_hi`` [m],
    its ``half_width`` W [m], the slabs in it, the cycles fitted and ``tau`` [cycles]."""

    y_lo: float = of(required_number)
    y_hi: float = of(required_number)
    n_slabs: int = of(required_integer)
    half_width: float = of(required_number)
    n_cycles: int = of(required_integer)
    tau: float | None = of(number)


@dataclass(frozen=True, slots=True, kw_only=True)
class MomentumBalance(Record):
    """Diagnostics of the control-variate dp/dy over the force window (forces.json
    ``momentum_balance``; :mod:`vibroseg.analysis.balance`): the Cundall coefficient
    [-], the bed's weight, the floor force and the damping force [N/m], the damping as
    a fraction of the weight, the control variates used and their coefficients
    ``beta``, the error factor of the fitted coefficients, the two variates' window
    means [Pa/m] and the damped hydrostatic gradient [Pa/m]."""

    cundall: float = of(required_number)
    bed_weight: float = of(required_number)
    floor_force: float = of(required_number)
    damping_force: float = of(required_number)
    damping_fraction_of_weight: float = of(required_number)
    control_variates: tuple[str, ...] = of(texts)
    beta: tuple[float, ...] = of(numbers)
    err_factor: float | None = of(number)
    cv_sum_rule: Estimate = of(nested(Estimate))
    cv_floor: Estimate = of(nested(Estimate))
    dpdy_hydrostatic_damped: Estimate = of(nested(Estimate))
    rule: str = of(required_text)


@dataclass(frozen=True, slots=True, kw_only=True)
class PlateauEstimate(Record):
    """The estimates on the intruder's plateau (forces.json ``plateau``): its window,
    the intruder's mean height [m], dp/dy [Pa/m] with error and tau [cycles], F_p [N/m]."""

    window: Window = of(nested(Window))
    intruder_height: float = of(required_number)
    dpdy: float = of(required_number)
    dpdy_err: float | None = of(number)
    dpdy_tau: float | None = of(number)
    F_p: float = of(required_number)
    F_p_err: float | None = of(number)


@dataclass(frozen=True, slots=True, kw_only=True)
class ErrorTaus(Record):
    """Autocorrelation times [cycles] of the per-cycle series behind each error."""

    dpdy_pressure: float | None = of(number)
    dpdy_hydrostatic: float | None = of(number)
    dpdy_reference: float | None = of(number)
    dpdy_control_variate: float | None = of(number)
    dpdy_engine: float | None = of(number)
    nu_max: float | None = of(number)


# ----------------------------------------------------------------------------- sections
@dataclass(frozen=True, slots=True, kw_only=True)
class RunInfo(Record):
    """The run analysed and its bed: ``run_dir``, ``run_id``, the size ratio ``k`` [-],
    the intruder's diameter ``D`` [m] (None without one), the small diameter ``d`` [m],
    gravity ``g`` [m/s^2], the small discs' density ``rho_small`` [kg/m^3], the mass
    model, the intruder's mass ``intruder_mass`` [kg per m of depth for discs]."""

    run_dir: str = of(required_text)
    run_id: str | None = of(text)
    k: float = of(required_number)
    D: float | None = of(number)
    d: float = of(required_number)
    g: float = of(required_number)
    rho_small: float = of(required_number)
    mass_model: str = of(required_text)
    intruder_mass: float | None = of(number)


@dataclass(frozen=True, slots=True, kw_only=True)
class RiseSection(Record):
    """The rise (:mod:`vibroseg.analysis.rise`): speed ``U`` and its error ``U_err``
    [m/s], the verdict ``rise_status``, the constant-speed window ``rise_window`` [s],
    and whether the intruder reached a plateau."""

    U: float | None = of(number)
    U_err: float | None = of(number)
    rise_status: RiseStatus = of(member(RiseStatus))
    rise_window: tuple[float, float] | None = of(pair)
    plateau_reached: bool | None = of(flag)


@dataclass(frozen=True, slots=True, kw_only=True)
class Windows(Record):
    """The averaging windows: the steady state, the profile's window, the force window
    (None when there is none) and the rule that chose it."""

    steady_state: SteadyState = of(nested(SteadyState))
    profile_window: Window = of(nested(Window))
    force_window: Window | None = of(optional(Window))
    force_window_rule: str = of(required_text)


@dataclass(frozen=True, slots=True, kw_only=True)
class ProfileSection(Record):
    """The slab profile (profile.csv): slab height [m], number of slabs, streaming mean."""

    slab_height: float = of(required_number)
    n_slabs: int = of(required_integer)
    streaming_mean: str = of(required_text)


@dataclass(frozen=True, slots=True, kw_only=True)
class Gradient(Record):
    """The pressure gradient at the intruder, -dP/dy [Pa/m], over the force window.

    ``dpdy`` (with ``dpdy_err``) is the one Eq. 6 uses: from ``dpdy_source``
    (pressure, hydrostatic, reference) by ``gradient_estimator``; the band fitted is
    ``dpdy_fit``. Every source and the control-variate estimate are given with their
    errors; ``intruder_height`` and its spread ``intruder_height_std`` [m] centre the
    band. ``momentum_balance`` and ``engine_average`` are the diagnostics of the
    control-variate and the engine-averaged estimates (``engine_average``: the JSON
    object of :func:`vibroseg.analysis.averaged.summary`, whose keys depend on the run).
    """

    gradient_estimator: str = of(required_text)
    intruder_height: float | None = of(number)
    intruder_height_std: float | None = of(number)
    dpdy: float | None = of(number)
    dpdy_err: float | None = of(number)
    dpdy_source: str = of(required_text)
    dpdy_fit: GradientFit | None = of(optional(GradientFit))
    dpdy_pressure: float | None = of(number)
    dpdy_hydrostatic: float | None = of(number)
    dpdy_reference: float | None = of(number)
    dpdy_pressure_err: float | None = of(number)
    dpdy_hydrostatic_err: float | None = of(number)
    dpdy_reference_err: float | None = of(number)
    dpdy_control_variate: float | None = of(number)
    dpdy_control_variate_err: float | None = of(number)
    momentum_balance: MomentumBalance | None = of(optional(MomentumBalance))
    engine_average: dict[str, Any] | None = of(optional_mapping)
    reference_run: str | None = of(text)

    def __post_init__(self) -> None:
        # held as JSON holds it (lists, not tuples), so that a record and its
        # from_json(to_json()) are equal
        if self.engine_average is not None:
            object.__setattr__(self, "engine_average", plain(self.engine_average))


@dataclass(frozen=True, slots=True, kw_only=True)
class ForceTerms(Record):
    """The forces on the intruder [N/m, per metre of depth] and alpha (Eq. 6, 8-11).

    ``nu_max`` [-] near the intruder (with error, its slab's height [m] and the rule);
    buoyancy ``F_p``; Froude number ``Fr`` and drag coefficient ``C_D`` [-]; drag
    ``F_d`` (negative: it opposes the rise); weight ``G`` = -m g; ``net_force`` =
    F_p - |F_d|; ``alpha`` [-] with ``status`` and ``reason``, and the ``warnings``.
    The drag's parameters: ``lam`` (key ``lambda``) and ``cd_froude_exponent`` of
    Eq. 11 [-], the cylinder length ``L`` [m] and the ``froude_range`` where Eq. 11 is
    trusted [-].
    """

    nu_max: float | None = of(number)
    nu_max_err: float | None = of(number)
    nu_max_height: float | None = of(number)
    nu_max_rule: str = of(required_text)
    F_p: float | None = of(number)
    F_p_err: float | None = of(number)
    Fr: float | None = of(number)
    C_D: float | None = of(number)
    F_d: float | None = of(number)
    F_d_err: float | None = of(number)
    G: float | None = of(number)
    net_force: float | None = of(number)
    net_force_err: float | None = of(number)
    alpha: float | None = of(number)
    alpha_err: float | None = of(number)
    warnings: tuple[str, ...] = of(texts)
    status: AlphaStatus = of(member(AlphaStatus))
    reason: str = of(required_text)
    lam: float = stored_as("lambda", required_number)
    cd_froude_exponent: float = of(required_number)
    L: float = of(required_number)
    froude_range: tuple[float, float] = of(required_pair)


@dataclass(frozen=True, slots=True, kw_only=True)
class Plateau(Record):
    """alpha_eq = m g / F_p on the intruder's plateau [-] with its error, the note that
    says what it is not, and the plateau's ``estimate`` (key ``plateau``; None when the
    intruder reached none)."""

    alpha_eq: float | None = of(number)
    alpha_eq_err: float | None = of(number)
    estimate: PlateauEstimate | None = stored_as("plateau", optional(PlateauEstimate))
    alpha_eq_note: str = of(required_text)


@dataclass(frozen=True, slots=True, kw_only=True)
class Errors(Record):
    """How each error was computed (forces.json ``errors``): the method, the series,
    the autocorrelation times ``tau`` [cycles], the cycles of the pressure fit, and one
    sentence each for U, the forces (key ``F_p, F_d, net_force, alpha``), the
    control-variate dp/dy and what no per-run error sees (``between_seeds``)."""

    method: str = of(required_text)
    series: str = of(required_text)
    tau: ErrorTaus = of(nested(ErrorTaus))
    n_cycles: int | None = of(integer)
    U: str = of(required_text)
    forces: str = stored_as("F_p, F_d, net_force, alpha", required_text)
    dpdy_control_variate: str = of(required_text)
    between_seeds: str = of(required_text)


#: The sections of :class:`Forces` stored flat at the top level of forces.json.
_FLAT_SECTIONS = ("run", "rise", "windows", "profile", "gradient", "forces", "plateau")


@dataclass(frozen=True, slots=True, kw_only=True)
class Forces:
    """The analysis of one run (forces.json), in the sections of the pipeline.

    ``run``, ``rise``, ``windows``, ``profile``, ``gradient``, ``forces`` and
    ``plateau`` own top-level keys of forces.json; ``errors``, ``conventions`` (topic ->
    sentence) and ``options`` (:meth:`vibroseg.analysis.AnalysisOptions.to_dict`) are
    stored under their own keys; ``schema`` is :data:`FORCES_SCHEMA`.
    """

    run: RunInfo
    rise: RiseSection
    windows: Windows
    profile: ProfileSection
    gradient: Gradient
    forces: ForceTerms
    plateau: Plateau
    errors: Errors
    conventions: dict[str, str]
    options: dict[str, Any]
    schema: int = FORCES_SCHEMA

    def __post_init__(self) -> None:
        # held as JSON holds them (lists, not tuples; plain strings)
        object.__setattr__(self, "options", plain(self.options))
        object.__setattr__(self, "conventions", dict(self.conventions))

    @property
    def status(self) -> AlphaStatus:
        """Why alpha is or is not defined (``forces.status``)."""
        return self.forces.status

    @property
    def alpha(self) -> float | None:
        """alpha of Eq. 8 [-], None when undefined (``forces.alpha``)."""
        return self.forces.alpha

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """Every top-level key of forces.json, in the order :meth:`to_json` writes them."""
        flat = [k for name in _FLAT_SECTIONS for k in _SECTION_TYPES[name].keys()]
        return ("schema", *flat, "options", "errors", "conventions")

    def to_json(self) -> dict[str, Any]:
        """forces.json as a JSON object: exactly :meth:`keys`."""
        out: dict[str, Any] = {"schema": self.schema}
        for name in _FLAT_SECTIONS:
            out.update(getattr(self, name).to_json())
        out["options"] = plain(self.options)
        out["errors"] = self.errors.to_json()
        out["conventions"] = dict(self.conventions)
        return out

    @classmethod
    def from_json(cls, data: Mapping[str, Any], *, where: str = "forces.json") -> Forces:
        """The record of a forces.json object ``data`` (``where``: the file, for errors).

        Raises :class:`RecordError` for a schema newer than :data:`FORCES_SCHEMA`, a
        missing key or an unknown one; a missing ``schema`` reads as 1."""
        schema = data.get("schema", 1)
        if not isinstance(schema, int) or isinstance(schema, bool) or schema > FORCES_SCHEMA:
            raise RecordError(
                f"{where}: forces.json schema {schema!r} is newer than this vibroseg reads "
                f"({FORCES_SCHEMA}); upgrade vibroseg or re-analyse the run"
            )
        extra = sorted(set(data) - set(cls.keys()))
        if extra:
            raise RecordError(f"{where}: unknown keys {', '.join(map(repr, extra))}")
        for key in ("options", "errors", "conventions"):
            if key not in data:
                raise RecordError(f"{where}: no key {key!r} (written by another vibroseg?)")
        return cls(
            run=RunInfo._take(data, where),
            rise=RiseSection._take(data, where),
            windows=Windows._take(data, where),
            profile=ProfileSection._take(data, where),
            gradient=Gradient._take(data, where),
            forces=ForceTerms._take(data, where),
            plateau=Plateau._take(data, where),
            errors=Errors.from_json(mapping(data["errors"], where), where=at(where, "errors")),
            conventions=sentences(data["conventions"], at(where, "conventions")),
            options=mapping(data["options"], at(where, "options")),
            schema=schema,
        )


_SECTION_TYPES: dict[str, type[Record]] = {
    "run": RunInfo,
    "rise": RiseSection,
    "windows": Windows,
    "profile": ProfileSection,
    "gradient": Gradient,
    "forces": ForceTerms,
    "plateau": Plateau,
}
