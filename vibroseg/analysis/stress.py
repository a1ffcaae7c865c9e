"""Per-sample slab sums: mass, momentum, kinetic and collisional stress.

Everything here is a *sum* over one sample and one slab (not yet divided by the
slab area or averaged in time), so that cycle blocks and any averaging window can
be formed afterwards by adding (``vibroseg.analysis.profile``). Tensor components
are stored in the order (xx, yy, xy). Units: with disc masses, mass is kg per metre
of depth, forces N per metre, and ``f b`` sums N m per metre (divided by a slab
area in m^2 per metre they give Pa).

- Kinetic sums (streaming): particles are counted in the slab of their **centre**.
- Collisional sums: ``f (x) b`` of each contact, shared between the slabs its branch
  segment crosses (from ``x_i`` to ``x_i - b``) in proportion to the length inside
  each (:func:`vibroseg.analysis.slabs.segment_shares`). Wall contacts are the same
  with the segment from the centre to the contact point. The xy component is the
  symmetric part, 1/2 (f_x b_y + f_y b_x); frictionless contacts are central, so
  f (x) b is symmetric anyway.
- Solid area: each disc's area is shared exactly between the slabs it overlaps.
- Mass above: the slab-average over the slab's planes of the mass whose centres lie
  above the plane (the hydrostatic reference of the sum rule).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vibroseg.analysis.slabs import SlabGrid, disc_shares, fraction_of_slab_below, segment_shares
from vibroseg.constants import KIND_LARGE

#: Components of the stored 2D tensors, in order.
COMPONENTS = ("xx", "yy", "xy")


@dataclass(frozen=True, slots=True)
class SlabSums:
    """Sums over each sample (axis 0) and slab (axis 1).

    Attributes
    ----------
    mass : (S, B) mass of the particles centred in the slab [kg/m].
    momentum : (S, B, 2) their momentum [kg m/s per m].
    kinetic : (S, B, 3) sum of m v (x) v [N m per m], no mean removed.
    kinetic_per_sample : (S, B, 3) sum of m u' (x) u' with u' = v - V, V the
        slab's instantaneous mass-weighted mean velocity [N m per m].
    collisional : (S, B, 3) shared sum of f (x) b, pairs and walls [N m per m].
    area_small, area_large : (S, B) disc area of the small particles and of the
        intruder inside the slab [m^2 per m].
    mass_above : (S, B) slab-averaged mass centred above the planes of the slab [kg/m].
    """

    mass: NDArray[np.float64]
    momentum: NDArray[np.float64]
    kinetic: NDArray[np.float64]
    kinetic_per_sample: NDArray[np.float64]
    collisional: NDArray[np.float64]
    area_small: NDArray[np.float64]
    area_large: NDArray[np.float64]
    mass_above: NDArray[np.float64]


def _tensor(ax, ay, bx, by) -> NDArray[np.float64]:
    """(…, 3) symmetric components (xx, yy, xy) of a (x) b."""
    return np.stack([ax * bx, ay * by, 0.5 * (ax * by + ay * bx)], axis=-1)


def _bin(flat: NDArray[np.int64], weights: NDArray[np.float64], size: int) -> NDArray[np.float64]:
    # numpy's stubs type bincount as intp; with weights it is float64
    return np.bincount(flat, weights=weights, minlength=size)[:size]  # type: ignore[return-value]


def contact_sample_index(c_ptr: NDArray[np.int64]) -> NDArray[np.int64]:
    """Sample of each contact row, from the CSR pointer ``c_ptr``."""
    return np.repeat(np.arange(c_ptr.size - 1), np.diff(c_ptr))


def collisional_sums(samples: dict[str, NDArray], grid: SlabGrid, *, walls: bool = True):
    """(S, B, 3) shared sums of f (x) b per sample and slab [N m per m].

    Parameters
    ----------
    samples : the arrays of ``samples.npz``.
    grid : the slabs.
    walls : include wall contacts (partner < 0); pairs only when False.
    """
    S, B = samples["t"].size, grid.n
    s = contact_sample_index(samples["c_ptr"])
    ci, cj = samples["c_i"], samples["c_j"]
    f, b = samples["c_f"], samples["c_b"]
    if not walls:
        keep = cj >= 0
        s, ci, f, b = s[keep], ci[keep], f[keep], b[keep]
    y_i = samples["x"][s, ci, 1]
    row, slab, w = segment_shares(y_i, y_i - b[:, 1], grid)
    fb = _tensor(f[:, 0], f[:, 1], b[:, 0], b[:, 1])
    flat = s[row] * B + slab
    out = np.empty((S, B, 3))
    for c in range(3):
        out[:, :, c] = _bin(flat, w * fb[row, c], S * B).reshape(S, B)
    return out


def box_sums(samples: dict[str, NDArray]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Whole-box sums per sample, for the check against the engine's own stress.

    Returns
    -------
    pair_fb : (S, 3) sum over pair contacts (not walls) of f (x) b [N m per m].
    kinetic : (S, 3) sum over particles of m v (x) v [N m per m].
    The engine's ``engine_stress`` columns are minus these (LAMMPS' sign).
    """
    S = samples["t"].size
    s = contact_sample_index(samples["c_ptr"])
    pair = samples["c_j"] >= 0
    f, b = samples["c_f"][pair], samples["c_b"][pair]
    fb = _tensor(f[:, 0], f[:, 1], b[:, 0], b[:, 1])
    pair_fb = np.stack([_bin(s[pair], fb[:, c], S) for c in range(3)], axis=1)
    v, m = samples["v"], samples["mass"]
    kin = _tensor(v[..., 0], v[..., 1], v[..., 0], v[..., 1]) * m[None, :, None]
    return pair_fb, kin.sum(axis=1)


def slab_sums(samples: dict[str, NDArray], grid: SlabGrid) -> SlabSums:
    """Every per-sample slab sum the profile needs (see :class:`SlabSums`)."""
    x, v, m, r = samples["x"], samples["v"], samples["mass"], samples["radius"]
    S, N = x.shape[:2]
    B = grid.n
    y = x[..., 1]
    k = grid.index(y)
    flat = (np.arange(S)[:, None] * B + k).ravel()
    mm = np.broadcast_to(m, (S, N)).ravel()
    vx, vy = v[..., 0].ravel(), v[..., 1].ravel()

    def binned(wts):
        return _bin(flat, wts, S * B).reshape(S, B)

    mass = binned(mm)
    momentum = np.stack([binned(mm * vx), binned(mm * vy)], axis=-1)
    kinetic = np.stack([binned(mm * vx * vx), binned(mm * vy * vy), binned(mm * vx * vy)], axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        vmean = np.where(mass[..., None] > 0, momentum / mass[..., None], 0.0)
    kinetic_ps = kinetic - _tensor(momentum[..., 0], momentum[..., 1], vmean[..., 0], vmean[..., 1])

    large = samples["kind"] == KIND_LARGE
    rr = np.broadcast_to(r, (S, N)).ravel()
    is_large = np.broadcast_to(large, (S, N)).ravel()
    row, slab, area = disc_shares(y.ravel(), rr, grid)
    sflat = (row // N) * B + slab
    area_large = _bin(sflat, np.where(is_large[row], area, 0.0), S * B).reshape(S, B)
    area_small = _bin(sflat, np.where(is_large[row], 0.0, area), S * B).reshape(S, B)

    _, frac = fraction_of_slab_below(y.ravel(), grid)
    partial = _bin(flat, mm * frac, S * B).reshape(S, B)
    # mass centred in slabs strictly above slab k: reverse cumulative sum, own slab excluded
    above = np.cumsum(mass[:, ::-1], axis=1)[:, ::-1] - mass
    mass_above = above + partial
    return SlabSums(
        mass=mass,
        momentum=momentum,
        kinetic=kinetic,
        kinetic_per_sample=kinetic_ps,
        collisional=collisional_sums(samples, grid),
        area_small=area_small,
        area_large=area_large,
        mass_above=mass_above,
    )
