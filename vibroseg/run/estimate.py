"""How long a run will take, before it starts.

The estimate divides the steps to integrate by the engine speed measured by
``bench/bench_engine.py``. Cost grows linearly with the particle count
(``bench/results/scaling.json``), so the speed is scaled by the bed's size. It is a
warning, not a promise: a busy machine, LIGGGHTS or another time step change it by
tens of percent.

A sweep's estimate (what it has left to do) is :mod:`vibroseg.campaign.estimate`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from vibroseg.scene.model import Scene
from vibroseg.scene.schedule import Schedule

#: Measured speed of the in-process LAMMPS engine on the paper's bed (k = 6, 301 particles,
#: 8 samples per cycle), by time step: (dt [s], steps per second of wall time, source).
#: The estimate uses the entry nearest the scene's step (on a log scale): the speed per
#: step rises at small steps (fewer neighbour-list rebuilds and samples per step).
#: tests/test_estimate.py keeps each figure within 1 % of its source:
#: - 1e-6 s: docs/figures/tradeoff.csv, the tradeoff study's 6 reference runs of 3.5 s,
#:   1 / (dt x ref_cost_per_sim_s / 6) = 28 918;
#: - 5e-6, 1e-5, 2e-5 s: bench/results/engine*.json, the median of the in-process rows'
#:   steps_per_s_wall (24 620, 22 542, 23 051).
ENGINE_SPEEDS: tuple[tuple[float, float, str], ...] = (
    (1e-6, 28_900.0, "docs/figures/tradeoff.csv"),
    (5e-6, 24_600.0, "bench/results/engine_dt5e-6.json"),
    (1e-5, 22_500.0, "bench/results/engine_dt1e-5.json"),
    (2e-5, 23_100.0, "bench/results/engine.json"),
)
#: Particles of the bed ENGINE_SPEEDS were measured on.
ENGINE_SPEEDS_PARTICLES = 301
#: A command estimated to run longer than this [s] says so before it starts.
ANNOUNCE_AFTER_S = 60.0


def run_steps(scene: Scene) -> int:
    """Time steps of one run: settling plus vibration."""
    schedule = Schedule.for_scene(scene)
    return schedule.settle_steps + schedule.production_steps


def measured_speed(timestep: float) -> tuple[float, str]:
    """The ENGINE_SPEEDS entry nearest ``timestep`` [s]: (steps per second, source)."""
    _, speed, source = min(ENGINE_SPEEDS, key=lambda e: abs(math.log(e[0] / timestep)))
    return speed, source


def steps_per_s(scene: Scene) -> float:
    """Estimated steps per second of wall time for ``scene``'s bed on one core."""
    n = scene.particles.n_small + scene.particles.n_large
    speed, _ = measured_speed(scene.numerics.timestep)
    return speed * ENGINE_SPEEDS_PARTICLES / max(n, 1)


def run_seconds(scene: Scene) -> float:
    """Estimated wall time of one run of ``scene`` on one core [s]."""
    return run_steps(scene) / steps_per_s(scene)


def campaign_seconds(scenes: Iterable[Scene], workers: int) -> float:
    """Estimated wall time of running ``scenes`` on ``workers`` processes [s]
    (the runs spread evenly; one core per worker)."""
    times = [run_seconds(s) for s in scenes]
    if not times:
        return 0.0
    return sum(times) / max(1, min(workers, len(times)))


def format_duration(seconds: float) -> str:
    """``45 s``, ``7 min``, ``2.4 h``."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def announcement(seconds: float, what: str, timestep: float) -> str | None:
    """One line saying that ``what`` (at time step ``timestep`` [s]) will take about
    ``seconds``, naming the measured speed used, or None when it is shorter than
    ANNOUNCE_AFTER_S."""
    if seconds <= ANNOUNCE_AFTER_S:
        return None
    return f"vibroseg: {describe(seconds, what, timestep)}"


def describe(seconds: float, what: str, timestep: float) -> str:
    """The line of :func:`announcement` without its ``vibroseg:``, whatever ``seconds``."""
    speed, source = measured_speed(timestep)
    return (
        f"{what} will take about {format_duration(seconds)} "
        f"(estimated from {speed:,.0f} steps/s measured on the paper's bed, {source})"
    )
