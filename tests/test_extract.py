"""Moving loading method: LSR extraction, deconvolution, superposition, verification."""

import numpy as np
import pytest
import xarray as xr

from railseat.cases import liu2021
from railseat.lsr.extract import extract_lsr
from railseat.lsr.static import static_curve, static_lsr
from railseat.lsr.superpose import superpose_rsl
from railseat.params import load_track
from railseat.simulation import RunConfig, simulate


@pytest.fixture(scope="module")
def quasi_static_car():
    cfg = RunConfig(speed="2 km/h", irregularity=(), dt=1e-3, n_measured=3, output_every=5)
    return simulate(cfg)


@pytest.fixture(scope="module")
def static_ref():
    track = load_track()
    D, g = static_curve(track, d_max=8 * 0.6, points_per_span=40)
    return lambda x: np.interp(np.asarray(x) * 0.6, D, g)


def test_deconvolve_equals_static_curve_quasi_static(quasi_static_car, static_ref):
    c = extract_lsr(quasi_static_car, method="deconvolve")
    # 2 km/h is quasi-static to ~1e-3 of the wheel load (dynamic amplification ∝ v²)
    assert np.max(np.abs(c.mean - static_ref(c.grid))) < 1e-3
    assert c.asymmetry < 2e-3


def test_single_load_single_method_equals_static(static_ref):
    ds = simulate(RunConfig(vehicle="moving-loads", moving_loads=(70e3,), speed="2 km/h",
                            irregularity=(), dt=1e-3, n_measured=3, output_every=5))
    c = extract_lsr(ds, method="single")
    assert np.max(np.abs(c.mean - static_ref(c.grid))) < 1e-3


def test_bogie_half_contains_partner_wheel(quasi_static_car, static_ref):
    # the paper's bogie-half curve is the leading wheel for D ≤ 0 — the trailing wheel,
    # 2.5 m behind, still adds its (small, negative) share: γ_bh(x) = γ(x) + γ(x − 2.5/a)
    c = extract_lsr(quasi_static_car, method="bogie-half")
    x = c.grid[c.grid <= 0]
    expected = static_ref(x) + static_ref(x - 2.5 / 0.6)
    assert np.max(np.abs(c(x) - expected)) < 1e-3
    assert np.max(np.abs(c(x) - static_ref(x))) > 5e-3  # and the difference is real


def test_lsr_sums_to_one_quasi_static(quasi_static_car):
    c = extract_lsr(quasi_static_car, method="deconvolve", x_max=8.0)
    n = np.arange(-8, 9)
    for s in (0.0, 0.25, 0.5):
        assert c(n + s).sum() == pytest.approx(1.0, abs=3e-3)
    # truncated to |x| ≤ 3 as the paper's curves, the sum exceeds 1 (the uplift is lost)
    c3 = extract_lsr(quasi_static_car, method="deconvolve")
    assert 1.02 < c3(np.arange(-3, 4)).sum() < 1.1


def _synthetic(g, wheel_offsets, a=0.6, v=10.0, dt=2e-3, n_f=8):
    """Histories F_i(t) = Σ_j P g((x_j − x_i)/a) of a consist passing n_f fastenings."""
    xf = a * (30 + np.arange(n_f))
    span = -min(wheel_offsets)
    t = np.arange(0, (xf[-1] + 6 * a + span - (xf[0] - 6 * a)) / v, dt)
    xw = (xf[0] - 6 * a) + v * t[:, None] + np.asarray(wheel_offsets)[None, :] + span
    P = 70e3
    X = (xw[:, None, :] - xf[None, :, None]) / a
    F = P * g(X).sum(axis=2)
    nw = len(wheel_offsets)
    return xr.Dataset(
        {"fastening_force": (("time", "fastening"), F),
         "wheel_position": (("time", "wheel"), xw),
         "wheel_rail_force": (("time", "wheel"), np.full((t.size, nw), P)),
         "static_wheel_load": (("wheel",), np.full(nw, P))},
        coords={"time": t, "fastening": np.arange(n_f), "fastening_x": ("fastening", xf)},
        attrs={"fastening_spacing": a})


def _bump(x, c=0.0):
    # compact-support influence line: 0.36 cos²(π(x−c)/6) on |x − c| < 3, zero elsewhere
    y = 0.36 * np.cos(np.pi * (x - c) / 6) ** 2
    return np.where(np.abs(x - c) < 3, y, 0.0)


def test_deconvolve_recovers_asymmetric_influence_line():
    def g(x):
        return _bump(x, 0.3) * (1 + 0.15 * x)

    ds = _synthetic(g, [0.0, -2.5, -15.7, -18.2])
    c = extract_lsr(ds, method="deconvolve")
    inside = np.abs(c.grid) <= 3
    assert np.max(np.abs(c.mean[inside] - g(c.grid[inside]))) < 2e-3
    assert c.asymmetry > 0.05
    xf = np.linspace(-3, 3, 60001)
    assert c.peak_offset == pytest.approx(xf[np.argmax(g(xf))], abs=0.05)


def test_deconvolve_agrees_with_bogie_half_on_symmetric_case():
    ds = _synthetic(_bump, [0.0, -2.5])
    d = extract_lsr(ds, method="deconvolve")
    b = extract_lsr(ds, method="bogie-half")
    x = np.linspace(-2.9, 2.9, 59)
    assert np.max(np.abs(d(x) - b(x))) < 2e-3
    assert np.max(np.abs(b(x) - _bump(x))) < 1e-3
    assert d.asymmetry < 5e-3


def test_superposition_matches_simulated_bogie():
    # paper Fig. 11(c): the curve of one wheel, superposed for the wheels of the car,
    # reproduces the simulated fastening history within 5 % of the wheel load
    ds = simulate(RunConfig(irregularity=(), n_measured=4))
    c = extract_lsr(ds, method="deconvolve")
    P0 = ds.static_wheel_load.values
    zone = ds.in_zone.values
    rsl = superpose_rsl(c, ds.wheel_position.values, ds.fastening_x.values[zone], 0.6, P0)
    F = ds.fastening_force.values[:, zone]
    err = np.max(np.abs(rsl - F)) / P0[0]
    assert err < 0.05
    # and the paper's recipe: fit eq. (1) on the bogie-half curve, then superpose
    fit = extract_lsr(ds, method="bogie-half").fit
    rsl_fit = superpose_rsl(fit, ds.wheel_position.values, ds.fastening_x.values[zone], 0.6, P0)
    assert np.max(np.abs(rsl_fit - F)) / P0[0] < 0.05


def test_bad_methods(quasi_static_car):
    with pytest.raises(ValueError, match="method must be"):
        extract_lsr(quasi_static_car, method="magic")
    with pytest.raises(ValueError, match="normalise"):
        extract_lsr(quasi_static_car, normalise="axle")
    one = simulate(RunConfig(vehicle="moving-loads", irregularity=(), n_measured=1,
                             margin=4.0))
    with pytest.raises(ValueError, match="two wheels"):
        extract_lsr(one, method="bogie-half")


def test_nan_and_lost_contact_samples_are_not_silent(quasi_static_car):
    # a NaN fastening force (a damaged or diverged result) is refused
    bad = quasi_static_car.copy(deep=True)
    bad["fastening_force"][5, 0] = np.nan
    with pytest.raises(ValueError, match="1 NaN/inf samples"):
        extract_lsr(bad)
    # a wheel off the rail near the measured fastenings: warned with static normalisation,
    # refused with dynamic normalisation (it would divide by P = 0)
    lost = quasi_static_car.copy(deep=True)
    xf = float(lost.fastening_x.where(lost.in_zone, drop=True)[0])
    k = int(np.argmin(np.abs(lost.wheel_position.values[:, 0] - xf)))
    lost["wheel_rail_force"][k, 0] = 0.0
    curve = extract_lsr(lost, normalise="static")
    assert "loss of wheel–rail contact in 1 samples" in curve.warnings[0]
    with pytest.raises(ValueError, match="normalise='dynamic' divides by the wheel–rail force"):
        extract_lsr(lost, normalise="dynamic")
    assert extract_lsr(quasi_static_car).warnings == []
    # off the rail where no wheel is within 3.1a of a measured fastening: not counted
    far = quasi_static_car.copy(deep=True)
    xz = far.fastening_x.where(far.in_zone, drop=True).values
    a = float(far.attrs["fastening_spacing"])
    gap = np.abs(far.wheel_position.values[:, :, None] - xz[None, None, :]).min(axis=2)
    k = int(np.argmax(gap.min(axis=1)))  # the step whose wheels are all furthest away
    assert gap[k].min() > 3.1 * a
    far["wheel_rail_force"][k, 0] = 0.0
    assert extract_lsr(far, normalise="static").warnings == []


def _static_bogie_half_fit(track):
    """Eq. (1) fitted (scipy's curve_fit) to the static bogie-half curve of ``track``: the
    fastening's reaction with the leading wheel at D ≤ 0 and the trailing one at D − 2.5 m,
    mirrored, |x| ≤ 3, from the modal statics of railseat.reference.coupled (a Timoshenko
    rail as 1600 sine modes on 60 m, the trackbed beam on its subsoil springs; no code
    shared with railseat.track or railseat.lsr)."""
    from scipy.optimize import curve_fit

    from railseat.reference.coupled import static_influence_lines

    a, L, x_f = track.fastening.spacing, 60.0, 30.0
    x = np.linspace(-3.0, 0.0, 121)
    D = x_f + x * a
    g = static_influence_lines(track, [x_f], np.concatenate([D, D - 2.5]), length=L,
                               n_rail=1600)[:, 0]
    R = g[:x.size] + g[x.size:]
    xx, yy = np.concatenate([x, -x]), np.concatenate([R, R])
    keep = yy > 0
    (A, B), _ = curve_fit(lambda x, A, B: np.exp(A - B * x * x) / 100, xx[keep], yy[keep],
                          p0=(3.6, 0.4))
    return A, B


def test_with_irregularities_bands_and_fit():
    """The default run (80 km/h, FRA class 6 + Sato), dynamic normalisation: the bands hold
    the mean, and eq. (1)'s fit is the static curve's (modal statics, see
    _static_bogie_half_fit: A = 3.603, B = 0.404 for the Shijiazhuang track): divided by the
    wheel–rail force the LSR is the shape of the static curve but for the rail's inertia,
    O((v/v_cr)²) < 1e-3 at 80 km/h (v_cr of this track ≈ 800 m/s); measured 0.0015 in A
    and 0.0007 in B on three seeds, so 0.01 (1 % of γ(0)) and 0.005."""
    ds = simulate(RunConfig(n_measured=8))
    c = extract_lsr(ds, method="bogie-half", normalise="dynamic")
    ok = np.isfinite(c.p05) & np.isfinite(c.p95)
    assert np.all(c.p05[ok] <= c.mean[ok] + 1e-12) and np.all(c.mean[ok] <= c.p95[ok] + 1e-12)
    assert np.unique(c.fastening).size == 8
    A, B = _static_bogie_half_fit(load_track())
    assert c.fit.r_squared > 0.9
    assert c.fit.A == pytest.approx(A, abs=0.01) and c.fit.B == pytest.approx(B, abs=0.005)


def test_verification_fig4(tmp_path):
    res = liu2021.verification(tmp_path)
    # paper §2.3: five fastenings share a load above a fastening, six at mid-span
    assert res["sharing"]["above a fastening"]["moving"] == 5
    assert res["sharing"]["mid-span"]["moving"] == 6
    # the moving and static methods are close: paper max abs. diff. ≈ 1.7 % of the load
    assert res["max_absolute_difference"] < 0.05
    st = static_lsr(load_track("bian2014-model-test"), [0.0])
    assert res["table"].iloc[3]["static"] == pytest.approx(st.ratio[0].max())
    assert (tmp_path / "verification_fig4.png").stat().st_size > 0


def test_band_percentiles_are_numpys_nanpercentile_to_the_bit():
    """The 5–95 % bands across fastenings: numpy's nanpercentile (linear method) computed
    for all columns at once — the same values to the bit, on columns with and without
    NaN, one number only, ties, and quantiles at and between the samples."""
    from railseat.lsr.extract import _nan_percentiles

    rng = np.random.default_rng(7)
    for _ in range(100):
        m, k = rng.integers(1, 40), rng.integers(1, 200)
        C = np.round(rng.standard_normal((m, k)) * rng.uniform(0.1, 100), rng.integers(0, 3))
        C[rng.random((m, k)) < rng.uniform(0, 0.7)] = np.nan
        C = C[:, np.any(np.isfinite(C), axis=0)]
        if C.shape[1] == 0:
            continue
        qs = (5, 95, 0, 50, 100, 37.5)
        for q, got in zip(qs, _nan_percentiles(C, qs), strict=True):
            np.testing.assert_array_equal(got, np.nanpercentile(C, q, axis=0))


def test_superposition_of_several_load_sets_evaluates_the_curve_once(rng):
    """superpose_rsl with several load sets: each result equals its own call, the curve is
    evaluated once for all, and a load set of the wrong shape is refused. The reference is
    the formula RSL_i(t) = Σ_j P_j(t) γ((x_j(t) − x_i)/a) summed by hand."""
    calls = []

    def gamma(x):
        calls.append(x.size)
        return 0.3 * np.exp(-0.4 * x * x)

    xw = 0.6 * np.arange(7)[:, None] + np.array([0.0, -2.5])[None, :]  # 7 steps, 2 wheels
    xf = np.array([0.6, 1.2, 1.8])
    P0 = np.array([7e4, 6.5e4])
    Pd = P0 + 1e3 * rng.standard_normal(xw.shape)
    Rd, Rs = superpose_rsl(gamma, xw, xf, 0.6, Pd, P0)
    assert len(calls) == 1
    hand = np.array([[sum(Pd[t, j] * 0.3 * np.exp(-0.4 * ((xw[t, j] - xi) / 0.6) ** 2)
                          for j in range(2)) for xi in xf] for t in range(7)])
    assert np.allclose(Rd, hand, rtol=1e-13)
    assert np.array_equal(Rd, superpose_rsl(gamma, xw, xf, 0.6, Pd))
    assert np.array_equal(Rs, superpose_rsl(gamma, xw, xf, 0.6, P0))
    with pytest.raises(ValueError, match="load set 2 shape .* does not match positions"):
        superpose_rsl(gamma, xw, xf, 0.6, Pd, Pd[:3])


def _unit_bump(x):
    # shares summing to 1 over the fastenings: 0.36 cos² bumps sum to 0.36·3 = 1.08 at
    # integers, so scale to 1
    return _bump(x) / 1.08


@pytest.mark.parametrize("scale, warned", [(1.0, False), (1.3, True), (0.8, True)])
def test_a_curve_whose_shares_do_not_sum_to_one_says_so(scale, warned):
    ds = _synthetic(lambda x: scale * _unit_bump(x), [0.0, -2.5])
    c = extract_lsr(ds, method="single")
    assert c(np.arange(-5, 6)).sum() == pytest.approx(scale, rel=0.02)
    msgs = [w for w in c.warnings if "shares sum to" in w]
    assert bool(msgs) == warned
    if warned:
        import re

        assert float(re.search(r"sum to ([0-9.]+)", msgs[0]).group(1)) == \
            pytest.approx(scale, rel=0.02)
        assert "not 1" in msgs[0]
