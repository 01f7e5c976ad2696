"""One-at-a-time sensitivity, eqs. (2)–(3), Table 3."""

import numpy as np
import pytest

from railseat import coefficient_sensitivity, lsr_sensitivity, one_at_a_time
from railseat.cases import liu2021


def test_table3_is_base_plus_ten_percent():
    t3 = liu2021.table3()
    base = t3.loc[1].to_dict()
    conds = one_at_a_time(base, 0.10)
    assert len(conds) == len(t3)
    for i, cond in enumerate(conds, start=1):
        # Table 3 prints two decimals (k_s, k_f, c_f) or integers: 40.73·1.1 = 44.803 → 44.80
        for col in t3.columns:
            assert cond[col] == pytest.approx(t3.loc[i, col], abs=0.005), (i, col)


def test_eq2_by_hand():
    g0 = np.array([0.1, 0.2, 0.4])
    g1 = np.array([0.11, 0.2, 0.38])
    # (Δγ/γ0)/(Δx/x0) with Δx/x0 = 0.1: (0.1, 0, −0.05)/0.1
    assert np.allclose(lsr_sensitivity(g0, g1, 40.0, 44.0), [1.0, 0.0, -0.5])
    assert np.isnan(lsr_sensitivity([0.0], [0.1], 1, 1.1)[0])


def test_eq3_and_ranking():
    s = coefficient_sensitivity(
        (3.5, 0.35),
        {"k_f": (3.6, 0.39), "v": (3.501, 0.3505), "a": (3.2, 0.30)},
        {"k_f": 40.0, "v": 80.0, "a": 0.6},
        {"k_f": 44.0, "v": 88.0, "a": 0.66},
    )
    t = s.table
    assert t.loc["k_f", "S_A"] == pytest.approx((0.1 / 3.5) / 0.1)
    assert t.loc["a", "S_B"] == pytest.approx((-0.05 / 0.35) / 0.1)
    assert s.ranking() == ["a", "k_f", "v"]
    assert s.main_parameters(0.1) == ["a", "k_f"]


def test_errors():
    with pytest.raises(ValueError, match="not perturbed"):
        lsr_sensitivity([0.1], [0.1], 1.0, 1.0)
    with pytest.raises(ValueError, match="not in the base"):
        one_at_a_time({"a": 1.0}, parameters=["b"])
    with pytest.raises(ValueError, match="shape"):
        lsr_sensitivity([0.1, 0.2], [0.1], 1.0, 1.1)
