"""Response surfaces: the full quadratic regression of eq. (6), in coded and actual units.

``fit_response_surface(design, y)`` fits

    ŷ = b_0 + Σ_j b_j z_j + Σ_{j<k} b_jk z_j z_k + Σ_j b_jj z_j²          (eq. 6)

by ordinary least squares (:func:`ordinary_least_squares`) in the coded variables z of
eq. (4), with the *uncentred* quadratic columns — the form in which the paper prints
eq. (7a/7b). In an orthogonal design every coefficient except b_0 is the same as in the
centred form.

``.to_actual_units()`` substitutes z_j = (x_j − x_0j)/Δ_j exactly (eq. 8): the result is
the same polynomial written in the factors' own units, not a refit.
"""

from __future__ import annotations

import warnings
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from railseat.study.design import Factor, OrthogonalDesign

__all__ = [
    "ActualPolynomial", "DomainWarning", "ResponseSurface",
    "factor_value", "fit_response_surface", "gather_values", "ordinary_least_squares",
    "relative_errors", "warn_outside_domain",
]


class DomainWarning(UserWarning):
    """A prediction point lies outside the range a regression was built on."""


def warn_outside_domain(factors: tuple[Factor, ...], values: dict[str, np.ndarray]) -> None:
    """Warn (:class:`DomainWarning`) for every factor whose values leave its range."""
    for f in factors:
        v = np.asarray(values[f.name], dtype=float)
        tol = 1e-9 * (f.upper - f.lower)
        if np.any(v < f.lower - tol) or np.any(v > f.upper + tol):
            warnings.warn(
                f"{f.name} = {np.min(v):g}…{np.max(v):g} {f.unit} is outside the design "
                f"domain {f.lower:g}…{f.upper:g} {f.unit}: the regression is extrapolated "
                f"(check the unit: {f.name} is in {f.unit})",
                DomainWarning, stacklevel=3,
            )


def gather_values(factors: tuple[Factor, ...], args: tuple, kwargs: dict
                  ) -> dict[str, np.ndarray]:
    """Factor values by name (positional, dict or keywords), each converted to its factor's
    unit by :func:`factor_value` (bare numbers are SI); unknown or missing factors raise
    ``TypeError``."""
    names = [f.name for f in factors]
    if args and kwargs:
        raise TypeError("give factor values either positionally or by name, not both")
    if args:
        if len(args) == 1 and isinstance(args[0], dict):
            kwargs = dict(args[0])
        elif len(args) != len(names):
            raise TypeError(f"expected {len(names)} values ({', '.join(names)}), got {len(args)}")
        else:
            kwargs = dict(zip(names, args, strict=True))
    unknown = set(kwargs) - set(names)
    if unknown:
        raise TypeError(f"unknown factor(s) {sorted(unknown)}; this regression has {names}")
    missing = [n for n in names if n not in kwargs]
    if missing:
        raise TypeError(f"missing value for factor(s) {missing}")
    return {f.name: factor_value(f, kwargs[f.name]) for f in factors}


def factor_value(f: Factor, value) -> np.ndarray:
    """``value`` of factor ``f`` in the factor's unit, from a bare SI number (or array) or
    a ``"number unit"`` string (the units rule); a named quantity
    (:data:`railseat.units.QUANTITIES`) is checked for plausibility."""
    from railseat.units import QUANTITIES, UNITS, UnitError, to_si, unit_factor

    known = f.unit in UNITS
    scale = unit_factor(f.unit) if known else 1.0
    dim = UNITS[f.unit][1] if known else None
    plaus = QUANTITIES.get(f.name)
    if plaus is not None and dim is not None and plaus.dimension != dim:
        plaus = None
    if isinstance(value, str | bool | int | float | np.floating | np.integer):
        if not known and isinstance(value, str):
            raise UnitError(f"{f.name}: factor unit {f.unit!r} is not one railseat converts; "
                            "give a bare number")
        return np.asarray(to_si(value, dim, name=f.name, plausible=plaus) / scale)
    arr = np.asarray(value)
    if arr.dtype == bool or arr.dtype.kind not in "iuf":
        raise UnitError(f"{f.name}: expected numbers, got an array of {arr.dtype}")
    arr = arr.astype(float)
    if not np.all(np.isfinite(arr)):
        raise UnitError(f"{f.name}: the values must be finite numbers")
    if plaus is not None and arr.size:
        for v in (arr.min(), arr.max()):
            to_si(float(v), dim, name=f.name, plausible=plaus)
    return arr / scale


@dataclass(frozen=True)
class ActualPolynomial:
    """A polynomial in actual factor units (eq. 8): Σ c_e Π x_j^{e_j}.

    ``terms`` maps exponent tuples to coefficients, e.g. ``(1, 1): -0.076`` is the
    coefficient of x_1·x_2. Values are in the units of ``factors``.
    """

    factors: tuple[Factor, ...]
    terms: dict[tuple[int, ...], float]
    response: str = "y"

    def __call__(self, *args, **kwargs) -> np.ndarray:
        return self.predict(*args, **kwargs)

    def predict(self, *args, check_domain: bool = True, **kwargs) -> np.ndarray:
        """Evaluate at actual factor values (keywords by factor name; bare numbers SI,
        strings with units)."""
        vals = gather_values(self.factors, args, kwargs)
        if check_domain:
            warn_outside_domain(self.factors, vals)
        xs = [vals[f.name] for f in self.factors]
        out = 0.0
        for exps, c in self.terms.items():
            t = c
            for x, e in zip(xs, exps, strict=True):
                if e:
                    t = t * x**e
            out = out + t
        return np.asarray(out, dtype=float)

    def coefficient(self, *exponents: int) -> float:
        """Coefficient of the term with these exponents (factor units)."""
        return float(self.terms.get(tuple(exponents), 0.0))

    def equation(self, digits: int = 4) -> str:
        """Human-readable equation, e.g. ``A = 2.185 + 0.04091·k_f + …``."""
        parts = []
        order = sorted(self.terms, key=lambda e: (sum(e), [-v for v in e]))
        for exps in order:
            c = self.terms[exps]
            mono = "·".join(
                f.symbol if e == 1 else f"{f.symbol}^{e}"
                for f, e in zip(self.factors, exps, strict=True) if e
            )
            num = f"{abs(c):.{digits}g}"
            sign = "−" if c < 0 else "+"
            parts.append((sign, num + (f"·{mono}" if mono else "")))
        first_sign, first = parts[0]
        s = ("−" if first_sign == "−" else "") + first
        for sign, p in parts[1:]:
            s += f" {sign} {p}"
        units = ", ".join(f"{f.symbol} in {f.unit}" for f in self.factors)
        return f"{self.response} = {s}   ({units})"


@dataclass(frozen=True)
class ResponseSurface:
    """Full quadratic regression of eq. (6) in coded variables (OLS).

    Attributes
    ----------
    design : OrthogonalDesign
    response : str
        Name of the response (``"A"``, ``"B"`` …).
    y : numpy.ndarray
        Observed responses, one per run.
    coefficients : pandas.DataFrame
        Index = term (``1``, ``z1``, ``z1*z2``, ``z1^2`` …); columns ``coef``, ``se``,
        ``t``, ``p`` (two-sided t-test of coef = 0).
    r_squared, adj_r_squared : float
    lack_of_fit : dict | None
        F-test of lack of fit against pure error from replicated runs
        (``ss_lof``, ``df_lof``, ``ss_pe``, ``df_pe``, ``F``, ``p``), or None when no run is
        replicated or the model saturates the distinct points.
    """

    design: OrthogonalDesign
    response: str
    y: np.ndarray
    coefficients: pd.DataFrame
    r_squared: float
    adj_r_squared: float
    residual_std: float
    lack_of_fit: dict | None = field(default=None)

    @property
    def factors(self) -> tuple[Factor, ...]:
        """The design's factors."""
        return self.design.factors

    def coef(self, term: str) -> float:
        """Fitted coefficients by term name."""
        return float(self.coefficients.loc[term, "coef"])

    def predict_coded(self, z: np.ndarray) -> np.ndarray:
        """ŷ at coded levels z, shape (…, m)."""
        z = np.asarray(z, dtype=float)
        flat = z.reshape(-1, self.design.m)
        X = self.design.model_matrix(flat)
        return (X @ self.coefficients["coef"].to_numpy()).reshape(z.shape[:-1])

    def predict(self, *args, check_domain: bool = True, **kwargs) -> np.ndarray:
        """ŷ at actual factor values, by name and in each factor's unit.

        A value outside a factor's design range gives a :class:`DomainWarning` naming
        the factor, its range and its unit. Strings with units (``"40 MN/m"``) are
        converted to the factor's unit.
        """
        vals = gather_values(self.factors, args, kwargs)
        if check_domain:
            warn_outside_domain(self.factors, vals)
        arrays = np.broadcast_arrays(*(vals[f.name] for f in self.factors))
        z = self.design.encode(np.stack(arrays, axis=-1))
        return self.predict_coded(z)

    @property
    def fitted(self) -> np.ndarray:
        """Fitted values at the design points."""
        return self.predict_coded(self.design.coded)

    def to_actual_units(self) -> ActualPolynomial:
        """The same polynomial in actual units (eq. 8), by exact substitution of eq. (4)."""
        m = self.design.m
        x0, d = self.design.x0, self.design.delta
        terms: dict[tuple[int, ...], float] = defaultdict(float)

        def linear(j: int) -> dict[tuple[int, ...], float]:
            # z_j = x_j/Δ_j − x_0j/Δ_j
            e = [0] * m
            e[j] = 1
            return {tuple(e): 1.0 / d[j], (0,) * m: -x0[j] / d[j]}

        def mul(p, q):
            out: dict[tuple[int, ...], float] = defaultdict(float)
            for ea, ca in p.items():
                for eb, cb in q.items():
                    out[tuple(a + b for a, b in zip(ea, eb, strict=True))] += ca * cb
            return out

        for name, c in self.coefficients["coef"].items():
            if name == "1":
                poly = {(0,) * m: 1.0}
            elif "*" in name:
                j, k = (int(s[1:]) - 1 for s in name.split("*"))
                poly = mul(linear(j), linear(k))
            elif name.endswith("^2"):
                j = int(name[1:-2]) - 1
                poly = mul(linear(j), linear(j))
            else:
                poly = linear(int(name[1:]) - 1)
            for e, v in poly.items():
                terms[e] += c * v
        return ActualPolynomial(self.factors, dict(terms), self.response)

    def equation(self, digits: int = 3) -> str:
        """Coded equation as printed in the paper's eq. (7)."""
        s = f"{self.response}^ = {self.coef('1'):.{digits}f}"
        for term, c in self.coefficients["coef"].items():
            if term == "1":
                continue
            s += f" {'−' if c < 0 else '+'} {abs(c):.{digits}f}·{term}"
        return s + f",  R² = {self.r_squared:.3f}"

    def summary(self) -> dict:
        """Coefficients, significance, R² and lack of fit as a dict."""
        return {
            "response": self.response,
            "coefficients": {
                t: {k: float(v) for k, v in row.items()} for t, row in self.coefficients.iterrows()
            },
            "r_squared": self.r_squared,
            "adj_r_squared": self.adj_r_squared,
            "residual_std": self.residual_std,
            "lack_of_fit": self.lack_of_fit,
            "equation_coded": self.equation(),
            "equation_actual": self.to_actual_units().equation(),
        }


def fit_response_surface(design: OrthogonalDesign, y, response: str = "y") -> ResponseSurface:
    """Fit the full quadratic model (eq. 6) to responses ``y`` of the design's runs.

    Parameters
    ----------
    design : OrthogonalDesign
        From :func:`~railseat.study.design.orthogonal_design`.
    y : array_like
        One response per run, in run order.
    response : str
        Name of the response, used in equations and reports.
    """
    y = np.asarray(y, dtype=float).ravel()
    if y.size != design.n_runs:
        raise ValueError(
            f"fit_response_surface: {y.size} responses for a design of {design.n_runs} runs"
        )
    if not np.all(np.isfinite(y)):
        raise ValueError("fit_response_surface: responses contain NaN or inf")
    X = design.model_matrix()
    names = design.term_names()
    p = X.shape[1]
    if y.size <= p:
        raise ValueError(
            f"fit_response_surface: {y.size} runs cannot estimate {p} coefficients with "
            "residual degrees of freedom; add centre runs"
        )
    res = ordinary_least_squares(y, X)
    table = pd.DataFrame(
        {"coef": res["coef"], "se": res["se"], "t": res["t"], "p": res["p"]}, index=names
    )
    table.index.name = "term"

    lof = None
    # pure error from groups of identical coded points
    keys = [tuple(np.round(r, 12)) for r in design.coded]
    groups: dict[tuple, list[int]] = defaultdict(list)
    for i, k in enumerate(keys):
        groups[k].append(i)
    ss_pe = sum(float(((y[g] - y[g].mean()) ** 2).sum()) for g in groups.values())
    df_pe = sum(len(g) - 1 for g in groups.values())
    df_lof = len(groups) - p
    if df_pe > 0 and df_lof > 0:
        ss_lof = res["ssr"] - ss_pe
        if ss_pe > 0:
            F = (ss_lof / df_lof) / (ss_pe / df_pe)
            from scipy.special import fdtrc  # F distribution's survival function

            pval = float(fdtrc(df_lof, df_pe, F))
        else:
            F, pval = float("inf"), 0.0
        lof = {"ss_lof": ss_lof, "df_lof": df_lof, "ss_pe": ss_pe, "df_pe": df_pe,
               "F": float(F), "p": pval}
    return ResponseSurface(
        design=design, response=response, y=y, coefficients=table,
        r_squared=res["r_squared"], adj_r_squared=res["adj_r_squared"],
        residual_std=float(np.sqrt(res["scale"])), lack_of_fit=lof,
    )


def ordinary_least_squares(y, X) -> dict:
    """Ordinary least squares of ``y`` on the columns of ``X`` (the first a constant).

    The textbook formulas (e.g. Montgomery, *Design and Analysis of Experiments*, §10.2;
    Draper & Smith, *Applied Regression Analysis*, ch. 5): b = X⁺y,
    residual sum of squares SSR = |y − Xb|², σ̂² = SSR/(n − p), standard errors
    √diag(σ̂² (XᵀX)⁻¹), t = b/se with two-sided p-values from Student's t on n − p degrees
    of freedom (``scipy.special.stdtr``), R² = 1 − SSR/Σ(y − ȳ)² and
    adjusted R² = 1 − (1 − R²)(n − 1)/(n − p).

    Written out rather than taken from statsmodels because importing statsmodels costs
    about 1.2 s on top of numpy, scipy and pandas — more than the whole regression of a
    study — for a handful of numbers. The pseudo-inverse is formed as statsmodels'
    ``OLS(y, X).fit()`` forms it (V Σ⁻¹ Uᵀ from the SVD), so the coefficients are
    statsmodels' to the last bit on the paper's Table 5 (tested, with every other number to
    1e-10; the tests keep statsmodels as the reference). A rank-deficient model matrix (a
    singular value below 1e-15 of the largest, where statsmodels warns and drops it) is
    refused: a design's coefficients must be determined.

    Returns a dict: ``coef``, ``se``, ``t``, ``p`` (arrays, one per column), ``ssr``,
    ``scale`` (σ̂²), ``df_resid``, ``r_squared``, ``adj_r_squared`` (floats).
    """
    from scipy.special import stdtr

    y = np.asarray(y, dtype=float)
    X = np.asarray(X, dtype=float)
    n, p = X.shape
    u, sv, vt = np.linalg.svd(X, full_matrices=False)
    keep = sv > 1e-15 * sv.max()
    if not keep.all():
        raise ValueError(f"the regression's model matrix ({n} runs × {p} terms) is rank "
                         "deficient: its coefficients are not determined by the design")
    pinv = np.dot(vt.T, (1.0 / sv)[:, None] * u.T)  # X⁺ = V Σ⁻¹ Uᵀ
    coef = np.dot(pinv, y)
    resid = y - X @ coef
    ssr = float(np.sum(resid**2))
    df_resid = n - p
    scale = ssr / df_resid
    se = np.sqrt(scale * np.diag(pinv @ pinv.T))  # (XᵀX)⁻¹ = X⁺ X⁺ᵀ
    with np.errstate(divide="ignore", invalid="ignore"):
        t = coef / se
    pval = 2.0 * stdtr(df_resid, -np.abs(t))
    tss = float(((y - y.mean()) ** 2).sum())
    r2 = 1.0 - ssr / tss
    return {"coef": coef, "se": se, "t": t, "p": pval, "ssr": ssr, "scale": scale,
            "df_resid": df_resid, "r_squared": r2,
            "adj_r_squared": 1.0 - (1.0 - r2) * (n - 1) / df_resid}


def relative_errors(surface: ResponseSurface) -> pd.DataFrame:
    """Relative error of the regression at every design point (§4.3, Fig. 11a).

    δ_i = (ŷ_i − y_i)/y_i, as a fraction; columns ``observed``, ``predicted``,
    ``relative_error``, indexed by run number (1-based).
    """
    yhat = surface.fitted
    y = surface.y
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = (yhat - y) / y
    return pd.DataFrame(
        {"observed": y, "predicted": yhat, "relative_error": rel},
        index=pd.Index(np.arange(1, y.size + 1), name="run"),
    )

