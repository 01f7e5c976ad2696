"""Hertz wheel–rail normal contact (vertical).

P = (δ/G)^{3/2} for compression δ > 0 and P = 0 on loss of contact, with the contact
constant G [m/N^{2/3}]

- conical tread: G = 4.57·R^{−0.149}·10⁻⁸
- worn (LM) tread: G = 3.86·R^{−0.115}·10⁻⁸

R = wheel radius [m]. δ = Z_w − Z_r(x_w) − η(x_w) (wheel and rail displacements downward
positive, η the irregularity: a positive η is a dip of the rail surface).

References
----------
W. Zhai, *Vehicle–Track Coupled Dynamics*, Springer 2020, §2 (Hertz constant G);
Zhai, Wang & Cai, Vehicle System Dynamics 47(11), 2009.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["hertz_constant", "hertz_force", "hertz_compression", "hertz_stiffness"]


def hertz_constant(wheel_radius: float, profile: str = "conical") -> float:
    """Hertz contact constant G [m/N^{2/3}] for a wheel radius R [m].

    Parameters
    ----------
    wheel_radius : float
        R [m], 0.1 < R < 1.
    profile : {"conical", "worn"}
    """
    if not 0.1 < wheel_radius < 1.0:
        raise ValueError(f"hertz_constant: wheel_radius must be in (0.1, 1) m, got {wheel_radius}")
    if profile == "conical":
        return 4.57 * wheel_radius**-0.149 * 1e-8
    if profile == "worn":
        return 3.86 * wheel_radius**-0.115 * 1e-8
    raise ValueError(f"hertz_constant: profile must be 'conical' or 'worn', got {profile!r}")


def hertz_force(compression: ArrayLike, G: float) -> np.ndarray:
    """Contact force P = (δ/G)^{3/2} [N] for δ > 0, 0 for δ ≤ 0 (loss of contact)."""
    d = np.asarray(compression, dtype=float)
    return np.where(d > 0, (np.clip(d, 0, None) / G) ** 1.5, 0.0)


def hertz_compression(force: ArrayLike, G: float) -> np.ndarray:
    """Static compression δ = G·P^{2/3} [m] for a force P ≥ 0 [N]."""
    P = np.asarray(force, dtype=float)
    if np.any(P < 0):
        raise ValueError("hertz_compression: contact force must be ≥ 0 N")
    return G * P ** (2.0 / 3.0)


def hertz_stiffness(force: ArrayLike, G: float) -> np.ndarray:
    """Linearised contact stiffness dP/dδ = 1.5·P^{1/3}/G [N/m] at force P."""
    return 1.5 * np.asarray(force, dtype=float) ** (1.0 / 3.0) / G
