"""The run stage: one scene run end to end, and what a run costs before it starts.

- :mod:`vibroseg.run.execute`: :func:`~vibroseg.run.execute.run_scene`, scene → initial
  state → engine → run directory, with the run id and lineage.
- :mod:`vibroseg.run.extend`: a complete run continued in place.
- :mod:`vibroseg.run.estimate`: the time a run will take, from the measured engine speed.

``from vibroseg.run import run_scene`` is the public spelling.
"""

from vibroseg.run.execute import run_scene

__all__ = ["run_scene"]
