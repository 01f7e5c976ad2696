"""Spectra for downstream models against closed forms."""

import numpy as np
import pytest

from railseat.spectra import psd, third_octave_bands, third_octave_centres


def test_third_octave_centres_are_the_iec_base10_series():
    c = third_octave_centres(0.9, 1100)
    # IEC 61260-1 exact mid-band frequencies 1000·10^(n/10): 1, 1.2589, 1.5849, 1.9953 … Hz
    assert c[0] == pytest.approx(1.0) and c[1] == pytest.approx(1.258925, rel=1e-6)
    assert c[10] == pytest.approx(10.0) and c[-1] == pytest.approx(1000.0)
    assert np.allclose(c[1:] / c[:-1], 10 ** 0.1)


def test_sine_puts_its_rms_in_its_band_and_the_psd_integrates_to_the_variance():
    fs, T = 1000.0, 64.0
    t = np.arange(0, T, 1 / fs)
    amp, f0 = 3.0e3, 31.6  # near the 31.62 Hz band centre
    x = 5e4 + amp * np.sin(2 * np.pi * f0 * t)  # a mean load plus a harmonic part
    f, S = psd(t, x)
    assert np.trapezoid(S, f) == pytest.approx(amp**2 / 2, rel=0.01)  # mean removed
    c, rms = third_octave_bands(f, S)
    k = int(np.argmin(np.abs(c - 31.62)))
    assert rms[k] == pytest.approx(amp / np.sqrt(2), rel=0.02)
    others = np.delete(rms, [k - 1, k, k + 1])
    assert np.nanmax(others) < 0.03 * rms[k]  # the rectangular window's leakage
    # Welch segments (Hann) find the same band level
    f, S = psd(t, x, segment_s=4.0)
    c, rms = third_octave_bands(f, S)
    assert rms[k] == pytest.approx(amp / np.sqrt(2), rel=0.03)


def test_white_noise_band_levels_grow_with_bandwidth(rng):
    fs, n = 2000.0, 2**18
    t = np.arange(n) / fs
    sigma = 100.0
    x = rng.normal(0, sigma, n)
    f, S = psd(t, x, segment_s=2.0)
    # one-sided white PSD level 2σ²/fs; a band of width Δf holds S·Δf
    assert np.median(S[1:-1]) == pytest.approx(2 * sigma**2 / fs, rel=0.1)
    c, rms = third_octave_bands(f, S, f_min=10, f_max=500)
    width = c * (10 ** (1 / 20) - 10 ** (-1 / 20))
    assert np.allclose(rms**2 / (2 * sigma**2 / fs * width), 1.0, rtol=0.15)


def test_bad_time_axis():
    with pytest.raises(ValueError, match="uniform"):
        psd(np.r_[0, 1, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16.0], np.zeros(16))
