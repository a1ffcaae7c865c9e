"""The LAMMPS decks: the vibrated bed and the two-body collision.

A bed deck is split into its stages (set-up, settle, switch the floor on,
production) so that the engine can drive the two runs in chunks; :attr:`Deck.text`
is the whole deck as a standalone ``lmp -in deck.lmp`` in the run directory would
run it, and chunked runs with ``pre no`` integrate identically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vibroseg.constants import INITIAL_DATA_FILE
from vibroseg.engine.decks import STAGE_MARK, jinja_environment, template_context
from vibroseg.scene.model import Scene
from vibroseg.scene.schedule import Schedule


@dataclass(frozen=True, slots=True)
class Deck:
    """A rendered deck in its stages."""

    setup: str
    settle_steps: int
    vibrate: str
    production_steps: int
    #: ``numerics.stress_average_every``: the engine's slab-stress average, defined after
    #: the floor starts (a resumed run defines it after its ``reset_timestep``: LAMMPS
    #: refuses to reset the step count with a time-averaging fix defined); "" when off
    average: str = ""

    @property
    def text(self) -> str:
        return (
            self.setup
            + f"{STAGE_MARK.format('settle')}\nrun {self.settle_steps}\n"
            + self.vibrate
            + self.average
            + f"{STAGE_MARK.format('production')}\nrun {self.production_steps}\n"
        )


def render_lammps(
    scene: Scene,
    *,
    data_file: str | Path = INITIAL_DATA_FILE,
    restart_file: str | Path | None = None,
) -> Deck:
    """Render the LAMMPS bed deck of ``scene``, reading ``data_file`` (the run
    directory's ``initial.data`` by its name, as the deck saved beside it reads it;
    the engine passes the absolute path). With ``restart_file`` the set-up reads
    that LAMMPS restart file instead of the data file (box, atoms, masses and
    velocities come from it); the rest of the deck is the same."""
    env = jinja_environment()
    ctx = template_context(scene)
    ctx["data_file"] = data_file
    ctx["restart_file"] = restart_file
    schedule = Schedule.for_scene(scene)
    setup = env.get_template("lammps_setup.lmp.j2").render(ctx)
    vibrate = env.get_template("lammps_vibrate.lmp.j2").render(ctx)
    average = ""
    if scene.numerics.stress_average_every > 0:
        ctx["avg"] = stress_average_layout(scene)
        average = env.get_template("lammps_average.lmp.j2").render(ctx)
    return Deck(setup, schedule.settle_steps, vibrate, schedule.production_steps, average)


#: The engine's slab average (``samples.npz`` ``stress_average``): column name -> the
#: LAMMPS value of fix ave/chunk, each summed over the discs centred in the slab and
#: averaged over the evaluations of one block. ``ke_*`` and ``virial_*`` are LAMMPS'
#: ``compute stress/atom`` (``ke``: -m v v; ``pair``: minus half of each contact's
#: f (x) b to each of its discs); ``wall_*`` the wall contacts' f (x) (x - contact point)
#: (``xx``, ``xy`` only with side walls or friction: else zero); ``damping_y`` the Cundall
#: force; ``*_frac`` weighted by the disc's height above its slab's lower edge, in slab
#: heights. ``count`` is the fix's own count column.
AVERAGE_VALUES = {
    "mass": "v_sa_m",
    "px": "v_sa_px",
    "py": "v_sa_py",
    "ke_xx": "c_kinetic[1]",
    "ke_yy": "c_kinetic[2]",
    "ke_xy": "c_kinetic[4]",
    "virial_xx": "c_virial[1]",
    "virial_yy": "c_virial[2]",
    "virial_xy": "c_virial[4]",
    "wall_yy": "v_sa_wyy",
    "wall_xx": "v_sa_wxx",
    "wall_xy": "v_sa_wxy",
    "damping_y": "v_sa_dy",
    "mass_frac": "v_sa_mfrac",
    "damping_frac": "v_sa_dfrac",
}


def stress_average_layout(scene: Scene) -> dict[str, Any]:
    """The slabs and blocks of the engine's slab average (``numerics.stress_average_every``).

    Slabs of height ``d_small`` from y0 = -A (the analysis' default grid) up to the box
    top; a block is ``repeat`` evaluations ``every`` steps apart, ``steps = every * repeat``
    the nearest multiple of ``every`` to one vibration period, so block ``b`` covers the
    steps (b steps, (b + 1) steps] of the vibrated run (within ``every / 2`` steps a
    period: it drifts from the floor's cycles by at most that much per cycle)."""
    every = scene.numerics.stress_average_every
    repeat = max(1, int(round(scene.period / (scene.numerics.timestep * every))))
    y0, h = -scene.vibration.amplitude, scene.particles.d_small
    n = int(math.ceil((scene.geometry.height - y0) / h - 1e-9))
    geo = scene.geometry
    walls = ["floor"] + ["lid"] * geo.lid + ["sides"] * geo.side_walls
    # frictionless walls parallel to x push along y only: their xx and xy terms vanish
    comps = ["yy", "xx", "xy"] if geo.side_walls or scene.contact.friction > 0 else ["yy"]
    cols = [c for c in AVERAGE_VALUES if not c.startswith("wall_") or c[5:] in comps]
    return {
        "every": every,
        "repeat": repeat,
        "steps": every * repeat,
        "y0": y0,
        "h": h,
        "n_slabs": n,
        "top": y0 + n * h,
        "walls": walls,
        "wall_components": comps,
        "columns": ("count", *cols),
        "fix_values": [AVERAGE_VALUES[c] for c in cols],
        "cundall": scene.damping.cundall,
    }


def render_collision(scene: Scene, *, data_file: str | Path, steps: int, wall: bool) -> str:
    """The two-body deck: the bed's normal contact model (no gravity, no Cundall
    damping, no friction), a still floor at y = 0 when ``wall``, run for ``steps``."""
    ctx = template_context(scene)
    ctx.update(data_file=data_file, steps=steps, wall=wall)
    return jinja_environment().get_template("lammps_collision.lmp.j2").render(ctx)
