"""Sweeps: the LSR (A, B, peak LSR) and the maximum rail seat load against one or two
factors, from simulations (through the study runner: parallel, resumable, dask) or from a
prediction model.

A range is written ``NAME=FROM..TO`` with units (``"fastening_stiffness=20 MN/m..60 MN/m"``);
NAME is a study parameter (:data:`railseat.study.parameters.PARAMETERS`) or, for a
prediction model, one of its factors. Two ranges give a grid.
"""

from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from railseat.errors import InputError
from railseat.study import parameters as P
from railseat.units import QUANTITIES, UNITS, quantity, to_si

__all__ = ["Sweep", "SweepRange", "model_sweep", "parse_range", "save_sweep", "simulation_sweep",
           "sweep_model", "sweep_simulations"]

@dataclass(frozen=True)
class SweepRange:
    """A factor swept over ``values`` [SI]."""

    name: str
    values: tuple[float, ...]

    @property
    def display_unit(self) -> str:
        q = QUANTITIES.get(P.quantity_name(self.name)) if self.name in P.PARAMETERS \
            else QUANTITIES.get(self.name)
        return q.display if q is not None else P.PARAMETERS.get(self.name, ("",))[0]

    @property
    def scale(self) -> float:
        """SI value of one display unit."""
        u = self.display_unit
        return UNITS[u][0] if u in UNITS else 1.0

    def display(self) -> np.ndarray:
        """The values in the display unit (MN/m for a stiffness, km/h for a speed …)."""
        return np.asarray(self.values) / self.scale


def parse_range(text: str, points: int, what: str = "sweep") -> SweepRange:
    """``"fastening_stiffness=20 MN/m..60 MN/m"`` and a number of points → a SweepRange.

    ``what`` names the option in error messages (``sweep``, ``--range``)."""
    if "=" not in text or ".." not in text:
        raise InputError(f"{what} range {text!r}: write NAME=FROM..TO, e.g. "
                         "'fastening_stiffness=20 MN/m..60 MN/m'")
    name, rng = (s.strip() for s in text.split("=", 1))
    lo_s, hi_s = (s.strip() for s in rng.split("..", 1))
    if name not in P.PARAMETERS:
        raise InputError(f"{what}: unknown parameter {name!r}; known: {sorted(P.PARAMETERS)}")
    if not 2 <= points <= 200:
        raise InputError(f"{what}: --points {points} must be 2…200")
    dim = UNITS[P.PARAMETERS[name][0]][1]
    if name == "speed":  # on the command line a bare speed is refused (m/s or km/h?)
        for v in (lo_s, hi_s):
            try:
                x = float(v)
            except ValueError:
                continue
            raise InputError(f"{what} speed {v}: give the speed with its unit — '{v} km/h' "
                             f"({x / 3.6:.4g} m/s) or '{v} m/s' ({x * 3.6:.4g} km/h)?")
    qname = P.quantity_name(name) if name != "axle_load" else name
    if qname in QUANTITIES:
        lo, hi = quantity(qname, lo_s, label=name), quantity(qname, hi_s, label=name)
    else:
        lo, hi = to_si(lo_s, dim, name=name), to_si(hi_s, dim, name=name)
    if not hi > lo:
        raise InputError(f"{what} {name}: need FROM < TO, got {lo_s} .. {hi_s}")
    return SweepRange(name, tuple(np.linspace(lo, hi, points)))


def _grid(ranges) -> list[dict]:
    if not 1 <= len(ranges) <= 2:
        raise InputError("sweep: give one or two ranges")
    if len({r.name for r in ranges}) != len(ranges):
        raise InputError("sweep: the two ranges must be of different parameters")
    return [dict(zip([r.name for r in ranges], vals, strict=True))
            for vals in itertools.product(*(r.values for r in ranges))]


def sweep_model(model, ranges, axle_load="14.8 t", dynamic_factor: float = 1.0,
                fixed: dict | None = None, extrapolate: bool = False) -> pd.DataFrame:
    """A, B, peak LSR and maximum rail seat load from a prediction model over the grid.

    Factors of the model not swept take ``fixed`` (SI or with units). Points outside the
    model's domain are refused (:class:`~railseat.prediction.ModelDomainError`) unless
    ``extrapolate``: then they are kept, flagged ``in_domain = False`` and warned about
    once — and a point where the model gives an LSR above 100 % or B ≤ 0 is refused.
    """
    from railseat.study.regression import DomainWarning

    names = [f.name for f in model.factors]
    for r in ranges:
        if r.name not in names:
            raise InputError(f"sweep: the prediction model has the factors {names}; it "
                             f"cannot sweep {r.name!r}")
    fixed = dict(fixed or {})
    rows = []
    for point in _grid(ranges):
        vals = {**fixed, **point}
        missing = [n for n in names if n not in vals]
        if missing:
            raise InputError(f"sweep: give a value for the model's factor(s) {missing}")
        inside = all(f.lower - 1e-9 <= vals[f.name] / f.si_per_unit <= f.upper + 1e-9
                     for f in model.factors)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DomainWarning)
            p = model.predict(**{n: vals[n] for n in names}, axle_load=axle_load,
                              dynamic_factor=dynamic_factor, extrapolate=extrapolate)
        rows.append({**{f"{n}_SI": vals[n] for n in point}, "A": float(p.A),
                     "B": float(p.B), "peak_lsr_percent": 100 * float(p.peak_lsr),
                     "max_rail_seat_load_N": float(p.max_rail_seat_load),
                     "in_domain": inside})
    df = pd.DataFrame(rows)
    if not df["in_domain"].all():
        warnings.warn(f"sweep: {int((~df['in_domain']).sum())} of {len(df)} points lie outside "
                      "the prediction model's domain "
                      + ", ".join(f"{f.name} {f.lower:g}…{f.upper:g} {f.unit}"
                                  for f in model.factors) + ": extrapolated",
                      DomainWarning, stacklevel=2)
    return df


def sweep_simulations(base, ranges, outdir: str | Path, method: str = "bogie-half",
                      **runner) -> pd.DataFrame:
    """A, B, peak LSR and the simulated peak rail seat load over the grid, one simulation
    per point, through the study runner (``runner``: kind, workers, scheduler, progress).

    A failed run keeps its row with ``status = "failed"`` and no values; the failures are in
    ``df.attrs["failures"]`` (label → reason) so that the caller writes the table, then
    reports them."""
    from railseat.study.runner import RunSpec, run_study

    specs, points = [], _grid(ranges)
    for k, point in enumerate(points):
        cfg = base
        for n, v in point.items():
            cfg = P.apply(cfg, n, v)
        specs.append(RunSpec(f"point{k + 1}", cfg))
    res = run_study(specs, outdir, method=method, **runner)
    rows = []
    for s, point in zip(specs, points, strict=True):
        rec = res.records[s.label]
        row = {**{f"{n}_SI": v for n, v in point.items()}, "status": rec.get("status")}
        if rec.get("status") == "done":
            r = rec["result"]
            row.update({"A": r["fit_A"], "B": r["fit_B"],
                        "peak_lsr_percent": 100 * r["peak_lsr_mean_curve"],
                        "max_rail_seat_load_N": r["peak_fastening_force_N"],
                        "static_wheel_load_N": r["static_wheel_load_N"]})
        rows.append(row)
    df = pd.DataFrame(rows)
    for col in ("A", "B", "peak_lsr_percent", "max_rail_seat_load_N", "static_wheel_load_N"):
        if col not in df:  # every run failed: the columns stay, empty
            df[col] = np.nan
    df.attrs["failures"] = res.failures()
    return df


def sweep_figure(df: pd.DataFrame, ranges, title: str):
    """Peak LSR, A, B and maximum rail seat load against the first factor (a line per value
    of the second)."""
    from railseat.plots import _plt

    plt = _plt()
    r1 = ranges[0]
    x = df[f"{r1.name}_SI"].to_numpy() / r1.scale
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    groups = [(None, np.ones(len(df), bool))]
    if len(ranges) == 2:
        r2 = ranges[1]
        col = df[f"{r2.name}_SI"].to_numpy()
        groups = [(f"{r2.name} = {v / r2.scale:.4g} {r2.display_unit}", np.isclose(col, v))
                  for v in r2.values]
    for ax, key, lab in zip(axes.ravel(), ("peak_lsr_percent", "A", "B",
                                           "max_rail_seat_load_N"),
                            ("peak LSR [% of wheel load]", "A [-]", "B [-]",
                             "max rail seat load [kN]"), strict=True):
        out = ~df["in_domain"].to_numpy(bool) if "in_domain" in df else np.zeros(len(df), bool)
        for glab, m in groups:
            y = df.loc[m, key].to_numpy(float)
            y = y / 1e3 if key == "max_rail_seat_load_N" else y
            line, = ax.plot(x[m], y, "o-", ms=3, label=glab)
            if out[m].any():
                ax.plot(x[m][out[m]], y[out[m]], "o", ms=7, mfc="none",
                        color=line.get_color(),
                        label="outside the model's domain" if key == "A" else None)
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel(f"{r1.name} [{r1.display_unit}]")
    if len(ranges) == 2:
        axes[0, 0].legend(fontsize=7)
    if "in_domain" in df and not df["in_domain"].all():
        axes[0, 1].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


#: The files :func:`save_sweep` writes, in its folder.
SWEEP_FILES = ("sweep.csv", "sweep.json", "sweep.png")


def save_sweep(df: pd.DataFrame, ranges, title: str, outdir: str | Path) -> list[Path]:
    """Write a sweep's table (``sweep.csv``, ``sweep.json``: one record a point) and its
    figure (``sweep.png``, :func:`sweep_figure`) into ``outdir``, atomically."""
    from railseat import plots
    from railseat.io import atomic_write_text

    outdir = Path(outdir)
    csv, js, png = (outdir / n for n in SWEEP_FILES)
    atomic_write_text(csv, df.to_csv(index=False))
    atomic_write_text(js, df.to_json(orient="records", indent=1))
    plots.save(sweep_figure(df, ranges, title), png)
    return [csv, js, png]


@dataclass(frozen=True, eq=False)
class Sweep:
    """A sweep's ``table`` (one row a point: :func:`sweep_model` or
    :func:`sweep_simulations`), its ``ranges`` and the ``title`` saying what was swept."""

    table: pd.DataFrame
    ranges: tuple
    title: str

    @property
    def failures(self) -> dict:
        """Label → reason of each failed point (simulated sweeps)."""
        return dict(self.table.attrs.get("failures") or {})

    def to_frame(self) -> pd.DataFrame:
        return self.table

    def save(self, directory: str | Path) -> list[Path]:
        """``sweep.csv``, ``sweep.json`` and ``sweep.png`` (:func:`save_sweep`)."""
        return save_sweep(self.table, self.ranges, self.title, directory)


def model_sweep(model, name: str, ranges, axle_load="14.8 t", dynamic_factor: float = 1.0,
                extrapolate: bool = False) -> Sweep:
    """:func:`sweep_model` of ``model`` (called ``name``), the factors not swept at their
    values on the model's own track (:meth:`~railseat.prediction.PredictionModel.
    factor_values`)."""
    fixed = model.factor_values({}, None)
    df = sweep_model(model, ranges, axle_load, dynamic_factor, fixed, extrapolate=extrapolate)
    return Sweep(df, tuple(ranges), f"prediction model {name}, axle load {axle_load}, "
                                    f"dynamic factor {dynamic_factor:g}")


def simulation_sweep(base, ranges, outdir: str | Path, **runner) -> Sweep:
    """:func:`sweep_simulations` of the base run (its runs in ``outdir``)."""
    df = sweep_simulations(base, ranges, outdir, **runner)
    return Sweep(df, tuple(ranges), f"simulated: {base.vehicle} at {base.speed * 3.6:.0f} "
                                    f"km/h on {base.track}")
