"""How the paper's own Table 2 was computed: Eq. 6-11 inverted on its seven rows.

Table 2 gives, at seven k, the measured rise speed v and the alpha_r the paper
computed from its simulation with Eq. 8. With disc masses (G = rho_I g pi D^2/4),
Eq. 6 with the diameter, and Eq. 9-11 with lambda = 0.18, D + d and U = v, each row is

    G / alpha_r = (pi D^2 / 4) P' - c h(v, k),   h = 1/2 C_D(v) v^2 (D + d),

linear in two unknowns: the pressure gradient P' = dp/dy and c = rho nu_max (L - d).
If the paper measured a local gradient at each k, no single (P', c) would fit all seven
rows; :func:`invert_table2` finds that one does, to a fraction of a percent, and that the
other readings of the paper's ambiguities do not (docs/paper-reading.md).

:func:`alpha_paper_reading` then computes alpha from a rise speed as the paper's
numbers imply it did, so a user can reproduce Table 2 from its v column and see what
the same reading makes of our own runs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from vibroseg import paper
from vibroseg.analysis.drag import drag_coefficient
from vibroseg.constants import GRAVITY
from vibroseg.stats import ResultMixin

D_SMALL = paper.TABLE1["d_small"][0]
RHO_SMALL = paper.TABLE1["density_small"][0]
RHO_LARGE = paper.TABLE1["density_large"][0]


@dataclass(frozen=True, slots=True)
class Reading:
    """One reading of Eq. 6-11: the intruder's weight and the drag's length and speed."""

    name: str
    weight: Callable[[np.ndarray], np.ndarray]  # G(D) [N per m]
    span: Callable[[np.ndarray], np.ndarray]  # the length in Eq. 9 and in Fr [m]


def _disc_weight(D: np.ndarray) -> np.ndarray:
    return RHO_LARGE * GRAVITY * np.pi * D**2 / 4


def _sphere_weight(D: np.ndarray) -> np.ndarray:
    return RHO_LARGE * GRAVITY * np.pi * D**3 / 6


#: The readings compared; the first is the one that fits.
READINGS = (
    Reading("disc masses, D + d (ours)", _disc_weight, lambda D: D + D_SMALL),
    Reading("sphere masses, D + d", _sphere_weight, lambda D: D + D_SMALL),
    Reading("disc masses, D alone", _disc_weight, lambda D: D),
    Reading("sphere masses, D alone", _sphere_weight, lambda D: D),
)


@dataclass(frozen=True, slots=True, kw_only=True)
class Table2Inversion(ResultMixin):
    """Least-squares (P', c) of one reading over Table 2's rows.

    ``dpdy`` [Pa/m] is the one gradient the rows imply, ``c`` = rho nu_max (L - d)
    [kg/m^2], ``nu_max_L`` = c / rho_small [m] (nu_max (L - d)); ``max_rel_misfit``
    is the largest |alpha_fitted / alpha_r - 1| over the rows; ``rows`` has k, v,
    alpha_r and the alpha the fitted (P', c) give back.
    """

    reading: str
    dpdy: float
    c: float
    nu_max_L: float
    dpdy_over_rho_s_g: float
    max_rel_misfit: float
    rows: pd.DataFrame


def _drag_shape(v: np.ndarray, span: np.ndarray) -> np.ndarray:
    """h = 1/2 C_D v^2 span with C_D from Eq. 10-11 at the paper's lambda [m^3/s^2]."""
    fr = v / np.sqrt(GRAVITY * span)  # Eq. 10 with the reading's length
    cd = drag_coefficient(fr, paper.LAMBDA, paper.CD_FROUDE_EXPONENT)
    return 0.5 * cd * v**2 * span


def invert_table2(reading: Reading = READINGS[0]) -> Table2Inversion:
    """Solve Table 2's seven rows for one (P', c) under ``reading`` (module docstring)."""
    t = paper.table2()
    k, v, ar = (t[c].to_numpy(float) for c in ("k", "v_m_per_s", "alpha_r"))
    D = k * D_SMALL
    h = _drag_shape(v, reading.span(D))
    A = np.column_stack([np.pi * D**2 / 4, -h])
    (dpdy, c), *_ = np.linalg.lstsq(A, reading.weight(D) / ar, rcond=None)
    back = reading.weight(D) / (A @ np.array([dpdy, c]))
    rows = pd.DataFrame({"k": k, "v": v, "alpha_r": ar, "alpha_back": back})
    return Table2Inversion(
        reading=reading.name,
        dpdy=float(dpdy),
        c=float(c),
        nu_max_L=float(c / RHO_SMALL),
        dpdy_over_rho_s_g=float(dpdy / (RHO_SMALL * GRAVITY)),
        max_rel_misfit=float(np.max(np.abs(back / ar - 1.0))),
        rows=rows,
    )


def alpha_paper_reading(
    k: ArrayLike, U: ArrayLike, inversion: Table2Inversion | None = None
) -> np.ndarray:
    """alpha from a rise speed U [m/s] at size ratio k as Table 2 implies the paper
    computed it: one constant gradient P' and one nu_max (L - d) for every k (from
    :func:`invert_table2`), Eq. 8-11 at lambda = 0.18, disc masses. NaN where the
    net force is not positive."""
    inv = inversion or invert_table2()
    kk, uu = np.broadcast_arrays(np.asarray(k, float), np.asarray(U, float))
    D = kk * D_SMALL
    with np.errstate(invalid="ignore", divide="ignore"):
        net = np.pi * D**2 / 4 * inv.dpdy - inv.c * _drag_shape(uu, D + D_SMALL)
        return np.where(net > 0, _disc_weight(D) / net, math.nan)


def readings_table() -> pd.DataFrame:
    """Every reading of :data:`READINGS` with its fitted (P', nu_max (L - d)) and misfit."""
    rows = []
    for r in READINGS:
        inv = invert_table2(r)
        rows.append(
            {
                "reading": r.name,
                "dpdy_Pa_per_m": inv.dpdy,
                "nu_max_L_m": inv.nu_max_L,
                "dpdy_over_rho_s_g": inv.dpdy_over_rho_s_g,
                "max_rel_misfit": inv.max_rel_misfit,
            }
        )
    return pd.DataFrame(rows)


def paper_reading_markdown(
    inv: Table2Inversion, readings: pd.DataFrame, command: str = "vibroseg paper-reading"
) -> str:
    """The inversion as a Markdown page; every number comes from ``inv`` and ``readings``;
    ``command``, the command that writes the page, is its first line after the title."""
    half = inv.dpdy / 2
    lines = [
        "# How the paper computed Table 2: the inversion",
        "",
        f"Regenerate: `{command}`; every number below is computed from the paper's",
        f"Table 2 ({paper.TABLE2_SOURCE}) and Eq. 6-11; see docs/paper-reading.md.",
        "",
        "Each row of Table 2 gives G / alpha_r = (pi D^2/4) P' - c h(v, k), with",
        "h = 1/2 C_D(v) v^2 (D + d) and lambda = 0.18; a least-squares solve over the seven",
        "rows for the two unknowns gives",
        "",
        f"- P' = dp/dy = {inv.dpdy:.4g} Pa/m = {inv.dpdy_over_rho_s_g:.3f} rho_s g,",
        f"- nu_max (L - d) = {inv.nu_max_L:.3f} m,",
        f"- and these give back every alpha_r to {inv.max_rel_misfit:.2%}:",
        "",
        "| k | v (m/s) | alpha_r (paper) | alpha from the fitted (P', c) |",
        "|---|---|---|---|",
    ]
    for r in inv.rows.itertuples():
        lines.append(f"| {r.k:g} | {r.v:.4f} | {r.alpha_r:.4f} | {r.alpha_back:.4f} |")
    lines += [
        "",
        "Other readings of the paper's ambiguities, solved the same way:",
        "",
        "| reading | P' (Pa/m) | nu_max (L - d) (m) | P' / (rho_s g) | largest misfit |",
        "|---|---|---|---|---|",
    ]
    for r in readings.itertuples():
        lines.append(
            f"| {r.reading} | {r.dpdy_Pa_per_m:.4g} | {r.nu_max_L_m:.3f} | "
            f"{r.dpdy_over_rho_s_g:.3f} | {r.max_rel_misfit:.1%} |"
        )
    lines += [
        "",
        "What it implies: one constant gradient served every k, and it exceeds rho_s g, more",
        "than any bed of these discs can carry (its hydrostatic gradient is rho_bulk g <",
        f"rho_s g). Half of it, {half:.4g} Pa/m, is what a pressure P = tau_xx + tau_yy",
        "without Eq. 5's 1/2 (or each contact counted twice) would turn a local gradient",
        "of that size into.",
    ]
    return "\n".join(lines) + "\n"
