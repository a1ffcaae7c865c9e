"""The estimates of one averaging window (the force window or the intruder's plateau):
the intruder's height, the pressure and hydrostatic gradients at it, and the
control-variate gradient; and the equilibrium coefficient alpha_eq on the plateau.

Every error is the long-run standard error of a per-cycle series
(:data:`vibroseg.stats.LONG_RUN_SE`); see docs/analysis.md.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from vibroseg.analysis import balance as bz
from vibroseg.analysis import forces as fz
from vibroseg.analysis.profile import cycle_blocks
from vibroseg.analysis.rise import height_cycle_means, rise_planned_cycles, rise_speed
from vibroseg.analysis.slabs import SlabGrid
from vibroseg.analysis.steady import Window, plateau_window, whole_cycles
from vibroseg.analysis.stress import SlabSums
from vibroseg.records import Estimate, MomentumBalance, Plateau, PlateauEstimate, RiseStatus
from vibroseg.rundir import RunDir

#: What no per-run error can see, as written into forces.json (``errors.between_seeds``).
BETWEEN_SEEDS = (
    "every error is within the run (the spread of the window's cycles); none sees where the "
    "force window lies: the intruder climbs through different heights in different seeds, and "
    "dpdy (all its sources), F_p and nu_max change with the height of the band they are taken "
    "over, so between seeds of one scene they scatter by more than these errors, most where "
    "windows are short or reach the free surface or the floor (docs/analysis.md, 'Averaging "
    "and errors'); across seeds use the scatter between them, as alpha per k does"
)

#: Keys of a gradient fit written into forces.json as ``dpdy_fit``.
FIT_KEYS = ("y_lo", "y_hi", "n_slabs", "half_width", "n_cycles", "tau")


def window_estimates(
    sums: SlabSums,
    cycle: NDArray[np.int64],
    grid: SlabGrid,
    bal: bz.BalanceSeries,
    win: Window,
    y_intruder: NDArray[np.float64],
    half_width: float,
    *,
    g: float,
    streaming: str,
    floor_top: float,
) -> dict[str, Any]:
    """Cycle blocks, intruder height (mean, spread), the ``pressure`` and ``hydrostatic``
    gradient fits and the control-variate gradient ``cv`` over the window ``win``."""
    blocks = cycle_blocks(sums, cycle, win.cycles(), grid, g=g, streaming=streaming)
    y_i, y_std = fz.intruder_height(y_intruder, cycle, win.cycles())
    p = fz.gradient_fit(blocks, grid, "P", y_i, half_width)
    hyd = fz.gradient_fit(blocks, grid, "hydrostatic", y_i, half_width)
    cv = None
    if p["series"] is not None:
        sel = fz.band_mask(grid, y_i, half_width)
        cv = bz.control_variate_gradient(
            blocks, grid, sel, bal, cycle, p["series"], floor_top=floor_top
        )
    return {"blocks": blocks, "y": y_i, "y_std": y_std, "pressure": p, "hydrostatic": hyd, "cv": cv}


def momentum_balance(
    cv: dict[str, Any] | None, bal: bz.BalanceSeries | None
) -> MomentumBalance | None:
    """The momentum-balance diagnostics of the force window (forces.json
    ``momentum_balance``); None without a control-variate estimate."""
    if cv is None or bal is None:
        return None

    def plain(e: dict[str, Any]) -> Estimate:
        return Estimate(value=e["value"], err=e["err"], tau=e["tau"])

    return MomentumBalance(
        cundall=bal.coefficient,
        bed_weight=cv["bed_weight"],
        floor_force=cv["floor_force"],
        damping_force=cv["damping_force"],
        damping_fraction_of_weight=cv["damping_force"] / cv["bed_weight"],
        control_variates=tuple(cv["control_variates"]),
        beta=tuple(cv["beta"]),
        err_factor=cv["err_factor"],
        cv_sum_rule=plain(cv["cv_sum_rule"]),
        cv_floor=plain(cv["cv_floor"]),
        dpdy_hydrostatic_damped=plain(cv["hydrostatic_damped"]),
        rule=bz.CONTROL_VARIATE_RULE,
    )


def alpha_eq(
    *,
    sums: SlabSums,
    cycle: NDArray[np.int64],
    grid: SlabGrid,
    bal: bz.BalanceSeries | None,
    rise: dict[str, Any],
    rise_status: RiseStatus,
    t_cycle: NDArray[np.float64],
    y_cycle: NDArray[np.float64],
    y_intruder: NDArray[np.float64],
    period: float,
    D: float,
    half_width: float,
    g: float,
    streaming: str,
    estimator: str,
    floor_top: float,
    m_large: float | None,
    note: str,
) -> Plateau:
    """alpha_eq = m g / F_p on the plateau with its error, and the plateau's estimates.

    The plateau is :func:`vibroseg.analysis.steady.plateau_window` after the rise window
    (``rise["window"]``), defined only when the intruder climbed (``rise_status``) and
    ``plateau_reached``; F_p = (pi/4) D^2 dpdy with the run's own pressure gradient by
    ``estimator``.
    """
    none = Plateau(alpha_eq=None, alpha_eq_err=None, estimate=None, alpha_eq_note=note)
    if (
        bal is None
        or m_large is None
        or not rise_status.climbed
        or not rise.get("plateau_reached")
        or not rise.get("window")
    ):
        return none
    win = plateau_window(
        t_cycle,
        y_cycle,
        period,
        rise_end=float(rise["window"][1]),
        h_end=float(rise["h_end"]),
        available=whole_cycles(cycle),
    )
    if win is None:
        return none
    est = window_estimates(
        sums,
        cycle,
        grid,
        bal,
        win,
        y_intruder,
        half_width,
        g=g,
        streaming=streaming,
        floor_top=floor_top,
    )
    grad = est["cv"] if estimator == "control-variate" else est["pressure"]
    if grad is None or grad.get("value") is None:
        return none
    area = math.pi / 4 * D * D
    fp, fp_err = area * grad["value"], area * grad["err"] if grad["err"] else None
    estimate = PlateauEstimate(
        window=win,
        intruder_height=est["y"],
        dpdy=grad["value"],
        dpdy_err=grad["err"],
        dpdy_tau=grad["tau"],
        F_p=fp,
        F_p_err=fp_err,
    )
    if not fp > 0:
        return dataclasses.replace(none, estimate=estimate)
    a = m_large * g / fp
    return Plateau(
        alpha_eq=a,
        alpha_eq_err=a * fp_err / fp if fp_err else None,
        estimate=estimate,
        alpha_eq_note=note,
    )


def trajectory(run: RunDir) -> pd.DataFrame | None:
    try:
        return run.trajectory
    except (OSError, ValueError, KeyError):
        return None


def rise_of(run: RunDir, has_intruder: bool) -> dict[str, Any]:
    """The rise of the intruder by today's rule (vibroseg.analysis.rise), recomputed from
    trajectory.csv (meta.json's ``rise`` was computed when the run finished, perhaps by an
    older rule); meta.json's when there is no trajectory."""
    tr = trajectory(run) if has_intruder else None
    if tr is None:
        return dict(run.meta.get("rise") or {})
    sc = run.scene
    r = rise_speed(
        tr["t"].to_numpy(),
        tr["intruder_y"].to_numpy(),
        sc.period,
        min_climb=sc.particles.d_small,
        bed_com=tr["bed_com_y"].to_numpy(),
        planned_cycles=rise_planned_cycles(sc),
    )
    return r.to_dict()


def intruder_cycle_means(run: RunDir, has_intruder: bool):
    tr = trajectory(run) if has_intruder else None
    if tr is None:
        return np.zeros(0), np.zeros(0)
    return height_cycle_means(tr["t"].to_numpy(), tr["intruder_y"].to_numpy(), run.scene.period)
