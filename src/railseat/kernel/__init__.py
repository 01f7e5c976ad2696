"""The time-stepping kernel, loaded compiled ahead of time or through numba's JIT.

The kernel's source is :mod:`railseat.kernel.source` (numba's Python dialect). A process
that runs it through numba's JIT pays, before its first step, for importing numba (about
0.3 s here) and for numba's set-up of its compiler context when it loads the cached machine
code (about 0.25 s) — most of a one-car ``railseat simulate``. So the same source is also
compiled ahead of time (numba's ``pycc``, for this machine's CPU) into an extension module
in a cache folder, the first time it is needed; later processes import that module (about
0.02 s) and never import numba. Both run the same compiled code: their results are
identical (tests/test_kernel.py).

How the kernel is loaded is set by the environment variable ``RAILSEAT_KERNEL``:

- ``auto`` (default): the compiled module; built on first use (about 10 s, about as long
  as numba's first JIT compilation it replaces); where it cannot be built (no C compiler,
  say) the JIT kernel, and the reason is remembered so the build is not tried again for
  this source;
- ``compiled``: the compiled module, building it if needed; an error if it cannot be;
- ``jit``: numba's JIT with its on-disk cache (what railseat ≤ 0.4 did).

The cache folder is ``RAILSEAT_CACHE_DIR`` if set, else ``__pycache__`` beside this file
where that is writable, else the user's cache folder (``$XDG_CACHE_HOME/railseat`` or
``~/.cache/railseat``). A module's name carries a hash of the kernel source, its argument
types, the numba and numpy versions, the Python ABI and the CPU, so an edit of the source,
an upgrade or another machine sharing the folder gets its own module.

An ahead-of-time compiled function trusts its arguments' types (it checks only the item
size of arrays): every call goes through :func:`_checked`, which refuses an argument of
another type, dimension or memory layout than :data:`SIGNATURES` states.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import logging
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from railseat.errors import InputError, RuntimeFailure
from railseat.kernel.structs import CLASSES, STRUCTS

__all__ = ["SIGNATURES", "Kernel", "KernelBuildError", "NotPositiveDefinite", "build",
           "cache_dir", "cho_solve_banded", "cholesky_banded", "entry_points", "module_path",
           "status", "upper_band"]

log = logging.getLogger("railseat.kernel")

#: The entry points and their arguments (name, type) in order: ``i8`` int64, ``f8``
#: float64, ``b1`` bool, ``[::1]`` a C-contiguous 1-d array, ``[:, ::1]`` a C-contiguous
#: 2-d array. The one statement of the kernel's calling convention: the compiled module is
#: built with it and every call is checked against it.
SIGNATURES: dict[str, tuple[tuple[str, str], ...]] = {
    # a type named after a structure of railseat.kernel.structs: that named tuple, its
    # fields typed as STRUCTS states
    "run_chunk": tuple(tuple(a.split(":", 1)) for a in (
        "n_steps:i8 step0:i8 out_i0:i8 scheme:Scheme track:TrackSystem "
        "track_state:TrackState vehicle:VehicleSystem vehicle_state:VehicleState "
        "wheels:Wheels contact:ContactState window:Window probes:Probes "
        "records:Records").split()),
    "fill_windows": tuple(tuple(a.split(":", 1)) for a in (
        "cval:f8[::1] cptr:i8[::1] cfirst:i8[::1] rval:f8[::1] rptr:i8[::1] rlast:i8[::1] "
        "bP:f8[:,::1] bD:f8[:,::1] bQ:f8[:,::1] brow:i8[::1] rail_perm:i8[::1] W:i8 "
        "Xw:f8[:,::1]").split()),
    "block_factor": (("A", "f8[:,::1]"), ("B", "f8[:,::1]"), ("P", "f8[:,::1]"),
                     ("D", "f8[:,::1]"), ("Q", "f8[:,::1]")),
    "band_cholesky": (("ab", "f8[:,::1]"),),
    "band_solve": (("ab", "f8[:,::1]"), ("b", "f8[:,::1]")),
}
#: The source function of each entry point in :mod:`railseat.kernel.source`.
SOURCE_FUNCTIONS = {"run_chunk": "_run_chunk", "fill_windows": "_fill_windows",
                    "block_factor": "_block_factor", "band_cholesky": "_band_cholesky",
                    "band_solve": "_band_solve"}
#: Return type of each entry point.
RETURNS = {"run_chunk": "i8", "fill_windows": "f8", "block_factor": "i8",
           "band_cholesky": "i8", "band_solve": "none"}

_DTYPES = {"f8": np.dtype(np.float64), "i8": np.dtype(np.int64)}
_MODES = ("auto", "compiled", "jit")


class KernelBuildError(RuntimeFailure):
    """The ahead-of-time compiled kernel could not be built here."""


class NotPositiveDefinite(RuntimeFailure):
    """A matrix given to :func:`cholesky_banded` is not positive definite."""


@dataclass(frozen=True)
class Kernel:
    """The loaded entry points (argument-checked) and how they were loaded."""

    run_chunk: Callable
    fill_windows: Callable
    block_factor: Callable
    band_cholesky: Callable
    band_solve: Callable
    kind: str  # "compiled" or "jit"
    origin: str  # the module's file, or "numba JIT"


def _check_band_layout(track) -> None:
    """The layout of K and C that the step's mat-vec trusts (it reads past an array's end
    otherwise): Kb one row a diagonal of doff (the main one first), Cb the first 1 …
    doff.size of them, as long as Kb's; the sparse entries' four arrays alike, K's values a
    prefix of them (:func:`railseat.solver.split_diagonals` makes them so)."""
    Kb, Cb, doff = track.Kb, track.Cb, track.doff
    problems = []
    if not (doff.size >= 1 and doff[0] == 0 and Kb.shape[0] == doff.size):
        problems.append(f"Kb has {Kb.shape[0]} rows for {doff.size} diagonals doff (the "
                        "main one, 0, first)")
    if not (1 <= Cb.shape[0] <= doff.size and Cb.shape[1] == Kb.shape[1]):
        problems.append(f"Cb is {Cb.shape[0]} × {Cb.shape[1]}: it needs 1 … {doff.size} rows "
                        f"of Kb's length {Kb.shape[1]}")
    n_sp = track.sp_i.size
    if not (track.sp_j.size == track.sp_C.size == n_sp and track.sp_K.size <= n_sp):
        problems.append(f"the sparse entries sp_i, sp_j, sp_C ({n_sp}, {track.sp_j.size}, "
                        f"{track.sp_C.size}) must be alike, sp_K ({track.sp_K.size}) "
                        "no longer")
    if problems:
        raise ValueError("kernel run_chunk: " + "; ".join(problems))


def _check_probes(probes, records) -> None:
    """Each model fastening has its rail and support DOF, stiffness and damping (the
    output loop reads them by the same index); the stored fastenings ascend, and the
    records' band of them is no wider than they are, F and wr alike, a first index a
    row."""
    nf = probes.fast_rail.size
    sizes = (probes.fast_base.size, probes.fast_k.size, probes.fast_c.size)
    if any(n != nf for n in sizes):
        raise ValueError(f"kernel run_chunk: the probes' fast_rail, fast_base, fast_k, "
                         f"fast_c must be alike, got {(nf, *sizes)}")
    g = probes.meas_g
    if g.size and not np.all(g[1:] > g[:-1]):
        raise ValueError("kernel run_chunk: the stored fastenings meas_g must ascend")
    F, wr, first = records.F, records.wr, records.first
    if not (F.shape == wr.shape and F.shape[1] <= g.size and first.size == F.shape[0]
            and (F.shape[1] > 0 or g.size == 0)):
        raise ValueError(f"kernel run_chunk: records F {F.shape} and wr {wr.shape} must be "
                         f"alike, at most {g.size} (the stored fastenings) wide, with "
                         f"first one a row ({first.size})")


_CONV = {"i8": int, "f8": float, "b1": bool}


def _checked_value(where: str, arg: str, code: str, value):
    """``value`` checked against the type ``code`` (a scalar converted to it)."""
    if code in STRUCTS:
        cls = CLASSES[code]
        if not isinstance(value, cls):
            raise TypeError(f"{where}: argument {arg} must be a railseat.kernel.structs."
                            f"{code}, got {type(value).__name__}")
        return cls(*(_checked_value(where, f"{arg}.{f}", c, x)
                     for (f, c), x in zip(STRUCTS[code], value, strict=True)))
    if "[" in code:
        dtype, ndim = _DTYPES[code[:2]], code.count(",") + 1
        if not (isinstance(value, np.ndarray) and value.dtype == dtype
                and value.ndim == ndim and value.flags.c_contiguous):
            got = (f"{value.dtype} {value.ndim}-d array, C-contiguous: "
                   f"{value.flags.c_contiguous}" if isinstance(value, np.ndarray)
                   else type(value).__name__)
            raise TypeError(f"{where}: argument {arg} must be a C-contiguous "
                            f"{ndim}-d {dtype} array, got {got}")
        return value
    if code == "i8" and isinstance(value, (float, np.floating)):
        raise TypeError(f"{where}: argument {arg} must be an integer, got {value!r}")
    return _CONV[code](value)


def _checked(name: str, fn: Callable) -> Callable:
    """``fn`` with its arguments checked against :data:`SIGNATURES` ``[name]``: arrays must
    match exactly (dtype, dimensions, C order), scalars are converted to the stated type."""
    spec = SIGNATURES[name]
    where = f"kernel {name}"

    def call(*args):
        if len(args) != len(spec):
            raise TypeError(f"{where}: {len(args)} arguments, expected {len(spec)}")
        out = [_checked_value(where, arg, code, value)
               for (arg, code), value in zip(spec, args, strict=True)]
        if name == "run_chunk":
            given = dict(zip((a for a, _ in spec), out, strict=True))
            _check_band_layout(given["track"])
            _check_probes(given["probes"], given["records"])
        return fn(*out)

    call.__name__ = name
    call.__doc__ = f"Kernel entry point {name} (arguments checked)."
    return call


# ----------------------------------------------------------------------- where and what
def _cpu_id() -> str | None:
    """What identifies this CPU's instruction set (Linux: model name and flags), or None
    where it is not known — then the module is built for a generic CPU of this
    architecture."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            text = fh.read(65536)
    except OSError:
        return None
    first = text.split("\n\n", 1)[0]
    keep = [ln for ln in first.splitlines()
            if ln.split(":")[0].strip() in ("vendor_id", "model name", "flags", "Features",
                                             "CPU part", "CPU implementer")]
    return "\n".join(keep) or None


def _numba_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("numba")
    except PackageNotFoundError:  # pragma: no cover - numba is a dependency
        return "none"


def _module_key(source: bytes | None = None) -> str:
    """Hash of what the compiled module depends on: the kernel source (``source``, default
    the file's bytes), the calling convention, numba, numpy, the Python ABI, the CPU."""
    h = hashlib.sha256()
    h.update(source if source is not None else Path(__file__).with_name("source.py")
             .read_bytes())
    h.update(repr((SIGNATURES, STRUCTS, RETURNS, SOURCE_FUNCTIONS, COMPILER_OPTIONS))
             .encode())
    cpu = _cpu_id()
    for part in (_numba_version(), np.__version__, sys.implementation.cache_tag,
                 sys.platform, os.uname().machine if hasattr(os, "uname") else "",
                 cpu or "generic"):
        h.update(b"\0" + part.encode())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """The folder of the compiled kernel modules (see the module's docstring)."""
    env = os.environ.get("RAILSEAT_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    here = Path(__file__).parent / "__pycache__"
    try:
        here.mkdir(exist_ok=True)
        if os.access(here, os.W_OK):
            return here
    except OSError:
        pass
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "railseat"


def _suffix() -> str:
    import importlib.machinery

    return importlib.machinery.EXTENSION_SUFFIXES[0]


def module_path() -> Path:
    """Where this source's compiled module is (or will be) in :func:`cache_dir`."""
    return cache_dir() / f"railseat_kernel_{_module_key()}{_suffix()}"


def _sibling(path: Path, ext: str) -> Path:
    """The lock or failure-note file beside a compiled module."""
    return path.with_name(path.name.split(".", 1)[0] + ext)


def _mode() -> str:
    mode = os.environ.get("RAILSEAT_KERNEL", "auto").strip().lower() or "auto"
    if mode not in _MODES:
        raise InputError(f"environment variable RAILSEAT_KERNEL={mode!r}: must be one of "
                         f"{', '.join(_MODES)}")
    return mode


# ----------------------------------------------------------------------- build and load
def _numba_signature(name: str):
    from numba import types

    scalar = {"i8": types.int64, "f8": types.float64, "b1": types.boolean, "none": types.void}

    def t(code: str):
        if code in STRUCTS:
            return types.NamedTuple(tuple(t(c) for _, c in STRUCTS[code]), CLASSES[code])
        if code in scalar:
            return scalar[code]
        base = scalar[code[:2]]
        return base[::1] if "," not in code else base[:, ::1]

    return scalar[RETURNS[name]](*(t(code) for _, code in SIGNATURES[name]))


#: LLVM options of the kernel's compilation, beyond numba's defaults. The SLP (straight-line)
#: vectoriser, which numba leaves off by default since 0.57 for miscompilations reported in
#: other code (numba PR #8852), is what turns the block solve's 12 written-out sums into
#: vector instructions (measured: 432 scalar → 108 packed multiply-adds, the solve ≈ 1.8×
#: faster). It is on for the kernel only, while it compiles; the kernel's results are
#: checked against the plain numpy/scipy integration, between the block and envelope solves
#: and between the compiled and JIT kernels (tests/test_simulation.py, tests/test_kernel.py).
COMPILER_OPTIONS = {"SLP_VECTORIZE": 1}


@contextlib.contextmanager
def _compiler_options():
    """numba's configuration set to :data:`COMPILER_OPTIONS` while the kernel compiles (and
    restored after, for any other numba code of the process)."""
    from numba.core import config

    old = {k: getattr(config, k) for k in COMPILER_OPTIONS}
    try:
        for k, v in COMPILER_OPTIONS.items():
            setattr(config, k, v)
        yield
    finally:
        for k, v in old.items():
            setattr(config, k, v)


def build(path: Path | None = None) -> Path:
    """Compile :mod:`railseat.kernel.source` ahead of time into the extension module
    ``path`` (default :func:`module_path`) and return its path. Needs numba and a C
    compiler; raises :class:`KernelBuildError` with the reason where it cannot."""
    path = Path(path) if path is not None else module_path()
    name = path.name[: -len(_suffix())] if path.name.endswith(_suffix()) else path.stem
    path.parent.mkdir(parents=True, exist_ok=True)
    import tempfile
    import warnings

    try:
        with warnings.catch_warnings(), tempfile.TemporaryDirectory(
                prefix=".build-", dir=path.parent) as tmp:
            # numba marks pycc "pending deprecation"; distutils' compiler classes warn too
            warnings.simplefilter("ignore")
            from numba.pycc import CC

            from railseat.kernel import source

            cc = CC(name)
            cc.output_dir = tmp
            cc.verbose = False
            if _cpu_id() is not None:
                cc.target_cpu = "host"
            for entry, fname in SOURCE_FUNCTIONS.items():
                cc.export(entry, _numba_signature(entry))(getattr(source, fname).py_func)
            with _compiler_options():
                cc.compile()
            built = [p for p in Path(tmp).iterdir() if p.name.startswith(name + ".")
                     and p.suffix in (".so", ".pyd", ".dylib")]
            if not built:
                raise KernelBuildError(f"numba.pycc wrote no module {name} into {tmp}")
            os.replace(built[0], path)
            _sibling(path, ".failed").unlink(missing_ok=True)  # an earlier failure is over
    except KernelBuildError:
        raise
    except Exception as exc:  # compiler missing or failing: pycc raises many kinds
        raise KernelBuildError(f"the ahead-of-time kernel could not be built "
                               f"({type(exc).__name__}: {exc})") from exc
    return path


def _import_module(path: Path):
    name = path.name.split(".", 1)[0]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import {path}")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class _Lock:
    """An exclusive lock on a file (POSIX ``flock``; none where that does not exist), so
    that parallel workers build one module, not one each."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self):
        self.fh = open(self.path, "a")  # noqa: SIM115 - closed in __exit__
        try:
            import fcntl

            fcntl.flock(self.fh, fcntl.LOCK_EX)
        except ImportError:  # pragma: no cover - not POSIX
            pass
        return self

    def __exit__(self, *exc):
        self.fh.close()


def _compiled(path: Path) -> Kernel:
    """The compiled module at ``path``, built if missing — or rebuilt once if it cannot be
    loaded (a truncated or damaged file); KernelBuildError where neither works."""
    failed = _sibling(path, ".failed")

    def build_here(why: str) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with _Lock(_sibling(path, ".lock")):
            if path.exists() and why == "missing":
                return  # another process built it meanwhile
            log.info("compiling the time-stepping kernel for this machine (once, about "
                     "10 s) into %s", path)
            try:
                build(path)
            except KernelBuildError as exc:
                failed.write_text(str(exc), encoding="utf-8")
                raise

    if not path.exists():
        build_here("missing")
    try:
        mod = _import_module(path)
    except (ImportError, OSError) as exc:
        log.info("the compiled kernel %s cannot be loaded (%s): building it again", path, exc)
        build_here("damaged")
        try:
            mod = _import_module(path)
        except (ImportError, OSError) as exc2:
            raise KernelBuildError(f"the compiled kernel {path} cannot be loaded ({exc2}); "
                                   "delete it, or set RAILSEAT_KERNEL=jit") from exc2
    return Kernel(*(_checked(e, getattr(mod, e)) for e in SOURCE_FUNCTIONS), "compiled",
                  str(path))


def _jit() -> Kernel:
    from railseat.kernel import source

    with _compiler_options():  # compiled now (or loaded from numba's cache), not on first call
        for e, f in SOURCE_FUNCTIONS.items():
            getattr(source, f).compile(_numba_signature(e))
    return Kernel(*(_checked(e, getattr(source, f)) for e, f in SOURCE_FUNCTIONS.items()),
                  "jit", "numba JIT")


_LOADED: dict[str, Kernel] = {}


def entry_points() -> Kernel:
    """The kernel for this process (loaded once; see the module docstring for how)."""
    mode = _mode()
    k = _LOADED.get(mode)
    if k is not None:
        return k
    if mode == "jit":
        k = _jit()
    else:
        path = module_path()
        if mode == "compiled":
            k = _compiled(path)
        elif _sibling(path, ".failed").exists() and not path.exists():
            k = _jit()  # the build failed here before: not tried again
        else:
            try:
                k = _compiled(path)
            except (KernelBuildError, OSError) as exc:
                log.info("using numba's JIT kernel: %s", exc)
                k = _jit()
    _LOADED[mode] = k
    return k


def status() -> dict:
    """Which kernel this process uses and where the compiled one is (for ``railseat
    kernel``)."""
    path = module_path()
    failed = _sibling(path, ".failed")
    return {"mode": _mode(), "cache_dir": str(path.parent), "compiled_module": str(path),
            "compiled_module_exists": path.exists(),
            "build_failed": failed.read_text(encoding="utf-8") if failed.exists() else None}


# ----------------------------------------------------------------------- banded algebra
def upper_band(A, order: np.ndarray | None = None, u: int | None = None) -> np.ndarray:
    """LAPACK's upper band storage ab[u + i − j, j] = A[i, j] of a symmetric sparse matrix
    (anything with ``tocoo()``: its upper triangle is read, duplicates summed).

    ``order``: the rows and columns taken in this order (new index k is old index
    order[k]); ``u``: the half bandwidth (default: the matrix's own; a matrix reaching
    beyond it is refused)."""
    coo = A.tocoo()
    row, col = np.asarray(coo.row, np.int64), np.asarray(coo.col, np.int64)
    if order is not None:
        inv = np.empty(len(order), dtype=np.int64)
        inv[np.asarray(order)] = np.arange(len(order))
        row, col = inv[row], inv[col]
    n = A.shape[0]
    reach = int(np.max(np.abs(row - col))) if row.size else 0
    if u is None:
        u = reach
    elif reach > u:
        raise ValueError(f"matrix reaches {reach} off the diagonal, beyond the band {u}")
    ab = np.zeros((u + 1, n))
    m = col >= row
    np.add.at(ab, (u + row[m] - col[m], col[m]), np.asarray(coo.data, float)[m])
    return ab


def cholesky_banded(ab: np.ndarray) -> np.ndarray:
    """The upper Cholesky factor U (A = UᵀU) of a symmetric positive definite band matrix
    in LAPACK's upper band storage (:func:`upper_band`), as ``scipy.linalg.cholesky_banded``
    (tested against it) but compiled in the kernel: the run needs no scipy.linalg import
    (about 0.2 s). Raises :class:`NotPositiveDefinite`."""
    U = np.array(ab, dtype=np.float64, order="C", copy=True)
    info = entry_points().band_cholesky(U)
    if info:
        raise NotPositiveDefinite(f"not positive definite (its leading minor of order {info} "
                                  "is not)")
    return U


def cho_solve_banded(U: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with UᵀU x = b, U from :func:`cholesky_banded`; b of shape (n,) or (n, m)."""
    b = np.asarray(b, dtype=np.float64)
    X = np.array(b.reshape(b.shape[0], -1).T, order="C")  # a copy: b is left as it is
    entry_points().band_solve(U, X)
    return X.T.reshape(b.shape)
