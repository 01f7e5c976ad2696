"""Dynamic beam references: a constant force moving on a damped Euler–Bernoulli beam on a
Winkler foundation (Frýba's steady state), the same on two beams coupled by a visco-elastic
layer (a rail on a floating slab), their critical speeds, and the pinned–pinned frequency
of a rail on discrete supports.

The steady states are evaluated by their Fourier integrals over the wavenumber q with the
trapezoidal rule. Deflection is positive downwards, in the direction of the load; ξ = x − vt
is the distance from the load, positive ahead of it. Units SI: N, m, m/s, kg/m, N·m²,
N/m² (a foundation's stiffness per metre of beam), N·s/m² (its damping per metre).
"""

from __future__ import annotations

import numpy as np

__all__ = ["double_beam_critical_speed", "double_beam_steady_state",
           "moving_load_steady_state", "pinned_pinned_frequency", "winkler_critical_speed"]


def winkler_critical_speed(bending_stiffness, mass_per_length, foundation_stiffness):
    """Critical speed [m/s] of a load moving on an undamped Euler–Bernoulli beam on a
    Winkler foundation: c_cr = (4kEI/m²)^{1/4}, the minimum phase speed of its waves
    (Frýba, *Vibration of Solids and Structures under Moving Loads*, 3rd ed., 1999, ch. 5).

    ``bending_stiffness`` EI [N·m²], ``mass_per_length`` m [kg/m], ``foundation_stiffness``
    k [N/m²].
    """
    return (4 * foundation_stiffness * bending_stiffness / mass_per_length**2) ** 0.25


def moving_load_steady_state(xi, speed, *, bending_stiffness, mass_per_length,
                             foundation_stiffness, foundation_damping, load, q_max=None,
                             n_q=40001):
    """Steady-state deflection [m] of a damped Euler–Bernoulli beam on a Winkler foundation
    under a constant force moving at constant speed.

    EI w'''' + m ẅ + c ẇ + k w = P δ(x − vt); in the moving frame ξ = x − vt,
    w(ξ) = (P/π) ∫₀^∞ Re[e^{iqξ} / (EI q⁴ − m v² q² + k − i c v q)] dq
    (Frýba, *Vibration of Solids and Structures under Moving Loads*, 3rd ed., 1999, ch. 5:
    the Fourier-transform solution of the infinite beam on a viscously damped foundation).

    Parameters
    ----------
    xi : array_like
        ξ = x − vt [m], the distance of the point from the load (positive ahead of it).
    speed : float
        v [m/s], below the critical speed (:func:`winkler_critical_speed`) for damping
        that is light.
    bending_stiffness, mass_per_length : float
        EI [N·m²] and m [kg/m] of the beam.
    foundation_stiffness, foundation_damping : float
        k [N/m²] and c [N·s/m²] of the foundation per metre of beam (a discrete support
        of stiffness k_f [N/m] and damping c_f [N·s/m] at spacing a smears to k_f/a, c_f/a).
    load : float
        P [N], positive downwards.
    q_max, n_q : float, int
        The integral's upper limit [1/m] (default 60·β, β = (k/4EI)^{1/4}, where the
        integrand has decayed as q⁻⁴) and its number of trapezoidal points.

    Returns
    -------
    numpy.ndarray
        w(ξ) [m], positive downwards, one per ``xi``.
    """
    EI, m, k, c = bending_stiffness, mass_per_length, foundation_stiffness, foundation_damping
    beta = (k / (4 * EI)) ** 0.25
    q = np.linspace(0, 60 * beta if q_max is None else q_max, n_q)
    D = EI * q**4 - m * speed**2 * q**2 + k - 1j * c * speed * q
    integrand = np.exp(1j * np.outer(np.atleast_1d(xi), q)) / D
    return load / np.pi * np.trapezoid(integrand.real, q, axis=1)


def double_beam_steady_state(xi, speed, *, rail_bending_stiffness, rail_mass,
                             slab_bending_stiffness, slab_mass, upper_stiffness,
                             upper_damping, lower_stiffness, lower_damping, load,
                             quantity="rail", spacing=None, q_max=30.0, n_q=30001):
    """Steady state of two Euler–Bernoulli beams coupled by a visco-elastic layer, the
    lower one on a visco-elastic foundation, under a constant force moving at constant
    speed on the upper one: a rail on a floating slab, at wavelengths long beside the
    support spacing.

    EI_r w_r'''' + m_r ẅ_r + (k₁ + c₁∂_t)(w_r − w_s) = P δ(x − vt),
    EI_s w_s'''' + m_s ẅ_s + (k₁ + c₁∂_t)(w_s − w_r) + (k₂ + c₂∂_t) w_s = 0.
    With w = ∫ W(q) e^{iqξ} dq, ξ = x − vt (so ∂_t = −ivq), the 2×2 dynamic stiffness
    D(q) is inverted per wavenumber and w_r(ξ) = (P/π) ∫₀^∞ Re[e^{iqξ} (D⁻¹)₁₁] dq, w_s
    with (D⁻¹)₂₁ (Frýba's Fourier-integral method for one beam, 1999, ch. 5, extended here
    to the two coupled beams of a floating-slab model).

    Parameters
    ----------
    xi : array_like
        ξ = x − vt [m], positive ahead of the load.
    speed : float
        v [m/s].
    rail_bending_stiffness, rail_mass : float
        EI_r [N·m²], m_r [kg/m] of the upper beam (the rail).
    slab_bending_stiffness, slab_mass : float
        EI_s [N·m²], m_s [kg/m] of the lower beam (the slab).
    upper_stiffness, upper_damping : float
        k₁ [N/m²], c₁ [N·s/m²] of the layer between the beams, per metre (fastenings k_f,
        c_f at spacing a: k_f/a, c_f/a).
    lower_stiffness, lower_damping : float
        k₂ [N/m²], c₂ [N·s/m²] of the foundation under the lower beam, per metre.
    load : float
        P [N], positive downwards.
    quantity : {"rail", "slab", "layer force"}
        The rail's deflection w_r [m], the slab's w_s [m], or the force the layer carries
        (k₁ + c₁∂_t)(w_r − w_s) [N/m] — times ``spacing`` [m] if that is given: the force of
        one fastening [N].
    q_max, n_q : float, int
        Upper limit [1/m] and number of points of the trapezoidal rule.

    Returns
    -------
    numpy.ndarray
        The quantity at each ``xi``: m, or N/m (N with ``spacing``), positive downwards /
        in compression.
    """
    EIr, mr, EIs, ms = rail_bending_stiffness, rail_mass, slab_bending_stiffness, slab_mass
    k1, c1, k2, c2 = upper_stiffness, upper_damping, lower_stiffness, lower_damping
    q = np.linspace(1e-6, q_max, n_q)
    d_dt = -1j * speed * q  # ∂/∂t of e^{iqξ}
    D11 = EIr * q**4 - mr * speed**2 * q**2 + k1 + c1 * d_dt
    D12 = -(k1 + c1 * d_dt)
    D22 = EIs * q**4 - ms * speed**2 * q**2 + k1 + k2 + (c1 + c2) * d_dt
    det = D11 * D22 - D12**2
    G11, G21 = D22 / det, -D12 / det
    if quantity == "rail":
        H = G11
    elif quantity == "slab":
        H = G21
    elif quantity == "layer force":
        H = (1.0 if spacing is None else spacing) * (k1 + c1 * d_dt) * (G11 - G21)
    else:
        raise ValueError(f"quantity = {quantity!r}: 'rail', 'slab' or 'layer force'")
    xi = np.atleast_1d(np.asarray(xi, float))
    out = np.empty(xi.size)
    for i in range(0, xi.size, 40):  # in chunks: (40, n_q) complex at a time
        e = np.exp(1j * np.outer(xi[i:i + 40], q))
        out[i:i + 40] = load / np.pi * np.trapezoid((e * H).real, q, axis=1)
    return out


def double_beam_critical_speed(*, rail_bending_stiffness, rail_mass, slab_bending_stiffness,
                               slab_mass, upper_stiffness, lower_stiffness,
                               wavenumbers=None):
    """Critical speed [m/s] of the undamped double beam of :func:`double_beam_steady_state`:
    the minimum over the wavenumber q of the phase speed ω₁(q)/q of its lower branch, ω₁²
    the lower eigenvalue of K(q) = [[EI_r q⁴ + k₁, −k₁], [−k₁, EI_s q⁴ + k₁ + k₂]] with
    M = diag(m_r, m_s) (the dispersion relation of the two coupled beams).

    Arguments as :func:`double_beam_steady_state` (N·m², kg/m, N/m²); ``wavenumbers`` [1/m]
    the grid searched (default 2000 points over 0.05–5 1/m).
    """
    from scipy.linalg import eigh

    EIr, mr, EIs, ms = rail_bending_stiffness, rail_mass, slab_bending_stiffness, slab_mass
    k1, k2 = upper_stiffness, lower_stiffness
    qs = np.linspace(0.05, 5, 2000) if wavenumbers is None else np.asarray(wavenumbers, float)
    speeds = []
    for q in qs:
        K = np.array([[EIr * q**4 + k1, -k1], [-k1, EIs * q**4 + k1 + k2]])
        lam = eigh(K, np.diag([mr, ms]), eigvals_only=True)[0]
        speeds.append(np.sqrt(lam) / q)
    return min(speeds)


def pinned_pinned_frequency(span, bending_stiffness, mass_per_length, rotary_inertia=0.0,
                            shear_stiffness=None):
    """Pinned–pinned frequency [Hz] of a rail on discrete supports at spacing ``span`` [m]:
    the mode of wavelength 2a, with its nodes at the supports, which it leaves unstrained —
    the first frequency of a simply supported beam of span a, from the beam theory's
    frequency equation at the wavenumber k = π/a.

    Euler–Bernoulli (``rotary_inertia`` 0) and Rayleigh: ω² = EI k⁴ / (ρA + ρI k²);
    Timoshenko (``shear_stiffness`` κGA given): the lower root of
    (ρI ρA/κGA) ω⁴ − (ρA + ρI k² + EI ρA k²/κGA) ω² + EI k⁴ = 0 (Timoshenko's
    frequency equation of the simply supported beam; Han, Benaroya & Wei, "Dynamics of
    transversely vibrating beams using four engineering theories", *J. Sound Vib.* 225,
    1999, 935–988).

    ``bending_stiffness`` EI [N·m²], ``mass_per_length`` ρA [kg/m], ``rotary_inertia``
    ρI [kg·m], ``shear_stiffness`` κGA [N].
    """
    k = np.pi / span
    EI, rA, rI = bending_stiffness, mass_per_length, rotary_inertia
    if shear_stiffness is not None:
        GA = shear_stiffness
        c4, c2, c0 = rI * rA / GA, -(rA + rI * k**2 + EI * rA * k**2 / GA), EI * k**4
        w2 = (-c2 - np.sqrt(c2**2 - 4 * c4 * c0)) / (2 * c4)
    else:
        w2 = EI * k**4 / (rA + rI * k**2)
    return np.sqrt(w2) / (2 * np.pi)
