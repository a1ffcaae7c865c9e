"""Test-only faults: analysis hooks that kill the worker process holding a run (SIGKILL,
as the OOM killer or a lost node would), passed to ``sweep(analyze=...)``, and
:func:`kill_after_checkpoint`, which kills a run's own process once it has committed a
checkpoint. Never used by the package. A local module (tests/ is on the spawned workers'
sys.path)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from vibroseg.campaign.executor import default_analyze

#: The run (directory name prefix) whose worker is killed.
VICTIM = "k4-"


def kill_k4_always(run_dir: Path, options: dict[str, Any]) -> None:
    if Path(run_dir).name.startswith(VICTIM):
        os.kill(os.getpid(), signal.SIGKILL)
    default_analyze(run_dir, options)


def kill_k4_once(run_dir: Path, options: dict[str, Any]) -> None:
    """Kill the first attempt only: the marker file (``options["kill_marker"]``) says it
    happened."""
    opts = dict(options)
    marker = Path(opts.pop("kill_marker"))
    if Path(run_dir).name.startswith(VICTIM) and not marker.exists():
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    default_analyze(run_dir, opts)


def kill_k4_counting(run_dir: Path, options: dict[str, Any]) -> None:
    """Kill every attempt at k = 4, leaving one file per attempt in ``options["kill_dir"]``."""
    opts = dict(options)
    folder = Path(opts.pop("kill_dir"))
    if Path(run_dir).name.startswith(VICTIM):
        (folder / f"attempt-{os.getpid()}-{len(list(folder.iterdir()))}").touch()
        os.kill(os.getpid(), signal.SIGKILL)
    default_analyze(run_dir, opts)


def kill_after_checkpoint(
    out: Path, overrides: dict[str, Any], *, checkpoint_every: float, step: int
) -> None:
    """Run the tiny preset with ``overrides`` into ``out`` in a child process and SIGKILL
    it as soon as its checkpoint.json has reached ``step`` (or after 120 s, or when it
    ended by itself): what a crash mid-run leaves behind."""
    code = (
        "from vibroseg.run.execute import run_scene; from vibroseg.scene.model import Scene; "
        f"run_scene(Scene.preset('tiny').with_overrides({overrides!r}), "
        f"{str(out)!r}, progress=False, checkpoint_every={checkpoint_every!r})"
    )
    proc = subprocess.Popen([sys.executable, "-c", code])
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        try:
            if json.loads((out / "checkpoint.json").read_text())["step"] >= step:
                break
        except (OSError, ValueError, KeyError):
            pass
        time.sleep(0.002)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
