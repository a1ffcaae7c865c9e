"""The conventions behind forces.json, as sentences (written into it by ``analyze``)."""

from __future__ import annotations

from vibroseg.analysis import forces as fz
from vibroseg.analysis.steady import FORCE_WINDOW_RULE_TEXT
from vibroseg.records import ForceTerms, ProfileSection, RunInfo, Windows


def conventions(
    run: RunInfo, windows: Windows, profile: ProfileSection, forces: ForceTerms
) -> dict[str, str]:
    """Every convention behind the record's sections, as sentences (forces.json
    ``conventions``)."""
    return {
        "frame": "lab frame; the floor oscillates about y = 0 between -A and +A; slabs "
        "from y = -A up",
        "up_positive": "forces are positive upwards: F_p > 0 buoys, F_d < 0 opposes the "
        "rise, G = -m g",
        "dpdy_sign": "dpdy is the magnitude of the downward increase of the pressure, -dP/dy > 0",
        "eq6": "F_p = (pi/4) D^2 dpdy with the intruder DIAMETER D (the paper's 'radius' "
        "read as diameter)",
        "eq8": "alpha = m g / (F_p - |F_d|) from alpha F_p + alpha F_d + G = 0",
        "mass_model": f"intruder mass from the run's samples ({run.mass_model} "
        "masses: per metre of "
        "depth for discs)",
        "L": f"L = {forces.L} m: forces per metre of depth in 2D",
        "slab_membership": "streaming stress and bulk density by particle centre; "
        "collisional stress by the "
        "share of each branch segment in the slab; solid fraction by exact disc-slab overlap area",
        "streaming_mean": f"{profile.streaming_mean} (pooled: mean velocity of the slab "
        "over the whole "
        "window; per-sample: instantaneous slab mean, does not satisfy the sum rule)",
        "averaging": "means over whole vibration cycles; standard errors of the mean of the "
        "per-cycle series, valid under autocorrelation (errors.method)",
        "steady_state": windows.steady_state.rule,
        "force_window": FORCE_WINDOW_RULE_TEXT[windows.force_window_rule],
        "dpdy_fit": "least-squares line through the slab values within +-W of the "
        "intruder's mean height in "
        "the force window (W = D/2 + d unless dpdy_half_width), fitted per cycle block",
        "nu_max": fz.NU_MAX_RULE,
        "froude_range": "Eq. 11 taken as calibrated for Fr in froude_range; outside, a warning",
    }
