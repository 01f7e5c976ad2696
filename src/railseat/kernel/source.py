"""The time-stepping kernel of :mod:`railseat.solver`, in numba's Python dialect.

Written by hand: no library advances a banded linear system with a small nonlinear contact
block this way at O(DOF) cost per step (see :mod:`railseat.solver` for the scheme). The
entry points (:func:`_run_chunk`, :func:`_fill_windows`, :func:`_block_factor`, the banded
Cholesky factor and solve; :data:`railseat.kernel.SOURCE_FUNCTIONS`) are called from
Python through :func:`railseat.kernel.entry_points`, which runs this source either compiled
ahead of time into an extension module (no numba in the process that runs it) or by
numba's JIT. Their argument types are fixed by :data:`railseat.kernel.SIGNATURES`.
"""

import numba
import numpy as np

#: Fast-math flags of the two linear-algebra kernels: reassociation and fused multiply-add
#: only (they let LLVM vectorise the sums; the kernel matches the numpy reference to 1e-7,
#: tests/test_simulation.py). Not "nnan"/"ninf": a NaN or infinity must propagate so that
#: the divergence check sees it.
_FAST = {"reassoc", "contract"}


@numba.njit(cache=True, fastmath=_FAST)
def _band_matvec2(Kb, Cb, doff, x, y, out):
    """out = K x + C y for two symmetric matrices in upper diagonal storage of their
    diagonals doff (0 first; the others are zero in both, or left to
    :func:`_coo_matvec2`), Kb[t, i] = K[i, i + doff[t]], and Cb[t, i] = C[i, i + doff[t]]
    for the first Cb.shape[0] diagonals only: on the later ones C is zero (or left to
    :func:`_coo_matvec2`: :func:`railseat.solver.split_diagonals` sweeps C only where it
    is not sparse; a track's damping sits on fewer diagonals than its stiffness).

    Diagonal by diagonal, so that every inner loop is a contiguous, branch-free sweep the
    compiler vectorises (about twice as fast as a CSR loop on these matrices, whose band is
    about a quarter full: the zeros cost less than the indirect indexing — except on the
    diagonals a tenth full, which :func:`railseat.solver.split_diagonals` hands to
    :func:`_coo_matvec2`); diagonals that are zero in both matrices (a slab track's 6–8 of
    11) are not stored. A diagonal's upper
    (K[i, i + d] x[i + d]) and lower (K[i − d, i] x[i − d]) terms are added to a row in one
    sweep: out is read and written once a diagonal instead of twice, and the diagonal's
    second read is d rows behind its first, in the first-level cache (one car ≈ 8.1 → 6.4 µs,
    the 6-car train ≈ 22 → 16 µs, in isolation). The memory traffic, not the arithmetic, is
    what this costs. The step itself forms the main diagonal's terms in its predictor's
    sweep and calls :func:`_band_matvec2_off` for the rest; this whole product is theirs
    together (tests/test_kernel.py checks it against the dense product)."""
    n = Kb.shape[1]
    for i in range(n):
        out[i] = Kb[0, i] * x[i] + Cb[0, i] * y[i]
    _band_matvec2_off(Kb, Cb, doff, x, y, out)


@numba.njit(cache=True, fastmath=_FAST)
def _band_matvec2_off(Kb, Cb, doff, x, y, out):
    """out += the terms of :func:`_band_matvec2`'s diagonals after the first (the main
    diagonal's, which the kernel forms in its predictor's sweep: x and y are not read
    again for it)."""
    n = Kb.shape[1]
    nc = Cb.shape[0]
    for t in range(1, doff.size):
        # unsigned indices: an index i + d with d read from an array could be negative for
        # all the compiler knows, and the wrap-around check of a negative index would keep
        # these loops from being vectorised (2–3×); unsigned, no check is made. (Views
        # shifted by d did the same, but each view costs a reference count taken and
        # released — atomic operations, ≈ 0.5 µs a step for the one car's 72 views.)
        tu = np.uint64(t)
        d = np.uint64(doff[t])
        m = np.uint64(n) - d
        mid = m - d if m > d else np.uint64(0)
        if t < nc:
            # rows 0 … d − 1: the upper term only
            for i in range(min(d, m)):
                out[i] += Kb[tu, i] * x[i + d] + Cb[tu, i] * y[i + d]
            # rows d … n − d − 1: both terms (row j + d: upper from column j + 2d, lower
            # from j)
            for j in range(mid):
                jd = j + d
                out[jd] += (Kb[tu, jd] * x[jd + d] + Cb[tu, jd] * y[jd + d]) + (
                    Kb[tu, j] * x[j] + Cb[tu, j] * y[j])
            # rows n − d … n − 1 (and every row ≥ d where 2d > n): the lower term only
            for j in range(mid, m):
                out[j + d] += Kb[tu, j] * x[j] + Cb[tu, j] * y[j]
        else:  # the same, K alone
            for i in range(min(d, m)):
                out[i] += Kb[tu, i] * x[i + d]
            for j in range(mid):
                jd = j + d
                out[jd] += Kb[tu, jd] * x[jd + d] + Kb[tu, j] * x[j]
            for j in range(mid, m):
                out[j + d] += Kb[tu, j] * x[j]


@numba.njit(cache=True, fastmath=_FAST)
def _coo_matvec2(ci, cj, kv, cv, x, y, out):
    """out += K x + C y for the entries K[i, j] = K[j, i] = kv[e], C[i, j] = C[j, i] =
    cv[e], (i, j) = (ci[e], cj[e]), i < j, K's zero beyond the first kv.size entries (C's
    entries on the diagonals where only K is swept, :func:`railseat.solver.split_diagonals`):
    the diagonals of the band too sparse for :func:`_band_matvec2` (under
    :data:`railseat.solver.SPARSE_DIAGONAL` of their rows non-zero: a slab track's
    slab-to-slab and rail-to-next-bay diagonals, one or two entries a bay). Entry by entry,
    with indirect indexing, but only over the non-zeros: where a diagonal is one tenth
    full, its sweep costs more than its entries (one car's mat-vec ≈ 5.0 → 4.0 µs, the
    floating slab's ≈ 12.8 → 9.4 µs, in isolation)."""
    for e in range(kv.size):
        i = ci[e]
        j = cj[e]
        k = kv[e]
        c = cv[e]
        out[i] += k * x[j] + c * y[j]
        out[j] += k * x[i] + c * y[i]
    for e in range(kv.size, ci.size):
        i = ci[e]
        j = cj[e]
        c = cv[e]
        out[i] += c * y[j]
        out[j] += c * y[i]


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



@numba.njit(cache=True, fastmath=_FAST)
def _block_solve(P, D, Q, brow, b, x):
    """Solve S x = b for S block tridiagonal in blocks of 12 (:func:`railseat.solver.
    block_tridiagonal_factor`): row 12 brow[i] + k of P, D, Q holds column k of block i's
    P_i = B_i D_{i−1}⁻¹, D_i⁻¹ and Q_i = D_i⁻¹ B_{i+1}ᵀ (blocks whose three are equal share
    their rows), with S's diagonal blocks A_i, its sub-diagonal blocks B_i and
    D_i = A_i − P_i B_iᵀ (block LDLᵀ; P_0 = Q_{nb−1} = 0):

        forward   y_i = b_i − P_i y_{i−1},  x_i ← D_i⁻¹ y_i,
        backward  x_i ← x_i − Q_i x_{i+1}.

    D_i⁻¹ y_i is formed in the forward sweep, where it is off the chain from block to
    block (the next block needs y_i, not D_i⁻¹ y_i); the backward sweep's chain is then the
    Q_i product alone (≈ 8 % faster than D_i⁻¹ in the backward sweep, whose sum waited for
    it; more partial sums than two gain nothing: the solve is bound by its loads and
    multiply-adds, not by the chain's latency).

    Written out for the 12 rows of a block, so that the block's values (its sums s and t,
    and the previous block's y) stay in registers and the compiler's straight-line
    vectoriser turns each line of four sums into one vector operation: the chain from block
    to block is one 12 × 12 mat-vec whose 12 sums run side by side (each in two partial
    sums, over even and odd k, which halves the chain's length), where the envelope
    solve's chain runs DOF by DOF. Measured on the tracks here: about a third of the
    envelope solve's time (without the vectoriser a half; the loop form of the same
    arithmetic is no faster than the envelope solve, and the two sweeps' 12 × 12 mat-vec
    written once as a function of 36 values returning 24 is ≈ 15 % slower than written out
    twice). b and x: 12 × (number of blocks) entries, the padding beyond the system's DOFs
    zero in b."""
    nb = brow.size
    y0 = 0.0; y1 = 0.0; y2 = 0.0; y3 = 0.0
    y4 = 0.0; y5 = 0.0; y6 = 0.0; y7 = 0.0
    y8 = 0.0; y9 = 0.0; y10 = 0.0; y11 = 0.0
    for i in range(nb):
        o = 12 * i
        q = 12 * brow[i]  # block i's factor: rows q … q + 11
        s0 = b[o + 0]; s1 = b[o + 1]; s2 = b[o + 2]; s3 = b[o + 3]
        s4 = b[o + 4]; s5 = b[o + 5]; s6 = b[o + 6]; s7 = b[o + 7]
        s8 = b[o + 8]; s9 = b[o + 9]; s10 = b[o + 10]; s11 = b[o + 11]
        t0 = 0.0; t1 = 0.0; t2 = 0.0; t3 = 0.0
        t4 = 0.0; t5 = 0.0; t6 = 0.0; t7 = 0.0
        t8 = 0.0; t9 = 0.0; t10 = 0.0; t11 = 0.0
        m = q + 0
        s0 -= P[m, 0] * y0; s1 -= P[m, 1] * y0; s2 -= P[m, 2] * y0; s3 -= P[m, 3] * y0
        s4 -= P[m, 4] * y0; s5 -= P[m, 5] * y0; s6 -= P[m, 6] * y0; s7 -= P[m, 7] * y0
        s8 -= P[m, 8] * y0; s9 -= P[m, 9] * y0; s10 -= P[m, 10] * y0; s11 -= P[m, 11] * y0
        m = q + 1
        t0 -= P[m, 0] * y1; t1 -= P[m, 1] * y1; t2 -= P[m, 2] * y1; t3 -= P[m, 3] * y1
        t4 -= P[m, 4] * y1; t5 -= P[m, 5] * y1; t6 -= P[m, 6] * y1; t7 -= P[m, 7] * y1
        t8 -= P[m, 8] * y1; t9 -= P[m, 9] * y1; t10 -= P[m, 10] * y1; t11 -= P[m, 11] * y1
        m = q + 2
        s0 -= P[m, 0] * y2; s1 -= P[m, 1] * y2; s2 -= P[m, 2] * y2; s3 -= P[m, 3] * y2
        s4 -= P[m, 4] * y2; s5 -= P[m, 5] * y2; s6 -= P[m, 6] * y2; s7 -= P[m, 7] * y2
        s8 -= P[m, 8] * y2; s9 -= P[m, 9] * y2; s10 -= P[m, 10] * y2; s11 -= P[m, 11] * y2
        m = q + 3
        t0 -= P[m, 0] * y3; t1 -= P[m, 1] * y3; t2 -= P[m, 2] * y3; t3 -= P[m, 3] * y3
        t4 -= P[m, 4] * y3; t5 -= P[m, 5] * y3; t6 -= P[m, 6] * y3; t7 -= P[m, 7] * y3
        t8 -= P[m, 8] * y3; t9 -= P[m, 9] * y3; t10 -= P[m, 10] * y3; t11 -= P[m, 11] * y3
        m = q + 4
        s0 -= P[m, 0] * y4; s1 -= P[m, 1] * y4; s2 -= P[m, 2] * y4; s3 -= P[m, 3] * y4
        s4 -= P[m, 4] * y4; s5 -= P[m, 5] * y4; s6 -= P[m, 6] * y4; s7 -= P[m, 7] * y4
        s8 -= P[m, 8] * y4; s9 -= P[m, 9] * y4; s10 -= P[m, 10] * y4; s11 -= P[m, 11] * y4
        m = q + 5
        t0 -= P[m, 0] * y5; t1 -= P[m, 1] * y5; t2 -= P[m, 2] * y5; t3 -= P[m, 3] * y5
        t4 -= P[m, 4] * y5; t5 -= P[m, 5] * y5; t6 -= P[m, 6] * y5; t7 -= P[m, 7] * y5
        t8 -= P[m, 8] * y5; t9 -= P[m, 9] * y5; t10 -= P[m, 10] * y5; t11 -= P[m, 11] * y5
        m = q + 6
        s0 -= P[m, 0] * y6; s1 -= P[m, 1] * y6; s2 -= P[m, 2] * y6; s3 -= P[m, 3] * y6
        s4 -= P[m, 4] * y6; s5 -= P[m, 5] * y6; s6 -= P[m, 6] * y6; s7 -= P[m, 7] * y6
        s8 -= P[m, 8] * y6; s9 -= P[m, 9] * y6; s10 -= P[m, 10] * y6; s11 -= P[m, 11] * y6
        m = q + 7
        t0 -= P[m, 0] * y7; t1 -= P[m, 1] * y7; t2 -= P[m, 2] * y7; t3 -= P[m, 3] * y7
        t4 -= P[m, 4] * y7; t5 -= P[m, 5] * y7; t6 -= P[m, 6] * y7; t7 -= P[m, 7] * y7
        t8 -= P[m, 8] * y7; t9 -= P[m, 9] * y7; t10 -= P[m, 10] * y7; t11 -= P[m, 11] * y7
        m = q + 8
        s0 -= P[m, 0] * y8; s1 -= P[m, 1] * y8; s2 -= P[m, 2] * y8; s3 -= P[m, 3] * y8
        s4 -= P[m, 4] * y8; s5 -= P[m, 5] * y8; s6 -= P[m, 6] * y8; s7 -= P[m, 7] * y8
        s8 -= P[m, 8] * y8; s9 -= P[m, 9] * y8; s10 -= P[m, 10] * y8; s11 -= P[m, 11] * y8
        m = q + 9
        t0 -= P[m, 0] * y9; t1 -= P[m, 1] * y9; t2 -= P[m, 2] * y9; t3 -= P[m, 3] * y9
        t4 -= P[m, 4] * y9; t5 -= P[m, 5] * y9; t6 -= P[m, 6] * y9; t7 -= P[m, 7] * y9
        t8 -= P[m, 8] * y9; t9 -= P[m, 9] * y9; t10 -= P[m, 10] * y9; t11 -= P[m, 11] * y9
        m = q + 10
        s0 -= P[m, 0] * y10; s1 -= P[m, 1] * y10; s2 -= P[m, 2] * y10; s3 -= P[m, 3] * y10
        s4 -= P[m, 4] * y10; s5 -= P[m, 5] * y10; s6 -= P[m, 6] * y10; s7 -= P[m, 7] * y10
        s8 -= P[m, 8] * y10; s9 -= P[m, 9] * y10; s10 -= P[m, 10] * y10; s11 -= P[m, 11] * y10
        m = q + 11
        t0 -= P[m, 0] * y11; t1 -= P[m, 1] * y11; t2 -= P[m, 2] * y11; t3 -= P[m, 3] * y11
        t4 -= P[m, 4] * y11; t5 -= P[m, 5] * y11; t6 -= P[m, 6] * y11; t7 -= P[m, 7] * y11
        t8 -= P[m, 8] * y11; t9 -= P[m, 9] * y11; t10 -= P[m, 10] * y11; t11 -= P[m, 11] * y11
        y0 = s0 + t0; y1 = s1 + t1; y2 = s2 + t2; y3 = s3 + t3
        y4 = s4 + t4; y5 = s5 + t5; y6 = s6 + t6; y7 = s7 + t7
        y8 = s8 + t8; y9 = s9 + t9; y10 = s10 + t10; y11 = s11 + t11
        s0 = 0.0; s1 = 0.0; s2 = 0.0; s3 = 0.0
        s4 = 0.0; s5 = 0.0; s6 = 0.0; s7 = 0.0
        s8 = 0.0; s9 = 0.0; s10 = 0.0; s11 = 0.0
        t0 = 0.0; t1 = 0.0; t2 = 0.0; t3 = 0.0
        t4 = 0.0; t5 = 0.0; t6 = 0.0; t7 = 0.0
        t8 = 0.0; t9 = 0.0; t10 = 0.0; t11 = 0.0
        m = q + 0
        s0 += D[m, 0] * y0; s1 += D[m, 1] * y0; s2 += D[m, 2] * y0; s3 += D[m, 3] * y0
        s4 += D[m, 4] * y0; s5 += D[m, 5] * y0; s6 += D[m, 6] * y0; s7 += D[m, 7] * y0
        s8 += D[m, 8] * y0; s9 += D[m, 9] * y0; s10 += D[m, 10] * y0; s11 += D[m, 11] * y0
        m = q + 1
        t0 += D[m, 0] * y1; t1 += D[m, 1] * y1; t2 += D[m, 2] * y1; t3 += D[m, 3] * y1
        t4 += D[m, 4] * y1; t5 += D[m, 5] * y1; t6 += D[m, 6] * y1; t7 += D[m, 7] * y1
        t8 += D[m, 8] * y1; t9 += D[m, 9] * y1; t10 += D[m, 10] * y1; t11 += D[m, 11] * y1
        m = q + 2
        s0 += D[m, 0] * y2; s1 += D[m, 1] * y2; s2 += D[m, 2] * y2; s3 += D[m, 3] * y2
        s4 += D[m, 4] * y2; s5 += D[m, 5] * y2; s6 += D[m, 6] * y2; s7 += D[m, 7] * y2
        s8 += D[m, 8] * y2; s9 += D[m, 9] * y2; s10 += D[m, 10] * y2; s11 += D[m, 11] * y2
        m = q + 3
        t0 += D[m, 0] * y3; t1 += D[m, 1] * y3; t2 += D[m, 2] * y3; t3 += D[m, 3] * y3
        t4 += D[m, 4] * y3; t5 += D[m, 5] * y3; t6 += D[m, 6] * y3; t7 += D[m, 7] * y3
        t8 += D[m, 8] * y3; t9 += D[m, 9] * y3; t10 += D[m, 10] * y3; t11 += D[m, 11] * y3
        m = q + 4
        s0 += D[m, 0] * y4; s1 += D[m, 1] * y4; s2 += D[m, 2] * y4; s3 += D[m, 3] * y4
        s4 += D[m, 4] * y4; s5 += D[m, 5] * y4; s6 += D[m, 6] * y4; s7 += D[m, 7] * y4
        s8 += D[m, 8] * y4; s9 += D[m, 9] * y4; s10 += D[m, 10] * y4; s11 += D[m, 11] * y4
        m = q + 5
        t0 += D[m, 0] * y5; t1 += D[m, 1] * y5; t2 += D[m, 2] * y5; t3 += D[m, 3] * y5
        t4 += D[m, 4] * y5; t5 += D[m, 5] * y5; t6 += D[m, 6] * y5; t7 += D[m, 7] * y5
        t8 += D[m, 8] * y5; t9 += D[m, 9] * y5; t10 += D[m, 10] * y5; t11 += D[m, 11] * y5
        m = q + 6
        s0 += D[m, 0] * y6; s1 += D[m, 1] * y6; s2 += D[m, 2] * y6; s3 += D[m, 3] * y6
        s4 += D[m, 4] * y6; s5 += D[m, 5] * y6; s6 += D[m, 6] * y6; s7 += D[m, 7] * y6
        s8 += D[m, 8] * y6; s9 += D[m, 9] * y6; s10 += D[m, 10] * y6; s11 += D[m, 11] * y6
        m = q + 7
        t0 += D[m, 0] * y7; t1 += D[m, 1] * y7; t2 += D[m, 2] * y7; t3 += D[m, 3] * y7
        t4 += D[m, 4] * y7; t5 += D[m, 5] * y7; t6 += D[m, 6] * y7; t7 += D[m, 7] * y7
        t8 += D[m, 8] * y7; t9 += D[m, 9] * y7; t10 += D[m, 10] * y7; t11 += D[m, 11] * y7
        m = q + 8
        s0 += D[m, 0] * y8; s1 += D[m, 1] * y8; s2 += D[m, 2] * y8; s3 += D[m, 3] * y8
        s4 += D[m, 4] * y8; s5 += D[m, 5] * y8; s6 += D[m, 6] * y8; s7 += D[m, 7] * y8
        s8 += D[m, 8] * y8; s9 += D[m, 9] * y8; s10 += D[m, 10] * y8; s11 += D[m, 11] * y8
        m = q + 9
        t0 += D[m, 0] * y9; t1 += D[m, 1] * y9; t2 += D[m, 2] * y9; t3 += D[m, 3] * y9
        t4 += D[m, 4] * y9; t5 += D[m, 5] * y9; t6 += D[m, 6] * y9; t7 += D[m, 7] * y9
        t8 += D[m, 8] * y9; t9 += D[m, 9] * y9; t10 += D[m, 10] * y9; t11 += D[m, 11] * y9
        m = q + 10
        s0 += D[m, 0] * y10; s1 += D[m, 1] * y10; s2 += D[m, 2] * y10; s3 += D[m, 3] * y10
        s4 += D[m, 4] * y10; s5 += D[m, 5] * y10; s6 += D[m, 6] * y10; s7 += D[m, 7] * y10
        s8 += D[m, 8] * y10; s9 += D[m, 9] * y10; s10 += D[m, 10] * y10; s11 += D[m, 11] * y10
        m = q + 11
        t0 += D[m, 0] * y11; t1 += D[m, 1] * y11; t2 += D[m, 2] * y11; t3 += D[m, 3] * y11
        t4 += D[m, 4] * y11; t5 += D[m, 5] * y11; t6 += D[m, 6] * y11; t7 += D[m, 7] * y11
        t8 += D[m, 8] * y11; t9 += D[m, 9] * y11; t10 += D[m, 10] * y11; t11 += D[m, 11] * y11
        x[o + 0] = s0 + t0; x[o + 1] = s1 + t1; x[o + 2] = s2 + t2; x[o + 3] = s3 + t3
        x[o + 4] = s4 + t4; x[o + 5] = s5 + t5; x[o + 6] = s6 + t6; x[o + 7] = s7 + t7
        x[o + 8] = s8 + t8; x[o + 9] = s9 + t9; x[o + 10] = s10 + t10; x[o + 11] = s11 + t11
    y0 = 0.0; y1 = 0.0; y2 = 0.0; y3 = 0.0
    y4 = 0.0; y5 = 0.0; y6 = 0.0; y7 = 0.0
    y8 = 0.0; y9 = 0.0; y10 = 0.0; y11 = 0.0
    for i in range(nb - 1, -1, -1):
        o = 12 * i
        q = 12 * brow[i]
        s0 = x[o + 0]; s1 = x[o + 1]; s2 = x[o + 2]; s3 = x[o + 3]
        s4 = x[o + 4]; s5 = x[o + 5]; s6 = x[o + 6]; s7 = x[o + 7]
        s8 = x[o + 8]; s9 = x[o + 9]; s10 = x[o + 10]; s11 = x[o + 11]
        t0 = 0.0; t1 = 0.0; t2 = 0.0; t3 = 0.0
        t4 = 0.0; t5 = 0.0; t6 = 0.0; t7 = 0.0
        t8 = 0.0; t9 = 0.0; t10 = 0.0; t11 = 0.0
        m = q + 0
        s0 -= Q[m, 0] * y0; s1 -= Q[m, 1] * y0; s2 -= Q[m, 2] * y0; s3 -= Q[m, 3] * y0
        s4 -= Q[m, 4] * y0; s5 -= Q[m, 5] * y0; s6 -= Q[m, 6] * y0; s7 -= Q[m, 7] * y0
        s8 -= Q[m, 8] * y0; s9 -= Q[m, 9] * y0; s10 -= Q[m, 10] * y0; s11 -= Q[m, 11] * y0
        m = q + 1
        t0 -= Q[m, 0] * y1; t1 -= Q[m, 1] * y1; t2 -= Q[m, 2] * y1; t3 -= Q[m, 3] * y1
        t4 -= Q[m, 4] * y1; t5 -= Q[m, 5] * y1; t6 -= Q[m, 6] * y1; t7 -= Q[m, 7] * y1
        t8 -= Q[m, 8] * y1; t9 -= Q[m, 9] * y1; t10 -= Q[m, 10] * y1; t11 -= Q[m, 11] * y1
        m = q + 2
        s0 -= Q[m, 0] * y2; s1 -= Q[m, 1] * y2; s2 -= Q[m, 2] * y2; s3 -= Q[m, 3] * y2
        s4 -= Q[m, 4] * y2; s5 -= Q[m, 5] * y2; s6 -= Q[m, 6] * y2; s7 -= Q[m, 7] * y2
        s8 -= Q[m, 8] * y2; s9 -= Q[m, 9] * y2; s10 -= Q[m, 10] * y2; s11 -= Q[m, 11] * y2
        m = q + 3
        t0 -= Q[m, 0] * y3; t1 -= Q[m, 1] * y3; t2 -= Q[m, 2] * y3; t3 -= Q[m, 3] * y3
        t4 -= Q[m, 4] * y3; t5 -= Q[m, 5] * y3; t6 -= Q[m, 6] * y3; t7 -= Q[m, 7] * y3
        t8 -= Q[m, 8] * y3; t9 -= Q[m, 9] * y3; t10 -= Q[m, 10] * y3; t11 -= Q[m, 11] * y3
        m = q + 4
        s0 -= Q[m, 0] * y4; s1 -= Q[m, 1] * y4; s2 -= Q[m, 2] * y4; s3 -= Q[m, 3] * y4
        s4 -= Q[m, 4] * y4; s5 -= Q[m, 5] * y4; s6 -= Q[m, 6] * y4; s7 -= Q[m, 7] * y4
        s8 -= Q[m, 8] * y4; s9 -= Q[m, 9] * y4; s10 -= Q[m, 10] * y4; s11 -= Q[m, 11] * y4
        m = q + 5
        t0 -= Q[m, 0] * y5; t1 -= Q[m, 1] * y5; t2 -= Q[m, 2] * y5; t3 -= Q[m, 3] * y5
        t4 -= Q[m, 4] * y5; t5 -= Q[m, 5] * y5; t6 -= Q[m, 6] * y5; t7 -= Q[m, 7] * y5
        t8 -= Q[m, 8] * y5; t9 -= Q[m, 9] * y5; t10 -= Q[m, 10] * y5; t11 -= Q[m, 11] * y5
        m = q + 6
        s0 -= Q[m, 0] * y6; s1 -= Q[m, 1] * y6; s2 -= Q[m, 2] * y6; s3 -= Q[m, 3] * y6
        s4 -= Q[m, 4] * y6; s5 -= Q[m, 5] * y6; s6 -= Q[m, 6] * y6; s7 -= Q[m, 7] * y6
        s8 -= Q[m, 8] * y6; s9 -= Q[m, 9] * y6; s10 -= Q[m, 10] * y6; s11 -= Q[m, 11] * y6
        m = q + 7
        t0 -= Q[m, 0] * y7; t1 -= Q[m, 1] * y7; t2 -= Q[m, 2] * y7; t3 -= Q[m, 3] * y7
        t4 -= Q[m, 4] * y7; t5 -= Q[m, 5] * y7; t6 -= Q[m, 6] * y7; t7 -= Q[m, 7] * y7
        t8 -= Q[m, 8] * y7; t9 -= Q[m, 9] * y7; t10 -= Q[m, 10] * y7; t11 -= Q[m, 11] * y7
        m = q + 8
        s0 -= Q[m, 0] * y8; s1 -= Q[m, 1] * y8; s2 -= Q[m, 2] * y8; s3 -= Q[m, 3] * y8
        s4 -= Q[m, 4] * y8; s5 -= Q[m, 5] * y8; s6 -= Q[m, 6] * y8; s7 -= Q[m, 7] * y8
        s8 -= Q[m, 8] * y8; s9 -= Q[m, 9] * y8; s10 -= Q[m, 10] * y8; s11 -= Q[m, 11] * y8
        m = q + 9
        t0 -= Q[m, 0] * y9; t1 -= Q[m, 1] * y9; t2 -= Q[m, 2] * y9; t3 -= Q[m, 3] * y9
        t4 -= Q[m, 4] * y9; t5 -= Q[m, 5] * y9; t6 -= Q[m, 6] * y9; t7 -= Q[m, 7] * y9
        t8 -= Q[m, 8] * y9; t9 -= Q[m, 9] * y9; t10 -= Q[m, 10] * y9; t11 -= Q[m, 11] * y9
        m = q + 10
        s0 -= Q[m, 0] * y10; s1 -= Q[m, 1] * y10; s2 -= Q[m, 2] * y10; s3 -= Q[m, 3] * y10
        s4 -= Q[m, 4] * y10; s5 -= Q[m, 5] * y10; s6 -= Q[m, 6] * y10; s7 -= Q[m, 7] * y10
        s8 -= Q[m, 8] * y10; s9 -= Q[m, 9] * y10; s10 -= Q[m, 10] * y10; s11 -= Q[m, 11] * y10
        m = q + 11
        t0 -= Q[m, 0] * y11; t1 -= Q[m, 1] * y11; t2 -= Q[m, 2] * y11; t3 -= Q[m, 3] * y11
        t4 -= Q[m, 4] * y11; t5 -= Q[m, 5] * y11; t6 -= Q[m, 6] * y11; t7 -= Q[m, 7] * y11
        t8 -= Q[m, 8] * y11; t9 -= Q[m, 9] * y11; t10 -= Q[m, 10] * y11; t11 -= Q[m, 11] * y11
        y0 = s0 + t0; y1 = s1 + t1; y2 = s2 + t2; y3 = s3 + t3
        y4 = s4 + t4; y5 = s5 + t5; y6 = s6 + t6; y7 = s7 + t7
        y8 = s8 + t8; y9 = s9 + t9; y10 = s10 + t10; y11 = s11 + t11
        x[o + 0] = y0; x[o + 1] = y1; x[o + 2] = y2; x[o + 3] = y3
        x[o + 4] = y4; x[o + 5] = y5; x[o + 6] = y6; x[o + 7] = y7
        x[o + 8] = y8; x[o + 9] = y9; x[o + 10] = y10; x[o + 11] = y11


@numba.njit(cache=True)
def _band_lu_solve(A, b, x, bw):
    """Solve A x = b in place (A, b overwritten) for A with no entry further than bw from
    its diagonal: Gaussian elimination without pivoting, which keeps L and U in the band.

    For the contact Jacobian J = I + diag(P′) Φ (P′ ≥ 0, Φ the contact flexibility, symmetric
    positive semi-definite) no pivoting is needed: J is similar to I + P′^½ Φ P′^½ where
    P′ > 0, and its pivots are those of a matrix I + (positive semi-definite), each ≥ 1.
    Wheels in order along the train couple only with their neighbours (through the rail
    within the influence window, through their own car), so bw is a few wheels however
    long the train: O(n bw²) instead of the O(n³) of a dense elimination."""
    n = b.size
    for c in range(n):
        inv = 1.0 / A[c, c]
        last = min(n - 1, c + bw)
        for r in range(c + 1, last + 1):
            f = A[r, c] * inv
            if f != 0.0:
                for k in range(c + 1, last + 1):
                    A[r, k] -= f * A[c, k]
                b[r] -= f * b[c]
    for r in range(n - 1, -1, -1):
        s = b[r]
        for k in range(r + 1, min(n, r + bw + 1)):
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
def _add_columns(y, lo, hi, X, c, r0, r1, r2, r3, d0, d1, d2, d3, f0, f1, f2, f3):
    """y[i] += f0 X[r0, c + i − d0] + … + f3 X[r3, c + i − d3] for lo ≤ i < hi, the terms
    added in that order (the four columns of one wheel's rail element; the rows of X are
    zero-padded, so that each column's window covers the rows of all four). One sweep
    instead of four: y is read and written once (≈ 0.4 µs a step for one car). Unsigned
    indices, no views (see :func:`_band_matvec2`): a loop the compiler vectorises. Without
    fast-math: no fused multiply-add, the sums those of four sweeps in turn, to the bit."""
    q0, q1 = np.uint64(r0), np.uint64(r1)
    q2, q3 = np.uint64(r2), np.uint64(r3)
    s0, s1 = np.uint64(c + lo - d0), np.uint64(c + lo - d1)
    s2, s3 = np.uint64(c + lo - d2), np.uint64(c + lo - d3)
    base = np.uint64(lo)
    for t in range(np.uint64(hi - lo)):
        i = base + t
        y[i] = (((y[i] + f0 * X[q0, s0 + t]) + f1 * X[q1, s1 + t]) + f2 * X[q2, s2 + t]) \
            + f3 * X[q3, s3 + t]


@numba.njit(cache=True, inline="always")
def _predictor(u, v, a, i, dt, beta, gamma):
    """Newmark's predictor of DOF i, the HHT-α scheme's (Hilber, Hughes & Taylor, *Earthq.
    Eng. Struct. Dyn.* 5, 1977, 283–292): (ũ, ṽ) = (u + Δt v + Δt² (½ − β) a,
    v + Δt (1 − γ) a). The one statement of it in the kernel (the track's, formed again
    where it is read rather than stored, and the vehicle's); without fast-math, so that it
    gives the same numbers wherever it is formed. Inlined in numba's own representation
    (``inline="always"``): as an ordinary call, returning its pair, it kept the track's
    sweeps from being vectorised (one car's step 13 % slower)."""
    ai = a[i]
    vi = v[i]
    return u[i] + dt * vi + dt * dt * (0.5 - beta) * ai, vi + dt * (1 - gamma) * ai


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
def _run_chunk(n_steps, step0, out_i0, scheme, track, track_state, vehicle, vehicle_state,
               wheels, contact, window, probes, records):
    """Advance the coupled system ``n_steps`` steps from step ``step0``; store every
    ``probes.out_every``-th step in ``records`` from row ``out_i0``; return the next row.

    The arguments are the structures of :mod:`railseat.kernel.structs` (what each field
    is, its type and unit are stated there); the states, ``window.win``, the records and
    ``records.stats`` are written in place."""
    dt, alpha, beta, gamma, newton_max_iter = scheme
    (Kb, Cb, doff, sp_i, sp_j, sp_K, sp_C, cval, cptr, cfirst, rval, rptr, rlast, bP, bD, bQ,
     brow, perm_inv, Xw, Xrow, W, Xpad, rail_x0, L, phi) = track
    u, v, a = track_state
    (Kv, Cv, Sv_inv, gv, wheel_dof, vk_ptr, vk_col, vs_ptr, vs_col, vw_ptr, vw_j,
     moving_loads) = vehicle
    u_v, v_v, a_v = vehicle_state
    x_wheel0, speed, Gc, x0g, dxg, zg, ramp = wheels
    p, p_prev_dofs, p_prev_N = contact
    win, win_period, win_trigger, win_bays, shift_src, shift_dst, x_rear0 = window
    out_every, meas_g, fast_rail, fast_base, fast_k, fast_c = probes
    out_F, out_P, out_wr, out_zv, out_eta, out_first, stats = records
    n = u.size
    nw = x_wheel0.size
    nv = u_v.size
    # S⁻¹ by blocks of 12 (bP, bD, bQ: _block_solve) where the track's bandwidth allows,
    # else (brow empty) by the envelope factor; the block solve's vectors are padded to
    # whole blocks, the padding zero
    n_pad = max(n, 12 * brow.size)
    rhs = np.zeros(n_pad)
    tmp = np.empty(n)
    tmp2 = np.empty(n)
    a0 = np.zeros(n_pad)
    dofs = np.empty((nw, 4), dtype=np.int64)
    rdofs = np.empty((nw, 4), dtype=np.int64)
    dlo = np.empty(nw, dtype=np.int64)  # lowest and highest permuted rail DOF of each wheel
    dhi = np.empty(nw, dtype=np.int64)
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
    band = out_F.shape[1]  # stored fastenings a row (≤ nm)
    k_out = out_i0
    c1 = (1 + alpha) * beta * dt * dt
    for step in range(n_steps):
        # the time of step n is n·dt from the integer count: a run's numbers do not depend
        # on how it is cut into chunks (t0 + (step + 1)·dt would, by its rounding)
        t1 = (step0 + step + 1) * dt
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
        # ---- track predictor ũ, ṽ (_predictor): not stored, formed again where it is read
        # (the same numbers), which saves two arrays' writes and reads a step
        for i in range(n):
            uti, vti = _predictor(u, v, a, i, dt, beta, gamma)
            # −((1 + α) ũ − α u), so that the mat-vec gives −(K x + C y) (a − b = −(b − a)
            # exactly: the same numbers as negating the product)
            xi = alpha * u[i] - (1 + alpha) * uti
            yi = alpha * v[i] - (1 + alpha) * vti
            tmp[i] = xi
            tmp2[i] = yi
            rhs[i] = Kb[0, i] * xi + Cb[0, i] * yi  # the main diagonal's terms
        # −(K x + C y): the other dense diagonals
        _band_matvec2_off(Kb, Cb, doff, tmp, tmp2, rhs)
        _coo_matvec2(sp_i, sp_j, sp_K, sp_C, tmp, tmp2, rhs)  # and the sparse ones
        # −α F_n (previous contact forces on the rail)
        for j in range(nw):
            for q in range(4):
                rhs[p_prev_dofs[j, q]] -= alpha * p[j] * p_prev_N[j, q]
        if brow.size > 0:
            _block_solve(bP, bD, bQ, brow, rhs, a0)
        else:
            _env_solve(cval, cptr, cfirst, rval, rptr, rlast, rhs, a0)
        # ---- contact geometry at n+1
        for j in range(nw):
            xj = x_wheel0[j] + s_travel
            e = _shape(xj - x_win, rail_x0, L, phi, Ns[j])
            for q in range(4):
                dofs[j, q] = perm_inv[2 * e + q]
                rdofs[j, q] = 2 * e + q
            eta[j] = _irr(xj, s_travel, x0g, dxg, zg, ramp)
            dlo[j] = min(dofs[j, 0], dofs[j, 1], dofs[j, 2], dofs[j, 3])
            dhi[j] = max(dofs[j, 0], dofs[j, 1], dofs[j, 2], dofs[j, 3])
        if not moving_loads:
            # vehicle predictor
            for i in range(nv):
                uvt[i], vvt[i] = _predictor(u_v, v_v, a_v, i, dt, beta, gamma)
            for k in range(nv):
                wu[k] = (1 + alpha) * uvt[k] - alpha * u_v[k]
                wv[k] = (1 + alpha) * vvt[k] - alpha * v_v[k]
            for i in range(nv):
                s = gv[i]
                for t in range(vk_ptr[i], vk_ptr[i + 1]):
                    k = vk_col[t]
                    s -= Kv[i, k] * wu[k] + Cv[i, k] * wv[k]
                rv[i] = s
            for j in range(nw):
                rv[wheel_dof[j]] += alpha * p[j]  # −α F_n with F_n = −p on wheels
            for i in range(nv):
                s = 0.0
                for t in range(vs_ptr[i], vs_ptr[i + 1]):
                    k = vs_col[t]
                    s += Sv_inv[i, k] * rv[k]
                av0[i] = s
            # predicted compressions and contact flexibility (bw: the furthest wheel pair
            # off Φ's diagonal that is coupled)
            bw = 0
            for j in range(nw):
                wr = 0.0
                for q in range(4):
                    d = dofs[j, q]
                    utd = _predictor(u, v, a, d, dt, beta, gamma)[0]
                    wr += Ns[j, q] * (utd + beta * dt * dt * a0[d])
                wd = wheel_dof[j]
                zw = uvt[wd] + beta * dt * dt * av0[wd]
                dstar[j] = zw - wr - eta[j]
                for k in range(nw):
                    fr = 0.0
                    # wheels whose rail DOFs are further apart than the window: S⁻¹ between
                    # them is below the window tolerance, the sum below would add nothing
                    if dlo[j] - dhi[k] <= W and dlo[k] - dhi[j] <= W:
                        for q in range(4):
                            for r in range(4):
                                # S⁻¹ between rail DOFs rq and rdofs[k, r] from the
                                # windowed column of rdofs[k, r]
                                off = dofs[j, q] - dofs[k, r] + W
                                if 0 <= off <= 2 * W:
                                    fr += Ns[j, q] * Xw[Xrow[rdofs[k, r]], Xpad + off] \
                                        * Ns[k, r]
                    Phi[j, k] = c1 * (fr + Sv_inv[wd, wheel_dof[k]])
                    if Phi[j, k] != 0.0 and abs(j - k) > bw:
                        bw = abs(j - k)
            # Newton on p − P(δ* − Φp) = 0; Φ (and J) are zero beyond bw of the diagonal
            converged = False
            worst = 0
            for _it in range(newton_max_iter):
                for j in range(nw):
                    k0 = max(0, j - bw)
                    k1 = min(nw, j + bw + 1)
                    for k in range(k0, k1):
                        J[j, k] = 1.0 if j == k else 0.0
                    dj = dstar[j]
                    for k in range(k0, k1):
                        dj -= Phi[j, k] * p[k]
                    if dj > 0:
                        # Hertz: P = (δ/G)^{3/2}, dP/dδ = 1.5 (δ/G)^{1/2} / G, by one square
                        # root instead of two powers (24 wheels × 3 iterations a step)
                        r = dj / Gc[j]
                        sq = np.sqrt(r)
                        Pj = r * sq
                        dP = 1.5 * sq / Gc[j]
                    else:
                        Pj = 0.0
                        dP = 0.0
                    res[j] = p[j] - Pj
                    for k in range(k0, k1):
                        J[j, k] += dP * Phi[j, k]
                _band_lu_solve(J, res, dp, bw)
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
                for t in range(vw_ptr[i], vw_ptr[i + 1]):
                    j = vw_j[t]
                    s -= (1 + alpha) * Sv_inv[i, wheel_dof[j]] * p[j]
                a_v[i] = s
                u_v[i] = uvt[i] + beta * dt * dt * s
                v_v[i] = vvt[i] + gamma * dt * s
        # ---- track update with contact forces: a = a0 + (1+α) S⁻¹ B p, from the windowed
        # influence columns of the rail DOFs (exact to the window tolerance): a wheel's four
        # columns in one sweep over the rows their windows cover
        for j in range(nw):
            lo = max(0, dlo[j] - W)
            hi = min(n, dhi[j] + W + 1)
            _add_columns(a0, lo, hi, Xw, W + Xpad,
                         Xrow[rdofs[j, 0]], Xrow[rdofs[j, 1]], Xrow[rdofs[j, 2]],
                         Xrow[rdofs[j, 3]], dofs[j, 0], dofs[j, 1], dofs[j, 2], dofs[j, 3],
                         (1 + alpha) * p[j] * Ns[j, 0], (1 + alpha) * p[j] * Ns[j, 1],
                         (1 + alpha) * p[j] * Ns[j, 2], (1 + alpha) * p[j] * Ns[j, 3])
        for i in range(n):
            ai = a0[i]
            uti, vti = _predictor(u, v, a, i, dt, beta, gamma)
            a[i] = ai
            u[i] = uti + beta * dt * dt * ai
            v[i] = vti + gamma * dt * ai
        for j in range(nw):
            for q in range(4):
                p_prev_dofs[j, q] = dofs[j, q]
                p_prev_N[j, q] = Ns[j, q]
        # ---- output
        if (step + 1) % out_every == 0:
            # the band of stored fastenings written: from the first the model holds now
            # (meas_g ascending), as many as the records are wide, within the stored ones
            lo0 = min(np.searchsorted(meas_g, f_shift), nm - band)
            out_first[k_out] = lo0
            for jb in range(band):
                m = lo0 + jb
                fl = meas_g[m] - f_shift  # the fastening in the model (outside: at rest)
                if fl < 0 or fl >= nf:
                    out_F[k_out, jb] = 0.0
                    out_wr[k_out, jb] = 0.0
                    continue
                rel = u[fast_rail[fl]]
                relv = v[fast_rail[fl]]
                if fast_base[fl] >= 0:
                    rel -= u[fast_base[fl]]
                    relv -= v[fast_base[fl]]
                # the fastening's own element: its stiffness and damping as assembled
                out_F[k_out, jb] = fast_k[fl] * rel + fast_c[fl] * relv
                out_wr[k_out, jb] = u[fast_rail[fl]]
            for j in range(nw):
                out_P[k_out, j] = p[j]
                out_eta[k_out, j] = eta[j]
            for i in range(nv):
                out_zv[k_out, i] = u_v[i]
            k_out += 1
    return k_out



@numba.njit(cache=True)
def _fill_windows(cval, cptr, cfirst, rval, rptr, rlast, bP, bD, bQ, brow, rail_perm, W,
                  Xw):
    """Xw[c, k] = S⁻¹[rail_perm[c] − W + k, rail_perm[c]]; returns the largest dropped
    entry relative to its column maximum. The columns by the block solve where brow has blocks
    (as the time steps), else by the envelope factor."""
    n = cptr.size - 1
    e = np.zeros(max(n, 12 * brow.size))
    x = np.zeros(e.size)
    worst = 0.0
    for c in range(rail_perm.size):
        r = rail_perm[c]
        e[r] = 1.0
        if brow.size > 0:
            _block_solve(bP, bD, bQ, brow, e, x)
        else:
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


@numba.njit(cache=True)
def _block_factor(A, B, P, D, Q):
    """Block LDLᵀ factor of a block-tridiagonal S for :func:`_block_solve` (see
    :func:`railseat.solver.block_tridiagonal_factor`): A and B hold S's diagonal and
    sub-diagonal blocks row by row (row 12 k + r: row r of A_k, of B_k = S[block k,
    block k − 1]); P, D, Q receive P_k = B_k D_{k−1}⁻¹, D_k⁻¹ and Q_k = P_{k+1}ᵀ column by
    column (row 12 k + c: column c of the block). D_k = A_k − P_k B_kᵀ is inverted through
    its Cholesky factor. Returns −1, or the first block k whose D_k is not positive
    definite."""
    nb = A.shape[0] // 12
    Dinv = np.zeros((12, 12))  # D_{k−1}⁻¹
    Pk = np.zeros((12, 12))
    Dk = np.empty((12, 12))
    L = np.zeros((12, 12))
    Li = np.zeros((12, 12))
    for k in range(nb):
        o = 12 * k
        for r in range(12):
            for c in range(12):
                s = 0.0
                if k > 0:
                    for m in range(12):
                        s += B[o + r, m] * Dinv[m, c]
                Pk[r, c] = s
        for r in range(12):
            for c in range(r + 1):
                s = 0.5 * (A[o + r, c] + A[o + c, r])
                if k > 0:
                    for m in range(12):
                        s -= 0.5 * (Pk[r, m] * B[o + c, m] + Pk[c, m] * B[o + r, m])
                Dk[r, c] = s
        for j in range(12):  # D_k = L Lᵀ
            s = Dk[j, j]
            for m in range(j):
                s -= L[j, m] * L[j, m]
            if not s > 0.0:
                return k
            L[j, j] = np.sqrt(s)
            for i in range(j + 1, 12):
                s = Dk[i, j]
                for m in range(j):
                    s -= L[i, m] * L[j, m]
                L[i, j] = s / L[j, j]
        for c in range(12):  # Li = L⁻¹ (lower triangular), column by column
            for r in range(12):
                if r < c:
                    Li[r, c] = 0.0
                else:
                    s = 1.0 if r == c else 0.0
                    for m in range(c, r):
                        s -= L[r, m] * Li[m, c]
                    Li[r, c] = s / L[r, r]
        for r in range(12):  # D_k⁻¹ = Liᵀ Li
            for c in range(12):
                s = 0.0
                for m in range(max(r, c), 12):
                    s += Li[m, r] * Li[m, c]
                Dinv[r, c] = s
        for r in range(12):
            for c in range(12):
                P[o + c, r] = Pk[r, c]
                D[o + c, r] = Dinv[r, c]
                if k > 0:
                    Q[o - 12 + c, r] = Pk[c, r]
    return -1


@numba.njit(cache=True)
def _band_cholesky(ab):
    """Cholesky factor U (A = UᵀU) of a symmetric positive definite band matrix, in place.

    ``ab`` is LAPACK's upper band storage (as scipy.linalg.cholesky_banded):
    ab[u + i − j, j] = A[i, j] for max(0, j − u) ≤ i ≤ j, overwritten by U. Returns 0, or
    j + 1 where the leading minor of order j + 1 is not positive definite (LAPACK's info).
    Column by column, the unblocked form of LAPACK's dpbtf2 (Golub & Van Loan, Matrix
    Computations, 4th ed., alg. 4.3.5).
    """
    u1, n = ab.shape
    u = u1 - 1
    for j in range(n):
        k0 = max(0, j - u)
        s = ab[u, j]
        for k in range(k0, j):
            s -= ab[u + k - j, j] ** 2
        if not s > 0.0:
            return j + 1
        d = np.sqrt(s)
        ab[u, j] = d
        for i in range(j + 1, min(n, j + u + 1)):
            # U[j, i] = (A[j, i] − Σ_k U[k, j] U[k, i]) / U[j, j], k over both columns' bands
            t = ab[u + j - i, i]
            for k in range(max(0, i - u), j):
                t -= ab[u + k - j, j] * ab[u + k - i, i]
            ab[u + j - i, i] = t / d
    return 0


@numba.njit(cache=True)
def _band_solve(ab, b):
    """Solve UᵀU x = b in place for each row b[c] of b (one right-hand side per row, so
    each sweep reads contiguous memory), U from :func:`_band_cholesky`."""
    u1, n = ab.shape
    u = u1 - 1
    for c in range(b.shape[0]):
        x = b[c]
        for j in range(n):  # Uᵀ y = b
            s = x[j]
            for k in range(max(0, j - u), j):
                s -= ab[u + k - j, j] * x[k]
            x[j] = s / ab[u, j]
        for j in range(n - 1, -1, -1):  # U x = y
            s = x[j]
            for i in range(j + 1, min(n, j + u + 1)):
                s -= ab[u + j - i, i] * x[i]
            x[j] = s / ab[u, j]
