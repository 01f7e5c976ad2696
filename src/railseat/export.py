"""Exports for downstream models: force histories as tables, and their spectra.

From a simulation result (``railseat simulate``: rail seat load = ``fastening_force``,
``wheel_rail_force``) or a rail seat load history (``railseat rsl``: ``rail_seat_load``).
Column names carry the fastening (or wheel), its position and the unit, e.g.
``fastening_12_x7.200m_N``; the spectra are the one-sided PSD [N²/Hz] and the
one-third-octave band levels (RMS [N] and dB re 1 N) of :mod:`railseat.spectra`, the forms a
2.5D FE/BE tunnel model takes as input.

What a rail seat load history's wheel loads were (its ``wheel_loads`` attribute, e.g.
"dynamic: simulated wheel–rail forces (…)" or "static: half the axle load of every axle")
goes with every export of it: the netCDF files carry the attribute, the CSV tables end with
a text column ``wheel_loads`` holding it in every row (:func:`with_wheel_loads`): a CSV
reader keeps working (``pandas.read_csv(f, index_col=0, comment="#")``; drop the column for
the numbers alone).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import xarray as xr

from railseat.errors import InputError
from railseat.spectra import psd, third_octave_bands

__all__ = ["QUANTITIES", "WHEEL_LOADS_COLUMN", "Export", "export_result", "history_table",
           "open_checked", "select", "spectra", "with_wheel_loads"]

#: The text column of a CSV table from a rail seat load history that says which wheel loads
#: it was computed with.
WHEEL_LOADS_COLUMN = "wheel_loads"


def with_wheel_loads(df: pd.DataFrame, statement: str | None) -> pd.DataFrame:
    """``df`` with a last text column :data:`WHEEL_LOADS_COLUMN` holding ``statement`` in
    every row (``df`` itself where there is none). A "#" in it is written "%23", so that
    ``pandas.read_csv(..., comment="#")`` reads the whole row."""
    if statement is None:
        return df
    return df.assign(**{WHEEL_LOADS_COLUMN: str(statement).replace("#", "%23")})

#: Exportable histories: name → (dimension of its channels, long name).
QUANTITIES = {
    "fastening_force": ("fastening", "rail seat load (fastening force, compression +)"),
    "rail_seat_load": ("fastening", "rail seat load from the LSR curve"),
    "wheel_rail_force": ("wheel", "wheel-rail contact force"),
}


def select(ds: xr.Dataset, quantity: str | None = None,
           channels: list[int] | None = None, zone: list[int] | None = None,
           at: list[float] | None = None) -> xr.DataArray:
    """The history to export: ``quantity`` (default: the result's rail seat load) for the
    chosen fastenings / wheels (default: the measured fastenings, or all).

    A fastening is chosen by one of: ``channels``, its index along the model (the result's
    ``fastening`` coordinate, e.g. 249…258); ``zone``, its place in the measured zone (0 the
    first measured fastening); ``at``, its position [m] (the nearest fastening, which must
    lie within half a spacing)."""
    given = [n for n, v in (("channels", channels), ("zone", zone), ("at", at)) if v]
    if len(given) > 1:
        raise InputError(f"export: choose fastenings one way, not by {' and '.join(given)}")
    if quantity is None:
        quantity = "fastening_force" if "fastening_force" in ds else "rail_seat_load"
    if quantity not in QUANTITIES:
        raise InputError(f"export: quantity must be one of {sorted(QUANTITIES)}, got "
                         f"{quantity!r}")
    if quantity not in ds:
        have = [q for q in QUANTITIES if q in ds]
        raise InputError(f"export: this result has no {quantity!r}; it has {have}")
    if zone or at:
        if QUANTITIES[quantity][0] != "fastening":
            raise InputError(f"export: --zone-index and --at choose fastenings; {quantity} "
                             "is a history of the wheels (choose them with --wheel)")
        channels = _fastenings_by_zone(ds, zone) if zone else _fastenings_at(ds, at)
    da = ds[quantity]
    dim = QUANTITIES[quantity][0]
    if channels:
        known = da[dim].values.tolist()
        bad = [c for c in channels if c not in known]
        if bad:
            raise InputError(f"export: {dim} {bad} not in this result; it has {dim}s "
                             f"{known[0]}…{known[-1]}")
        da = da.sel({dim: channels})
    elif dim == "fastening" and "in_zone" in ds:
        da = da.where(ds.in_zone, drop=True)
    if "wheel_loads" in ds.attrs:  # a rail seat load history says which wheel loads
        da = da.assign_attrs(wheel_loads=str(ds.attrs["wheel_loads"]))
    return da


def _fastenings_by_zone(ds: xr.Dataset, zone: list[int]) -> list[int]:
    """The fastening indices of places ``zone`` in the measured zone (0 the first)."""
    ids = ds.fastening.values
    measured = ids[ds.in_zone.values] if "in_zone" in ds else ids
    bad = [k for k in zone if not 0 <= k < measured.size]
    if bad:
        raise InputError(f"export: --zone-index {bad}: the measured zone has "
                         f"{measured.size} fastenings (0…{measured.size - 1})")
    return [int(measured[k]) for k in zone]


def _fastenings_at(ds: xr.Dataset, at: list[float]) -> list[int]:
    """The fastening nearest each position of ``at`` [m], which must lie within half a
    spacing of it."""
    ids, x = ds.fastening.values, ds.fastening_x.values
    a = ds.attrs.get("fastening_spacing")
    a = float(a) if a is not None else float(np.min(np.diff(x))) if x.size > 1 else np.inf
    out = []
    for pos in at:
        j = int(np.argmin(np.abs(x - pos)))
        if abs(x[j] - pos) > a / 2 + 1e-9:
            raise InputError(f"export: --at {pos:g} m: no fastening of this result within "
                             f"half a spacing (they lie at {x.min():g}…{x.max():g} m)")
        out.append(int(ids[j]))
    return out


def _names(da: xr.DataArray) -> list[str]:
    dim = da.dims[1]
    if dim == "fastening":
        x = da["fastening_x"].values
        return [f"fastening_{int(i)}_x{xx:.3f}m_N" for i, xx in
                zip(da.fastening.values, x, strict=True)]
    off = da["wheel_offset"].values
    return [f"wheel_{int(i)}_offset{o:.3f}m_N" for i, o in
            zip(da.wheel.values, off, strict=True)]


def history_table(da: xr.DataArray) -> pd.DataFrame:
    """One row per time step (index ``time_s``), one column per channel (unit in the name);
    from a rail seat load history, a last column ``wheel_loads`` (:func:`with_wheel_loads`)."""
    df = pd.DataFrame(np.asarray(da.values, float), index=np.asarray(da.time.values, float),
                      columns=_names(da))
    df.index.name = "time_s"
    return with_wheel_loads(df, da.attrs.get("wheel_loads"))


def spectra(da: xr.DataArray, segment_s: float | None = None, f_min: float = 1.0
            ) -> tuple[pd.DataFrame, pd.DataFrame, xr.Dataset]:
    """PSD and one-third-octave band levels of each channel.

    Returns (psd table, band table, netCDF-ready dataset with CF-style attributes); from a
    rail seat load history, the tables end with the column ``wheel_loads`` and the dataset
    has the attribute (:func:`with_wheel_loads`)."""
    names = _names(da)
    x = np.asarray(da.values, float).T  # (channel, time)
    f, S = psd(da.time.values, x, segment_s=segment_s)
    centres, rms = third_octave_bands(f, S, f_min=f_min)
    p = pd.DataFrame(S.T, index=f, columns=[n.removesuffix("_N") + "_psd_N2_per_Hz"
                                            for n in names])
    p.index.name = "frequency_Hz"
    p = with_wheel_loads(p, da.attrs.get("wheel_loads"))
    with np.errstate(divide="ignore"):
        db = 20 * np.log10(rms)
    b = pd.DataFrame(np.vstack([rms, db]).T, index=centres,
                     columns=[n.removesuffix("_N") + "_rms_N" for n in names]
                     + [n.removesuffix("_N") + "_level_dB_re_1N" for n in names])
    b.index.name = "band_centre_Hz"
    b = with_wheel_loads(b, da.attrs.get("wheel_loads"))
    dim = da.dims[1]
    ds = xr.Dataset(
        {"psd": (("frequency", dim), S.T, {"units": "N2 Hz-1",
                                           "long_name": f"one-sided PSD of the {da.name}"}),
         "band_rms": (("band", dim), rms.T, {"units": "N", "long_name": "RMS in the "
                                             "one-third-octave band"}),
         "band_level": (("band", dim), db.T, {"units": "dB re 1 N", "long_name":
                                              "one-third-octave band level"})},
        coords={"frequency": ("frequency", f, {"units": "Hz", "long_name": "frequency"}),
                "band": ("band", centres, {"units": "Hz", "long_name": "band centre "
                                           "frequency (IEC 61260-1 base 10)"}),
                dim: (dim, da[dim].values)},
        attrs={"title": f"railseat spectra of {da.name}", "Conventions": "CF-1.8",
               "method": "periodogram of the whole record, rectangular window" if segment_s
               is None else f"Welch, Hann window, {segment_s:g} s segments, 50 % overlap",
               "mean_removed": 1,
               "resolution_Hz": float(f[1] - f[0])})
    statement = da.attrs.get("wheel_loads")
    if statement is not None:
        ds.attrs["wheel_loads"] = str(statement)
    return p, b, ds


def open_checked(path, what: str = "result") -> xr.Dataset:
    """A simulation result or a rail seat load history from ``path``, refused where it is
    not one of the two or its samples are not sound
    (:mod:`railseat.result_checks`)."""
    from railseat.io import RESULT_TITLE, RSL_TITLE, open_result
    from railseat.result_checks import check_rsl_result, check_simulation_result

    ds = open_result(path, what, kinds=(RESULT_TITLE, RSL_TITLE))
    if ds.attrs.get("title") == RESULT_TITLE:
        check_simulation_result(ds, str(path))
    else:
        check_rsl_result(ds, str(path))
    return ds


@dataclass(frozen=True, eq=False)
class Export:
    """The histories chosen from a result (:func:`export_result`) and, where asked for,
    their spectra: ``history`` (time × channel), ``psd`` and ``bands`` tables and the
    ``spectra_dataset`` (netCDF-ready), ``source`` the result's path."""

    history: xr.DataArray
    source: str
    psd: pd.DataFrame | None = None
    bands: pd.DataFrame | None = None
    spectra_dataset: xr.Dataset | None = None

    def to_frame(self) -> pd.DataFrame:
        """The histories as a table (:func:`history_table`)."""
        return history_table(self.history)

    def summary(self, files=()) -> dict:
        """The export's figures as plain data, with the ``files`` written."""
        da = self.history
        out = {"result": self.source, "quantity": da.name, "channels": int(da.shape[1]),
               "samples": int(da.shape[0]), "duration_s": float(da.time[-1] - da.time[0]),
               "max_N": float(da.max())}
        if self.psd is not None:
            out["psd_resolution_Hz"] = float(self.psd.index[1] - self.psd.index[0])
        out["files"] = [str(f) for f in files]
        return out

    def save(self, output=None, psd=None, bands=None) -> list:
        """Write, atomically, the histories (``output``, CSV), the PSD (``psd``) and the
        band levels (``bands``), each as ``.csv`` or netCDF by its suffix; returns the
        files written."""
        from pathlib import Path

        from railseat.io import atomic_write_text, write_netcdf

        written = []
        if output is not None:
            atomic_write_text(output, self.to_frame().to_csv())
            written.append(output)
        for path, table, var in ((psd, self.psd, ["psd"]),
                                 (bands, self.bands, ["band_rms", "band_level"])):
            if path is None:
                continue
            if table is None:
                raise InputError(f"{path}: the export was made without its spectra")
            if Path(path).suffix.lower() == ".csv":
                atomic_write_text(path, table.to_csv())
            else:
                write_netcdf(self.spectra_dataset[var], path)
            written.append(path)
        return written


def export_result(path, quantity: str | None = None, channels=None, zone_index=None,
                  at=None, with_spectra: bool = False, segment_s: float | None = None
                  ) -> Export:
    """The histories of a simulation result or a rail seat load history at ``path``
    (:func:`open_checked`, chosen by :func:`select`: ``quantity``, ``channels``,
    ``zone_index``, ``at`` [m]) and, ``with_spectra``, their PSD and band levels
    (:func:`spectra`, Welch segments of ``segment_s``)."""
    da = select(open_checked(path), quantity, channels, zone_index, at)
    if not with_spectra:
        return Export(da, str(path))
    p, b, sds = spectra(da, segment_s=segment_s)
    return Export(da, str(path), p, b, sds)
