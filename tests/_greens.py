"""Independent reference for tests: Euler–Bernoulli rail on discrete springs by flexibility.

An infinite Euler–Bernoulli beam on a very weak continuous Winkler foundation k0 has the
closed-form Green's function G(x) = β/(2k0)·e^{−β|x|}(cos β|x| + sin β|x|),
β = (k0/4EI)^{1/4}. Adding discrete springs k_f at x_i, the spring deflections satisfy
w_i = Σ_loads G(x_i − s) P − Σ_j G(x_i − x_j) k_f w_j, a dense linear system. As k0 → 0 the
weak foundation carries a vanishing share (≈ k0·a/k_f of the load) and the result is the
beam on discrete supports alone. This shares no code with railseat.track.
"""

import numpy as np


def discrete_support_reactions(EI, kf, a, load_positions, loads, n_side=60, k0_rel=1e-7):
    k0 = k0_rel * kf / a
    beta = (k0 / (4 * EI)) ** 0.25

    def G(x):
        z = beta * np.abs(x)
        return beta / (2 * k0) * np.exp(-z) * (np.cos(z) + np.sin(z))

    xi = a * np.arange(-n_side, n_side + 1)
    s = np.atleast_1d(np.asarray(load_positions, float))
    P = np.broadcast_to(np.asarray(loads, float), s.shape)
    A = np.eye(xi.size) + kf * G(xi[:, None] - xi[None, :])
    rhs = G(xi[:, None] - s[None, :]) @ P
    w = np.linalg.solve(A, rhs)
    return xi, kf * w
