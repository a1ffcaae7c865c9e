"""The LIGGGHTS decks: the vibrated bed and the two-body collision, and the files
beside them (STL meshes of the floor and lid, the data file with a wall type).

How the scene maps onto LIGGGHTS, what is emulated and what is refused:
``docs/liggghts.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vibroseg.engine.base import SETTLE_CHECK_STEPS
from vibroseg.engine.datafile import DataFile
from vibroseg.engine.decks import STAGE_MARK, jinja_environment, num, template_context
from vibroseg.errors import ConfigError
from vibroseg.scene.initial import Z_HALF, box_for
from vibroseg.scene.model import Scene
from vibroseg.scene.schedule import Schedule

#: The data file the deck reads: initial.data declaring a third (wall material) atom type.
LIGGGHTS_DATA_FILE = "liggghts.data"
#: Atom types a LIGGGHTS data file declares (3: the walls' material).
N_TYPES = 3
FLOOR_STL, LID_STL = "floor.stl", "lid.stl"
#: Dump files, converted into samples.npz and deleted; settle snapshots carry ``settle_``.
DUMP_FILES = {"atoms": "atoms.dump", "pairs": "pairs.dump", "walls": "walls.dump"}
#: Thermo lines (progress updates) per run, about.
THERMO_LINES = 200
MODEL_KEYWORDS = "absolute_damping off tangential_damping off limitForce {limit}"


def model_keywords(scene: Scene) -> str:
    """The contact model keywords of ``scene`` for LIGGGHTS."""
    return MODEL_KEYWORDS.format(limit="on" if scene.contact.limit_damping else "off")


# ----------------------------------------------------------------------- scene mapping
def check_representable(scene: Scene) -> None:
    """Refuse (ConfigError) what this LIGGGHTS mapping cannot represent exactly."""
    p, c, g, n = scene.particles, scene.contact, scene.geometry, scene.numerics
    if p.mass_model != "disc":
        raise ConfigError(
            "engine liggghts supports particles.mass_model = 'disc' only: in 2D "
            "LIGGGHTS' read_data gives disc masses rho pi r^2, not sphere masses"
        )
    if c.friction > 0:
        raise ConfigError(
            "engine liggghts supports contact.friction = 0 only: the tangential "
            "model of LAMMPS' linear_history is not mapped"
        )
    if g.side_walls:
        raise ConfigError(
            "engine liggghts supports periodic sides only (geometry.side_walls = "
            "false): side-wall meshes on the box faces are not mapped"
        )
    if n.resync_forces:
        raise ConfigError(
            "engine liggghts does not support numerics.resync_forces: it is a "
            "LAMMPS in-process re-evaluation (run 0) before each sample"
        )
    if n.stress_average_every:
        raise ConfigError(
            "engine liggghts does not support numerics.stress_average_every: the engine's "
            "slab-stress average is read from LAMMPS in process (fix ave/chunk through its "
            "Python module); LIGGGHTS runs as a separate process",
            parameter="numerics.stress_average_every",
        )


def pair_tables(scene: Scene) -> dict[str, str]:
    """Row-major 3x3 per-type-pair tables (1 small, 2 large, 3 wall) as deck text.

    gamman_ij = 2 zeta sqrt(kn_ij / m_eff,ij) [1/s], the damping per unit effective
    mass that gives every pair type the scene's restitution (wall: m_eff = m).
    """
    zeta = scene.contact.damping_ratio
    m = [scene.mass_small, scene.mass_large]
    kn = np.empty((3, 3))
    gamman = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            kn[i, j] = scene.kn_wall if 2 in (i, j) else scene.kn_particle
            if i == j == 2:
                continue
            if 2 in (i, j):
                meff = m[min(i, j)]
            else:
                meff = m[i] * m[j] / (m[i] + m[j])
            gamman[i, j] = 2 * zeta * math.sqrt(kn[i, j] / meff)
    return {
        "kn": " ".join(num(x) for x in kn.ravel()),
        "gamman": " ".join(num(x) for x in gamman.ravel()),
        "zero": " ".join(["0.0"] * 9),
    }


def stl_plane(y: float, xlo: float, xhi: float, *, up: bool, z: float = Z_HALF / 2) -> str:
    """ASCII STL of the rectangle [xlo, xhi] x [-z, z] at height y [m], two triangles,
    normal +y (``up``) or -y."""
    ny = 1 if up else -1
    corners = [(xlo, -z), (xhi, z), (xhi, -z)], [(xlo, -z), (xlo, z), (xhi, z)]
    out = ["solid plane"]
    for tri in corners:
        tri = tri if up else tri[::-1]
        out += [f"facet normal 0 {ny} 0", "outer loop"]
        out += [f"vertex {num(x)} {num(y)} {num(zz)}" for x, zz in tri]
        out += ["endloop", "endfacet"]
    out.append("endsolid plane")
    return "\n".join(out) + "\n"


def sample_step_formula(scene: Scene) -> float:
    """Steps per sample h, such that the deck's ``round(h (floor(step/h + 1/2) + 1))``
    reproduces :attr:`Schedule.sample_steps` (checked: ConfigError otherwise)."""
    n = scene.numerics
    h = scene.period / n.samples_per_cycle / n.timestep
    schedule = Schedule.for_scene(scene)
    steps, current = [0], 0
    while True:
        nxt = math.floor(h * (math.floor(current / h + 0.5) + 1) + 0.5)
        if nxt > schedule.production_steps:
            break
        steps.append(nxt)
        current = nxt
    if h <= 1 or not np.array_equal(np.asarray(steps), schedule.sample_steps):
        raise ConfigError(
            f"engine liggghts cannot dump at this scene's sample steps ({h:.4g} steps per "
            "sample); change numerics.samples_per_cycle or numerics.timestep"
        )
    return h


@dataclass(frozen=True, slots=True)
class LiggghtsDeck:
    """A rendered LIGGGHTS deck and the files it needs beside it."""

    text: str
    files: dict[str, str]  # name -> content (data file excluded: made from initial.data)


def render_liggghts(scene: Scene) -> LiggghtsDeck:
    """Render the LIGGGHTS deck of ``scene`` (refusing what it cannot represent)."""
    check_representable(scene)
    ctx = template_context(scene)
    schedule = Schedule.for_scene(scene)
    box = box_for(scene)
    floor = scene.floor_motion
    files = {FLOOR_STL: stl_plane(floor.rest, box.xlo, box.xhi, up=True)}
    meshes = [{"id": "floor", "file": FLOOR_STL}]
    if scene.geometry.lid:
        files[LID_STL] = stl_plane(scene.geometry.height, box.xlo, box.xhi, up=False)
        meshes.append({"id": "lid", "file": LID_STL})
    total = schedule.settle_steps + schedule.production_steps
    dt, f = scene.numerics.timestep, floor.frequency
    ctx.update(
        data_file=LIGGGHTS_DATA_FILE,
        tables=pair_tables(scene),
        model_keywords=model_keywords(scene),
        meshes=meshes,
        files=DUMP_FILES,
        thermo_every=max(100, total // THERMO_LINES),
        settle_check_steps=SETTLE_CHECK_STEPS,
        settle_steps=schedule.settle_steps,
        production_steps=schedule.production_steps,
        steps_per_sample=sample_step_formula(scene),
        period=floor.period,
        phase=math.pi - math.pi * f * dt,
        STAGE_MARK=STAGE_MARK,
    )
    text = jinja_environment().get_template("liggghts_deck.lmp.j2").render(ctx)
    return LiggghtsDeck(text, files)


def liggghts_data(initial: DataFile) -> DataFile:
    """``initial.data`` with three atom types declared (type 3: the walls' material)."""
    return initial.with_types(N_TYPES)


def render_collision(
    scene: Scene, *, wall: bool, steps: int, data_file: str, dump_file: str
) -> LiggghtsDeck:
    """The two-body deck: the bed's contact model, no gravity, a still floor at y = 0
    when ``wall``; velocities dumped at step 0 and ``steps``."""
    box = box_for(scene)
    files, meshes = {}, []
    if wall:
        files[FLOOR_STL] = stl_plane(0.0, box.xlo, box.xhi, up=True)
        meshes.append({"id": "floor", "file": FLOOR_STL})
    ctx = template_context(scene)
    ctx.update(
        wall=wall,
        data_file=data_file,
        dump_file=dump_file,
        steps=steps,
        meshes=meshes,
        tables=pair_tables(scene),
        model_keywords=model_keywords(scene),
    )
    return LiggghtsDeck(
        jinja_environment().get_template("liggghts_collision.lmp.j2").render(ctx), files
    )
