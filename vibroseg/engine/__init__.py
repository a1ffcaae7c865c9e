"""The engines: :mod:`.base` (interface, capabilities, result, registry), :mod:`.datafile`
(the files exchanged with an engine), :mod:`.lammps` and :mod:`.liggghts` with their
decks (:mod:`.lammps_deck`, :mod:`.liggghts_deck`, shared :mod:`.decks`),
:mod:`.restart` (LAMMPS' restart points) and :mod:`.stability` (the run-time detector).

The registry holds the engines in the order they are imported here (the order of the
``--engine`` choices). Code outside this package asks it (:func:`engine_names`, :func:`get_engine`,
:data:`DEFAULT_ENGINE`, an engine's ``capabilities``) and never spells an engine's name.
"""

from __future__ import annotations

from vibroseg.engine import lammps, liggghts
from vibroseg.engine.base import (
    Capabilities,
    Engine,
    EngineResult,
    Restartable,
    StopRule,
    StopsEarly,
    engine_names,
    get_engine,
    register,
    require,
    run_options,
)

#: The engine of every run that names none: LAMMPS, in this process.
DEFAULT_ENGINE: str = lammps.LammpsEngine.name

__all__ = [
    "DEFAULT_ENGINE",
    "Capabilities",
    "Engine",
    "EngineResult",
    "Restartable",
    "StopRule",
    "StopsEarly",
    "engine_names",
    "get_engine",
    "lammps",
    "liggghts",
    "register",
    "require",
    "run_options",
]
