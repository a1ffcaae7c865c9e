"""The run directory: writing it so that a killed run never reads as complete,
and reading it back for the analysis (which never knows which engine wrote it).

Layout (docs/run-directory.md): ``deck.lmp``, ``initial.data``, ``meta.json``,
``trajectory.csv``, ``samples.npz``, ``engine.log``. Every file is written to a
temporary name and renamed into place; ``meta.json`` is written first with
status ``running`` and last with the final status, so ``status == "complete"``
is the commit marker of a run.

:mod:`~vibroseg.rundir.handle` holds the one handle, :class:`RunDir`;
:mod:`~vibroseg.rundir.samples` the sample recorder that writes samples.npz and
trajectory.csv; :mod:`~vibroseg.rundir.commit` the commit helpers (an empty directory,
the heartbeat, several files replaced as one step).
"""

from vibroseg.rundir.commit import (
    PENDING_FILE,
    PROGRESS_EVERY_S,
    PROGRESS_FILE,
    commit_files,
    prepare_run_dir,
    recover,
    write_progress,
)
from vibroseg.rundir.handle import RunDir
from vibroseg.rundir.samples import AVERAGE_KEY, SampleRecorder, format_trajectory
from vibroseg.storage import atomic_write_bytes, atomic_write_json, atomic_write_text

__all__ = [
    "AVERAGE_KEY",
    "PENDING_FILE",
    "PROGRESS_EVERY_S",
    "PROGRESS_FILE",
    "RunDir",
    "SampleRecorder",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "commit_files",
    "format_trajectory",
    "prepare_run_dir",
    "recover",
    "write_progress",
]
