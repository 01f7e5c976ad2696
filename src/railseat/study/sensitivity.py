"""One-at-a-time parameter sensitivity of the LSR (Liu et al. 2021, §3.2, eqs. 2–3).

eq. (2), per load position i and parameter j:

    S_ij^γ = (Δγ_i / γ_i^0) / (Δx_j / x_j^0)

eq. (3), of the coefficients of the fitted LSR function:

    S_j^A = (ΔA_j / A_0) / (Δx_j / x_j^0),   S_j^B = (ΔB_j / B_0) / (Δx_j / x_j^0)

The paper perturbs every parameter by +10 % (Table 3) and ranks them by |S^A| and |S^B|.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

__all__ = [
    "CoefficientSensitivity", "coefficient_sensitivity", "lsr_sensitivity", "one_at_a_time",
]


def _relative_change(x0: float, x1: float, name: str) -> float:
    if not np.isfinite(x0) or x0 == 0:
        raise ValueError(
            f"sensitivity: base value of {name!r} must be finite and non-zero, got {x0}"
        )
    rel = (x1 - x0) / x0
    if rel == 0:
        raise ValueError(f"sensitivity: parameter {name!r} is not perturbed ({x0} → {x1})")
    return rel


def one_at_a_time(base: Mapping[str, float], change: float = 0.10,
                  parameters: list[str] | None = None) -> list[dict[str, float]]:
    """Conditions of a one-at-a-time study: the base, then each parameter × (1 + change).

    Returns a list of dicts: condition 1 is ``base``; condition j + 1 changes parameter j
    only (the layout of the paper's Table 3).
    """
    if not -1 < change != 0:
        raise ValueError(f"one_at_a_time: change must be a non-zero fraction > -1, got {change}")
    names = list(base) if parameters is None else list(parameters)
    missing = [n for n in names if n not in base]
    if missing:
        raise ValueError(f"one_at_a_time: parameters {missing} are not in the base condition")
    out = [dict(base)]
    for n in names:
        cond = dict(base)
        cond[n] = base[n] * (1.0 + change)
        out.append(cond)
    return out


def lsr_sensitivity(gamma0: ArrayLike, gamma1: ArrayLike, x0: float, x1: float,
                    name: str = "parameter") -> np.ndarray:
    """Sensitivity of the LSR at each load position, eq. (2).

    Parameters
    ----------
    gamma0, gamma1 : array_like
        LSR at the same positions for the base and the perturbed parameter value [-].
    x0, x1 : float
        Base and perturbed value of the parameter (any unit, same for both).

    Returns
    -------
    numpy.ndarray
        S_i^γ at each position [-]; NaN where γ_i^0 = 0.
    """
    g0 = np.asarray(gamma0, dtype=float)
    g1 = np.asarray(gamma1, dtype=float)
    if g0.shape != g1.shape:
        raise ValueError(
            f"lsr_sensitivity: gamma0 {g0.shape} and gamma1 {g1.shape} differ in shape"
        )
    rel = _relative_change(float(x0), float(x1), name)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = ((g1 - g0) / g0) / rel
    return np.where(g0 != 0, s, np.nan)


@dataclass(frozen=True)
class CoefficientSensitivity:
    """Sensitivities S^A and S^B of eq. (3) with a ranking.

    ``table`` columns: ``relative_change``, ``A``, ``B``, ``S_A``, ``S_B``,
    ``importance`` = max(|S_A|, |S_B|), ``rank`` (1 = most influential).
    """

    A0: float
    B0: float
    table: pd.DataFrame

    def ranking(self) -> list[str]:
        """Parameter names from the most to the least influential."""
        return list(self.table.sort_values("rank").index)

    def main_parameters(self, threshold: float = 0.1) -> list[str]:
        """Parameters whose |S_A| or |S_B| exceeds ``threshold``, most influential first."""
        t = self.table.sort_values("rank")
        return list(t.index[t["importance"] > threshold])

    def plot(self, ax=None, labels: Mapping[str, str] | None = None):
        """Bar chart of S^A and S^B per parameter, like Fig. 10(b) of the paper."""
        from railseat.plots import sensitivity_bars

        return sensitivity_bars(self, ax=ax, labels=labels)


def coefficient_sensitivity(
    base: tuple[float, float],
    perturbed: Mapping[str, tuple[float, float]],
    base_values: Mapping[str, float],
    perturbed_values: Mapping[str, float],
) -> CoefficientSensitivity:
    """Sensitivity of the fitted coefficients A and B to each parameter, eq. (3).

    Parameters
    ----------
    base : (A0, B0)
        Coefficients of the base condition.
    perturbed : mapping name -> (A, B)
        Coefficients of the condition where only parameter ``name`` changed.
    base_values, perturbed_values : mapping name -> value
        Value of each parameter in the base and in its perturbed condition.
    """
    A0, B0 = (float(v) for v in base)
    if A0 == 0 or B0 == 0:
        raise ValueError(f"coefficient_sensitivity: A0 and B0 must be non-zero, got {A0}, {B0}")
    rows = {}
    for name, (A, B) in perturbed.items():
        if name not in base_values or name not in perturbed_values:
            raise ValueError(f"coefficient_sensitivity: no base/perturbed value for {name!r}")
        rel = _relative_change(float(base_values[name]), float(perturbed_values[name]), name)
        sa = ((A - A0) / A0) / rel
        sb = ((B - B0) / B0) / rel
        rows[name] = {"relative_change": rel, "A": A, "B": B, "S_A": sa, "S_B": sb,
                      "importance": max(abs(sa), abs(sb))}
    table = pd.DataFrame.from_dict(rows, orient="index")
    table.index.name = "parameter"
    table["rank"] = table["importance"].rank(ascending=False, method="min").astype(int)
    return CoefficientSensitivity(A0=A0, B0=B0, table=table)
