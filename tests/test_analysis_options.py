"""AnalysisOptions (vibroseg.analysis.core): every bad value refused with the Python
parameter it is about and what is allowed; the recorded dictionary says which gradient
was used."""

from __future__ import annotations

import math

import pytest

from vibroseg.analysis.options import GRADIENT_ESTIMATORS, GRADIENT_SOURCES, AnalysisOptions
from vibroseg.analysis.profile import STREAMING_MEANS
from vibroseg.analysis.steady import FORCE_WINDOW_RULES
from vibroseg.errors import ConfigError
from vibroseg.paper import CD_FROUDE_EXPONENT, FROUDE_RANGE, LAMBDA


@pytest.mark.parametrize("name", ["slab_height", "dpdy_half_width", "cylinder_length"])
@pytest.mark.parametrize("bad", [0, 0.0, -0.01, math.inf, math.nan, "0.01"])
def test_lengths_must_be_positive_finite_numbers(name, bad) -> None:
    with pytest.raises(ConfigError, match=f"{name} must be a positive number of metres") as e:
        AnalysisOptions(**{name: bad})
    assert e.value.parameter == name


@pytest.mark.parametrize("name", ["slab_height", "dpdy_half_width", "cylinder_length"])
def test_positive_lengths_are_kept(name) -> None:
    assert getattr(AnalysisOptions(**{name: 0.004}), name) == 0.004
    assert getattr(AnalysisOptions(**{name: 2}), name) == 2  # an int is a number too


@pytest.mark.parametrize(
    ("name", "allowed"),
    [
        ("streaming", STREAMING_MEANS),
        ("gradient", GRADIENT_SOURCES),
        ("force_window_rule", FORCE_WINDOW_RULES),
        ("gradient_estimator", GRADIENT_ESTIMATORS),
    ],
)
def test_choices_name_the_allowed_values(name, allowed) -> None:
    with pytest.raises(ConfigError) as e:
        AnalysisOptions(**{name: "nonsense"})
    assert e.value.parameter == name
    assert str(e.value) == f"{name} must be one of {', '.join(allowed)}; got 'nonsense'"
    for value in allowed:
        extra = {"reference_run": "ref"} if value == "reference" else {}
        assert getattr(AnalysisOptions(**{name: value}, **extra), name) == value


def test_reference_gradient_needs_a_reference_run() -> None:
    with pytest.raises(ConfigError, match="needs reference_run") as e:
        AnalysisOptions(gradient="reference")
    assert e.value.parameter == "reference_run"


@pytest.mark.parametrize("lam", [math.nan, math.inf, -math.inf])
def test_lambda_must_be_finite(lam) -> None:
    with pytest.raises(ConfigError, match="lam must be a finite number") as e:
        AnalysisOptions(lam=lam)
    assert e.value.parameter == "lam"
    assert AnalysisOptions(lam=-0.5).lam == -0.5  # any finite lambda (Eq. 11's offset)


@pytest.mark.parametrize("window", [(0.5, 0.5), (0.6, 0.5), (-0.1, 0.5)])
def test_window_needs_0_le_t0_lt_t1(window) -> None:
    with pytest.raises(ConfigError, match=r"window \(t0, t1\) needs 0 <= t0 < t1") as e:
        AnalysisOptions(window=window)
    assert e.value.parameter == "window"


def test_window_from_zero_is_allowed() -> None:
    assert AnalysisOptions(window=(0.0, 0.1)).window == (0.0, 0.1)


@pytest.mark.parametrize("froude", [(-0.1, 1.0), (1.0, 1.0), (2.0, 1.0)])
def test_froude_range_needs_0_le_lo_lt_hi(froude) -> None:
    with pytest.raises(ConfigError, match="Froude range must satisfy 0 <= lo < hi"):
        AnalysisOptions(froude_range=froude)
    assert AnalysisOptions(froude_range=(0.0, 1.0)).froude_range == (0.0, 1.0)


def test_defaults_are_the_papers_and_the_documented_rules() -> None:
    o = AnalysisOptions()
    assert (o.lam, o.exponent, o.froude_range) == (LAMBDA, CD_FROUDE_EXPONENT, FROUDE_RANGE)
    assert (o.streaming, o.force_window_rule, o.gradient_estimator) == (
        "pooled",
        "rise",
        "control-variate",
    )
    assert (o.slab_height, o.dpdy_half_width, o.window, o.cylinder_length) == (
        None,
        None,
        None,
        1.0,
    )


def test_to_dict_records_the_gradient_used_and_the_reference_as_text(tmp_path) -> None:
    d = AnalysisOptions().to_dict()
    assert d["gradient"] == "pressure" and d["reference_run"] is None
    assert set(d) == set(AnalysisOptions.__dataclass_fields__)
    ref = tmp_path / "ref"
    d = AnalysisOptions(reference_run=ref).to_dict()
    # a reference run without a named gradient: the reference gradient is used
    assert d["gradient"] == "reference" and d["reference_run"] == str(ref)
    d = AnalysisOptions(reference_run=ref, gradient="hydrostatic").to_dict()
    assert d["gradient"] == "hydrostatic"
    assert AnalysisOptions(slab_height=0.003).to_dict()["slab_height"] == 0.003
