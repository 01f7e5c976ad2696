"""Fit of the LSR function γ(x) = exp(A − B·x²)·1 % (Liu et al. 2021, eq. 1).

Convention used throughout railseat: **an LSR is a fraction** of the load of one wheel
(0.38 means 38 % of the wheel load goes through that rail seat). The paper calls LSR
"RSL / axle load", but its fitted curves sum to about 1 over the fastenings of one rail,
so its numbers are relative to the load of one wheel on one rail; so are ours.
The "·1 %" of eq. 1 means γ = exp(A − Bx²) / 100, so A is the natural logarithm of the
peak LSR expressed in percent (A = 3.6 → peak 36.6 %).

References
----------
Y. Liu, S. Zhang, Y. Jin, Y. Song, "Multi-Factor Modeling Method of the Load Sharing
Ratio under Moving Train Loads", Shock and Vibration 2021, 5530474,
doi:10.1155/2021/5530474, eq. (1), §3.1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import least_squares

from railseat.errors import InputError

__all__ = ["LSRFit", "fit_lsr", "lsr_function", "sharing_count", "PERCENT"]

PERCENT = 0.01
#: An LSR above this is refused as "probably given in percent" (a rail seat that carries
#: more than 1.5 wheel loads is not a physical load sharing).
MAX_FRACTION = 1.5


def lsr_function(x: ArrayLike, A: float, B: float) -> np.ndarray:
    """LSR function of eq. (1): γ(x) = exp(A − B·x²) × 1 %.

    Parameters
    ----------
    x : array_like
        Relative wheel–fastening distance D/a [-].
    A, B : float
        Coefficients [-].

    Returns
    -------
    numpy.ndarray
        LSR as a fraction of the wheel load [-].
    """
    x = np.asarray(x, dtype=float)
    return PERCENT * np.exp(A - B * x * x)


def sharing_count(A: float, B: float, level: float = PERCENT) -> int:
    """Number of fastenings carrying more than ``level`` of a wheel load standing above a
    fastening, from eq. (1): γ(n) > level ⇔ n² < (A − ln(level/1 %))/B, n = 0, ±1, ±2 …

    Counted on the whole curve, not on a window of x (a soft track shares over more
    than ±3 spacings).
    """
    rhs = (A - np.log(level / PERCENT)) / B
    if rhs <= 0:
        return 0
    r = float(np.sqrt(rhs))
    n = int(np.floor(r))
    if n == r:  # exactly at the level is not more than it
        n -= 1
    return 2 * n + 1


@dataclass(frozen=True)
class LSRFit:
    """Result of :func:`fit_lsr`.

    Attributes
    ----------
    A, B : float
        Fitted coefficients of eq. (1) [-].
    A_se, B_se : float
        Standard errors of A and B from the Jacobian at the optimum, s²(JᵀJ)⁻¹ [-].
    cov : numpy.ndarray
        2×2 covariance matrix of (A, B).
    r_squared : float
        Coefficient of determination of the fit in LSR (not log) space [-].
    rmse : float
        Root-mean-square residual [fraction of wheel load].
    n_points : int
        Number of points used.
    """

    A: float
    B: float
    A_se: float
    B_se: float
    cov: np.ndarray
    r_squared: float
    rmse: float
    n_points: int

    def __call__(self, x: ArrayLike) -> np.ndarray:
        """LSR (fraction) at relative distance x = D/a."""
        return lsr_function(x, self.A, self.B)

    @property
    def peak(self) -> float:
        """Peak LSR γ(0) = exp(A)/100 [fraction of wheel load]."""
        return float(PERCENT * np.exp(self.A))

    def half_width(self, level: float = 0.01) -> float:
        """Relative distance |x| beyond which γ < ``level`` (fraction) [-]."""
        arg = (self.A - np.log(level / PERCENT)) / self.B
        return float(np.sqrt(arg)) if arg > 0 else 0.0

    def sharing_fastenings(self, level: float = 0.01) -> int:
        """Number of fastenings with γ > ``level`` when the wheel is over a fastening."""
        xs = np.arange(-20, 21)
        return int(np.count_nonzero(self(xs) > level))

    def as_dict(self) -> dict:
        """A, B, their standard errors, R², RMSE and n as a dict."""
        return {
            "A": self.A, "B": self.B, "A_se": self.A_se, "B_se": self.B_se,
            "r_squared": self.r_squared, "rmse": self.rmse, "n_points": self.n_points,
            "peak_lsr": self.peak,
        }

    def __str__(self) -> str:
        return (
            f"γ(x) = exp(A − B·x²)·1 %  A = {self.A:.4f} ± {self.A_se:.4f}, "
            f"B = {self.B:.4f} ± {self.B_se:.4f}, R² = {self.r_squared:.4f}, "
            f"RMSE = {100 * self.rmse:.3f} % of wheel load, n = {self.n_points}"
        )


def _validate(x: ArrayLike, lsr: ArrayLike, drop_nonpositive: bool) -> tuple[np.ndarray, ...]:
    try:
        x = np.asarray(x, dtype=float).ravel()
        y = np.asarray(lsr, dtype=float).ravel()
    except (TypeError, ValueError) as exc:
        raise ValueError(f"fit_lsr: x and lsr must be numeric arrays ({exc})") from None
    if x.shape != y.shape:
        raise ValueError(f"fit_lsr: x has {x.size} values but lsr has {y.size}; they must match")
    bad = ~np.isfinite(x) | ~np.isfinite(y)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"fit_lsr: {int(bad.sum())} non-finite value(s) (NaN or inf), first at index {i}: "
            f"x={x[i]}, lsr={y[i]}"
        )
    if drop_nonpositive:
        keep = y > 0
        x, y = x[keep], y[keep]
    elif (y < 0).any():
        i = int(np.flatnonzero(y < 0)[0])
        raise ValueError(
            f"fit_lsr: negative LSR {y[i]} at x={x[i]}; eq. (1) is positive everywhere. "
            "Remove the uplifted far-field fastenings or pass drop_nonpositive=True"
        )
    if y.size and y.max() > MAX_FRACTION:
        raise ValueError(
            f"fit_lsr: LSR up to {y.max():g}; railseat LSRs are fractions of the wheel load "
            f"(0.38 = 38 %), and values above {MAX_FRACTION} look like percent (divide by "
            "100) — or come from a run beyond what an LSR describes (a wheel that left the "
            "rail, forces in another unit)"
        )
    if np.count_nonzero(y > 0) < 3:
        raise ValueError(
            f"fit_lsr: need at least 3 points with LSR > 0 to fit A and B, got "
            f"{np.count_nonzero(y > 0)} (of {y.size})"
        )
    ax = np.abs(x[y > 0])
    if ax.max() == ax.min():  # fewer than 2 distinct |x| (no sort: 52 000 points a run)
        raise ValueError("fit_lsr: the positive points must lie at at least 2 distinct |x|")
    return x, y


def _log_linear_start(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least squares of ln(100 γ) = A − B x² over the positive points (eq. 1 linearised)."""
    pos = y > 0
    X = np.column_stack([np.ones(pos.sum()), -x[pos] ** 2])
    (A, B), *_ = np.linalg.lstsq(X, np.log(y[pos] / PERCENT), rcond=None)
    return float(A), float(B)


def fit_lsr(x: ArrayLike, lsr: ArrayLike, *, drop_nonpositive: bool = False) -> LSRFit:
    """Fit γ(x) = exp(A − B·x²)·1 % by Levenberg–Marquardt (Liu et al. 2021, eq. 1).

    The residuals are taken in LSR space (γ_model − γ), as the paper's R² values are.
    The analytic Jacobian is ∂γ/∂A = γ, ∂γ/∂B = −x²γ. The start is the log-linear
    least-squares solution, so the optimum is found in a few iterations.

    Parameters
    ----------
    x : array_like
        Relative wheel–fastening distance D/a [-].
    lsr : array_like
        LSR as a **fraction** of the wheel load [-] (0.38, not 38).
    drop_nonpositive : bool
        Drop points with LSR ≤ 0 (uplift of far fastenings) instead of refusing them.

    Returns
    -------
    LSRFit

    Raises
    ------
    ValueError
        Mismatched lengths, NaN/inf, negative LSR, percent-looking values, fewer than
        three positive points, or points that grow with distance (a fit with B ≤ 0).
    """
    x, y = _validate(x, lsr, drop_nonpositive)
    x2 = x * x
    # MINPACK asks for the Jacobian where it last asked for the residuals: γ is kept from
    # that call (the same values; one exp over the points spared an iteration)
    last: dict = {}

    def model(p: np.ndarray) -> np.ndarray:
        key = p.tobytes()
        if last.get("p") != key:
            last["p"], last["g"] = key, lsr_function(x, p[0], p[1])
        return last["g"]

    def residual(p: np.ndarray) -> np.ndarray:
        return model(p) - y

    def jacobian(p: np.ndarray) -> np.ndarray:
        g = model(p)
        J = np.empty((g.size, 2))
        J[:, 0] = g
        np.multiply(-x2, g, out=J[:, 1])
        return J

    p0 = np.array(_log_linear_start(x, y))
    sol = least_squares(residual, p0, jac=jacobian, method="lm", xtol=1e-15, ftol=1e-15,
                        gtol=1e-15, max_nfev=2000)
    if not sol.success:
        raise RuntimeError(f"fit_lsr: Levenberg–Marquardt did not converge: {sol.message}")
    A, B = (float(v) for v in sol.x)
    if not B > 0:
        raise InputError(f"fit_lsr: the points grow with distance (B = {B:.4g} ≤ 0): not an "
                         "LSR curve, which decays away from its fastening (check x is D/a "
                         "and lsr the share of the fastening at x = 0)")
    r = sol.fun
    n = y.size
    ssr = float(r @ r)
    sst = float(((y - y.mean()) ** 2).sum())
    J = sol.jac
    dof = max(n - 2, 1)
    try:
        cov = np.linalg.inv(J.T @ J) * ssr / dof
    except np.linalg.LinAlgError:
        cov = np.full((2, 2), np.nan)
    return LSRFit(
        A=A, B=B, A_se=float(np.sqrt(cov[0, 0])), B_se=float(np.sqrt(cov[1, 1])), cov=cov,
        r_squared=1.0 - ssr / sst if sst > 0 else float("nan"),
        rmse=float(np.sqrt(ssr / n)), n_points=int(n),
    )
