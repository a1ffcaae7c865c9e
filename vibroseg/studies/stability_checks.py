"""The independent check of a run's stability, for the stability map
(:mod:`vibroseg.studies.stability_map`): the regime a contact duration predicts, the
two-body restitution measured in the engine at the run's time step, the deepest overlap
recomputed from the positions, and the verdict on a completed run (sane, inaccurate,
unstable) from thresholds that do not come from the run-time detector
(:mod:`vibroseg.engine.stability`). See docs/stability.md.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from vibroseg.constants import GRAVITY
from vibroseg.errors import ConfigError
from vibroseg.rundir import RunDir
from vibroseg.scene.model import Scene
from vibroseg.studies.collision import restitution

#: Regimes predicted from the contact duration.
RESOLVED, UNDER_RESOLVED, BEYOND_VERLET = "resolved", "under_resolved", "beyond_verlet"
#: Verdicts of the independent check.
SANE, INACCURATE, INSANE = "sane", "inaccurate", "unstable"

#: Overlap, as a fraction of the smaller diameter of the pair, beyond which two
#: discs are interpenetrating: physically impossible, the run is unstable.
INSANE_OVERLAP = 0.5
#: Overlap beyond which a linear (Hooke) contact is outside its validity: the run
#: is sane but inaccurate (soft contacts reach it first).
ACCURATE_OVERLAP = 0.1
#: Largest total kinetic energy a vibrated bed can hold, in units of
#: 1/2 M v_floor^2 (every particle at twice the floor's peak speed gives 4).
SANE_KE_FACTOR = 4.0
#: Largest ratio of the bed's mean kinetic energy to that of the same bed at
#: the finest time step of the map (same stiffness): beyond it the bed is
#: being heated by the integration (unstable); below its inverse the bed is
#: being cooled (inaccurate).
SANE_KE_REFERENCE = 2.0
#: Relative restitution error beyond which a contact counts as inaccurate.
RESTITUTION_TOLERANCE = 0.05
#: Contact-start phases averaged in the two-body restitution test.
TWO_BODY_PHASES = 5


def predicted_regime(scene: Scene) -> str:
    """The regime of ``scene``'s time step, from its shortest contact duration.

    ``resolved``: at least ``numerics.min_steps_per_contact`` steps per contact
    (what ``vibroseg run`` accepts); ``beyond_verlet``: dt at or past the
    undamped velocity-Verlet limit 2 t_c / pi of the stiffest, lightest
    contact; ``under_resolved`` in between.
    """
    dt = scene.numerics.timestep
    if dt >= scene.stable_timestep:
        return BEYOND_VERLET
    if scene.steps_per_contact < scene.numerics.min_steps_per_contact:
        return UNDER_RESOLVED
    return RESOLVED


# ------------------------------------------------------------ two-body restitution
def two_body_restitution(
    scene: Scene, partner: str, *, speed: float = 1.0, phases: int = TWO_BODY_PHASES
) -> float:
    """Restitution of a head-on collision measured in the engine at the scene's
    time step, stiffness and damping (no gravity, no Cundall damping), through
    :func:`vibroseg.studies.collision.restitution`.

    A coarse step makes the outcome depend on where in a step the contact
    starts, so the collision is repeated with the initial gap shifted by
    ``1/phases`` of the distance closed in one step and the outcomes averaged.

    Parameters
    ----------
    scene : the cell's scene (time step [s], stiffnesses [N/m], masses).
    partner : ``"small"`` (two small discs) or ``"wall"`` (a small disc on a wall).
    speed : approach speed [m/s].
    phases : number of contact-start phases averaged.

    Returns
    -------
    float
        Mean separation speed over approach speed; NaN when any integration
        failed or the bodies never separated (passed through each other).
    """
    pairs = {"small": "small-small", "wall": "small-wall"}
    if partner not in pairs:
        raise ConfigError(f"partner must be 'small' or 'wall'; got {partner!r}")
    dt = scene.numerics.timestep
    gaps = 0.05 * scene.particles.d_small + speed * dt * np.arange(phases) / phases
    return float(np.mean([restitution(scene, pairs[partner], gap=g, speed=speed) for g in gaps]))


# ------------------------------------------------------------ independent check
def _pair_overlap_max(x: np.ndarray, radius: np.ndarray, width: float, periodic: bool) -> float:
    """Deepest pair overlap over the smaller diameter of the pair, from positions."""
    dx = x[:, None, 0] - x[None, :, 0]
    if periodic:
        dx -= width * np.rint(dx / width)
    dy = x[:, None, 1] - x[None, :, 1]
    ov = (radius[:, None] + radius[None, :] - np.hypot(dx, dy)) / (
        2 * np.minimum(radius[:, None], radius[None, :])
    )
    np.fill_diagonal(ov, -np.inf)
    return float(ov.max(initial=-np.inf))


def independent_check(
    scene: Scene, run_dir: str | Path, ke_reference: float | None = None
) -> dict[str, Any]:
    """Physical sanity of a completed run, computed from its samples alone.

    Parameters
    ----------
    scene : the run's scene.
    run_dir : a complete run directory.
    ke_reference : mean kinetic energy [J/m] of the same bed at the map's finest
        time step, or None (this run is the reference).

    Returns
    -------
    dict
        ``overlap_from_positions`` (deepest overlap of any pair or wall over all
        samples, recomputed from positions, as a fraction of the smaller
        diameter), ``ke_mean`` [J/m], ``ke_max_factor`` (largest total kinetic
        energy over 1/2 M v_floor^2), ``ke_vs_finest`` (``ke_mean`` over
        ``ke_reference``), ``com_ok`` (the small discs' centre of mass stayed
        between the floor and the box top), ``problems`` (failed criteria of
        stability) and ``inaccuracies`` (failed criteria of accuracy).
    """
    run = RunDir(run_dir)
    s = run.samples
    x, v, radius, mass = s["x"], s["v"], s["radius"], s["mass"]
    g = scene.geometry
    periodic = not g.side_walls
    deepest = -np.inf
    diam = 2 * radius
    for k in range(x.shape[0]):
        deepest = max(deepest, _pair_overlap_max(x[k], radius, g.width, periodic))
        deepest = max(deepest, float(((radius - (x[k, :, 1] - s["floor_y"][k])) / diam).max()))
        if g.lid:
            deepest = max(deepest, float(((radius - (g.height - x[k, :, 1])) / diam).max()))
        if g.side_walls:
            deepest = max(
                deepest,
                float(((radius - x[k, :, 0]) / diam).max()),
                float(((radius - (g.width - x[k, :, 0])) / diam).max()),
            )
    d = scene.particles.d_small
    ke = 0.5 * np.einsum("n,snk,snk->s", mass, v, v)
    ke_scale = 0.5 * mass.sum() * max(scene.floor_peak_speed, math.sqrt(GRAVITY * d)) ** 2
    ke_mean = float(ke.mean())
    ratio = ke_mean / ke_reference if ke_reference else 1.0
    small = s["kind"] != 0
    com = (x[:, small, 1] * mass[small]).sum(axis=1) / mass[small].sum()
    top = g.height if g.lid else 2 * g.height
    com_ok = bool(np.all(np.isfinite(com)) and np.all(com > s["floor_y"]) and np.all(com < top))
    result: dict[str, Any] = {
        "overlap_from_positions": deepest,
        "ke_mean": ke_mean,
        "ke_max_factor": float(ke.max() / ke_scale),
        "ke_vs_finest": ratio,
        "com_ok": com_ok,
    }
    problems, inaccuracies = [], []
    if not np.all(np.isfinite(x)) or not np.all(np.isfinite(v)):
        problems.append("non-finite state")
    if deepest > INSANE_OVERLAP:
        problems.append(f"interpenetration: overlap {deepest:.3g} > {INSANE_OVERLAP:g}")
    elif deepest > ACCURATE_OVERLAP:
        inaccuracies.append(f"overlap {deepest:.3g} > {ACCURATE_OVERLAP:g} of a diameter")
    if result["ke_max_factor"] > SANE_KE_FACTOR:
        problems.append(f"KE {result['ke_max_factor']:.3g} x 1/2 M v_floor^2 > {SANE_KE_FACTOR:g}")
    if ratio > SANE_KE_REFERENCE:
        problems.append(f"bed heated: mean KE {ratio:.3g}x that at the finest step")
    elif ratio < 1 / SANE_KE_REFERENCE:
        inaccuracies.append(f"bed cooled: mean KE {ratio:.3g}x that at the finest step")
    if not com_ok:
        problems.append("bed centre of mass left the box")
    result["problems"], result["inaccuracies"] = problems, inaccuracies
    return result


# ------------------------------------------------------------ one cell, the map
