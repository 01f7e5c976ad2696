"""Irregularity spectra and samples: PSD, variance, seeds."""

import numpy as np
import pytest
from scipy.signal import welch

from railseat.irregularity import (
    IrregularityComponent,
    Spectrum,
    fra_vertical,
    generate_profile,
    read_profile_csv,
)


def _comp(**kw):
    return IrregularityComponent(**kw)


@pytest.mark.parametrize(
    "comp",
    [
        {"spectrum": "fra", "track_class": 6, "wavelength_min": 1.524, "wavelength_max": 100},
        {"spectrum": "german", "level": "low", "wavelength_min": 1.0, "wavelength_max": 80},
        {"spectrum": "china-ballastless", "wavelength_min": 2.0, "wavelength_max": 100},
        {"spectrum": "sato", "A": 4.15e-8, "wavelength_min": 0.1, "wavelength_max": 1.0},
    ],
)
def test_welch_psd_matches_target(comp):
    c = _comp(**comp)
    spec = c.spectrum_object()
    lo, hi = c.band()
    dx = lo / 10
    length = 40 * hi
    prof = generate_profile([c], length, dx=dx, seed=7)
    nper = int(round(4 * hi / dx))
    f, S = welch(prof.z, fs=1 / dx, nperseg=nper, noverlap=nper // 2, detrend=False)
    # compare inside the band, away from its edges (window leakage), in octave-wide
    # averages: the Welch estimate of ~20 segments has ≈ 20 % scatter per bin, the
    # octave average well under 10 %; we allow 25 %.
    fb = np.geomspace(2 / hi, 0.5 / lo, 6)
    for f1, f2 in zip(fb[:-1], fb[1:], strict=True):
        m = (f >= f1) & (f < f2)
        if m.sum() < 3:
            continue
        ratio = S[m].mean() / spec.psd_f(f[m]).mean()
        assert ratio == pytest.approx(1.0, rel=0.25), (f1, f2, ratio)


def test_variance_equals_integral_of_psd():
    c = _comp(spectrum="fra", track_class=6, wavelength_max=100)
    L, dx = 20000.0, 0.3
    prof = generate_profile([c], L, dx=dx, seed=3)
    n = prof.z.size
    fk = np.arange(n // 2) / (n * dx)
    rect = np.sum(c.spectrum_object().psd_f(fk)) / (n * dx)  # Σ S_f Δf, Δf = 1/L
    # each line carries the integral of S over its bin: the mean square of the sample is
    # the band integral ∫S df (Gauss–Legendre, to rounding), and close to the rectangle sum
    # (which errs by ~Δf/f_low ≈ 0.5 % on this ∝ f⁻⁴ spectrum)
    band = c.spectrum_object().variance()
    assert np.mean(prof.z ** 2) == pytest.approx(band, rel=1e-4)
    assert rect == pytest.approx(band, rel=0.01)


@pytest.mark.parametrize("comp", [{"spectrum": "fra", "track_class": 6},
                                  {"spectrum": "sato", "A": 4.15e-8, "wavelength_min": 0.1,
                                   "wavelength_max": 1.0},
                                  {"spectrum": "china-ballastless"},
                                  {"spectrum": "german", "level": "low"}])
def test_a_sample_carries_every_line_of_the_band(comp):
    """The draw evaluates only the lines whose bins meet the band: a one-component sample's
    mean square over its period is the sum of every line's bin variance (Parseval for
    z = Σ √(2σ_k²) cos(…) on the grid, to rounding), so no line at either edge of a band is
    left out. (Two components' lines at one frequency add with their phases: not a sum.)"""
    c = _comp(**comp)
    prof = generate_profile([c], 1300.0, dx=0.01, seed=5)
    n = prof.z.size
    L = n * prof.dx
    every = c.spectrum_object().bin_variances(np.arange(n // 2) / L, 1 / L).sum()
    assert np.mean(prof.z ** 2) == pytest.approx(every, rel=1e-10)


def test_fra_class6_rms():
    # REFERENCES.md §4.1 [D]: RMS over 1.524–304.8 m for class 6 = 6.3 mm
    spec = _comp(spectrum="fra", track_class=6).spectrum_object()
    assert np.sqrt(spec.variance()) == pytest.approx(6.3e-3, rel=0.02)
    # units: the rad/m form in cm² converted to m²/(cycle/m): S_f = 2π·1e-4·S_Ω
    assert spec.psd_f(0.1) == pytest.approx(2 * np.pi * 1e-4 * fra_vertical(2 * np.pi * 0.1))


def test_sato_rms():
    # REFERENCES.md §4.5 [D]: RMS over 0.1–1 m = sqrt(A/2 (1/Ω_l² − 1/Ω_u²)) = 23 µm (A 4.15e-8)
    spec = _comp(spectrum="sato", A=4.15e-8).spectrum_object()
    wl, wu = 2 * np.pi / 1.0, 2 * np.pi / 0.1
    assert np.sqrt(spec.variance()) == pytest.approx(np.sqrt(4.15e-8 / 2 * (1 / wl**2 - 1 / wu**2)),
                                                     rel=1e-4)


def test_seeds():
    c = [_comp(spectrum="sato", A=5e-7)]
    a = generate_profile(c, 50, 0.01, seed=1).z
    b = generate_profile(c, 50, 0.01, seed=1).z
    d = generate_profile(c, 50, 0.01, seed=2).z
    assert np.array_equal(a, b)
    assert not np.allclose(a, d)


def test_superposition_and_csv(tmp_path):
    p = tmp_path / "m.csv"
    x = np.linspace(0, 10, 101)
    p.write_text("x,z\n" + "\n".join(f"{xi},{1e-3 * np.sin(xi)}" for xi in x), encoding="utf-8")
    prof = read_profile_csv(p)
    assert prof.dx == pytest.approx(0.1)  # its own sampling, not resampled
    assert prof(5.0) == pytest.approx(1e-3 * np.sin(5.0), abs=1e-6)
    assert read_profile_csv(p, "height")(5.0) == pytest.approx(-1e-3 * np.sin(5.0), abs=1e-6)
    both = generate_profile([_comp(spectrum="csv", file=str(p), sign="dip")], 10, 0.01, seed=0)
    assert both.dx == pytest.approx(0.1)
    assert both(2.0) == pytest.approx(1e-3 * np.sin(2.0), abs=1e-6)
    with pytest.raises(ValueError, match=r"covers x = 0…10 m, but the run needs 0…20 m"):
        generate_profile([_comp(spectrum="csv", file=str(p), sign="dip")], 20, 0.01)
    with pytest.raises(ValueError, match="needs 'sign'"):
        _comp(spectrum="csv", file=str(p))


@pytest.mark.parametrize("body, match", [
    ("pos,height\n0,0\n1,0\n", "needs columns x"),
    ("x,z\n0,0\n0.1,0\n0.1,0\n0.2,0\n", r"duplicate x = 0\.1 m"),
    ("x,z\n0,0\n0.2,0\n0.1,0\n0.3,0\n", "not sorted"),
    ("x,z\n0,0\n0.1,0\n0.2,0\n0.5,0\n0.6,0\n", "a gap"),
    ("x,z\n0,0\n0.1,nan\n0.2,0\n", "row 3 is not a finite number"),
    ("x,z\n0,0\n", "at least two rows"),
    ("", "empty"),
])
def test_bad_profiles_are_refused(tmp_path, body, match):
    p = tmp_path / "bad.csv"
    p.write_text(body, encoding="utf-8")
    with pytest.raises(ValueError, match=match):
        read_profile_csv(p)


def test_run_profile_holds_the_whole_band_and_common_random_numbers():
    # the FRA band reaches 304.8 m; a 60 m model used to cap it at the model length and
    # lose ~40 % of the variance. Now the profile's period holds the band: its RMS over the
    # period equals the band integral (the discrete sum, Δf = 1/period, within 3 %)
    from railseat.simulation import DEFAULT_IRREGULARITY, run_profile

    a = run_profile(DEFAULT_IRREGULARITY, 60.0, seed=0)
    assert a.info["period_m"] >= 4 * 304.8
    assert a.info["sample_rms_m"] == pytest.approx(a.info["band_rms_m"], rel=0.03)
    # common random numbers: another model length (another spacing) draws the same profile
    b = run_profile(DEFAULT_IRREGULARITY, 75.0, seed=0)
    assert np.array_equal(a.z, b.z)
    assert not np.array_equal(a.z, run_profile(DEFAULT_IRREGULARITY, 60.0, seed=1).z)


def test_bad_components():
    with pytest.raises(ValueError, match="needs 'track_class'"):
        _comp(spectrum="fra")
    with pytest.raises(ValueError, match="wavelength_min"):
        _comp(spectrum="sato", A=1e-7, wavelength_min=2.0, wavelength_max=1.0)
    with pytest.raises(ValueError, match="resolve"):
        generate_profile([_comp(spectrum="sato", A=1e-7)], 10, dx=0.05)
    with pytest.raises(ValueError, match="longest wavelength"):
        generate_profile([_comp(spectrum="fra", track_class=6)], 100, dx=0.1)
    assert isinstance(_comp(spectrum="fitted7", coefficients=(1, 1, 1, 1, 1, 1, 1))
                      .spectrum_object(), Spectrum)


def test_china_ballastless_coefficients_are_continuous():
    # TB/T 3352-2014 is a piecewise power law that is continuous at its breakpoints: a
    # transcription error in any A or n would show as a jump (independent check of the
    # tabulated values)
    from railseat.irregularity import _CHINA_V, china_ballastless_vertical

    for fb in _CHINA_V[0]:
        lo, hi = china_ballastless_vertical([fb * (1 - 1e-9), fb * (1 + 1e-9)])
        assert lo == pytest.approx(hi, rel=0.01), fb


def test_fft_length_is_scipys_next_fast_len():
    """The profile's FFT length comes from a 5-smooth search of our own (to spare the
    scipy.fft import): the same numbers as scipy's next_fast_len for real transforms, so a
    seed gives the profile it gave before."""
    from scipy.fft import next_fast_len

    from railseat.irregularity import _next_5_smooth

    rng = np.random.default_rng(3)
    for t in [1, 2, 7, 11, 97, 1000, 1021, 4097, *rng.integers(1, 10**7, 300)]:
        assert _next_5_smooth(int(t)) == next_fast_len(int(t), real=True), t


def test_equal_components_share_one_spectrum():
    """Equal components give one Spectrum object (every run of a study draws from the same
    spectra), different ones their own."""
    a = _comp(spectrum="fra", track_class=6)
    b = _comp(spectrum="fra", track_class=6)
    assert a is not b and a.spectrum_object() is b.spectrum_object()
    assert a.spectrum_object() is not _comp(spectrum="fra", track_class=5).spectrum_object()


def _fra_antiderivative(f, A_v):
    """∫ S_f df in closed form for the FRA spectrum: S_f df = 1e-4·S_Ω dΩ (Ω = 2πf) with
    S_Ω = k A_v Ω_c²/(Ω²(Ω² + Ω_c²)) = k A_v (1/Ω² − 1/(Ω² + Ω_c²)), whose antiderivative is
    k A_v (−1/Ω − arctan(Ω/Ω_c)/Ω_c) [m²]."""
    w, wc = 2 * np.pi * np.asarray(f, float), 0.8245
    return 1e-4 * 0.25 * A_v * (-1 / w - np.arctan(w / wc) / wc)


def _china_antiderivative(f):
    """∫ S_f df in closed form for TB/T 3352's piecewise power law S = A/fⁿ [mm²·m]:
    A f^(1−n)/(1−n) on each segment, made continuous across the breaks [m²]."""
    brk = (0.0187, 0.0474, 0.1533)
    A = (1.0544e-5, 3.5588e-3, 1.9784e-2, 3.9488e-4)
    n = (3.3891, 1.9271, 1.3643, 3.4516)

    def seg(k, x):
        return 1e-6 * A[k] * x ** (1 - n[k]) / (1 - n[k])

    def F(x):
        k = int(np.searchsorted(brk, x))
        total = seg(k, x)
        for j in range(k):  # every break below x: the jump between the two segments' forms
            total += seg(j, brk[j]) - seg(j + 1, brk[j])
        return total

    return np.array([F(x) for x in np.atleast_1d(f)])


@pytest.mark.parametrize("case", ["fra", "sato", "china"])
def test_bin_variances_are_the_closed_form_integrals(case):
    """Each line's variance is the integral of S_f over its bin ∩ band, here against the
    closed-form antiderivatives (FRA: partial fractions; Sato A/Ω³: −A/(2Ω²); China
    ballastless: a power law per segment, the bins across its breaks included), on a coarse
    grid (Δf/f up to 0.4 at the long-wave end) and at the band's edges; the whole band's
    variance the same."""
    if case == "fra":
        c = _comp(spectrum="fra", track_class=6)
        F = lambda f: _fra_antiderivative(f, 0.0339)  # noqa: E731
    elif case == "sato":
        c = _comp(spectrum="sato", A=4.15e-8, wavelength_min=0.1, wavelength_max=1.0)
        F = lambda f: -4.15e-8 / (2 * (2 * np.pi * np.asarray(f)) ** 2)  # noqa: E731
    else:
        c = _comp(spectrum="china-ballastless")
        F = _china_antiderivative
    spec = c.spectrum_object()
    f_lo, f_hi = 1 / spec.wavelength_max, 1 / spec.wavelength_min
    L = 2.5 / f_lo  # Δf = 0.4 f_lo: a coarse grid on the steep long-wave end
    df = 1 / L
    f = np.arange(int(f_hi * L) + 3) * df
    lo = np.clip(f - df / 2, f_lo, f_hi)
    hi = np.clip(f + df / 2, f_lo, f_hi)
    expect = F(hi) - F(lo)
    got = spec.bin_variances(f, df)
    assert np.all(got[hi <= lo] == 0.0) and np.all(got[hi > lo] > 0)
    np.testing.assert_allclose(got, expect, rtol=1e-11, atol=1e-13 * expect.max())
    band = F(np.array([f_hi]))[0] - F(np.array([f_lo]))[0]
    assert spec.variance() == pytest.approx(band, rel=1e-12)
    assert got.sum() == pytest.approx(band, rel=1e-12)


def test_gauss_legendre_nodes_are_numpys():
    """The band integrals' Gauss–Legendre rule (Golub–Welsch, to spare importing
    numpy.polynomial) is numpy's leggauss to rounding, and integrates x¹⁴ exactly."""
    from railseat.irregularity import GAUSS_NODES, _gauss_legendre

    x, w = _gauss_legendre()
    X, Wt = np.polynomial.legendre.leggauss(GAUSS_NODES)
    np.testing.assert_allclose(x, X, atol=1e-14)
    np.testing.assert_allclose(w, Wt, atol=1e-14)
    assert np.sum(w * x ** 14) == pytest.approx(2 / 15, rel=1e-13)
    with pytest.raises(ValueError, match="read-only"):
        x[0] = 0.0


def test_sato_bin_integrals_in_closed_form_equal_the_quadrature():
    """The Sato spectrum's bins are integrated in closed form; the Gauss–Legendre rule the
    other spectra use gives the same numbers on the same bins (to rounding)."""
    import dataclasses

    c = _comp(spectrum="sato", A=4.15e-8, wavelength_min=0.1, wavelength_max=1.0)
    spec = c.spectrum_object()
    assert spec.bin_integral is not None
    quad = dataclasses.replace(spec, bin_integral=None)
    L = 1219.2
    f = np.arange(61440) / L
    got, ref = spec.bin_variances(f, 1 / L), quad.bin_variances(f, 1 / L)
    assert np.count_nonzero(ref) > 10_000
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=0)
