"""Exact momentum balance of the bed: the Cundall damping body force, the floor force,
and the two zero-mean control variates of the control-variate dp/dy estimator.

Physics (docs/analysis.md, "Momentum balance"):

- **Cundall damping is a body force.** LAMMPS' ``fix damping/cundall c c`` rescales
  every component of each disc's total force after the other forces are summed:
  F_y -> F_y (1 - c s) with s = +1 when F_y v_y >= 0, else -1. The damping force on a
  disc is therefore -c s F_y, with F_y the contact force plus gravity. Averaged over
  a vibrated bed it points down and is about 20 % of the bed's weight on the paper's
  bed at k = 6 (c = 0.056): the floor carries weight plus damping. It is zero on a
  bed at rest (F_y = 0), which is why the plain sum rule holds there.
- **Sum rule with damping.** Over whole cycles of a steady bed the vertical stress on
  the plane at height y carries the weight of the discs above it and the damping force
  on them: sigma_yy(y) = (g m_above(y) - D_above(y)) / W, with D_above the (up-positive,
  so mostly negative) damping force on the discs centred above y, slab-averaged exactly
  like ``mass_above`` (:mod:`vibroseg.analysis.stress`). Up to the change of the
  momentum above y over the window, both sides agree.
- **Control variates.** Per cycle c: ``cv_sum_rule`` = -d/dy [sigma_yy - (g m_above -
  D_above)/W] in the dp/dy fit band, and ``cv_floor`` = (floor force - bed weight +
  total damping force) / W. Both have mean zero by the exact balance, and both are
  correlated with the per-cycle P gradient (they share its sampling noise: where the
  snapshots fall in each cycle, and the bed's landing once every three periods).
  The estimator is dp/dy_cv = mean_c [P'_c - beta . cv_c], beta the least-squares
  coefficients of P'_c on cv_c within the run's window; its error is the long-run
  standard error of the residual series times the factor for the coefficients fitted in
  the same cycles (:func:`vibroseg.stats.fitted_variates_factor`).

The damping force is recomputed from the samples (positions, velocities, contact
forces): the sampled velocity is the end-of-step one, LAMMPS uses the half-step one,
which changes the sign s only for discs at rest, where F_y ~ 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vibroseg.analysis.forces import band_slopes, series_estimate
from vibroseg.analysis.profile import CycleBlocks, per_cycle_means
from vibroseg.analysis.slabs import SlabGrid, fraction_of_slab_below
from vibroseg.analysis.stress import contact_sample_index
from vibroseg.constants import WALL_FLOOR
from vibroseg.stats import FITTED_VARIATES, LONG_RUN_SE, fitted_variates_factor

Array = NDArray[np.float64]

#: The control-variate estimator, as written into forces.json.
CONTROL_VARIATE_RULE = (
    "dp/dy = mean over cycles of [P gradient - beta . (sum-rule residual gradient, floor "
    "force - bed weight + damping force per width)], beta = least-squares coefficients of the "
    "per-cycle P gradient on the two control variates within the window; both have mean zero "
    "by exact momentum balance with the Cundall damping body force"
)

#: The error of the control-variate dp/dy, as written into forces.json.
CONTROL_VARIATE_ERROR = (
    f"long-run standard error of the residual series ({LONG_RUN_SE}) {FITTED_VARIATES}"
)


def vertical_force(samples: dict[str, NDArray], g: float) -> Array:
    """(S, N) vertical contact force (pairs, each stored once, and walls) plus gravity
    on every disc [N/m], up positive."""
    S, N = samples["x"].shape[:2]
    s = contact_sample_index(samples["c_ptr"])
    ci, cj, fy = samples["c_i"], samples["c_j"], samples["c_f"][:, 1]
    pair = cj >= 0
    # numpy's stubs type bincount as intp; with weights it is float64
    flat: Array = np.bincount(s * N + ci, weights=fy, minlength=S * N)  # type: ignore[assignment]
    flat -= np.bincount(s[pair] * N + cj[pair], weights=fy[pair], minlength=S * N)
    F = flat.reshape(S, N)
    F -= samples["mass"][None, :] * g
    return F


def cundall_damping_y(samples: dict[str, NDArray], g: float, coefficient: float) -> Array:
    """(S, N) vertical Cundall damping force on every disc [N/m] (module docstring):
    -c s F_y, s = +1 when F_y v_y >= 0, else -1."""
    if coefficient == 0:
        return np.zeros(samples["x"].shape[:2])
    F = vertical_force(samples, g)
    s = np.where(F * samples["v"][..., 1] >= 0, 1.0, -1.0)
    return -coefficient * s * F


def floor_force(samples: dict[str, NDArray]) -> Array:
    """(S,) upward force of the floor on the bed per sample [N/m]."""
    s = contact_sample_index(samples["c_ptr"])
    floor = samples["c_j"] == WALL_FLOOR
    # numpy's stubs type bincount as intp; with weights it is float64
    return np.bincount(s[floor], weights=samples["c_f"][floor, 1], minlength=samples["t"].size)  # type: ignore[return-value]


def above_sums(y: Array, weights: Array, grid: SlabGrid) -> Array:
    """(S, B) slab-averaged sum of the per-disc ``weights`` over the discs centred above
    each slab's planes (the construction of ``SlabSums.mass_above``)."""
    S, N = y.shape
    B = grid.n
    flat = (np.arange(S)[:, None] * B + grid.index(y)).ravel()
    _, frac = fraction_of_slab_below(y.ravel(), grid)
    w = weights.ravel()
    inside = np.bincount(flat, weights=w, minlength=S * B).reshape(S, B)
    partial = np.bincount(flat, weights=w * frac, minlength=S * B).reshape(S, B)
    strictly = np.cumsum(inside[:, ::-1], axis=1)[:, ::-1] - inside
    return strictly + partial


def control_variate_fit(y: Array, cvs: Array) -> tuple[Array, Array]:
    """Coefficients beta of ``y`` (n,) on the columns of ``cvs`` (n, m) by least squares
    about their means, and the residual series y - cvs @ beta (its mean is the
    estimate, as the control variates have mean zero). With fewer than m + 3 cycles,
    beta = 0 (the plain estimate)."""
    n, m = cvs.shape
    if n < m + 3:
        return np.zeros(m), y.copy()
    Xc = cvs - cvs.mean(axis=0)
    beta, *_ = np.linalg.lstsq(Xc, y - y.mean(), rcond=None)
    return beta, y - cvs @ beta


def control_variate_estimate(y: Array, cvs: Array) -> tuple[Array, Array, dict[str, Any]]:
    """:func:`control_variate_fit` and the estimate of the residual series
    (:func:`~vibroseg.analysis.forces.series_estimate`), its error times the factor for the
    coefficients fitted in the same cycles (``err_factor``, :data:`CONTROL_VARIATE_ERROR`;
    1 when too few cycles left beta = 0)."""
    beta, resid = control_variate_fit(y, cvs)
    m = cvs.shape[1]
    out = series_estimate(resid)
    out["err_factor"] = math.sqrt(
        fitted_variates_factor(resid.size, m if resid.size >= m + 3 else 0)
    )
    if out["err"] is not None:
        out["err"] *= out["err_factor"]
    return beta, resid, out


@dataclass(frozen=True, slots=True)
class BalanceSeries:
    """Per-sample pieces of the momentum balance of one run (computed once)."""

    damping_above: Array  # (S, B) damping force on the discs above each slab [N/m]
    damping_total: Array  # (S,) damping force on the whole bed [N/m]
    floor: Array  # (S,) floor force on the bed [N/m]
    weight: float  # bed weight m g [N/m]
    coefficient: float  # the Cundall coefficient of the scene


def balance_series(
    samples: dict[str, NDArray], grid: SlabGrid, g: float, coefficient: float
) -> BalanceSeries:
    """The damping force (above each slab and in total) and the floor force per sample."""
    damp = cundall_damping_y(samples, g, coefficient)
    return BalanceSeries(
        damping_above=above_sums(samples["x"][..., 1], damp, grid),
        damping_total=damp.sum(axis=1),
        floor=floor_force(samples),
        weight=float(samples["mass"].sum()) * g,
        coefficient=coefficient,
    )


def control_variate_gradient(
    blocks: CycleBlocks,
    grid: SlabGrid,
    sel: NDArray[np.bool_],
    bal: BalanceSeries,
    cycle: NDArray[np.int64],
    p_slopes: Array,
    *,
    floor_top: float,
) -> dict[str, Any]:
    """The control-variate dp/dy of one window (module docstring) and its diagnostics.

    ``p_slopes`` is the per-cycle P gradient over the slabs ``sel``. The sum-rule control
    variate is used only when every slab of the band lies above ``floor_top`` (the
    floor's highest position, A): a slab the floor sweeps through carries the floor's
    force part of the cycle, and there the sum rule, and the variate's zero mean, fail
    (at k = 3.5 the intruder sits at y ~ 0.026 m and the variate's mean is -9 000 Pa/m).
    ``control_variates`` names the variates used. Returns ``value``,
    ``err`` (:data:`CONTROL_VARIATE_ERROR`), ``err_factor`` (the fitted-coefficient factor
    applied), ``tau``, ``n_cycles`` (of the residual series), ``beta`` (sum rule, floor),
    the control variates' window means with their long-run errors (``cv_sum_rule``,
    ``cv_floor``: consistent with 0 when the balance closes), the damping-corrected
    hydrostatic gradient ``hydrostatic_damped`` (-d/dy of (g m_above - D_above)/W), and
    the window means of the floor force, the damping force and the bed weight [N/m].
    """
    cycles = blocks.cycles
    W = grid.width
    d_above = per_cycle_means(bal.damping_above, cycle, cycles)
    d_total = per_cycle_means(bal.damping_total, cycle, cycles)
    floor = per_cycle_means(bal.floor, cycle, cycles)
    hyd_d = blocks.values["hydrostatic"] - d_above / W
    cv_sum = band_slopes(blocks.values["sigma"][..., 1] - hyd_d, grid, sel)
    cv_floor = (floor - bal.weight + d_total) / W
    above_floor = bool(grid.edges[:-1][sel].min() >= floor_top - 1e-12)
    used = {"sum_rule": cv_sum, "floor": cv_floor} if above_floor else {"floor": cv_floor}
    beta, resid, out = control_variate_estimate(p_slopes, np.column_stack(list(used.values())))
    out["control_variates"] = list(used)
    out["beta"] = [float(b) for b in beta]
    out["cv_sum_rule"] = series_estimate(cv_sum)
    out["cv_floor"] = series_estimate(cv_floor)
    out["hydrostatic_damped"] = series_estimate(band_slopes(hyd_d, grid, sel))
    out["floor_force"] = float(floor.mean())
    out["damping_force"] = float(d_total.mean())
    out["bed_weight"] = bal.weight
    out["series"] = resid
    return out
