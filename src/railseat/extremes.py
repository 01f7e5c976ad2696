"""Extreme-value statistics of peak loads: a characteristic value at a stated probability.

The peak rail seat load of one fastening during one train passage is a random variable
(over the track's random irregularity). Replicate simulations, each on an independent
irregularity sample, give *groups* of such peaks (one group a sample: the peaks of its
measured fastenings). This module turns those groups into a design statement:

- the distribution of the pooled peaks (mean, σ, percentiles);
- the characteristic value x_p — the value a peak stays below with probability p — by
  three estimators: the **Gumbel** and **GEV** distributions fitted by maximum likelihood
  (:mod:`scipy.stats`: ``gumbel_r``, ``genextreme``; the Fisher–Tippett limit laws of a
  maximum), and the **empirical quantile** (Weibull plotting position i/(n + 1), Hyndman &
  Fan 1996 type 6: numpy's ``method="weibull"``);
- the estimator chosen by a stated rule (:data:`CHOICE_RULE`): Gumbel unless the
  likelihood-ratio test of the GEV's shape ξ = 0 rejects it at 5 % (deviance
  D = 2(ℓ_GEV − ℓ_Gumbel) > χ²₁,0.95 = 3.841; Coles, *An Introduction to Statistical
  Modeling of Extreme Values*, 2001, §2.6.6 and §3.3.3);
- confidence intervals by the bootstrap **over samples** (the groups are resampled, not
  the peaks: the peaks of one sample share its irregularity and are not independent),
  percentile intervals from :func:`scipy.stats.bootstrap`; the characteristic value's
  interval bootstraps the whole rule, so that it covers the choice of the estimator;
- a convergence table in the number of samples N.

Note: the peaks within a sample are positively correlated, so the likelihood's own
standard errors and the LR test are optimistic; the bootstrap over samples is not.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from railseat.errors import InputError

__all__ = ["CHOICE_RULE", "Characteristic", "PeakStatistics", "characteristic_value",
           "convergence_table", "peak_statistics", "rule_value"]

#: The rule that chooses the extreme-value estimator.
CHOICE_RULE = ("Gumbel (ξ = 0) unless the likelihood-ratio test of ξ = 0 in the GEV rejects "
               "it at the 5 % level (deviance > 3.841, Coles 2001 §2.6.6), then the GEV")

_ESTIMATORS = ("gumbel", "gev", "empirical")
_CHI2_95 = float(stats.chi2.ppf(0.95, 1))  # 3.841


@dataclass(frozen=True)
class Characteristic:
    """One estimate of the characteristic value x_p.

    Attributes
    ----------
    estimator : {"gumbel", "gev", "empirical"}
    probability : float
        Non-exceedance probability p of one peak [-].
    value : float
        x_p, in the unit of the peaks.
    ci : tuple of float, or None
        Bootstrap confidence interval over samples (None where not computed).
    confidence : float
        Level of ``ci`` [-].
    params : dict
        Fitted parameters (scipy's conventions: ``c`` of genextreme is −ξ).
    note : str
    """

    estimator: str
    probability: float
    value: float
    ci: tuple[float, float] | None
    confidence: float
    params: dict = field(default_factory=dict)
    note: str = ""


@dataclass(frozen=True)
class PeakStatistics:
    """The distribution of pooled peaks and its characteristic value at ``probability``."""

    n_samples: int
    n_peaks: int
    mean: float
    std: float
    percentiles: dict[str, float]
    estimates: dict[str, Characteristic]
    chosen: str
    deviance: float
    rule: str = CHOICE_RULE

    @property
    def characteristic(self) -> Characteristic:
        """The estimate chosen by :data:`CHOICE_RULE`."""
        return self.estimates[self.chosen]


def _check(groups, probability: float) -> list[np.ndarray]:
    if not 0.5 <= probability < 1.0:
        raise InputError(f"probability must be a non-exceedance probability in 0.5…1 "
                         f"(0.997 for Eisenmann's t = 3), got {probability!r}")
    out = [np.asarray(g, dtype=float).ravel() for g in groups]
    if len(out) < 2:
        raise InputError(f"a characteristic value needs at least 2 independent samples "
                         f"(replicates), got {len(out)}")
    if any(g.size == 0 for g in out) or not all(np.all(np.isfinite(g)) for g in out):
        raise InputError("every sample must hold at least one finite peak")
    return out


def _fit_gumbel(x: np.ndarray) -> tuple[float, float]:
    """Gumbel (gumbel_r) by maximum likelihood: the scale σ solves
    g(σ) = σ − x̄ + Σxᵢe^(−xᵢ/σ) / Σe^(−xᵢ/σ) = 0 and the location is
    μ = −σ·log(mean e^(−xᵢ/σ)) (Johnson, Kotz & Balakrishnan, *Continuous Univariate
    Distributions* 2, 1995, §22.7). Solved here by Newton's method on standardised data
    because ``scipy.stats.gumbel_r.fit`` solves the same equation at ≈ 1.7 ms a fit and a
    bootstrap makes thousands (tested equal to it)."""
    m, sd = float(x.mean()), float(x.std())
    if sd == 0:
        return m, 0.0
    z = (x - m) / sd
    sig = np.sqrt(6.0) / np.pi  # the moment estimate of a unit-variance sample
    for _ in range(50):
        w = np.exp(-(z - z.max()) / sig)  # shifted by max(z): no overflow, ratios unchanged
        sw, swz, swz2 = w.sum(), (w * z).sum(), (w * z * z).sum()
        g = sig + swz / sw  # z has mean 0
        dg = 1.0 + (swz2 / sw - (swz / sw) ** 2) / sig**2
        step = g / dg
        sig = max(sig - step, 0.5 * sig)
        if abs(step) < 1e-12 * sig:
            break
    loc = -sig * (np.log(np.mean(np.exp(-(z - z.max()) / sig))) - z.max() / sig)
    return float(loc * sd + m), float(sig * sd)


def _gev_nll(theta: np.ndarray, z: np.ndarray) -> float:
    """Negative log-likelihood of the GEV in scipy's parameters (c = −ξ, loc, log scale):
    log f = −log σ + (1/c − 1)·log t − t^(1/c), t = 1 − c·(z − μ)/σ > 0; the Gumbel form
    −log σ − s − e^(−s) for |c| < 1e-7 (Coles 2001, eq. 3.7)."""
    c, mu, log_s = theta
    sig = np.exp(log_s)
    s = (z - mu) / sig
    if abs(c) < 1e-7:
        return float(np.sum(log_s + s + np.exp(-s)))
    t = 1.0 - c * s
    if np.any(t <= 0):
        return np.inf
    lt = np.log(t)
    return float(np.sum(log_s - (1.0 / c - 1.0) * lt + np.exp(lt / c)))


def _fit_gev(x: np.ndarray) -> tuple[float, float, float]:
    """GEV by maximum likelihood: the likelihood of :func:`_gev_nll` (written out because
    ``scipy.stats.genextreme.fit`` spends ≈ 25 ms a fit in its generic machinery against
    ≈ 8 ms here, and a bootstrap needs hundreds of fits; tested against it) minimised by
    :func:`scipy.optimize.minimize` (Nelder–Mead) on standardised data, started from the
    Gumbel fit (scipy's own default start fails on loads in newtons: its shape runs off
    to −6)."""
    from scipy.optimize import minimize

    m, s = float(x.mean()), float(x.std())
    if s == 0:
        return 0.0, m, 0.0
    z = (x - m) / s
    loc, scale = _fit_gumbel(z)
    with np.errstate(all="ignore"):  # trial points outside the support give inf
        best = minimize(_gev_nll, np.array([1e-3, loc, np.log(scale)]), args=(z,),
                        method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-8})
    c, mu, log_s = best.x
    return float(c), float(mu * s + m), float(np.exp(log_s) * s)


def characteristic_value(x, probability: float, estimator: str) -> float:
    """x_p of pooled peaks ``x`` by one estimator (see the module docstring)."""
    x = np.asarray(x, dtype=float)
    if estimator == "gumbel":
        loc, scale = _fit_gumbel(x)
        return float(stats.gumbel_r.ppf(probability, loc, scale))
    if estimator == "gev":
        c, loc, scale = _fit_gev(x)
        return float(stats.genextreme.ppf(probability, c, loc, scale)) if scale > 0 else loc
    if estimator == "empirical":
        return float(np.quantile(x, probability, method="weibull"))
    raise InputError(f"estimator must be one of {list(_ESTIMATORS)}, got {estimator!r}")


def _fits(x: np.ndarray) -> dict:
    """Both maximum-likelihood fits, their log-likelihoods and the deviance
    D = 2(ℓ_GEV − ℓ_Gumbel) (≥ 0 up to the optimiser's tolerance)."""
    loc, scale = _fit_gumbel(x)
    c, gl, gs = _fit_gev(x)
    l0 = float(np.sum(stats.gumbel_r.logpdf(x, loc, scale))) if scale > 0 else 0.0
    l1 = float(np.sum(stats.genextreme.logpdf(x, c, gl, gs))) if gs > 0 else l0
    return {"gumbel": (loc, scale), "gev": (c, gl, gs), "deviance": max(0.0, 2.0 * (l1 - l0))}


def _choose(deviance: float) -> str:
    """:data:`CHOICE_RULE`."""
    return "gev" if deviance > _CHI2_95 else "gumbel"


def rule_value(x, probability: float) -> tuple[float, str]:
    """x_p of pooled peaks ``x`` by :data:`CHOICE_RULE` (the estimator chosen on these very
    peaks), and the estimator it chose."""
    x = np.asarray(x, dtype=float)
    f = _fits(x)
    est = _choose(f["deviance"])
    if est == "gev":
        c, loc, scale = f["gev"]
        return (float(stats.genextreme.ppf(probability, c, loc, scale)) if scale > 0
                else loc), est
    loc, scale = f["gumbel"]
    return float(stats.gumbel_r.ppf(probability, loc, scale)), est


def _bootstrap_ci(groups: list[np.ndarray], fn, confidence: float, n_resamples: int,
                  seed: int) -> tuple[float, float]:
    """Percentile bootstrap interval of ``fn(pooled peaks)``, resampling whole samples."""
    idx = np.arange(len(groups))

    def statistic(sel):
        return fn(np.concatenate([groups[int(i)] for i in sel]))

    res = stats.bootstrap((idx,), statistic, vectorized=False, paired=False,
                          confidence_level=confidence, n_resamples=n_resamples,
                          method="percentile", rng=np.random.default_rng(seed))
    lo, hi = res.confidence_interval
    return float(lo), float(hi)


def _empirical_reaches(n: int, probability: float) -> bool:
    """Whether n peaks reach p: at least 1/(1 − p) − 1 of them (below, the Weibull
    quantile is the largest peak)."""
    return n >= 1 / (1 - probability) - 1


def peak_statistics(groups: Sequence, probability: float = 0.997, *,
                    confidence: float = 0.95, n_resamples: int = 999,
                    n_resamples_rule: int = 199, seed: int = 0) -> PeakStatistics:
    """Distribution and characteristic value of pooled peaks.

    The characteristic value is :func:`rule_value`: the estimate of the estimator that
    :data:`CHOICE_RULE` chooses; its interval bootstraps **the whole rule** (each resample
    chooses Gumbel or GEV again), so that it covers the choice of the estimator too. The
    Gumbel and empirical estimates carry their own intervals; the GEV's alone is not
    computed (its fit is ≈ 40× the Gumbel's; the rule's interval holds it).

    Parameters
    ----------
    groups
        One array of peaks per independent sample (replicate), any unit.
    probability
        Non-exceedance probability p of one peak (0.997 by default: the 99.7 % that
        Eisenmann's t = 3 covers).
    confidence
        Level of the bootstrap confidence intervals.
    n_resamples, n_resamples_rule
        Bootstrap resamples for the Gumbel and empirical estimates, and for the rule.
    seed
        Seed of the bootstrap.
    """
    gs = _check(groups, probability)
    if not 0.5 <= confidence < 1:
        raise InputError(f"confidence must be in 0.5…1, got {confidence!r}")
    x = np.concatenate(gs)
    f = _fits(x)
    chosen = _choose(f["deviance"])
    (loc, scale), (c, gl, gsc) = f["gumbel"], f["gev"]
    params = {"gumbel": {"loc": loc, "scale": scale},
              "gev": {"c": c, "loc": gl, "scale": gsc, "xi": -c},
              "empirical": {"method": "weibull plotting position i/(n+1)"}}
    rule_ci = _bootstrap_ci(gs, lambda v: rule_value(v, probability)[0], confidence,
                            n_resamples_rule, seed)
    estimates = {}
    for est in _ESTIMATORS:
        note, ci = "", None
        if est == chosen:
            ci = rule_ci
            note = (f"chosen by the rule (deviance {f['deviance']:.2f} "
                    f"{'>' if chosen == 'gev' else '≤'} 3.841); interval: bootstrap of the "
                    "whole rule, the choice of Gumbel or GEV included")
        elif est == "gev":
            note = "not chosen by the rule (its interval is not computed)"
        else:
            ci = _bootstrap_ci(gs, lambda v, e=est: characteristic_value(v, probability, e),
                               confidence, n_resamples, seed)
        if est == "empirical":
            expected = x.size * (1 - probability)
            note = (f"{x.size} peaks: fewer than 1/(1 − p) − 1 = {1 / (1 - probability) - 1:.0f}"
                    ", so the quantile is the largest peak (no extrapolation)"
                    if not _empirical_reaches(x.size, probability) else
                    f"{expected:.1f} peaks expected above it: a rough estimate; its interval "
                    "cannot reach above the largest peak")
        estimates[est] = Characteristic(est, probability,
                                        characteristic_value(x, probability, est), ci,
                                        confidence, params[est], note)
    pct = {f"p{q:g}": float(np.percentile(x, q)) for q in (5, 50, 95, 99)}
    return PeakStatistics(len(gs), int(x.size), float(x.mean()),
                          float(x.std(ddof=1)) if x.size > 1 else 0.0, pct, estimates,
                          chosen, f["deviance"])


def convergence_table(groups: Sequence, probability: float = 0.997, *,
                      counts: Sequence[int] | None = None, confidence: float = 0.95,
                      n_resamples: int = 49, seed: int = 0,
                      final: PeakStatistics | None = None) -> list[dict]:
    """The characteristic value (:func:`rule_value`) from the first n samples, for growing n.

    Each row: ``n_samples``, ``n_peaks``, ``mean``, ``value`` (x_p by the rule) and the
    ``estimator`` it chose there, ``ci_low``, ``ci_high`` (bootstrap of the rule over the n
    samples; the last row's from ``final`` when given: the interval the result states),
    x_p by every estimator (``gumbel``, ``gev``, ``empirical`` — None where the n peaks do
    not reach p), and ``change``: ``value`` relative to the previous row's. ``counts``
    default: 2, 4, 8, … and N.
    """
    gs = _check(groups, probability)
    n = len(gs)
    if counts is None:
        counts = sorted({*(2**k for k in range(1, int(np.log2(n)) + 1)), n})
    rows, prev = [], None
    for m in counts:
        if not 2 <= m <= n:
            raise InputError(f"convergence_table: counts must lie in 2…{n}, got {m}")
        sub = gs[:m]
        x = np.concatenate(sub)
        value, est = rule_value(x, probability)
        if m == n and final is not None:
            lo, hi = final.characteristic.ci
        else:
            lo, hi = _bootstrap_ci(sub, lambda v: rule_value(v, probability)[0], confidence,
                                   n_resamples, seed)
        rows.append({"n_samples": m, "n_peaks": int(x.size), "mean": float(x.mean()),
                     "value": value, "estimator": est, "ci_low": lo, "ci_high": hi,
                     "gumbel": characteristic_value(x, probability, "gumbel"),
                     "gev": characteristic_value(x, probability, "gev"),
                     "empirical": characteristic_value(x, probability, "empirical")
                     if _empirical_reaches(x.size, probability) else None,
                     "change": None if prev is None else value / prev - 1.0})
        prev = value
    return rows
