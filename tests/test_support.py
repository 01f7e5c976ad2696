"""Support stiffness per rail seat and critical speed (railseat.support)."""

from __future__ import annotations

import numpy as np
import pytest

from railseat.errors import InputError
from railseat.params import Track, load_track
from railseat.support import (
    CriticalSpeed,
    SupportStiffness,
    critical_speed,
    dispersion,
    support_stiffness,
)

SHIPPED = ["shijiazhuang-line1-monolithic", "zhai-ballasted-main-line", "metro-floating-slab",
           "metro-damping-fastener", "bian2014-model-test"]


def _closed_form(k: float, EI: float, m: float) -> tuple[float, float]:
    """Beam on a Winkler foundation k [N/m²]: c = (4kEI/m²)^¼ at ξ = (k/EI)^¼
    (Kenney 1954; Frýba 1999 §8)."""
    return (4.0 * k * EI / m**2) ** 0.25, (k / EI) ** 0.25


# --- support stiffness ---------------------------------------------------------------

def test_ballasted_series_stiffness_by_hand():
    s = support_stiffness(load_track("zhai-ballasted-main-line"))
    # Zhai et al. 2004: pad 65 MN/m, ballast 137.75 MN/m, subgrade 77.5 MN/m in series
    by_hand = 1.0 / (1.0 / 65e6 + 1.0 / 137.75e6 + 1.0 / 77.5e6)
    assert s.value == pytest.approx(by_hand, rel=1e-12)
    assert round(s.value / 1e6, 2) == 28.13
    assert s.layers == ("fastening", "ballast", "subsoil")
    assert s.rigid_base is False
    assert s.label == ("pad, ballast and subgrade in series: 28.1 MN/m "
                       "(ballast shear coupling neglected)")


@pytest.mark.parametrize("name", ["shijiazhuang-line1-monolithic", "metro-floating-slab"])
def test_continuous_beam_support_is_the_pad_on_a_rigid_base(name):
    track = load_track(name)
    s = support_stiffness(track)
    assert isinstance(s, SupportStiffness)
    assert s.value == track.fastening.stiffness
    assert s.layers == ("fastening",) and s.rigid_base is True
    assert "pad alone on a rigid base (the support is a continuous beam: trackbed/slab)" \
        in s.label
    assert f"{track.fastening.stiffness / 1e6:.1f} MN/m" in s.label


def test_rigid_support_is_the_pad():
    track = load_track("zhai-ballasted-main-line").rigid()
    s = support_stiffness(track)
    assert (s.value, s.layers, s.rigid_base) == (65e6, ("fastening",), True)
    assert s.label == "pad alone on a rigid base: 65.0 MN/m"


# --- dispersion and critical speed ---------------------------------------------------

def test_rigid_dispersion_is_the_beam_on_winkler_foundation():
    track = load_track().rigid()
    r, a = track.rail, track.fastening.spacing
    xi = np.array([0.1, 1.0, 3.0])
    w = dispersion(track, xi)
    assert w.shape == (3, 1)
    k = track.fastening.stiffness / a
    assert w[:, 0] == pytest.approx(np.sqrt((r.bending_stiffness * xi**4 + k)
                                            / r.mass_per_length), rel=1e-12)


@pytest.mark.parametrize("name", SHIPPED)
def test_rigid_base_closed_form(name):
    track = load_track(name).rigid()
    c = critical_speed(track)
    v, xi = _closed_form(track.fastening.stiffness / track.fastening.spacing,
                         track.rail.bending_stiffness, track.rail.mass_per_length)
    assert c.speed == pytest.approx(v, rel=1e-6)
    assert c.wavenumber == pytest.approx(xi, rel=1e-4)
    assert c.speed_kmh == pytest.approx(3.6 * c.speed)


def _two_beams_by_hand(EI1, m1, k1, EI2, m2, k2):
    """Minimum over a dense grid of the lowest root of the 2×2 determinant
    m1 m2 ω⁴ − (m1 K22 + m2 K11) ω² + (K11 K22 − K12²) = 0, K11 = EI1 ξ⁴ + k1,
    K22 = EI2 ξ⁴ + k1 + k2, K12 = −k1; ω₁² = 2C / (B + √(B² − 4AC)) (stable root)."""
    xi = np.logspace(-3, 2, 400_001)
    K11, K22 = EI1 * xi**4 + k1, EI2 * xi**4 + k1 + k2
    A, B, C = m1 * m2, m1 * K22 + m2 * K11, K11 * K22 - k1**2
    w1 = np.sqrt(2 * C / (B + np.sqrt(B * B - 4 * A * C)))
    c = w1 / xi
    i = np.argmin(c)
    return c[i], xi[i]


@pytest.mark.parametrize("name", ["shijiazhuang-line1-monolithic", "metro-damping-fastener",
                                  "metro-floating-slab"])
def test_two_layer_tracks_against_the_hand_determinant(name):
    track = load_track(name)
    r, a = track.rail, track.fastening.spacing
    if track.base == "trackbed":
        beam, k2 = track.trackbed, track.subsoil.stiffness / a
    else:
        beam, k2 = track.slab, track.isolator.stiffness / track.isolator.spacing
    v, xi = _two_beams_by_hand(r.youngs_modulus * r.second_moment, r.mass_per_length,
                               track.fastening.stiffness / a,
                               beam.youngs_modulus * beam.width * beam.depth**3 / 12,
                               beam.density * beam.width * beam.depth, k2)
    c = critical_speed(track)
    assert c.speed == pytest.approx(v, rel=1e-7)
    assert c.wavenumber == pytest.approx(xi, rel=1e-3)


def test_stiff_pad_trackbed_tends_to_the_combined_beam():
    """k_f/a ≫ k_s/a: rail and trackbed move as one beam EI_r + EI_t, m_r + m_t on k_s/a."""
    track = load_track().with_(fastening={"stiffness": "1000 MN/m"},
                               subsoil={"stiffness": "0.1 MN/m"})
    tb, r, a = track.trackbed, track.rail, track.fastening.spacing
    v, xi = _closed_form(track.subsoil.stiffness / a,
                         r.bending_stiffness + 35500e6 * 1.2 * 0.4**3 / 12,
                         r.mass_per_length + 2500 * 1.2 * 0.4)
    assert tb.mass_per_length == 1200.0
    c = critical_speed(track)
    assert c.speed == pytest.approx(v, rel=1e-4)
    assert c.wavenumber == pytest.approx(xi, rel=1e-3)
    assert c.speed < v  # the pad's compliance only lowers it


def _ballasted_det(track, xi, v):
    """det(K(ξ) − v²ξ² M) of rail — k_f/a — M_s/a — k_b/a — M_b/a (+ k_w a ξ²) — k_s/a,
    written out."""
    a, r = track.fastening.spacing, track.rail
    kf, kb, ks = (track.fastening.stiffness / a, track.ballast.stiffness / a,
                  track.subsoil.stiffness / a)
    w2 = (v * xi) ** 2
    K = np.array([[r.bending_stiffness * xi**4 + kf - w2 * r.mass_per_length, -kf, 0.0],
                  [-kf, kf + kb - w2 * track.sleeper.mass / a, -kb],
                  [0.0, -kb, kb + ks + track.ballast.shear_stiffness * a * xi**2
                   - w2 * track.ballast.mass / a]])
    return np.linalg.det(K)


def test_ballasted_speed_is_a_tangency_of_the_hand_determinant():
    """At (ξ*, v_cr) the load line ω = vξ touches a branch: ξ* is a double root of
    det(K(ξ) − v²ξ²M), so the determinant keeps its sign on both sides of it."""
    track = load_track("zhai-ballasted-main-line")
    c = critical_speed(track)
    f0 = _ballasted_det(track, c.wavenumber, c.speed)
    fm = _ballasted_det(track, c.wavenumber * 0.99, c.speed)
    fp = _ballasted_det(track, c.wavenumber * 1.01, c.speed)
    assert np.sign(fm) == np.sign(fp)
    assert abs(f0) < 1e-3 * min(abs(fm), abs(fp))
    # and it is the phase velocity of a real branch there
    w = dispersion(track, np.array([c.wavenumber]))[0]
    assert np.min(np.abs(w - c.speed * c.wavenumber)) < 1e-9 * c.speed * c.wavenumber
    assert "branch 3" in c.note and "k_w·a·ξ²" in c.note
    # the shear coupling only adds stiffness
    assert critical_speed(track, ballast_shear=False).speed < c.speed


def test_ballasted_lowest_branch_has_no_tangency():
    """The sleeper and ballast masses have no bending: the lowest branch flattens and its
    phase velocity keeps falling, so the critical speed is not its infimum (0)."""
    track = load_track("zhai-ballasted-main-line")
    xi = np.logspace(-2, 2, 2001)
    c1 = dispersion(track, xi)[:, 0] / xi
    assert np.all(np.diff(c1) < 0)
    assert critical_speed(track).speed > 10 * c1[-1]


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_tracks(name):
    track = load_track(name)
    c = critical_speed(track)
    assert isinstance(c, CriticalSpeed)
    assert np.isfinite(c.speed) and c.speed > 0 and c.wavenumber > 0
    assert "damping ignored" in c.note
    if track.base in ("trackbed", "floating-slab"):
        # a flexible layer under the pads only lowers the lowest branch (Rayleigh)
        assert c.speed < critical_speed(track.rigid()).speed


def test_floating_slab_is_the_lowest_and_bounded():
    speeds = {n: critical_speed(load_track(n)).speed for n in SHIPPED}
    assert min(speeds, key=speeds.get) == "metro-floating-slab"
    slab = load_track("metro-floating-slab")
    c = critical_speed(slab)
    # upper bound: the continuous slab with the rail rigidly on it (pads infinitely stiff)
    v, _ = _closed_form(6.9e6 / 1.2, slab.rail.bending_stiffness + 32500e6 * 1.5 * 0.4**3 / 12,
                        slab.rail.mass_per_length + 2500 * 1.5 * 0.4)
    assert 0.99 * v < c.speed < v
    low = float(c.note.split("bending neglected ")[1].split(" m/s")[0])
    assert 0 < low < c.speed
    assert "upper bound" in c.note and "joints matter" in c.note


# --- bad input -----------------------------------------------------------------------

@pytest.mark.parametrize("func", [support_stiffness, critical_speed])
def test_track_missing_its_layer(func):
    ok = load_track("zhai-ballasted-main-line")
    broken = Track.model_construct(**{**dict(ok), "sleeper": None})
    if func is support_stiffness:
        broken = Track.model_construct(**{**dict(ok), "ballast": None})
    with pytest.raises(InputError, match=r"base = 'ballasted' but no \[(sleeper|ballast)\]"
                       r" table.*plausible"):
        func(broken)


def test_floating_slab_missing_isolators_and_not_a_track():
    ok = load_track("metro-floating-slab")
    broken = Track.model_construct(**{**dict(ok), "isolator": None})
    with pytest.raises(InputError, match=r"no \[isolator\] table.*MN/m"):
        critical_speed(broken)
    with pytest.raises(InputError, match="dispersion: track must be a railseat.params.Track"):
        dispersion("metro-floating-slab", [1.0])
