"""Forces on the intruder: the pressure gradient at its height, buoyancy (Eq. 6),
drag (Eq. 9-11, from :mod:`vibroseg.analysis.drag`) and the reduction coefficient alpha (Eq. 8).

Conventions (docs/analysis.md, "Forces"):

- Up is positive. ``dpdy`` is reported as the *magnitude of the downward increase*
  of the pressure, -dP/dy, so a bed whose pressure grows with depth gives dpdy > 0
  and an upward buoyancy.
- The gradient is the slope of a straight line fitted (least squares) to the slab
  profile over the slabs whose centres lie within +-W of the intruder's mean height
  in the force window (default W = D/2 + d: the intruder's own vertical extent,
  over which Eq. 6 integrates the pressure, plus its first shell of small discs).
  The slope is fitted to each cycle block; its mean is reported, with the standard
  error of that mean under autocorrelation (:data:`vibroseg.stats.LONG_RUN_SE`:
  the bed lands once every three floor periods, so consecutive cycles are correlated)
  and the series' autocorrelation time tau.
- F_p = (pi/4) D^2 dpdy with the intruder DIAMETER D (Eq. 6 says "radius", but pi/4 d^2
  is the area of a disc of diameter d).
- F_d = -drag_force(U, D, d, rho, nu_max, L, lambda) (it opposes the rise), G = -m g.
- alpha = m g / (F_p - |F_d|) from alpha F_p + alpha F_d + G = 0 (Eq. 8); null with a
  status when it is not defined.
"""

from __future__ import annotations

import math
from typing import Any, TypeGuard

import numpy as np
from numpy.typing import NDArray

from vibroseg.analysis.drag import drag_coefficient, drag_force, froude_number
from vibroseg.analysis.profile import CycleBlocks
from vibroseg.analysis.slabs import SlabGrid
from vibroseg.errors import AnalysisError
from vibroseg.paper import FROUDE_RANGE
from vibroseg.records import AlphaStatus, RiseStatus
from vibroseg.stats import long_run_se

#: |dpdy| must exceed this many standard errors for alpha to be defined.
SIGNIFICANCE = 2.0


#: Fewest slabs a gradient fit is made over.
MIN_FIT_SLABS = 3

NU_MAX_RULE = (
    "largest, over the slabs whose centres lie within D/2 + d of the intruder's mean height, "
    "of the window-averaged small-disc share of the area the intruder leaves free, "
    "nu_small / (1 - nu_intruder) (exact disc-slab overlap areas)"
)


def band_mask(grid: SlabGrid, y_centre: float, half_width: float) -> NDArray[np.bool_]:
    """The slabs whose centres lie within ``y_centre +- half_width``."""
    return np.abs(grid.centres - y_centre) <= half_width + 1e-12


def band_slopes(values: NDArray[np.float64], grid: SlabGrid, sel: NDArray[np.bool_]):
    """Per-cycle -d(values)/dy [units/m] of the least-squares line over the slabs ``sel``;
    ``values`` is (n_cycles, B)."""
    ys = grid.centres[sel]
    yc = ys - ys.mean()
    v = values[:, sel]
    return -((v - v.mean(axis=1, keepdims=True)) @ yc) / float(yc @ yc)


def block_values(blocks: CycleBlocks, name: str) -> NDArray[np.float64]:
    """(n_cycles, B) cycle-block values of ``name`` (``sigma_yy``: the yy stress)."""
    return blocks.values["sigma"][..., 1] if name == "sigma_yy" else blocks.values[name]


def series_estimate(series: NDArray[np.float64]) -> dict[str, Any]:
    """``value``, ``err`` (long-run standard error, None below 2 cycles), ``tau`` and the
    number of cycles ``n_cycles`` of a per-cycle series."""
    mean, se, tau = long_run_se(series)
    ok = math.isfinite(se)
    return {
        "value": float(mean),
        "err": float(se) if ok else None,
        "tau": float(tau) if ok else None,
        "n_cycles": int(np.size(series)),
    }


def gradient_fit(
    blocks: CycleBlocks,
    grid: SlabGrid,
    name: str,
    y_centre: float,
    half_width: float,
    *,
    values: NDArray[np.float64] | None = None,
) -> dict[str, Any]:
    """-d(name)/dy from a line fitted over ``y_centre +- half_width``, per cycle block.

    Parameters
    ----------
    blocks : cycle blocks of the window.
    grid : the slabs.
    name : ``"P"`` (Eq. 5 pressure), ``"hydrostatic"`` or ``"sigma_yy"``.
    y_centre, half_width : fit band [m].
    values : (n_cycles, B) values to fit instead of ``blocks``' ``name``.

    Returns
    -------
    dict with ``value`` (-slope, Pa/m), ``err`` (long-run standard error of the mean of
    the per-cycle slopes, Pa/m), ``tau`` (their autocorrelation time, cycles),
    ``n_cycles``, ``y_lo``, ``y_hi`` (band, m), ``n_slabs``, ``half_width`` and the
    per-cycle ``series`` (not written to forces.json); value None when the band holds
    fewer than :data:`MIN_FIT_SLABS` slabs.
    """
    sel = band_mask(grid, y_centre, half_width)
    out: dict[str, Any] = {
        "y_lo": y_centre - half_width,
        "y_hi": y_centre + half_width,
        "n_slabs": int(sel.sum()),
        "half_width": half_width,
        "value": None,
        "err": None,
        "tau": None,
        "n_cycles": blocks.n,
        "series": None,
    }
    if sel.sum() < MIN_FIT_SLABS:
        return out
    vals = block_values(blocks, name) if values is None else values
    slopes = band_slopes(vals, grid, sel)
    out.update(series_estimate(slopes))
    out["series"] = slopes
    return out


def nu_max_near(
    blocks: CycleBlocks, grid: SlabGrid, y_centre: float, D: float, d: float
) -> dict[str, Any] | None:
    """ν_max (rule: :data:`NU_MAX_RULE`) with the long-run error of its per-cycle series
    in the arg-max slab: ``value``, ``err``, ``tau``, ``n_cycles``, ``height``; None when
    undefined."""
    y = grid.centres
    sel = band_mask(grid, y_centre, D / 2 + d)
    if not sel.any():
        return None
    vals = blocks.values["nu_small_free"][:, sel]
    finite = np.isfinite(vals)
    if not finite.any():  # the intruder filled every slab of the band in every cycle
        return None
    # nanmean without its "Mean of empty slice" warning for a slab filled in every cycle
    count = finite.sum(axis=0)
    nu = np.where(count > 0, np.where(finite, vals, 0.0).sum(axis=0) / np.maximum(count, 1), np.nan)
    j = int(np.nanargmax(nu))
    col = vals[:, j]
    est = series_estimate(col[np.isfinite(col)])
    est["value"] = float(nu[j])
    est["height"] = float(y[sel][j])
    return est


def _finite(x: Any) -> TypeGuard[float]:
    return x is not None and math.isfinite(x)


def buoyancy_and_alpha(
    *,
    D: float,
    d: float,
    rho_small: float,
    m_large: float | None,
    g: float,
    U: float | None,
    U_err: float | None,
    rise_status: RiseStatus | str,
    steady: bool,
    dpdy: float | None,
    dpdy_err: float | None,
    nu_max: float | None,
    lam: float,
    nu_max_err: float | None = None,
    exponent: float,
    L: float,
    froude_range: tuple[float, float] = FROUDE_RANGE,
) -> dict[str, Any]:
    """Eq. 6, 9-11 and 8 from the measured quantities, with the status of alpha.

    Every input in SI (forces per metre of depth with disc masses and L = 1 m).
    Returns the force part of ``forces.json``: ``F_p``, ``F_p_err``, ``Fr``, ``C_D``,
    ``F_d``, ``F_d_err`` (from ``U_err`` and ``nu_max_err``), ``G``, ``net_force``,
    ``net_force_err``, ``alpha``, ``alpha_err``, ``status``,
    ``reason`` and ``warnings``. Nothing divides by zero: an undefined alpha is None
    and ``status`` says why.
    """
    if not (L > d):
        raise AnalysisError(f"cylinder_length L must exceed d = {d} m (Eq. 9 uses L - d); got {L}")
    rise_status = RiseStatus(rise_status)  # a member, or its string
    out: dict[str, Any] = {
        "F_p": None,
        "F_p_err": None,
        "Fr": None,
        "C_D": None,
        "F_d": None,
        "F_d_err": None,
        "G": None if m_large is None else -m_large * g,
        "net_force": None,
        "net_force_err": None,
        "alpha": None,
        "alpha_err": None,
        "warnings": [],
    }
    area = math.pi / 4 * D * D
    if _finite(dpdy):
        out["F_p"] = area * dpdy
        out["F_p_err"] = area * dpdy_err if _finite(dpdy_err) else None
    rose = rise_status == RiseStatus.ROSE and _finite(U) and U > 0
    # a climb of at least d with a rise window but U within 2 standard errors of 0: the
    # drag and the net force are still computed (a ratio of means over seeds needs every
    # run's F_p - |F_d|), alpha of the run is not
    climbed = rise_status.climbed and _finite(U) and U > 0
    if climbed:
        assert U is not None  # climbed: U is finite
        fr = float(froude_number(U, D, d, g))
        out["Fr"] = fr
        out["C_D"] = float(drag_coefficient(fr, lam, exponent))
        lo, hi = froude_range
        if not lo <= fr <= hi:
            out["warnings"].append(
                f"froude_out_of_range: Fr = {fr:.3g} outside [{lo:g}, {hi:g}], where Eq. 11 was "
                "fitted; C_D is an extrapolation"
            )
        if _finite(nu_max):
            fd = float(drag_force(U, D, d, rho_small, nu_max, L, lam, g=g, exponent=exponent))
            out["F_d"] = -fd
            if _finite(U_err):
                # F_d ~ U^(2 + exponent) nu_max: first-order errors of U and nu_max combined
                rel_nu = nu_max_err / nu_max if _finite(nu_max_err) and nu_max > 0 else 0.0
                out["F_d_err"] = fd * math.hypot(abs(2.0 + exponent) * U_err / U, rel_nu)

    def done(status: AlphaStatus, reason: str) -> dict[str, Any]:
        out["status"], out["reason"] = status, reason
        return out

    if m_large is None:
        return done(AlphaStatus.NO_INTRUDER, "the scene has no intruder (particles.n_large = 0)")
    if not steady:
        return done(
            AlphaStatus.NO_STEADY_WINDOW, "no steady state of at least 3 whole cycles was found"
        )
    if rise_status == RiseStatus.DID_NOT_RISE:
        return done(
            AlphaStatus.DID_NOT_RISE, "the intruder did not rise: U and the drag are undefined"
        )
    if _finite(out["F_p"]) and out["F_d"] is not None:
        out["net_force"] = out["F_p"] - abs(out["F_d"])
        errs = [e for e in (out["F_p_err"], out["F_d_err"]) if _finite(e)]
        out["net_force_err"] = math.sqrt(sum(e * e for e in errs)) if errs else None
    if rise_status == RiseStatus.RISE_NOT_SIGNIFICANT:
        return done(
            AlphaStatus.RISE_NOT_SIGNIFICANT,
            f"U = {U:.3g} +- {U_err:.2g} m/s is within 2 standard errors of 0 (rise rule); "
            "F_d and net_force are given, alpha is not",
        )
    if not rose:
        return done(
            AlphaStatus.RISE_WINDOW_TOO_SHORT
            if rise_status == RiseStatus.WINDOW_TOO_SHORT
            else AlphaStatus.DID_NOT_RISE,
            f"rise speed undefined (rise status {rise_status.value!r})",
        )
    if not _finite(out["F_p"]):
        return done(
            AlphaStatus.GRADIENT_NOT_SIGNIFICANT,
            "no pressure gradient could be fitted at the intruder",
        )
    assert dpdy is not None  # F_p is finite, so dpdy is
    if _finite(dpdy_err) and abs(dpdy) < SIGNIFICANCE * dpdy_err:
        return done(
            AlphaStatus.GRADIENT_NOT_SIGNIFICANT,
            f"dp/dy = {dpdy:.4g} +- {dpdy_err:.2g} Pa/m is within {SIGNIFICANCE:g} "
            f"standard errors of 0",
        )
    if out["F_d"] is None:
        return done(AlphaStatus.GRADIENT_NOT_SIGNIFICANT, "nu_max near the intruder is undefined")
    net = out["net_force"]
    if not net > 0:
        return done(
            AlphaStatus.NET_FORCE_NOT_POSITIVE,
            f"F_p - |F_d| = {net:.4g} N/m <= 0: Eq. 8 gives no alpha",
        )
    alpha = m_large * g / net
    out["alpha"] = alpha
    # delta method: alpha = m g / net, so se(alpha) = alpha se(net) / net
    out["alpha_err"] = alpha * out["net_force_err"] / net if out["net_force_err"] else None
    return done(AlphaStatus.OK, "alpha defined")


def intruder_height(
    y: NDArray[np.float64], cycle: NDArray[np.int64], cycles: NDArray[np.int64]
) -> tuple[float, float]:
    """Mean and spread (std) of the intruder height over the samples of ``cycles`` [m]."""
    sel = np.isin(cycle, cycles)
    ys = y[sel]
    return float(ys.mean()), float(ys.std())
