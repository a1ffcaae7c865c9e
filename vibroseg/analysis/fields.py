"""Campbell's stress coarse-grained on a 2D grid of cells, and per-particle contact stress.

The 2D counterpart of the slab profile (:mod:`vibroseg.analysis.stress`,
:mod:`vibroseg.analysis.profile`), with the same definitions, cell by cell instead of
slab by slab:

- **Streaming** (pooled, Campbell): tau_s = (1/A) <sum m u' (x) u'> over the particles
  whose *centres* lie in the cell, u' = v - <v>, <v> the cell's mass-weighted mean
  velocity over the whole window (cell and time together), averaged over the samples.
- **Collisional**: tau_c = (1/A) <sum f (x) b> over contacts, each shared between the
  cells its branch segment (x_i to x_i - b; walls: centre to contact point) crosses, in
  proportion to the length inside each. The share is measured on
  :data:`SEGMENT_POINTS` equally spaced points of the segment (the midpoints of equal
  pieces), so a segment's shares sum to one exactly and each is within 1/16 of its
  exact length fraction.
- **Solid fraction**: the disc area inside the cell over the cell area, each disc
  represented by area-weighted points spread uniformly over it (a sunflower pattern,
  at least :data:`DISC_POINTS_PER_CELL` per cell area the disc covers and never fewer
  than :data:`DISC_POINTS_MIN`), so the areas of a disc sum to pi r^2 exactly.
- **Pressure** P = 1/2 (sigma_xx + sigma_yy) of tau_s + tau_c, compressive positive [Pa];
  **granular temperature** T = (tau_s,xx + tau_s,yy) / (2 rho_bulk) [m^2/s^2], the mean
  square fluctuation velocity per degree of freedom of the cell's particles.

Cells are fixed in the lab frame: rows from ``y0 = -A`` (the floor's lowest position)
with the slab grid's rule, columns across the width from x = 0 (periodic in x when the
box is: wrapped segments and discs are shared across the seam).

Per particle, :func:`particle_contact_stress` gives sigma_i = (1 / (pi r_i^2)) sum_c w_c
f_c (x) b_c over the contacts of i, w = 1/2 for a pair (each partner gets half of the
pair's f (x) b) and 1 for a wall: summed over particles, sigma_i pi r_i^2 is the bed's
collisional sum, the numerator of tau_c.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vibroseg.analysis.slabs import SlabGrid
from vibroseg.analysis.stress import COMPONENTS, contact_sample_index
from vibroseg.constants import KIND_LARGE
from vibroseg.errors import AnalysisError

#: Points per branch segment for its share between cells.
SEGMENT_POINTS = 16
#: Points per cell area covered by a disc, and the fewest points per disc.
DISC_POINTS_PER_CELL = 24
DISC_POINTS_MIN = 24
#: Samples per chunk in the contact loop (bounds memory: chunk x contacts x points).
CHUNK_SAMPLES = 64


def _fb(f: NDArray, b: NDArray) -> NDArray[np.float64]:
    """(M, 3) symmetric (xx, yy, xy) components of f (x) b."""
    return np.stack(
        [f[:, 0] * b[:, 0], f[:, 1] * b[:, 1], 0.5 * (f[:, 0] * b[:, 1] + f[:, 1] * b[:, 0])],
        axis=-1,
    )


def particle_contact_stress(samples: dict[str, NDArray], s: int) -> NDArray[np.float64]:
    """(N, 3) contact stress of each particle at sample ``s``, (xx, yy, xy) [Pa],
    compressive positive (module docstring)."""
    lo, hi = int(samples["c_ptr"][s]), int(samples["c_ptr"][s + 1])
    ci, cj = samples["c_i"][lo:hi], samples["c_j"][lo:hi]
    fb = _fb(samples["c_f"][lo:hi], samples["c_b"][lo:hi])
    n = samples["radius"].size
    pair = cj >= 0
    w = np.where(pair, 0.5, 1.0)[:, None] * fb
    out = np.zeros((n, 3))
    for c in range(3):
        out[:, c] = np.bincount(ci, weights=w[:, c], minlength=n)[:n]
        out[:, c] += np.bincount(cj[pair], weights=w[pair, c], minlength=n)[:n]
    return out / (np.pi * samples["radius"] ** 2)[:, None]


@dataclass(frozen=True, slots=True)
class CellGrid:
    """``nx`` x ``ny`` square cells of side ``h`` [m]: columns from x = 0 across
    ``width``, rows from ``y0`` up; periodic in x when ``periodic``."""

    y0: float
    h: float
    nx: int
    ny: int
    width: float
    periodic: bool

    @classmethod
    def covering(cls, y0: float, top: float, h: float, width: float, periodic: bool) -> CellGrid:
        rows = SlabGrid.covering(y0, top, h, width)  # same rule and checks as the slabs
        nx = max(1, round(width / h))
        return cls(float(y0), float(h), nx, rows.n, float(width), bool(periodic))

    @property
    def hx(self) -> float:
        """Column width [m] (the width divided into whole columns)."""
        return self.width / self.nx

    @property
    def area(self) -> float:
        return self.hx * self.h

    @property
    def x_edges(self) -> NDArray[np.float64]:
        return self.hx * np.arange(self.nx + 1, dtype=np.float64)

    @property
    def y_edges(self) -> NDArray[np.float64]:
        return self.y0 + self.h * np.arange(self.ny + 1)

    def flat_index(self, x: NDArray, y: NDArray) -> NDArray[np.int64]:
        """Cell of each point (row-major: row * nx + column); x wrapped when periodic,
        points outside clipped into the edge cells."""
        x = np.mod(x, self.width) if self.periodic else x
        i = np.clip(np.floor(x / self.hx).astype(np.int64), 0, self.nx - 1)
        j = np.clip(np.floor((y - self.y0) / self.h).astype(np.int64), 0, self.ny - 1)
        return j * self.nx + i


def _sunflower(n: int) -> NDArray[np.float64]:
    """(n, 2) points spread uniformly over the unit disc (Vogel's spiral)."""
    k = np.arange(n) + 0.5
    rad = np.sqrt(k / n)
    theta = k * math.pi * (3.0 - math.sqrt(5.0))
    return np.column_stack([rad * np.cos(theta), rad * np.sin(theta)])


@dataclass(frozen=True, slots=True)
class FieldMap:
    """Time-averaged fields on a :class:`CellGrid`, each (ny, nx), row 0 at the bottom.

    ``nu`` solid fraction [-]; ``rho_bulk`` [kg/m^3]; ``tau_s``, ``tau_c`` (ny, nx, 3)
    (xx, yy, xy) [Pa]; ``P_s``, ``P_c``, ``P`` [Pa]; ``T`` granular temperature
    [m^2/s^2] (NaN in cells no particle centre visited); ``vx``, ``vy`` mean velocity
    [m/s]; ``n_samples`` averaged over, window ``t_start``..``t_end`` [s].
    """

    grid: CellGrid
    nu: NDArray[np.float64]
    rho_bulk: NDArray[np.float64]
    tau_s: NDArray[np.float64]
    tau_c: NDArray[np.float64]
    T: NDArray[np.float64]
    vx: NDArray[np.float64]
    vy: NDArray[np.float64]
    n_samples: int
    t_start: float
    t_end: float

    @property
    def P_s(self) -> NDArray[np.float64]:
        return 0.5 * (self.tau_s[..., 0] + self.tau_s[..., 1])

    @property
    def P_c(self) -> NDArray[np.float64]:
        return 0.5 * (self.tau_c[..., 0] + self.tau_c[..., 1])

    @property
    def P(self) -> NDArray[np.float64]:
        return self.P_s + self.P_c

    def arrays(self) -> dict[str, NDArray]:
        """Every field and the cell edges, for ``fields.npz``."""
        out = {
            "x_edges": self.grid.x_edges,
            "y_edges": self.grid.y_edges,
            "nu": self.nu,
            "rho_bulk": self.rho_bulk,
            "T": self.T,
            "P": self.P,
            "P_s": self.P_s,
            "P_c": self.P_c,
            "vx": self.vx,
            "vy": self.vy,
        }
        for c, comp in enumerate(COMPONENTS):
            out[f"tau_s_{comp}"] = self.tau_s[..., c]
            out[f"tau_c_{comp}"] = self.tau_c[..., c]
        return out


def field_map(samples: dict[str, NDArray], grid: CellGrid, use: NDArray[np.int64]) -> FieldMap:
    """The fields averaged over the samples ``use`` (indices into ``samples``).

    Parameters
    ----------
    samples : the arrays of ``samples.npz``.
    grid : the cells.
    use : the samples of the window (whole vibration cycles, so the floor's phase
        does not bias the mean).
    """
    use = np.asarray(use, dtype=np.int64)
    if use.size == 0:
        raise AnalysisError("the averaging window holds no sample")
    C, S = grid.nx * grid.ny, use.size
    x, v, m, r = samples["x"][use], samples["v"][use], samples["mass"], samples["radius"]
    N = m.size
    cell = grid.flat_index(x[..., 0], x[..., 1]).ravel()
    mm = np.broadcast_to(m, (S, N)).ravel()
    vx, vy = v[..., 0].ravel(), v[..., 1].ravel()

    def binned(w: NDArray) -> NDArray[np.float64]:
        # numpy's stubs type bincount as intp; with weights it is float64
        return np.bincount(cell, weights=w, minlength=C)[:C]  # type: ignore[return-value]

    mass, px, py = binned(mm), binned(mm * vx), binned(mm * vy)
    kin = np.stack([binned(mm * vx * vx), binned(mm * vy * vy), binned(mm * vx * vy)], axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ux = np.where(mass > 0, px / mass, 0.0)
        uy = np.where(mass > 0, py / mass, 0.0)
    # pooled fluctuations: sum m (v - u)(v - u) = sum m v v - M u u per cell
    stream = kin - np.stack([mass * ux * ux, mass * uy * uy, mass * ux * uy], axis=-1)

    area = _disc_area(x, r, grid)
    coll = _collisional(samples, use, grid)
    A = grid.area
    tau_s = stream / S / A
    rho = mass / S / A
    with np.errstate(invalid="ignore", divide="ignore"):
        T = np.where(mass > 0, 0.5 * (tau_s[:, 0] + tau_s[:, 1]) / rho, np.nan)
    shape = (grid.ny, grid.nx)
    t = samples["t"][use]
    return FieldMap(
        grid=grid,
        nu=(area / S / A).reshape(shape),
        rho_bulk=rho.reshape(shape),
        tau_s=tau_s.reshape(*shape, 3),
        tau_c=(coll / S / A).reshape(*shape, 3),
        T=T.reshape(shape),
        vx=ux.reshape(shape),
        vy=uy.reshape(shape),
        n_samples=int(S),
        t_start=float(t.min()),
        t_end=float(t.max()),
    )


def _disc_area(x: NDArray, r: NDArray, grid: CellGrid) -> NDArray[np.float64]:
    """(C,) disc area summed over the samples of ``x`` (S, N, 2) per cell [m^2]."""
    C = grid.nx * grid.ny
    out = np.zeros(C)
    # discs of one radius share one point pattern
    for radius in np.unique(r):
        who = np.flatnonzero(r == radius)
        n_pts = max(
            DISC_POINTS_MIN, math.ceil(DISC_POINTS_PER_CELL * np.pi * radius**2 / grid.area)
        )
        pts = radius * _sunflower(n_pts)
        px = (x[:, who, 0][..., None] + pts[:, 0]).ravel()
        py = (x[:, who, 1][..., None] + pts[:, 1]).ravel()
        weight = np.pi * radius**2 / n_pts
        out += weight * np.bincount(grid.flat_index(px, py), minlength=C)[:C]
    return out


def _collisional(samples: dict[str, NDArray], use: NDArray, grid: CellGrid) -> NDArray:
    """(C, 3) shared sums of f (x) b over the contacts of the samples ``use``."""
    C = grid.nx * grid.ny
    out = np.zeros((C, 3))
    ptr = samples["c_ptr"]
    frac = (np.arange(SEGMENT_POINTS) + 0.5) / SEGMENT_POINTS
    sample_of = contact_sample_index(ptr)
    for lo in range(0, use.size, CHUNK_SAMPLES):
        chunk = use[lo : lo + CHUNK_SAMPLES]
        rows = np.concatenate([np.arange(ptr[s], ptr[s + 1]) for s in chunk])
        if rows.size == 0:
            continue
        sample = sample_of[rows]
        ci = samples["c_i"][rows]
        f, b = samples["c_f"][rows], samples["c_b"][rows]
        xi = samples["x"][sample, ci]
        # points from x_i (frac 0) towards x_i - b (frac 1)
        px = (xi[:, 0, None] - frac * b[:, 0, None]).ravel()
        py = (xi[:, 1, None] - frac * b[:, 1, None]).ravel()
        where = grid.flat_index(px, py)
        fb = np.repeat(_fb(f, b) / SEGMENT_POINTS, SEGMENT_POINTS, axis=0)
        for c in range(3):
            out[:, c] += np.bincount(where, weights=fb[:, c], minlength=C)[:C]
    return out


#: Cycles per point of the intruder's mean path (about 0.17 s at the paper's 29.85 Hz).
PATH_CYCLES = 5


def intruder_path(samples: dict[str, NDArray], use: NDArray, period: float, width: float):
    """The intruder's mean path over the samples ``use``: (t, x, y) [s, m], one point
    per :data:`PATH_CYCLES` vibration cycles, x unwrapped across a periodic seam before
    averaging and wrapped back; None when the scene has no intruder."""
    kind = samples["kind"]
    if not (kind == KIND_LARGE).any():
        return None
    t = samples["t"][use]
    x = np.unwrap(samples["x"][use, 0, 0], period=width)
    y = samples["x"][use, 0, 1]
    cyc = np.floor(t / (PATH_CYCLES * period) + 1e-6).astype(np.int64)
    _, inv = np.unique(cyc, return_inverse=True)
    n = np.bincount(inv).astype(float)
    tm = np.bincount(inv, weights=t) / n
    xm = np.bincount(inv, weights=x) / n
    ym = np.bincount(inv, weights=y) / n
    return tm, np.mod(xm, width), ym
