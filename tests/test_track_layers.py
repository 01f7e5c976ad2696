"""Track layers beyond the monolithic trackbed: ballasted track (Zhai's five-parameter
ballast model) and floating slab track, each checked against a reference that shares no
code with railseat.track (railseat.reference; sources: tests/REFERENCES.md, "Track
layers")."""

import numpy as np
import pytest
import scipy.linalg as sla

from railseat.lsr.static import static_lsr
from railseat.params import ParameterError, load_track
from railseat.reference import (
    ballast_flexibility,
    ballasted_track_matrices,
    double_beam_critical_speed,
    double_beam_steady_state,
    layered_support_reactions,
    point_receptance,
    segmented_slab_flexibility,
)
from railseat.track import build_track

N_BAYS = 60


def _ballast_flexibility(track, n):
    """Flexibility at the sleepers of n sleepers on ballast blocks with shear coupling on
    the subgrade (railseat.reference.ballast_flexibility)."""
    b, s = track.ballast, track.subsoil
    return ballast_flexibility(n, b.stiffness, b.shear_stiffness, s.stiffness)


def _slab_flexibility(track, offsets, centre_index):
    """Block-diagonal flexibility at the fastenings of free slab segments on isolators
    (railseat.reference.segmented_slab_flexibility); joints at x = (k·n − ½)·a as
    documented."""
    a = track.fastening.spacing
    slab, iso = track.slab, track.isolator
    idx = np.rint(offsets / a).astype(int) + centre_index  # model fastening numbers
    EI = slab.youngs_modulus * slab.width * slab.depth**3 / 12
    return segmented_slab_flexibility(idx, a, slab.segment_length, EI, iso.spacing,
                                      iso.stiffness)


def _fe_and_reference(track, positions, support):
    model = build_track(track, n_bays=N_BAYS, rail_model="euler")
    st = static_lsr(model, positions)
    offsets = st.fastening_offsets
    D = support(track, offsets)
    ref = layered_support_reactions(track.rail.bending_stiffness, track.fastening.stiffness,
                                    track.fastening.spacing, offsets, D, positions, 1.0)
    return st, offsets, ref


POSITIONS = [0.0, 0.15, 0.3, 1.2]


def test_ballasted_static_lsr_matches_flexibility_method():
    track = load_track("zhai-ballasted-main-line")
    for p in POSITIONS:
        st, offsets, ref = _fe_and_reference(
            track, [p], lambda t, o: _ballast_flexibility(t, o.size))
        near = np.abs(offsets) <= 6 * track.fastening.spacing
        np.testing.assert_allclose(st.ratio[0, near], ref[near], rtol=0, atol=2e-4)
    # the ballast and subgrade matter: the same rail on a rigid base shares differently
    rigid = static_lsr(build_track(track.rigid(), n_bays=N_BAYS, rail_model="euler"), [0.0])
    on_ballast = static_lsr(build_track(track, n_bays=N_BAYS, rail_model="euler"), [0.0])
    assert rigid.ratio.max() - on_ballast.ratio.max() > 0.02


def test_floating_slab_static_lsr_matches_transfer_matrix_solution():
    track = load_track("metro-floating-slab")
    centre = N_BAYS // 2
    for p in POSITIONS:
        st, offsets, ref = _fe_and_reference(
            track, [p], lambda t, o: _slab_flexibility(t, o, centre))
        near = np.abs(offsets) <= 8 * track.fastening.spacing
        np.testing.assert_allclose(st.ratio[0, near], ref[near], rtol=0, atol=2e-4)


@pytest.mark.parametrize("name", ["zhai-ballasted-main-line", "metro-floating-slab",
                                  "metro-damping-fastener"])
def test_static_equilibrium_every_track_type(name):
    st = static_lsr(load_track(name), [0.0, 0.17, 0.3])
    np.testing.assert_allclose(st.total(), 1.0, rtol=1e-9)


def _uniform(model, layer_values):
    """A DOF vector with w = value per layer (rotations zero)."""
    u = np.zeros(model.n_dof)
    is_w = np.ones(model.n_dof, bool)
    is_w[1:2 * model.rail_x.size:2] = False  # rail rotations
    if model.track.base == "floating-slab":
        start = 2 * model.rail_x.size
        is_w[start + 1::2] = False  # slab rotations
    for layer, val in layer_values.items():
        u[(model.dof_layer == layer) & is_w] = val
    return u


def test_floating_slab_masses_and_isolators_by_energy():
    """Rigid-body translation: no bending, so uᵀKu is the sum of the isolator stiffnesses
    (slab and rail together) or of isolators plus fastenings (slab alone), and uᵀMu the
    translating mass, ρ·b·h per metre of slab and m_r per metre of rail."""
    track = load_track("metro-floating-slab")
    model = build_track(track, n_bays=59)  # 60 fastenings = 10 whole segments
    slab, iso, f = track.slab, track.isolator, track.fastening
    n_seg = 10
    n_iso = n_seg * round(slab.segment_length / iso.spacing)
    slab_mass = slab.density * slab.width * slab.depth * slab.segment_length * n_seg
    rail_mass = track.rail.mass_per_length * model.length
    both = _uniform(model, {0: 1.0, 1: 1.0})
    np.testing.assert_allclose(both @ model.K @ both, n_iso * iso.stiffness, rtol=1e-9)
    np.testing.assert_allclose(both @ model.M @ both, slab_mass + rail_mass, rtol=1e-9)
    alone = _uniform(model, {1: 1.0})
    np.testing.assert_allclose(alone @ model.K @ alone,
                               n_iso * iso.stiffness + 60 * f.stiffness, rtol=1e-9)
    np.testing.assert_allclose(alone @ model.M @ alone, slab_mass, rtol=1e-9)
    np.testing.assert_allclose(alone @ model.C @ alone,
                               n_iso * iso.damping + 60 * f.damping
                               + _rayleigh_mass_part(slab) * slab_mass, rtol=1e-9)


def _rayleigh_mass_part(slab):
    w1, w2 = (2 * np.pi * f for f in slab.rayleigh_frequencies)
    return 2 * slab.damping_ratio * w1 * w2 / (w1 + w2)


def test_floating_slab_bounce_and_pitch_two_mass_systems():
    """One segment with its rail: the two lowest modes are the slab (with the rail riding on
    it) pitching and bouncing on the isolators. Bounce: the lower root of the two-mass
    system m_r·ẍ_r + k_f(x_r − x_s) = 0, m_s·ẍ_s + k_f(x_s − x_r) + k_i x_s = 0 (k_f, k_i
    summed over the segment; with the rail left out √(k_i/m_s)/2π); pitch: the same with
    rotational stiffnesses Σk·x² and inertias m·L²/12 (rail and slab rigid)."""
    track = load_track("metro-floating-slab")
    slab, iso, f = track.slab, track.isolator, track.fastening
    n_per = round(slab.segment_length / f.spacing)
    n_iso = round(slab.segment_length / iso.spacing)
    model = build_track(track, n_bays=n_per - 1)  # the fastenings of one segment
    w2, modes = sla.eigh(model.K.toarray(), model.M.toarray(), subset_by_index=[0, 1])
    f_fe = np.sqrt(w2) / (2 * np.pi)
    slab_w = modes[model.dof_layer == 1][0::2]
    uniform = np.ptp(slab_w, axis=0) < 0.02 * np.abs(slab_w).max(axis=0)
    assert uniform.tolist() == [False, True]  # pitch first, then bounce

    def lower_root(k_top, k_bottom, m_top, m_bottom):
        K = np.array([[k_top, -k_top], [-k_top, k_top + k_bottom]])
        return np.sqrt(sla.eigh(K, np.diag([m_top, m_bottom]), eigvals_only=True)[0]) / (2 * np.pi)

    ms = slab.mass_per_length * slab.segment_length
    mr = track.rail.mass_per_length * model.length
    x_f = f.spacing * (np.arange(n_per) - (n_per - 1) / 2)  # about the segment centre
    x_i = iso.spacing * (np.arange(n_iso) - (n_iso - 1) / 2)
    bounce = lower_root(n_per * f.stiffness, n_iso * iso.stiffness, mr, ms)
    pitch = lower_root(f.stiffness * (x_f**2).sum(), iso.stiffness * (x_i**2).sum(),
                       mr * model.length**2 / 12, ms * slab.segment_length**2 / 12)
    np.testing.assert_allclose(f_fe, [pitch, bounce], rtol=0.01)
    assert 8.0 < bounce < 12.0  # the parameter set's stated design target (about 10 Hz)
    np.testing.assert_allclose(np.sqrt(n_iso * iso.stiffness / ms) / (2 * np.pi), 9.90,
                               rtol=0.01)


def test_ballasted_receptance_matches_independent_assembly_at_a_few_frequencies():
    """The quick subset's share of the test below: the point receptance at 12 frequencies
    (24 dense complex solves, ≈ 0.3 s) of railseat's assembled model against the one
    railseat.reference.layers assembles independently."""
    track = load_track("zhai-ballasted-main-line")
    n_bays, epb = 30, 4
    model = build_track(track, n_bays=n_bays, elements_per_bay=epb, rail_model="euler")
    K, C, M = ballasted_track_matrices(track, n_bays, epb)
    freqs = np.geomspace(20, 1500, 12)
    ours = point_receptance(model.K.toarray(), model.C.toarray(), model.M.toarray(),
                            model.fastening_rail_dof[n_bays // 2], freqs)
    ref = point_receptance(K, C, M, 2 * epb * (n_bays // 2), freqs)
    np.testing.assert_allclose(ours, ref, rtol=1e-6)


@pytest.mark.slow  # 800 dense complex solves: 6 s alone, ≈ 100 s on 2 busy cores
def test_ballasted_receptance_matches_independent_assembly():
    """Point receptance above the central sleeper, 20–1500 Hz: railseat's assembled model
    against one written here, and its two peaks against a lumped chain of masses."""
    track = load_track("zhai-ballasted-main-line")
    n_bays, epb = 30, 4
    model = build_track(track, n_bays=n_bays, elements_per_bay=epb, rail_model="euler")
    Kr, Cr, Mr = model.K.toarray(), model.C.toarray(), model.M.toarray()
    K, C, M = ballasted_track_matrices(track, n_bays, epb)
    freqs = np.geomspace(20, 1500, 400)
    dof = 2 * epb * (n_bays // 2)
    ours = point_receptance(Kr, Cr, Mr, model.fastening_rail_dof[n_bays // 2], freqs)
    ref = point_receptance(K, C, M, dof, freqs)
    np.testing.assert_allclose(ours, ref, rtol=1e-6)
    # the peaks against a lumped model of one rail seat: rail (m_r·a) on the pad on the
    # sleeper on the ballast on the subgrade, three masses in a chain (no rail bending, no
    # shear coupling): its lowest root is the whole track bouncing on the subgrade, its
    # second the sleeper on the ballast
    peaks = [i for i in range(1, freqs.size - 1) if ours[i] > ours[i - 1] and ours[i] > ours[i + 1]]
    assert len(peaks) == 2
    kp, kb, kg = track.fastening.stiffness, track.ballast.stiffness, track.subsoil.stiffness
    chain = sla.eigh(np.array([[kp, -kp, 0], [-kp, kp + kb, -kb], [0, -kb, kb + kg]]),
                     np.diag([track.rail.mass_per_length * track.fastening.spacing,
                              track.sleeper.mass, track.ballast.mass]), eigvals_only=True)
    f_chain = np.sqrt(chain) / (2 * np.pi)
    np.testing.assert_allclose(freqs[peaks[0]], f_chain[0], rtol=0.03)
    np.testing.assert_allclose(freqs[peaks[1]], f_chain[1], rtol=0.10)


def test_layer_tables_are_required_and_checked(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text('name = "x"\nbase = "ballasted"\n[fastening]\nstiffness = "60 MN/m"\n'
                 'damping = 0\nspacing = "0.6 m"\n[sleeper]\nmass = "120 kg"\n')
    with pytest.raises(ParameterError, match=r"needs the table\(s\) \[ballast\], \[subsoil\]"):
        load_track(p)
    track = load_track("metro-floating-slab")
    with pytest.raises(ParameterError, match="whole number"):
        track.with_(slab={"segment_length": "3.9 m"})
    with pytest.raises(ParameterError, match="isolator.spacing"):
        track.with_(isolator={"spacing": "1.0 m"})
    with pytest.raises(ParameterError, match="continuous"):
        load_track("zhai-ballasted-main-line").with_(subsoil={"distribution": "continuous"})
    with pytest.raises(ParameterError, match="ballast_mass|plausible|kg"):
        load_track("zhai-ballasted-main-line").with_(ballast={"mass": "531.4 t"})


# ------------------------------------------------------------- floating slab, moving load
# A floating slab as long as the model (one segment) on an isolator under every fastening,
# no slab damping: at the long wavelengths that matter near the critical speed it is the
# double beam on Winkler layers (rail EI_r, m_r on k₁ = k_f/a, c₁ = c_f/a; slab EI_s, m_s
# on k₂ = k_i/a, c₂ = c_i/a), whose steady state under P moving at v is the Fourier
# integral below (Frýba's method for one beam, extended to two). c_cr is the minimum phase
# speed of its undamped dispersion relation (≈ 202 m/s for these values).
FST = dict(kf=40.73e6, cf=9.9e3, ki=3e6, ci=9.2e3, E=32.5e9, b=1.5, h=0.3, rho=2500.0,
           a=0.6)
EI_R, M_R = 2.059e11 * 3.217e-5, 60.64


def _layers():
    p = FST
    return dict(rail_bending_stiffness=EI_R, rail_mass=M_R,
                slab_bending_stiffness=p["E"] * p["b"] * p["h"] ** 3 / 12,
                slab_mass=p["rho"] * p["b"] * p["h"], upper_stiffness=p["kf"] / p["a"],
                lower_stiffness=p["ki"] / p["a"])


def _double_beam(xi, v, what, P=50e3):
    """Rail deflection ('w') or fastening force ('F' = k_f·Δw + c_f·dΔw/dt) at ξ = x − vt
    (railseat.reference.double_beam_steady_state)."""
    p = FST
    return double_beam_steady_state(
        xi, v, **_layers(), upper_damping=p["cf"] / p["a"], lower_damping=p["ci"] / p["a"],
        load=P, quantity="rail" if what == "w" else "layer force", spacing=p["a"])


def _critical_speed():
    return double_beam_critical_speed(**_layers())


@pytest.fixture(scope="module")
def long_slab(tmp_path_factory):
    p, path = FST, tmp_path_factory.mktemp("fst") / "fst.toml"
    path.write_text(
        f'name = "long-slab"\nrail = "chn60"\nbase = "floating-slab"\n[fastening]\n'
        f'stiffness = {p["kf"]}\ndamping = {p["cf"]}\nspacing = {p["a"]}\n[slab]\n'
        f'youngs_modulus = {p["E"]}\ndensity = {p["rho"]}\ndamping_ratio = 0.0\n'
        f'width = {p["b"]}\ndepth = {p["h"]}\nsegment_length = {600 * p["a"]}\n'
        f'[isolator]\nstiffness = {p["ki"]}\ndamping = {p["ci"]}\nspacing = {p["a"]}\n',
        encoding="utf-8")
    return str(path)


@pytest.mark.parametrize("ratio", [0.5, 0.8])
def test_floating_slab_moving_load_matches_double_beam_steady_state(long_slab, ratio,
                                                                    kernel_mode):
    from railseat import kernel
    from railseat.simulation import RunConfig, simulate
    from railseat.units import without_plausibility_checks

    c_cr = _critical_speed()
    assert 190 < c_cr < 215
    v = ratio * c_cr
    with without_plausibility_checks():  # 160 m/s: a numerical check, not a design case
        cfg = RunConfig(vehicle="moving-loads", moving_loads=(50e3,), track=long_slab,
                        speed=v, irregularity=(), rail_model="euler", margin=40.0,
                        ramp_length=80.0, n_measured=3)
        ds = simulate(cfg)
    assert kernel.entry_points().kind == kernel_mode
    zone = ds.in_zone.values
    w = ds.rail_displacement.values[:, zone]
    F = ds.fastening_force.values[:, zone]
    xi = ds.wheel_position.values[:, :1] - ds.fastening_x.values[zone][None, :]
    xi_ref = np.unique(np.r_[np.linspace(-30, 30, 241), np.linspace(-3, 3, 241)])
    w_ref, F_ref = _double_beam(-xi_ref, v, "w"), _double_beam(-xi_ref, v, "F")
    w_slow = _double_beam(np.zeros(1), 0.05 * c_cr, "w")[0]
    for j in range(w.shape[1]):
        m = np.abs(xi[:, j]) < 30
        assert w[m, j].max() == pytest.approx(w_ref.max(), rel=0.01)
        assert np.max(np.abs(w[m, j] - np.interp(xi[m, j], xi_ref, w_ref))) < 0.02 * w_ref.max()
        assert np.max(np.abs(F[m, j] - np.interp(xi[m, j], xi_ref, F_ref))) < 0.015 * F_ref.max()
    # near the critical speed the slab (and the rail on it) deflects far more than at rest
    assert w_ref.max() / w_slow > (1.3 if ratio == 0.8 else 1.05)
