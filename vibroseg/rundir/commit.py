"""Writing a run directory so that a killed run never reads as complete: an empty
directory to start in (:func:`prepare_run_dir`), the heartbeat of a running run
(:func:`write_progress`), and several files replaced as one step
(:func:`commit_files`, finished by :func:`recover` when it was cut off)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from vibroseg.constants import META_FILE
from vibroseg.errors import ConfigError
from vibroseg.storage import atomic_write_json


def prepare_run_dir(path: str | Path, *, overwrite: bool = False) -> Path:
    """Create an empty run directory; refuse a non-empty one unless ``overwrite``."""
    path = Path(path)
    if path.exists():
        if not path.is_dir():
            raise ConfigError(f"out={path} exists and is not a directory", parameter="out")
        if any(path.iterdir()):
            if not overwrite:
                raise ConfigError(
                    f"out={path} is not empty; choose a new directory or pass overwrite=True",
                    parameter="out",
                )
            for child in path.iterdir():
                if child.is_file() or child.is_symlink():
                    child.unlink()
    path.mkdir(parents=True, exist_ok=True)
    # absolute: the engine changes into the run directory to resolve the deck's files
    return path.resolve()


#: A running run's heartbeat: step, total steps, steps/s, written by the engine.
PROGRESS_FILE = "progress.json"
#: Least wall time [s] between two heartbeats.
PROGRESS_EVERY_S = 2.0


def write_progress(path: str | Path, *, step: int, total: int, steps_per_s: float) -> None:
    """Write the heartbeat of the run in ``path`` (read by ``vibroseg status``)."""
    atomic_write_json(
        Path(path) / PROGRESS_FILE,
        {"step": int(step), "total_steps": int(total), "steps_per_s": steps_per_s},
    )


#: The new meta.json of a run whose files are being replaced (``vibroseg extend``),
#: with the renames still to do: its presence is the commit point (see commit_files).
PENDING_FILE = "meta.pending.json"


def commit_files(
    path: str | Path, meta: dict[str, Any], renames: dict[str, str], remove: tuple[str, ...] = ()
) -> None:
    """Replace several files of the run directory ``path`` as one step: write
    :data:`PENDING_FILE` (the new ``meta`` and the ``renames`` temporary -> final
    name, the files to ``remove``), then do them, then rename it to meta.json.
    Killed before the pending file is written, the run is as it was; after, the
    next :class:`RunDir` or :meth:`RunDir.read_meta` of it finishes the job."""
    path = Path(path)
    atomic_write_json(
        path / PENDING_FILE, {"meta": meta, "renames": renames, "remove": list(remove)}
    )
    recover(path)


def recover(path: str | Path) -> None:
    """Finish a :func:`commit_files` that was cut off (nothing to do without one)."""
    path = Path(path)
    pending = read_json(path / PENDING_FILE)
    if pending is None:
        return
    for tmp, final in pending["renames"].items():
        if (path / tmp).exists():
            os.replace(path / tmp, path / final)
    for name in pending["remove"]:
        (path / name).unlink(missing_ok=True)
    atomic_write_json(path / META_FILE, pending["meta"])
    (path / PENDING_FILE).unlink(missing_ok=True)


def read_json(path: Path) -> dict[str, Any] | None:
    """The JSON object in ``path``, or None when it is missing or not valid JSON."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None
