"""What every engine's decks share: the Jinja environment, the number filter, the
stage markers and the values a template sees.

Templates (``vibroseg/engine/templates``, package data read with
:mod:`importlib.resources`) take the typed scene and a few derived numbers;
number formatting lives in the filters here, never in template logic.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import jinja2

from vibroseg import __version__
from vibroseg.constants import DUMP_FILE, GRAVITY, INITIAL_DATA_FILE
from vibroseg.scene.initial import box_for
from vibroseg.scene.model import Scene

#: Neighbour-list skin as a fraction of the small diameter.
SKIN_FRACTION = 0.2
#: Markers between the deck's stages (comments, so the text stays a valid deck).
STAGE_MARK = "# ---- vibroseg stage: {} ----"
#: The paper a bed deck reproduces, cited by title on its first line.
PAPER_TITLE = "A modified calculation of particle buoyant forces in vibro-fluidized beds"
#: The package holding the templates.
TEMPLATES = "vibroseg.engine.templates"


def num(value: float) -> str:
    """Format a float exactly (shortest repr that round-trips)."""
    return repr(float(value))


def path_arg(path: str | Path) -> str:
    """A file name as a deck argument, quoted when it holds white space."""
    text = str(path)
    return f'"{text}"' if any(c.isspace() for c in text) else text


def beside(path: str | Path, name: str) -> str:
    """The file ``name`` in the folder of ``path`` (a bare name stays bare: the deck saved
    in the run directory names its files relative to it)."""
    return str(Path(path).parent / name)


def _load_template(name: str) -> str:
    return resources.files(TEMPLATES).joinpath(name).read_text()


def jinja_environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FunctionLoader(_load_template),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["num"] = num
    env.filters["path"] = path_arg
    env.filters["beside"] = beside
    return env


def template_context(scene: Scene) -> dict[str, Any]:
    """The values every template sees: the scene and its derived numbers."""
    return {
        "version": __version__,
        "paper": PAPER_TITLE,
        "scene": scene,
        "scene_hash": scene.scene_hash(),
        "box": box_for(scene),
        "data_file": INITIAL_DATA_FILE,
        "dump_file": DUMP_FILE,
        "gravity": GRAVITY,
        "floor": scene.floor_motion,
        "skin": SKIN_FRACTION * scene.particles.d_small,
        "restitution": scene.restitution,
        "kn_particle": scene.kn_particle,
        "kn_wall": scene.kn_wall,
        "rotation": scene.numerics.integrate_rotation or scene.contact.friction > 0,
    }
