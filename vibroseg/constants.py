"""Every name, unit and fixed number used in more than one place, defined once."""

from __future__ import annotations

#: Standard gravity [m/s^2]; the decks and the analysis use the same value.
GRAVITY = 9.81

# Files of a run directory (see docs/run-directory.md).
DECK_FILE = "deck.lmp"
INITIAL_DATA_FILE = "initial.data"
META_FILE = "meta.json"
TRAJECTORY_FILE = "trajectory.csv"
SAMPLES_FILE = "samples.npz"
ENGINE_LOG_FILE = "engine.log"
PROFILE_FILE = "profile.csv"
FORCES_FILE = "forces.json"
PROFILE_FIGURE = "profile.png"
#: The committed checkpoint of a run that writes them (vibroseg.engine.restart).
CHECKPOINT_FILE = "checkpoint.json"
#: The engine's own trajectory when ``numerics.dump_every`` > 0 (LAMMPS ``dump custom``).
DUMP_FILE = "dump.lammpstrj"

#: Version of the run-directory layout; bumped when a reader would misread an old one.
RUN_SCHEMA = 1

# The run statuses written into meta.json are vibroseg.records.RunStatus.
#: Reason of a run whose worker process died on every attempt (a campaign executor gave it up).
REASON_WORKER_DIED = "worker_died"

# Columns of trajectory.csv, in order.
TRAJECTORY_COLUMNS = (
    "t",  # time since the floor started moving [s]
    "step",  # engine time step number since the floor started moving
    "floor_y",  # floor plane height [m]
    "intruder_x",  # intruder centre x [m]
    "intruder_y",  # intruder centre height [m]
    "intruder_vy",  # intruder vertical velocity [m/s]
    "bed_com_y",  # centre of mass height of the small particles [m]
    "ke",  # translational kinetic energy of all particles [J, per m of depth for discs]
)

# Partner codes for wall contacts in the samples' contact list (c_j < 0).
WALL_FLOOR = -1
WALL_LID = -2
WALL_LEFT = -3
WALL_RIGHT = -4

# Particle kinds in the samples (index 0 is the intruder when there is one).
KIND_LARGE = 0
KIND_SMALL = 1
