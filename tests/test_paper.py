"""The paper's numbers embedded in vibroseg.paper: against ../shared/reference (when
present) and against each other."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from vibroseg import paper
from vibroseg.paper import EQ12 as PAPER_EQ12
from vibroseg.paper import TABLE2 as PAPER_TABLE2
from vibroseg.paper import eq12
from vibroseg.scene.model import Scene


def _reference(shared_dir: Path, name: str) -> pd.DataFrame:
    return pd.read_csv(shared_dir / "reference" / name, comment="#")


def test_embedded_constants_match_shared(shared_dir) -> None:
    """The embedded numbers are the reference CSVs, digit for digit."""
    c = _reference(shared_dir, "paper_eq12.csv").set_index("name")["value"].to_dict()
    assert c == PAPER_EQ12
    table = _reference(shared_dir, "paper_table2.csv")[list(paper.TABLE2_COLUMNS)]
    assert np.array_equal(table.to_numpy(), np.array(PAPER_TABLE2))
    assert np.array_equal(paper.table2().to_numpy(), np.array(PAPER_TABLE2))


def test_table1_matches_shared(shared_dir) -> None:
    t1 = _reference(shared_dir, "paper_table1.csv")
    assert {
        r.parameter: (r.value, r.unit if isinstance(r.unit, str) else "") for r in t1.itertuples()
    } == {k: (float(v), u) for k, (v, u) in paper.TABLE1.items()}


def test_sources_cite_the_paper_by_title() -> None:
    assert paper.PAPER_TITLE in paper.EQ12_SOURCE and "Table 2" in paper.TABLE2_SOURCE


def test_eq12_reproduces_table2_predictions() -> None:
    """alpha_p of Table 2 is Eq. 12 at its k (to the 4 printed decimals)."""
    t = np.array(PAPER_TABLE2)
    assert eq12(t[:, 0]) == pytest.approx(t[:, 2], abs=5e-5)
    assert eq12([7.77, 9.0]) == pytest.approx([1.0, 1.0])
    assert np.isnan(eq12(3.0))


# The tests above that read ../shared skip on a machine without it; these check the same
# embedded numbers without it: against the paper's digits as printed (copied here a second
# time, by hand, so a slip in one copy shows), against each other, and against the scene.

#: Eq. 11-12 as printed in the paper.
PRINTED_EQ12 = {
    "slope": 0.0504,
    "intercept": 0.6083,
    "k_min": 3.5,
    "k_break": 7.77,
    "lambda": 0.18,
    "cd_froude_exponent": -1.882,
}
#: Table 2 as printed: k, v [m/s], alpha_p, alpha_r, s_alpha.
PRINTED_TABLE2 = [
    (3.8, 0.0038, 0.7998, 0.7433, 0.0759),
    (4.3, 0.0116, 0.8250, 0.8594, 0.0400),
    (4.8, 0.0124, 0.8502, 0.7964, 0.0674),
    (5.3, 0.0212, 0.8754, 0.8391, 0.0432),
    (5.8, 0.0397, 0.9006, 0.9214, 0.0225),
    (6.3, 0.0315, 0.9258, 0.8164, 0.1339),
    (6.8, 0.0518, 0.9510, 0.8784, 0.0826),
]


def test_embedded_constants_are_the_printed_ones() -> None:
    assert PAPER_EQ12 == PRINTED_EQ12
    assert paper.LAMBDA == 0.18 and paper.CD_FROUDE_EXPONENT == -1.882
    assert [tuple(r) for r in PAPER_TABLE2] == PRINTED_TABLE2
    assert list(paper.table2().columns) == list(paper.TABLE2_COLUMNS)
    assert paper.table2().to_numpy().tolist() == [list(r) for r in PRINTED_TABLE2]


def test_table2_is_consistent_with_itself() -> None:
    # s_alpha = |alpha_p - alpha_r| / alpha_r, to the 4 printed decimals (half a unit of
    # the last digit of s_alpha, plus what the rounding of alpha_p and alpha_r moves it)
    t = np.array(PAPER_TABLE2)
    s = np.abs(t[:, 2] - t[:, 3]) / t[:, 3]
    assert s == pytest.approx(t[:, 4], abs=5e-5 + 1e-4 / t[:, 3].min())
    # the k's are Table 2's held-out grid, 0.5 apart, inside Eq. 12's sloped piece
    assert np.diff(t[:, 0]) == pytest.approx(np.full(6, 0.5))
    assert (t[:, 0] >= PAPER_EQ12["k_min"]).all() and (t[:, 0] < PAPER_EQ12["k_break"]).all()


def test_eq12_pieces_meet_at_the_breakpoint() -> None:
    # slope * 7.77 + intercept = 0.99991: the two pieces meet to the printed digits
    c = PAPER_EQ12
    assert c["slope"] * c["k_break"] + c["intercept"] == pytest.approx(1.0, abs=1e-4)
    assert eq12(c["k_break"] - 1e-9) == pytest.approx(1.0, abs=1e-4)
    assert eq12(c["k_min"]) == pytest.approx(c["slope"] * 3.5 + c["intercept"], rel=1e-12)
    assert np.isnan(eq12(c["k_min"] - 1e-9))


def test_table1_is_printed_as_the_paper_gives_it() -> None:
    printed = {
        "box_width": 0.2,
        "box_height": 0.6,
        "n_large": 1,
        "n_small": 300,
        "d_small": 0.01,
        "density_large": 750,
        "density_small": 2500,
        "friction": 0,
        "normal_critical_damping_ratio": 0.16,
        "wall_stiffness_normal_and_tangential": 2e11,
        "particle_stiffness_normal_and_tangential": 1e7,
        "local_damping": 0.056,
        "timestep": 1e-6,
        "vibration_amplitude": 0.0068,
        "vibration_frequency": 29.85,
    }
    assert {k: v for k, (v, _) in paper.TABLE1.items()} == printed


def test_default_scene_is_table1() -> None:
    # the default scene carries Table 1 (stiffnesses enter as PFC springs in series,
    # checked in tests/test_scene.py)
    t = {k: v for k, (v, _) in paper.TABLE1.items()}
    s = Scene()
    assert (s.geometry.width, s.geometry.height) == (t["box_width"], t["box_height"])
    p = s.particles
    assert (p.n_large, p.n_small, p.d_small) == (t["n_large"], t["n_small"], t["d_small"])
    assert (p.density_large, p.density_small) == (t["density_large"], t["density_small"])
    assert s.contact.friction == t["friction"]
    assert s.contact.damping_ratio == t["normal_critical_damping_ratio"]
    assert s.damping.cundall == t["local_damping"]
    assert s.numerics.timestep == t["timestep"]
    assert (s.vibration.amplitude, s.vibration.frequency) == (
        t["vibration_amplitude"],
        t["vibration_frequency"],
    )
