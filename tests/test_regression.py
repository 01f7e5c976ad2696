"""Response surfaces (eq. 6), the paper's eq. (7) from Table 5, actual units (eq. 8)."""

import warnings

import numpy as np
import pytest

from railseat import Factor, fit_response_surface, orthogonal_design, relative_errors
from railseat.cases import liu2021
from railseat.study.regression import DomainWarning


@pytest.fixture(scope="module")
def paper():
    return liu2021.reproduce_from_table(None)


@pytest.mark.parametrize("name", ["A", "B"])
def test_eq7_reproduced_from_table5(paper, name):
    s = paper["surfaces"][name]
    pub = liu2021.published_eq7().loc[name]
    for term in ["1", "z1", "z2", "z1*z2", "z1^2", "z2^2"]:
        # printed to three decimals: our unrounded value must round-trip within one
        # unit of the last printed digit (Table 5's A, B are themselves rounded)
        assert s.coef(term) == pytest.approx(pub[term], abs=1e-3), term
    assert s.r_squared == pytest.approx(pub["R2"], abs=1e-3)


def test_ols_matches_normal_equations(paper):
    # independent check of the least-squares fit: solve the normal equations directly
    s = paper["surfaces"]["A"]
    X = s.design.model_matrix()
    beta = np.linalg.solve(X.T @ X, X.T @ s.y)
    assert np.allclose(s.coefficients["coef"].to_numpy(), beta, atol=1e-12)


@pytest.mark.parametrize("case", ["table5-A", "table5-B", "random"])
def test_ols_statistics_match_statsmodels(paper, rng, case):
    """The regression's statistics (written out to spare importing statsmodels) are
    statsmodels' OLS: coefficients, standard errors, t, p, R², adjusted R², σ̂²; the
    lack-of-fit p-value is scipy.stats' F survival function."""
    import statsmodels.api as sm  # a dev dependency: the reference
    from scipy import stats

    from railseat.study.regression import ordinary_least_squares

    if case == "random":
        d = orthogonal_design([Factor("x1", "m", 8, 12), Factor("x2", "s", 0.5, 1.5),
                               Factor("x3", "kg", 1, 3)], center_runs=3)
        y = rng.normal(size=d.n_runs) + d.coded @ np.array([1.0, -2.0, 0.5])
        s = fit_response_surface(d, y, "y")
    else:
        s = paper["surfaces"][case[-1]]
    X, y = s.design.model_matrix(), s.y
    ref = sm.OLS(y, X).fit()
    ours = ordinary_least_squares(y, X)
    for key, val in (("coef", ref.params), ("se", ref.bse), ("t", ref.tvalues),
                     ("p", ref.pvalues)):
        np.testing.assert_allclose(ours[key], val, rtol=1e-10, atol=1e-14, err_msg=key)
        np.testing.assert_allclose(s.coefficients[key].to_numpy(), val, rtol=1e-10,
                                   atol=1e-14, err_msg=key)
    if case != "random":  # the pseudo-inverse formed as statsmodels forms it: same bits
        np.testing.assert_array_equal(ours["coef"], ref.params)
    assert ours["ssr"] == pytest.approx(ref.ssr, rel=1e-10)
    assert ours["scale"] == pytest.approx(ref.scale, rel=1e-10)
    assert s.r_squared == pytest.approx(ref.rsquared, rel=1e-12)
    assert s.adj_r_squared == pytest.approx(ref.rsquared_adj, rel=1e-12)
    assert s.residual_std == pytest.approx(np.sqrt(ref.scale), rel=1e-10)
    lof = s.lack_of_fit
    assert lof["p"] == pytest.approx(stats.f.sf(lof["F"], lof["df_lof"], lof["df_pe"]),
                                     rel=1e-10)


def test_lack_of_fit_with_replicated_centre(paper):
    s = paper["surfaces"]["A"]
    lof = s.lack_of_fit
    # 9 distinct points − 6 coefficients = 3; 2 centre replicates → 1 df of pure error;
    # pure error from the two centre runs 3.553, 3.562: SS = 2·(0.0045)² = 4.05e-5
    assert lof["df_lof"] == 3 and lof["df_pe"] == 1
    assert lof["ss_pe"] == pytest.approx(4.05e-5, rel=1e-9)
    ssr = float(((s.y - s.fitted) ** 2).sum())
    assert lof["ss_lof"] == pytest.approx(ssr - 4.05e-5, rel=1e-9)


def test_coded_and_actual_forms_agree(paper, rng):
    for s in paper["surfaces"].values():
        poly = s.to_actual_units()
        kf = rng.uniform(20e6, 50e6, 200)  # SI [N/m]
        a = rng.uniform(0.5, 0.65, 200)
        assert np.allclose(poly(fastening_stiffness=kf, fastening_spacing=a),
                           s.predict(fastening_stiffness=kf, fastening_spacing=a),
                           rtol=0, atol=1e-9)


def test_actual_form_of_a_known_polynomial():
    # y = 1 + 2 z1 + 3 z1 z2 + 4 z2², with z1 = (x1 − 10)/2, z2 = (x2 − 1)/0.5 (γ = 1
    # design: m0 = 1). Expanded by hand: 4 z2² = 16 (x2−1)² = 16x2² − 32x2 + 16;
    # 3 z1 z2 = 3 (x1−10)(x2−1) = 3x1x2 − 3x1 − 30x2 + 30; 2 z1 = x1 − 10.
    # Sum: 37 − 2x1 − 62x2 + 3x1x2 + 16x2².
    d = orthogonal_design([Factor("x1", "m", 8, 12), Factor("x2", "s", 0.5, 1.5)], center_runs=1)
    assert d.gamma == pytest.approx(1.0)
    z = d.coded
    y = 1 + 2 * z[:, 0] + 3 * z[:, 0] * z[:, 1] + 4 * z[:, 1] ** 2
    poly = fit_response_surface(d, y, "y").to_actual_units()
    expected = {(0, 0): 37, (1, 0): -2, (0, 1): -62, (1, 1): 3, (2, 0): 0, (0, 2): 16}
    for e, c in expected.items():
        assert poly.coefficient(*e) == pytest.approx(c, abs=1e-9)


def test_predict_outside_domain_warns_with_factor_and_unit(paper):
    s = paper["surfaces"]["A"]
    with pytest.warns(DomainWarning, match=r"fastening_stiffness = 60…60 MN/m .* 20…50 MN/m"):
        s.predict(fastening_stiffness=60e6, fastening_spacing=0.6)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s.predict(fastening_stiffness=40.73e6, fastening_spacing=0.6)
    # a bare number is SI: 40.73 alone is 40.73 N/m, refused with the unit probably meant
    with pytest.raises(ValueError, match=r"40\.73 N/m is outside .*did you mean 40\.73 MN/m"):
        s.predict(fastening_stiffness=40.73, fastening_spacing=0.6)


def test_predict_accepts_unit_strings(paper):
    s = paper["surfaces"]["A"]
    a = s.predict(fastening_stiffness="40730 kN/m", fastening_spacing="600 mm")
    b = s.predict(fastening_stiffness=40.73e6, fastening_spacing=0.6)
    assert a == pytest.approx(b)
    with pytest.raises(ValueError, match="is a pressure, but this field is a stiffness"):
        s.predict(fastening_stiffness="40 MPa", fastening_spacing=0.6)
    with pytest.raises(TypeError, match="unknown factor"):
        s.predict(kf=40, fastening_spacing=0.6)


def test_relative_errors_definition(paper):
    s = paper["surfaces"]["B"]
    e = relative_errors(s)
    assert np.allclose(e["relative_error"], (s.fitted - s.y) / s.y)
    assert list(e.index) == list(range(1, 11))


def test_too_few_runs():
    d = orthogonal_design([Factor("x", "m", 0, 1)], center_runs=1)  # 5 runs, 3 coefficients
    with pytest.raises(ValueError, match="responses"):
        fit_response_surface(d, [1, 2, 3])
    with pytest.raises(ValueError, match="NaN"):
        fit_response_surface(d, [1, 2, 3, np.nan, 5])


def test_a_rank_deficient_model_matrix_is_refused(rng):
    from railseat.study.regression import ordinary_least_squares

    X = np.column_stack([np.ones(8), rng.normal(size=8)])
    y = rng.normal(size=8)
    assert ordinary_least_squares(y, X)["df_resid"] == 6
    with pytest.raises(ValueError, match=r"\(8 runs × 3 terms\) is rank deficient"):
        ordinary_least_squares(y, np.column_stack([X, 2 * X[:, 1]]))
