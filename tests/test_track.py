"""Track FE model and the static loading method.

Independent references: closed-form cantilever deflection (element check), the Winkler
closed form (βa small), and an Euler–Bernoulli flexibility solution on discrete springs
(railseat.reference.discrete_support_reactions, which shares no code with railseat.track).
"""

import numpy as np
import pytest

from railseat.lsr.classical import winkler_beta, winkler_rail_seat_lsr
from railseat.lsr.static import static_curve, static_lsr, static_reactions
from railseat.params import load_track
from railseat.reference import discrete_support_reactions
from railseat.track import build_track, timoshenko_element, timoshenko_shape
from railseat.units import without_plausibility_checks


@pytest.fixture(scope="module")
def track():
    return load_track("shijiazhuang-line1-monolithic")


def test_timoshenko_element_cantilever():
    # one element clamped at node 1, tip load P: w = PL³/(3EI) + PL/(κGA) (closed form)
    EI, kGA, L, P = 6.6e6, 2.4e8, 0.8, 1e4
    K, _ = timoshenko_element(EI, kGA, 60.0, 0.25, L)
    w = np.linalg.solve(K[2:, 2:], [P, 0.0])
    assert w[0] == pytest.approx(P * L**3 / (3 * EI) + P * L / kGA, rel=1e-12)
    assert w[1] == pytest.approx(P * L**2 / (2 * EI), rel=1e-12)


def test_element_mass_rigid_translation():
    # uᵀMu for a unit rigid translation is the element mass ρAL (any Φ)
    for kGA in (2.4e8, 1e6):
        _, M = timoshenko_element(6.6e6, kGA, 60.64, 0.25, 0.15)
        u = np.array([1.0, 0, 1.0, 0])
        assert u @ M @ u == pytest.approx(60.64 * 0.15, rel=1e-12)


def test_shape_functions():
    xi = np.linspace(0, 1, 11)
    N = timoshenko_shape(xi, 0.15, 0.3)
    assert np.allclose(N[:, 0] + N[:, 2], 1.0)  # rigid translation reproduced
    assert np.allclose(N[0], [1, 0, 0, 0]) and np.allclose(N[-1], [0, 0, 1, 0])


def test_equilibrium_and_symmetry_rigid_base(track):
    s = static_lsr(track.rigid(), [0.0, 0.3, 0.17])
    assert np.allclose(s.total(), 1.0, atol=1e-9)
    n = np.rint(s.fastening_offsets / 0.6).astype(int)
    r0 = dict(zip(n, s.ratio[0], strict=True))
    r_mid = dict(zip(n, s.ratio[1], strict=True))
    for k in range(1, 6):
        assert r0[k] == pytest.approx(r0[-k], abs=1e-12)
        assert r_mid[k] == pytest.approx(r_mid[1 - k], abs=1e-12)


def test_equilibrium_on_trackbed(track):
    model = build_track(track)
    s = static_lsr(model, [0.0, 0.21])
    assert np.allclose(s.total(), 1.0, atol=1e-9)  # all load passes through the fastenings
    centre = model.fastening_x[model.n_bays // 2]
    u = model.solve_static(model.load_vector(centre, 1.0))
    subsoil = track.subsoil.stiffness * u[model.fastening_base_dof]
    assert subsoil.sum() == pytest.approx(1.0, abs=1e-9)


def test_static_solution_is_nodally_exact_and_model_ends_do_not_matter(track):
    # the Friedman–Kosmatka element interpolates with the exact homogeneous solutions, so
    # for loads at nodes the static reactions do not depend on the mesh at all (which is
    # why mesh convergence is checked on the dynamic problem, in test_simulation.py)
    ref = static_lsr(track, [0.0, 0.3], elements_per_bay=16).ratio
    default = static_lsr(track, [0.0, 0.3]).ratio
    assert np.allclose(default, ref, rtol=0, atol=1e-9)
    longer = static_lsr(track, [0.0, 0.3], n_bays=120).ratio.max(axis=1)
    assert np.allclose(default.max(axis=1), longer, rtol=1e-6)


def test_against_independent_flexibility_solution(track):
    t = track.rigid()
    EI, kf, a = t.rail.bending_stiffness, t.fastening.stiffness, t.fastening.spacing
    for loads_at in ([0.0], [0.3], [0.0, 2.5], [0.13]):
        xi, R = discrete_support_reactions(EI, kf, a, loads_at, 1.0)
        ours = static_reactions(t, loads_at, 1.0, rail_model="euler")
        c = len(ours) // 2
        k = len(xi) // 2
        assert np.allclose(ours[c - 8: c + 9], R[k - 8: k + 9], atol=2e-6), loads_at


def test_published_discrete_support_values(track):
    # REFERENCES.md §2.11 [D] (an Euler–Bernoulli calculation made
    # separately from railseat): R(0..2) = 0.3784, 0.2507, 0.0874 over a support,
    # 0.3379, 0.1616, 0.0357 at mid-span; Bian (28.5 MN/m, 0.63 m) 0.3592, 0.2469, 0.0956.
    s = static_lsr(track.rigid(), [0.0, 0.3], rail_model="euler")
    sh0, shm = s.shares(0), s.shares(1)
    assert [round(sh0[k], 4) for k in (0, 1, 2)] == [0.3784, 0.2507, 0.0874]
    assert [round(shm[k], 4) for k in (0, -1, -2)] == [0.3379, 0.1616, 0.0357]
    b = static_lsr(load_track("bian2014-model-test").rigid(), [0.0], rail_model="euler").shares(0)
    assert [round(b[k], 4) for k in (0, 1, 2)] == [0.3592, 0.2469, 0.0956]


@pytest.mark.parametrize(("kf", "a"), [(5e6, 0.3), (10e6, 0.6)])
def test_euler_rigid_base_tends_to_winkler(track, kf, a):
    # The discrete support differs from Zimmermann's smeared one by the beam's flexibility
    # over one bay relative to the support: k_f a³/EI = 4(βa)⁴, so the relative error
    # is O((βa)⁴). We allow (βa)⁴/20 (observed ≈ (βa)⁴/130).
    t = track.rigid().with_(fastening={"stiffness": kf, "spacing": a})
    EI = t.rail.bending_stiffness
    ba = winkler_beta(EI, kf, a) * a
    s = static_lsr(t, [0.0], rail_model="euler", n_bays=int(36 / a) // 2 * 2)
    peak = s.ratio[0].max()
    assert peak == pytest.approx(float(winkler_rail_seat_lsr(0.0, EI, kf, a)), rel=ba**4 / 20)


def test_timoshenko_tends_to_euler(track):
    with without_plausibility_checks():  # a numerical limit, not a rail
        stiff = track.rigid().with_(rail={**track.rail.model_dump(), "shear_modulus": 1e22})
    e = static_lsr(track.rigid(), [0.0, 0.3], rail_model="euler").ratio
    t = static_lsr(stiff, [0.0, 0.3], rail_model="timoshenko").ratio
    assert np.allclose(t, e, atol=1e-9)
    # with κ = 0.4 the shear flexibility concentrates the load: peak share rises
    soft = static_lsr(track.rigid(), [0.0], rail_model="timoshenko").ratio.max()
    assert soft > e[0].max()


def test_bogie_superposition_equals_direct_solution(track):
    pos = np.array([-1.25, 1.25])
    loads = np.array([72.6e3, 70.1e3])
    direct = static_reactions(track, pos, loads)
    s = static_lsr(track, pos)
    superposed = loads @ s.ratio
    assert np.allclose(direct, superposed, rtol=1e-10, atol=1e-6)
    assert direct.sum() == pytest.approx(loads.sum(), rel=1e-9)


def test_static_curve_and_counts(track):
    D, g = static_curve(track)
    assert D.min() == pytest.approx(-1.8) and D.max() == pytest.approx(1.8)
    assert g[np.argmin(np.abs(D))] == pytest.approx(g.max())
    assert np.allclose(g, g[::-1], atol=1e-12)
    s = static_lsr(track, [0.0, 0.3])
    # paper §2.3: five fastenings above a fastening, six at mid-span
    assert (s.sharing_count(0), s.sharing_count(1)) == (5, 6)


def test_bad_positions(track):
    with pytest.raises(ValueError, match="n_bays"):
        static_lsr(track, [15.0])
    with pytest.raises(ValueError, match="finite"):
        static_lsr(track, [np.nan])
    with pytest.raises(ValueError, match="rail_model"):
        build_track(track, rail_model="beam")
    with pytest.raises(ValueError, match="outside the rail"):
        build_track(track).rail_shape([-1.0])


def test_continuous_subsoil_option(track):
    cont = track.with_(subsoil={"distribution": "continuous"})
    s_d = static_lsr(track, [0.0, 0.3])
    s_c = static_lsr(cont, [0.0, 0.3])
    assert np.allclose(s_c.total(), 1.0, atol=1e-9)
    # a stiff bed spreads the load: the subsoil model hardly changes the LSR (paper: k_s
    # of almost no influence)
    assert np.allclose(s_c.ratio, s_d.ratio, atol=1e-3)
    # the Winkler foundation carries the whole load: its nodal forces sum to P
    model = build_track(cont)
    centre = model.fastening_x[model.n_bays // 2]
    u = model.solve_static(model.load_vector(centre, 1.0))
    n_rail = 2 * model.rail_x.size
    with without_plausibility_checks():  # isolate the trackbed's own matrix
        K_tb_only = build_track(cont.with_(subsoil={"stiffness": 1e-300})).K
    f_sub = (model.K - K_tb_only) @ u
    assert f_sub[n_rail::2].sum() == pytest.approx(1.0, rel=1e-9)


def test_trackbed_rayleigh_damping_ratio():
    # ζ(ω) = α/(2ω) + βω/2 must equal ζ_t at both reference frequencies (closed form)
    from railseat.track import _rayleigh

    zeta, f1, f2 = 0.05, 5.0, 200.0
    al, be = _rayleigh(zeta, f1, f2)
    for f in (f1, f2):
        w = 2 * np.pi * f
        assert al / (2 * w) + be * w / 2 == pytest.approx(zeta, rel=1e-12)
    w = 2 * np.pi * np.sqrt(f1 * f2)  # and below ζ_t in between
    assert al / (2 * w) + be * w / 2 < zeta


@pytest.mark.parametrize("xi", [0.25, 0.5, 0.8])
def test_shape_functions_give_exact_cantilever_deflection(xi):
    # one element clamped at node 1, unit load at s = ξL through the consistent load vector
    # N(ξ): the tip deflection must equal the closed form s²(3L − s)/(6EI) + s/(κGA)
    # (Timoshenko cantilever, load at s), which checks N against K independently
    EI, kGA, L = 6.6e6, 2.4e8, 0.8
    K, _ = timoshenko_element(EI, kGA, 60.0, 0.25, L)
    phi = 12 * EI / (kGA * L * L)
    N = timoshenko_shape(xi, L, phi)
    w = np.linalg.solve(K[2:, 2:], N[2:])
    s = xi * L
    assert w[0] == pytest.approx(s**2 * (3 * L - s) / (6 * EI) + s / kGA, rel=1e-12)


@pytest.mark.parametrize("n, m, reach", [(9, 60, 9), (400, 3000, 6), (3000, 300, 3000)])
def test_coo_matrix_is_the_sparse_matrix_of_its_triplets(rng, n, m, reach):
    """track.CooMatrix (the track's K, C, M without scipy.sparse): duplicates summed and
    exact zeros dropped as scipy does, entries in row-major order; products, sums, indexing
    and dense form equal to scipy's matrix of the same triplets (narrow and wide bands,
    few and many duplicates); several matrices on one set of coordinates each as alone."""
    import scipy.sparse as sp

    from railseat.track import CooMatrix

    r = rng.integers(0, n - 1, m)  # row n − 1 only for the duplicates below
    c = np.clip(r + rng.integers(-reach, reach + 1, m), 0, n - 1)
    v = rng.standard_normal(m)
    v[:5] = 0.0
    r[10:14], c[10:14], v[10:14] = n - 1, n - 3, [1.0, -1.0, 2.0, -2.0]  # duplicates, sum 0
    A = CooMatrix.from_triplets(r, c, v, (n, n))
    S = sp.coo_matrix((v, (r, c)), shape=(n, n)).tocsr()
    S.sum_duplicates()
    S.eliminate_zeros()
    assert A.nnz == S.nnz and not np.any(A.row == n - 1)
    assert np.all(np.diff(A.row * n + A.col) > 0)
    # several matrices on the same coordinates at once: each as it is alone
    w = rng.standard_normal(m)
    for X, d in zip(CooMatrix.from_shared_triplets(r, c, [v, w], (n, n)), (v, w), strict=True):
        Y = CooMatrix.from_triplets(r, c, d, (n, n))
        for part in ("row", "col", "data"):
            np.testing.assert_array_equal(getattr(X, part), getattr(Y, part))
    np.testing.assert_array_equal(A.toarray(), S.toarray())
    x, X = rng.standard_normal(n), rng.standard_normal((n, 3))
    np.testing.assert_allclose(A @ x, S @ x, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(A @ X, S @ X, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(x @ A, x @ S, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(X.T @ A, X.T @ S, rtol=1e-14, atol=1e-14)
    assert abs((A - S) - (A.tocsr() - S)).max() == 0
    np.testing.assert_array_equal((A + A).toarray(), 2 * S.toarray())
    assert A[2, 5] == S[2, 5]
    np.testing.assert_array_equal(A.diagonal(), S.diagonal())
    np.testing.assert_array_equal(A.tocsc().toarray(), S.toarray())


def test_diagonal_storage_refuses_an_unsymmetric_matrix_or_one_beyond_its_band():
    """The kernel's layout of K and C, B[d, i] = A[i, i + d], from the coordinates (in a
    DOF order) through solver.symmetric_band and band_diagonals, refused where A ≠ Aᵀ or A
    reaches beyond the band."""
    from railseat.solver import band_diagonals, symmetric_band
    from railseat.track import CooMatrix

    def upper_diagonals(A, u, order=None):
        return band_diagonals(symmetric_band(A, u, order))

    dense = np.array([[4.0, 1.0, 0.0], [1.0, 5.0, 2.0], [0.0, 2.0, 6.0]])
    r, c = np.nonzero(dense)
    A = CooMatrix.from_triplets(r, c, dense[r, c], (3, 3))
    B = upper_diagonals(A, 1)
    np.testing.assert_array_equal(B, [[4.0, 5.0, 6.0], [1.0, 2.0, 0.0]])
    order = np.array([2, 1, 0])
    np.testing.assert_array_equal(upper_diagonals(A, 1, order), [[6.0, 5.0, 4.0],
                                                                  [2.0, 1.0, 0.0]])
    skew = dense.copy()
    skew[0, 1] = 1.5
    r, c = np.nonzero(skew)
    with pytest.raises(ValueError, match="not symmetric"):
        upper_diagonals(CooMatrix.from_triplets(r, c, skew[r, c], (3, 3)), 1)
    wide = dense.copy()
    wide[0, 2] = wide[2, 0] = 1.0
    r, c = np.nonzero(wide)
    with pytest.raises(ValueError, match="beyond the band 1"):
        upper_diagonals(CooMatrix.from_triplets(r, c, wide[r, c], (3, 3)), 1)


def test_a_matrix_without_equilibrium_is_refused_naming_the_track():
    """The banded Cholesky of the static stiffness and of the effective matrix refuses a
    matrix that is not positive definite with the track named (no LAPACK-style code,
    no traceback from inside the kernel)."""
    import dataclasses

    from railseat.errors import RuntimeFailure
    from railseat.params import ParameterError
    from railseat.solver import CoupledSystem
    from railseat.track import CooMatrix
    from railseat.vehicle import MovingLoads

    m = build_track(load_track(), n_bays=10)
    neg = lambda A: CooMatrix(A.row, A.col, -A.data, A.shape)  # noqa: E731
    soft = dataclasses.replace(m, K=neg(m.K), _cache={})
    with pytest.raises(ParameterError, match=r"track 'shijiazhuang-line1-monolithic': its "
                       r"stiffness matrix is not positive definite"):
        soft.solve_static(soft.load_vector([3.0], [1.0]))
    light = dataclasses.replace(m, M=neg(m.M), K=neg(m.K), C=neg(m.C), _cache={})
    with pytest.raises(RuntimeFailure, match=r"the effective matrix .* at dt = 0.0005 s is "
                       r"not positive definite"):
        CoupledSystem.prepare(light, MovingLoads((1.0,)), dt=5e-4, speed=10.0,
                              x_wheel0=[3.0])
