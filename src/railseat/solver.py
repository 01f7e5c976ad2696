"""Time integration of the vehicle–track system: HHT-α with one factorisation, Hertz contact.

Scheme. The track (rail + trackbed + subsoil) and the vehicle are linear with constant
matrices; only the wheel–rail contact is nonlinear. Both are integrated by the HHT-α
method (Hilber, Hughes & Taylor 1977), unconditionally stable and second-order accurate,
with numerical damping of the highest (mesh) frequencies for α < 0 (α = 0 is Newmark's
average acceleration). In acceleration form,

    S a_{n+1} = (1+α)F_{n+1} − αF_n − K((1+α)ũ − αu_n) − C((1+α)ṽ − αv_n),
    S = M + (1+α)(γΔt C + βΔt² K),  β = (1−α)²/4, γ = (1−2α)/2,
    ũ = u_n + Δt v_n + Δt²(½−β) a_n,  ṽ = v_n + Δt(1−γ) a_n,

so S is factorised once (envelope Cholesky with the DOFs ordered along the track); with a
moving window of track (:class:`MovingWindow`) the state is shifted by one period of the
track as the vehicle advances and S, its factor and the influence columns stay. The
contact forces p_{n+1} enter F_{n+1} linearly through the shape functions B (rail) and the
wheel DOFs E (vehicle); their effect on the compressions is δ = δ* − Φ p with the
contact flexibility Φ = (1+α)βΔt² (Bᵀ S⁻¹ B + Eᵀ S_v⁻¹ E), built each step from a
precomputed rail block of S⁻¹. The Hertz law p = (max(δ, 0)/G)^{3/2} is then solved by a
few Newton iterations on the n_w unknowns only — the contact is implicit (no contact
stiffness stability limit), the structure needs no refactorisation.

Why hand-written: no library integrates a banded linear system with a small nonlinear
contact block this way at O(DOF) cost per step; the kernel is compiled with numba and
called in chunks so that progress bars, Ctrl-C and divergence checks run between chunks.

A reference implementation of the same scheme in plain numpy/scipy
(:func:`integrate_reference`) is kept to test the compiled kernel.

References
----------
H.M. Hilber, T.J.R. Hughes, R.L. Taylor, "Improved numerical dissipation for time
integration algorithms in structural dynamics", Earthquake Eng. Struct. Dyn. 5:283–292,
1977.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from railseat.errors import RuntimeFailure

__all__ = ["ContactNotConverged", "CoupledSystem", "MovingWindow", "SimulationDiverged",
           "hht_parameters", "integrate_reference", "shift_maps"]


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
    """(β, γ) of the HHT-α method for −1/3 ≤ α ≤ 0."""
    if not -1 / 3 <= alpha <= 0:
        raise ValueError(f"HHT alpha must be in [-1/3, 0], got {alpha}")
    return (1 - alpha) ** 2 / 4, (1 - 2 * alpha) / 2


# --------------------------------------------------------------------------- kernels
#: Fast-math flags of the two linear-algebra kernels: reassociation and fused multiply-add
#: only (they let LLVM vectorise the sums; the kernel matches the numpy reference to 1e-7,
#: tests/test_simulation.py). Not "nnan"/"ninf": a NaN or infinity must propagate so that
#: the divergence check sees it.
_FAST = {"reassoc", "contract"}


@numba.njit(cache=True, fastmath=_FAST)
def _band_matvec2(Kb, Cb, x, y, out):
    """out = K x + C y for two symmetric matrices in upper diagonal storage,
    Kb[d, i] = K[i, i + d].

    Diagonal by diagonal, so that every inner loop is a contiguous, branch-free sweep the
    compiler vectorises (about twice as fast as a CSR loop on these matrices, whose band is
    about a quarter full: the zeros cost less than the indirect indexing)."""
    u1, n = Kb.shape
    for i in range(n):
        out[i] = Kb[0, i] * x[i] + Cb[0, i] * y[i]
    for d in range(1, u1):
        for i in range(n - d):
            out[i] += Kb[d, i] * x[i + d] + Cb[d, i] * y[i + d]
        for i in range(n - d):
            out[i + d] += Kb[d, i] * x[i] + Cb[d, i] * y[i]


def upper_diagonals(A, u: int) -> np.ndarray:
    """Upper diagonal storage B[d, i] = A[i, i + d], d = 0 … u, of a symmetric matrix
    (refused if it is not symmetric or reaches beyond u)."""
    A = sp.coo_matrix(A)
    if A.nnz and int(np.max(np.abs(A.row - A.col))) > u:
        raise ValueError("matrix reaches beyond its band")
    asym = abs(A - A.T).max() if A.nnz else 0.0
    if asym > 1e-12 * max(abs(A).max(), 1e-300):
        raise ValueError(f"matrix is not symmetric (|A − Aᵀ| up to {asym:.3g})")
    B = np.zeros((u + 1, A.shape[0]))
    m = A.col >= A.row
    np.add.at(B, (A.col[m] - A.row[m], A.row[m]), A.data[m])
    return B


@numba.njit(cache=True, fastmath=_FAST)
def _env_solve(cval, cptr, cfirst, rval, rptr, rlast, b, x):
    """Solve UᵀU x = b with U upper triangular in envelope (skyline) storage.

    Column j of U holds rows cfirst[j] … j in cval[cptr[j]:cptr[j+1]] (diagonal last);
    row i holds columns i … rlast[i] in rval[rptr[i]:rptr[i+1]] (diagonal first). The
    diagonal entries are stored as their reciprocals (a multiply instead of a divide on
    the sweeps' critical path).
    Forward and backward sweeps read contiguous memory and only the envelope. Each sweep is
    a chain (x[j] needs x[j − 1]): the newest value is kept in a register (``prev``) and its
    term subtracted last, so that the sum over the older ones does not wait for it to be
    stored and loaded again (1.5× faster than one loop over the whole column here).
    """
    n = b.size
    prev = 0.0
    for j in range(n):
        c0 = cfirst[j]
        base = cptr[j] - c0
        s = b[j]
        for i in range(c0, j - 1):
            s -= cval[base + i] * x[i]
        if c0 <= j - 1:
            s -= cval[base + j - 1] * prev
        prev = s * cval[cptr[j + 1] - 1]
        x[j] = prev
    prev = 0.0
    for i in range(n - 1, -1, -1):
        s = x[i]
        base = rptr[i] - i
        r1 = rlast[i]
        for k in range(i + 2, r1 + 1):
            s -= rval[base + k] * x[k]
        if r1 >= i + 1:
            s -= rval[base + i + 1] * prev
        prev = s * rval[rptr[i]]
        x[i] = prev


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


@numba.njit(cache=True)
def _small_solve(A, b, x):
    """Solve A x = b in place (Gaussian elimination, partial pivoting; A, b overwritten)."""
    n = b.size
    for c in range(n):
        piv = c
        big = abs(A[c, c])
        for r in range(c + 1, n):
            if abs(A[r, c]) > big:
                big = abs(A[r, c])
                piv = r
        if piv != c:
            for k in range(n):
                A[c, k], A[piv, k] = A[piv, k], A[c, k]
            b[c], b[piv] = b[piv], b[c]
        for r in range(c + 1, n):
            f = A[r, c] / A[c, c]
            if f != 0.0:
                for k in range(c, n):
                    A[r, k] -= f * A[c, k]
                b[r] -= f * b[c]
    for r in range(n - 1, -1, -1):
        s = b[r]
        for k in range(r + 1, n):
            s -= A[r, k] * x[k]
        x[r] = s / A[r, r]


@numba.njit(cache=True)
def _shape(x, x_start, L, phi, N):
    """Rail element index at x; writes the 4 Timoshenko shape functions into N."""
    e = int(np.floor((x - x_start) / L))
    xi = (x - x_start) / L - e
    a = 1.0 / (1.0 + phi)
    x2 = xi * xi
    x3 = x2 * xi
    N[0] = a * (2 * x3 - 3 * x2 - phi * xi + 1 + phi)
    N[1] = a * L * (x3 - (2 + phi / 2) * x2 + (1 + phi / 2) * xi)
    N[2] = a * (-2 * x3 + 3 * x2 + phi * xi)
    N[3] = a * L * (x3 - (1 - phi / 2) * x2 - (phi / 2) * xi)
    return e


@numba.njit(cache=True)
def _irr(x, s_travel, x0g, dxg, zg, ramp):
    if zg.size == 0:
        return 0.0
    t = (x - x0g) / dxg
    i = int(np.floor(t))
    if i < 0 or i >= zg.size - 1:
        return 0.0
    f = t - i
    z = (1 - f) * zg[i] + f * zg[i + 1]
    if ramp > 0 and s_travel < ramp:
        z *= 0.5 * (1 - np.cos(np.pi * s_travel / ramp))
    return z


@numba.njit(cache=True)
def _shift(x, src, tmp):
    """x[i] ← x[src[i]] (0 where src[i] < 0), through tmp."""
    n = x.size
    for i in range(n):
        s = src[i]
        tmp[i] = x[s] if s >= 0 else 0.0
    for i in range(n):
        x[i] = tmp[i]


@numba.njit(cache=True)
def _run_chunk(
    n_steps, t0, dt, alpha, beta, gamma,
    # track (permuted ordering)
    Kb, Cb, cval, cptr, cfirst, rval, rptr, rlast, perm_inv, Xw, Xrow, W,
    rail_x0, L, phi,
    u, v, a,
    # vehicle
    Kv, Cv, Sv_inv, gv, wheel_dof, u_v, v_v, a_v,
    # contact
    x_wheel0, speed, Gc, moving_loads, p, p_prev_dofs, p_prev_N,
    # irregularity
    x0g, dxg, zg, ramp,
    # moving window of track: state [left end x, track index of the model's fastening 0],
    # period, trigger, bays per period, DOF maps, rear wheel's initial position
    win, win_period, win_trigger, win_bays, shift_src, shift_dst, x_rear0,
    # output: global fastening indices, permuted rail / support DOF of each model fastening
    out_every, kf, cf, meas_g, fast_rail, fast_base,
    out_F, out_P, out_wr, out_zv, out_eta, out_i0, stats, newton_max_iter, step0,
):
    n = u.size
    nw = x_wheel0.size
    nv = u_v.size
    ut = np.empty(n)
    vt = np.empty(n)
    rhs = np.empty(n)
    tmp = np.empty(n)
    tmp2 = np.empty(n)
    a0 = np.empty(n)
    dofs = np.empty((nw, 4), dtype=np.int64)
    rdofs = np.empty((nw, 4), dtype=np.int64)
    Ns = np.empty((nw, 4))
    Phi = np.empty((nw, nw))
    dstar = np.empty(nw)
    eta = np.empty(nw)
    uvt = np.empty(nv)
    vvt = np.empty(nv)
    rv = np.empty(nv)
    wu = np.empty(nv)
    wv = np.empty(nv)
    av0 = np.empty(nv)
    J = np.empty((nw, nw))
    res = np.empty(nw)
    dp = np.empty(nw)
    nm = meas_g.size
    nf = fast_rail.size
    k_out = out_i0
    c1 = (1 + alpha) * beta * dt * dt
    for step in range(n_steps):
        t1 = t0 + (step + 1) * dt
        s_travel = speed * t1
        # ---- moving window: when the rear wheel is a period past its trigger, the model
        # moves one period on (the track is invariant under that translation): the state
        # of every DOF is taken from its translate one period ahead, the period entering
        # in front starts at rest, the one behind is dropped
        # (`while`: a step is far shorter than a period, but none may leave the wheels behind)
        while x_rear0 + s_travel - win[0] >= win_trigger:
            _shift(u, shift_src, tmp)
            _shift(v, shift_src, tmp)
            _shift(a, shift_src, tmp)
            for j in range(nw):
                for q in range(4):
                    p_prev_dofs[j, q] = shift_dst[p_prev_dofs[j, q]]
            win[0] += win_period
            win[1] += win_bays
        x_win = win[0]
        f_shift = int(win[1])
        # ---- track predictor
        for i in range(n):
            ut[i] = u[i] + dt * v[i] + dt * dt * (0.5 - beta) * a[i]
            vt[i] = v[i] + dt * (1 - gamma) * a[i]
            tmp[i] = (1 + alpha) * ut[i] - alpha * u[i]
            tmp2[i] = (1 + alpha) * vt[i] - alpha * v[i]
        _band_matvec2(Kb, Cb, tmp, tmp2, rhs)
        for i in range(n):
            rhs[i] = -rhs[i]
        # −α F_n (previous contact forces on the rail)
        for j in range(nw):
            for q in range(4):
                rhs[p_prev_dofs[j, q]] -= alpha * p[j] * p_prev_N[j, q]
        _env_solve(cval, cptr, cfirst, rval, rptr, rlast, rhs, a0)
        # ---- contact geometry at n+1
        for j in range(nw):
            xj = x_wheel0[j] + s_travel
            e = _shape(xj - x_win, rail_x0, L, phi, Ns[j])
            for q in range(4):
                dofs[j, q] = perm_inv[2 * e + q]
                rdofs[j, q] = 2 * e + q
            eta[j] = _irr(xj, s_travel, x0g, dxg, zg, ramp)
        if not moving_loads:
            # vehicle predictor
            for i in range(nv):
                uvt[i] = u_v[i] + dt * v_v[i] + dt * dt * (0.5 - beta) * a_v[i]
                vvt[i] = v_v[i] + dt * (1 - gamma) * a_v[i]
            for k in range(nv):
                wu[k] = (1 + alpha) * uvt[k] - alpha * u_v[k]
                wv[k] = (1 + alpha) * vvt[k] - alpha * v_v[k]
            for i in range(nv):
                s = gv[i]
                for k in range(nv):
                    s -= Kv[i, k] * wu[k] + Cv[i, k] * wv[k]
                rv[i] = s
            for j in range(nw):
                rv[wheel_dof[j]] += alpha * p[j]  # −α F_n with F_n = −p on wheels
            for i in range(nv):
                s = 0.0
                for k in range(nv):
                    s += Sv_inv[i, k] * rv[k]
                av0[i] = s
            # predicted compressions and contact flexibility
            for j in range(nw):
                wr = 0.0
                for q in range(4):
                    d = dofs[j, q]
                    wr += Ns[j, q] * (ut[d] + beta * dt * dt * a0[d])
                wd = wheel_dof[j]
                zw = uvt[wd] + beta * dt * dt * av0[wd]
                dstar[j] = zw - wr - eta[j]
                for k in range(nw):
                    fr = 0.0
                    for q in range(4):
                        for r in range(4):
                            # S⁻¹ between rail DOFs rq and rdofs[k, r] from the
                            # windowed column of rdofs[k, r]
                            off = dofs[j, q] - dofs[k, r] + W
                            if 0 <= off <= 2 * W:
                                fr += Ns[j, q] * Xw[Xrow[rdofs[k, r]], off] * Ns[k, r]
                    Phi[j, k] = c1 * (fr + Sv_inv[wd, wheel_dof[k]])
            # Newton on p − P(δ* − Φp) = 0
            converged = False
            worst = 0
            for _it in range(newton_max_iter):
                for j in range(nw):
                    for k in range(nw):
                        J[j, k] = 1.0 if j == k else 0.0
                for j in range(nw):
                    dj = dstar[j]
                    for k in range(nw):
                        dj -= Phi[j, k] * p[k]
                    if dj > 0:
                        Pj = (dj / Gc[j]) ** 1.5
                        dP = 1.5 * np.sqrt(dj) / Gc[j] ** 1.5
                    else:
                        Pj = 0.0
                        dP = 0.0
                    res[j] = p[j] - Pj
                    for k in range(nw):
                        J[j, k] += dP * Phi[j, k]
                _small_solve(J, res, dp)
                err = 0.0
                scale = 1.0
                for j in range(nw):
                    p[j] -= dp[j]
                    if p[j] < 0:
                        p[j] = 0.0
                    if abs(dp[j]) > err:
                        err = abs(dp[j])
                        worst = j
                    scale = max(scale, abs(p[j]))
                stats[0] += 1.0
                if err < 1e-10 * scale:
                    converged = True
                    break
            if not converged:
                stats[1] += 1.0
                if stats[2] < 0:
                    stats[2] = step0 + step + 1
                    stats[3] = worst
            for j in range(nw):
                if p[j] == 0.0:
                    stats[4] += 1.0
                    if stats[5] < 0:
                        stats[5] = step0 + step + 1
                        stats[6] = j
            # vehicle update: a_v = av0 − (1+α) Σ_j S_v⁻¹[:, w_j] p_j
            for i in range(nv):
                s = av0[i]
                for j in range(nw):
                    s -= (1 + alpha) * Sv_inv[i, wheel_dof[j]] * p[j]
                a_v[i] = s
                u_v[i] = uvt[i] + beta * dt * dt * s
                v_v[i] = vvt[i] + gamma * dt * s
        # ---- track update with contact forces: a = a0 + (1+α) S⁻¹ B p, from the windowed
        # influence columns of the rail DOFs (exact to the window tolerance)
        for j in range(nw):
            for q in range(4):
                xr = Xrow[rdofs[j, q]]
                f = (1 + alpha) * p[j] * Ns[j, q]
                i0 = dofs[j, q] - W
                for k in range(max(0, -i0), min(2 * W + 1, n - i0)):
                    a0[i0 + k] += f * Xw[xr, k]
        for i in range(n):
            ai = a0[i]
            a[i] = ai
            u[i] = ut[i] + beta * dt * dt * ai
            v[i] = vt[i] + gamma * dt * ai
        for j in range(nw):
            for q in range(4):
                p_prev_dofs[j, q] = dofs[j, q]
                p_prev_N[j, q] = Ns[j, q]
        # ---- output
        if (step + 1) % out_every == 0:
            for m in range(nm):
                fl = meas_g[m] - f_shift  # the fastening in the model (outside: at rest)
                if fl < 0 or fl >= nf:
                    out_F[k_out, m] = 0.0
                    out_wr[k_out, m] = 0.0
                    continue
                rel = u[fast_rail[fl]]
                relv = v[fast_rail[fl]]
                if fast_base[fl] >= 0:
                    rel -= u[fast_base[fl]]
                    relv -= v[fast_base[fl]]
                out_F[k_out, m] = kf * rel + cf * relv
                out_wr[k_out, m] = u[fast_rail[fl]]
            for j in range(nw):
                out_P[k_out, j] = p[j]
                out_eta[k_out, j] = eta[j]
            for i in range(nv):
                out_zv[k_out, i] = u_v[i]
            k_out += 1
    return k_out


# --------------------------------------------------------------------------- system
#: Influence columns of S⁻¹ are kept where |S⁻¹| exceeds this fraction of the column's
#: largest entry (S⁻¹ of the effective matrix decays exponentially along the track).
WINDOW_TOL = 1e-13


@numba.njit(cache=True)
def _fill_windows(cval, cptr, cfirst, rval, rptr, rlast, rail_perm, W, Xw):
    """Xw[c, k] = S⁻¹[rail_perm[c] − W + k, rail_perm[c]]; returns the largest dropped
    entry relative to its column maximum."""
    n = cptr.size - 1
    e = np.zeros(n)
    x = np.empty(n)
    worst = 0.0
    for c in range(rail_perm.size):
        r = rail_perm[c]
        e[r] = 1.0
        _env_solve(cval, cptr, cfirst, rval, rptr, rlast, e, x)
        e[r] = 0.0
        cmax = 0.0
        for i in range(n):
            cmax = max(cmax, abs(x[i]))
        for i in range(n):
            k = i - r + W
            if 0 <= k <= 2 * W:
                Xw[c, k] = x[i]
            else:
                worst = max(worst, abs(x[i]) / cmax)
    return worst


#: Grid of DOF positions: 1 / POSITION_GRID of an element length.
POSITION_GRID = 10**6


def position_key(track_model) -> np.ndarray:
    """Each DOF's position as an integer on a grid of 1e-6 element lengths: DOFs at one x
    (computed by different sums, an ulp apart) tie exactly, so orderings and translations
    built on it are exact on a periodic track."""
    return np.round(track_model.dof_x / track_model.element_length
                    * POSITION_GRID).astype(np.int64)


def track_dof_order(track_model) -> np.ndarray:
    """DOF ordering along the track: by position, the deeper layer first (ballast, then
    the support, then the rail node above it). For this chain-like structure it gives about
    half the Cholesky envelope of a reverse Cuthill–McKee ordering (6.5 k against 12.1 k
    entries for a 71 m monolithic track)."""
    key = position_key(track_model)
    kind = -track_model.dof_layer
    return np.lexsort((np.arange(key.size), kind, key)).astype(np.int64)


def _influence_windows(env, rail_perm, n, period: int | None = None,
                       stats: dict | None = None):
    """Columns of S⁻¹ for every rail DOF, truncated to a window of ±W permuted indices.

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
    """
    # first guess from the decay of a few interior columns (the track is nearly periodic)
    mid = rail_perm.size // 2
    probe = rail_perm[mid - 8: mid + 8].astype(np.int64)
    Xp = np.zeros((probe.size, 2 * n + 1))
    _fill_windows(*env, probe, n, Xp)
    radius = 0
    for row in Xp:
        big = np.flatnonzero(np.abs(row) > WINDOW_TOL * np.abs(row).max())
        radius = max(radius, int(np.max(np.abs(big - n))))
    W = min(int(1.2 * radius) + 4, n)
    while True:
        Xw, row, worst, solved, translated = _fill_periodic(env, rail_perm, n, W, period)
        if worst <= WINDOW_TOL or 2 * W + 1 >= n:
            if stats is not None:
                stats.update(solved_columns=solved, translated=translated)
            return Xw, row, W
        W = int(W * 1.5)


def _fill_periodic(env, rail_perm, n, W, period):
    """The windows (see :func:`_influence_windows`): (table, row of each rail DOF, the
    largest dropped entry, the number of columns solved, whether the periodic translation
    was used)."""
    perm = rail_perm.astype(np.int64)
    nr = perm.size
    q = period or 0

    def solve_all():
        Xw = np.zeros((nr, 2 * W + 1))
        return Xw, np.arange(nr, dtype=np.int64), _fill_windows(*env, perm, W, Xw), nr, False

    if q <= 0 or nr < 4 * q:
        return solve_all()
    c0 = (nr // 2) // q * q  # the reference period: rail DOFs c0 … c0 + q − 1
    d = int(perm[c0 + q] - perm[c0])
    shift_ok = np.all(perm[q:] - perm[:-q] == d)
    margin = W + 2 * d
    interior = (perm >= margin) & (perm <= n - 1 - margin)
    if not shift_ok or not interior[c0:c0 + q].all():
        return solve_all()
    exact = np.flatnonzero(~interior)  # near the ends: solved
    Xw = np.zeros((q + exact.size, 2 * W + 1))
    worst = _fill_windows(*env, perm[c0:c0 + q], W, Xw[:q])
    c = np.flatnonzero(interior)
    row = np.empty(nr, dtype=np.int64)
    row[c] = (c - c0) % q
    if exact.size:
        sub = np.zeros((exact.size, 2 * W + 1))
        worst = max(worst, _fill_windows(*env, perm[exact], W, sub))
        Xw[q:] = sub
        row[exact] = q + np.arange(exact.size)
    # check the translation on a few interior columns away from the reference period
    check = c[np.linspace(0, c.size - 1, 4).astype(int)]
    test = np.zeros((check.size, 2 * W + 1))
    _fill_windows(*env, perm[check], W, test)
    scale = np.abs(test).max(axis=1, keepdims=True)
    if np.any(np.abs(test - Xw[row[check]]) > 1e-11 * scale):
        return solve_all()
    return Xw, row, worst, q + exact.size + check.size, True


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


@dataclass
class CoupledSystem:
    """Everything the kernel needs, prepared once from the track and vehicle models.

    Build with :meth:`prepare`; advance with :meth:`run` (chunks) after :meth:`set_state`.
    """

    dt: float
    alpha: float
    beta: float
    gamma: float
    K: sp.csr_matrix
    C: sp.csr_matrix
    M: sp.csr_matrix
    ab: np.ndarray
    perm: np.ndarray
    perm_inv: np.ndarray
    Xw: np.ndarray
    Xrow: np.ndarray
    W: int
    rail_x0: float
    L: float
    phi: float
    n_rail_dof: int
    # vehicle (empty arrays for moving loads)
    Kv: np.ndarray
    Cv: np.ndarray
    Sv_inv: np.ndarray
    gv: np.ndarray
    wheel_dof: np.ndarray
    moving_loads: bool
    G: np.ndarray
    x_wheel0: np.ndarray
    speed: float
    profile_x0: float
    profile_dx: float
    profile_z: np.ndarray
    ramp: float
    kf: float
    cf: float
    measured: np.ndarray
    fast_rail: np.ndarray
    fast_base: np.ndarray
    window: MovingWindow | None = None
    shift_src: np.ndarray | None = None
    shift_dst: np.ndarray | None = None

    @classmethod
    def prepare(cls, track_model, vehicle, *, dt: float, speed: float, x_wheel0, alpha=-0.05,
                profile=None, ramp: float = 0.0, measured: np.ndarray | None = None,
                contact_profile: str = "conical",
                window: MovingWindow | None = None) -> CoupledSystem:
        """The kernel system of ``track_model`` and ``vehicle``.

        ``measured``: the fastenings whose forces are stored, as indices along the track
        run over (fastening k at x = k·a); default every fastening of the model.
        ``window``: the model is a moving window of that track (:class:`MovingWindow`);
        default None, the model is the whole track.
        """
        from railseat.contact import hertz_constant
        from railseat.vehicle import MovingLoads

        beta, gamma = hht_parameters(alpha)
        K, C, M = track_model.K, track_model.C, track_model.M
        S = (M + (1 + alpha) * (gamma * dt * C + beta * dt * dt * K)).tocsr()
        perm = track_dof_order(track_model)
        perm_inv = np.empty_like(perm)
        perm_inv[perm] = np.arange(perm.size)
        Sp = S[perm][:, perm].tocsr()
        Kp, Cp, Mp = (A[perm][:, perm].tocsr() for A in (K, C, M))
        coo = Sp.tocoo()
        u = int(np.max(np.abs(coo.row - coo.col)))
        n = Sp.shape[0]
        ab_full = np.zeros((u + 1, n))
        mask = coo.col >= coo.row
        ab_full[u + coo.row[mask] - coo.col[mask], coo.col[mask]] = coo.data[mask]
        ab = sla.cholesky_banded(ab_full, lower=False)
        n_rail = 2 * track_model.rail_x.size
        env = envelope_arrays(ab)
        Xw, Xrow, W = _influence_windows(env, perm_inv[:n_rail], n,
                                   period=2 * track_model.elements_per_bay
                                   * track_model.period_bays)
        moving = isinstance(vehicle, MovingLoads)
        if moving:
            z0 = np.zeros((0, 0))
            Kv = Cv = Sv_inv = z0
            gv = np.zeros(0)
            wheel_dof = np.zeros(vehicle.n_wheels, dtype=np.int64)
            G = np.ones(vehicle.n_wheels)
        else:
            Kv, Cv = vehicle.K, vehicle.C
            Sv = vehicle.M + (1 + alpha) * (gamma * dt * Cv + beta * dt * dt * Kv)
            Sv_inv = np.linalg.inv(Sv)
            gv = vehicle.gravity_force.copy()
            wheel_dof = vehicle.wheel_dofs.astype(np.int64)
            G = np.array([hertz_constant(r, contact_profile) for r in vehicle.wheel_radius])
        if measured is None:
            measured = np.arange(track_model.fastening_x.size)
        fast_rail = perm_inv[track_model.fastening_rail_dof]
        if track_model.rigid_base:
            fast_base = np.full(fast_rail.size, -1, dtype=np.int64)
        else:
            fast_base = perm_inv[track_model.fastening_base_dof]
        src = dst = None
        if window is not None:
            src, dst = shift_maps(track_model, perm_inv, window.bays)
        f = track_model.track.fastening
        prof_z = np.zeros(0) if profile is None else np.asarray(profile.z, float)
        system = cls(
            dt=dt, alpha=alpha, beta=beta, gamma=gamma, K=Kp, C=Cp, M=Mp, ab=ab, perm=perm,
            perm_inv=perm_inv, Xw=Xw, Xrow=Xrow, W=W, rail_x0=float(track_model.rail_x[0]),
            L=track_model.element_length, phi=track_model.phi, n_rail_dof=n_rail,
            Kv=Kv, Cv=Cv, Sv_inv=Sv_inv, gv=gv, wheel_dof=wheel_dof, moving_loads=moving,
            G=G, x_wheel0=np.asarray(x_wheel0, float), speed=float(speed),
            profile_x0=0.0 if profile is None else profile.x0,
            profile_dx=1.0 if profile is None else profile.dx, profile_z=prof_z,
            ramp=float(ramp), kf=f.stiffness, cf=f.damping,
            measured=np.asarray(measured, np.int64), fast_rail=fast_rail.astype(np.int64),
            fast_base=fast_base.astype(np.int64), window=window, shift_src=src, shift_dst=dst,
        )
        system._env = env  # the envelope layouts, built once
        return system

    # ------------------------------------------------------------------ state
    def set_state(self, u, v, a, u_v, v_v, a_v, p, p_dofs, p_N) -> None:
        """Initial state in the *original* track DOF order (converted to the permuted one)."""
        self.u = np.asarray(u, float)[self.perm].copy()
        self.v = np.asarray(v, float)[self.perm].copy()
        self.a = np.asarray(a, float)[self.perm].copy()
        self.u_v, self.v_v, self.a_v = (np.asarray(z, float).copy() for z in (u_v, v_v, a_v))
        self.p = np.asarray(p, float).copy()
        self.p_dofs = self.perm_inv[np.asarray(p_dofs, np.int64)].copy()
        self.p_N = np.asarray(p_N, float).copy()
        self.t = 0.0
        self.stats = np.zeros(N_STATS)  # see STAT_* (kernel counters)
        self.stats[[STAT_FIRST_NOT_CONVERGED, STAT_FIRST_LOST_CONTACT]] = -1
        self.newton_max_iter = NEWTON_MAX_ITER
        self.steps_done = 0
        # the moving window: [position of the model's left end [m], index of the track
        # fastening that is the model's fastening 0]
        w = self.window
        self.win = np.zeros(2) if w is None else np.array([w.start, float(w.start_bays)])
        # kernel layouts: K and C in upper diagonal storage, the factor's envelope
        u = self.ab.shape[0] - 1
        self._Kb, self._Cb = upper_diagonals(self.K, u), upper_diagonals(self.C, u)
        if not hasattr(self, "_env"):
            self._env = envelope_arrays(self.ab)

    def _window_args(self) -> tuple:
        w = self.window
        none = np.zeros(0, dtype=np.int64)
        if w is None:
            return 0.0, np.inf, 0, none, none, float(np.min(self.x_wheel0))
        return (w.period, w.trigger, w.bays, self.shift_src, self.shift_dst,
                float(np.min(self.x_wheel0)))

    @property
    def window_offset(self) -> float:
        """Position of the model's left end on the track run over [m] (0 without a
        moving window)."""
        return float(self.win[0])

    @property
    def window_shifts(self) -> int:
        """How many times the moving window has moved on (0 without one)."""
        w = self.window
        return 0 if w is None else int(round((self.win[1] - w.start_bays) / w.bays))

    def track_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u, v, a) in the original DOF order."""
        return self.u[self.perm_inv], self.v[self.perm_inv], self.a[self.perm_inv]

    def run(self, n_steps: int, out_every: int, outputs: dict, i0: int) -> int:
        """Advance n_steps; write every out_every-th step into ``outputs`` from row i0."""
        k = _run_chunk(
            int(n_steps), self.t, self.dt, self.alpha, self.beta, self.gamma,
            self._Kb, self._Cb, *self._env, self.perm_inv, self.Xw, self.Xrow, self.W,
            self.rail_x0, self.L, self.phi,
            self.u, self.v, self.a,
            self.Kv, self.Cv, self.Sv_inv, self.gv, self.wheel_dof,
            self.u_v, self.v_v, self.a_v,
            self.x_wheel0, self.speed, self.G, self.moving_loads, self.p, self.p_dofs, self.p_N,
            self.profile_x0, self.profile_dx, self.profile_z, self.ramp,
            self.win, *self._window_args(),
            int(out_every), self.kf, self.cf, self.measured, self.fast_rail, self.fast_base,
            outputs["F"], outputs["P"], outputs["wr"], outputs["zv"], outputs["eta"],
            int(i0), self.stats, int(self.newton_max_iter), int(self.steps_done),
        )
        self.t += n_steps * self.dt
        self.steps_done += int(n_steps)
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
