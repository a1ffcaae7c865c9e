"""The scene stage: what a run simulates, before any engine sees it.

- :mod:`vibroseg.scene.model`: the typed, validated :class:`~vibroseg.scene.model.Scene`
  (six sections), its presets and derived contact parameters.
- :mod:`vibroseg.scene.io`: reading a scene from TOML tables and ``section.key=value``
  assignments.
- :mod:`vibroseg.scene.schedule`: the floor motion y(t) and the step schedule.
- :mod:`vibroseg.scene.initial`: the initial placement of the intruder and the small discs.

``from vibroseg.scene import Scene`` is the public spelling; code inside the package
imports the module that defines a name.
"""

from vibroseg.scene.io import PRESETS
from vibroseg.scene.model import Scene
from vibroseg.scene.schedule import Schedule

__all__ = ["PRESETS", "Scene", "Schedule"]
