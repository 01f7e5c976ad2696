"""LSR fit of eq. (1) by Levenberg–Marquardt."""

import numpy as np
import pytest

from railseat import fit_lsr, lsr_function


def test_noise_free_agrees_with_independent_log_linear_fit():
    # independent reference: numpy.polyfit of ln(100 γ) against x² (a straight line
    # A − B x² for noise-free data of eq. 1).
    x = np.linspace(-3, 3, 61)
    y = lsr_function(x, 3.553, 0.357)
    slope, intercept = np.polyfit(x**2, np.log(100 * y), 1)
    fit = fit_lsr(x, y)
    assert fit.A == pytest.approx(intercept, abs=1e-8)
    assert fit.B == pytest.approx(-slope, abs=1e-8)
    assert fit.r_squared == pytest.approx(1.0, abs=1e-12)


def test_recovers_known_coefficients_within_reported_standard_errors(rng):
    A, B, sigma = 3.6, 0.4, 0.005
    x = np.repeat(np.linspace(-3, 3, 25), 4)
    y = lsr_function(x, A, B) + rng.normal(0, sigma, x.size)
    fit = fit_lsr(x, np.clip(y, 0, None))
    assert abs(fit.A - A) < 3 * fit.A_se
    assert abs(fit.B - B) < 3 * fit.B_se


def test_reported_standard_errors_match_monte_carlo_scatter(rng):
    # The reported SE is a claim about the scatter of the estimate: check it over
    # 300 seeded replicates (the SE of a standard deviation from 300 draws is ~4 %).
    A, B, sigma = 3.5, 0.35, 0.004
    x = np.linspace(-3, 3, 41)
    est, se = [], []
    for _ in range(300):
        y = lsr_function(x, A, B) + rng.normal(0, sigma, x.size)
        f = fit_lsr(x, y, drop_nonpositive=True)
        est.append((f.A, f.B))
        se.append((f.A_se, f.B_se))
    est, se = np.array(est), np.array(se)
    assert np.allclose(est.std(axis=0), se.mean(axis=0), rtol=0.15)
    assert np.allclose(est.mean(axis=0), (A, B), atol=3 * se.mean(axis=0) / np.sqrt(300) + 1e-3)


def test_result_object():
    x = np.linspace(-3, 3, 13)
    fit = fit_lsr(x, lsr_function(x, 3.6, 0.4))
    assert fit.peak == pytest.approx(np.exp(3.6) / 100)
    assert fit(0.0) == pytest.approx(fit.peak)
    # γ(x) = 1 %  ⇔  x² = A/B
    assert fit.half_width(0.01) == pytest.approx(np.sqrt(3.6 / 0.4))
    assert fit.sharing_fastenings(0.01) == 5  # |x| ≤ 2 (x = 3 is exactly at 1 % → excluded)
    assert fit.n_points == 13
    assert "A =" in str(fit)


@pytest.mark.parametrize(
    ("x", "y", "match"),
    [
        ([0, 1], [0.3, 0.2], "at least 3"),
        ([0, 1, 2], [0.3, 0.2], "must match"),
        ([0, 1, np.nan], [0.3, 0.2, 0.1], "non-finite"),
        ([0, 1, 2], [0.3, np.inf, 0.1], "non-finite"),
        ([0, 1, 2, 3], [0, 0, 0, 0], "at least 3"),
        ([0, 1, 2, 3], [0.3, 0.2, 0.05, -0.004], "negative LSR"),
        ([0, 1, 2], [38.0, 25.0, 8.0], "percent"),
        ([1, -1, 1], [0.3, 0.3, 0.29], "distinct"),
    ],
)
def test_bad_input_gives_specific_error(x, y, match):
    with pytest.raises(ValueError, match=match):
        fit_lsr(x, y)


def test_drop_nonpositive_allows_uplift():
    x = np.array([-4, -3, -2, -1, 0, 1, 2, 3, 4.0])
    y = lsr_function(x, 3.6, 0.4)
    y[0] = y[-1] = -0.003
    fit = fit_lsr(x, y, drop_nonpositive=True)
    assert fit.n_points == 7
    assert fit.A == pytest.approx(3.6, abs=1e-9)
