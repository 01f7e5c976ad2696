"""The time-stepping kernel: compiled ahead of time and by numba's JIT, the same results;
its calling convention checked; the build's failure falls back, once; a process that
runs the compiled kernel does not import numba."""

from __future__ import annotations

import inspect
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from railseat import kernel
from railseat.cli import app
from railseat.simulation import RunConfig, simulate

runner = CliRunner()


@pytest.fixture()
def fresh_kernel(monkeypatch):
    """entry_points() loads anew in this test (and again after it)."""
    monkeypatch.setattr(kernel, "_LOADED", {})
    return monkeypatch


def _run(mode: str, monkeypatch, cfg: RunConfig):
    monkeypatch.setenv("RAILSEAT_KERNEL", mode)
    ds = simulate(cfg)
    assert kernel.entry_points().kind == mode
    return ds


@pytest.mark.parametrize("cfg", [
    RunConfig(n_measured=12),  # the reference case: one car, irregularities, window moving
    RunConfig(vehicle="moving-loads", n_measured=6, irregularity=(), speed=30.0),
], ids=["one-car", "moving-loads"])
def test_compiled_and_jit_kernels_give_the_same_results(cfg, fresh_kernel):
    """The compiled module is the same source compiled by the same compiler for this CPU:
    contact forces, rail seat loads and rail deflections agree to rounding (1e-9 of the
    wheel load; measured: identical). RAILSEAT_KERNEL=compiled: the test fails, rather than
    compare JIT with JIT, where the module cannot be built."""
    a = _run("compiled", fresh_kernel, cfg)
    b = _run("jit", fresh_kernel, cfg)
    assert a.attrs["window_shifts"] > 0
    P0 = float(a.static_wheel_load.max())
    for v in ("wheel_rail_force", "fastening_force"):
        np.testing.assert_allclose(a[v].values, b[v].values, rtol=0, atol=1e-9 * P0)
    np.testing.assert_allclose(a.rail_displacement.values, b.rail_displacement.values,
                               rtol=0, atol=1e-15)


def test_the_calling_convention_is_the_sources():
    """SIGNATURES names every argument of the source functions, in order (the compiled
    module is built from it: a drift would mis-assign arguments)."""
    from railseat.kernel import source

    for entry, fname in kernel.SOURCE_FUNCTIONS.items():
        params = list(inspect.signature(getattr(source, fname).py_func).parameters)
        assert [name for name, _ in kernel.SIGNATURES[entry]] == params


@pytest.mark.parametrize("mode", ["compiled", "jit"])
def test_arguments_of_another_type_or_layout_are_refused(mode, fresh_kernel):
    """A compiled function checks only the item size of an array: a float64 array where
    int64 indices are expected would be read as garbage. Every call is checked: dtype,
    dimensions, C order, and integers where integers are expected."""
    fresh_kernel.setenv("RAILSEAT_KERNEL", mode)
    fill = kernel.entry_points().fill_windows
    n = 3
    env = [np.ones(n), np.arange(n + 1, dtype=np.int64), np.arange(n, dtype=np.int64),
           np.ones(n), np.arange(n + 1, dtype=np.int64), np.arange(n, dtype=np.int64),
           *(np.zeros((0, 12)) for _ in range(3)), np.zeros(0, dtype=np.int64)]
    perm, Xw = np.array([1], dtype=np.int64), np.zeros((1, 3))
    cases = [
        ((*env[:1], env[1].astype(float), *env[2:], perm, 1, Xw), "cptr must be a C-contig"),
        ((*env, perm.astype(np.int32), 1, Xw), "rail_perm must be"),
        ((*env, perm, 1, np.zeros((3, 2)).T), "Xw must be a C-contiguous 2-d"),
        ((*env, perm, 1, np.zeros(3)), "Xw must be a C-contiguous 2-d"),
        ((*env, perm, 1.0, Xw), "W must be an integer"),
        ((*env, perm, 1), "12 arguments, expected 13"),
    ]
    for args, msg in cases:
        with pytest.raises(TypeError, match=msg):
            fill(*args)


def test_a_band_layout_the_step_cannot_read_is_refused(monkeypatch):
    """The step's mat-vec trusts the layout of K and C that solver.split_diagonals makes
    (Cb 1 … doff.size rows of Kb's length, K's sparse values a prefix of the entries): a
    call with another is refused by name before the kernel reads past an array's end, and
    the real layout passes."""
    from railseat.simulation import prepare_run

    real = kernel.entry_points()
    run = prepare_run(RunConfig(n_measured=2))
    seen = {}

    names = [a for a, _ in kernel.SIGNATURES["run_chunk"]]

    class Capture:  # the arguments the system passes, stepping nothing
        def run_chunk(self, *args):
            seen["args"] = args
            return args[names.index("out_i0")]

    monkeypatch.setattr(kernel, "entry_points", lambda: Capture())
    run.system.run(1, 1, run.output_arrays(), 0)
    good = list(seen["args"])

    track = good[names.index("track")]

    def call(**change):
        args = list(good)
        args[names.index("n_steps")] = 0
        args[names.index("track")] = track._replace(**change)
        return real.run_chunk(*args)

    call()  # the real layout: accepted
    Kb, Cb, doff, sp_i, sp_K = track.Kb, track.Cb, track.doff, track.sp_i, track.sp_K
    for change, msg in [
        ({"Cb": np.zeros((0, Kb.shape[1]))}, "Cb is 0 × "),
        ({"Cb": np.zeros((doff.size + 1, Kb.shape[1]))}, "Cb is"),
        ({"Cb": np.ascontiguousarray(Cb[:, :-1])}, "of Kb's length"),
        ({"Kb": np.ascontiguousarray(Kb[:-1])}, "Kb has"),
        ({"sp_K": np.zeros(sp_i.size + 1)}, "sp_K"),
        ({"sp_j": np.zeros(sp_i.size + 1, dtype=np.int64)}, "sparse entries"),
    ]:
        with pytest.raises(ValueError, match=msg):
            call(**change)
    # a structure's field of another type, a plain tuple for a structure, or probes whose
    # fastening arrays differ in length: refused by name before the kernel reads them
    args = list(good)
    args[names.index("n_steps")] = 0
    for where, bad, msg in [
        ("track", track._replace(W=1.5), "track.W must be an integer"),
        ("track", track._replace(doff=doff.astype(np.int32)), "track.doff must be a "
         "C-contiguous 1-d int64"),
        ("track", tuple(track), "track must be a railseat.kernel.structs.TrackSystem"),
    ]:
        with pytest.raises(TypeError, match=msg):
            real.run_chunk(*[bad if n == where else v for n, v in zip(names, args,
                                                                         strict=True)])
    probes = good[names.index("probes")]
    with pytest.raises(ValueError, match="fast_rail, fast_base, fast_k, fast_c must be alike"):
        real.run_chunk(*[probes._replace(fast_k=probes.fast_k[:-1]) if n == "probes" else v
                         for n, v in zip(names, args, strict=True)])
    assert sp_K.size <= sp_i.size


@pytest.mark.slow  # ≥ 9 s on 2 cores: left out of the quick subset
def test_a_failed_build_falls_back_to_the_jit_kernel_once(tmp_path, fresh_kernel):
    """auto: where the module cannot be built, numba's JIT runs the same source; the reason
    is written beside the module's place and the build is not tried again; 'compiled'
    refuses instead; `railseat kernel` shows it."""
    fresh_kernel.setenv("RAILSEAT_CACHE_DIR", str(tmp_path))
    calls = []
    real_build = kernel.build

    def no_compiler(path=None):
        calls.append(path)
        raise kernel.KernelBuildError("no C compiler here (test)")

    fresh_kernel.setattr(kernel, "build", no_compiler)
    fresh_kernel.setenv("RAILSEAT_KERNEL", "auto")
    assert kernel.entry_points().kind == "jit" and len(calls) == 1
    assert kernel.status()["build_failed"] == "no C compiler here (test)"
    kernel._LOADED.clear()
    assert kernel.entry_points().kind == "jit" and len(calls) == 1  # not tried again
    fresh_kernel.setenv("RAILSEAT_KERNEL", "compiled")
    with pytest.raises(kernel.KernelBuildError, match="no C compiler"):
        kernel.entry_points()
    fresh_kernel.setenv("RAILSEAT_KERNEL", "auto")
    r = runner.invoke(app, ["kernel", "--json"])
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout)
    assert info["loaded"] == "numba JIT" and info["build_failed"].startswith("no C compiler")
    assert not any(tmp_path.glob("*.so"))
    # where a compiler is found again, `railseat kernel --build` builds it and the failure
    # is forgotten
    fresh_kernel.setattr(kernel, "build", real_build)
    kernel._LOADED.clear()
    r = runner.invoke(app, ["kernel", "--build", "--json"])
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout)
    assert info["build_failed"] is None and info["loaded"] == info["compiled_module"]
    assert info["compiled_module"].startswith(str(tmp_path))


def test_the_module_name_follows_the_source():
    """An edited kernel source gets its own compiled module (never a stale one)."""
    from pathlib import Path

    src = Path(kernel.__file__).with_name("source.py").read_bytes()
    assert kernel._module_key() == kernel._module_key(src)
    assert kernel._module_key(src + b"\n# edited\n") != kernel._module_key(src)


def test_the_kernels_compiler_options_apply_while_it_compiles_only(monkeypatch):
    """The SLP vectoriser is on while the kernel compiles and numba's own setting is back
    after (other numba code of a process keeps numba's defaults); another option set gives
    another compiled module."""
    from numba.core import config

    seen = []
    monkeypatch.setattr(config, "SLP_VECTORIZE", 0)
    with kernel._compiler_options():
        seen.append(config.SLP_VECTORIZE)
    assert seen == [1] and config.SLP_VECTORIZE == 0
    with pytest.raises(RuntimeError), kernel._compiler_options():
        raise RuntimeError("a failed compilation")
    assert config.SLP_VECTORIZE == 0
    key = kernel._module_key()
    monkeypatch.setattr(kernel, "COMPILER_OPTIONS", {"SLP_VECTORIZE": 0})
    assert kernel._module_key() != key


def test_an_unknown_kernel_mode_is_refused_through_the_cli():
    r = subprocess.run([sys.executable, "-m", "railseat.cli", "kernel"], capture_output=True,
                       text=True, env={**_env(), "RAILSEAT_KERNEL": "fast"})
    assert r.returncode == 2
    assert "RAILSEAT_KERNEL='fast': must be one of auto, compiled, jit" in r.stderr


def _env() -> dict:
    import os

    return {k: v for k, v in os.environ.items() if k != "RAILSEAT_KERNEL"}


def test_a_run_on_the_compiled_kernel_does_not_import_numba():
    """What the compiled module is for: `railseat simulate` without numba's start-up (its
    import and compiler context, about 0.5 s)."""
    kernel.entry_points()  # built here if this is the first run
    code = ("import sys\n"
            "from railseat.simulation import RunConfig, simulate\n"
            "from railseat import kernel\n"
            "ds = simulate(RunConfig(n_measured=2))\n"
            "print(kernel.entry_points().kind, 'numba' in sys.modules, "
            "'llvmlite' in sys.modules)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       check=True, env={**_env(), "RAILSEAT_KERNEL": "compiled"})
    assert r.stdout.split() == ["compiled", "False", "False"]


def _band_spd(n: int, u: int, rng) -> np.ndarray:
    """A random symmetric positive definite matrix of half bandwidth u (diagonally
    dominant)."""
    A = np.zeros((n, n))
    for d in range(1, u + 1):
        off = rng.uniform(-1, 1, n - d)
        A[np.arange(n - d), np.arange(d, n)] = off
    A = A + A.T
    A[np.diag_indices(n)] = np.abs(A).sum(axis=1) + rng.uniform(0.1, 1, n)
    return A


@pytest.mark.parametrize("n,u", [(1, 0), (7, 1), (40, 6), (25, 24)])
def test_banded_cholesky_is_lapacks(n, u, rng):
    """kernel.cholesky_banded (compiled, so a run needs no scipy.linalg) gives LAPACK's
    factor (scipy.linalg.cholesky_banded) to rounding, and cho_solve_banded solves with it
    (residual at rounding, one and several right-hand sides)."""
    import scipy.linalg as sla
    import scipy.sparse as sp

    A = _band_spd(n, u, rng)
    ab = kernel.upper_band(sp.csr_matrix(A))
    assert ab.shape == (u + 1, n)
    U = kernel.cholesky_banded(ab)
    np.testing.assert_allclose(U, sla.cholesky_banded(ab, lower=False), rtol=1e-12,
                               atol=1e-12 * np.abs(U).max())
    for b in (rng.standard_normal(n), rng.standard_normal((n, 3))):
        b0 = b.copy()
        x = kernel.cho_solve_banded(U, b)
        assert x.shape == b.shape
        np.testing.assert_array_equal(b, b0)  # the right-hand side is not overwritten
        np.testing.assert_allclose(A @ x, b, rtol=0, atol=1e-11 * np.abs(b).max())


def test_banded_cholesky_refuses_a_matrix_that_is_not_positive_definite(rng):
    import scipy.sparse as sp

    A = _band_spd(10, 2, rng)
    A[4, 4] = -1.0
    with pytest.raises(kernel.NotPositiveDefinite, match="leading minor of order 5 is not"):
        kernel.cholesky_banded(kernel.upper_band(sp.csr_matrix(A)))


def test_a_damaged_compiled_module_is_built_again(tmp_path, fresh_kernel):
    """A compiled module that cannot be loaded (a truncated copy, say) is built again once,
    instead of ending in a traceback or in the JIT kernel for good; where the rebuilt one
    cannot be loaded either, 'compiled' refuses with the file named and 'auto' runs the
    JIT kernel."""
    import shutil

    fresh_kernel.setenv("RAILSEAT_KERNEL", "compiled")
    good = Path(kernel.entry_points().origin)  # this machine's module, built if missing
    fresh_kernel.setenv("RAILSEAT_CACHE_DIR", str(tmp_path))
    kernel._LOADED.clear()
    target = kernel.module_path()
    target.write_bytes(b"\x7fELF truncated")
    calls = []

    def rebuild(path=None):
        calls.append(path)
        shutil.copyfile(good, path)
        return path

    fresh_kernel.setattr(kernel, "build", rebuild)
    k = kernel.entry_points()
    assert k.kind == "compiled" and k.origin == str(target) and calls == [target]

    def broken(path=None):
        Path(path).write_bytes(b"still not a module")
        return path

    fresh_kernel.setattr(kernel, "build", broken)
    # another folder: the first one's path is loaded in this process now (and a loaded
    # library must not be overwritten in place — build() renames a new file over it)
    fresh_kernel.setenv("RAILSEAT_CACHE_DIR", str(tmp_path / "other"))
    (tmp_path / "other").mkdir()
    kernel.module_path().write_bytes(b"damaged too")
    kernel._LOADED.clear()
    with pytest.raises(kernel.KernelBuildError, match="cannot be loaded.*RAILSEAT_KERNEL=jit"):
        kernel.entry_points()
    fresh_kernel.setenv("RAILSEAT_KERNEL", "auto")
    assert kernel.entry_points().kind == "jit"


@pytest.mark.parametrize("n,bw", [(24, 3), (24, 7), (5, 4)])
def test_the_contact_jacobians_banded_solve_equals_a_dense_solve(n, bw, rng):
    """The contact Newton's solve (kernel.source._band_lu_solve, no pivoting, the band
    only) on J = I + diag(P′) Φ with Φ symmetric positive semi-definite and banded (wheels
    couple with their neighbours) and some P′ = 0 (wheels off the rail): the solution of a
    dense solve, to 1e-12."""
    from railseat.kernel import source

    G = rng.standard_normal((n, n)) * (np.abs(np.subtract.outer(range(n), range(n))) <= bw // 2)
    Phi = G @ G.T  # PSD, band ≤ bw
    dP = rng.uniform(0.0, 50.0, n)
    dP[::5] = 0.0
    J = np.eye(n) + dP[:, None] * Phi
    b = rng.standard_normal(n)
    expect = np.linalg.solve(J, b)
    x = np.zeros(n)
    source._band_lu_solve.py_func(J.copy(), b.copy(), x, bw)
    np.testing.assert_allclose(x, expect, rtol=0, atol=1e-12 * np.abs(expect).max())


@pytest.mark.parametrize("n, doff", [(200, [0, 1, 2, 3, 4, 5, 9, 10, 11]), (30, [0, 2, 12]),
                                     (13, [0, 1, 7, 12]), (5, [0, 3, 4]), (1, [0])])
@pytest.mark.parametrize("c_rows", ["all", "first two", "main only"])
def test_band_matvec_is_the_dense_product(n, doff, c_rows, rng):
    """The kernel's K x + C y over stored diagonals (each diagonal's upper and lower terms in
    one sweep, its rows split where one of them is missing) against the dense product, on
    bands narrow and wide against the matrix — 2d > n included, where no row has both; C
    stored on all the diagonals or on the first few only (zero on the others)."""
    from railseat.kernel.source import _band_matvec2

    doff = np.array([d for d in doff if d < n], dtype=np.int64)
    nc = {"all": doff.size, "first two": min(2, doff.size), "main only": 1}[c_rows]
    Kb, Cb = rng.standard_normal((2, doff.size, n))
    Cb = Cb[:nc].copy()
    K, C = np.zeros((n, n)), np.zeros((n, n))
    for t, d in enumerate(doff):
        i = np.arange(n - d)
        for A, B in ((K, Kb), (C, Cb)):
            if t < B.shape[0]:
                A[i, i + d] = B[t, :n - d]
                A[i + d, i] = B[t, :n - d]
    x, y = rng.standard_normal((2, n))
    out = np.full(n, np.nan)
    _band_matvec2(Kb, Cb, doff, x, y, out)
    np.testing.assert_allclose(out, K @ x + C @ y, rtol=0, atol=1e-13 * n)


@pytest.mark.parametrize("n, W, dofs", [(60, 7, (20, 21, 24, 25)), (30, 9, (0, 1, 3, 4)),
                                        (30, 9, (25, 26, 28, 29)), (12, 20, (5, 6, 7, 8))])
def test_add_columns_is_four_column_updates_in_turn(n, W, dofs, rng):
    """The kernel's one sweep for a wheel's four influence columns (rows of a zero-padded
    table, pad = the spread of the four DOFs) against the four updates y[d − W + k] += f
    X[r, k] one column after another, clipped at the ends of y: the same numbers to the bit
    (the same additions in the same order)."""
    from railseat.kernel.source import _add_columns
    from railseat.solver import padded_windows

    X = rng.standard_normal((4, 2 * W + 1))
    # rail_perm of one element whose DOFs sit at `dofs`: the pad is their spread
    pad, table = padded_windows(X, np.array(dofs))
    assert pad == max(dofs) - min(dofs)
    assert np.all(table[:, :pad] == 0) and np.all(table[:, pad + 2 * W + 1:] == 0)
    f = rng.standard_normal(4)
    y0 = rng.standard_normal(n)
    expect = y0.copy()
    for q in range(4):
        for k in range(2 * W + 1):
            i = dofs[q] - W + k
            if 0 <= i < n:
                expect[i] = expect[i] + f[q] * X[q, k]
    y = y0.copy()
    lo, hi = max(0, min(dofs) - W), min(n, max(dofs) + W + 1)
    _add_columns.py_func(y, lo, hi, table, W + pad, 0, 1, 2, 3, *dofs, *f)
    np.testing.assert_array_equal(y, expect)
    y = y0.copy()
    _add_columns(y, lo, hi, table, W + pad, 0, 1, 2, 3, *dofs, *f)  # compiled
    np.testing.assert_array_equal(y, expect)


@pytest.mark.parametrize("n, dens, c_share", [
    (120, [1.0, 0.6, 0.1, 0.0, 0.05, 0.3, 0.19], 0.5),
    (120, [1.0, 0.6, 0.1, 0.0, 0.05, 0.3, 0.19], 0.1),  # C sparse on every swept diagonal
    (9, [1.0, 0.0, 0.5, 1.0], 0.5)])
def test_split_diagonals_dense_and_sparse_parts_make_the_product(n, dens, c_share, rng):
    """K x + C y from the diagonals swept whole (_band_matvec2) plus the sparse diagonals'
    entries (_coo_matvec2) against the dense product; the diagonals under SPARSE_DIAGONAL
    full go to the entries, the empty ones to neither; of a swept diagonal, C is swept only
    where C alone is SPARSE_DIAGONAL full (those diagonals first), else its entries join
    the entries, with no K value."""
    from railseat.kernel.source import _band_matvec2, _coo_matvec2
    from railseat.solver import SPARSE_DIAGONAL, split_diagonals

    Kb, Cb = np.zeros((2, len(dens), n))
    for d, f in enumerate(dens):
        m = n - d
        on = rng.random(m) < f if d else np.ones(m, bool)
        Kb[d, :m] = np.where(on, rng.standard_normal(m), 0.0)
        Cb[d, :m] = np.where(on & (rng.random(m) < c_share), rng.standard_normal(m), 0.0)
    K, C = np.zeros((n, n)), np.zeros((n, n))
    for d in range(len(dens)):
        i = np.arange(n - d)
        for A, B in ((K, Kb), (C, Cb)):
            A[i, i + d] = B[d, :n - d]
            A[i + d, i] = B[d, :n - d]
    doff, Kd, Cd, (ci, cj, kv, cv) = split_diagonals(Kb, Cb)
    count = ((Kb != 0) | (Cb != 0)).sum(axis=1)
    for d in range(1, len(dens)):
        swept = count[d] >= SPARSE_DIAGONAL * (n - d)
        assert (d in doff) == (swept and count[d] > 0)
        c_count = np.count_nonzero(Cb[d])
        c_swept = swept and c_count >= SPARSE_DIAGONAL * (n - d)
        assert (d in doff[:Cd.shape[0]]) == (c_swept and count[d] > 0)
        on_d = np.count_nonzero(cj - ci == d)
        if not swept:  # K's and C's non-zeros, one entry each
            assert on_d == count[d]
        else:  # C's non-zeros where C is not swept, K's never
            assert on_d == (0 if c_swept else c_count)
            assert np.all(np.flatnonzero(cj - ci == d) >= kv.size)
    assert doff[0] == 0 and Kd.shape[0] == doff.size and 1 <= Cd.shape[0] <= doff.size
    x, y = rng.standard_normal((2, n))
    out = np.full(n, np.nan)
    _band_matvec2(Kd, Cd, doff, x, y, out)
    _coo_matvec2(ci, cj, kv, cv, x, y, out)
    np.testing.assert_allclose(out, K @ x + C @ y, rtol=0, atol=1e-13 * n)
