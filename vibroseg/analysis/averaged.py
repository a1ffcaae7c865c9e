"""dp/dy from the engine's own time-averaged slab stress (``numerics.stress_average_every``).

With the switch on, LAMMPS evaluates the slab sums of the stress every N steps and
averages them over period-long blocks (``samples.npz``: ``stress_average`` and its
layout; docs/analysis.md, "Engine-averaged slab stress"). Per block and slab the arrays
hold the means over the block's evaluations of: the disc count, the mass, the momentum
and the sum of m v (x) v of the discs centred in the slab, LAMMPS' per-atom pair virial
(``compute stress/atom NULL pair``: half of each contact's f (x) b to each of its two
discs, with LAMMPS' sign), the wall contacts' f (x) (x - contact point) (walls add no
per-atom virial in LAMMPS), and the Cundall damping force, plain and weighted by each
disc's height above its slab's lower edge (for the slab-averaged mass and damping above).

From these, over the blocks of the force window:

- streaming stress, ``pooled`` only (Campbell's): sum m u' (x) u' with u' = v - V, V the
  slab's mass-weighted mean velocity over the whole window, formed from the block sums
  of m, m v and m v v exactly as :func:`vibroseg.analysis.profile.cycle_blocks` does;
- collisional stress: minus the pair virial plus the wall term. Unlike the snapshot
  analysis, each contact is split half and half between its two discs' slabs (LAMMPS'
  per-atom convention) instead of along its branch segment: both are slab averages of the
  same stress field, and they differ by the curvature of the profile over a contact's
  length, not in its gradient to first order;
- P = (sigma_xx + sigma_yy) / 2 per block and slab, the least-squares gradient over the
  band of the snapshot analysis (``vibroseg.analysis.forces.band_slopes``) per block, and
  the mean with its long-run standard error (``vibroseg.stats.long_run_se``);
- the control-variate version with the sum-rule variate -d/dy[sigma_yy - (g m_above -
  D_above)/W] from the same blocks, used (as in the snapshot analysis) only when the band
  lies above the floor's highest position.

Block b covers the steps (b L, (b + 1) L] of the vibrated run, L = every x repeat the
nearest multiple of ``every`` to one period; it is given the cycle in which its middle
falls (it drifts from the floor's cycles by less than ``every / 2`` steps a period).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from vibroseg.analysis import balance as bz
from vibroseg.analysis import forces as fz
from vibroseg.analysis.slabs import SlabGrid
from vibroseg.analysis.steady import Window
from vibroseg.errors import AnalysisError
from vibroseg.rundir import AVERAGE_KEY

#: gradient_estimator values that use the engine's average (plain, control variate).
ENGINE_ESTIMATORS = ("engine", "engine-control-variate")

RULE = (
    "engine-averaged slab stress (numerics.stress_average_every): per period-long block, "
    "pooled streaming stress from the block sums of m, m v, m v v, collisional stress from "
    "LAMMPS' per-atom pair virial (half of each contact to each disc's slab) and the wall "
    "contacts; P gradient fitted per block over the dp/dy band; long-run standard error "
    "over the blocks of the force window"
)


def has_average(samples: dict[str, NDArray]) -> bool:
    """True when the run holds the engine's slab average."""
    return AVERAGE_KEY in samples and samples[AVERAGE_KEY].shape[0] > 0


def _grid(samples: dict[str, NDArray], width: float) -> SlabGrid:
    edges = samples[AVERAGE_KEY + "_edges"]
    return SlabGrid(y0=float(edges[0]), h=float(edges[1] - edges[0]), n=edges.size - 1, width=width)


def block_cycles(samples: dict[str, NDArray], timestep: float, period: float) -> NDArray[np.int64]:
    """The vibration cycle of each block: the one its middle falls in."""
    end = samples[AVERAGE_KEY + "_step"].astype(float)
    every = int(samples[AVERAGE_KEY + "_every"])
    length = every * int(samples[AVERAGE_KEY + "_repeat"])
    return np.floor((end - length / 2) * timestep / period).astype(np.int64)


def window_profile(
    samples: dict[str, NDArray], sel: NDArray[np.bool_], width: float, g: float
) -> dict[str, NDArray[np.float64]]:
    """Per-block profiles (n_blocks, B) of the blocks ``sel``: ``P``, ``sigma_yy``,
    ``sigma_xx``, the pooled streaming ``tau_s_yy``, the collisional ``tau_c_yy`` [Pa],
    ``hydrostatic`` g m_above / W and ``hydrostatic_damped`` (g m_above - D_above) / W [Pa]."""
    cols = [str(c) for c in samples[AVERAGE_KEY + "_columns"]]
    arr = samples[AVERAGE_KEY][sel]

    def col(name: str) -> NDArray[np.float64]:  # a wall term the engine left out is zero
        return arr[..., cols.index(name)] if name in cols else np.zeros(arr.shape[:2])

    grid = _grid(samples, width)
    area = grid.area
    mass, px, py = col("mass"), col("px"), col("py")
    m_tot = mass.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        vx = np.where(m_tot > 0, px.sum(axis=0) / m_tot, 0.0)[None, :]
        vy = np.where(m_tot > 0, py.sum(axis=0) / m_tot, 0.0)[None, :]
    s_xx = -col("ke_xx") - 2 * px * vx + mass * vx * vx  # ke_*: LAMMPS' -m v v
    s_yy = -col("ke_yy") - 2 * py * vy + mass * vy * vy
    c_xx = -col("virial_xx") + col("wall_xx")
    c_yy = -col("virial_yy") + col("wall_yy")

    def above(inside: NDArray[np.float64], partial: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.cumsum(inside[:, ::-1], axis=1)[:, ::-1] - inside + partial

    m_above = above(mass, col("mass_frac"))
    d_above = above(col("damping_y"), col("damping_frac"))
    sig_xx, sig_yy = (s_xx + c_xx) / area, (s_yy + c_yy) / area
    return {
        "P": 0.5 * (sig_xx + sig_yy),
        "sigma_xx": sig_xx,
        "sigma_yy": sig_yy,
        "tau_s_yy": s_yy / area,
        "tau_c_yy": c_yy / area,
        "hydrostatic": g * m_above / grid.width,
        "hydrostatic_damped": (g * m_above - d_above) / grid.width,
        "mass": mass,
    }


def window_gradient(
    samples: dict[str, NDArray],
    *,
    timestep: float,
    period: float,
    width: float,
    window: Window,
    y_centre: float,
    half_width: float,
    g: float,
    floor_top: float,
    streaming: str,
) -> dict[str, Any] | None:
    """dp/dy at ``y_centre`` from the engine's average over the blocks of ``window``.

    Returns None when the run holds no engine average or ``streaming`` is not
    ``"pooled"`` (the per-sample slab mean needs each evaluation's own slab velocity,
    which is not kept); else ``plain`` and
    ``control_variate`` estimates (``value``, ``err``, ``tau``, ``n_cycles``), the band,
    ``n_blocks``, ``every``, ``repeat``, ``slab_height``, ``control_variates`` (the ones
    used), ``beta``, ``cv_sum_rule`` (its window mean: consistent with 0 when the balance
    closes) and ``rule``.
    """
    if not has_average(samples) or streaming != "pooled":
        return None
    grid = _grid(samples, width)
    cyc = block_cycles(samples, timestep, period)
    sel_blocks = np.isin(cyc, window.cycles())
    base: dict[str, Any] = {
        "rule": RULE,
        "every": int(samples[AVERAGE_KEY + "_every"]),
        "repeat": int(samples[AVERAGE_KEY + "_repeat"]),
        "slab_height": grid.h,
        "n_blocks": int(sel_blocks.sum()),
        "y_lo": y_centre - half_width,
        "y_hi": y_centre + half_width,
        "plain": None,
        "control_variate": None,
    }
    band = fz.band_mask(grid, y_centre, half_width)
    base["n_slabs"] = int(band.sum())
    if base["n_blocks"] < 3 or band.sum() < fz.MIN_FIT_SLABS:
        return base
    prof = window_profile(samples, sel_blocks, width, g)
    p = fz.band_slopes(prof["P"], grid, band)
    cv_sum = fz.band_slopes(prof["sigma_yy"] - prof["hydrostatic_damped"], grid, band)
    above_floor = bool(grid.edges[:-1][band].min() >= floor_top - 1e-12)
    base["plain"] = fz.series_estimate(p)
    base["cv_sum_rule"] = fz.series_estimate(cv_sum)
    base["control_variates"] = ["sum_rule"] if above_floor else []
    if above_floor:
        beta, _, base["control_variate"] = bz.control_variate_estimate(p, cv_sum[:, None])
        base["beta"] = [float(b) for b in beta]
    else:  # no variate with zero mean: the plain estimate
        base["beta"] = []
        base["control_variate"] = base["plain"]
    base["hydrostatic_damped"] = fz.series_estimate(
        fz.band_slopes(prof["hydrostatic_damped"], grid, band)
    )
    return base


def chosen(est: dict[str, Any] | None, estimator: str, *, available: bool) -> dict[str, Any]:
    """The estimate ``estimator`` (one of :data:`ENGINE_ESTIMATORS`) of ``est`` ({} when
    there is none, e.g. no force window); refuses a run without the engine's average
    (``available`` False) or a streaming mean other than pooled (``est`` None then)."""
    if not available:
        raise AnalysisError(
            f"gradient_estimator={estimator!r} needs a run with the engine's slab average "
            "(numerics.stress_average_every > 0) and streaming='pooled'",
            parameter="gradient_estimator",
        )
    if est is None:
        return {}
    return est["plain" if estimator == ENGINE_ESTIMATORS[0] else "control_variate"] or {}


def summary(est: dict[str, Any] | None) -> dict[str, Any] | None:
    """``est`` as written into forces.json (``engine_average``)."""
    if est is None:
        return None
    return {k: v for k, v in est.items() if k != "series"}
