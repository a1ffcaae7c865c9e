"""The one reader and writer of the files vibroseg exchanges with its engines.

- :class:`DataFile`: a LAMMPS data file (``atom_style sphere``), written from an
  initial state or a two-body collision and read back (LIGGGHTS' copy of
  ``initial.data`` with a third, wall-material atom type is a read, a change of
  ``n_types`` and a write). Numbers are written as the shortest repr that
  round-trips, so ``DataFile.read(p).write(q)`` reproduces ``p`` byte for byte.
- :class:`DumpFrame`, :func:`read_dump`, :func:`write_dump`: LAMMPS-style text
  dumps (``custom`` and ``local``), one frame per snapshot.
- :func:`log_tail`, :func:`last_command`: what an engine error quotes of a log.

In the spirit of lammpsio's ``DataFile`` / ``DumpFile``; nothing else in the
package parses the engines' files.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vibroseg.constants import KIND_LARGE
from vibroseg.scene.initial import InitialState

#: Section headers of a data file.
ATOMS_SECTION = "Atoms # sphere"
VELOCITIES_SECTION = "Velocities"
_AXES = ("x", "y", "z")


def _num(value: float) -> str:
    return repr(float(value))


@dataclass(frozen=True, slots=True)
class DataFile:
    """Atoms of a 2D ``atom_style sphere`` data file, in id order (id = index + 1).

    ``bounds`` is (xlo, xhi, ylo, yhi, zlo, zhi) [m]; ``type`` the atom types
    (1 small, 2 large; type 3, when declared, is LIGGGHTS' wall material);
    ``diameter`` [m], ``density`` [kg/m^3], ``x``, ``y`` [m] (z = 0); ``velocity``
    (n, 2) [m/s] or None for a file without a Velocities section.
    """

    title: str
    n_types: int
    bounds: tuple[float, float, float, float, float, float]
    type: np.ndarray
    diameter: np.ndarray
    density: np.ndarray
    x: np.ndarray
    y: np.ndarray
    velocity: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(self.type.size)

    def with_types(self, n_types: int) -> DataFile:
        """The same atoms with ``n_types`` atom types declared."""
        return dataclasses.replace(self, n_types=int(n_types))

    # ----------------------------------------------------------------- writing
    def text(self) -> str:
        b = self.bounds
        lines = [self.title, "", f"{self.n} atoms", f"{self.n_types} atom types", ""]
        lines += [f"{_num(b[2 * k])} {_num(b[2 * k + 1])} {a}lo {a}hi" for k, a in enumerate(_AXES)]
        lines += ["", ATOMS_SECTION, ""]
        lines += [
            f"{i + 1} {int(self.type[i])} {_num(self.diameter[i])} {_num(self.density[i])} "
            f"{_num(self.x[i])} {_num(self.y[i])} 0.0"
            for i in range(self.n)
        ]
        if self.velocity is not None:
            lines += ["", VELOCITIES_SECTION, ""]
            lines += [
                f"{i + 1} {_num(vx)} {_num(vy)} 0.0 0.0 0.0 0.0"
                for i, (vx, vy) in enumerate(self.velocity)
            ]
        return "\n".join(lines) + "\n"

    def write(self, path: str | Path) -> Path:
        path = Path(path)
        path.write_text(self.text())
        return path

    # ----------------------------------------------------------------- reading
    @classmethod
    def read(cls, path: str | Path) -> DataFile:
        """Read a data file written by :meth:`write` (or by hand in the same layout)."""
        lines = Path(path).read_text().splitlines()
        title = lines[0] if lines else ""
        n = n_types = 0
        bounds = [0.0] * 6
        sections: dict[str, list[list[str]]] = {}
        current: str | None = None
        for line in lines[1:]:
            words = line.split("#")[0].split()
            if line.strip() in (ATOMS_SECTION, VELOCITIES_SECTION) or (
                words and words[0] in ("Atoms", "Velocities") and len(words) == 1
            ):
                current = words[0]
                sections[current] = []
            elif not words:
                continue
            elif current is not None:
                sections[current].append(words)
            elif words[1:] == ["atoms"]:
                n = int(words[0])
            elif words[1:] == ["atom", "types"]:
                n_types = int(words[0])
            elif len(words) == 4 and words[2][1:] == "lo" and words[2][0] in _AXES:
                k = _AXES.index(words[2][0])
                bounds[2 * k], bounds[2 * k + 1] = float(words[0]), float(words[1])
        atoms = sorted(sections.get("Atoms", []), key=lambda w: int(w[0]))
        if len(atoms) != n:
            raise ValueError(f"{path}: {n} atoms declared, {len(atoms)} listed")
        col = np.array([[float(v) for v in w[2:6]] for w in atoms]).reshape(n, 4)
        velocity = None
        if "Velocities" in sections:
            vel = sorted(sections["Velocities"], key=lambda w: int(w[0]))
            velocity = np.array([[float(w[1]), float(w[2])] for w in vel]).reshape(-1, 2)
        return cls(
            title=title,
            n_types=n_types,
            bounds=(bounds[0], bounds[1], bounds[2], bounds[3], bounds[4], bounds[5]),
            type=np.array([int(w[1]) for w in atoms], dtype=np.int64),
            diameter=col[:, 0],
            density=col[:, 1],
            x=col[:, 2],
            y=col[:, 3],
            velocity=velocity,
        )


# ----------------------------------------------------------------------- dumps
@dataclass(frozen=True, slots=True)
class DumpFrame:
    """One snapshot of a text dump: its step, column names and rows."""

    step: int
    columns: tuple[str, ...]
    rows: np.ndarray

    def column(self, name: str) -> np.ndarray:
        return self.rows[:, self.columns.index(name)]


def read_dump(path: str | Path) -> list[DumpFrame]:
    """Every snapshot of a LAMMPS-style text dump (``custom`` or ``local``); a missing
    file has none."""
    path = Path(path)
    out = []
    text = path.read_text() if path.is_file() else ""
    for block in text.split("ITEM: TIMESTEP\n")[1:]:
        lines = block.split("\n")
        step, n = int(lines[0]), int(lines[2])
        header = tuple(lines[7].split()[2:])
        rows = np.array(" ".join(lines[8 : 8 + n]).split(), dtype=float)
        out.append(DumpFrame(step, header, rows.reshape(n, len(header))))
    return out


def write_dump(
    path: str | Path,
    frames: list[DumpFrame],
    *,
    bounds: tuple[float, ...] = (0.0, 1.0, 0.0, 1.0, -0.5, 0.5),
    item: str = "ATOMS",
) -> Path:
    """Write ``frames`` as a LAMMPS-style text dump that :func:`read_dump` reads back
    (``item`` "ATOMS" for a custom dump, "ENTRIES" for a local one)."""
    count = "NUMBER OF ATOMS" if item == "ATOMS" else "NUMBER OF ENTRIES"
    out = []
    for f in frames:
        out += ["ITEM: TIMESTEP", str(f.step), f"ITEM: {count}", str(f.rows.shape[0])]
        out.append("ITEM: BOX BOUNDS pp ff pp")
        out += [f"{_num(bounds[2 * k])} {_num(bounds[2 * k + 1])}" for k in range(3)]
        out.append(f"ITEM: {item} " + " ".join(f.columns))
        out += [" ".join(_num(v) for v in row) for row in f.rows]
    path = Path(path)
    path.write_text("\n".join(out) + "\n")
    return path


# ----------------------------------------------------------------------- logs
def log_tail(path: str | Path, lines: int) -> list[str] | None:
    """The last ``lines`` lines of a log, or None when there is no log."""
    path = Path(path)
    if not path.is_file():
        return None
    return path.read_text(errors="replace").splitlines()[-lines:]


def last_command(log: str | Path, deck: str | Path) -> str | None:
    """The last line of an echoing engine log that is a command of ``deck``."""
    log, deck = Path(log), Path(deck)
    if not (log.is_file() and deck.is_file()):
        return None
    commands = {
        ln.strip()
        for ln in deck.read_text().splitlines()
        if ln.strip() and not ln.lstrip().startswith("#")
    }
    for line in reversed(log.read_text(errors="replace").splitlines()):
        if line.strip() in commands:
            return line.strip()
    return None


# ----------------------------------------------------------------------- from the package
def from_initial_state(state: InitialState) -> DataFile:
    """The data file of an initial state: kind 0 (large) is type 2, kind 1 (small) type 1,
    so type 1 is always the small discs. The density column holds the material density;
    the deck sets the mass convention explicitly."""
    b = state.box
    return DataFile(
        title="vibroseg initial configuration (atom_style sphere)",
        n_types=2,
        bounds=(b.xlo, b.xhi, b.ylo, b.yhi, b.zlo, b.zhi),
        type=np.where(state.kind == KIND_LARGE, 2, 1),
        diameter=state.diameter,
        density=state.density,
        x=state.x,
        y=state.y,
    )


def write_data_file(state: InitialState, path: str | Path) -> Path:
    """Write ``state`` as a LAMMPS data file (``atom_style sphere``) at ``path``."""
    return from_initial_state(state).write(path)
