"""Time integration of the vehicle–track system: HHT-α with one factorisation, Hertz contact.

Scheme. The track (rail + trackbed + subsoil) and the vehicle are linear with constant
matrices; only the wheel–rail contact is nonlinear. Both are integrated by the HHT-α
method (Hilber, Hughes & Taylor 1977), unconditionally stable and second-order accurate,
with numerical damping of the highest (mesh) frequencies for α < 0 (α = 0 is Newmark's
average acceleration). In acceleration form,

    S a_{n+1} = (1+α)F_{n+1} − αF_n − K((1+α)ũ − αu_n) − C((1+α)ṽ − αv_n),
    S = M + (1+α)(γΔt C + βΔt² K),  β = (1−α)²/4, γ = (1−2α)/2,
    ũ = u_n + Δt v_n + Δt²(½−β) a_n,  ṽ = v_n + Δt(1−γ) a_n,

so S is factorised once, with the DOFs ordered along the track: by blocks of 12 DOFs
(block LDLᵀ, :func:`block_tridiagonal_factor`; each step's solve is then a chain of small
dense mat-vecs that vectorise) where S's half bandwidth is at most 12, else as an envelope
(skyline) Cholesky factor. S, its factor, the influence columns and K and C in the
kernel's storage depend on the track model, Δt and α only: :func:`track_layouts` prepares
them once for the runs that share them. With a
moving window of track (:class:`MovingWindow`) the state is shifted by one period of the
track as the vehicle advances and S, its factor and the influence columns stay. The
contact forces p_{n+1} enter F_{n+1} linearly through the shape functions B (rail) and the
wheel DOFs E (vehicle); their effect on the compressions is δ = δ* − Φ p with the
contact flexibility Φ = (1+α)βΔt² (Bᵀ S⁻¹ B + Eᵀ S_v⁻¹ E), built each step from a
precomputed rail block of S⁻¹. The Hertz law p = (max(δ, 0)/G)^{3/2} is then solved by a
few Newton iterations on the n_w unknowns only — the contact is implicit (no contact
stiffness stability limit), the structure needs no refactorisation.

Why hand-written: no library integrates a banded linear system with a small nonlinear
contact block this way at O(DOF) cost per step; the kernel (:mod:`railseat.kernel`) is
compiled (ahead of time, or by numba's JIT) and called in chunks so that progress bars,
Ctrl-C and divergence checks run between chunks.

A reference implementation of the same scheme in plain numpy/scipy
(:func:`integrate_reference`) is kept to test the compiled kernel.

References
----------
H.M. Hilber, T.J.R. Hughes, R.L. Taylor, "Improved numerical dissipation for time
integration algorithms in structural dynamics", Earthquake Eng. Struct. Dyn. 5:283–292,
1977.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from railseat import kernel
from railseat.errors import RuntimeFailure
from railseat.kernel import structs
from railseat.track import POSITION_GRID, CooMatrix, position_key, track_dof_order

__all__ = ["ContactNotConverged", "CoupledSystem", "IntegrationState", "MovingWindow",
           "SimulationDiverged", "TrackLayouts", "hht_parameters", "integrate_reference",
           "shift_maps", "track_layouts", "vehicle_system"]


class SimulationDiverged(RuntimeFailure):
    """The integration produced NaN/inf or a runaway response."""


class ContactNotConverged(RuntimeFailure):
    """The Newton iteration of the wheel–rail contact forces did not converge in a step."""


#: Newton iterations allowed per step for the contact forces (about 3 are needed).
NEWTON_MAX_ITER = 50

#: Layout of ``CoupledSystem.stats`` (filled by the kernel).
STAT_NEWTON_ITERATIONS = 0
STAT_NOT_CONVERGED = 1  # steps whose contact Newton did not converge
STAT_FIRST_NOT_CONVERGED = 2  # its first step (−1: none)
STAT_NOT_CONVERGED_WHEEL = 3  # the wheel with the largest last correction there
STAT_LOST_CONTACT = 4  # wheel-steps with no contact (P = 0)
STAT_FIRST_LOST_CONTACT = 5  # first step with a wheel off the rail (−1: none)
STAT_LOST_CONTACT_WHEEL = 6  # that wheel
N_STATS = 7


def hht_parameters(alpha: float) -> tuple[float, float]:
    """(β, γ) of the HHT-α method for −1/3 ≤ α ≤ 0: β = (1 − α)²/4, γ = (1 − 2α)/2
    (Hilber, Hughes & Taylor, *Earthq. Eng. Struct. Dyn.* 5, 1977, 283–292; α = 0 is
    Newmark's average acceleration, β = 1/4, γ = 1/2)."""
    if not -1 / 3 <= alpha <= 0:
        raise ValueError(f"HHT alpha must be in [-1/3, 0], got {alpha}")
    return (1 - alpha) ** 2 / 4, (1 - 2 * alpha) / 2


# --------------------------------------------------------------------------- kernel layouts
def _fill_windows(*args) -> float:
    """The kernel's ``_fill_windows`` (:mod:`railseat.kernel.source`), as loaded."""
    return kernel.entry_points().fill_windows(*args)

def symmetric_band(A, u: int, order: np.ndarray | None = None) -> np.ndarray:
    """LAPACK upper band storage of a symmetric matrix (:func:`railseat.kernel.upper_band`,
    rows and columns in ``order``), refused if A ≠ Aᵀ or A reaches beyond the band u."""
    coo = A.tocoo()
    upper = kernel.upper_band(coo, order, u)
    # Aᵀ's upper triangle is A's lower one
    lower = kernel.upper_band(CooMatrix(coo.col, coo.row, coo.data, A.shape[::-1]), order, u)
    asym = np.abs(upper[:-1] - lower[:-1]).max() if u else 0.0
    if asym > 1e-12 * max(np.abs(upper).max(), 1e-300):
        raise ValueError(f"matrix is not symmetric (|A − Aᵀ| up to {asym:.3g})")
    return upper


def band_diagonals(ab: np.ndarray) -> np.ndarray:
    """The kernel's diagonal storage B[d, i] = A[i, i + d] of an upper band storage
    ab[u + i − j, j] = A[i, j]: B[d, j − d] = ab[u − d, j]."""
    u = ab.shape[0] - 1
    B = np.zeros_like(ab)
    for d in range(u + 1):
        B[d, : ab.shape[1] - d] = ab[u - d, d:]
    return B


def padded_windows(Xw: np.ndarray, rail_perm: np.ndarray) -> tuple[int, np.ndarray]:
    """(pad, table): the influence windows Xw (:func:`_influence_windows`) with ``pad``
    zeros before and after each row, pad the largest spread of the permuted positions of a
    rail element's four DOFs (rail_perm: the permuted position of each rail DOF, in rail
    order). The kernel adds a wheel's four columns in one sweep over the rows that any of
    their windows covers; the zeros are the entries beyond each column's own window."""
    rail_perm = np.asarray(rail_perm, np.int64)
    n_el = rail_perm.size // 2 - 1
    if n_el < 1:
        pad = 0
    else:
        dofs = rail_perm[2 * np.arange(n_el)[:, None] + np.arange(4)]
        pad = int(np.max(dofs.max(axis=1) - dofs.min(axis=1)))
    table = np.zeros((Xw.shape[0], Xw.shape[1] + 2 * pad))
    table[:, pad:pad + Xw.shape[1]] = Xw
    return pad, table


#: A diagonal of K and C with fewer than this fraction of its rows non-zero (in either) is
#: multiplied entry by entry (the kernel's ``_coo_matvec2``), the others by a sweep over the
#: whole diagonal (``_band_matvec2``); of a swept diagonal, C is swept too only where C alone
#: reaches this fraction, else its entries are multiplied one by one. Measured on the slab,
#: ballasted and floating-slab tracks: 0.12–0.25 alike, 0.35 slower.
SPARSE_DIAGONAL = 0.2


def split_diagonals(Kb: np.ndarray, Cb: np.ndarray):
    """The kernel's storage of K and C from their diagonals Kb[d, i] = K[i, i + d]:
    (doff, Kd, Cd, (ci, cj, kv, cv)) — the offsets, and rows of Kb and Cb, of the diagonals
    swept whole, and the entries of the others, row by row: K[i, j] = kv[e],
    C[i, j] = cv[e], (i, j) = (ci[e], cj[e]).

    A diagonal is swept where at least :data:`SPARSE_DIAGONAL` of its rows are non-zero in
    K or C (diagonal 0 always; those zero in both are dropped). The swept diagonals where C
    alone is that full come first (0 first), the others after them: Cd holds C's rows of
    the first ones only (the kernel sweeps K alone on the others), and C's entries on the
    others follow the sparse diagonals' entries, kv holding K's values of those only (one
    car's C has 175 entries on three diagonals where K has 860: sweeping C there cost more
    than its entries)."""
    n = Kb.shape[1]
    d = np.arange(Kb.shape[0])
    floor = SPARSE_DIAGONAL * np.maximum(n - d, 1)
    c_nz = Cb != 0
    nz = (Kb != 0) | c_nz
    count = nz.sum(axis=1)
    dense = (d == 0) | ((count >= floor) & (count > 0))
    c_dense = dense & ((d == 0) | (c_nz.sum(axis=1) >= floor))
    sparse = ~dense & (count > 0)
    doff = np.r_[np.flatnonzero(c_dense), np.flatnonzero(dense & ~c_dense)].astype(np.int64)
    # entries: every non-zero of the sparse diagonals (K's and C's), then C's of the swept
    # diagonals where C is not swept (kv holds the first group's K only)
    groups = []
    for take in (nz & sparse[:, None], c_nz & (dense & ~c_dense)[:, None]):
        t, i = np.nonzero(take)
        order = np.lexsort((t, i))  # row by row, each row's diagonals in order
        groups.append((t[order], i[order]))
    (t1, i1), (t2, i2) = groups
    entries = (np.r_[i1, i2].astype(np.int64), np.r_[i1 + t1, i2 + t2].astype(np.int64),
               Kb[t1, i1].copy(), np.r_[Cb[t1, i1], Cb[t2, i2]])
    return doff, Kb[doff], Cb[doff[:int(c_dense.sum())]], entries


def _half_bandwidth(A, order_inv: np.ndarray) -> int:
    """The largest |i − j| of A's entries, old index k at new position order_inv[k]."""
    coo = A.tocoo()
    return int(np.max(np.abs(order_inv[coo.row] - order_inv[coo.col]))) if coo.nnz else 0


def nonzero_rows(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ptr, col): the columns of each row's True entries, ascending, row i's in
    col[ptr[i]:ptr[i + 1]] (the kernel's sums over a dense matrix's non-zero terms only)."""
    mask = np.asarray(mask, bool)
    ptr = np.zeros(mask.shape[0] + 1, dtype=np.int64)
    ptr[1:] = np.cumsum(mask.sum(axis=1))
    return ptr, np.nonzero(mask)[1].astype(np.int64)


#: Block size of the kernel's block-tridiagonal solve (:func:`block_tridiagonal_factor`;
#: the kernel's ``_block_solve`` is written out for it).
BLOCK = 12


@functools.lru_cache(maxsize=16)
def _block_maps(n: int, u: int) -> tuple[np.ndarray, ...]:
    """Where the entries of an upper band storage (half bandwidth u ≤ BLOCK, n rows) go in
    the diagonal blocks A and sub-diagonal blocks B of :func:`block_tridiagonal_factor`, as
    flat indices: (the entries S[i, j], i ≤ j, in ab.ravel(); their places in A and, mirrored,
    in Aᵀ; which of them are in A — the others, j in the block after i's, in B; their places
    in B; the padding's diagonal in A). Once per shape: the runs of a study share it."""
    b = BLOCK
    nb = -(-n // b)
    d = np.repeat(np.arange(u + 1), n - np.arange(u + 1))
    j = np.concatenate([np.arange(k, n) for k in range(u + 1)])
    i = j - d
    src = (u - d) * n + j  # ab[u - d, j]
    same = i // b == j // b  # else j is in the next block (d ≤ u ≤ b)
    to_a = ((i // b) * b + i % b) * b + j % b  # A[i // b, i % b, j % b]
    to_a_t = ((i // b) * b + j % b) * b + i % b  # A[i // b, j % b, i % b]
    to_b = ((j // b) * b + j % b) * b + i % b  # B[j // b, j % b, i % b]
    p = np.arange(n, nb * b)
    maps = (src, to_a[same], to_a_t[same], same, to_b[~same], ((p // b) * b + p % b) * b + p % b)
    for m in maps:
        m.flags.writeable = False
    return maps


def block_tridiagonal_factor(ab: np.ndarray, share: bool = True,
                             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The kernel's block factor of a symmetric positive definite S given by its upper band
    storage ``ab`` (ab[u + i − j, j] = S[i, j]), or three empty arrays where the half
    bandwidth u exceeds :data:`BLOCK`.

    With u ≤ BLOCK, S cut into blocks of BLOCK DOFs (the last padded with identity rows) is
    block tridiagonal: diagonal blocks A_i, sub-diagonal blocks B_i = S[block i, block i−1].
    Its block LDLᵀ factorisation (Golub & Van Loan, *Matrix Computations*, 4th ed., §4.5.3)
    is D_0 = A_0, D_i = A_i − B_i D_{i−1}⁻¹ B_iᵀ, L_{i,i−1} = P_i = B_i D_{i−1}⁻¹, so that
    S x = b is solved by z_i = b_i − P_i z_{i−1}, x_i = D_i⁻¹ z_i − Q_i x_{i+1} with
    Q_i = P_{i+1}ᵀ = D_i⁻¹ B_{i+1}ᵀ. Each D_i is inverted through its Cholesky factor (the
    kernel's ``block_factor``; raises :class:`railseat.kernel.NotPositiveDefinite` where a
    D_i is not positive definite, which S positive definite rules out).

    Returns (P, D⁻¹, Q, row): block i's three are rows BLOCK · row[i] … BLOCK · row[i] +
    BLOCK − 1 of P, D⁻¹ and Q, row BLOCK · row[i] + k holding column k of the block
    (P_0 = Q_last = 0): the layout the kernel reads. Blocks whose three are equal to the bit
    share their rows (``share=False``: every block its own, row[i] = i): on a periodic
    track the factor's recursion settles, away from the ends, into blocks that repeat
    exactly (one car's 81 blocks hold 33 distinct, the 6-car train's 239 also 33), so the
    table the kernel reads each step stays in cache (the train's step ≈ 10 % faster).
    """
    u, n = ab.shape[0] - 1, ab.shape[1]
    b = BLOCK
    if u > b:
        empty = np.zeros((0, b))
        return empty, empty, empty, np.zeros(0, dtype=np.int64)
    nb = -(-n // b)
    A = np.zeros((nb, b, b))
    B = np.zeros((nb, b, b))
    src, to_a, to_a_t, in_a, to_b, pad = _block_maps(n, u)
    val = ab.ravel()[src]
    A.ravel()[to_a] = val[in_a]
    A.ravel()[to_a_t] = val[in_a]
    B.ravel()[to_b] = val[~in_a]
    A.ravel()[pad] = 1.0
    P, D, Q = (np.zeros((nb * b, b)) for _ in range(3))
    bad = kernel.entry_points().block_factor(A.reshape(nb * b, b), B.reshape(nb * b, b),
                                             P, D, Q)
    if bad >= 0:
        raise kernel.NotPositiveDefinite(f"not positive definite (its block {bad})")
    if not share:
        return P, D, Q, np.arange(nb, dtype=np.int64)
    # blocks equal to the bit share their rows (the same arithmetic: the same results),
    # found by their bytes (a dict: ≈ 10× faster than np.unique's sort of rows)
    whole = np.concatenate([X.reshape(nb, b * b) for X in (P, D, Q)], axis=1)
    seen: dict[bytes, int] = {}
    row = np.empty(nb, dtype=np.int64)
    keep = []
    for i in range(nb):
        r = seen.setdefault(whole[i].tobytes(), len(seen))
        if r == len(keep):
            keep.append(i)  # each distinct block's first occurrence, in order
        row[i] = r
    take = (b * np.asarray(keep)[:, None] + np.arange(b)).ravel()
    return P[take], D[take], Q[take], row


def unused_envelope(n: int) -> tuple:
    """The envelope arrays (:func:`envelope_arrays`) the kernel is given where S is solved
    by blocks and has no envelope factor: empty, but for the column pointers that give the
    kernel n."""
    f, i = np.zeros(0), np.zeros(0, dtype=np.int64)
    return f, np.zeros(n + 1, dtype=np.int64), i, f, i, i


def envelope_arrays(ab: np.ndarray):
    """Envelope layouts (column- and row-wise) of an upper banded Cholesky factor.

    ``ab`` is scipy's upper banded storage, ab[u + i − j, j] = U[i, j]. Entries above the
    first non-zero of each column are structural zeros (no fill outside the profile) and
    are dropped.
    """
    u, n = ab.shape[0] - 1, ab.shape[1]
    j = np.arange(n, dtype=np.int64)
    nz = ab != 0
    k0 = np.where(nz.any(axis=0), nz.argmax(axis=0), u)
    cfirst = np.maximum(j - u + k0, 0).astype(np.int64)
    clen = j - cfirst + 1
    cptr = np.zeros(n + 1, dtype=np.int64)
    cptr[1:] = np.cumsum(clen)
    col = np.repeat(j, clen)
    row = cfirst[col] + (np.arange(cptr[-1]) - cptr[col])
    cval = ab[u + row - col, col].astype(float)
    # row i spans columns i … rlast[i], rlast[i] = max{j : cfirst[j] ≤ i}: the largest
    # column starting at or before i (a prefix maximum), at least i itself
    start = np.full(n, -1, dtype=np.int64)
    np.maximum.at(start, cfirst, j)
    rlast = np.maximum(np.maximum.accumulate(start), j)
    rlen = rlast - j + 1
    rptr = np.zeros(n + 1, dtype=np.int64)
    rptr[1:] = np.cumsum(rlen)
    row = np.repeat(j, rlen)
    col = row + (np.arange(rptr[-1]) - rptr[row])
    k = u + row - col
    ok = (k >= 0) & (cfirst[col] <= row)
    rval = np.where(ok, ab[np.where(ok, k, 0), col], 0.0)
    cval[cptr[1:] - 1] = 1.0 / cval[cptr[1:] - 1]
    rval[rptr[:-1]] = 1.0 / rval[rptr[:-1]]
    return cval, cptr, cfirst, rval, rptr, rlast

# --------------------------------------------------------------------------- system
#: Influence columns of S⁻¹ are kept where |S⁻¹| exceeds this fraction of the column's
#: largest entry (S⁻¹ of the effective matrix decays exponentially along the track). 1e-8
#: was measured (windows 142 instead of 236 DOFs each side; the contact forces and rail
#: seat loads within 3e-11 of the wheel load at 80 km/h) and not taken: no measurable gain
#: a step, and the atlas's models moved by up to 4e-6 of their coefficients (the floating
#: slab, the high-speed slab track), beyond the 1e-6 their rebuild is checked to.
WINDOW_TOL = 1e-13

def _influence_windows(solve, rail_perm, n, period: int | None = None,
                       stats: dict | None = None, needed: np.ndarray | None = None):
    """Columns of S⁻¹ for every rail DOF, truncated to a window of ±W permuted indices.

    ``solve``: the arrays of S's factor the kernel's ``fill_windows`` takes (those of
    :func:`envelope_arrays`, then those of :func:`block_tridiagonal_factor`).

    Returns (Xw, row, W): the window of rail DOF c is the table row ``Xw[row[c]]``,
    Xw[row[c], k] = S⁻¹[rail_perm[c] − W + k, rail_perm[c]]; W is grown until every dropped
    entry is below WINDOW_TOL × its column maximum. Columns that are translates of one
    another share a row, so the table the kernel reads each step stays small (one period
    of columns and those near the ends: cache-resident, where one row per rail DOF of a
    train-length model is megabytes).

    ``period``: rail DOFs per period of the track (2 × elements per bay × bays per period),
    or None. The track is periodic along x, so away from its ends a column is the column
    one period over, shifted: one period of columns is solved at the centre and translated
    (one solve per distinct position in the period, not one per DOF); the columns within
    W + 2 periods of an end are solved exactly. The translation is checked against exact
    solves of a few interior columns and abandoned (every column solved) if it is off by
    more than 1e-11 of a column's largest entry. ``stats``, if given, receives
    ``solved_columns`` (the columns solved for the last, accepted window) and
    ``translated`` (whether the periodic shortcut was taken).

    ``needed``: a mask of the rail DOFs whose columns the run can read (those a wheel's
    element can reach; default all). The others near the ends are not solved: they share
    a row of NaN, so that a wheel reading one (which the caller's bound rules out) would
    make the run diverge, never go on with a wrong column. (A moving window's wheels stay
    ``extent`` from its ends: its end columns, half of one car's, are never read.)
    """
    # first guess from the decay of a few interior columns (the track is nearly periodic)
    mid = rail_perm.size // 2
    probe = rail_perm[mid - 8: mid + 8].astype(np.int64)
    Xp = np.zeros((probe.size, 2 * n + 1))
    _fill_windows(*solve, probe, n, Xp)
    radius = 0
    for row in Xp:
        big = np.flatnonzero(np.abs(row) > WINDOW_TOL * np.abs(row).max())
        radius = max(radius, int(np.max(np.abs(big - n))))
    W = min(int(1.2 * radius) + 4, n)
    while True:
        Xw, row, worst, solved, translated = _fill_periodic(solve, rail_perm, n, W, period,
                                                            needed)
        if worst <= WINDOW_TOL or 2 * W + 1 >= n:
            if stats is not None:
                stats.update(solved_columns=solved, translated=translated)
            return Xw, row, W
        W = int(W * 1.5)


def _fill_periodic(solve, rail_perm, n, W, period, needed=None):
    """The windows (see :func:`_influence_windows`): (table, row of each rail DOF, the
    largest dropped entry, the number of columns solved, whether the periodic translation
    was used)."""
    perm = rail_perm.astype(np.int64)
    nr = perm.size
    q = period or 0
    needed = np.ones(nr, bool) if needed is None else np.asarray(needed, bool)

    def solve_all():
        return _solve_listed(solve, perm, W, np.flatnonzero(needed), nr)

    if q <= 0 or nr < 4 * q:
        return solve_all()
    c0 = (nr // 2) // q * q  # the reference period: rail DOFs c0 … c0 + q − 1
    d = int(perm[c0 + q] - perm[c0])
    shift_ok = np.all(perm[q:] - perm[:-q] == d)
    margin = W + 2 * d
    interior = (perm >= margin) & (perm <= n - 1 - margin)
    if not shift_ok or not interior[c0:c0 + q].all():
        return solve_all()
    exact = np.flatnonzero(~interior & needed)  # near the ends: solved
    Xw = np.zeros((q + exact.size, 2 * W + 1))
    worst = _fill_windows(*solve, perm[c0:c0 + q], W, Xw[:q])
    c = np.flatnonzero(interior)
    row = np.empty(nr, dtype=np.int64)
    row[c] = (c - c0) % q
    if exact.size:
        worst = max(worst, _fill_windows(*solve, perm[exact], W, Xw[q:]))
        row[exact] = q + np.arange(exact.size)
    Xw = _unread_row(Xw, row, ~interior & ~needed)
    # check the translation on a few interior columns away from the reference period
    check = c[np.linspace(0, c.size - 1, 4).astype(int)]
    test = np.zeros((check.size, 2 * W + 1))
    _fill_windows(*solve, perm[check], W, test)
    scale = np.abs(test).max(axis=1, keepdims=True)
    if np.any(np.abs(test - Xw[row[check]]) > 1e-11 * scale):
        return solve_all()
    return Xw, row, worst, q + exact.size + check.size, True


def _solve_listed(solve, perm, W, listed, nr):
    """Every listed rail DOF's column solved, one row each; the others (if any) share a
    last row of NaN (see :func:`_influence_windows`): (table, row, worst, solved, False)."""
    Xw = np.zeros((listed.size, 2 * W + 1))
    worst = _fill_windows(*solve, perm[listed], W, Xw)
    row = np.empty(nr, dtype=np.int64)
    row[listed] = np.arange(listed.size)
    unread = np.ones(nr, bool)
    unread[listed] = False
    return _unread_row(Xw, row, unread), row, worst, listed.size, False


def _unread_row(Xw, row, unread):
    """The table with one row of NaN appended for the ``unread`` columns (``row`` set to it
    there), or as it is where every column is read."""
    if not unread.any():
        return Xw
    row[unread] = Xw.shape[0]
    return np.vstack([Xw, np.full((1, Xw.shape[1]), np.nan)])


@dataclass(frozen=True)
class MovingWindow:
    """A model of a length of track that moves along with the vehicle.

    The track is linear and invariant under a translation by its period (one bay; a floating
    slab's segment), so a model of the track around the vehicle can follow it: when the
    rear wheel is ``trigger`` from the model's left end, the state of every DOF is taken
    from its translate one period ahead (:func:`shift_maps`), the period that enters in
    front starts at rest and the one behind is dropped. The matrices, their factor and the
    influence windows stay as they are. The model must reach far enough beyond the wheels
    at both ends that the track there is at rest to the stated tolerance
    (:func:`railseat.simulation.window_extent` sizes it).

    period : shift length [m] (``bays`` · a); trigger : rear-wheel position in the model
    at which it moves on [m]; bays : fastening bays per shift; start : position of the
    model's left end on the track at t = 0 [m] (a whole number of periods, ≤ 0: the model
    may reach behind the track's origin); extent : how far the model reaches beyond the
    end wheels [m] (at least); absorbing_layer : length of the absorbing layer at each of
    its ends [m] (:func:`railseat.track.with_absorbing_ends`; 0: none).
    """

    period: float
    trigger: float
    bays: int
    start: float = 0.0
    extent: float = 0.0
    absorbing_layer: float = 0.0

    @property
    def start_bays(self) -> int:
        """``start`` in fastening bays."""
        return int(round(self.start / self.period)) * self.bays


def shift_maps(track_model, perm_inv, bays: int) -> tuple[np.ndarray, np.ndarray]:
    """DOF maps of a translation by ``bays`` fastening bays, in the kernel's DOF order.

    ``src[i]`` is the DOF one translation ahead of DOF i (same layer, same position within
    the period, same rank among the DOFs at that point: w before θ, a joint's two slab
    ends), −1 where there is none (the front end); ``dst`` is its inverse (−1 at the rear
    end). A DOF's translate is found by its position on the grid that
    :func:`track_dof_order` uses, so the maps are exact on a periodic track.
    """
    key = position_key(track_model)
    step = bays * track_model.elements_per_bay * POSITION_GRID
    layer = np.asarray(track_model.dof_layer, np.int64)
    n = key.size
    order = np.lexsort((np.arange(n), layer, key))  # rank of a DOF among its (x, layer)
    group = np.r_[True, (np.diff(key[order]) != 0) | (np.diff(layer[order]) != 0)]
    start = np.maximum.accumulate(np.where(group, np.arange(n), 0))
    rank = np.empty(n, np.int64)
    rank[order] = np.arange(n) - start
    n_layer, n_rank = 8, 16  # (x, layer, rank) packed into one integer
    if layer.max() >= n_layer or rank.max() >= n_rank:
        raise ValueError("shift_maps: more layers or DOFs at one point than its code holds")
    code = (key * n_layer + layer) * n_rank + rank
    srt = np.argsort(code)
    want = code + step * n_layer * n_rank
    pos = np.clip(np.searchsorted(code[srt], want), 0, n - 1)
    hit = code[srt][pos] == want
    src_orig = np.where(hit, srt[pos], -1)  # original index, original numbering
    src = np.full(n, -1, np.int64)
    src[perm_inv] = np.where(src_orig >= 0, perm_inv[np.maximum(src_orig, 0)], -1)
    dst = np.full(n, -1, np.int64)
    ok = src >= 0
    dst[src[ok]] = np.flatnonzero(ok)
    return src, dst


def _reachable_rail_dofs(track_model, x_wheel0, window: MovingWindow | None):
    """Mask of the rail DOFs whose elements a wheel can be on (None: all, as on a model
    of the whole track, where a run may go on to its end). In a moving window the rear
    wheel stays between trigger − period (where a move puts it back) and trigger (or its
    place at t = 0, if outside), the others at their offsets from it; a bay's margin each
    side (a step moves a wheel by far less)."""
    if window is None:
        return None
    x0 = np.asarray(x_wheel0, float) - window.start  # in the model
    rear = x0.min()
    pad = track_model.track.fastening.spacing + track_model.element_length
    lo = min(rear, window.trigger - window.period) - pad
    hi = max(rear, window.trigger) + (x0.max() - rear) + pad
    x = track_model.rail_x
    node = (x >= lo) & (x <= hi)
    return np.repeat(node, 2)  # w and θ of each rail node


@dataclass(frozen=True)
class TrackLayouts:
    """What the kernel reads of a track model at one time step, prepared once: the DOF
    order, S = M + (1+α)(γΔt C + βΔt² K) and its factor, the influence windows of S⁻¹, K
    and C by diagonals, the fastenings' DOFs, stiffness and damping, and the moving
    window's DOF maps; ``kernel`` is the kernel's structure of them
    (:class:`railseat.kernel.structs.TrackSystem`)."""

    perm: np.ndarray
    perm_inv: np.ndarray
    n_rail: int
    S_band: np.ndarray
    blocks: tuple
    env: tuple | None
    Xw: np.ndarray
    Xrow: np.ndarray
    W: int
    Xpad: int
    Xw_padded: np.ndarray
    doff: np.ndarray
    Kb: np.ndarray
    Cb: np.ndarray
    sparse_diagonals: tuple
    fast_rail: np.ndarray
    fast_base: np.ndarray
    fast_k: np.ndarray
    fast_c: np.ndarray
    shift_src: np.ndarray | None
    shift_dst: np.ndarray | None
    kernel: structs.TrackSystem

    def envelope_solve(self) -> structs.TrackSystem:
        """The kernel's structure with S solved by its envelope Cholesky factor instead of
        by blocks (the two solves give the same run: tests/test_simulation.py)."""
        env = self.env or envelope_arrays(kernel.cholesky_banded(self.S_band))
        none = (*(np.zeros((0, BLOCK)) for _ in range(3)), np.zeros(0, dtype=np.int64))
        names = ("cval", "cptr", "cfirst", "rval", "rptr", "rlast", "bP", "bD", "bQ", "brow")
        return self.kernel._replace(**dict(zip(names, (*env, *none), strict=True)))


def track_layouts(track_model, dt: float, alpha: float, needed: np.ndarray | None,
                  window_bays: int | None) -> TrackLayouts:
    """The :class:`TrackLayouts` of ``track_model`` at time step ``dt`` [s] and HHT ``alpha``;
    ``needed``: the rail DOFs whose influence windows a run can read (None: all);
    ``window_bays``: the bays a moving window moves by (None: no window).

    Kept by the model that they are built from (:meth:`railseat.track.TrackModel.derived`,
    keyed by these arguments' values): the runs of a study on one track share its model
    (:func:`railseat.simulation.track_model`) and so these (a later run's set-up ≈ 3 ms
    less for one car). The kernel only reads these arrays."""
    if needed is not None:
        needed = np.asarray(needed, bool)
    key = ("layouts", float(dt), float(alpha),
           None if needed is None else needed.tobytes(), window_bays)
    return track_model.derived(key, lambda: _track_layouts(
        track_model, dt, alpha, needed, window_bays))


def _track_layouts(track_model, dt, alpha, needed, window_bays) -> TrackLayouts:
    beta, gamma = hht_parameters(alpha)
    K, C, M = track_model.K, track_model.C, track_model.M
    perm = track_dof_order(track_model)
    perm_inv = np.empty_like(perm)
    perm_inv[perm] = np.arange(perm.size)
    # K, C, M in band storage (DOFs in track order, one bandwidth), each checked
    # symmetric; S = M + (1+α)(γΔt C + βΔt² K) factorised; K and C kept in the
    # kernel's diagonal storage
    u = max(_half_bandwidth(A, perm_inv) for A in (K, C, M))
    Kab, Cab, Mab = (symmetric_band(A, u, perm) for A in (K, C, M))
    n = K.shape[0]
    Sab = Mab + (1 + alpha) * (gamma * dt * Cab + beta * dt * dt * Kab)
    # S factorised once: by blocks of 12 where its band allows (the kernel's solve),
    # else by the envelope of its Cholesky factor
    try:
        blocks = block_tridiagonal_factor(Sab)
        env = envelope_arrays(kernel.cholesky_banded(Sab)) if blocks[3].size == 0 else None
    except kernel.NotPositiveDefinite as exc:
        raise RuntimeFailure(
            f"track {track_model.track.name!r}: the effective matrix M + (1+α)(γΔt C + "
            f"βΔt² K) at dt = {dt:g} s is {exc.args[0]}: a mass, damping or stiffness "
            "that is not positive; check the track's parameters") from None
    n_rail = 2 * track_model.rail_x.size
    Xw, Xrow, W = _influence_windows((*(env or unused_envelope(n)), *blocks),
                                     perm_inv[:n_rail], n,
                                     period=2 * track_model.elements_per_bay
                                     * track_model.period_bays, needed=needed)
    Xpad, Xw_padded = padded_windows(Xw, perm_inv[:n_rail])
    doff, Kb, Cb, sparse = split_diagonals(band_diagonals(Kab), band_diagonals(Cab))
    fast_rail = perm_inv[track_model.fastening_rail_dof].astype(np.int64)
    if track_model.rigid_base:
        fast_base = np.full(fast_rail.size, -1, dtype=np.int64)
    else:
        fast_base = perm_inv[track_model.fastening_base_dof].astype(np.int64)
    # the fastening elements' own stiffness and damping, as assembled into K and C: the
    # rail seat loads are computed with these (one value a fastening)
    fast_k = np.array(track_model.fastening_stiffness, dtype=float)
    fast_c = np.array(track_model.fastening_damping, dtype=float)
    src = dst = None
    if window_bays is not None:
        src, dst = shift_maps(track_model, perm_inv, window_bays)
    ktrack = structs.TrackSystem(
        Kb, Cb, doff, *sparse, *(env or unused_envelope(n)), *blocks, perm_inv,
        Xw_padded, Xrow, int(W), int(Xpad), float(track_model.rail_x[0]),
        float(track_model.element_length), float(track_model.phi))
    return TrackLayouts(perm, perm_inv, n_rail, Sab, blocks, env, Xw, Xrow, W, Xpad, Xw_padded,
                        doff, Kb, Cb, sparse, fast_rail, fast_base, fast_k, fast_c, src, dst,
                        ktrack)


def vehicle_system(vehicle, dt: float, alpha: float) -> structs.VehicleSystem:
    """The kernel's structure of a vehicle at time step ``dt`` [s] and HHT ``alpha``:
    K_v, C_v, S_v⁻¹ = (M_v + (1+α)(γΔt C_v + βΔt² K_v))⁻¹, the gravity forces [N], the
    wheel DOFs and the matrices' non-zero columns row by row; empty matrices for massless
    moving loads (:class:`railseat.vehicle.MovingLoads`)."""
    from railseat.vehicle import MovingLoads

    beta, gamma = hht_parameters(alpha)
    if isinstance(vehicle, MovingLoads):
        z0 = np.zeros((0, 0))
        Kv = Cv = Sv_inv = z0
        gv = np.zeros(0)
        wheel_dof = np.zeros(vehicle.n_wheels, dtype=np.int64)
    else:
        Kv, Cv = (np.ascontiguousarray(x, dtype=float) for x in (vehicle.K, vehicle.C))
        Sv = vehicle.M + (1 + alpha) * (gamma * dt * Cv + beta * dt * dt * Kv)
        Sv_inv = np.linalg.inv(Sv)
        gv = np.array(vehicle.gravity_force, dtype=float)
        wheel_dof = vehicle.wheel_dofs.astype(np.int64)
    wheel_cols = Sv_inv[:, wheel_dof] != 0 if Sv_inv.size else np.zeros((0, 0), bool)
    return structs.VehicleSystem(
        Kv, Cv, Sv_inv, gv, wheel_dof, *nonzero_rows((Kv != 0) | (Cv != 0)),
        *nonzero_rows(Sv_inv != 0), *nonzero_rows(wheel_cols),
        isinstance(vehicle, MovingLoads))


@dataclass
class IntegrationState:
    """The state a run advances, in the kernel's (permuted) track DOF order: the track's
    and the vehicle's displacements, velocities and accelerations, the contact forces and
    the rail DOFs and weights they last acted on, the moving window's position, the
    kernel's counters and the steps done."""

    track: structs.TrackState
    vehicle: structs.VehicleState
    contact: structs.ContactState
    win: np.ndarray  # [position of the model's left end [m], track index of its fastening 0]
    stats: np.ndarray  # see STAT_* (kernel counters)
    steps_done: int = 0


@dataclass
class CoupledSystem:
    """A vehicle coupled to a track model, ready for the kernel: what is built once (the
    track's layouts at this time step, the vehicle's matrices, the wheels and what they roll
    over, the moving window, what is measured) and the state it advances.

    Build with :meth:`prepare`; advance with :meth:`run` (chunks) after :meth:`set_state`.
    """

    scheme: structs.Scheme
    layouts: TrackLayouts
    track: structs.TrackSystem  # layouts.kernel, or another solve of the same S
    vehicle: structs.VehicleSystem
    wheels: structs.Wheels
    measured: np.ndarray  # the stored fastenings, as indices along the track run over
    window: MovingWindow | None = None
    state: IntegrationState | None = None

    @classmethod
    def prepare(cls, track_model, vehicle, *, dt: float, speed: float, x_wheel0, alpha=-0.05,
                profile=None, ramp: float = 0.0, measured: np.ndarray | None = None,
                contact_profile: str = "conical",
                window: MovingWindow | None = None) -> CoupledSystem:
        """The kernel system of ``track_model`` and ``vehicle``.

        ``measured``: the fastenings whose forces are stored, as indices along the track
        run over (fastening k at x = k·a); default every fastening of the model.
        ``window``: the model is a moving window of that track (:class:`MovingWindow`);
        default None, the model is the whole track — required where the fastenings differ
        from one rail seat to the next (such a track does not repeat itself).
        """
        from railseat.contact import hertz_constant
        from railseat.vehicle import MovingLoads

        if window is not None and not track_model.uniform_pads:
            raise ValueError("a moving window needs a track that repeats itself: this "
                             "model's fastenings differ from one rail seat to the next "
                             "(model the whole length run over)")
        beta, gamma = hht_parameters(alpha)
        lay = track_layouts(track_model, dt, alpha,
                            _reachable_rail_dofs(track_model, x_wheel0, window),
                            None if window is None else window.bays)
        if isinstance(vehicle, MovingLoads):
            G = np.ones(vehicle.n_wheels)
        else:
            G = np.array([hertz_constant(r, contact_profile) for r in vehicle.wheel_radius])
        if measured is None:
            measured = np.arange(track_model.fastening_x.size)
        # a copy: the kernel takes writable arrays (a run's profile may be shared, read-only)
        prof_z = np.zeros(0) if profile is None else np.array(profile.z, dtype=float)
        wheels = structs.Wheels(
            np.array(x_wheel0, dtype=float), float(speed), G,
            0.0 if profile is None else float(profile.x0),
            1.0 if profile is None else float(profile.dx), prof_z, float(ramp))
        return cls(scheme=structs.Scheme(float(dt), float(alpha), beta, gamma,
                                         NEWTON_MAX_ITER),
                   layouts=lay, track=lay.kernel,
                   vehicle=vehicle_system(vehicle, dt, alpha), wheels=wheels,
                   measured=np.asarray(measured, np.int64), window=window)

    # ------------------------------------------------------------------ what it is
    @property
    def dt(self) -> float:
        """Time step [s]."""
        return self.scheme.dt

    @property
    def alpha(self) -> float:
        """HHT-α parameter [-]."""
        return self.scheme.alpha

    @property
    def speed(self) -> float:
        """Speed of the wheels [m/s]."""
        return self.wheels.speed

    @property
    def x_wheel0(self) -> np.ndarray:
        """The wheels' positions at t = 0 on the track run over [m]."""
        return self.wheels.x_wheel0

    @property
    def G(self) -> np.ndarray:
        """Hertz constant of each wheel [m/N^(2/3)] (1 for moving loads)."""
        return self.wheels.Gc

    @property
    def moving_loads(self) -> bool:
        """Whether the wheels are massless moving loads (no vehicle)."""
        return self.vehicle.moving_loads

    @functools.cached_property
    def ab(self) -> np.ndarray:
        """The upper Cholesky factor of S in band storage (the envelope solve's; formed on
        demand where S is solved by blocks)."""
        return kernel.cholesky_banded(self.layouts.S_band)

    def using_envelope_solve(self) -> CoupledSystem:
        """This system with S solved by its envelope factor instead of by blocks (a
        check of the block solve), without its state."""
        return dataclasses.replace(self, track=self.layouts.envelope_solve(), state=None)

    # ------------------------------------------------------------------ state
    def set_state(self, u, v, a, u_v, v_v, a_v, p, p_dofs, p_N) -> None:
        """Initial state in the *original* track DOF order (converted to the permuted one)."""
        perm, perm_inv = self.layouts.perm, self.layouts.perm_inv
        stats = np.zeros(N_STATS)
        stats[[STAT_FIRST_NOT_CONVERGED, STAT_FIRST_LOST_CONTACT]] = -1
        w = self.window
        self.state = IntegrationState(
            track=structs.TrackState(*(np.asarray(x, float)[perm].copy() for x in (u, v, a))),
            vehicle=structs.VehicleState(*(np.array(x, dtype=float)
                                           for x in (u_v, v_v, a_v))),
            contact=structs.ContactState(np.array(p, dtype=float),
                                         perm_inv[np.asarray(p_dofs, np.int64)].copy(),
                                         np.array(p_N, dtype=float)),
            win=np.zeros(2) if w is None else np.array([w.start, float(w.start_bays)]),
            stats=stats)

    def _window(self) -> structs.Window:
        w, none = self.window, np.zeros(0, dtype=np.int64)
        rear = float(np.min(self.x_wheel0))
        if w is None:
            return structs.Window(self.state.win, 0.0, np.inf, 0, none, none, rear)
        return structs.Window(self.state.win, w.period, w.trigger, w.bays,
                              self.layouts.shift_src, self.layouts.shift_dst, rear)

    @property
    def u(self) -> np.ndarray:
        """The track's displacements [m] (permuted order)."""
        return self.state.track.u

    @property
    def u_v(self) -> np.ndarray:
        """The vehicle's displacements [m or rad]."""
        return self.state.vehicle.u_v

    @property
    def stats(self) -> np.ndarray:
        """The kernel's counters (see STAT_*)."""
        return self.state.stats

    @property
    def steps_done(self) -> int:
        """Steps advanced since :meth:`set_state`."""
        return self.state.steps_done

    @property
    def t(self) -> float:
        """Time reached [s], as the kernel forms it: n·dt."""
        return self.state.steps_done * self.dt

    @property
    def window_offset(self) -> float:
        """Position of the model's left end on the track run over [m] (0 without a
        moving window)."""
        return float(self.state.win[0])

    @property
    def window_shifts(self) -> int:
        """How many times the moving window has moved on (0 without one)."""
        w = self.window
        return 0 if w is None else int(round((self.state.win[1] - w.start_bays) / w.bays))

    def track_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u, v, a) in the original DOF order."""
        inv = self.layouts.perm_inv
        return tuple(x[inv] for x in self.state.track)

    @property
    def band_width(self) -> int:
        """How many stored fastenings a stored step can have off rest: those the model
        holds (a moving window of fewer fastenings than are stored holds a band of them,
        :class:`railseat.kernel.structs.Records`), or all the stored ones."""
        return int(min(self.measured.size, self.layouts.fast_rail.size)) \
            if self.window is not None else int(self.measured.size)

    def run(self, n_steps: int, out_every: int, outputs: dict, i0: int) -> int:
        """Advance n_steps; write every out_every-th step into ``outputs`` (arrays F, P,
        wr, zv, eta, and first: F's and wr's band of stored fastenings, from the stored
        fastening first[row] on, :class:`railseat.kernel.structs.Records`; without
        ``first`` F and wr hold every stored fastening) from row i0; return the next
        row."""
        st, lay = self.state, self.layouts
        if st is None:
            raise RuntimeError("CoupledSystem.run: set the initial state first (set_state)")
        probes = structs.Probes(int(out_every), self.measured, lay.fast_rail, lay.fast_base,
                                lay.fast_k, lay.fast_c)
        first = outputs.get("first")
        if first is None:
            first = np.zeros(outputs["F"].shape[0], dtype=np.int64)
        records = structs.Records(outputs["F"], outputs["P"], outputs["wr"], outputs["zv"],
                                  outputs["eta"], first, st.stats)
        k = kernel.entry_points().run_chunk(
            int(n_steps), int(st.steps_done), int(i0), self.scheme, self.track, st.track,
            self.vehicle, st.vehicle, self.wheels, st.contact, self._window(), probes,
            records)
        st.steps_done += int(n_steps)
        return k


def integrate_reference(track_model, vehicle, *, dt, speed, x_wheel0, n_steps, alpha=-0.05,
                        state0, profile=None, ramp=0.0, contact_profile="conical"):
    """The same HHT-α scheme in plain numpy/scipy (slow), for testing the kernel.

    Solves the coupled system monolithically at each step: the contact forces by
    ``scipy.optimize.fsolve`` on the full track and vehicle equations. Returns the
    arrays (t, fastening forces of all fastenings, wheel forces).
    """
    import scipy.sparse.linalg as spla
    from scipy.optimize import fsolve

    from railseat.contact import hertz_constant

    beta, gamma = hht_parameters(alpha)
    K, C, M = track_model.K.tocsc(), track_model.C.tocsc(), track_model.M.tocsc()
    S = (M + (1 + alpha) * (gamma * dt * C + beta * dt * dt * K)).tocsc()
    lu = spla.splu(S)
    Kv, Cv, Mv = vehicle.K, vehicle.C, vehicle.M
    Sv = Mv + (1 + alpha) * (gamma * dt * Cv + beta * dt * dt * Kv)
    G = np.array([hertz_constant(r, contact_profile) for r in vehicle.wheel_radius])
    u, v, a, uv, vv, av, p = (np.array(z, float) for z in state0)
    x_wheel0 = np.asarray(x_wheel0, float)

    def B_of(t):
        return track_model.unit_load_matrix(x_wheel0 + speed * t)

    def eta_of(t):
        if profile is None:
            return np.zeros(x_wheel0.size)
        s = speed * t
        r = 0.5 * (1 - np.cos(np.pi * s / ramp)) if (ramp > 0 and s < ramp) else 1.0
        return r * profile(x_wheel0 + s)

    B_prev = B_of(0.0)
    ts, Fs, Ps = [], [], []
    for n in range(n_steps):
        t1 = (n + 1) * dt
        ut = u + dt * v + dt * dt * (0.5 - beta) * a
        vt = v + dt * (1 - gamma) * a
        r0 = -(K @ ((1 + alpha) * ut - alpha * u)) - (C @ ((1 + alpha) * vt - alpha * v))
        r0 -= alpha * (B_prev @ p)
        uvt = uv + dt * vv + dt * dt * (0.5 - beta) * av
        vvt = vv + dt * (1 - gamma) * av
        rv0 = vehicle.gravity_force - Kv @ ((1 + alpha) * uvt - alpha * uv) \
            - Cv @ ((1 + alpha) * vvt - alpha * vv)
        rv0[vehicle.wheel_dofs] += alpha * p
        B1 = B_of(t1)
        eta = eta_of(t1)

        def parts(pp, r0=r0, B1=B1, rv0=rv0):
            a1 = lu.solve(r0 + (1 + alpha) * (B1 @ pp))
            rv = rv0.copy()
            rv[vehicle.wheel_dofs] -= (1 + alpha) * pp
            av1 = np.linalg.solve(Sv, rv)
            return a1, av1

        def resid(pp, B1=B1, ut=ut, uvt=uvt, eta=eta, parts=parts):
            a1, av1 = parts(pp)
            wr = B1.T @ (ut + beta * dt * dt * a1)
            zw = (uvt + beta * dt * dt * av1)[vehicle.wheel_dofs]
            d = zw - wr - eta
            return pp - np.where(d > 0, (np.clip(d, 0, None) / G) ** 1.5, 0.0)

        p = fsolve(resid, p, xtol=1e-13)
        a1, av1 = parts(p)
        u, v, a = ut + beta * dt * dt * a1, vt + gamma * dt * a1, a1
        uv, vv, av = uvt + beta * dt * dt * av1, vvt + gamma * dt * av1, av1
        B_prev = B1
        ts.append(t1)
        Fs.append(track_model.fastening_forces(u, v))
        Ps.append(p.copy())
    return np.array(ts), np.array(Fs), np.array(Ps)
