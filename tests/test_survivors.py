"""One test for each physics change the mutation probe (benchmarks/physics_mutations.py) once
let pass, each of the quantity changed, against a value from its source or a closed form.

Each was seen to fail with its mutation applied (the probe's entries ``german_av``,
``lsr_dynamic_normalisation``, ``arema_diameter``, ``rsl_speed_kmh``,
``predict_dynamic_factor``, ``sato_default_roughness``)."""

import json

import numpy as np
import pytest
from scipy.integrate import quad
from typer.testing import CliRunner

from railseat.cli import app

runner = CliRunner()


# --- German high-speed vertical spectrum -------------------------------------------------

#: REFERENCES.md §4.2 [V] (four public codes; Zhai's book): A_v [m²·rad/m],
#: Ω_c, Ω_r [rad/m]
GERMAN_AV = {"low": 4.032e-7, "high": 10.80e-7}
GERMAN_WC, GERMAN_WR = 0.8246, 0.0206


def _german_tabulated(omega, level):
    """S_v(Ω) = A_v Ω_c²/((Ω² + Ω_r²)(Ω² + Ω_c²)) [m²/(rad/m)] with the tabulated A_v."""
    w2 = np.asarray(omega, float) ** 2
    return GERMAN_AV[level] * GERMAN_WC**2 / ((w2 + GERMAN_WR**2) * (w2 + GERMAN_WC**2))


@pytest.mark.parametrize("level", ["low", "high"])
def test_german_vertical_spectrum_has_the_tabulated_av(level):
    """The PSD railseat draws samples from (S_f = 2π S_Ω(2πf)), and the variance of the
    default 1–80 m band, against the tabulated low/high-interference A_v: the closed-form
    integral of the tabulated PSD (no code shared with railseat's quadrature)."""
    from railseat.irregularity import IrregularityComponent, german_vertical

    omega = np.array([0.05, 0.3, 0.8246, 2.0, 6.0])
    np.testing.assert_allclose(german_vertical(omega, level), _german_tabulated(omega, level),
                               rtol=1e-12)
    spec = IrregularityComponent(spectrum="german", level=level).spectrum_object()
    f = omega / (2 * np.pi)
    np.testing.assert_allclose(spec.psd_f(f[(f >= 1 / 80) & (f <= 1.0)]),
                               2 * np.pi * _german_tabulated(omega[(f >= 1 / 80) & (f <= 1.0)],
                                                             level), rtol=1e-12)
    # ∫S_f df = ∫S_Ω dΩ over Ω = 2π/80 … 2π/1 rad/m, by partial fractions:
    # A_v Ω_c²/(Ω_c² − Ω_r²) · [atan(Ω/Ω_r)/Ω_r − atan(Ω/Ω_c)/Ω_c]
    def F(w):
        return GERMAN_AV[level] * GERMAN_WC**2 / (GERMAN_WC**2 - GERMAN_WR**2) * (
            np.arctan(w / GERMAN_WR) / GERMAN_WR - np.arctan(w / GERMAN_WC) / GERMAN_WC)

    var = F(2 * np.pi / 1.0) - F(2 * np.pi / 80.0)
    assert spec.variance() == pytest.approx(var, rel=1e-9)
    # and quad of the tabulated form agrees (the closed form is not mistyped)
    assert quad(lambda w: _german_tabulated(w, level), 2 * np.pi / 80, 2 * np.pi,
                points=[GERMAN_WC], limit=200)[0] == pytest.approx(var, rel=1e-9)
    # RMS 2.07 mm (low) and 3.39 mm (high interference) over 1–80 m


# --- LSR with dynamic normalisation ------------------------------------------------------

@pytest.fixture(scope="module")
def rough_car():
    """One car at 80 km/h on the default irregularity: the wheel–rail forces vary by
    ±10–20 % about the static wheel load."""
    from railseat.simulation import RunConfig, simulate

    return simulate(RunConfig(n_measured=4, seed=1))


def test_dynamic_normalisation_divides_by_the_simulated_wheel_rail_force(rough_car):
    """normalise="dynamic" divides each fastening force by the wheel–rail force of the
    wheel at that time (Liu et al. 2021 §2.1, with P_j(t) for P₀). The fastening forces of
    the simulated run are replaced by F_i(t) = Σ_j P_j(t)·g(x_j(t) − x_i), the run's own
    wheel–rail forces P_j(t) times a known influence line g (a triangle of half-width 2a,
    so that the "single" method sees one wheel at a time): the dynamic LSR must be g
    exactly, while dividing by the static load gives g·P_j/P₀ instead."""
    from railseat.lsr.extract import extract_lsr

    ds = rough_car.copy(deep=True)
    a = float(ds.attrs["fastening_spacing"])
    Pd = ds.wheel_rail_force.values  # (T, nw)
    P0 = ds.static_wheel_load.values
    assert np.ptp(Pd / P0) > 0.1  # the wheel loads really vary

    def g(D):
        return 0.4 * np.clip(1 - np.abs(D) / (2 * a), 0, None)

    D = ds.wheel_position.values[:, None, :] - ds.fastening_x.values[None, :, None]
    ds["fastening_force"].values[:] = np.einsum("tj,tfj->tf", Pd, g(D))
    dyn = extract_lsr(ds, method="single", normalise="dynamic", x_max=1.9)
    assert dyn.lsr.size > 200
    np.testing.assert_allclose(dyn.lsr, g(dyn.x * a), rtol=1e-12, atol=1e-15)
    # the static normalisation differs by the wheel loads' variation (seen, not assumed)
    sta = extract_lsr(ds, method="single", normalise="static", x_max=1.9)
    assert np.max(np.abs(sta.lsr - g(sta.x * a))) > 0.01


# --- AREMA/Talbot factor in design-load ---------------------------------------------------

def test_arema_factor_of_design_load_takes_the_wheel_diameter(tmp_path, monkeypatch):
    """design-load's AREMA (Talbot) factor φ = 1 + 33V/(100D), V in mph, D the wheel
    **diameter** in inches (REFERENCES.md §3.2): the A-type car's
    wheel is 840 mm (GB 50157; the vehicle file's radius 0.42 m), at 100 km/h
    (62.137 mph, 33.071 in) φ = 1.62004. With the radius in place of the diameter it would
    be 2.240. The factors design_load computes are taken as it computes them, and the
    command stopped there (its simulations and bootstrap cost ≈ 10 s and test nothing
    here)."""
    from railseat import design_load as DL
    from railseat.params import load_consist

    R = load_consist("a-type-1car").cars[0].wheel_radius
    assert R == pytest.approx(0.42)
    expected = 1 + 33 * (100 / 1.609344) / (100 * (2 * R / 0.0254))
    assert expected == pytest.approx(1.62004, abs=1e-5)

    class Seen(Exception):
        pass

    real = DL.code_factors

    def spy(*args, **kwargs):
        raise Seen(real(*args, **kwargs))

    monkeypatch.setattr(DL, "code_factors", spy)
    with pytest.raises(Seen) as seen:
        DL.design_load(speed="100 km/h", replicates=2, n_measured=2, directory=tmp_path)
    factors, _ = seen.value.args[0]
    arema = next(f for f in factors if f.name == "AREMA (Talbot)")
    assert arema.value == pytest.approx(expected, rel=1e-12)


# --- rsl's speed through the real command ------------------------------------------------

@pytest.mark.parametrize("route", [[], ["--static-wheel-loads"]])
def test_rsl_moves_the_wheels_at_the_speed_given_in_km_per_h(tmp_path, route):
    """`rsl --speed "36 km/h"` must move every wheel at 10 m/s (36/3.6; 36 mph would be
    16.09 m/s), in the history it writes: the wheel positions' slope, and (static wheel
    loads: every fastening sees the same history) fastening 1's history is fastening 0's
    delayed by a/v = 0.6 m / 10 m/s = 60 ms. The simulated route's wheel loads come from a
    run at that speed (its statement says so)."""
    import xarray as xr

    out = tmp_path / "rsl.nc"
    r = runner.invoke(app, ["rsl", "liu2021", "--consist", "a-type-1car", "--speed",
                            "36 km/h", "--n-fastenings", "2", *route, "-o", str(out),
                            "--json"])
    assert r.exit_code == 0, r.output
    with xr.open_dataset(out) as ds:
        t = ds.time.values
        xw = ds.wheel_position.values
        R = ds.rail_seat_load.values
        statement = ds.attrs["wheel_loads"]
    v = np.diff(xw, axis=0) / np.diff(t)[:, None]
    np.testing.assert_allclose(v, 10.0, rtol=1e-9)
    if route:
        # the first time each fastening's load reaches half its peak, linearly interpolated
        def t_half(y):
            i = int(np.argmax(y >= 0.5 * y.max()))
            return t[i - 1] + (0.5 * y.max() - y[i - 1]) / (y[i] - y[i - 1]) * (t[i] - t[i - 1])

        assert t_half(R[:, 1]) - t_half(R[:, 0]) == pytest.approx(0.06, abs=1e-6)
    else:
        assert "36 km/h" in statement


# --- predict --dynamic-factor -------------------------------------------------------------

def test_predict_dynamic_factor_multiplies_the_rail_seat_load():
    """`predict --dynamic-factor 1.5` gives 1.5 × the static maximum rail seat load, which is
    γ(0)·P: the peak LSR times the wheel load 14.8 t·9.81/2 = 72.59 kN."""
    base = ["predict", "liu2021", "--fastening-stiffness", "40 MN/m", "--fastening-spacing",
            "0.6 m", "--axle-load", "14.8 t", "--json"]
    r1 = runner.invoke(app, base)
    r15 = runner.invoke(app, [*base, "--dynamic-factor", "1.5"])
    assert r1.exit_code == 0 and r15.exit_code == 0, r1.output + r15.output
    one, dyn = json.loads(r1.stdout), json.loads(r15.stdout)
    P = 14.8e3 * 9.81 / 2
    assert one["max_rail_seat_load_N"] == pytest.approx(one["peak_lsr"] * P, rel=1e-12)
    assert dyn["max_rail_seat_load_N"] == pytest.approx(1.5 * one["peak_lsr"] * P, rel=1e-12)


# --- the default short-wave roughness -----------------------------------------------------

def test_default_irregularity_carries_sato_roughness_of_23_um():
    """The default irregularity is FRA class 6 (1.524–304.8 m) + Sato A = 4.15e-8 over
    0.1–1 m (Zhai's value; REFERENCES.md §4.5 [D]: RMS
    √(A/2·(1/Ω_l² − 1/Ω_u²)) = 22.8 µm). The two bands do not overlap, so the part of a
    run's periodic sample at wavelengths below 1.2 m (its FFT, Parseval) is Sato's alone:
    its mean square is the closed form to the rounding of the FFT."""
    from railseat.irregularity import generate_profile
    from railseat.simulation import RunConfig

    comps = RunConfig().scenario.irregularity
    prof = generate_profile(list(comps), 1228.8, dx=0.01, seed=4)
    n = prof.z.size
    C = np.fft.rfft(prof.z) / n
    f = np.fft.rfftfreq(n, prof.dx)
    short = f > 1 / 1.2
    ms = 2 * np.sum(np.abs(C[short]) ** 2)
    wl, wu = 2 * np.pi / 1.0, 2 * np.pi / 0.1
    A = 4.15e-8
    assert ms == pytest.approx(A / 2 * (1 / wl**2 - 1 / wu**2), rel=1e-9)
    assert np.sqrt(ms) == pytest.approx(22.8e-6, rel=0.01)
