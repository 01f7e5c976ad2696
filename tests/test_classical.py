"""Classical rail-seat-load methods against their published numbers."""

import numpy as np
import pytest

from railseat.lsr import classical as c

EI = 2.059e11 * 3.217e-5  # CHN60


def test_winkler_reference_case():
    # REFERENCES.md §2.7 [D]: β = 1.2652 1/m, F0..F2 = 0.3796, 0.2512, 0.0874 P, ΣF = 1.0018 P
    assert c.winkler_beta(EI, 40.73e6, 0.6) == pytest.approx(1.2652, abs=1e-4)
    F = c.winkler_rail_seat_lsr(0.6 * np.arange(-30, 31), EI, 40.73e6, 0.6)
    assert F[30:33] == pytest.approx([0.3796, 0.2512, 0.0874], abs=1e-4)
    assert F.sum() == pytest.approx(1.0018, abs=1e-4)
    assert c.winkler_rail_seat_lsr(0.0, EI, 28.5e6, 0.63) == pytest.approx(0.3601, abs=1e-4)


def test_winkler_continuous_reaction_integrates_to_load():
    # (β/2)∫η(β|x|)dx over the real line = 1 (closed form)
    x = np.linspace(-40, 40, 400001)
    beta = c.winkler_beta(EI, 40.73e6, 0.6)
    q = 0.5 * beta * c.winkler_deflection_factor(beta * x)
    assert np.trapezoid(q, x) == pytest.approx(1.0, abs=1e-6)


def test_three_sleepers_and_eurocode():
    assert c.three_adjacent_sleepers() == {-1: 0.25, 0: 0.5, 1: 0.25}
    assert sum(c.eurocode_three_sleepers().values()) == 1.0


def test_handbook_table_values():
    # Handbook of Materials Failure Analysis ch. 6, Table 6.2: AREA 0.60P (760 mm),
    # 0.49P (621 mm); ORE 0.65P (760 mm), 0.53P (621 mm)
    assert c.arema_distribution_factor(0.760) == pytest.approx(0.60)
    assert c.arema_distribution_factor(0.621) == pytest.approx(0.49, abs=0.001)
    assert c.ore_method(0.760) == pytest.approx(0.65)
    assert c.ore_method(0.621) == pytest.approx(0.53, abs=0.0015)


def test_sourced_single_values_and_ranges():
    assert c.uic_713r(0.6) == 0.5
    assert c.australian_as1085(0.61) == 0.52
    # AS 1085.14 worked example: 41 kip × 0.52 × (1 + 150 %) = 53.3 kip
    assert 41 * c.australian_as1085(0.61) * 2.5 == pytest.approx(53.3, abs=0.05)
    for fn, a in ((c.uic_713r, 0.65), (c.australian_as1085, 0.65),
                  (c.arema_distribution_factor, 0.45), (c.ore_method, 0.5)):
        with pytest.raises(c.NotApplicable):
            fn(a)


def test_jiang_bian_sum_closed_form():
    # Poisson summation: Σ_n (A/100) exp(−(n s)²/2ω²) ≈ (A/100)·sqrt(2π)·ω/s
    # (REFERENCES.md §2.10 [D]: 1.078 at s = 0.63 m)
    for s, expected in ((0.60, 1.132), (0.63, 1.078), (0.65, 1.045)):
        total = c.jiang_bian_gaussian(s * np.arange(-40, 41)).sum()
        assert total == pytest.approx(0.3430 * np.sqrt(2 * np.pi) * 0.79 / s, rel=1e-6)
        assert total == pytest.approx(expected, abs=1e-3)
    # second wheel 2.5 m away adds A·exp(−2.5²/(2·0.79²))
    expected = 0.343 * (1 + np.exp(-2.5**2 / (2 * 0.79**2)))
    assert c.jiang_bian_gaussian(0.0, wheelbase=2.5) == pytest.approx(expected, rel=1e-12)


def test_chinese_is_winkler_times_dynamic_factor():
    base = c.chinese_quasi_static(EI, 40.73e6, 0.6)
    assert base == pytest.approx(float(c.winkler_rail_seat_lsr(0.0, EI, 40.73e6, 0.6)))
    dyn = c.chinese_quasi_static(EI, 40.73e6, 0.6, speed_coefficient=0.48,
                                 eccentric_coefficient=0.1)
    assert dyn == pytest.approx(1.58 * base)
    with pytest.raises(ValueError, match="α and β"):
        c.chinese_quasi_static(EI, 40.73e6, 0.6, speed_coefficient=-1)


def test_classical_table_marks_inapplicable():
    rows = {r.method: r for r in c.classical_table(EI, 28.5e6, 0.63)}
    assert rows["AS 1085.14"].max_lsr is None and "610 mm" in rows["AS 1085.14"].note
    assert rows["Winkler/Zimmermann (βa/2)"].max_lsr == pytest.approx(0.3601, abs=1e-4)
