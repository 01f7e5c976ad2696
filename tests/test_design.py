"""Quadratic regression orthogonal design, eqs. (4)–(5), Table 4."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from railseat import Factor, asterisk_arm, orthogonal_design
from railseat.cases import liu2021


def test_paper_asterisk_arm():
    # paper §4.2: m = 2, m_c = 4, m_0 = 2 → γ = 1.078
    assert asterisk_arm(2, 2) == pytest.approx(1.078, abs=5e-4)


@pytest.mark.parametrize(
    ("m", "m0", "gamma"),
    # textbook values of eq. 5 (REFERENCES.md, eq. (5); closed forms: m=2,m0=1 → sqrt((√36−4)/2)=1;
    # m=4,m0=1 → sqrt((√(25·16)−16)/2) = √2)
    [(2, 1, 1.0), (3, 1, 1.2154), (4, 1, np.sqrt(2.0))],
)
def test_textbook_asterisk_arms(m, m0, gamma):
    assert asterisk_arm(m, m0) == pytest.approx(gamma, abs=1e-4)


def _factors(m):
    return [Factor(f"f{j}", "m", 1.0 + j, 2.0 + 3 * j) for j in range(m)]


@settings(max_examples=60, deadline=None)
@given(m=st.integers(1, 6), m0=st.integers(1, 8), half=st.booleans())
def test_model_columns_are_orthogonal(m, m0, half):
    fraction = "half" if half and m >= 5 else "full"
    d = orthogonal_design(_factors(m), center_runs=m0, fraction=fraction)
    X = d.model_matrix(centred=True)
    G = X.T @ X
    off = G - np.diag(np.diag(G))
    assert np.max(np.abs(off)) < 1e-12 * max(1.0, np.max(np.abs(G)))
    n_cube = 2**m if fraction == "full" else 2 ** (m - 1)
    assert d.n_runs == n_cube + 2 * m + m0


def test_half_fraction_is_resolution_v():
    d = orthogonal_design(_factors(5), center_runs=1, fraction="half")
    cube = d.coded[: 16]
    # defining relation I = ABCDE: the product of all five columns is +1 everywhere
    assert np.all(cube.prod(axis=1) == 1)
    with pytest.raises(ValueError, match="resolution"):
        orthogonal_design(_factors(4), center_runs=1, fraction="half")


def test_table4_reproduced():
    d = liu2021.design()
    t4 = liu2021.table4()
    coding = d.coding_table()
    for (_name, row), (_, ours) in zip(t4.iterrows(), coding.iterrows(), strict=True):
        # the paper prints Table 4 rounded: 2 decimals for k_f [MN/m], 2 for a [m]
        nd = 2
        assert ours["zero level (0)"] == pytest.approx(row["zero_level"], abs=10**-nd)
        assert round(ours["variation range (Δ)"], nd) == pytest.approx(row["variation_range"])
        assert round(ours["upper level (+1)"], nd) == pytest.approx(row["upper_level"])
        assert round(ours["lower level (-1)"], nd) == pytest.approx(row["lower_level"])
        star_up = [c for c in coding.columns if c.startswith("upper star")][0]
        star_lo = [c for c in coding.columns if c.startswith("lower star")][0]
        assert ours[star_up] == pytest.approx(row["upper_star"])
        assert ours[star_lo] == pytest.approx(row["lower_star"])


def test_table5_design_reproduced():
    d = liu2021.design()
    t5 = liu2021.table5()
    assert np.allclose(d.coded, t5[["z1", "z2"]].to_numpy(), atol=5e-4)
    assert np.allclose(d.coded[:, 0] * d.coded[:, 1], t5["z1z2"], atol=5e-4)
    assert np.allclose(d.coded**2, t5[["z1sq", "z2sq"]].to_numpy(), atol=1e-3)
    assert d.kind.count("centre") == 2 and d.n_runs == 10


def test_encode_decode_roundtrip(rng):
    d = orthogonal_design(_factors(3), center_runs=2)
    x = d.x0 + rng.uniform(-1, 1, (20, 3)) * d.delta
    assert np.allclose(d.decode(d.encode(x)), x)
    # star points lie on the bounds
    lo = np.array([f.lower for f in d.factors])
    hi = np.array([f.upper for f in d.factors])
    assert np.allclose(d.actual.min(axis=0), lo) and np.allclose(d.actual.max(axis=0), hi)


def test_star_on_faces_flag():
    assert orthogonal_design(_factors(2), center_runs=1).star_on_faces
    assert not orthogonal_design(_factors(2), center_runs=2).star_on_faces


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"m": 0, "m0": 1}, "m"),
        ({"m": 2, "m0": -1}, "m0"),
        ({"m": 2.5, "m0": 1}, "integer"),
    ],
)
def test_asterisk_arm_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        asterisk_arm(**kwargs)


def test_bad_factors():
    with pytest.raises(ValueError, match="lower < upper"):
        Factor("k_f", "MN/m", 50, 20)
    with pytest.raises(ValueError, match="identifier"):
        Factor("fastening stiffness", "MN/m", 20, 50)
    with pytest.raises(ValueError, match="1 to 6"):
        orthogonal_design(_factors(7))
    with pytest.raises(ValueError, match="unique"):
        orthogonal_design([Factor("a", "m", 0, 1), Factor("a", "m", 0, 1)])
    with pytest.raises(ValueError, match="center_runs"):
        orthogonal_design(_factors(2), center_runs=0)


def test_dict_factors_and_dataframe():
    d = orthogonal_design({"k_f": (20, 50, "MN/m"), "a": (0.5, 0.65, "m")}, center_runs=2)
    df = d.to_dataframe()
    assert list(df.columns) == ["kind", "z1", "z2", "k_f [MN/m]", "a [m]"]
    assert len(df) == 10
    names = d.term_names()
    assert names == ["1", "z1", "z2", "z1*z2", "z1^2", "z2^2"]
