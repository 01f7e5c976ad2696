"""Dynamic wheel-load factors: the Chinese quasi-static factor by the worked examples of
shared/reference/dynamic-factors.md §1 (computed there by hand), and every factor's range
of validity (refused or warned outside it)."""

import pytest

from railseat.errors import InputError
from railseat.lsr.dynamic_factors import (
    NOT_IMPLEMENTED,
    arema_talbot,
    chinese_quasi_static,
    eisenmann,
    german_schramm,
)


def test_chinese_factor_worked_examples():
    # 100 km/h, electric traction, tangent track: α = 0.6·100/100 = 0.60, β = 0
    assert chinese_quasi_static(100 / 3.6).value == pytest.approx(1.60)
    # on a curve with Δh = 75 mm: β = 0.002·75 = 0.15
    assert chinese_quasi_static(100 / 3.6, cant_deficiency=0.075).value == pytest.approx(1.75)
    # diesel traction: α = 0.4·100/100
    assert chinese_quasi_static(100 / 3.6, "diesel").value == pytest.approx(1.40)
    # 160 km/h electric: (1 + 0.72)(1 + 0.3·40/100) = 1.72·1.12 = 1.9264
    assert chinese_quasi_static(160 / 3.6).value == pytest.approx(1.72 * 1.12)
    # 120 km/h: both branches give 1 + 0.72 (they join)
    assert chinese_quasi_static(120 / 3.6).value == pytest.approx(1.72)


def test_chinese_factor_states_its_standing_and_range():
    f = chinese_quasi_static(80 / 3.6)
    assert "LOCOMOTIVE" in f.status and "[S3]" in f.status
    assert "160 km/h" in f.validity
    with pytest.raises(InputError, match="up to 160 km/h"):
        chinese_quasi_static(200 / 3.6)
    with pytest.raises(InputError, match="traction"):
        chinese_quasi_static(20.0, "steam")
    with pytest.raises(InputError, match="cant deficiency"):
        chinese_quasi_static(20.0, cant_deficiency=75.0)  # mm given for m
    assert "Chinese code (1 + α + β)" not in NOT_IMPLEMENTED
    assert "ORE / Birmann" in NOT_IMPLEMENTED


def test_talbot_warns_above_its_range_and_is_refused_far_above():
    assert arema_talbot(60 / 3.6, 0.84).warning == ""
    f = arema_talbot(100 / 3.6, 0.84)
    assert "below 80 km/h" in f.warning
    assert f.value == pytest.approx(1.62004, abs=1e-5)
    with pytest.raises(InputError, match="refused above 200 km/h"):
        arema_talbot(300 / 3.6, 0.92)


def test_every_factor_states_its_range():
    for f in (eisenmann(20.0), german_schramm(20.0), arema_talbot(20.0, 0.84),
              chinese_quasi_static(20.0)):
        assert "km/h" in f.validity, f.name
