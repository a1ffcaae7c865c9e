"""The shape of what the stages hand each other: every status as an enum, and the
result of an analysis, :class:`Forces` (``forces.json``), as a typed record.

A newcomer learns the shape of a run's result from this one file. Each status is a
:class:`enum.StrEnum` defined here once: a member compares and serialises equal to
its string, so meta.json, forces.json and summary.csv read and write the same bytes
as plain strings did.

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
schema, a missing key or an unknown key is refused with :class:`RecordError`, naming
the file (re-analyse the run with this vibroseg to rewrite it).
"""

from __future__ import annotations

import copy
import dataclasses
import enum
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

from vibroseg.errors import AnalysisError

#: Version of the forces.json layout (module docstring).
FORCES_SCHEMA = 1


class RecordError(AnalysisError):
    """A record file (forces.json) does not have the layout this vibroseg reads."""


# ----------------------------------------------------------------------------- statuses
class RunStatus(enum.StrEnum):
    """The ``status`` of a run in its meta.json (docs/run-directory.md), and of its row
    in summary.csv and ``vibroseg status``."""

    #: written first: a run directory that still says so was cut off or is running
    RUNNING = "running"
    #: written last: the commit marker of a run (its files are all there)
    COMPLETE = "complete"
    #: the engine's stability checks stopped the run (the directory is kept)
    UNSTABLE = "unstable"
    #: the engine or the worker failed
    FAILED = "failed"
    #: SIGINT or SIGTERM
    INTERRUPTED = "interrupted"
    #: summary.csv only: an indexed run without a readable meta.json (never in meta.json)
    MISSING = "missing"
    #: ``vibroseg status`` only: a planned run not started yet (never in meta.json)
    QUEUED = "queued"


class RiseStatus(enum.StrEnum):
    """The rise rule's verdict (:func:`vibroseg.analysis.rise.rise_speed`): meta.json's
    ``rise.status``, forces.json's ``rise_status``, summary.csv's ``rise_status``."""

    #: climbed at least one small diameter, speed above 2 standard errors
    ROSE = "rose"
    #: climbed, but the speed is within 2 standard errors of 0 (or negative)
    RISE_NOT_SIGNIFICANT = "rise_not_significant"
    #: never climbed one small diameter above its start height
    DID_NOT_RISE = "did_not_rise"
    #: too few whole cycles for the start, the end or the rise window
    WINDOW_TOO_SHORT = "window_too_short"
    #: the bed has no intruder
    NO_INTRUDER = "no_intruder"

    @property
    def climbed(self) -> bool:
        """The rule found a climb with a rise window, significant or not (the drag and
        the net force are defined; whether intruders rise at a k is for its seeds)."""
        return self in (RiseStatus.ROSE, RiseStatus.RISE_NOT_SIGNIFICANT)


class AlphaStatus(enum.StrEnum):
    """Why alpha is or is not defined: forces.json's ``status``, summary.csv's
    ``alpha_status`` (:func:`vibroseg.analysis.forces.buoyancy_and_alpha`)."""

    OK = "ok"
    NO_INTRUDER = "no_intruder"
    NO_STEADY_WINDOW = "no_steady_window"
    DID_NOT_RISE = "did_not_rise"
    RISE_NOT_SIGNIFICANT = "rise_not_significant"
    RISE_WINDOW_TOO_SHORT = "rise_window_too_short"
    GRADIENT_NOT_SIGNIFICANT = "gradient_not_significant"
    NET_FORCE_NOT_POSITIVE = "net_force_not_positive"
    #: summary.csv only: a complete run without a valid forces.json
    NOT_ANALYSED = "not_analysed"


class RunState(enum.StrEnum):
    """What a sweep does with a planned run (:func:`vibroseg.campaign.directory.run_state`,
    :func:`vibroseg.campaign.resume.plan_states`)."""

    #: complete and analysed: nothing
    DONE = "done"
    #: complete, forces.json missing or invalid: analyse it
    ANALYZE = "analyze"
    #: kept as the engine stopped it: nothing
    UNSTABLE = "unstable"
    #: cut off after a checkpoint: continue it
    RESUME = "resume"
    #: missing or cut off without a checkpoint: run it
    RUN = "run"
    #: a shorter complete run of the same lineage: extend it
    EXTEND = "extend"

    @property
    def simulates(self) -> bool:
        """The state runs the engine (run, resume, extend)."""
        return self in (RunState.RUN, RunState.RESUME, RunState.EXTEND)

    @property
    def todo(self) -> bool:
        """The state needs a worker (it simulates, or analyses)."""
        return self.simulates or self is RunState.ANALYZE


class FitStatus(enum.StrEnum):
    """The ``status`` of alpha_fit.json (ok, insufficient), of its ``rise_threshold``
    (undefined) and of a verification (ok, no_fit)."""

    OK = "ok"
    #: too few k values with an alpha to fit alpha(k)
    INSUFFICIENT = "insufficient"
    #: the rise threshold could not be estimated
    UNDEFINED = "undefined"
    #: verify: the campaign has no alpha fit
    NO_FIT = "no_fit"


# ----------------------------------------------------------------------------- reading
def _where(where: str, key: str) -> str:
    return f"{where}: key {key!r}"


def _number(value: Any, where: str) -> float | None:
    """A number or null [any unit]; ints stay ints (the bytes do not change)."""
    if value is None or (isinstance(value, int | float) and not isinstance(value, bool)):
        return value
    raise RecordError(f"{where} must be a number or null; got {value!r}")


def _required_number(value: Any, where: str) -> float:
    num = _number(value, where)
    if num is None:
        raise RecordError(f"{where} must be a number; got null")
    return num


def _integer(value: Any, where: str) -> int | None:
    if value is None or (isinstance(value, int) and not isinstance(value, bool)):
        return value
    raise RecordError(f"{where} must be an integer or null; got {value!r}")


def _required_integer(value: Any, where: str) -> int:
    num = _integer(value, where)
    if num is None:
        raise RecordError(f"{where} must be an integer; got null")
    return num


def _text(value: Any, where: str) -> str | None:
    if value is None or isinstance(value, str):
        return value
    raise RecordError(f"{where} must be a string or null; got {value!r}")


def _required_text(value: Any, where: str) -> str:
    text = _text(value, where)
    if text is None:
        raise RecordError(f"{where} must be a string; got null")
    return text


def _flag(value: Any, where: str) -> bool | None:
    if value is None or isinstance(value, bool):
        return value
    raise RecordError(f"{where} must be true, false or null; got {value!r}")


def _numbers(value: Any, where: str) -> tuple[float, ...]:
    if not isinstance(value, list | tuple):
        raise RecordError(f"{where} must be a list of numbers; got {value!r}")
    return tuple(_required_number(v, where) for v in value)


def _pair(value: Any, where: str) -> tuple[float, float] | None:
    if value is None:
        return None
    nums = _numbers(value, where)
    if len(nums) != 2:
        raise RecordError(f"{where} must be a pair of numbers; got {value!r}")
    return (nums[0], nums[1])


def _required_pair(value: Any, where: str) -> tuple[float, float]:
    pair = _pair(value, where)
    if pair is None:
        raise RecordError(f"{where} must be a pair of numbers; got null")
    return pair


def _texts(value: Any, where: str) -> tuple[str, ...]:
    if not isinstance(value, list | tuple):
        raise RecordError(f"{where} must be a list of strings; got {value!r}")
    return tuple(_required_text(v, where) for v in value)


def _mapping(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise RecordError(f"{where} must be an object; got {value!r}")
    return copy.deepcopy(dict(value))


def _optional_mapping(value: Any, where: str) -> dict[str, Any] | None:
    return None if value is None else _mapping(value, where)


def _sentences(value: Any, where: str) -> dict[str, str]:
    return {str(k): _required_text(v, where) for k, v in _mapping(value, where).items()}


_E = TypeVar("_E", bound=enum.StrEnum)


def _member(kind: type[_E]) -> Callable[[Any, str], _E]:
    def read(value: Any, where: str) -> _E:
        try:
            return kind(value)
        except ValueError:
            allowed = ", ".join(m.value for m in kind)
            raise RecordError(f"{where} must be one of {allowed}; got {value!r}") from None

    return read


_R = TypeVar("_R", bound="_Record")


def _nested(kind: type[_R]) -> Callable[[Any, str], _R]:
    def read(value: Any, where: str) -> _R:
        return kind.from_json(_mapping(value, where), where=where)

    return read


def _optional(kind: type[_R]) -> Callable[[Any, str], _R | None]:
    def read(value: Any, where: str) -> _R | None:
        return None if value is None else _nested(kind)(value, where)

    return read


def _key(name: str | None, read: Callable[[Any, str], Any]) -> Any:
    """A dataclass field stored under ``name`` (its own name when None), read by ``read``."""
    return field(metadata={"key": name, "read": read})


def _of(read: Callable[[Any, str], Any]) -> Any:
    return _key(None, read)


def _plain(value: Any) -> Any:
    """``value`` as JSON: records as objects, enums as their strings, tuples as lists."""
    if isinstance(value, _Record):
        return value.to_json()
    if isinstance(value, enum.StrEnum):
        return str(value)
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    return value


class _Record:
    """A frozen dataclass stored as one JSON object: each field under its key, then the
    keys derived from the fields (:attr:`DERIVED`, written by :meth:`derived`)."""

    #: JSON keys computed from the fields (written, checked on reading, not stored)
    DERIVED: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def _fields(cls) -> tuple[dataclasses.Field[Any], ...]:
        return dataclasses.fields(cast(Any, cls))

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The JSON keys of the record, in the order it writes them."""
        return (*(f.metadata["key"] or f.name for f in cls._fields()), *cls.DERIVED)

    def derived(self) -> dict[str, Any]:
        """The values of :attr:`DERIVED`."""
        return {}

    def to_json(self) -> dict[str, Any]:
        """The record as a JSON object (plain dicts, lists, strings and numbers)."""
        out = {f.metadata["key"] or f.name: _plain(getattr(self, f.name)) for f in self._fields()}
        out.update(self.derived())
        return out

    @classmethod
    def from_json(cls: type[_R], data: Mapping[str, Any], *, where: str = "record") -> _R:
        """The record of ``data``, which must hold exactly :meth:`keys` (``where`` names
        the file in the errors)."""
        extra = sorted(set(data) - set(cls.keys()))
        if extra:
            raise RecordError(f"{where}: unknown keys {', '.join(map(repr, extra))}")
        return cls._take(data, where)

    @classmethod
    def _take(cls: type[_R], data: Mapping[str, Any], where: str) -> _R:
        """The record of the keys of ``data`` it owns (others are left alone)."""
        values: dict[str, Any] = {}
        for f in cls._fields():
            key = f.metadata["key"] or f.name
            if key not in data:
                raise RecordError(f"{where}: no key {key!r} (written by another vibroseg?)")
            values[f.name] = f.metadata["read"](data[key], _where(where, key))
        record = cls(**values)
        for key, value in record.derived().items():
            if key not in data:
                raise RecordError(f"{where}: no key {key!r} (written by another vibroseg?)")
            if data[key] != value:
                raise RecordError(
                    f"{where}: key {key!r} is {data[key]!r}, its fields give {value!r}"
                )
        return record


# ----------------------------------------------------------------------------- windows
@dataclass(frozen=True, slots=True, kw_only=True)
class Window(_Record):
    """Consecutive whole vibration cycles ``[first, last]`` and their span
    ``[t_start, t_end]`` [s] from the start of the vibration; ``source`` names the rule
    that chose it (steady_state, rise_window, rise_window_and_steady_state, user,
    all_cycles_no_steady_state, plateau). JSON adds ``n_cycles``."""

    first: int = _of(_required_integer)
    last: int = _of(_required_integer)
    t_start: float = _of(_required_number)
    t_end: float = _of(_required_number)
    source: str = _of(_required_text)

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
class SteadyState(_Record):
    """The steady state of a run (:func:`vibroseg.analysis.steady.steady_state`):
    ``window`` None when there is none; the MSER truncation cycles of the kinetic energy
    and of the bed centroid; ``rule`` in words. JSON adds ``skipped_cycles``."""

    window: Window | None = _of(_optional(Window))
    n_whole_cycles: int = _of(_required_integer)
    ke_start_cycle: int | None = _of(_integer)
    centroid_start_cycle: int | None = _of(_integer)
    rule: str = _of(_required_text)

    @property
    def skipped_cycles(self) -> int | None:
        """Cycles before the steady state (None without one)."""
        return self.window.first if self.window else None

    DERIVED = ("skipped_cycles",)

    def derived(self) -> dict[str, Any]:
        return {"skipped_cycles": self.skipped_cycles}


# ----------------------------------------------------------------------------- estimates
@dataclass(frozen=True, slots=True, kw_only=True)
class Estimate(_Record):
    """A mean over the cycles of a window: ``value``, its long-run standard error
    ``err`` and the autocorrelation time ``tau`` [cycles] of the series (units of the
    quantity)."""

    value: float | None = _of(_number)
    err: float | None = _of(_number)
    tau: float | None = _of(_number)


@dataclass(frozen=True, slots=True, kw_only=True)
class GradientFit(_Record):
    """The band of the dp/dy fit (forces.json ``dpdy_fit``): ``y_lo``, ``y_hi`` [m],
    its ``half_width`` W [m], the slabs in it, the cycles fitted and ``tau`` [cycles]."""

    y_lo: float = _of(_required_number)
    y_hi: float = _of(_required_number)
    n_slabs: int = _of(_required_integer)
    half_width: float = _of(_required_number)
    n_cycles: int = _of(_required_integer)
    tau: float | None = _of(_number)


@dataclass(frozen=True, slots=True, kw_only=True)
class MomentumBalance(_Record):
    """Diagnostics of the control-variate dp/dy over the force window (forces.json
    ``momentum_balance``; :mod:`vibroseg.analysis.balance`): the Cundall coefficient
    [-], the bed's weight, the floor force and the damping force [N/m], the damping as
    a fraction of the weight, the control variates used and their coefficients
    ``beta``, the error factor of the fitted coefficients, the two variates' window
    means [Pa/m] and the damped hydrostatic gradient [Pa/m]."""

    cundall: float = _of(_required_number)
    bed_weight: float = _of(_required_number)
    floor_force: float = _of(_required_number)
    damping_force: float = _of(_required_number)
    damping_fraction_of_weight: float = _of(_required_number)
    control_variates: tuple[str, ...] = _of(_texts)
    beta: tuple[float, ...] = _of(_numbers)
    err_factor: float | None = _of(_number)
    cv_sum_rule: Estimate = _of(_nested(Estimate))
    cv_floor: Estimate = _of(_nested(Estimate))
    dpdy_hydrostatic_damped: Estimate = _of(_nested(Estimate))
    rule: str = _of(_required_text)


@dataclass(frozen=True, slots=True, kw_only=True)
class PlateauEstimate(_Record):
    """The estimates on the intruder's plateau (forces.json ``plateau``): its window,
    the intruder's mean height [m], dp/dy [Pa/m] with error and tau [cycles], F_p [N/m]."""

    window: Window = _of(_nested(Window))
    intruder_height: float = _of(_required_number)
    dpdy: float = _of(_required_number)
    dpdy_err: float | None = _of(_number)
    dpdy_tau: float | None = _of(_number)
    F_p: float = _of(_required_number)
    F_p_err: float | None = _of(_number)


@dataclass(frozen=True, slots=True, kw_only=True)
class ErrorTaus(_Record):
    """Autocorrelation times [cycles] of the per-cycle series behind each error."""

    dpdy_pressure: float | None = _of(_number)
    dpdy_hydrostatic: float | None = _of(_number)
    dpdy_reference: float | None = _of(_number)
    dpdy_control_variate: float | None = _of(_number)
    dpdy_engine: float | None = _of(_number)
    nu_max: float | None = _of(_number)


# ----------------------------------------------------------------------------- sections
@dataclass(frozen=True, slots=True, kw_only=True)
class RunInfo(_Record):
    """The run analysed and its bed: ``run_dir``, ``run_id``, the size ratio ``k`` [-],
    the intruder's diameter ``D`` [m] (None without one), the small diameter ``d`` [m],
    gravity ``g`` [m/s^2], the small discs' density ``rho_small`` [kg/m^3], the mass
    model, the intruder's mass ``intruder_mass`` [kg per m of depth for discs]."""

    run_dir: str = _of(_required_text)
    run_id: str | None = _of(_text)
    k: float = _of(_required_number)
    D: float | None = _of(_number)
    d: float = _of(_required_number)
    g: float = _of(_required_number)
    rho_small: float = _of(_required_number)
    mass_model: str = _of(_required_text)
    intruder_mass: float | None = _of(_number)


@dataclass(frozen=True, slots=True, kw_only=True)
class RiseSection(_Record):
    """The rise (:mod:`vibroseg.analysis.rise`): speed ``U`` and its error ``U_err``
    [m/s], the verdict ``rise_status``, the constant-speed window ``rise_window`` [s],
    and whether the intruder reached a plateau."""

    U: float | None = _of(_number)
    U_err: float | None = _of(_number)
    rise_status: RiseStatus = _of(_member(RiseStatus))
    rise_window: tuple[float, float] | None = _of(_pair)
    plateau_reached: bool | None = _of(_flag)


@dataclass(frozen=True, slots=True, kw_only=True)
class Windows(_Record):
    """The averaging windows: the steady state, the profile's window, the force window
    (None when there is none) and the rule that chose it."""

    steady_state: SteadyState = _of(_nested(SteadyState))
    profile_window: Window = _of(_nested(Window))
    force_window: Window | None = _of(_optional(Window))
    force_window_rule: str = _of(_required_text)


@dataclass(frozen=True, slots=True, kw_only=True)
class ProfileSection(_Record):
    """The slab profile (profile.csv): slab height [m], number of slabs, streaming mean."""

    slab_height: float = _of(_required_number)
    n_slabs: int = _of(_required_integer)
    streaming_mean: str = _of(_required_text)


@dataclass(frozen=True, slots=True, kw_only=True)
class Gradient(_Record):
    """The pressure gradient at the intruder, -dP/dy [Pa/m], over the force window.

    ``dpdy`` (with ``dpdy_err``) is the one Eq. 6 uses: from ``dpdy_source``
    (pressure, hydrostatic, reference) by ``gradient_estimator``; the band fitted is
    ``dpdy_fit``. Every source and the control-variate estimate are given with their
    errors; ``intruder_height`` and its spread ``intruder_height_std`` [m] centre the
    band. ``momentum_balance`` and ``engine_average`` are the diagnostics of the
    control-variate and the engine-averaged estimates (``engine_average``: the JSON
    object of :func:`vibroseg.analysis.averaged.summary`, whose keys depend on the run).
    """

    gradient_estimator: str = _of(_required_text)
    intruder_height: float | None = _of(_number)
    intruder_height_std: float | None = _of(_number)
    dpdy: float | None = _of(_number)
    dpdy_err: float | None = _of(_number)
    dpdy_source: str = _of(_required_text)
    dpdy_fit: GradientFit | None = _of(_optional(GradientFit))
    dpdy_pressure: float | None = _of(_number)
    dpdy_hydrostatic: float | None = _of(_number)
    dpdy_reference: float | None = _of(_number)
    dpdy_pressure_err: float | None = _of(_number)
    dpdy_hydrostatic_err: float | None = _of(_number)
    dpdy_reference_err: float | None = _of(_number)
    dpdy_control_variate: float | None = _of(_number)
    dpdy_control_variate_err: float | None = _of(_number)
    momentum_balance: MomentumBalance | None = _of(_optional(MomentumBalance))
    engine_average: dict[str, Any] | None = _of(_optional_mapping)
    reference_run: str | None = _of(_text)


@dataclass(frozen=True, slots=True, kw_only=True)
class ForceTerms(_Record):
    """The forces on the intruder [N/m, per metre of depth] and alpha (Eq. 6, 8-11).

    ``nu_max`` [-] near the intruder (with error, its slab's height [m] and the rule);
    buoyancy ``F_p``; Froude number ``Fr`` and drag coefficient ``C_D`` [-]; drag
    ``F_d`` (negative: it opposes the rise); weight ``G`` = -m g; ``net_force`` =
    F_p - |F_d|; ``alpha`` [-] with ``status`` and ``reason``, and the ``warnings``.
    The drag's parameters: ``lam`` (key ``lambda``) and ``cd_froude_exponent`` of
    Eq. 11 [-], the cylinder length ``L`` [m] and the ``froude_range`` where Eq. 11 is
    trusted [-].
    """

    nu_max: float | None = _of(_number)
    nu_max_err: float | None = _of(_number)
    nu_max_height: float | None = _of(_number)
    nu_max_rule: str = _of(_required_text)
    F_p: float | None = _of(_number)
    F_p_err: float | None = _of(_number)
    Fr: float | None = _of(_number)
    C_D: float | None = _of(_number)
    F_d: float | None = _of(_number)
    F_d_err: float | None = _of(_number)
    G: float | None = _of(_number)
    net_force: float | None = _of(_number)
    net_force_err: float | None = _of(_number)
    alpha: float | None = _of(_number)
    alpha_err: float | None = _of(_number)
    warnings: tuple[str, ...] = _of(_texts)
    status: AlphaStatus = _of(_member(AlphaStatus))
    reason: str = _of(_required_text)
    lam: float = _key("lambda", _required_number)
    cd_froude_exponent: float = _of(_required_number)
    L: float = _of(_required_number)
    froude_range: tuple[float, float] = _of(_required_pair)


@dataclass(frozen=True, slots=True, kw_only=True)
class Plateau(_Record):
    """alpha_eq = m g / F_p on the intruder's plateau [-] with its error, the note that
    says what it is not, and the plateau's ``estimate`` (key ``plateau``; None when the
    intruder reached none)."""

    alpha_eq: float | None = _of(_number)
    alpha_eq_err: float | None = _of(_number)
    estimate: PlateauEstimate | None = _key("plateau", _optional(PlateauEstimate))
    alpha_eq_note: str = _of(_required_text)


@dataclass(frozen=True, slots=True, kw_only=True)
class Errors(_Record):
    """How each error was computed (forces.json ``errors``): the method, the series,
    the autocorrelation times ``tau`` [cycles], the cycles of the pressure fit, and one
    sentence each for U, the forces (key ``F_p, F_d, net_force, alpha``), the
    control-variate dp/dy and what no per-run error sees (``between_seeds``)."""

    method: str = _of(_required_text)
    series: str = _of(_required_text)
    tau: ErrorTaus = _of(_nested(ErrorTaus))
    n_cycles: int | None = _of(_integer)
    U: str = _of(_required_text)
    forces: str = _key("F_p, F_d, net_force, alpha", _required_text)
    dpdy_control_variate: str = _of(_required_text)
    between_seeds: str = _of(_required_text)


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
        out["options"] = _plain(self.options)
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
            errors=Errors.from_json(_mapping(data["errors"], where), where=_where(where, "errors")),
            conventions=_sentences(data["conventions"], _where(where, "conventions")),
            options=_mapping(data["options"], _where(where, "options")),
            schema=schema,
        )


_SECTION_TYPES: dict[str, type[_Record]] = {
    "run": RunInfo,
    "rise": RiseSection,
    "windows": Windows,
    "profile": ProfileSection,
    "gradient": Gradient,
    "forces": ForceTerms,
    "plateau": Plateau,
}
