"""Static references: the rail on discrete springs by the flexibility method, layered
supports below it, and a free beam on point springs by the transfer-matrix method.

Nothing here uses :mod:`railseat.track` or :mod:`railseat.lsr.static`: the rail is
represented by the closed-form Green's function of an infinite Euler–Bernoulli beam, the
supports by their flexibility matrices, the slab by an exact transfer (initial-parameter)
integration. Units SI throughout: N, m, N/m, N·m².
"""

from __future__ import annotations

import numpy as np

__all__ = ["ballast_flexibility", "discrete_support_reactions",
           "free_beam_on_springs_flexibility", "layered_support_reactions",
           "segmented_slab_flexibility", "winkler_green"]


def winkler_green(x, bending_stiffness: float, foundation_stiffness: float):
    """Deflection [m/N] of an infinite Euler–Bernoulli beam on a Winkler foundation at
    distance ``x`` [m] from a unit point load.

    G(x) = β/(2k)·e^{−β|x|}(cos β|x| + sin β|x|), β = (k/4EI)^{1/4}: the classical
    solution of the infinite beam on an elastic foundation (Hetényi, *Beams on Elastic
    Foundation*, 1946, infinite beam under a concentrated force; the project's
    tests/REFERENCES.md §2.7). ``bending_stiffness`` EI [N·m²], ``foundation_stiffness``
    k [N/m²].
    """
    k0, EI = float(foundation_stiffness), float(bending_stiffness)
    beta = (k0 / (4 * EI)) ** 0.25
    z = beta * np.abs(x)
    return beta / (2 * k0) * np.exp(-z) * (np.cos(z) + np.sin(z))


def discrete_support_reactions(EI, kf, a, load_positions, loads, n_side=60, k0_rel=1e-7):
    """Support reactions [N] of an infinite Euler–Bernoulli rail on discrete springs, by
    the flexibility method.

    The rail (``EI`` [N·m²]) rests on springs ``kf`` [N/m] at x_i = i·``a`` [m],
    i = −``n_side`` … ``n_side``, loaded by ``loads`` [N] (one value or one per position)
    at ``load_positions`` [m]. With G the Green's function of the rail on a vanishing
    Winkler foundation k₀ = ``k0_rel``·k_f/a (:func:`winkler_green`), the spring
    deflections satisfy w_i = Σ_loads G(x_i − s) P − Σ_j G(x_i − x_j) k_f w_j, a dense
    linear system; as k₀ → 0 the weak foundation carries a vanishing share (≈ k₀·a/k_f of
    the load) and the result is the beam on discrete supports alone (the flexibility, or
    force, method of structural analysis; results in tests/REFERENCES.md §2.11).

    Returns ``(x_i, R_i)``: the support positions [m] and reactions [N].
    """
    k0 = k0_rel * kf / a
    xi = a * np.arange(-n_side, n_side + 1)
    s = np.atleast_1d(np.asarray(load_positions, float))
    P = np.broadcast_to(np.asarray(loads, float), s.shape)
    A = np.eye(xi.size) + kf * winkler_green(xi[:, None] - xi[None, :], EI, k0)
    rhs = winkler_green(xi[:, None] - s[None, :], EI, k0) @ P
    w = np.linalg.solve(A, rhs)
    return xi, kf * w


def layered_support_reactions(EI, kf, a, offsets, support_flexibility, load_positions, loads,
                              k0_rel=1e-7):
    """Rail seat loads [N] of an Euler–Bernoulli rail on fastenings over a *flexible*
    support, by the flexibility method.

    The rail (``EI`` [N·m²]) rests on fastenings ``kf`` [N/m] at ``offsets`` [m] (spacing
    ``a`` [m], used only to size the vanishing foundation k₀ = ``k0_rel``·k_f/a) over a
    support whose flexibility matrix at the fastening points is ``support_flexibility``
    (n×n [m/N]; zero = a rigid base); ``loads`` [N] at ``load_positions`` [m]. Rail
    deflections w at the fastenings satisfy w = G·P − G·R with R = S·w,
    S = (I/k_f + D)⁻¹: each fastening in series with the support below it; G is the
    Green's function of the rail on a vanishing Winkler foundation, as in
    :func:`discrete_support_reactions`.

    Returns the fastening forces R [N], one per offset.
    """
    k0 = k0_rel * kf / a
    xi = np.asarray(offsets, float)
    D = np.asarray(support_flexibility, float)
    S = np.linalg.inv(np.eye(xi.size) / kf + D)
    s = np.atleast_1d(np.asarray(load_positions, float))
    P = np.broadcast_to(np.asarray(loads, float), s.shape)
    A = np.eye(xi.size) + winkler_green(xi[:, None] - xi[None, :], EI, k0) @ S
    w = np.linalg.solve(A, winkler_green(xi[:, None] - s[None, :], EI, k0) @ P)
    return S @ w


def free_beam_on_springs_flexibility(EI, length, spring_x, spring_k, points):
    """Flexibility matrix [m/N] at ``points`` [m] of a free–free Euler–Bernoulli beam
    (``EI`` [N·m²], ``length`` [m]) on point springs ``spring_k`` [N/m] at ``spring_x``
    [m] (all measured from its left end), by the transfer (initial-parameter) method.

    The state [w, w′, w″, w‴] is propagated exactly along the beam (EI w⁗ = q: the field
    matrix of a bay of length L is that of the cubic polynomial), each point force F making
    EI·w‴ jump by F (a spring: F = −k w); the two unknown end values w(0), w′(0) follow
    from w″ = w‴ = 0 at the right end (the transfer-matrix method of Pestel & Leckie,
    *Matrix Methods in Elastomechanics*, 1963).
    """
    points = np.asarray(points, float)
    events = sorted([(float(x), "k", float(k)) for x, k in zip(spring_x, spring_k, strict=True)]
                    + [(float(x), "p", j) for j, x in enumerate(points)])

    def field(L):
        return np.array([[1, L, L * L / 2, L**3 / 6], [0, 1, L, L * L / 2], [0, 0, 1, L],
                         [0, 0, 0, 1]], float)

    out = np.zeros((points.size, points.size))
    for j_load in range(points.size):
        # three runs: w(0)=1; w'(0)=1; the load alone — the response is linear in them
        states = []
        for y0, load in (([1, 0, 0, 0], 0.0), ([0, 1, 0, 0], 0.0), ([0, 0, 0, 0], 1.0)):
            y, x_prev, w_at = np.asarray(y0, float), 0.0, np.zeros(points.size)
            for x, kind, val in events:
                y = field(x - x_prev) @ y
                x_prev = x
                if kind == "k":
                    y[3] += -val * y[0] / EI
                else:
                    w_at[val] = y[0]
                    if val == j_load:
                        y[3] += load / EI
            y = field(length - x_prev) @ y
            states.append((y, w_at))
        A = np.array([[states[0][0][2], states[1][0][2]], [states[0][0][3], states[1][0][3]]])
        c = np.linalg.solve(A, -np.array([states[2][0][2], states[2][0][3]]))
        out[:, j_load] = c[0] * states[0][1] + c[1] * states[1][1] + states[2][1]
    return out


def _spring(A, i, j, value):
    """A spring (or dashpot) of ``value`` between DOFs i and j (None: the ground) into A."""
    A[i, i] += value
    if j is not None:
        A[j, j] += value
        A[i, j] -= value
        A[j, i] -= value


def ballast_flexibility(n, ballast_stiffness, shear_stiffness, subgrade_stiffness):
    """Flexibility matrix [m/N] at the sleepers of ``n`` sleepers on ballast blocks with
    shear coupling between neighbouring blocks, on the subgrade (static: masses play no
    part).

    Zhai's five-parameter ballast model (Zhai, Wang & Lin, "Modelling and experiment of
    railway ballast vibrations", *J. Sound Vib.* 270, 2004, 673–683): each sleeper on
    its block through ``ballast_stiffness`` [N/m], each block on the ground through
    ``subgrade_stiffness`` [N/m], neighbouring blocks coupled by ``shear_stiffness``
    [N/m]; the 2n×2n stiffness matrix is written here and inverted.
    """
    K = np.zeros((2 * n, 2 * n))
    sl, bl = np.arange(n), n + np.arange(n)
    for i in range(n):
        _spring(K, sl[i], bl[i], ballast_stiffness)
        _spring(K, bl[i], None, subgrade_stiffness)
        if i + 1 < n:
            _spring(K, bl[i], bl[i + 1], shear_stiffness)
    return np.linalg.inv(K)[:n, :n]


def segmented_slab_flexibility(fastening_numbers, fastening_spacing, segment_length,
                               slab_bending_stiffness, isolator_spacing, isolator_stiffness):
    """Block-diagonal flexibility matrix [m/N] at fastenings of free slab segments on point
    isolators (transfer-matrix method per segment, :func:`free_beam_on_springs_flexibility`).

    ``fastening_numbers``: integer numbers of the fastenings, counted along the track from
    the first fastening of a segment; a segment holds n = ``segment_length`` /
    ``fastening_spacing`` fastenings, the k-th segment fastenings k·n … k·n + n − 1, its
    joints at x = (k·n − ½)·a from fastening 0 (the end fastenings of a segment half a
    spacing from its ends). Each segment, of bending stiffness
    ``slab_bending_stiffness`` [N·m²], rests on isolators of ``isolator_stiffness`` [N/m]
    at ``isolator_spacing`` [m], the first half a spacing from its left end. Fastenings on
    different segments do not interact (no shear across a joint). Lengths in m.
    """
    a = float(fastening_spacing)
    n_per = round(segment_length / a)
    n_iso = round(segment_length / isolator_spacing)
    idx = np.asarray(fastening_numbers, int)
    D = np.zeros((idx.size, idx.size))
    for seg in np.unique(idx // n_per):
        sel = np.flatnonzero(idx // n_per == seg)
        pts = a * (0.5 + (idx[sel] - seg * n_per))  # from the segment's left end
        sx = isolator_spacing * (0.5 + np.arange(n_iso))
        D[np.ix_(sel, sel)] = free_beam_on_springs_flexibility(
            slab_bending_stiffness, segment_length, sx, np.full(n_iso, isolator_stiffness),
            pts)
    return D
