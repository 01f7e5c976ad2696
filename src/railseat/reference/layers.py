"""Track layers assembled independently: the ballasted track's stiffness, damping and mass
matrices written out here (dense), and a point receptance from any such matrices.

Nothing here uses :mod:`railseat.track`: the rail is made of Euler–Bernoulli (Hermite)
elements with their consistent mass (Przemieniecki, *Theory of Matrix Structural
Analysis*, 1968), the layers of discrete Kelvin elements and lumped masses
(Zhai's ballasted track: Zhai, Wang & Lin, *J. Sound Vib.* 270, 2004, 673–683). Units SI.
"""

from __future__ import annotations

import numpy as np

from railseat.reference.static import _spring

__all__ = ["ballasted_track_matrices", "point_receptance"]


def ballasted_track_matrices(track, n_bays, elements_per_bay):
    """K [N/m], C [N·s/m], M [kg] (dense) of an Euler–Bernoulli rail on pads, sleepers,
    ballast blocks with shear coupling, and the subgrade, over ``n_bays`` bays of
    ``elements_per_bay`` rail elements each.

    DOFs: rail (w, θ) per node, node 0 over the first sleeper and a sleeper every
    ``elements_per_bay`` nodes; then the n_bays + 1 sleepers; then the blocks. The ends are
    free. Each rail element of length L: k_e = EI/L³·[[12, 6L, −12, 6L], …] and the
    consistent mass m_e = mL/420·[[156, 22L, 54, −13L], …]; each sleeper on the rail by the
    pad (k_f, c_f), on its block by (k_b, c_b); each block on the ground by (k_g, c_g) and
    on its neighbour by (k_w, c_w).

    ``track``: any object with the attributes (SI) ``rail.bending_stiffness`` [N·m²],
    ``rail.mass_per_length`` [kg/m], ``fastening.stiffness`` [N/m], ``fastening.damping``
    [N·s/m], ``fastening.spacing`` [m], ``sleeper.mass`` [kg], ``ballast.stiffness``,
    ``ballast.damping``, ``ballast.shear_stiffness``, ``ballast.shear_damping``,
    ``ballast.mass`` [kg], ``subsoil.stiffness``, ``subsoil.damping`` (a
    :class:`railseat.params.Track` of base "ballasted" has them).
    """
    r, fa, sl, bl, sg = track.rail, track.fastening, track.sleeper, track.ballast, track.subsoil
    epb = elements_per_bay
    L = fa.spacing / epb
    n_el = n_bays * epb
    nr = 2 * (n_el + 1)
    n = n_bays + 1
    N = nr + 2 * n
    K, C, M = (np.zeros((N, N)) for _ in range(3))
    EI, m = r.bending_stiffness, r.mass_per_length
    ke = EI / L**3 * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                               [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
    me = m * L / 420 * np.array([[156, 22 * L, 54, -13 * L],
                                 [22 * L, 4 * L * L, 13 * L, -3 * L * L],
                                 [54, 13 * L, 156, -22 * L],
                                 [-13 * L, -3 * L * L, -22 * L, 4 * L * L]])
    for e in range(n_el):
        d = slice(2 * e, 2 * e + 4)
        K[d, d] += ke
        M[d, d] += me

    def kelvin(i, j, k, c):
        _spring(K, i, j, k)
        _spring(C, i, j, c)

    for i in range(n):
        s_dof, b_dof = nr + i, nr + n + i
        kelvin(2 * epb * i, s_dof, fa.stiffness, fa.damping)
        kelvin(s_dof, b_dof, bl.stiffness, bl.damping)
        kelvin(b_dof, None, sg.stiffness, sg.damping)
        if i + 1 < n:
            kelvin(b_dof, b_dof + 1, bl.shear_stiffness, bl.shear_damping)
        M[s_dof, s_dof] += sl.mass
        M[b_dof, b_dof] += bl.mass
    return K, C, M


def point_receptance(K, C, M, dof, freqs):
    """|H(f)| [m/N]: the amplitude of the displacement of ``dof`` under a unit harmonic
    force there, (K − ω²M + iωC) X = F, ω = 2πf, at each of ``freqs`` [Hz]; ``K`` [N/m],
    ``C`` [N·s/m], ``M`` [kg] dense square arrays."""
    out = []
    for fr in freqs:
        w = 2 * np.pi * fr
        F = np.zeros(K.shape[0])
        F[dof] = 1.0
        out.append(np.linalg.solve(K - w * w * M + 1j * w * C, F)[dof])
    return np.abs(np.asarray(out))
