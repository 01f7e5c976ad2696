"""The HHT-α time integrator on a single-DOF oscillator, written from the scheme itself:
its amplification matrix, the free vibration it produces, its principal eigenvalue,
period and algorithmic damping, and the closed-form phase of the α = 0 (trapezoidal) rule.

Nothing here uses :mod:`railseat.solver` or the kernel. Ω = ω·Δt is dimensionless (ω the
oscillator's circular frequency [rad/s], Δt the time step [s]); α ∈ [−1/3, 0].
"""

from __future__ import annotations

import numpy as np

__all__ = ["hht_algorithmic_damping", "hht_amplification", "hht_free_vibration",
           "hht_principal_eigenvalue", "trapezoidal_phase"]


def hht_amplification(omega_dt: float, alpha: float) -> np.ndarray:
    """Amplification matrix A (3×3, dimensionless) of HHT-α for ü + ω²u = 0 on the state
    x = (u, Δt·v, Δt²·a): x₁ = A x₀.

    Written from the scheme of Hilber, Hughes & Taylor, "Improved numerical dissipation for
    time integration algorithms in structural dynamics", *Earthquake Eng. Struct. Dyn.* 5,
    1977, 283–292: a₁ + (1+α)ω²u₁ − αω²u₀ = 0, u₁ = u₀ + Δt v₀ + Δt²((½−β)a₀ + βa₁),
    v₁ = v₀ + Δt((1−γ)a₀ + γa₁), β = (1−α)²/4, γ = ½ − α. ``omega_dt`` Ω = ωΔt.
    """
    beta, gamma = (1 - alpha) ** 2 / 4, 0.5 - alpha
    W = omega_dt**2
    # unknowns x₁ = (u₁, Δt v₁, Δt² a₁): L x₁ = R x₀
    L = np.array([[1.0, 0.0, -beta], [0.0, 1.0, -gamma], [(1 + alpha) * W, 0.0, 1.0]])
    R = np.array([[1.0, 1.0, 0.5 - beta], [0.0, 1.0, 1 - gamma], [alpha * W, 0.0, 0.0]])
    return np.linalg.solve(L, R)


def hht_free_vibration(omega_dt: float, alpha: float, n_steps: int, u0: float = 1.0):
    """Displacements u₁ … u_n [the unit of ``u0``] of HHT-α on ü + ω²u = 0 released from
    u = ``u0`` at rest (v₀ = 0, a₀ = −ω²u₀): n_steps applications of
    :func:`hht_amplification`."""
    A = hht_amplification(omega_dt, alpha)
    x = np.array([1.0, 0.0, -omega_dt**2]) * u0
    out = np.empty(n_steps)
    for i in range(n_steps):
        x = A @ x
        out[i] = x[0]
    return out


def hht_principal_eigenvalue(omega_dt: float, alpha: float) -> complex:
    """The principal (oscillating) eigenvalue λ (dimensionless) of
    :func:`hht_amplification`: the one of largest imaginary part. |λ| is the amplitude
    ratio per step, arg λ the phase per step (the discrete ω̄Δt)."""
    lam = np.linalg.eigvals(hht_amplification(omega_dt, alpha))
    return lam[np.argmax(np.abs(lam.imag))]


def hht_algorithmic_damping(omega_dt: float, alpha: float) -> float:
    """Algorithmic damping ratio ξ̄ = −ln|λ| / arg λ (dimensionless) of HHT-α at Ω, λ the
    principal eigenvalue (Hilber, Hughes & Taylor 1977): zero for α = 0, positive and
    growing as Ω³ for small Ω when α < 0 (the method is second-order accurate)."""
    p = hht_principal_eigenvalue(omega_dt, alpha)
    return -np.log(abs(p)) / abs(np.angle(p))


def trapezoidal_phase(omega_dt: float) -> float:
    """Phase per step [rad] of the trapezoidal rule (HHT-α with α = 0, Newmark β = ¼,
    γ = ½) on ü + ω²u = 0: arg λ = 2·arctan(Ω/2), |λ| = 1 (closed form; the period
    elongation T̄/T = Ω / (2 arctan(Ω/2)), Hughes, *The Finite Element Method*, 1987,
    ch. 9)."""
    return 2 * np.arctan(omega_dt / 2)
