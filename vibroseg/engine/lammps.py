"""LAMMPS, in-process through its Python module: the only module that imports ``lammps``.

The PyPI wheel's ``liblammps.so`` links ``libmpi.so.12`` from the ``mpich``
wheel, which Python's loader does not find by itself; :func:`load_lammps`
preloads it from the environment's own ``lib`` folder before importing
``lammps``, so no environment variable is ever needed.
"""

from __future__ import annotations

import contextlib
import ctypes
import glob
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from vibroseg.constants import (
    DECK_FILE,
    ENGINE_LOG_FILE,
    INITIAL_DATA_FILE,
)
from vibroseg.engine.base import (
    LOG_TAIL_LINES,
    Capabilities,
    EngineResult,
    StopRule,
    register,
)
from vibroseg.engine.datafile import DataFile, log_tail
from vibroseg.engine.lammps_deck import render_collision, render_lammps
from vibroseg.engine.lammps_driver import Driver
from vibroseg.engine.restart import (
    FINAL_STEM,
    RestartPoint,
)
from vibroseg.errors import EngineError, EngineNotFoundError
from vibroseg.rundir import atomic_write_text
from vibroseg.scene.model import Scene
from vibroseg.scene.schedule import Schedule

#: Styles the decks need, by LAMMPS style category, checked by ``vibroseg doctor``.
REQUIRED_STYLES = {
    "pair": ["granular"],
    "fix": ["wall/gran", "damping/cundall", "enforce2d", "nve", "nve/sphere", "gravity"],
    "compute": ["pair/local", "property/local", "stress/atom", "reduce"],
}
REQUIRED_PACKAGES = ["GRANULAR", "EXTRA-FIX"]
#: Files of the two-body collision, in its folder.
COLLISION_DATA_FILE, COLLISION_DECK_FILE, COLLISION_LOG_FILE = (
    "collision.data",
    "collision.lmp",
    "lammps.log",
)


def _mpi_candidates() -> list[str]:
    roots = {sys.prefix, sys.base_prefix, os.path.dirname(os.path.dirname(sys.executable))}
    found = []
    for root in roots:
        found += glob.glob(os.path.join(root, "lib", "libmpi.so.12"))
        found += glob.glob(
            os.path.join(root, "lib", "python*", "site-packages", "mpich*", "lib", "libmpi.so.12")
        )
    return found


_LAMMPS_CLASS: Any = None


def load_lammps() -> Any:
    """Import and return the ``lammps.lammps`` class, preloading MPI first.

    Raises
    ------
    EngineNotFoundError
        When the ``lammps`` module or its MPI library cannot be loaded; the
        message lists the places searched and the install command.
    """
    global _LAMMPS_CLASS
    if _LAMMPS_CLASS is not None:
        return _LAMMPS_CLASS
    # one OpenMP thread per process unless the user says otherwise (sweeps run one process per core)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    candidates = _mpi_candidates()
    for path in candidates:
        try:
            ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
            break
        except OSError:
            continue
    try:
        from lammps import lammps
    except ImportError as exc:
        raise EngineNotFoundError(
            f"the LAMMPS Python module is not installed ({exc}); install it with "
            "pip install 'lammps[mpi]'"
        ) from None
    try:
        probe = lammps(cmdargs=["-screen", "none", "-log", "none", "-nocite"])
        probe.close()
    except OSError as exc:
        where = ", ".join(candidates) or f"{sys.prefix}/lib (nothing found)"
        raise EngineNotFoundError(
            f"LAMMPS could not load its MPI library ({exc}); looked for libmpi.so.12 in: {where}. "
            "Install the mpich wheel (pip install 'lammps[mpi]') or put your MPI's lib folder "
            "on LD_LIBRARY_PATH"
        ) from None
    _LAMMPS_CLASS = lammps
    return lammps


class LammpsSession:
    """A context-managed LAMMPS instance; every failure becomes one EngineError
    carrying the deck, the last command and the log tail."""

    def __init__(self, *, log: str | Path | None = None, deck: str | Path | None = None) -> None:
        self.log = Path(log) if log else None
        self.deck = str(deck) if deck else None
        self.last_command: str | None = None
        self.lmp: Any = None

    def __enter__(self) -> LammpsSession:
        lammps = load_lammps()
        args = ["-screen", "none", "-nocite", "-log", str(self.log) if self.log else "none"]
        self.lmp = lammps(cmdargs=args)
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self.lmp is not None:
            self.lmp.close()
            self.lmp = None

    def command(self, cmd: str) -> None:
        self.last_command = cmd
        try:
            self.lmp.command(cmd)
        except Exception as exc:
            raise EngineError(
                f"LAMMPS failed: {exc}",
                deck=self.deck,
                last_command=cmd,
                log_tail=self.log_tail(),
            ) from None

    def commands(self, text: str) -> None:
        for line in text.splitlines():
            if line.strip() and not line.lstrip().startswith("#"):
                self.command(line)

    def log_tail(self) -> str | None:
        lines = log_tail(self.log, LOG_TAIL_LINES) if self.log is not None else None
        return None if lines is None else "\n".join(lines)

    # --------------------------------------------------------------- numpy access
    def natoms(self) -> int:
        return int(self.lmp.get_natoms())

    def atoms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Owned atoms' (index = id - 1, x[:, :2], v[:, :2])."""
        nlocal = int(self.lmp.extract_global("nlocal"))
        npy = self.lmp.numpy
        ids = np.array(npy.extract_atom("id")[:nlocal], dtype=np.int64) - 1
        x = np.array(npy.extract_atom("x")[:nlocal, :2])
        v = np.array(npy.extract_atom("v")[:nlocal, :2])
        return ids, x, v

    def forces(self) -> np.ndarray:
        """Per-atom forces and torques (n, 6: fx fy fz tx ty tz) in id order."""
        nlocal = self._nlocal()
        ids = np.array(self.lmp.numpy.extract_atom("id")[:nlocal], dtype=np.int64) - 1
        out = np.zeros((self.natoms(), 6))
        out[ids, :3] = self.lmp.numpy.extract_atom("f")[:nlocal, :3]
        out[ids, 3:] = self.lmp.numpy.extract_atom("torque")[:nlocal, :3]
        return out

    def set_forces(self, forces: np.ndarray) -> None:
        """Overwrite the per-atom forces (and torques, when ``forces`` has 6 columns)
        with ``forces`` (id order): what a continued run starts its first step from."""
        nlocal = self._nlocal()
        ids = np.array(self.lmp.numpy.extract_atom("id")[:nlocal], dtype=np.int64) - 1
        self.lmp.numpy.extract_atom("f")[:nlocal, :3] = forces[ids, :3]
        if forces.shape[1] >= 6:
            self.lmp.numpy.extract_atom("torque")[:nlocal, :3] = forces[ids, 3:6]

    def write_restart(self, path: Path) -> None:
        """LAMMPS' ``write_restart`` into ``path`` through a temporary name."""
        tmp = path.with_name(f".{path.name}.tmp")
        self.command(f'write_restart "{tmp}"')
        os.replace(tmp, path)

    def _nlocal(self) -> int:
        return int(self.lmp.extract_global("nlocal"))

    def per_atom(self, name: str) -> np.ndarray:
        nlocal = int(self.lmp.extract_global("nlocal"))
        return np.array(self.lmp.numpy.extract_atom(name)[:nlocal])

    def local_array(self, compute: str, columns: int) -> np.ndarray:
        from lammps import LMP_STYLE_LOCAL, LMP_TYPE_ARRAY

        arr = self.lmp.numpy.extract_compute(compute, LMP_STYLE_LOCAL, LMP_TYPE_ARRAY)
        if arr is None:
            return np.zeros((0, columns))
        return np.array(arr).reshape(-1, columns)

    def fix_atom_array(self, fix: str) -> np.ndarray:
        from lammps import LMP_STYLE_ATOM, LMP_TYPE_ARRAY

        nlocal = int(self.lmp.extract_global("nlocal"))
        return np.array(self.lmp.numpy.extract_fix(fix, LMP_STYLE_ATOM, LMP_TYPE_ARRAY)[:nlocal])

    def fix_global_array(self, fix: str, rows: int, cols: int) -> np.ndarray:
        """A fix's global array (rows, cols); LAMMPS hands it out one element at a time."""
        from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_ARRAY

        get = self.lmp.extract_fix
        return np.array(
            [
                [get(fix, LMP_STYLE_GLOBAL, LMP_TYPE_ARRAY, i, j) for j in range(cols)]
                for i in range(rows)
            ]
        )

    def global_vector(self, compute: str, n: int) -> np.ndarray:
        from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR

        # one extract call: each call may invoke the compute again
        ptr = self.lmp.extract_compute(compute, LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)
        return np.array([ptr[i] for i in range(n)])


@register
class LammpsEngine:
    """The main engine: LAMMPS in this process, driven sample by sample from Python
    (:class:`vibroseg.engine.lammps_driver.Driver`), so it can do everything
    :class:`~vibroseg.engine.base.Capabilities` names."""

    name = "lammps"
    title = "LAMMPS"
    capabilities = Capabilities(
        in_process=True, restartable=True, stops_early=True, live_checks=True
    )

    def info(self) -> dict[str, Any]:
        lammps = load_lammps()
        with contextlib.closing(
            lammps(cmdargs=["-screen", "none", "-log", "none", "-nocite"])
        ) as lmp:
            styles = {
                cat: {s: bool(lmp.has_style(cat, s)) for s in names}
                for cat, names in REQUIRED_STYLES.items()
            }
            return {
                "name": self.name,
                "version": int(lmp.version()),
                "packages": list(lmp.installed_packages),
                "required_packages": REQUIRED_PACKAGES,
                "styles": styles,
                "module": getattr(sys.modules.get("lammps"), "__file__", None),
            }

    def render(self, scene: Scene) -> str:
        return render_lammps(scene).text

    def run(
        self,
        scene: Scene,
        run_dir: Path,
        result: EngineResult,
        *,
        progress: bool,
        stop_rule: StopRule[Any] | None = None,
        checkpoint_every: float = 0.0,
        restart: RestartPoint | None = None,
        final_stem: str = FINAL_STEM,
    ) -> None:
        """Integrate ``scene`` (:meth:`Engine.run`, :meth:`StopsEarly.run`,
        :meth:`Restartable.run`). ``stop_rule`` is checked at its check times and
        may end the production run early; ``checkpoint_every`` [s] writes a restart
        point every so many simulated seconds (0: none); ``restart`` continues from a
        restart point instead of the initial state (``result.recorder`` then already
        holds the samples up to it); the restart point at the end is written with the
        stem ``final_stem``."""
        run_dir = Path(run_dir).resolve()
        deck_path = run_dir / DECK_FILE
        log = run_dir / ENGINE_LOG_FILE
        if restart is None:
            # the saved deck reads initial.data beside it; the one run here reads it by
            # its absolute path, so the process's working directory never matters
            atomic_write_text(deck_path, render_lammps(scene).text)
            deck = render_lammps(scene, data_file=run_dir / INITIAL_DATA_FILE)
        else:
            deck = render_lammps(scene, restart_file=restart.restart_path)
            deck_path = run_dir / f"deck.from-{restart.step}.lmp"
            log = run_dir / f"engine.from-{restart.step}.log"
            atomic_write_text(deck_path, deck.setup + deck.vibrate)
        schedule = Schedule.for_scene(scene)
        with LammpsSession(log=log, deck=deck_path) as session:
            driver = Driver(scene, deck, schedule, session, result, progress)
            driver.folder, driver.checkpoint_every = run_dir, checkpoint_every
            driver.restart, driver.final_stem = restart, final_stem
            driver.stop_rule = stop_rule
            driver.run()

    def collide(
        self, scene: Scene, data: DataFile, *, steps: int, wall: bool, folder: Path
    ) -> np.ndarray:
        """The two-body collision in this process (see :meth:`Engine.collide`); the data
        file, the deck and the LAMMPS log are kept in ``folder``."""
        folder = Path(folder).resolve()
        data_path = data.write(folder / COLLISION_DATA_FILE)
        text = render_collision(scene, data_file=data_path, steps=steps, wall=wall)
        deck_path = folder / COLLISION_DECK_FILE
        deck_path.write_text(text)
        with LammpsSession(log=folder / COLLISION_LOG_FILE, deck=deck_path) as s:
            s.commands(text)
            ids, _, v = s.atoms()
        return v[np.argsort(ids)]  # fewer rows than atoms when a body left the box
