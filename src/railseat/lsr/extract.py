"""The moving loading method: LSR curves from simulated fastening force histories.

For fastening i at x_i and wheel j at x_j(t): D = x_j(t) − x_i, x = D/a and
LSR_i(D) = F_i(t) / P₀ (Liu et al. 2021 §2.1–2.2). P₀ is the static wheel load
(``normalise="static"``, default) or the simulated wheel–rail force P_j(t)
(``normalise="dynamic"``). An LSR is a fraction of the load of **one wheel**; summed over
all fastenings of a rail it is 1 in the quasi-static limit (the paper's fitted curves,
truncated at |x| ≤ 3, sum to 0.9–1.06 because the far fastenings carry a small uplift).

Methods:

- ``"single"``: samples where one wheel alone is within ``clean_distance`` (default 3a) of
  the fastening map onto D directly (exact for one wheelset or a moving load);
- ``"bogie-half"``: the paper's Fig. 3 — for each bogie, the leading wheel before it reaches
  the fastening (D ≤ 0) and the trailing wheel after it has passed (D ≥ 0), each mirrored to
  the other side (assumes a symmetric curve);
- ``"deconvolve"`` (beyond the paper): the single-wheel influence line g(D) on a grid,
  from any consist, by linear least squares of F_i(t) = Σ_j P_j(t)·g(x_j(t) − x_i) with
  hat-function interpolation; no symmetry is assumed, and the asymmetry is reported.

With irregularities each fastening gives one sample curve: the pooled points, the mean
curve and percentile bands across fastenings are returned, and eq. (1) is fitted on the
pooled points with |x| ≤ ``x_max``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import lsqr

from railseat.lsr.fit import LSRFit, fit_lsr

__all__ = ["LSRCurve", "extract_lsr", "lsr_of_result", "METHODS"]

METHODS = ("single", "bogie-half", "deconvolve")


@dataclass(frozen=True)
class LSRCurve:
    """An LSR curve γ(x) from the moving loading method.

    Attributes
    ----------
    method, normalise : str
    spacing : float
        Fastening spacing a [m].
    x, lsr, fastening : numpy.ndarray
        Pooled points: x = D/a [-], LSR [-], and the fastening each came from.
    grid : numpy.ndarray
        x grid of the mean curve and bands [-].
    mean, p05, p95 : numpy.ndarray
        Mean and 5th/95th percentile curves across fastenings on ``grid`` [-].
    fit : LSRFit or None
        eq. (1) fitted with 0 < LSR and |x| ≤ x_max: on the pooled points (``single``,
        ``bogie-half``) or on the least-squares influence line (``deconvolve``).
    asymmetry : float or None
        ``deconvolve`` only: ‖g(x) − g(−x)‖₂ / ‖g‖₂ over the grid [-].
    peak_offset : float or None
        ``deconvolve`` only: x of the maximum of g [-] (0 for a symmetric curve).
    """

    method: str
    normalise: str
    spacing: float
    x: np.ndarray
    lsr: np.ndarray
    fastening: np.ndarray
    grid: np.ndarray
    mean: np.ndarray
    p05: np.ndarray
    p95: np.ndarray
    fit: LSRFit | None
    x_max: float
    asymmetry: float | None = None
    peak_offset: float | None = None
    info: dict = field(default_factory=dict)

    @property
    def warnings(self) -> list[str]:
        """Conditions of the extraction a user must know (loss of contact in the zone)."""
        return list(self.info.get("warnings", []))

    def __call__(self, x) -> np.ndarray:
        """Mean curve interpolated at x (0 outside the grid) [-]."""
        ok = np.isfinite(self.mean)
        return np.interp(np.asarray(x, float), self.grid[ok], self.mean[ok], left=0.0,
                         right=0.0)

    @property
    def peak(self) -> float:
        """Largest value of the mean curve [-]."""
        return float(np.nanmax(self.mean))

    def sharing_count(self, level: float = 0.01) -> int:
        """Fastenings carrying more than ``level`` with the wheel over a fastening."""
        n = np.arange(-int(self.grid.max()), int(self.grid.max()) + 1)
        return int(np.count_nonzero(self(n) > level))

    def summary(self) -> dict:
        """Key figures of the curve (peak, sharing count, fit A, B, R² …) as a dict."""
        out = {"method": self.method, "normalise": self.normalise, "spacing_m": self.spacing,
               "n_points": int(self.x.size), "n_fastenings": int(np.unique(self.fastening).size),
               "peak_lsr_mean_curve": self.peak,
               "fastenings_over_1_percent": self.sharing_count(0.01),
               "sum_over_fastenings_within_x_max": float(np.sum(self(np.arange(-50, 51)))),
               "asymmetry": self.asymmetry, "peak_offset": self.peak_offset}
        if self.fit is not None:
            out.update({f"fit_{k}": v for k, v in self.fit.as_dict().items()})
        return out

    def to_dataframe(self):
        """Mean curve and bands on the grid (for CSV output), a pandas DataFrame."""
        import pandas as pd

        df = pd.DataFrame({"x": self.grid, "D_m": self.grid * self.spacing, "lsr_mean": self.mean,
                           "lsr_p05": self.p05, "lsr_p95": self.p95})
        if self.fit is not None:
            df["lsr_fit"] = self.fit(self.grid)
        return df

    def to_frame(self):
        """:meth:`to_dataframe` (the name the other results use)."""
        return self.to_dataframe()

    def save(self, path):
        """Write :meth:`to_dataframe` as CSV, atomically; returns the path."""
        from railseat.io import atomic_write_text

        return atomic_write_text(path, self.to_dataframe().to_csv(index=False))

    def plot(self, ax=None):
        """Figure of the pooled points, the 5–95 % band and the fit."""
        from railseat.plots import lsr_curve

        m = np.abs(self.x) <= self.grid.max()
        return lsr_curve(self.x[m], self.lsr[m], fit=self.fit, ax=ax,
                         label=f"{self.method} points",
                         bands=(self.grid, self.p05, self.p95))


def _arrays(result):
    """The arrays of a result: an xarray Dataset, or the :class:`~railseat.io.ArrayDataset`
    a run computes (a study's worker then needs no xarray)."""
    from railseat.io import ArrayDataset

    if isinstance(result, ArrayDataset):
        get, names = result.values, {*result.data_vars, *result.coords}
    else:
        get, names = (lambda name: result[name].values), set(result.variables)
    F = np.asarray(get("fastening_force"), float)  # (T, nf)
    xf = np.asarray(get("fastening_x"), float)
    xw = np.asarray(get("wheel_position"), float)  # (T, nw)
    Pd = np.asarray(get("wheel_rail_force"), float)
    P0 = np.asarray(get("static_wheel_load"), float)
    a = float(result.attrs["fastening_spacing"])
    fid = np.asarray(get("fastening"))
    if "in_zone" in names:
        zone = np.asarray(get("in_zone"), bool)
        F, xf, fid = F[:, zone], xf[zone], fid[zone]
    return F, xf, xw, Pd, P0, a, fid


def _bands(x, y, fid, grid, spacing_x):
    """Per-fastening curves interpolated on the grid; mean and 5/95 % across fastenings."""
    curves = []
    for f in np.unique(fid):
        m = fid == f
        xs, ys = x[m], y[m]
        order = np.argsort(xs)
        xs, ys = xs[order], ys[order]
        if xs.size < 2:
            continue
        c = np.interp(grid, xs, ys, left=np.nan, right=np.nan)
        # no extrapolation over gaps wider than a few samples
        idx = np.searchsorted(xs, grid)
        gap = np.full(grid.size, np.inf)
        ok = (idx > 0) & (idx < xs.size)
        gap[ok] = xs[idx[ok]] - xs[idx[ok] - 1]
        c[gap > spacing_x] = np.nan
        curves.append(c)
    if not curves:
        raise ValueError("extract_lsr: no fastening history covers the requested range")
    C = np.array(curves)
    mean, p05, p95 = (np.full(grid.size, np.nan) for _ in range(3))
    have = np.any(np.isfinite(C), axis=0)  # grid points covered by at least one fastening
    mean[have] = np.nanmean(C[:, have], axis=0)
    p05[have], p95[have] = _nan_percentiles(C[:, have], (5, 95))
    return mean, p05, p95


def _nan_percentiles(C, qs):
    """``np.nanpercentile(C, q, axis=0)`` for each q (its default "linear" method: Hyndman
    & Fan's 7th), every column with at least one number. Written here because numpy
    computes a column with a NaN by its own call (≈ 0.1 ms a column: a quarter of a study
    run's LSR extraction), where this sorts once for all columns; the same arithmetic —
    virtual index (n − 1)·q/100, its neighbours, numpy's two-sided linear interpolation —
    so the same values to the bit (tests/test_extract.py)."""
    S = np.sort(C, axis=0)  # NaN last
    n = np.count_nonzero(~np.isnan(C), axis=0)
    out = []
    for q in qs:
        v = (n - 1) * np.true_divide(q, 100)
        lo = np.floor(v)
        g = v - lo
        lo = lo.astype(np.intp)
        hi = np.minimum(lo + 1, n - 1)
        a = np.take_along_axis(S, lo[None], 0)[0]
        b = np.take_along_axis(S, hi[None], 0)[0]
        d = b - a
        r = a + d * g
        upper = g >= 0.5  # numpy interpolates from the upper neighbour there
        r[upper] = (b - d * (1 - g))[upper]
        out.append(r)
    return out


def _fit(x, y, x_max):
    m = (np.abs(x) <= x_max) & (y > 0)
    if np.count_nonzero(m) < 3:
        return None
    return fit_lsr(x[m], y[m])


def _sample_checks(F, xf, xw, Pd, a, x_max, normalise) -> list[str]:
    """Refuse NaN samples and, for dynamic normalisation, samples without contact; report
    loss of contact while a wheel is over the measured fastenings."""
    from railseat.errors import InputError

    n_bad = int(np.count_nonzero(~np.isfinite(F))) + int(np.count_nonzero(~np.isfinite(Pd)))
    if n_bad:
        raise InputError(f"extract_lsr: the result has {n_bad} NaN/inf samples of the "
                         "fastening or wheel–rail force; it is damaged or from a diverged "
                         "run")
    no_contact = Pd <= 0
    n_lost = 0
    if no_contact.any():  # (the wheels' distances to every fastening only when needed)
        near = np.any(np.abs(xw[:, None, :] - xf[None, :, None]) <= (x_max + 0.1) * a, axis=1)
        n_lost = int(np.count_nonzero(no_contact & near))
    if n_lost and normalise == "dynamic":
        raise InputError(f"extract_lsr: normalise='dynamic' divides by the wheel–rail force, "
                         f"which is 0 (loss of contact) in {n_lost} samples near the measured "
                         "fastenings; use normalise='static'")
    if n_lost:
        return [f"loss of wheel–rail contact in {n_lost} samples while a wheel is within "
                f"{x_max:g}a of a measured fastening: the LSR there is that of the unloaded "
                "wheel"]
    return []


def extract_lsr(result, method: str = "bogie-half", normalise: str = "static",
                x_max: float = 3.0, grid_step: float = 0.05, clean_distance: float | None = None,
                ) -> LSRCurve:
    """LSR curve of a simulation result by the moving loading method.

    Parameters
    ----------
    result : xarray.Dataset or railseat.io.ArrayDataset
        From :func:`railseat.simulation.simulate` (or read from its netCDF file), or the
        arrays of :func:`railseat.simulation.simulate_arrays`.
    method : {"single", "bogie-half", "deconvolve"}
    normalise : {"static", "dynamic"}
        Divide by the static wheel load P₀ or by the simulated wheel–rail force.
    x_max : float
        Half-range of the curve in x = D/a (default 3, as the paper) [-].
    grid_step : float
        Step of the x grid of the mean curve [-].
    clean_distance : float, optional
        ``single``: a sample counts when no other wheel is within this distance of the
        fastening [m] (default 3a).
    """
    if method not in METHODS:
        raise ValueError(f"extract_lsr: method must be one of {METHODS}, got {method!r}")
    if normalise not in ("static", "dynamic"):
        raise ValueError(f"extract_lsr: normalise must be 'static' or 'dynamic', got {normalise!r}")
    if not x_max > 0:
        raise ValueError(f"extract_lsr: x_max must be > 0, got {x_max}")
    F, xf, xw, Pd, P0, a, fid = _arrays(result)
    checks = _sample_checks(F, xf, xw, Pd, a, x_max, normalise)
    nw = xw.shape[1]
    grid = np.round(np.arange(-x_max, x_max + 0.5 * grid_step, grid_step), 12)
    D = xw[:, None, :] - xf[None, :, None]  # (T, nf, nw)
    load = Pd if normalise == "dynamic" else np.broadcast_to(P0, Pd.shape)
    info: dict = {}
    x_take = x_max + 2 * grid_step  # samples slightly beyond x_max so the grid ends are covered
    if method == "deconvolve":
        curve = _deconvolve(F, D, load, a, fid, grid, x_max, normalise)
        curve.info["warnings"] = checks
        return curve
    info["warnings"] = checks
    xs, ys, fs = [], [], []
    if method == "single":
        cd = 3 * a if clean_distance is None else clean_distance
        near = np.abs(D) < cd
        for j in range(nw):
            others = near.sum(axis=2) - near[:, :, j]
            m = (others == 0) & (np.abs(D[:, :, j]) <= x_take * a)
            t_idx, f_idx = np.nonzero(m)
            xs.append(D[t_idx, f_idx, j] / a)
            with np.errstate(divide="ignore", invalid="ignore"):
                ys.append(F[t_idx, f_idx] / load[t_idx, j])
            fs.append(fid[f_idx])
    else:  # bogie-half
        if nw < 2:
            raise ValueError("extract_lsr: 'bogie-half' needs at least two wheels (a bogie); "
                             "use method='single'")
        pairs = [(j, j + 1) for j in range(0, nw - 1, 2)]
        info["bogies"] = pairs
        for lead, trail in pairs:
            for j, side in ((lead, -1), (trail, 1)):
                Dj = D[:, :, j]
                m = (side * Dj >= 0) & (np.abs(Dj) <= x_take * a)
                t_idx, f_idx = np.nonzero(m)
                xj = Dj[t_idx, f_idx] / a
                with np.errstate(divide="ignore", invalid="ignore"):
                    yj = F[t_idx, f_idx] / load[t_idx, j]
                # mirror to the other side (symmetry assumption of the paper, §2.2)
                xs += [xj, -xj]
                ys += [yj, yj]
                fs += [fid[f_idx], fid[f_idx]]
    x = np.concatenate(xs) if xs else np.zeros(0)
    y = np.concatenate(ys) if ys else np.zeros(0)
    fsel = np.concatenate(fs) if fs else np.zeros(0, int)
    good = np.isfinite(y)
    x, y, fsel = x[good], y[good], fsel[good]
    if x.size == 0:
        raise ValueError(f"extract_lsr: no sample for method {method!r} — does the run cover "
                         "the measured fastenings with a wheel alone?")
    dx_samples = np.median(np.abs(np.diff(np.sort(np.unique(np.round(x, 9)))))) \
        if x.size > 2 else grid_step
    mean, p05, p95 = _bands(x, y, fsel, grid, max(5 * dx_samples, 2 * grid_step))
    curve = LSRCurve(method, normalise, a, x, y, fsel, grid, mean, p05, p95,
                     _fit(x, y, x_max), x_max, info=info)
    _check_sum(curve, Pd, P0)
    return curve


#: How far the shares of one wheel may sum from 1 over the fastenings before the curve
#: says why (the reference cases: 0.99–1.08; a floating slab's bogie-half curve 1.17).
SUM_TOLERANCE = 0.10


def _check_sum(curve: LSRCurve, Pd: np.ndarray, P0: np.ndarray) -> None:
    """An LSR curve's shares sum to about 1 over the fastenings of one rail (equilibrium of
    a static load); where they do not, the curve's warnings say by how much and why."""
    n = np.arange(-int(curve.grid.max()), int(curve.grid.max()) + 1)
    total = float(np.sum(curve(n)))
    if abs(total - 1) <= SUM_TOLERANCE:
        return
    reasons = []
    amp = float(np.max(Pd) / np.max(P0)) if np.max(P0) > 0 else 1.0
    if curve.normalise == "static" and amp > 1.05:
        reasons.append(f"the forces are divided by the static wheel load while the wheel–rail "
                       f"force reaches {amp:.2f} × it (normalise='dynamic' divides by the "
                       "dynamic one)")
    if curve.method == "bogie-half":
        reasons.append("'bogie-half' assigns each fastening's force to the nearer wheel of a "
                       "bogie, which a support periodic over several fastenings (slab "
                       "segments) or a far-reaching influence line can tilt")
    curve.info.setdefault("warnings", []).append(
        f"the curve's shares sum to {total:.3f} over the fastenings, not 1 (± "
        f"{SUM_TOLERANCE:g}): " + ("; ".join(reasons) if reasons else "the cause is not "
                                   "known: check the result"))


#: Half-extent of the deconvolution grid in x = D/a: g is taken as zero beyond it (the
#: static influence line of the paper's track is below 0.2 % of the load beyond 6a).
DECONVOLUTION_EXTENT = 8.0


def _deconvolve(F, D, load, a, fid, grid, x_max, normalise):
    """Least squares for g on a hat-function grid: F_i(t) = Σ_j load_j(t) g(D_ij(t)).

    g is solved on ±max(x_max, DECONVOLUTION_EXTENT) and reported on ``grid``. The pooled
    points are, for each sample, g at the nearest wheel's x plus the sample's residual
    divided by that wheel's load (so their scatter shows what g does not explain).
    """
    T, nf, nw = D.shape
    h = grid[1] - grid[0]
    ext = max(x_max, DECONVOLUTION_EXTENT)
    xg = np.round(np.arange(-ext, ext + 0.5 * h, h), 12)
    ng = xg.size
    X = D / a
    r_index = np.arange(T * nf).reshape(T, nf)
    rows, cols, vals = [], [], []
    for j in range(nw):
        xj = X[:, :, j]
        t_idx, f_idx = np.nonzero((xj >= xg[0]) & (xj < xg[-1]))
        u = (xj[t_idx, f_idx] - xg[0]) / h
        k = np.clip(np.floor(u).astype(int), 0, ng - 2)
        w = u - k
        L = load[t_idx, j]
        r = r_index[t_idx, f_idx]
        rows += [r, r]
        cols += [k, k + 1]
        vals += [L * (1 - w), L * w]
    A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(T * nf, ng))
    b = F.reshape(-1)
    used = np.flatnonzero(A.getnnz(axis=1) > 0)
    A, b = A[used], b[used]
    covered = np.asarray(A.getnnz(axis=0) > 0)
    if covered.sum() < 3:
        raise ValueError("extract_lsr: 'deconvolve' has too few samples on the x grid")
    Ac = A[:, covered]
    sol = lsqr(Ac, b, atol=1e-14, btol=1e-14, iter_lim=50 * ng)
    g = np.zeros(ng)
    g[covered] = sol[0]
    resid = b - Ac @ sol[0]
    Xr = X.reshape(T * nf, nw)[used]
    jn = np.argmin(np.abs(Xr), axis=1)
    xn = Xr[np.arange(used.size), jn]
    ln = np.repeat(load[:, None, :], nf, axis=1).reshape(T * nf, nw)[used, jn]
    keep = np.abs(xn) <= x_max
    x = xn[keep]
    y = np.interp(x, xg, g) + resid[keep] / ln[keep]
    fsel = fid[used % nf][keep]
    mean = np.interp(grid, xg, g)
    lo, hi = mean.copy(), mean.copy()
    cell = np.clip(np.rint((x - grid[0]) / h).astype(int), 0, grid.size - 1)
    for k in range(grid.size):  # 5–95 % of the pooled points in each grid cell
        vk = y[cell == k]
        if vk.size >= 5:
            lo[k], hi[k] = np.percentile(vk, [5, 95])
    mirrored = np.interp(-xg, xg, g)
    norm = np.linalg.norm(g)
    asym = float(np.linalg.norm(g - mirrored) / norm) if norm > 0 else float("nan")
    return LSRCurve("deconvolve", normalise, a, x, y, fsel, grid, mean, lo, hi,
                    _fit(grid, mean, x_max), x_max, asymmetry=asym,
                    peak_offset=float(xg[int(np.argmax(g))]),
                    info={"lsqr_iterations": int(sol[2]),
                          "residual_rms_N": float(np.sqrt(np.mean(resid**2))),
                          "grid_extent": ext})


def lsr_of_result(path, method: str = "bogie-half", normalise: str = "static",
                  x_max: float = 3.0) -> LSRCurve:
    """:func:`extract_lsr` of the simulation result at ``path``, opened and checked
    (:func:`railseat.result_checks.check_simulation_result`); ``x_max`` must be 0.5…20
    fastening spacings."""
    from railseat.errors import InputError
    from railseat.io import open_result
    from railseat.result_checks import check_simulation_result

    if not 0.5 <= x_max <= 20:
        raise InputError(f"--x-max {x_max:g} must be in 0.5…20 fastening spacings")
    ds = open_result(path)
    check_simulation_result(ds, str(path))
    return extract_lsr(ds, method=method, normalise=normalise, x_max=x_max)
