"""LIGGGHTS-PUBLIC 3.8 (Debian's ``liggghts``) as a second engine, for cross-checks.

LIGGGHTS runs as a separate process on a deck rendered from the same scene and
the same ``initial.data`` as LAMMPS; its snapshots (text dumps at the sample
steps of :class:`vibroseg.scene.schedule.Schedule`) are converted into the same
``samples.npz`` and then deleted. How the scene maps onto LIGGGHTS, what is
emulated and what is refused: ``docs/liggghts.md``.
"""

from __future__ import annotations

import collections
import contextlib
import re
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vibroseg import __version__
from vibroseg.constants import (
    DECK_FILE,
    ENGINE_LOG_FILE,
    INITIAL_DATA_FILE,
    KIND_LARGE,
    KIND_SMALL,
    WALL_FLOOR,
    WALL_LID,
)
from vibroseg.engine.base import LOG_TAIL_LINES, Capabilities, EngineResult, register
from vibroseg.engine.datafile import DataFile, DumpFrame, last_command, log_tail, read_dump
from vibroseg.engine.liggghts_deck import (
    DUMP_FILES,
    LIGGGHTS_DATA_FILE,
    N_TYPES,
    liggghts_data,
    render_collision,
    render_liggghts,
)
from vibroseg.engine.stability import check_sample, check_thermo
from vibroseg.errors import (
    EngineError,
    EngineNotFoundError,
    UnstableRunError,
    VibrosegError,
)
from vibroseg.progress import SimProgress
from vibroseg.rundir import SampleRecorder, atomic_write_text
from vibroseg.scene.model import Scene
from vibroseg.scene.schedule import Schedule

#: The executable Debian's package installs.
EXECUTABLE = "liggghts"
INSTALL_HINT = "install it with: apt-get install liggghts (Debian/Ubuntu: LIGGGHTS-PUBLIC 3.8)"
#: Files of the two-body collision, in its folder.
COLLISION_DATA_FILE, COLLISION_DUMP_FILE = "collision.data", "collision.dump"
#: Lines of screen output kept for an error when the log is missing.
SCREEN_TAIL_LINES = 200
_SETUP_MARK = "Setting up run"
_VERSION_RE = re.compile(r"LIGGGHTS \(Version ([^,)]+)")
_THERMO_RE = re.compile(r"^\s*(\d+)\s+(\d+)\s+(\S+)\s*$")


def find_liggghts(executable: str | None = None) -> str:
    """Path of the LIGGGHTS executable, or :class:`EngineNotFoundError` with the apt hint."""
    path = shutil.which(executable or EXECUTABLE)
    if path is None:
        raise EngineNotFoundError(
            f"the LIGGGHTS executable {executable or EXECUTABLE!r} is not on PATH; {INSTALL_HINT}"
        )
    return path


# ----------------------------------------------------------------------- process
class LiggghtsProcess:
    """Runs ``liggghts -in DECK`` in a folder; screen output parsed for progress and
    errors, never printed. Every failure becomes one EngineError with the deck, the
    last command of the deck that the log echoed, and the log tail."""

    def __init__(self, executable: str, folder: Path, deck: str = DECK_FILE) -> None:
        self.executable, self.folder, self.deck = executable, Path(folder), deck
        self.tail: collections.deque[str] = collections.deque(maxlen=SCREEN_TAIL_LINES)
        self.runs_started = 0
        self.error: str | None = None

    def run(self, on_step: Any = None) -> None:
        """Run to completion; ``on_step(run_index, step, atoms, ke)`` per thermo line.
        An exception from ``on_step`` (a live stability check) kills the process."""
        cmd = [self.executable, "-in", self.deck, "-log", ENGINE_LOG_FILE, "-echo", "log"]
        if shutil.which("stdbuf"):  # the Debian build can swallow its ERROR line otherwise
            cmd = ["stdbuf", "-o0", "-e0", *cmd]
        with subprocess.Popen(
            cmd,
            cwd=self.folder,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            text=True,
            errors="replace",
        ) as proc:
            assert proc.stdout is not None
            try:
                for line in proc.stdout:
                    self._parse(line.rstrip("\n"), on_step)
                rc = proc.wait()
            except BaseException:
                proc.kill()
                raise
        if rc != 0 or self.error:
            self._record_error()
            raise self.failure(self.error or f"liggghts exited with status {rc}")

    def _parse(self, line: str, on_step: Any) -> None:
        self.tail.append(line)
        if line.startswith(_SETUP_MARK):
            self.runs_started += 1
        elif line.startswith("ERROR") and self.error is None:
            self.error = line
        elif on_step is not None and self.runs_started and (m := _THERMO_RE.match(line)):
            on_step(self.runs_started - 1, int(m.group(1)), int(m.group(2)), _float(m.group(3)))

    def _record_error(self) -> None:
        log = self.folder / ENGINE_LOG_FILE
        if self.error and log.is_file() and self.error not in log.read_text(errors="replace"):
            with log.open("a") as fh:  # keep the ERROR line the log may have lost
                fh.write(self.error + "\n")

    def failure(self, message: str) -> EngineError:
        return EngineError(
            f"LIGGGHTS failed: {message}",
            deck=str(self.folder / self.deck),
            last_command=self.last_command(),
            log_tail=self.log_tail(),
        )

    def log_tail(self) -> str:
        lines = log_tail(self.folder / ENGINE_LOG_FILE, LOG_TAIL_LINES)
        return "\n".join(lines if lines is not None else list(self.tail)[-LOG_TAIL_LINES:])

    def last_command(self) -> str | None:
        """The last line of the log that is a command of the deck (the log echoes them)."""
        return last_command(self.folder / ENGINE_LOG_FILE, self.folder / self.deck)


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:  # "nan", "-nan", "inf" spelt otherwise
        return float("nan")


# ----------------------------------------------------------------------- dumps
@dataclass
class _Frames:
    """The snapshots of one stage, by step."""

    atoms: list[DumpFrame]
    pairs: dict[int, np.ndarray]
    walls: dict[int, np.ndarray]

    @classmethod
    def read(cls, folder: Path, prefix: str, *, delete: bool) -> _Frames:
        paths = {k: folder / f"{prefix}{v}" for k, v in DUMP_FILES.items()}
        frames = cls(
            read_dump(paths["atoms"]),
            {f.step: f.rows for f in read_dump(paths["pairs"])},
            {f.step: f.rows for f in read_dump(paths["walls"])},
        )
        if delete:
            for p in paths.values():
                p.unlink(missing_ok=True)
        return frames


def contacts(
    scene: Scene, x: np.ndarray, radius: np.ndarray, pairs: np.ndarray, walls: np.ndarray
) -> dict[str, np.ndarray]:
    """Recorder contact rows from one snapshot's pair and wall dumps.

    Pairs (columns x1 y1 z1 x2 y2 z2 id1 id2 periodic fx fy fz, force on 1 from 2):
    touching pairs only (as LAMMPS' ``cutoff radius``), each once, branch vector
    x_i - x_j minimum image. Walls (contact point xyz, particle xyz, mesh, triangle,
    particle id, force on the particle): floor or lid by the contact point's height,
    a particle's rows against one wall summed, branch vector x_i - contact point.
    """
    width = scene.geometry.width
    i = pairs[:, 6].astype(np.int64) - 1
    j = pairs[:, 7].astype(np.int64) - 1
    keep = i != j
    a, b = np.minimum(i, j)[keep], np.maximum(i, j)[keep]
    _, first = np.unique(a * x.shape[0] + b, return_index=True)
    sel = np.flatnonzero(keep)[first]
    i, j, f = i[sel], j[sel], pairs[sel, 9:11]
    br = x[i] - x[j]
    br[:, 0] -= width * np.rint(br[:, 0] / width)
    touching = np.hypot(br[:, 0], br[:, 1]) < radius[i] + radius[j]
    i, j, f, br = i[touching], j[touching], f[touching], br[touching]

    who = walls[:, 8].astype(np.int64) - 1
    code = np.where(walls[:, 1] < scene.geometry.height / 2, WALL_FLOOR, WALL_LID)
    uniq, inv = np.unique(who * 2 + (code == WALL_LID), return_inverse=True)
    wf = np.zeros((uniq.size, 2))
    np.add.at(wf, inv, walls[:, 9:11])
    cp = np.zeros((uniq.size, 2))
    cp[inv] = walls[:, 0:2]
    ww = uniq // 2
    wc = np.where(uniq % 2 == 1, WALL_LID, WALL_FLOOR)
    wb = x[ww] - cp
    wb[:, 0] -= width * np.rint(wb[:, 0] / width)
    return {
        "c_i": np.concatenate([i, ww]),
        "c_j": np.concatenate([j, wc]),
        "c_f": np.concatenate([f, wf]),
        "c_b": np.concatenate([br, wb]),
    }


# ----------------------------------------------------------------------- engine
@register
class LiggghtsEngine:
    """The cross-check engine: LIGGGHTS in a subprocess, which runs the whole deck
    (settling and production) at once: no restart points, no early end, and the
    samples are checked once it has written them (its thermo output is watched live)."""

    name = "liggghts"
    title = "LIGGGHTS"
    capabilities = Capabilities(
        in_process=False,
        restartable=False,
        stops_early=False,
        live_checks=False,
        limitation="runs its whole deck in one process",
    )

    def __init__(self, executable: str | None = None) -> None:
        self._executable = executable
        self._info: dict[str, Any] | None = None

    @property
    def executable(self) -> str:
        return find_liggghts(self._executable)

    def info(self) -> dict[str, Any]:
        if self._info is None:
            exe = self.executable
            # "-log none": LIGGGHTS opens log.liggghts in the working directory even for -h
            out = subprocess.run(
                [exe, "-log", "none", "-h"],
                capture_output=True,
                text=True,
                errors="replace",
                stdin=subprocess.DEVNULL,
                timeout=60,
            ).stdout
            m = _VERSION_RE.search(out)
            self._info = {
                "name": self.name,
                "version": m.group(1) if m else None,
                "executable": exe,
                "banner": out.splitlines()[0] if out else None,
                "emulated": ["Cundall local damping (atom-style variable + fix addforce)"],
                "vibroseg": __version__,
            }
        return self._info

    def render(self, scene: Scene) -> str:
        return render_liggghts(scene).text

    def run(
        self,
        scene: Scene,
        run_dir: Path,
        result: EngineResult,
        *,
        progress: bool,
    ) -> None:
        """Integrate ``scene`` (:meth:`Engine.run`) in one LIGGGHTS process, then turn
        its snapshots into the samples."""
        run_dir = Path(run_dir)
        deck = render_liggghts(scene)
        exe = self.executable
        atomic_write_text(run_dir / DECK_FILE, deck.text)
        for name, content in deck.files.items():
            atomic_write_text(run_dir / name, content)
        initial = DataFile.read(run_dir / INITIAL_DATA_FILE)
        atomic_write_text(run_dir / LIGGGHTS_DATA_FILE, liggghts_data(initial).text())
        schedule = Schedule.for_scene(scene)
        dt = scene.numerics.timestep
        proc = LiggghtsProcess(exe, run_dir)
        start = time.perf_counter()
        with SimProgress(
            (schedule.settle_steps + schedule.production_steps) * dt, enabled=progress
        ) as bar:
            done = [0]

            n_expected = initial.n
            # in 2D LIGGGHTS gives disc masses, rho pi r^2 (docs/liggghts.md)
            total_mass = float((initial.density * np.pi * (initial.diameter / 2) ** 2).sum())

            def on_step(stage: int, step: int, atoms: int, ke: float) -> None:
                total = step + (schedule.settle_steps if stage else 0)
                result.n_steps = total
                result.wall_time_s = time.perf_counter() - start
                bar.update((total - done[0]) * dt, result.steps_per_s)
                done[0] = total
                # the same instability checks, live: a failure kills the process now
                t = (step if stage else step - schedule.settle_steps) * dt
                check_thermo(
                    scene, t=t, n_expected=n_expected, n_atoms=atoms, ke=ke, total_mass=total_mass
                )

            failure: EngineError | None = None
            live: UnstableRunError | None = None
            try:
                proc.run(on_step)
            except EngineError as exc:
                if not proc.runs_started:
                    raise
                failure = exc
            except UnstableRunError as exc:
                live = exc
            result.wall_time_s = time.perf_counter() - start
        if live is not None:
            with contextlib.suppress(VibrosegError):  # the partial trajectory, for diagnosis
                _Converter(scene, schedule, run_dir, result).convert(complete=False)
            raise live
        _Converter(scene, schedule, run_dir, result).convert(complete=failure is None)
        if failure is not None:
            # an error in the middle of time integration is the run blowing up
            raise UnstableRunError("engine_error", str(failure).splitlines()[0]) from failure
        result.n_steps = schedule.settle_steps + schedule.production_steps

    def collide(
        self, scene: Scene, data: DataFile, *, steps: int, wall: bool, folder: Path
    ) -> np.ndarray:
        """The two-body collision in a LIGGGHTS process in ``folder`` (see
        :meth:`Engine.collide`); its files are kept there."""
        folder = Path(folder)
        deck = render_collision(
            scene,
            wall=wall,
            steps=steps,
            data_file=COLLISION_DATA_FILE,
            dump_file=COLLISION_DUMP_FILE,
        )
        data.with_types(N_TYPES).write(folder / COLLISION_DATA_FILE)
        (folder / DECK_FILE).write_text(deck.text)
        for name, text in deck.files.items():
            (folder / name).write_text(text)
        LiggghtsProcess(self.executable, folder).run()
        last = read_dump(folder / COLLISION_DUMP_FILE)[-1]
        return np.column_stack([last.column("vx"), last.column("vy")])


class _Converter:
    """Dumps → stability checks → SampleRecorder; dumps deleted after reading."""

    def __init__(
        self, scene: Scene, schedule: Schedule, run_dir: Path, result: EngineResult
    ) -> None:
        self.scene, self.schedule, self.dir, self.result = scene, schedule, run_dir, result
        self.n_expected = 0

    def convert(self, *, complete: bool) -> None:
        settle = _Frames.read(self.dir, "settle_", delete=True)
        production = _Frames.read(self.dir, "", delete=True)
        frames = settle.atoms or production.atoms
        first = frames[0].rows if frames else np.zeros((0, 8))
        self.n_expected = DataFile.read(self.dir / LIGGGHTS_DATA_FILE).n
        self._init_recorder(first)
        dt, motion = self.scene.numerics.timestep, self.scene.floor_motion
        for f in settle.atoms:
            t = (f.step - self.schedule.settle_steps) * dt
            self._state(f.rows, settle, f.step, t=t, floor_y=motion.rest)
        steps = []
        for f in production.atoms:
            step, rows = f.step, f.rows
            t = step * dt
            floor = float(motion.y(t))
            state = self._state(rows, production, step, t=t, floor_y=floor)
            self.result.recorder.add(t=t, step=step, floor_y=floor, **state)
            steps.append(step)
        if complete and not np.array_equal(np.asarray(steps), self.schedule.sample_steps):
            raise EngineError(
                f"LIGGGHTS wrote {len(steps)} samples, expected "
                f"{self.schedule.sample_steps.size} at the schedule's steps",
                deck=str(self.dir / DECK_FILE),
            )

    def _init_recorder(self, rows: np.ndarray) -> None:
        if rows.shape[0] == 0:
            raise EngineError("LIGGGHTS wrote no snapshot", deck=str(self.dir / DECK_FILE))
        kind = np.where(rows[:, 1] == 2, KIND_LARGE, KIND_SMALL).astype(np.int8)
        self.result.recorder = SampleRecorder(
            radius=rows[:, 6].copy(),
            mass=rows[:, 7].copy(),
            kind=kind,
            periodic_width=self.scene.periodic_width,
        )

    def _state(
        self, rows: np.ndarray, frames: _Frames, step: int, *, t: float, floor_y: float
    ) -> dict[str, np.ndarray]:
        n = self.n_expected
        if rows.shape[0] != n:
            raise UnstableRunError(
                "lost_particles", f"{n - rows.shape[0]} of {n} particles left the box", time=t
            )
        ids = rows[:, 0].astype(np.int64) - 1
        x = np.empty((n, 2))
        v = np.empty((n, 2))
        x[ids], v[ids] = rows[:, 2:4], rows[:, 4:6]
        radius = self.result.recorder.radius
        state = {
            "x": x,
            "v": v,
            **contacts(
                self.scene,
                x,
                radius,
                frames.pairs.get(step, np.zeros((0, 12))),
                frames.walls.get(step, np.zeros((0, 12))),
            ),
        }
        deepest = check_sample(
            self.scene,
            t=t,
            n_expected=n,
            radius=radius,
            mass=self.result.recorder.mass,
            floor_y=floor_y,
            **state,
        )
        self.result.max_overlap = max(self.result.max_overlap, deepest)
        return state
