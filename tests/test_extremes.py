"""Extreme-value statistics of peak loads (railseat.extremes): fits and quantiles against
scipy and against samples of known distributions, the estimator-choice rule, the bootstrap
over samples (not over peaks), the convergence table and the input errors."""

import numpy as np
import pytest
from scipy import stats

from railseat.errors import InputError
from railseat.extremes import (
    _fit_gev,
    _fit_gumbel,
    characteristic_value,
    convergence_table,
    peak_statistics,
    rule_value,
)

P = 0.997


def _groups(dist, n_groups, size, seed):
    rng = np.random.default_rng(seed)
    return [dist.rvs(size=size, random_state=rng) for _ in range(n_groups)]


def test_gumbel_characteristic_value_of_a_known_gumbel_population():
    true = stats.gumbel_r(30e3, 2e3)
    groups = _groups(true, 20, 50, seed=1)
    s = peak_statistics(groups, P)
    assert s.chosen == "gumbel"  # the LR test does not reject ξ = 0 on Gumbel samples
    g = s.estimates["gumbel"]
    lo, hi = g.ci
    assert lo < true.ppf(P) < hi  # the 95 % interval covers the true x_p
    assert g.value == pytest.approx(true.ppf(P), rel=0.03)
    # the same number as scipy's own maximum-likelihood fit and quantile
    loc, scale = stats.gumbel_r.fit(np.concatenate(groups))
    assert g.value == pytest.approx(stats.gumbel_r.ppf(P, loc, scale), rel=1e-12)
    assert s.n_peaks == 1000 and s.n_samples == 20


@pytest.mark.parametrize("dist", [stats.gumbel_r(30e3, 2e3), stats.genextreme(0.3, 30e3, 2e3),
                                  stats.norm(5.0, 1.0)])
def test_gumbel_fit_equals_scipys(dist):
    x = dist.rvs(size=400, random_state=np.random.default_rng(11))
    assert _fit_gumbel(x) == pytest.approx(stats.gumbel_r.fit(x), rel=1e-10)


@pytest.mark.parametrize("c", [0.2, -0.2, 0.4])
def test_gev_fit_matches_scipy_and_the_known_distribution(c):
    true = stats.genextreme(c, 30e3, 2e3)
    x = true.rvs(size=2000, random_state=np.random.default_rng(7))
    ours = _fit_gev(x)
    z = (x - x.mean()) / x.std()  # scipy's fit converges on standardised data
    l0, s0 = stats.gumbel_r.fit(z)
    cs, ls, ss = stats.genextreme.fit(z, 0.0, loc=l0, scale=s0)
    ref = (cs, ls * x.std() + x.mean(), ss * x.std())
    ll_ours = stats.genextreme.logpdf(x, *ours).sum()
    ll_ref = stats.genextreme.logpdf(x, *ref).sum()
    assert ll_ours >= ll_ref - 1e-4  # at least as likely as scipy's optimum
    assert ours[0] == pytest.approx(ref[0], abs=2e-3)
    assert ours[0] == pytest.approx(c, abs=0.06)  # the shape of the population
    assert characteristic_value(x, P, "gev") == pytest.approx(true.ppf(P), rel=0.03)


def test_rule_chooses_the_gev_for_a_bounded_population():
    true = stats.genextreme(0.4, 30e3, 2e3)  # ξ = −0.4: a clearly bounded upper tail
    s = peak_statistics(_groups(true, 10, 40, seed=3), P, n_resamples=99,
                        n_resamples_rule=49)
    assert s.deviance > stats.chi2.ppf(0.95, 1)
    assert s.chosen == "gev"
    assert s.characteristic.ci is not None
    assert s.estimates["gev"].value == pytest.approx(true.ppf(P), rel=0.02)


def test_empirical_quantile_by_the_weibull_plotting_position():
    # x = 1 … 999: the quantile at p sits at rank p·(n + 1) = 997
    x = np.arange(1.0, 1000.0)
    assert characteristic_value(x, P, "empirical") == pytest.approx(997.0)
    s = peak_statistics([x[:50], x[50:100]], P, n_resamples=49)
    assert "no extrapolation" in s.estimates["empirical"].note  # 100 peaks < 332


def test_bootstrap_is_over_samples_not_over_peaks():
    # each sample's peaks are identical (perfectly correlated, as one irregularity makes
    # them): 20 samples carry the information of 20 values, not of 400
    rng = np.random.default_rng(5)
    v = stats.gumbel_r.rvs(30e3, 2e3, size=20, random_state=rng)
    clustered = [np.full(20, vi) for vi in v]
    alone = [np.array([x]) for x in np.repeat(v, 20)]
    w_c = np.diff(peak_statistics(clustered, P, n_resamples=299).characteristic.ci)[0]
    w_a = np.diff(peak_statistics(alone, P, n_resamples=299).characteristic.ci)[0]
    assert w_c > 2.5 * w_a  # √20 ≈ 4.5 in theory


def _rule_by_scipy(x, p):
    """The choice rule written again on scipy's own fits: Gumbel unless the deviance of the
    GEV (ξ free) against it exceeds χ²₁,0.95."""
    z = (x - x.mean()) / x.std()
    lg, sg = stats.gumbel_r.fit(z)
    c, lc, sc = stats.genextreme.fit(z, 0.0, loc=lg, scale=sg)
    dev = 2 * (stats.genextreme.logpdf(z, c, lc, sc).sum() - stats.gumbel_r.logpdf(z, lg, sg).sum())
    if dev > stats.chi2.ppf(0.95, 1):
        return stats.genextreme.ppf(p, c, lc, sc) * x.std() + x.mean(), "gev"
    return stats.gumbel_r.ppf(p, lg, sg) * x.std() + x.mean(), "gumbel"


@pytest.mark.parametrize("dist", [stats.gumbel_r(30e3, 2e3), stats.genextreme(0.3, 30e3, 2e3)])
def test_rule_value_equals_the_rule_on_scipys_fits(dist):
    x = dist.rvs(size=300, random_state=np.random.default_rng(4))
    value, est = rule_value(x, P)
    ref, ref_est = _rule_by_scipy(x, P)
    assert est == ref_est
    assert value == pytest.approx(ref, rel=2e-4)


def test_characteristic_interval_bootstraps_the_whole_rule():
    # a population where the choice flips between resamples: the rule's interval must
    # be that of the rule (here by scipy, on the same resamples), not of one estimator
    groups = _groups(stats.genextreme(0.12, 30e3, 2e3), 12, 20, seed=8)
    s = peak_statistics(groups, P, n_resamples=49, n_resamples_rule=49)
    x = np.concatenate(groups)
    ref = stats.bootstrap((np.arange(12),), lambda sel: _rule_by_scipy(
        np.concatenate([groups[int(i)] for i in sel]), P)[0], vectorized=False,
        n_resamples=49, method="percentile", rng=np.random.default_rng(0))
    lo, hi = ref.confidence_interval
    assert s.characteristic.ci == pytest.approx((lo, hi), rel=2e-3)
    assert s.characteristic.value == pytest.approx(_rule_by_scipy(x, P)[0], rel=2e-4)
    assert "whole rule" in s.characteristic.note


def test_convergence_table_rows():
    groups = _groups(stats.gumbel_r(30e3, 2e3), 20, 10, seed=2)
    rows = convergence_table(groups, P)
    assert [r["n_samples"] for r in rows] == [2, 4, 8, 16, 20]
    assert rows[0]["change"] is None
    for a, b in zip(rows, rows[1:], strict=False):
        assert b["change"] == pytest.approx(b["value"] / a["value"] - 1)
    for r in rows:  # the rule applied to the first n samples
        assert r["value"] == pytest.approx(rule_value(np.concatenate(groups[:r["n_samples"]]),
                                                      P)[0])
        assert r["ci_low"] < r["value"] < r["ci_high"]
        assert (r["empirical"] is None) == (r["n_peaks"] < 1 / (1 - P) - 1)
    assert rows[-1]["n_peaks"] == 200
    # the last row states the interval of the result it ends at
    st = peak_statistics(groups, P, n_resamples=49, n_resamples_rule=49)
    last = convergence_table(groups, P, final=st)[-1]
    assert (last["ci_low"], last["ci_high"]) == st.characteristic.ci


@pytest.mark.parametrize("groups, probability, match", [
    ([[1.0, 2.0]], P, "at least 2 independent samples"),
    ([[1.0], [2.0]], 1.2, "non-exceedance probability"),
    ([[1.0], [np.nan]], P, "finite"),
    ([[1.0], []], P, "at least one"),
])
def test_bad_input_is_named(groups, probability, match):
    with pytest.raises(InputError, match=match):
        peak_statistics(groups, probability)
