"""The engine boundary: one small interface, what an engine can do, a registry, and what
every engine shares.

Nothing outside ``vibroseg.engine`` knows which engine produced a run directory, nor
compares an engine's name: it asks the registry (:func:`engine_names`,
:func:`get_engine`, ``vibroseg.engine.DEFAULT_ENGINE``) and an engine's
:class:`Capabilities`, as ASE asks a calculator for its ``implemented_properties``.

An engine takes a validated scene and a prepared run directory (initial configuration
already written) and fills it: the deck it ran, the engine log, the samples (through
:class:`vibroseg.rundir.SampleRecorder`) and its own description for the metadata. Each
engine owns every deck it runs: the bed (:meth:`Engine.render`, :meth:`Engine.run`) and
the two-body collision (:meth:`Engine.collide`).

Every engine implements :class:`Engine`, whose arguments every engine honours. What only
some engines can do adds arguments to :meth:`Engine.run` on a protocol of its own
(:class:`StopsEarly`: a run-length rule; :class:`Restartable`: restart points), declared
by the matching flag of :class:`Capabilities` (:data:`CAPABILITY_ARGUMENTS`);
:func:`run_options` passes them only to an engine that has them and refuses them, naming
the engines that can, to one that has not.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Protocol, TypeVar

import numpy as np

from vibroseg.engine.datafile import DataFile
from vibroseg.engine.restart import FINAL_STEM, RestartPoint
from vibroseg.errors import ConfigError
from vibroseg.rundir import SampleRecorder
from vibroseg.scene.model import Scene

#: Steps between stability checks while the bed settles (every engine).
SETTLE_CHECK_STEPS = 5000
#: Lines of the engine log quoted in an error.
LOG_TAIL_LINES = 20


@dataclass(frozen=True, slots=True, kw_only=True)
class Capabilities:
    """What an engine can do besides integrating a whole scene: declared by each engine
    (its class attribute ``capabilities``), asked by everyone else.

    Attributes
    ----------
    in_process : bool
        Runs inside this Python process (through a library): one process runs one such
        engine at a time, and its CPU time is measured. False: a child process of its own.
    restartable : bool
        Writes restart points and continues from one (:class:`Restartable`): checkpoints
        while it runs, resuming a run cut off after one, extending a complete run.
    stops_early : bool
        Ends its production run at a sample when a run-length rule says so
        (:class:`StopsEarly`, ``numerics.stop_rule``).
    live_checks : bool
        Checks the stability of every sample while it runs, so an unstable run ends at its
        first bad sample. False: the samples are checked once the engine has finished
        (only its thermo output, atom count and kinetic energy, is watched live).
    limitation : str
        Why it lacks what it lacks, as a phrase for messages ("runs its whole deck in one
        process"); empty when it has every capability.
    """

    in_process: bool
    restartable: bool
    stops_early: bool
    live_checks: bool
    limitation: str = ""


#: The capability flags of :class:`Capabilities` (the fields but ``limitation``).
CAPABILITY_FLAGS = tuple(f.name for f in fields(Capabilities) if f.type in (bool, "bool"))
#: The keyword arguments a capability adds to :meth:`Engine.run` (:class:`StopsEarly`,
#: :class:`Restartable`): exactly the engines with the flag take them.
CAPABILITY_ARGUMENTS: dict[str, tuple[str, ...]] = {
    "stops_early": ("stop_rule",),
    "restartable": ("checkpoint_every", "restart", "final_stem"),
}


class StopDecision(Protocol):
    """One check of a run-length rule, as the engine reads it."""

    @property
    def stop(self) -> bool:
        """True when the run ends at the check's sample."""
        ...


D = TypeVar("D", bound=StopDecision)
E = TypeVar("E", bound="Engine")


@dataclass
class EngineResult:
    """What an engine reports about a finished (or failed) integration."""

    recorder: SampleRecorder
    n_steps: int = 0
    wall_time_s: float = 0.0
    #: CPU seconds of the thread that drove an in-process engine (None: not measured,
    #: e.g. an engine in a child process); unlike the wall time, it does not grow when
    #: other work shares the cores, so it is what cost studies compare
    cpu_time_s: float | None = None
    max_overlap: float = 0.0
    #: The run-length rule's record (:meth:`StopRule.record`) when the run had a rule,
    #: else None
    stop: dict[str, Any] | None = None

    @property
    def steps_per_s(self) -> float:
        return self.n_steps / self.wall_time_s if self.wall_time_s > 0 else float("nan")


class StopRule(Protocol[D]):
    """What an engine that stops early asks of a run-length rule (``numerics.stop_rule``;
    the rule itself lives in the run stage, :mod:`vibroseg.run.stop_rule`). A rule is a
    value: the engine keeps the decision of each check (a :class:`StopDecision`) and
    hands the last one back to the next."""

    @property
    def name(self) -> str:
        """The rule's name, as ``numerics.stop_rule`` spells it."""
        ...

    def check_times(self) -> np.ndarray:
        """The times [s of the vibrated run] after which the rule is checked."""
        ...

    def rows(self, recorder: SampleRecorder, start: int) -> np.ndarray:
        """The rule's rows (one per sample) for the samples ``start:`` of ``recorder``;
        the engine stacks them check by check into the rows of the samples so far."""
        ...

    def decide(self, rows: np.ndarray, previous: D | None) -> D:
        """The check on the rows of the samples so far, given the previous check
        (None at the first)."""
        ...

    def record(self, last: D | None, *, step: int | None, n_checks: int) -> dict[str, Any]:
        """What meta.json records of the rule (key ``stop_rule``): ``last`` is the last
        check made, ``step`` the sample step of a check that stopped the run (None
        otherwise), ``n_checks`` the checks made."""
        ...


class Engine(Protocol):
    """What every engine implements; every argument is honoured by every engine."""

    #: The engine's name in the registry, on the command line and in meta.json.
    name: str
    #: How a person calls it ("LAMMPS"), for tables and figures.
    title: str
    capabilities: Capabilities

    def info(self) -> dict[str, Any]:
        """Name, version and what was found, recorded in meta.json (the run id hashes
        its name and version)."""
        ...

    def render(self, scene: Scene) -> str:
        """The full deck text for ``scene``."""
        ...

    def run(self, scene: Scene, run_dir: Path, result: EngineResult, *, progress: bool) -> None:
        """Integrate ``scene`` in ``run_dir`` from its initial.data, the whole settling and
        production run, filling ``result`` as it goes (so a failure part way still leaves
        what was measured); ``progress`` shows a progress bar."""
        ...

    def collide(
        self, scene: Scene, data: DataFile, *, steps: int, wall: bool, folder: Path
    ) -> np.ndarray:
        """Run the two bodies of ``data`` for ``steps`` steps with the bed's contact
        model (no gravity, no Cundall damping; a still floor at y = 0 when ``wall``)
        in ``folder``; the final velocities (n, 2) [m/s] in id order. Raises
        :class:`vibroseg.errors.EngineError` when the integration fails."""
        ...


class StopsEarly(Engine, Protocol):
    """An engine with ``capabilities.stops_early``: its run takes a run-length rule."""

    def run(
        self,
        scene: Scene,
        run_dir: Path,
        result: EngineResult,
        *,
        progress: bool,
        stop_rule: StopRule[Any] | None = None,
    ) -> None:
        """:meth:`Engine.run`, ending the production run at the first check time at
        which ``stop_rule`` says so (its record in ``result.stop``)."""
        ...


class Restartable(Engine, Protocol):
    """An engine with ``capabilities.restartable``: its run writes restart points and
    continues from one (:mod:`vibroseg.engine.restart`)."""

    def run(
        self,
        scene: Scene,
        run_dir: Path,
        result: EngineResult,
        *,
        progress: bool,
        checkpoint_every: float = 0.0,
        restart: RestartPoint | None = None,
        final_stem: str = FINAL_STEM,
    ) -> None:
        """:meth:`Engine.run`, writing a checkpoint every ``checkpoint_every`` simulated
        seconds (0: none), continuing from ``restart`` instead of the initial state
        (``result.recorder`` then holds the samples up to it) and writing the restart
        point at the end with the stem ``final_stem``."""
        ...


_REGISTRY: dict[str, Callable[[], Engine]] = {}


def register(cls: type[E]) -> type[E]:
    """Class decorator: make ``get_engine(cls.name)`` build this engine (the order of
    registration is the order of :func:`engine_names`)."""
    _REGISTRY[cls.name] = cls
    return cls


def engine_names(can: str | None = None) -> tuple[str, ...]:
    """The registered engines' names, in registration order; with ``can`` (a capability
    flag, :data:`CAPABILITY_FLAGS`) only those of the engines that have it."""
    if can is not None and can not in CAPABILITY_FLAGS:
        raise ValueError(f"no capability {can!r}; one of {', '.join(CAPABILITY_FLAGS)}")
    return tuple(
        name for name, make in _REGISTRY.items() if can is None or getattr(make().capabilities, can)
    )


def get_engine(name: str) -> Engine:
    """The engine called ``name`` (one of :func:`engine_names`)."""
    if name not in _REGISTRY:
        raise ConfigError(f"engine must be one of {', '.join(_REGISTRY)}; got {name!r}")
    return _REGISTRY[name]()


def require(
    engine: Engine, capability: str, *, needs: str, cannot: str, instead: str, parameter: str
) -> None:
    """Refuse (ConfigError for ``parameter``) what needs ``capability`` when ``engine``
    lacks it. The message says what ``needs`` it, the engines that can, why this one
    cannot (its ``limitation``) do what (``cannot``), and what to do ``instead``."""
    if capability not in CAPABILITY_FLAGS:
        raise ValueError(f"no capability {capability!r}; one of {', '.join(CAPABILITY_FLAGS)}")
    if getattr(engine.capabilities, capability):
        return
    able = engine_names(can=capability)
    who = f"the {' or '.join(able)} engine" if able else "an engine that can"
    why = engine.capabilities.limitation
    raise ConfigError(
        f"{needs} needs {who} (the {engine.name} engine {why + ' and ' if why else ''}"
        f"cannot {cannot}); {instead}",
        parameter=parameter,
    )


def run_options(
    engine: Engine,
    *,
    stop_rule: StopRule[Any] | None = None,
    checkpoint_every: float = 0.0,
    restart: RestartPoint | None = None,
    final_stem: str | None = None,
) -> dict[str, Any]:
    """The keyword arguments of ``engine.run`` beyond :class:`Engine`'s for what is
    asked: a run-length rule, checkpoints, a restart point to continue from, another
    stem for the final restart point. Each is passed only when asked for, so an engine
    never receives an argument it does not take; one that needs a capability the engine
    lacks is refused (ConfigError, :func:`require`)."""
    options: dict[str, Any] = {}
    if stop_rule is not None:
        require(
            engine,
            "stops_early",
            needs=f"numerics.stop_rule={stop_rule.name!r}",
            cannot="end it early",
            instead="give 'off'",
            parameter="numerics.stop_rule",
        )
        options["stop_rule"] = stop_rule
    if checkpoint_every:
        require(
            engine,
            "restartable",
            needs="checkpoint_every",
            cannot="restart",
            instead="give 0",
            parameter="checkpoint_every",
        )
        options["checkpoint_every"] = checkpoint_every
    if restart is not None or final_stem is not None:
        require(
            engine,
            "restartable",
            needs="continuing a run from a restart point",
            cannot="restart",
            instead="rerun it",
            parameter="restart",
        )
        if restart is not None:
            options["restart"] = restart
        if final_stem is not None:
            options["final_stem"] = final_stem
    return options
