"""Vertical track irregularity: spectra and random profile samples.

Conventions: spatial frequency f [cycle/m], angular spatial frequency Ω = 2πf [rad/m];
all PSDs are **one-sided**. Each spectrum function returns the PSD in the units its
source uses (stated in its docstring); :class:`Spectrum` converts every one of them to
S_f(f) in m²/(cycle/m) (S_f = 2π·S_Ω), which is what the generator uses.

The profile η(x) is positive for a **dip** of the rail surface (downward, like every
displacement in railseat).

Samples are drawn by the spectral representation method on a uniform grid (IFFT form):
N points at Δx, L = NΔx, f_k = k/L, C_k = sqrt(2 σ_k²)·e^{iφ_k} with φ_k ~ U(0, 2π)
inside the band, z = N·Re(ifft(C)) — exactly the trigonometric series
z(x) = Σ_k sqrt(2 σ_k²) cos(2π f_k x + φ_k) on the grid, where σ_k² = ∫ S_f df over the
line's bin [f_k ± Δf/2] (≈ S_f(f_k)Δf), so that the sample variance is the band integral.

References
----------
A. Hamid, K. Rasmussen, M. Baluja, T.-L. Yang, *Analytical descriptions of track geometry
variations*, DOT/FRA/ORD-83/03.1, 1983 (FRA classes). W. Zhai, *Vehicle–Track Coupled
Dynamics*, 2020 (German spectra, Sato form). TB/T 3352-2014 (China high-speed
ballastless). Y. Sato, RTRI Quarterly Reports 18(3):22–27, 1977. M. Shinozuka, G. Deodatis,
"Simulation of stochastic processes by spectral representation", Appl. Mech. Rev.
44(4):191–204, 1991.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from numpy.typing import ArrayLike
from pydantic import BeforeValidator, Field, model_validator

from railseat.params import ParameterError, StrictModel, read_text_file
from railseat.units import QUANTITIES, to_si

__all__ = [
    "FRA_AV", "IrregularityComponent", "Profile", "Spectrum", "china_ballastless_vertical",
    "fitted7", "fra_vertical", "generate_profile", "german_vertical", "read_profile_csv",
    "sample_period", "sato",
]

TWO_PI = 2 * np.pi

#: FRA vertical roughness parameter A_v [cm²·rad/m] for classes 1–6 (Hamid et al. 1983).
FRA_AV = {1: 1.2107, 2: 1.0181, 3: 0.6816, 4: 0.5376, 5: 0.2095, 6: 0.0339}
FRA_OMEGA_C = 0.8245  # rad/m
FRA_K = 0.25


def fra_vertical(omega: ArrayLike, track_class: int = 6) -> np.ndarray:
    """US FRA vertical profile PSD S_v(Ω) = k·A_v·Ω_c²/(Ω²(Ω² + Ω_c²)) [cm²/(rad/m)].

    k = 0.25, Ω_c = 0.8245 rad/m, A_v from :data:`FRA_AV`; valid for wavelengths
    1.524–304.8 m (Hamid et al. 1983). Ω in rad/m.
    """
    if track_class not in FRA_AV:
        raise ValueError(f"FRA track_class must be 1…6, got {track_class}")
    w = np.asarray(omega, dtype=float)
    return FRA_K * FRA_AV[track_class] * FRA_OMEGA_C**2 / (w**2 * (w**2 + FRA_OMEGA_C**2))


GERMAN = {"low": 4.032e-7, "high": 10.80e-7}  # A_v [m²·rad/m]


def german_vertical(omega: ArrayLike, level: str = "low") -> np.ndarray:
    """German high-speed vertical PSD S_v(Ω) = A_v Ω_c²/((Ω² + Ω_r²)(Ω² + Ω_c²)) [m²/(rad/m)].

    Ω_c = 0.8246, Ω_r = 0.0206 rad/m; A_v = 4.032e-7 (low interference) or 10.80e-7
    (high interference) m²·rad/m (Zhai 2020).
    """
    if level not in GERMAN:
        raise ValueError(f"German spectrum level must be 'low' or 'high', got {level!r}")
    w = np.asarray(omega, dtype=float)
    wc, wr = 0.8246, 0.0206
    return GERMAN[level] * wc**2 / ((w**2 + wr**2) * (w**2 + wc**2))


_CHINA_V = ((0.0187, 0.0474, 0.1533),
            (1.0544e-5, 3.5588e-3, 1.9784e-2, 3.9488e-4),
            (3.3891, 1.9271, 1.3643, 3.4516))


def china_ballastless_vertical(f: ArrayLike) -> np.ndarray:
    """China high-speed ballastless vertical PSD S(f) = A/f^n [mm²/(cycle/m)], f in 1/m.

    Piecewise power law of TB/T 3352-2014 with breaks at 0.0187, 0.0474, 0.1533 1/m;
    valid 0.005–0.5 1/m (wavelengths 2–200 m).
    """
    f = np.asarray(f, dtype=float)
    brk, A, n = _CHINA_V
    seg = np.searchsorted(np.asarray(brk), f)
    return np.asarray(A)[seg] / f ** np.asarray(n)[seg]


def sato(omega: ArrayLike, A: float) -> np.ndarray:
    """Sato short-wave (wheel–rail combined roughness) PSD S(Ω) = A/Ω³ [m²/(rad/m)].

    Ω in rad/m, A in m²·(rad/m)² (Zhai quotes A = 4.15e-8 … 5.0e-7); used for
    wavelengths below about 1 m. With this reading the RMS over 0.1–1 m is 23 µm
    (A = 4.15e-8) to 79 µm (5e-7), a physically plausible roughness.
    """
    o = np.asarray(omega, dtype=float)
    return A / (o * o * o)  # not o ** 3: numpy's power is ≈ 10× slower (a run's first draw)


def fitted7(f: ArrayLike, coefficients: ArrayLike) -> np.ndarray:
    """User-fitted rational spectrum S(f) = A(f² + Bf + C)/(f⁴ + Df³ + Ef² + Ff + G).

    f in 1/m, S in mm²/(cycle/m); coefficients (A, B, C, D, E, F, G) from the run file
    (the form of the Chinese conventional-line spectra; metro spectra such as the
    Shanghai one of He et al. 2014 can be entered this way once their coefficients are
    known — railseat does not ship them because they could not be sourced).
    """
    A, B, C, D, E, F, G = np.asarray(coefficients, dtype=float)
    f = np.asarray(f, dtype=float)
    return A * (f**2 + B * f + C) / (f**4 + D * f**3 + E * f**2 + F * f + G)


#: The wavelength band [m] each spectrum is given for (its default band): FRA classes
#: (Hamid et al. 1983), German (low/high interference), TB/T 3352 China ballastless, Sato
#: short waves as railseat reads it, the fitted 7-parameter form.
PUBLISHED_BANDS = {"fra": (1.524, 304.8), "german": (1.0, 80.0),
                   "china-ballastless": (2.0, 200.0), "sato": (0.1, 1.0),
                   "fitted7": (1.0, 100.0)}
#: A given band may reach at most this factor beyond the published band at either end.
BAND_EXTENSION = 10.0


def _wavelength(name: str):
    def convert(v):
        return v if v is None else to_si(v, "length", name=name,
                                         plausible=QUANTITIES["wavelength"])
    return convert


#: The keys of an irregularity component that only some spectra use.
_SPECTRUM_KEYS = {"track_class": ("fra",), "level": ("german",), "A": ("sato",),
                  "coefficients": ("fitted7",), "file": ("csv",), "sign": ("csv",)}


#: The most Sato roughness A × scale a run may have [m²·(rad/m)²]: 4× the top of the
#: published range 4.15e-8 … 5e-7 (REFERENCES.md §4.5), where the rail mesh is verified
#: (railseat.simulation.COARSE_MESH_MAX_SATO_A and the study behind it).
SATO_A_VERIFIED_MAX = 2e-6


class IrregularityComponent(StrictModel):
    """One component of the irregularity, as written in a run file.

    ``spectrum`` selects the PSD; band limits are wavelengths [m]; ``scale`` multiplies
    the PSD (1 = as published).
    """

    spectrum: Literal["fra", "german", "china-ballastless", "sato", "fitted7", "csv"] = Field(
        description="the PSD: US FRA classes, German (low/high), TB/T 3352 China "
        "ballastless, Sato short waves, a fitted 7-parameter form, or a measured 'csv' profile")
    track_class: int | None = Field(None, ge=1, le=6, description="FRA class 1–6 [-]")
    level: Literal["low", "high"] | None = Field(None, description="German spectrum level")
    A: float | None = Field(None, ge=1e-10, description="Sato coefficient "
                            "[m²·(rad/m)²]; published values 4.15e-8 … 5e-7; A × scale at most "
                            f"{SATO_A_VERIFIED_MAX:g} (4× the published top: beyond, the rail "
                            "mesh is not verified)")
    coefficients: tuple[float, float, float, float, float, float, float] | None = Field(
        None, description="fitted7 coefficients A…G (mm², 1/m)")
    file: str | None = Field(None, description="CSV file with columns x [m], z [m] (csv); "
                             "x along the model from its left end, uniformly sampled")
    sign: Literal["dip", "height"] | None = Field(
        None, description="csv: what a positive z is — 'dip' (the rail surface lower, "
        "railseat's convention) or 'height' (the rail surface higher; railseat uses −z)")
    wavelength_min: Annotated[float | None, BeforeValidator(_wavelength("wavelength_min"))] = \
        Field(None, gt=0, description="shortest wavelength [m] (bare SI or with its unit); "
              f"at most {BAND_EXTENSION:g}× beyond the spectrum's published band")
    wavelength_max: Annotated[float | None, BeforeValidator(_wavelength("wavelength_max"))] = \
        Field(None, gt=0, description="longest wavelength [m] (bare SI or with its unit); "
              f"at most {BAND_EXTENSION:g}× beyond the spectrum's published band")
    scale: float = Field(1.0, gt=0, description="PSD multiplier [-]")

    @model_validator(mode="after")
    def _check(self):
        need = {"fra": "track_class", "german": "level", "sato": "A",
                "fitted7": "coefficients", "csv": "file"}.get(self.spectrum)
        if need and getattr(self, need) is None:
            raise ValueError(f"irregularity spectrum {self.spectrum!r} needs {need!r}")
        for key, owners in _SPECTRUM_KEYS.items():  # used or refused
            if self.spectrum not in owners and getattr(self, key) is not None:
                raise ValueError(f"irregularity {key!r} is not used by spectrum "
                                 f"{self.spectrum!r}: it belongs to "
                                 f"{' / '.join(repr(o) for o in owners)}")
        if self.spectrum == "csv" and self.sign is None:
            raise ValueError("irregularity spectrum 'csv' needs 'sign': 'dip' if a positive "
                             "z lowers the rail surface, 'height' if it raises it")
        if self.spectrum == "sato" and self.sato_A > SATO_A_VERIFIED_MAX:
            raise ValueError(
                f"irregularity: Sato A × scale = {self.sato_A:.3g} m²·(rad/m)² is beyond "
                f"{SATO_A_VERIFIED_MAX:.3g} (4× the top of the published 4.15e-8 … 5e-7), "
                "where railseat's rail mesh is not verified")
        lo, hi = self.band()
        if self.spectrum != "csv" and not lo < hi:
            raise ValueError(f"wavelength_min {lo} m must be < wavelength_max {hi} m")
        if self.spectrum != "csv":
            p_lo, p_hi = PUBLISHED_BANDS[self.spectrum]
            if lo < p_lo / BAND_EXTENSION or hi > p_hi * BAND_EXTENSION:
                raise ValueError(
                    f"irregularity band {lo:g}–{hi:g} m reaches more than "
                    f"{BAND_EXTENSION:g}× beyond the {self.spectrum!r} spectrum's published "
                    f"band {p_lo:g}–{p_hi:g} m (a value in mm written as m?); railseat "
                    "does not extrapolate a spectrum that far")
        return self

    @property
    def sato_A(self) -> float:
        """The Sato roughness this component puts on the rail, A × scale [m²·(rad/m)²]
        (0 for another spectrum)."""
        return self.A * self.scale if self.spectrum == "sato" else 0.0

    def band(self) -> tuple[float, float]:
        """(shortest, longest) wavelength [m], with the spectrum's defaults."""
        default = {**PUBLISHED_BANDS, "csv": (0.0, np.inf)}[self.spectrum]
        return (self.wavelength_min or default[0], self.wavelength_max or default[1])

    def spectrum_object(self) -> Spectrum:
        """The component's PSD as a :class:`Spectrum` in S_f [m²/(cycle/m)]: one object
        for equal components (a study's runs share its band integral)."""
        return _spectrum_of(self)


#: Gauss–Legendre nodes of each piece of a band integral: exact for polynomials of degree
#: 15; on these smooth spectra a bin (or a log-spaced panel of the band) is integrated to
#: rounding (tests/test_irregularity.py: closed forms of the FRA, Sato and China ballastless
#: spectra, 1e-11 a bin). It replaces 0.7's cumulative trapezoid on 200 001 log-spaced
#: points (errors up to 1e-6 of a bin, ≈ 40 ms a spectrum).
GAUSS_NODES = 8
#: Log-spaced panels of :meth:`Spectrum.variance` over the band (a ratio of 1.0104 in f a
#: panel on the widest default band, FRA's 200 : 1: far finer than the nodes need).
VARIANCE_PANELS = 512


@functools.lru_cache(maxsize=1)
def _gauss_legendre() -> tuple[np.ndarray, np.ndarray]:
    """Nodes on [−1, 1] and weights of :data:`GAUSS_NODES`-point Gauss–Legendre, by the
    Golub–Welsch eigenvalue problem of the Legendre recurrence (G. H. Golub, J. H. Welsch,
    "Calculation of Gauss quadrature rules", Math. Comp. 23:221–230, 1969: the nodes are the
    eigenvalues of the Jacobi matrix with off-diagonal k/√(4k² − 1), the weights 2·v₀²;
    what ``numpy.polynomial.legendre.leggauss`` returns to rounding,
    tests/test_irregularity.py, without importing numpy.polynomial: 7 ms of a run's
    start-up)."""
    k = np.arange(1, GAUSS_NODES)
    off = k / np.sqrt(4.0 * k * k - 1.0)
    x, vec = np.linalg.eigh(np.diag(off, 1) + np.diag(off, -1))
    w = 2.0 * vec[0] ** 2
    x.flags.writeable = False
    w.flags.writeable = False
    return x, w


def _split_at(lo: np.ndarray, hi: np.ndarray, breaks) -> tuple[np.ndarray, np.ndarray,
                                                                  np.ndarray]:
    """Intervals [lo_k, hi_k] cut at the breaks inside them: (lo, hi, k of each piece)."""
    if not breaks:
        return lo, hi, np.arange(lo.size)
    cuts = np.asarray(sorted(breaks), float)
    inner = (cuts[None, :] > lo[:, None]) & (cuts[None, :] < hi[:, None])
    n_pieces = 1 + inner.sum(axis=1)
    owner = np.repeat(np.arange(lo.size), n_pieces)
    edges_lo = np.empty(owner.size)
    edges_hi = np.empty(owner.size)
    start = np.concatenate([[0], np.cumsum(n_pieces)[:-1]])
    for k in np.flatnonzero(n_pieces > 1):  # only the few intervals that hold a break
        e = np.concatenate([[lo[k]], cuts[inner[k]], [hi[k]]])
        edges_lo[start[k]:start[k] + e.size - 1] = e[:-1]
        edges_hi[start[k]:start[k] + e.size - 1] = e[1:]
    one = n_pieces == 1
    edges_lo[start[one]] = lo[one]
    edges_hi[start[one]] = hi[one]
    return edges_lo, edges_hi, owner


@dataclass(frozen=True)
class Spectrum:
    """A one-sided PSD as S_f(f) [m²/(cycle/m)] with a wavelength band.

    ``breaks``: frequencies [cycle/m] where the PSD changes form (a piecewise spectrum's
    breaks); integrals are cut there, so that each piece is smooth."""

    name: str
    psd_f_fn: object
    wavelength_min: float
    wavelength_max: float
    breaks: tuple[float, ...] = ()
    #: ∫ S_f df over [lo, hi] in closed form, for intervals already inside the band (None:
    #: by Gauss–Legendre)
    bin_integral: object = None

    def psd_f(self, f: ArrayLike) -> np.ndarray:
        """S_f(f) [m²/(cycle/m)], zero outside the band."""
        f = np.asarray(f, dtype=float)
        inside = (f >= 1 / self.wavelength_max) & (f <= 1 / self.wavelength_min) & (f > 0)
        out = np.zeros_like(f)
        out[inside] = self.psd_f_fn(f[inside])
        return out

    def integrals(self, lo: ArrayLike, hi: ArrayLike) -> np.ndarray:
        """∫ S_f df over [lo_k, hi_k] ∩ band for each k [m²] (f in cycle/m).

        In closed form where the spectrum has one (``bin_integral``: Sato's power law),
        else by Gauss–Legendre with :data:`GAUSS_NODES` nodes on each interval, cut at the
        spectrum's breaks (written here rather than scipy.integrate.quad_vec because the
        intervals are thousands of tiny, smooth pieces: one vectorised evaluation of the
        PSD at 8 nodes each, ≈ 1 ms for a run's lines, where an adaptive scheme would
        evaluate per interval)."""
        f_lo, f_hi = 1 / self.wavelength_max, 1 / self.wavelength_min
        lo = np.maximum(np.asarray(lo, float), f_lo)
        hi = np.minimum(np.asarray(hi, float), f_hi)
        out = np.zeros(np.broadcast(lo, hi).shape)
        lo, hi = np.broadcast_to(lo, out.shape).ravel(), np.broadcast_to(hi, out.shape).ravel()
        keep = np.flatnonzero(hi > lo)
        if keep.size == 0:
            return out
        if self.bin_integral is not None:
            out.reshape(-1)[keep] = self.bin_integral(lo[keep], hi[keep])
            return out
        a, b, owner = _split_at(lo[keep], hi[keep], self.breaks)
        x, w = _gauss_legendre()
        half = 0.5 * (b - a)
        nodes = (0.5 * (a + b))[:, None] + half[:, None] * x
        piece = half * (self.psd_f_fn(nodes) @ w)
        flat = out.reshape(-1)
        flat[keep] = np.bincount(owner, weights=piece, minlength=keep.size)
        return out

    def variance(self) -> float:
        """∫ S_f df over the band [m²]: :meth:`integrals` on :data:`VARIANCE_PANELS`
        log-spaced panels (once per spectrum: the spectrum is frozen)."""
        return _variance_of(self)

    def bin_variances(self, f: np.ndarray, df: float) -> np.ndarray:
        """∫ S_f over [f_k − Δf/2, f_k + Δf/2] ∩ band for each line f_k [m²].

        The lines of a spectral representation carry these, so that the variance of a
        sample is the band integral exactly, however coarse the frequency grid (the
        rectangle rule S(f_k)·Δf errs by ~Δf/f_low on the steep long-wave end).
        """
        f = np.asarray(f, float)
        return self.integrals(f - df / 2, f + df / 2)

    @classmethod
    def from_component(cls, c: IrregularityComponent) -> Spectrum:
        lo, hi = c.band()
        s = c.scale
        breaks: tuple[float, ...] = ()
        integral = None
        if c.spectrum == "fra":
            fn = lambda f: s * TWO_PI * 1e-4 * fra_vertical(TWO_PI * f, c.track_class)  # noqa: E731
        elif c.spectrum == "german":
            fn = lambda f: s * TWO_PI * german_vertical(TWO_PI * f, c.level)  # noqa: E731
        elif c.spectrum == "china-ballastless":
            fn = lambda f: s * 1e-6 * china_ballastless_vertical(f)  # noqa: E731
            breaks = _CHINA_V[0]
        elif c.spectrum == "sato":
            fn = lambda f: s * TWO_PI * sato(TWO_PI * f, c.A)  # noqa: E731
            # S_f = s A / (4π² f³): ∫ = s A/(4π²) · (1/lo² − 1/hi²)/2, written without the
            # difference of two large terms (a bin is a thousandth of its frequency)
            integral = lambda lo, hi: s * c.A / (4 * np.pi ** 2) * (  # noqa: E731
                (hi - lo) * (hi + lo) / (2 * lo * lo * hi * hi))
        elif c.spectrum == "fitted7":
            fn = lambda f: s * 1e-6 * fitted7(f, c.coefficients)  # noqa: E731
        else:
            raise ValueError("a measured (csv) profile has no spectrum")
        return cls(c.spectrum, fn, lo, hi, breaks, integral)


@functools.lru_cache(maxsize=64)
def _variance_of(spec: Spectrum) -> float:
    edges = np.geomspace(1 / spec.wavelength_max, 1 / spec.wavelength_min,
                         VARIANCE_PANELS + 1)
    return float(np.sum(spec.integrals(edges[:-1], edges[1:])))


@functools.lru_cache(maxsize=64)
def _spectrum_of(c: IrregularityComponent) -> Spectrum:
    return Spectrum.from_component(c)


@dataclass(frozen=True)
class Profile:
    """A vertical profile on a uniform grid: η(x) [m] at x = x0 + i·dx."""

    x0: float
    dx: float
    z: np.ndarray
    info: dict = field(default_factory=dict)

    @property
    def x(self) -> np.ndarray:
        """Grid positions x [m]."""
        return self.x0 + self.dx * np.arange(self.z.size)

    def __call__(self, x: ArrayLike) -> np.ndarray:
        """Linear interpolation of η at x [m] (0 outside the grid)."""
        return np.interp(np.asarray(x, float), self.x, self.z, left=0.0, right=0.0)


#: Relative tolerance on the uniform sampling of a measured profile.
CSV_SPACING_TOL = 0.01


def read_profile_csv(path: str | Path, sign: Literal["dip", "height"] = "dip") -> Profile:
    """Read a measured profile: CSV with header columns ``x`` [m] and ``z`` [m].

    The profile keeps its own sampling, which must be uniform (within 1 % of the median
    spacing); unsorted or duplicate x, gaps, non-numbers and fewer than two rows are
    refused with the row that breaks the rule. ``sign = "height"`` turns a rail-surface
    height (up +) into railseat's dip (down +).
    """
    import io

    import pandas as pd

    text = read_text_file(path, "irregularity profile")
    try:
        df = pd.read_csv(io.StringIO(text))
    except (ValueError, pd.errors.ParserError) as exc:
        raise ParameterError(f"irregularity profile {path}: not a CSV table ({exc})") from None
    missing = {"x", "z"} - set(df.columns)
    if missing:
        raise ParameterError(f"irregularity profile {path}: needs columns x [m] and z [m]; "
                             f"missing {sorted(missing)}")
    try:
        x, z = df["x"].to_numpy(float), df["z"].to_numpy(float)
    except ValueError:
        raise ParameterError(f"irregularity profile {path}: x and z must be numbers") from None
    where = f"irregularity profile {path}"
    if x.size < 2:
        raise ParameterError(f"{where}: needs at least two rows")
    bad = np.flatnonzero(~(np.isfinite(x) & np.isfinite(z)))
    if bad.size:
        raise ParameterError(f"{where}: row {bad[0] + 2} is not a finite number")
    d = np.diff(x)
    if np.any(d == 0):
        i = int(np.flatnonzero(d == 0)[0])
        raise ParameterError(f"{where}: duplicate x = {x[i]:g} m (rows {i + 2}, {i + 3})")
    if np.any(d < 0):
        i = int(np.flatnonzero(d < 0)[0])
        raise ParameterError(f"{where}: x is not sorted (row {i + 3}: {x[i + 1]:g} m after "
                             f"{x[i]:g} m)")
    dx = float(np.median(d))
    off = np.flatnonzero(np.abs(d - dx) > CSV_SPACING_TOL * dx)
    if off.size:
        i = int(off[0])
        raise ParameterError(f"{where}: not uniformly sampled (median spacing {dx:g} m, but "
                             f"{d[i]:g} m between x = {x[i]:g} and {x[i + 1]:g} m: a gap?)")
    eta = -z if sign == "height" else z
    return Profile(float(x[0]), dx, eta, {"source": str(path), "sign": sign})


#: The period of a generated profile is at least this many times its longest wavelength,
#: and at least MIN_PERIOD: the spectral representation then holds every wave of the band
#: with a fine frequency grid, whatever the length of the model.
PERIOD_FACTOR = 4
MIN_PERIOD = 1024.0


def sample_period(components, length: float) -> float:
    """Period [m] of the random profile for a model of ``length`` [m].

    ``max(PERIOD_FACTOR·λ_max, MIN_PERIOD)``, doubled until it covers ``length``. It does
    not depend on the track (spacing, length) within one doubling, so that runs of a study
    that change the track draw the same profile (common random numbers).
    """
    lam = max((c.band()[1] for c in components if c.spectrum != "csv"), default=1.0)
    period = max(PERIOD_FACTOR * lam, MIN_PERIOD)
    while period < length:
        period *= 2
    return period


def _next_5_smooth(target: int) -> int:
    """The least 2^i·3^j·5^k ≥ target: what ``scipy.fft.next_fast_len(target, real=True)``
    returns (tests/test_irregularity.py compares them), without importing scipy.fft for it
    (a tenth of a second of every run's start-up)."""
    best = None
    p5 = 1
    while True:
        p35 = p5
        while True:
            q = p35
            while q < target:
                q *= 2
            best = q if best is None else min(best, q)
            if p35 >= target:
                break
            p35 *= 3
        if p5 >= target:
            break
        p5 *= 5
    return best


def generate_profile(components: list[IrregularityComponent] | tuple, length: float,
                     dx: float = 0.01, seed: int | np.random.SeedSequence = 0,
                     x0: float = 0.0) -> Profile:
    """Random profile over [x0, x0 + length] from the superposed components.

    Parameters
    ----------
    components
        Spectra (and measured CSV profiles, added as they are).
    length : float
        Length of the sample [m]; the IFFT period is the grid length.
    dx : float
        Grid spacing [m]; must resolve the shortest wavelength (dx ≤ λ_min/4).
    seed : int or numpy.random.SeedSequence
        Root seed; each component draws from its own spawned child.
    """
    if not length > 0 or not dx > 0:
        raise ValueError(f"generate_profile: length ({length} m) and dx ({dx} m) must be > 0")
    measured = [read_profile_csv(c.file, c.sign) for c in components if c.spectrum == "csv"]
    if measured:
        # a measured profile keeps its own grid; the spectral parts are drawn on it
        if len(measured) > 1:
            raise ParameterError("only one measured (csv) profile per run")
        m = measured[0]
        end = m.x0 + (m.z.size - 1) * m.dx
        if m.x0 > x0 + 1e-9 or end < x0 + length - 1e-9:
            raise ParameterError(
                f"irregularity profile {m.info['source']} covers x = {m.x0:g}…{end:g} m, "
                f"but the run needs {x0:g}…{x0 + length:g} m (x from the left end of the "
                "model); give a longer profile")
        x0, dx = m.x0, m.dx
        n = m.z.size + m.z.size % 2
    else:
        # an FFT-friendly number of points (a length with a large prime factor makes the
        # IFFT several times slower); the sample is then a little longer than asked
        n = _next_5_smooth(int(np.ceil(length / dx)) + 1)
        n += n % 2
    L = n * dx
    z = np.zeros(n)
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    children = ss.spawn(len(components))
    k = np.arange(n // 2)
    f = k / L
    # z = Σ_components n·Re(IDFT(C)) with C_k = a_k e^{iφ_k} on the lines 0 ≤ k < n/2: one
    # real inverse FFT of the summed lines (irfft's Y_k = C_k/2 for 0 < k < n/2, Y_0 = C_0:
    # the same sum, a quarter of the work of one complex IFFT per component)
    Y = np.zeros(n // 2 + 1, dtype=complex)
    for comp, child in zip(components, children, strict=True):
        if comp.spectrum == "csv":
            zm = measured[0].z
            z[: zm.size] += comp.scale**0.5 * zm
            if zm.size < n:
                z[zm.size:] = z[zm.size - 1]
            continue
        spec = comp.spectrum_object()
        if spec.wavelength_min < 4 * dx:
            raise ValueError(f"generate_profile: dx = {dx} m does not resolve the shortest "
                             f"wavelength {spec.wavelength_min} m of {comp.spectrum!r} "
                             "(need dx ≤ λ_min/4)")
        if spec.wavelength_max > L:
            raise ValueError(f"generate_profile: sample length {L:g} m is shorter than the "
                             f"longest wavelength {spec.wavelength_max} m of {comp.spectrum!r}; "
                             "lower wavelength_max or lengthen the sample")
        rng = np.random.default_rng(child)
        phase = rng.uniform(0, TWO_PI, k.size)
        # the lines whose bins meet the band (the others carry nothing; every line's phase
        # is drawn all the same, so that a band's phases do not depend on the others)
        k_lo = max(0, math.floor(L / spec.wavelength_max - 0.5))
        k_hi = min(k.size, math.ceil(L / spec.wavelength_min + 0.5) + 1)
        var = spec.bin_variances(f[k_lo:k_hi], 1 / L)
        Y[k_lo:k_hi] += np.sqrt(2 * var) * np.exp(1j * phase[k_lo:k_hi])
    Y[1: k.size] *= 0.5
    if np.any(Y):
        z += n * np.fft.irfft(Y, n)
    info = {"root_entropy": str(ss.entropy), "spawn_key": list(ss.spawn_key),
            "components": [c.model_dump() for c in components]}
    return Profile(float(x0), float(dx), z, info)
