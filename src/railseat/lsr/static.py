"""The static loading method: fastening reactions under static point loads.

A static load P at position s on the rail; the reaction R_i of every fastening divided by
P is the static LSR γ_i(s). Sweeping s over one or more spans gives the complete static
curve γ(D), D = x_load − x_fastening (Liu et al. 2021 §2.1, Figs. 1, 2 and 4).
Several loads (a bogie) superpose linearly; :func:`static_reactions` solves them directly.

Positions are measured from the **central fastening** of a model long enough that its
ends do not matter (default 60 bays, load region in the middle).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from railseat.params import Track
from railseat.track import TrackModel, build_track

__all__ = ["StaticLSR", "WorstPosition", "load_cases", "static_curve", "static_lsr",
           "static_reactions", "static_worst_position"]


def _model(track: Track | TrackModel, **build) -> TrackModel:
    return track if isinstance(track, TrackModel) else build_track(track, **build)


@dataclass(frozen=True)
class StaticLSR:
    """Static LSRs: ``ratio[j, i]`` = R_i / P for a load at ``positions[j]``.

    Attributes
    ----------
    positions : numpy.ndarray
        Load positions relative to the central fastening [m].
    fastening_offsets : numpy.ndarray
        Fastening positions relative to the central fastening [m].
    ratio : numpy.ndarray
        (n_positions, n_fastenings) LSR [-] (fraction of the load).
    spacing : float
        Fastening spacing a [m].
    """

    positions: np.ndarray
    fastening_offsets: np.ndarray
    ratio: np.ndarray
    spacing: float

    def shares(self, j: int = 0, threshold: float = 0.0) -> dict[int, float]:
        """Fastening index (relative to the centre) → LSR for load position j."""
        n = np.rint(self.fastening_offsets / self.spacing).astype(int)
        r = self.ratio[j]
        return {int(k): float(v) for k, v in zip(n, r, strict=True) if abs(v) > threshold}

    def sharing_count(self, j: int = 0, level: float = 0.01) -> int:
        """Number of fastenings that carry more than ``level`` of the load (default 1 %)."""
        return int(np.count_nonzero(self.ratio[j] > level))

    def total(self) -> np.ndarray:
        """Σ_i R_i / P for every position (1 on a rigid base: equilibrium)."""
        return self.ratio.sum(axis=1)

    def curve(self) -> tuple[np.ndarray, np.ndarray]:
        """Static LSR curve of the central fastening: (D [m], γ(D) [-]), D = x_load − x_f."""
        i0 = int(np.argmin(np.abs(self.fastening_offsets)))
        return self.positions.copy(), self.ratio[:, i0].copy()


def static_lsr(track: Track | TrackModel, positions, **build) -> StaticLSR:
    """Static LSR of every fastening for a unit load at each position.

    Parameters
    ----------
    track : Track or TrackModel
        Parameter set (a model is built with ``build`` options) or an assembled model.
    positions : array_like
        Load positions relative to the central fastening [m]: numbers (SI) or strings with
        a unit (``"300 mm"``).
    **build
        Options of :func:`railseat.track.build_track` (``n_bays``, ``elements_per_bay``,
        ``rail_model``).
    """
    from railseat.units import to_si

    model = _model(track, **build)
    if isinstance(positions, str | int | float):
        positions = [positions]
    positions = np.atleast_1d(np.asarray(  # the units rule: "0.3 m", "300 mm" or bare SI
        [to_si(p, "length", name="positions") if isinstance(p, str) else p
         for p in np.asarray(positions, dtype=object).ravel()], dtype=float))
    if not np.all(np.isfinite(positions)):
        raise ValueError("static_lsr: positions must be finite numbers [m]")
    centre = model.fastening_x[model.n_bays // 2]
    half = 0.5 * model.length
    if np.any(np.abs(positions) > half - 6 * model.spacing):
        raise ValueError(
            f"static_lsr: positions up to {np.abs(positions).max():g} m from the centre; this "
            f"model ({model.n_bays} bays) allows ±{half - 6 * model.spacing:g} m — "
            "pass a larger n_bays"
        )
    F = model.unit_load_matrix(centre + positions).toarray()
    U = model.solve_static(F)
    R = model.fastening_forces(U)  # (n_f, n_pos)
    return StaticLSR(positions=positions, fastening_offsets=model.fastening_x - centre,
                     ratio=R.T, spacing=model.spacing)


def load_cases(track: Track, extra_positions=()) -> tuple[list[str], StaticLSR, list[dict]]:
    """The static loading method's cases of ``railseat static``: a load above a fastening,
    at mid-span and at each of ``extra_positions`` [m from a fastening, at most 10
    spacings]. Returns their labels, the :class:`StaticLSR` and one row each (label,
    position, shares above 1e-4, fastenings carrying > 1 %, the sum of the shares)."""
    from railseat.errors import InputError

    a = track.fastening.spacing
    extra = [float(p) for p in extra_positions]
    for p in extra:
        if abs(p) > 10 * a:
            raise InputError(f"--position {p:g} m is more than 10 fastening spacings "
                             f"({10 * a:g} m) from the fastening")
    positions = [0.0, a / 2] + extra
    res = static_lsr(track, positions)
    labels = ["above a fastening", "mid-span"] + [f"D = {p:g} m" for p in positions[2:]]
    rows = [{"load_position": lab, "position_m": positions[j],
             "shares": res.shares(j, threshold=1e-4),
             "fastenings_over_1_percent": res.sharing_count(j, 0.01),
             "sum": float(res.total()[j])} for j, lab in enumerate(labels)]
    return labels, res, rows


def static_curve(track: Track | TrackModel, d_max: float | None = None,
                 points_per_span: int = 40, **build) -> tuple[np.ndarray, np.ndarray]:
    """The complete static LSR curve γ(D) for |D| ≤ d_max (default 3a).

    Returns (D [m], γ [-]) for the central fastening.
    """
    model = _model(track, **build)
    a = model.spacing
    d_max = 3 * a if d_max is None else float(d_max)
    n = int(round(2 * d_max / a * points_per_span)) + 1
    return static_lsr(model, np.linspace(-d_max, d_max, n)).curve()


def static_reactions(track: Track | TrackModel, positions, loads, **build) -> np.ndarray:
    """Fastening reactions [N] under several simultaneous loads (direct solution).

    ``positions`` [m] relative to the central fastening, ``loads`` [N]; returns the
    reaction of every fastening (offsets as in :class:`StaticLSR`).
    """
    model = _model(track, **build)
    centre = model.fastening_x[model.n_bays // 2]
    F = model.load_vector(centre + np.asarray(positions, float), loads)
    return model.fastening_forces(model.solve_static(F))


@dataclass(frozen=True)
class WorstPosition:
    """The largest static LSR over every load position on one period of the support.

    Attributes
    ----------
    lsr : float
        Largest R_i / P over load positions and fastenings [-].
    load_position : float
        Load position that gives it, from the fastening that carries it [m].
    fastening_class : int
        Position of that fastening on its period, 0-based (on a floating slab: 0 is the
        first fastening of a segment, next to a joint); 0 on a track of period 1.
    period_bays : int
        Fastening bays per period of the support (1; a slab segment's fastenings).
    over_fastening_lsr : float
        The LSR of the fastening under a load directly above it, largest over the classes
        (what "a load over a fastening" gives when the class is chosen well) [-].
    """

    lsr: float
    load_position: float
    fastening_class: int
    period_bays: int
    over_fastening_lsr: float

    def describe(self) -> str:
        """One line: where the load and the fastening are."""
        if self.period_bays == 1:
            where = "load over a fastening" if abs(self.load_position) < 1e-9 else \
                f"load {self.load_position:+.3f} m from the fastening"
            return f"{where} (every fastening alike: the support has period 1)"
        where = "the load right above it" if abs(self.load_position) < 1e-9 else \
            f"the load {self.load_position:+.3f} m from it"
        return (f"worst of {self.period_bays} fastening positions on a segment: fastening "
                f"{self.fastening_class + 1} of {self.period_bays} (1 = next to a joint), "
                f"{where}")


def static_worst_position(track: Track | TrackModel, points_per_spacing: int = 8,
                          **build) -> WorstPosition:
    """The static LSR at its worst load position over one period of the support.

    On a support that repeats every fastening (trackbed, sleepers, rigid) every fastening
    is alike and the worst position is a load right above one. On a support periodic over
    several fastenings (floating slab segments with joints) the share depends on where the
    fastening sits on its segment: a load is swept over one whole period, at
    ``points_per_spacing`` positions a spacing (and exactly above every fastening), and
    the largest reaction of any fastening is taken.
    """
    model = _model(track, **build)
    a, period = model.spacing, int(model.period_bays)
    n = max(1, int(points_per_spacing)) * period
    positions = a * period * np.arange(n) / n  # fastening positions included (k·a)
    s = static_lsr(model, positions)
    j, i = np.unravel_index(int(np.argmax(s.ratio)), s.ratio.shape)
    centre = model.n_bays // 2
    index = centre + np.rint(s.fastening_offsets / a).astype(int)
    cls = index % period
    over = 0.0
    for k in range(period):  # a load exactly above fastening centre + k
        jk = int(np.argmin(np.abs(positions - k * a)))
        ik = int(np.argmin(np.abs(s.fastening_offsets - k * a)))
        over = max(over, float(s.ratio[jk, ik]))
    return WorstPosition(lsr=float(s.ratio[j, i]),
                         load_position=float(positions[j] - s.fastening_offsets[i]),
                         fastening_class=int(cls[i]), period_bays=period,
                         over_fastening_lsr=over)
