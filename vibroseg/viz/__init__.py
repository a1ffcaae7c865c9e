"""The viz stage: a run directory made into things a person watches and opens in the
tools they already use (docs/visualisation.md).

- :mod:`vibroseg.viz.export`: extended XYZ and LAMMPS dump trajectories (OVITO, ASE).
- :mod:`vibroseg.viz.animate`: the bed as a video, and snapshots side by side.
- :mod:`vibroseg.viz.fields`: time-averaged maps of solid fraction, granular
  temperature and pressure over (x, y).

Each reads the run only through :class:`vibroseg.rundir.RunDir`, refuses a run that is
not complete, draws with :mod:`vibroseg.viz.bed` and writes every file atomically.
"""
