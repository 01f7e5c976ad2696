"""Safe files: every writer of railseat goes through :func:`atomic_write`, every output
path through :func:`check_output`, every result file through :func:`open_result`.

Rules (README, "Reliability"): an output path is checked before any work starts (its
folder exists and is writable, the path is not a folder, a device, a socket or a link to
one, and its extension names a format railseat writes); nothing is written in place (a
temporary file in the same folder, flushed to disk, then renamed over the target), so a
failure or Ctrl-C leaves either the old file or the new one, never half of one.
"""

from __future__ import annotations

import errno
import os
import re
import stat
import sys
import threading
import uuid
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from railseat.errors import InputError, RuntimeFailure

if TYPE_CHECKING:  # numpy is imported where it is used (this module is read at start-up)
    import numpy as np

__all__ = ["RESULT_FORMAT_VERSION", "RESULT_TITLE", "RSL_TITLE", "ArrayDataset", "BandedArray",
           "atomic_write",
           "atomic_write_text", "check_distinct_outputs", "check_output", "check_output_dir",
           "jsonable", "open_result", "read_arrays", "write_netcdf"]

#: Version of the layout of railseat's netCDF results; a reader refuses other versions.
RESULT_FORMAT_VERSION = 2

#: Title attribute railseat writes into every simulation result.
RESULT_TITLE = "railseat vertical vehicle-track simulation"
#: Title of a rail seat load history (``railseat rsl``).
RSL_TITLE = "railseat rail seat load history"

_NEEDS = {
    RESULT_TITLE: {"fastening_force", "wheel_rail_force", "wheel_position",
                   "static_wheel_load"},
    RSL_TITLE: {"rail_seat_load", "wheel_position"},
}


def _refuse_special(path: Path, what: str) -> None:
    try:
        st = path.stat()
    except FileNotFoundError:
        return
    except OSError as exc:
        raise InputError(f"{what} {path}: cannot be checked ({exc.strerror or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{what} {path}: is a folder; give a file name")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{what} {path}: exists and is not a regular file (a device, pipe "
                         "or socket); railseat replaces only regular files")


def check_output(path: str | Path, suffixes: Iterable[str], what: str = "output") -> Path:
    """Check an output file path before any work: returns it as a :class:`Path`.

    Raises :class:`~railseat.errors.InputError` when the extension is not one of
    ``suffixes`` (e.g. ``(".nc", ".csv")``), the folder does not exist or is not writable,
    or the path is a folder or a special file.
    """
    p = Path(path)
    allowed = tuple(s.lower() for s in suffixes)
    if p.suffix.lower() not in allowed:
        raise InputError(f"{what} {p}: unknown format {p.suffix or '(no extension)'!r}; "
                         f"the extension must be one of {', '.join(allowed)}")
    _refuse_special(p, what)
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{what} {p}: the folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"{what} {p}: the folder {parent} is not writable")
    return p


def check_distinct_outputs(outputs: dict, inputs: dict | None = None) -> None:
    """Refuse, before any work, two outputs of one command that are the same file, or an
    output that is one of its inputs (``{option: path or None}``; paths compared
    resolved, so ``a.csv`` and ``./a.csv`` are one file)."""
    seen: dict[Path, str] = {}
    for opt, path in (inputs or {}).items():
        if path is not None:
            seen[Path(path).resolve()] = f"the input {opt}"
    for opt, path in outputs.items():
        if path is None:
            continue
        key = Path(path).resolve()
        if key in seen:
            raise InputError(f"{opt} {path} is the same file as {seen[key]}: one would replace "
                             "the other; give each output its own name")
        seen[key] = opt


def check_output_dir(path: str | Path, what: str = "output folder") -> Path:
    """An output folder: created if missing (with its parents); refused if it is a file or
    not writable."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError(f"{what} {p}: exists and is not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{what} {p}: cannot be created ({exc.strerror or exc})") from None
    if not os.access(p, os.W_OK | os.X_OK):
        raise InputError(f"{what} {p}: is not writable")
    return p


def jsonable(obj):
    """``obj`` as plain JSON data: dict keys as str, tuples and arrays as lists, numpy
    scalars as Python ones, a non-finite Python float (and one in an array) as ``None``, a
    path as its text."""
    import math

    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "tolist") and hasattr(obj, "dtype"):  # a numpy array or scalar
        # (a scalar as it is, a NaN one included: as the command line always wrote it)
        return obj.item() if obj.ndim == 0 else jsonable(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Write ``path`` through ``write(tmp)`` on a temporary file in the same folder, flush
    it to disk and rename it over ``path``. On any failure (Ctrl-C included) the temporary
    file is removed and ``path`` is untouched. A folder or special file at ``path`` is
    never replaced."""
    path = Path(path)
    _refuse_special(path, "output")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _temporary_name(path)
    try:
        write(tmp)
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        _refuse_special(path, "output")
        os.replace(tmp, path)
    except (OSError, RuntimeError) as exc:
        why = _storage_failure(exc)
        if why is None:
            raise
        raise OutputWriteFailed(f"writing {path}: {why}; nothing was replaced (free space or "
                                "raise the limit, then rerun: finished work is kept)") from None
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


class OutputWriteFailed(RuntimeFailure):
    """An output could not be written: the disk is full or a file-size limit was hit."""


#: errno of a full disk, a file-size limit, a disk quota.
_STORAGE_ERRNOS = {errno.ENOSPC: "no space left on the device",
                   errno.EFBIG: "the file-size limit of this process or file system",
                   errno.EDQUOT: "the disk quota is exceeded"}


def _storage_failure(exc: BaseException) -> str | None:
    """The storage cause of a failed write (None: another failure). h5py reports it as a
    RuntimeError whose text carries the errno."""
    if isinstance(exc, OSError) and exc.errno in _STORAGE_ERRNOS:
        return _STORAGE_ERRNOS[exc.errno]
    m = re.search(r"errno = (\d+)", str(exc)) if isinstance(exc, RuntimeError) else None
    if m and int(m.group(1)) in _STORAGE_ERRNOS:
        return _STORAGE_ERRNOS[int(m.group(1))]
    return None


def _temporary_name(path: Path) -> Path:
    """The temporary file of :func:`atomic_write` for ``path``: hidden, in the same folder,
    named by the writing process's id (see :func:`remove_stale_temporaries`)."""
    # the stem is cut to 100 characters: a file name the system allows (255 bytes) must
    # not fail for its temporary, 23 characters longer
    return path.with_name(f".{path.stem[:100]}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp"
                          f"{path.suffix}")


_TEMPORARY = re.compile(r"\..+\.(\d+)\.[0-9a-f]{8}\.tmp(\.[^.]+)?")


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # someone else's process: not ours to judge
    return True


def remove_stale_temporaries(folder: str | Path, own: bool = False) -> list[Path]:
    """Remove the temporary files of :func:`atomic_write` in ``folder`` whose writing
    process no longer runs (it was killed mid-write: SIGKILL, a crash, a power cut), and
    return them. The file each was meant to replace is whole (written by rename only);
    a temporary of a running process is left alone — but with ``own``, those of this
    process too (its writers in that folder are known to have stopped: a study's threads
    after Ctrl-C)."""
    gone = []
    me = os.getpid()
    for p in Path(folder).glob(".*.tmp*"):
        m = _TEMPORARY.fullmatch(p.name)
        if m and p.is_file() and ((own and int(m.group(1)) == me)
                                  or not _process_alive(int(m.group(1)))):
            p.unlink(missing_ok=True)
            gone.append(p)
    return gone


def atomic_write_text(path: str | Path, text: str) -> Path:
    """:func:`atomic_write` of UTF-8 text."""
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def open_result(path: str | Path, what: str = "simulation result",
                kinds: tuple[str, ...] = (RESULT_TITLE,)):
    """Open a netCDF result railseat wrote, loaded into memory (an ``xarray.Dataset``).

    Refuses, naming the file and the problem: a missing or empty file, a file that is not
    netCDF/HDF5 (or is truncated), a netCDF that railseat did not write, a result of
    another format version, and a result without the variables the readers need.
    """
    import xarray as xr

    p = Path(path)
    if not p.exists():
        raise InputError(f"{what} {p}: no such file")
    if not p.is_file():
        raise InputError(f"{what} {p}: not a regular file")
    if p.stat().st_size == 0:
        raise InputError(f"{what} {p}: the file is empty")
    with open(p, "rb") as fh:
        head = fh.read(8)
    if head != b"\x89HDF\r\n\x1a\n":
        raise InputError(f"{what} {p}: not a netCDF-4 file (railseat writes netCDF-4/HDF5)")
    try:
        with xr.open_dataset(p, engine="h5netcdf") as ds:
            ds = ds.load()
    except Exception as exc:  # h5py/h5netcdf raise many kinds on damaged files
        raise InputError(f"{what} {p}: cannot be read, damaged or truncated "
                         f"({type(exc).__name__}: {exc})") from None
    title = ds.attrs.get("title")
    if title not in kinds:
        if title in _NEEDS:
            raise InputError(f"{what} {p}: a {title!r} file; this needs "
                             + " or ".join(repr(k) for k in kinds))
        raise InputError(f"{what} {p}: a netCDF file that railseat did not write (no "
                         f"{kinds[0]!r} title)")
    version = ds.attrs.get("result_format_version")
    if version is None or int(version) != RESULT_FORMAT_VERSION:
        raise InputError(f"{what} {p}: result format version {version}, this railseat reads "
                         f"version {RESULT_FORMAT_VERSION}; rerun 'railseat simulate'")
    missing = _NEEDS[title] - set(ds.variables)
    if missing:
        raise InputError(f"{what} {p}: incomplete result, missing {sorted(missing)}")
    return ds


_NETCDF_LOCK = threading.Lock()


@dataclass(frozen=True)
class BandedArray:
    """A (rows, n_columns) array whose row r is zero outside the ``data.shape[1]`` columns
    from ``first[r]`` on, stored as that band: ``data`` (rows, width) and ``first`` (rows,).

    The history of many stored fastenings under a moving window of track: at each step the
    model holds a band of them, the others are at rest (zero), so the band grows with the
    run's length only, not with the number of fastenings stored (1 000 fastenings on a
    one-car run: ≈ 100 MB where the full array is ≈ 430 MB). Read as a numpy array (the
    full one, formed on demand), row blocks by :meth:`rows`, column extremes without
    forming it by :meth:`column_max`; written to netCDF chunk by chunk, its zeros never
    stored (:func:`write_netcdf`)."""

    data: np.ndarray
    first: np.ndarray
    n_columns: int

    def __post_init__(self):
        rows, width = self.data.shape
        if self.first.shape != (rows,) or width > self.n_columns or (
                rows and (self.first.min() < 0 or self.first.max() + width > self.n_columns)):
            raise ValueError(f"BandedArray: a band {self.data.shape} from first "
                             f"{self.first.shape} must lie within {self.n_columns} columns")

    @property
    def shape(self) -> tuple[int, int]:
        return (self.data.shape[0], int(self.n_columns))

    @property
    def dtype(self):
        return self.data.dtype

    @property
    def ndim(self) -> int:
        return 2

    def rows(self, r0: int, r1: int) -> np.ndarray:
        """Rows r0 … r1 − 1 as a full (r1 − r0, n_columns) array."""
        import numpy as np

        block = self.data[r0:r1]
        out = np.zeros((block.shape[0], self.n_columns), dtype=block.dtype)
        cols = self.first[r0:r1, None] + np.arange(block.shape[1])[None, :]
        np.put_along_axis(out, cols, block, axis=1)
        return out

    def column_max(self) -> np.ndarray:
        """Each column's largest value (zero included where the band leaves it)."""
        import numpy as np

        width, first = self.data.shape[1], self.first
        out = np.full(self.n_columns, -np.inf)
        # the rows of each band position at once: runs of equal first (a run's rows, in
        # which the band moves on step by step, are such runs)
        starts = np.flatnonzero(np.r_[True, first[1:] != first[:-1]])
        for r0, r1 in zip(starts, np.r_[starts[1:], first.size], strict=True):
            f = first[r0]
            out[f:f + width] = np.maximum(out[f:f + width], self.data[r0:r1].max(axis=0))
        if self.data.shape[0]:
            # a column outside some row's band is zero there: covered by every row are
            # the columns from the last band's start to the first band's end
            c = np.arange(self.n_columns)
            some_left_out = (c < self.first.max()) | (c >= self.first.min() + width)
            out[some_left_out] = np.maximum(out[some_left_out], 0.0)
        return out

    def __array__(self, dtype=None, copy=None):
        full = self.rows(0, self.data.shape[0])
        return full if dtype is None else full.astype(dtype)

    def __getitem__(self, key):
        import numpy as np

        return np.asarray(self)[key]


@dataclass(frozen=True)
class ArrayDataset:
    """A dataset as numpy arrays, before xarray: ``data_vars`` and ``coords`` map each name
    to ``(dims, data, attrs)``; ``attrs`` are the global attributes. What a simulation
    computes; :meth:`to_xarray` gives the ``xarray.Dataset`` a user works with, and
    :func:`write_netcdf` writes either to the same netCDF-4 file (tested: both read back
    identical). It exists so that ``railseat simulate`` can write its result without
    importing xarray and pandas (about 0.4 s of the command's start-up)."""

    data_vars: dict
    coords: dict
    attrs: dict

    def __post_init__(self):
        # one form for every entry: (a tuple of dimension names, data, a dict of attributes)
        for key in ("data_vars", "coords"):
            table = {name: ((dims,) if isinstance(dims, str) else tuple(dims), data,
                            dict(attrs[0]) if attrs else {})
                     for name, (dims, data, *attrs) in getattr(self, key).items()}
            object.__setattr__(self, key, table)

    def values(self, name: str):
        """The data of variable or coordinate ``name``."""
        table = self.data_vars if name in self.data_vars else self.coords
        return table[name][1]

    def to_xarray(self):
        """The ``xarray.Dataset``, built on xarray's fast paths: the data are numpy arrays
        already, and xarray's own conversion would ask of each one whether it is a dask
        array (importing dask.array to find out: 0.45 s of a one-car run here), and of each
        dimension coordinate, as it makes its index, whether it is a dask collection
        (importing dask: 0.17 s) — so the indexes are made here, from pandas indexes, as
        xarray makes them (tested identical to the Dataset built the ordinary way)."""
        import numpy as np
        import pandas as pd
        import xarray as xr
        from xarray.indexes import PandasIndex

        def variables(table):
            return {name: xr.Variable(dims, np.asarray(data), dict(attrs), fastpath=True)
                    for name, (dims, data, attrs) in table.items()}

        dim_coords = {name: np.asarray(data) for name, (dims, data, _) in self.coords.items()
                      if dims == (name,)}
        if all(d.dtype.kind in "biufU" for d in dim_coords.values()):
            indexes = {name: PandasIndex(pd.Index(d), name, coord_dtype=d.dtype)
                       for name, d in dim_coords.items()}
            coords = xr.Coordinates(variables(self.coords), indexes=indexes)
        else:  # another kind (dates, objects): xarray's default indexes
            coords = xr.Coordinates(variables(self.coords))
        return xr.Dataset(data_vars=variables(self.data_vars), coords=coords,
                          attrs=dict(self.attrs))


def read_arrays(path: str | Path, names: Iterable[str] | None = None) -> ArrayDataset:
    """A netCDF file railseat wrote, read back as an :class:`ArrayDataset` through h5py
    (about 10 ms where ``xarray.open_dataset`` takes about 90 ms here): the variables
    ``names`` with the coordinates on their dimensions (default: everything), decoded as xarray
    decodes what :func:`write_netcdf` encodes (``dtype = "bool"`` to booleans, text to
    ``str``; the ``_FillValue`` and ``coordinates`` attributes dropped; tested against
    :func:`open_result`). For a file this process trusts (a study's own results); a user's
    file goes through :func:`open_result`."""
    import h5py
    import numpy as np

    def decode(v):
        data = v[...]
        attrs = {}
        for k, a in v.attrs.items():
            if k in _H5_INTERNAL:
                continue
            attrs[k] = _attr(a)
        if attrs.pop("dtype", None) == "bool":
            data = data.astype(bool)
        elif data.dtype.kind == "O":
            data = np.array([x.decode() if isinstance(x, bytes) else str(x) for x in data])
        attrs.pop("_FillValue", None)
        attrs.pop("coordinates", None)
        return data, attrs

    with h5py.File(path, "r") as f:
        variables = {n: v for n, v in f.items() if isinstance(v, h5py.Dataset)
                     and not _attr(v.attrs.get("NAME", "")).startswith(_PHONY)}
        coord_names = {n for n, v in variables.items()
                       if v.attrs.get("CLASS") == b"DIMENSION_SCALE"}  # dimension coords
        for v in (f, *variables.values()):
            coord_names.update(str(_attr(v.attrs.get("coordinates", ""))).split())
        wanted = ([n for n in variables if n not in coord_names] if names is None
                  else list(names))
        missing = [n for n in wanted if n not in variables]
        if missing:
            raise InputError(f"{path}: no variable(s) {missing} (it has {sorted(variables)})")
        data_vars = {n: (_dim_names(variables[n]), *decode(variables[n])) for n in wanted}
        used = {d for dims, _, _ in data_vars.values() for d in dims}
        coords = {n: (_dim_names(variables[n]), *decode(variables[n]))
                  for n in sorted(coord_names) if n in variables
                  and (names is None or set(_dim_names(variables[n])) <= used)}
        attrs = {k: _attr(a) for k, a in f.attrs.items()
                 if k not in ("_NCProperties", "coordinates")}
    return ArrayDataset(data_vars=data_vars, coords=coords, attrs=attrs)


#: The NAME of a dimension scale that is not a variable (netCDF-C's convention: followed
#: by the dimension's length), as written and as read back (text).
_NOT_A_VARIABLE = b"This is a netCDF dimension but not a netCDF variable."
_PHONY = _NOT_A_VARIABLE.decode()
_H5_INTERNAL = ("DIMENSION_LIST", "REFERENCE_LIST", "CLASS", "NAME", "_Netcdf4Dimid",
                "_Netcdf4Coordinates", "_nc3_strict")


def _dim_names(v) -> tuple[str, ...]:
    """A variable's dimension names (h5netcdf's dimension scales; a dimension coordinate
    is its own)."""
    if v.attrs.get("CLASS") == b"DIMENSION_SCALE":
        return (v.name.lstrip("/"),)
    out = []
    for dim in v.dims:
        scales = list(dim.values())
        out.append(scales[0].name.lstrip("/") if scales else dim.label)
    return tuple(out)


def _attr(a):
    """An HDF5 attribute as xarray reads it: text as str, one-element arrays as scalars."""
    import numpy as np

    if isinstance(a, bytes):
        return a.decode()
    if isinstance(a, np.ndarray) and a.ndim == 1 and a.size == 1:
        return a[0]
    return a


def _attr_value(name: str, value):
    """An attribute value as netCDF-C (and h5netcdf) writes it: a non-string scalar as a
    one-element array; text, numbers and arrays of them only."""
    import numpy as np

    kind = np.asarray(value).dtype.kind
    text_list = kind == "O" and isinstance(value, list | tuple | np.ndarray) and all(
        isinstance(v, str) for v in value)
    if kind not in "iufSU" and not text_list:
        raise ValueError(f"attribute {name!r}: {type(value).__name__} is not a netCDF type")
    return np.atleast_1d(value) if np.isscalar(value) and kind not in "SU" else value


def _write_arrays(ds: ArrayDataset, path: Path) -> None:
    """Write an :class:`ArrayDataset` as netCDF-4 with h5py, the file that xarray writes of
    the same Dataset through h5netcdf (CF conventions; tested: the same variables, types,
    fill values, attributes and dimension scales at the HDF5 level, and the same file as
    the netCDF-C library reads it): floating-point variables with a NaN ``_FillValue``;
    booleans as int8 with ``dtype = "bool"``; text as variable-length strings; each data
    variable's ``coordinates`` attribute naming the non-dimension coordinates on its
    dimensions, the others in a global one.

    netCDF-4's layout in HDF5 (netCDF-C's and h5netcdf's): creation order tracked; each
    dimension a dimension scale with its id (``_Netcdf4Dimid``, in order of first use, data
    variables first) — its coordinate variable, or a placeholder dataset named as netCDF-C
    names one; every other variable attached to its dimensions' scales, with the ids of
    its dimensions (``_Netcdf4Coordinates``). (h5netcdf < 1.9 also gave each of those the
    id of its first dimension as ``_Netcdf4Dimid``; 1.9 no longer does, and netCDF-C reads
    either file the same: railseat requires h5netcdf ≥ 1.9 and writes its layout.)
    Written by hand because xarray costs the import this function exists to avoid, and
    h5netcdf (0.5's way) spent ≈ 60 ms of Python on a result's fourteen variables."""
    import h5py
    import numpy as np

    from railseat._version import __version__

    sizes: dict[str, int] = {}
    for dims, data, _ in (*ds.data_vars.values(), *ds.coords.values()):
        for d, n in zip(dims, np.shape(data), strict=True):
            if sizes.setdefault(d, n) != n:
                raise ValueError(f"dimension {d!r} has sizes {sizes[d]} and {n}")
    dimid = {d: np.array(i, dtype=np.int32) for i, d in enumerate(sizes)}
    non_dim = [c for c, (dims, _, _) in ds.coords.items() if tuple(dims) != (c,)]
    used: set[str] = set()
    with h5py.File(path, "w", track_order=True) as f:
        # every dimension's scale first, a placeholder dataset as netCDF-C makes one; a
        # dimension coordinate takes its place when it is written (as h5netcdf does, so that
        # the variables keep xarray's order: data variables, then coordinates)
        scales = {}
        for d, n in sizes.items():
            v = f.create_dataset(d, shape=(n,), dtype=">f4", track_order=True)
            v.attrs["_Netcdf4Dimid"] = dimid[d]
            v.make_scale(_NOT_A_VARIABLE + b"%10d" % n)
            scales[d] = v
        for name, (dims, data, attrs) in (*ds.data_vars.items(), *ds.coords.items()):
            band = data if isinstance(data, BandedArray) and \
                data.data.shape[1] < BAND_STORAGE_MAX_FRACTION * data.n_columns else None
            data = np.asarray(data) if band is None else None
            attrs = dict(attrs)
            kw: dict = {}
            if band is not None:
                # chunked; the chunks the band never enters are not stored (read back as
                # the fill value, zero: no _FillValue, as xarray writes a variable encoded
                # with _FillValue None)
                kw = {"shape": band.shape, "dtype": band.dtype, "fillvalue": 0.0,
                      "chunks": (min(BAND_CHUNK_ROWS, max(band.shape[0], 1)),
                                 min(BAND_CHUNK_COLUMNS, band.shape[1]))}
            elif data.dtype.kind == "f":
                kw["fillvalue"] = np.array(np.nan, dtype=data.dtype)
            elif data.dtype.kind == "b":
                data = data.astype(np.int8)
                attrs["dtype"] = "bool"
            elif data.dtype.kind in "US":
                data = data.astype(str).astype(object)
                kw["dtype"] = h5py.string_dtype()
            if name in ds.data_vars:
                on = sorted(c for c in non_dim if set(ds.coords[c][0]) <= set(dims))
                if on:
                    attrs["coordinates"] = " ".join(on)
                    used.update(on)
            if dims == (name,):  # a dimension coordinate replaces its placeholder scale
                old = scales.pop(name)
                refs = [(f[r], int(k)) for r, k in old.attrs.get("REFERENCE_LIST", ())]
                for var, k in refs:
                    var.dims[k].detach_scale(old)
                del f[name]
            if band is None:
                v = f.create_dataset(name, data=data, track_order=True, **kw)
            else:
                v = f.create_dataset(name, track_order=True, **kw)
                _write_band(v, band)
                kw.pop("fillvalue")
            if dims == (name,):
                v.attrs["_Netcdf4Dimid"] = dimid[name]
                v.make_scale(name)
                scales[name] = v
                for var, k in refs:
                    var.dims[k].attach_scale(v)
            else:
                for k, d in enumerate(dims):
                    v.dims[k].attach_scale(scales[d])
            if dims:
                v.attrs["_Netcdf4Coordinates"] = np.array([dimid[d] for d in dims], np.int32)
            if "fillvalue" in kw:
                v.attrs["_FillValue"] = np.atleast_1d(data.dtype.type(np.nan))
            for k, val in attrs.items():
                v.attrs[k] = _attr_value(k, val)
        for k, val in ds.attrs.items():
            f.attrs[k] = _attr_value(k, val)
        rest = sorted(c for c in non_dim if c not in used)
        if rest:
            f.attrs["coordinates"] = " ".join(rest)
        props = (f"version=2,railseat={__version__},hdf5={h5py.version.hdf5_version},"
                 f"h5py={h5py.__version__}")
        f.attrs["_NCProperties"] = np.array(
            props, dtype=h5py.string_dtype(encoding="ascii", length=len(props)))


#: A :class:`BandedArray` narrower than this fraction of its columns is stored in chunks
#: (below); a wider one as the full array, contiguous, as any other: its chunks would cost
#: more than its zeros (100 fastenings stored by a one-car run, a band of 97: 16.2 MB
#: chunked against 14.1 MB whole).
BAND_STORAGE_MAX_FRACTION = 0.5
#: Chunk of a :class:`BandedArray` variable in the file: rows (stored steps) × columns
#: (stored fastenings). Uncompressed: measured on a one-car run storing 1 000 fastenings
#: (a band of 97), 512 × 16 writes a history in 0.28 s and 55 MB (the band itself is
#: 44 MB; 1024 × 32 chunks 66 MB), reads back in 0.43 s; gzip (level 1, shuffled) makes
#: it 40 MB but takes 2.6 s to write, longer than the run.
BAND_CHUNK_ROWS = 512
BAND_CHUNK_COLUMNS = 16


def _write_band(v, band: BandedArray) -> None:
    """Write a :class:`BandedArray` into the chunked dataset ``v``, a block of rows at a
    time, the columns its band covers there only (memory: one block)."""
    width = band.data.shape[1]
    for r0 in range(0, band.shape[0], BAND_CHUNK_ROWS):
        r1 = min(band.shape[0], r0 + BAND_CHUNK_ROWS)
        first = band.first[r0:r1]
        c0, c1 = int(first.min()), int(first.max()) + width
        v[r0:r1, c0:c1] = band.rows(r0, r1)[:, c0:c1]


def _dask_array_probe() -> dict | None:
    """xarray's cache of duck-array modules, when a write may answer its "is dask.array
    there?" probe with no: dask.array not imported (so no dask array can exist in this
    process) and not probed yet. Its string coder asks while encoding a text variable
    (the result's ``dof`` names), and importing dask.array to answer takes about 0.45 s.
    The answer is dropped from the cache after the write, so later calls ask again. None
    (no shortcut) when xarray keeps that cache elsewhere."""
    if "dask.array" in sys.modules:
        return None
    try:
        from xarray.namedarray import pycompat
    except ImportError:  # pragma: no cover - depends on the xarray version
        return None
    cache = getattr(pycompat, "_cached_duck_array_modules", None)
    if not isinstance(cache, dict) or "dask" in cache:
        return None
    return cache


def write_netcdf(ds, path: str | Path) -> Path:
    """Write an xarray Dataset or an :class:`ArrayDataset` as netCDF-4 atomically
    (:func:`atomic_write`).

    An :class:`ArrayDataset` is written without xarray, with h5py (:func:`_write_arrays`);
    an xarray Dataset by xarray's h5netcdf engine.

    Written by hand around ``Dataset.to_netcdf`` for one reason: on every call xarray probes
    for a dask.distributed scheduler (``import distributed``, ``dask.distributed``), an
    import of about 0.3–0.5 s in a process that does not use it. Where distributed is not
    imported yet — so no distributed client can exist in this process — the probe is
    answered "not available" for the duration of the write (the import is blocked, then
    unblocked); where it is, the write is xarray's own. The same for xarray's probe of
    dask.array (:func:`_dask_array_probe`).
    """
    if isinstance(ds, ArrayDataset):
        return atomic_write(path, lambda tmp: _write_arrays(ds, tmp))

    def write(tmp: Path) -> None:
        with _NETCDF_LOCK:
            # dask.base.get_scheduler imports the `distributed` package itself
            blocked = [m for m in ("distributed", "dask.distributed") if m not in sys.modules]
            probe = _dask_array_probe()
            if probe is not None:
                blocked.append("dask.array")
            for m in blocked:
                sys.modules[m] = None  # type: ignore[assignment]
            try:
                ds.to_netcdf(tmp, engine="h5netcdf", mode="w")
            finally:
                for m in blocked:
                    if m in sys.modules and sys.modules[m] is None:
                        del sys.modules[m]
                if probe is not None:
                    probe.pop("dask", None)  # asked again next time, dask.array importable

    return atomic_write(path, write)
