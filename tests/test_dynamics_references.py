"""The dynamic model against independent references, one physical ingredient each.

- a constant force moving on a damped Euler–Bernoulli beam on a Winkler foundation at
  0.3–0.8 of the critical speed (Frýba's steady state, evaluated here by its Fourier
  integral);
- the HHT-α integrator on undamped single-DOF oscillators: period and amplitude decay per
  cycle against the eigenvalues of the HHT-α amplification matrix written from Hilber,
  Hughes & Taylor (1977), and the closed form of the α = 0 (trapezoidal) period error;
- the car's natural frequencies against an eigen-analysis of the published masses and
  suspension, assembled here independently of railseat.vehicle;
- the pinned–pinned frequency of the rail on discrete supports.

The references are railseat.reference's (numpy/scipy only, no code shared with the model);
the checks that run the time integration run it with the compiled and the JIT kernel alike
(the ``kernel_mode`` fixture of conftest.py).
"""

import numpy as np
import pytest

from railseat import kernel
from railseat.reference import (
    damped_eigenvalues,
    half_car_damped_eigenvalues,
    hht_algorithmic_damping,
    hht_free_vibration,
    hht_principal_eigenvalue,
    moving_load_steady_state,
    pinned_pinned_frequency,
    trapezoidal_phase,
    winkler_critical_speed,
)
from railseat.simulation import RunConfig, simulate
from railseat.units import without_plausibility_checks

# --------------------------------------------------------------------------- Frýba
# Rail CHN60 (EI = 2.059e11·3.217e-5 N·m², m = 60.64 kg/m) on soft supports: k_f = 1.3e5 N/m
# at a = 0.6 m (k = 2.17e5 N/m²): β = (k/4EI)^¼ = 0.30 1/m, βa = 0.18 (the discrete supports
# act as a Winkler foundation to O((βa)⁴)), c_cr = (4kEI/m²)^¼ ≈ 198 m/s. Damping ratio of the
# foundation ζ = c/(2√(km)) = 0.2 with c = c_f/a.
EI = 2.059e11 * 3.217e-5
M_RAIL = 60.64
A_SP = 0.6
K_F = 1.3e5
K_W = K_F / A_SP
ZETA = 0.2
C_W = 2 * ZETA * np.sqrt(K_W * M_RAIL)
C_CR = winkler_critical_speed(EI, M_RAIL, K_W)
P_LOAD = 10e3


def fryba_steady_state(xi, v):
    """w(ξ) of EI w⁗ + m ẅ + c ẇ + k w = P δ(x − vt), ξ = x − vt (down +), by Frýba's
    Fourier integral (railseat.reference.moving_load_steady_state)."""
    return moving_load_steady_state(xi, v, bending_stiffness=EI, mass_per_length=M_RAIL,
                                    foundation_stiffness=K_W, foundation_damping=C_W,
                                    load=P_LOAD)


@pytest.fixture(scope="module")
def soft_track(tmp_path_factory):
    p = tmp_path_factory.mktemp("fryba") / "soft.toml"
    p.write_text(
        'name = "soft"\nrail = "chn60"\nbase = "rigid"\n[fastening]\n'
        f'stiffness = {K_F}\ndamping = {C_W * A_SP}\nspacing = {A_SP}\n', encoding="utf-8")
    return str(p)


@pytest.mark.parametrize("ratio", [0.3, 0.5, 0.8])
def test_moving_load_on_winkler_beam_matches_fryba(soft_track, ratio, kernel_mode):
    v = ratio * C_CR
    with without_plausibility_checks():  # a foundation far softer than any track
        cfg = RunConfig(vehicle="moving-loads", moving_loads=(P_LOAD,), track=soft_track,
                        speed=v, irregularity=(), rail_model="euler", margin=40.0,
                        ramp_length=80.0, n_measured=5)  # start transient decays
        ds = simulate(cfg)
    assert kernel.entry_points().kind == kernel_mode
    w = ds.rail_displacement.where(ds.in_zone, drop=True).values  # (t, 5)
    xf = ds.fastening_x.where(ds.in_zone, drop=True).values
    xi = ds.wheel_position.values[:, :1] - xf[None, :]  # load ahead of the fastening: ξ > 0
    xi_ref = np.linspace(-25, 25, 201)
    w_ref = fryba_steady_state(-xi_ref, v)  # deflection at x − vt = −(x_load − x_f)
    w_static = P_LOAD * (K_W / (4 * EI)) ** 0.25 / (2 * K_W)
    # dynamic amplification of the peak, and the whole profile, within 2 % of the peak
    amp_ref = w_ref.max() / w_static
    for j in range(xf.size):
        m = np.abs(xi[:, j]) < 25
        amp = w[m, j].max() / w_static
        assert amp == pytest.approx(amp_ref, rel=0.02), (ratio, j, amp, amp_ref)
        w_interp = np.interp(xi[m, j], xi_ref, w_ref)
        assert np.max(np.abs(w[m, j] - w_interp)) < 0.02 * w_ref.max()
    # the damped steady state lags: the peak is behind the load, more so at higher speed
    fine = np.linspace(-2, 2, 401)
    lag = fine[np.argmax(fryba_steady_state(-fine, v))]
    assert lag > 0.0
    # ... which the FE model shows too (its peak, refined by a parabola through 3 samples)
    j = 2
    m = np.abs(xi[:, j]) < 3
    k = int(np.argmax(w[m, j]))
    xs, ws = xi[m, j][k - 1:k + 2], w[m, j][k - 1:k + 2]
    c2, c1, _ = np.polyfit(xs, ws, 2)
    assert -c1 / (2 * c2) == pytest.approx(lag, abs=0.05)
    assert amp_ref > 1.0 + 0.3 * ratio**2  # and the speed amplifies the deflection


# --------------------------------------------------------------------------- HHT-α
def _sdof_bank(omegas, dt, alpha, n_steps):
    """Run railseat's time-stepping kernel on uncoupled single-DOF oscillators: the matrices
    of a small rigid-base track replaced by diagonal ones (one ω per DOF), no load."""
    import dataclasses

    import scipy.sparse as sp

    from railseat.params import load_track
    from railseat.solver import CoupledSystem
    from railseat.track import build_track
    from railseat.vehicle import MovingLoads

    model = build_track(load_track().rigid(), n_bays=8, elements_per_bay=1)
    n = model.K.shape[0]
    w = np.resize(np.asarray(omegas, float), n)
    fake = dataclasses.replace(model, M=sp.identity(n, format="csr"),
                               K=sp.diags(w**2, format="csr"), C=sp.csr_matrix((n, n)),
                               _cache={})
    meas = np.arange(model.fastening_x.size)
    sysm = CoupledSystem.prepare(fake, MovingLoads((1.0,)), dt=dt, speed=1e-3,
                                 x_wheel0=[model.rail_x[4]], alpha=alpha, measured=meas)
    u0 = np.ones(n)
    dofs, N = model.rail_shape(np.array([model.rail_x[4]]))
    sysm.set_state(u0, np.zeros(n), -(w**2) * u0, np.zeros(0), np.zeros(0), np.zeros(0),
                   np.zeros(1), dofs, N)
    out = {"F": np.zeros((n_steps, meas.size)), "P": np.zeros((n_steps, 1)),
           "wr": np.zeros((n_steps, meas.size)), "zv": np.zeros((n_steps, 0)),
           "eta": np.zeros((n_steps, 1))}
    sysm.run(n_steps, 1, out, 0)
    return w[model.fastening_rail_dof[meas]], out["wr"]


@pytest.mark.parametrize("alpha", [0.0, -0.05, -0.3])
def test_hht_kernel_follows_the_amplification_matrix(alpha, kernel_mode):
    dt, n_steps = 1e-3, 400
    omegas = 2 * np.pi * np.array([5.0, 40.0, 160.0])  # Ω = ωΔt = 0.03 … 1.0
    w, u = _sdof_bank(omegas, dt, alpha, n_steps)
    assert kernel.entry_points().kind == kernel_mode
    for j, om in enumerate(w):
        ref = hht_free_vibration(om * dt, alpha, n_steps)  # the amplification matrix's
        assert np.max(np.abs(u[:, j] - ref)) < 1e-9, (alpha, om)


@pytest.mark.parametrize("omega_dt", [0.05, 0.3, 1.0])
def test_hht_period_error_and_numerical_damping(omega_dt, kernel_mode):
    # α = 0 is the trapezoidal rule: |λ| = 1 and arg λ = 2·arctan(Ω/2) (closed form)
    principal = hht_principal_eigenvalue(omega_dt, 0.0)
    assert abs(principal) == pytest.approx(1.0, abs=1e-12)
    assert abs(np.angle(principal)) == pytest.approx(trapezoidal_phase(omega_dt), rel=1e-12)
    # α < 0 damps: the algorithmic damping ratio ξ̄ = −ln|λ|/arg λ is positive and, the
    # method being second-order accurate, grows as Ω³ for small Ω (Hilber et al. 1977)
    xi_bar = hht_algorithmic_damping

    for alpha in (-0.05, -0.3):
        assert xi_bar(omega_dt, alpha) > 0
        assert xi_bar(omega_dt, -0.3) > xi_bar(omega_dt, -0.05)
        if omega_dt <= 0.05:
            assert xi_bar(omega_dt, alpha) / xi_bar(omega_dt / 2, alpha) == pytest.approx(
                8.0, rel=0.02)
    # and the kernel shows that decay: amplitude after ~10 periods of the Ω = 0.3 oscillator
    dt = 1e-3
    om = omega_dt / dt
    per = int(round(2 * np.pi / omega_dt))  # steps per period
    n = 10 * per
    _, u0 = _sdof_bank([om], dt, 0.0, n)
    _, u1 = _sdof_bank([om], dt, -0.3, n)
    assert kernel.entry_points().kind == kernel_mode
    # no decay with α = 0 (peaks sampled to within (πΩ/… )² of the crest) …
    assert np.max(np.abs(u0[-per:, 0])) == pytest.approx(1.0, abs=0.5 * omega_dt ** 2)
    # … and with α = −0.3 the decay of the amplification matrix over the 10 periods
    rho = np.abs(hht_principal_eigenvalue(omega_dt, -0.3))
    assert np.max(np.abs(u1[-per:, 0])) == pytest.approx(rho ** (n - per / 2), rel=0.05)


# --------------------------------------------------------------------------- vehicle damping
def test_vehicle_damped_modes_against_independent_assembly():
    # the damped (complex) modes of the half car with the wheels held, against the same
    # symmetric/antisymmetric decomposition as the undamped check in test_vehicle_contact,
    # with the dashpots c1 (per axle box) and c2 (per bogie side) in place of the springs
    # (railseat.reference.half_car_damped_eigenvalues)
    from railseat.params import load_vehicle
    from railseat.vehicle import build_vehicle

    v = load_vehicle()
    veh = build_vehicle(v)
    free = np.setdiff1d(np.arange(veh.M.shape[0]), veh.wheel_dofs)
    M, C, K = (X[np.ix_(free, free)] for X in (veh.M, veh.C, veh.K))
    expected = half_car_damped_eigenvalues(v)
    got = damped_eigenvalues(M, C, K)
    assert np.allclose(got, expected, rtol=1e-8)


# --------------------------------------------------------------------------- track layers
def test_track_mass_and_damping_by_energy_identities():
    # for a uniform translation of the whole structure (w = 1 on every node, θ = 0) the
    # consistent mass matrices give the total mass, and the dissipation vᵀCv is the sum of
    # the dashpots that it strains plus the mass-proportional Rayleigh part of the bed;
    # a uniform rail velocity over a still bed strains only the fastenings
    from railseat.params import load_track
    from railseat.track import _rayleigh, build_track

    tr = load_track()
    n_bays = 20
    model = build_track(tr, n_bays=n_bays, elements_per_bay=4)
    n = model.K.shape[0]
    rail_w = np.arange(0, 2 * model.rail_x.size, 2)
    bed_w = np.setdiff1d(np.arange(0, n, 2), rail_w)
    length = n_bays * tr.fastening.spacing
    n_fast = model.fastening_x.size
    u = np.zeros(n)
    u[rail_w] = 1.0
    u[bed_w] = 1.0
    m_rail = tr.rail.mass_per_length * length
    m_bed = tr.trackbed.mass_per_length * length
    assert u @ model.M @ u == pytest.approx(m_rail + m_bed, rel=1e-12)
    al, _ = _rayleigh(tr.trackbed.damping_ratio, *tr.trackbed.rayleigh_frequencies)
    assert u @ model.C @ u == pytest.approx(n_fast * tr.subsoil.damping + al * m_bed, rel=1e-9)
    assert u @ model.K @ u == pytest.approx(n_fast * tr.subsoil.stiffness, rel=1e-9)
    r = np.zeros(n)
    r[rail_w] = 1.0
    assert r @ model.C @ r == pytest.approx(n_fast * tr.fastening.damping, rel=1e-9)
    assert r @ model.K @ r == pytest.approx(n_fast * tr.fastening.stiffness, rel=1e-9)
    assert r @ model.M @ r == pytest.approx(m_rail, rel=1e-12)


@pytest.mark.parametrize("rail_model", ["euler", "rayleigh", "timoshenko"])
def test_pinned_pinned_frequency(rail_model):
    # the mode of wavelength 2a has its nodes at the fastenings, which it leaves unstrained:
    # its frequency is that of a simply supported beam of span a, from the beam theory's
    # frequency equation for wavenumber k = π/a (hinged ends make it an exact FE mode)
    import scipy.linalg as sla

    from railseat.params import load_track
    from railseat.track import build_track

    tr = load_track().rigid()
    r, a = tr.rail, tr.fastening.spacing
    model = build_track(tr, n_bays=6, elements_per_bay=16, rail_model=rail_model)
    keep = np.setdiff1d(np.arange(model.K.shape[0]), [0, 2 * (model.rail_x.size - 1)])
    K = model.K.toarray()[np.ix_(keep, keep)]
    M = model.M.toarray()[np.ix_(keep, keep)]
    # railseat.reference.pinned_pinned_frequency: ω² = EI k⁴/(ρA + ρI k²), or the lower
    # root of ρIρA/κGA ω⁴ − (ρA + ρI k² + EIρA k²/κGA) ω² + EI k⁴ = 0 (Timoshenko)
    rI = 0.0 if rail_model == "euler" else r.rotary_inertia
    GA = r.shear_stiffness if rail_model == "timoshenko" else None
    f_pp = pinned_pinned_frequency(a, r.bending_stiffness, r.mass_per_length, rI, GA)
    lam, vec = sla.eigh(K, M)
    f = np.sqrt(np.abs(lam)) / (2 * np.pi)
    i = int(np.argmin(np.abs(f - f_pp)))
    assert f[i] == pytest.approx(f_pp, rel=1e-3)  # the FE error is O(h²): 6e-4 here
    # and it is the pinned-pinned mode: no deflection at the fastenings
    w_full = np.zeros(model.K.shape[0])
    w_full[keep] = vec[:, i]
    w_nodes = w_full[0:2 * model.rail_x.size:2]
    at_fast = w_full[model.fastening_rail_dof]
    assert np.max(np.abs(at_fast)) < 1e-6 * np.max(np.abs(w_nodes))
    if rail_model == "timoshenko":
        assert 900 < f_pp < 1200  # the range measured on metro track at 0.6 m spacing
