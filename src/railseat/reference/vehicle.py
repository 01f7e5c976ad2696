"""The car's modes with its wheels held, from the published masses and suspension alone.

The half car (one rail: half the car's masses and inertias, the suspension elements of
one side) with the wheels fixed separates by symmetry into uncoupled systems: bounce
(carbody on both bogies), pitch (carbody pitching on the two bogies bouncing in
antiphase), and each bogie's pitch (the vertical car of Zhai, *Vehicle–Track Coupled
Dynamics: Theory and Applications*, 2020; the project's tests/REFERENCES.md §6.3). Each is assembled
here from the parameters; nothing uses :mod:`railseat.vehicle`.

A ``vehicle`` argument is any object with these attributes, in SI units (a
:class:`railseat.params.Vehicle` has them; ``types.SimpleNamespace`` will do):
``carbody_mass`` [kg], ``carbody_pitch_inertia`` [kg·m²], ``bogie_mass`` [kg] and
``bogie_pitch_inertia`` [kg·m²] (one bogie), ``primary_stiffness`` k₁ [N/m] and
``primary_damping`` c₁ [N·s/m] (per axle box), ``secondary_stiffness`` k₂ [N/m] and
``secondary_damping`` c₂ [N·s/m] (per air spring, one each side of a bogie),
``bogie_centre_distance`` 2l_c [m], ``wheelbase`` 2l_t [m].
"""

from __future__ import annotations

import numpy as np

__all__ = ["damped_eigenvalues", "half_car_damped_eigenvalues",
           "half_car_natural_frequencies"]


def _half_car(v):
    lc, lt = v.bogie_centre_distance / 2, v.wheelbase / 2
    Mc, Jc, Mt, Jt = (v.carbody_mass / 2, v.carbody_pitch_inertia / 2, v.bogie_mass / 2,
                      v.bogie_pitch_inertia / 2)
    return lc, lt, Mc, Jc, Mt, Jt


def _two(m1, m2, a11, a12, a22):
    return np.diag([m1, m2]), np.array([[a11, a12], [a12, a22]])


def half_car_natural_frequencies(vehicle) -> dict[str, np.ndarray]:
    """Undamped natural frequencies [Hz] of the half car with its wheels held.

    With M_c, J_c, M_t, J_t half the carbody's and one bogie's masses and pitch inertias:
    bounce — the 2-DOF system [M_c on 2k₂] + [both bogies, 2M_t, on 2k₂ + 4k₁]; pitch —
    [J_c on 2k₂l_c²] + [the bogies bouncing in antiphase, 2M_t l_c², on 2(k₂ + 2k₁)l_c²];
    bogie pitch — J_t on 2k₁l_t², each bogie. f = √λ/2π, λ the eigenvalues of M⁻¹K.

    Returns ``{"bounce": (carbody, bogies), "pitch": (carbody, bogies),
    "bogie pitch": (front, rear)}``, each an array of two frequencies [Hz], ascending.
    """
    v = vehicle
    k1, k2 = v.primary_stiffness, v.secondary_stiffness
    lc, lt, Mc, Jc, Mt, Jt = _half_car(v)

    def two_dof(m1, m2, k11, k12, k22):
        K = np.array([[k11, k12], [k12, k22]])
        lam = np.linalg.eigvals(np.linalg.solve(np.diag([m1, m2]), K))
        return np.sqrt(np.sort(lam.real)) / (2 * np.pi)

    bounce = two_dof(Mc, 2 * Mt, 2 * k2, -2 * k2, 2 * k2 + 4 * k1)
    pitch = two_dof(Jc, 2 * Mt * lc**2, 2 * k2 * lc**2, -2 * k2 * lc**2,
                    2 * (k2 + 2 * k1) * lc**2)
    bogie_pitch = np.sqrt(2 * k1 * lt**2 / Jt) / (2 * np.pi)
    return {"bounce": bounce, "pitch": pitch,
            "bogie pitch": np.array([bogie_pitch, bogie_pitch])}


def damped_eigenvalues(M, C, K) -> np.ndarray:
    """Eigenvalues λ [1/s] of positive imaginary part of M ẍ + C ẋ + K x = 0, sorted
    (numpy.sort_complex): those of the first-order form [[0, I], [−M⁻¹K, −M⁻¹C]]. For each
    oscillating mode, λ = −ζω ± iω√(1 − ζ²). ``M`` [kg], ``C`` [N·s/m], ``K`` [N/m] (or
    the rotational counterparts), square arrays."""
    from scipy.linalg import eig

    M, C, K = (np.asarray(X, float) for X in (M, C, K))
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam = eig(A, right=False)
    lam = lam[lam.imag > 0]
    return np.sort_complex(lam)


def half_car_damped_eigenvalues(vehicle) -> np.ndarray:
    """Damped eigenvalues [1/s] of the half car with its wheels held (positive imaginary
    part, sorted): the decomposition of :func:`half_car_natural_frequencies` with the
    dashpots c₁ (per axle box) and c₂ (per air spring) in place of the springs, each part
    by :func:`damped_eigenvalues`."""
    v = vehicle
    k1, k2, c1, c2 = (v.primary_stiffness, v.secondary_stiffness, v.primary_damping,
                      v.secondary_damping)
    lc, lt, Mc, Jc, Mt, Jt = _half_car(v)
    parts = []
    Mb, Kb = _two(Mc, 2 * Mt, 2 * k2, -2 * k2, 2 * k2 + 4 * k1)
    _, Cb = _two(Mc, 2 * Mt, 2 * c2, -2 * c2, 2 * c2 + 4 * c1)
    parts.append(damped_eigenvalues(Mb, Cb, Kb))
    Mp, Kp = _two(Jc, 2 * Mt * lc**2, 2 * k2 * lc**2, -2 * k2 * lc**2,
                  2 * (k2 + 2 * k1) * lc**2)
    _, Cp = _two(Jc, 2 * Mt * lc**2, 2 * c2 * lc**2, -2 * c2 * lc**2,
                 2 * (c2 + 2 * c1) * lc**2)
    parts.append(damped_eigenvalues(Mp, Cp, Kp))
    for _ in range(2):  # bogie pitch, each bogie
        parts.append(damped_eigenvalues(np.array([[Jt]]), np.array([[2 * c1 * lt**2]]),
                                        np.array([[2 * k1 * lt**2]])))
    return np.sort_complex(np.concatenate(parts))
